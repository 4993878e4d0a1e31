"""Per-cycle cost of the balance stages (thesis chapter 5): estimator and both controllers.

Each stage times one call as the engine makes it every cycle, on inputs of a walking robot
(support-sole tilt of a few degrees, CoM swaying between the feet).
"""

from __future__ import annotations

import math

import numpy as np

from naogait.balance import (
    AngularMomentumController,
    AttitudeEstimator,
    Calibration,
    StepTimingController,
)
from naogait.bench import stage, time_call_us
from naogait.model import NaoModel
from naogait.model.transforms import rot_x, rot_y
from naogait.signals import SensorFrame

PERIOD = 0.01  # [s] NAO V5 control cycle


def _repeats(quick: bool) -> int:
    return 500 if quick else 5000


@stage("balance.attitude")
def attitude_step(quick: bool) -> dict[str, float]:
    """One :meth:`AttitudeEstimator.step` (two Kalman filters, kinematics, FSR contact)."""
    est = AttitudeEstimator(PERIOD, calibration=Calibration(np.zeros(3), np.zeros(3)))
    torso = rot_y(0.02) @ rot_x(-0.01)
    tilt = rot_y(0.03) @ rot_x(0.02)
    frame = SensorFrame(time=0.0, joint_positions=np.zeros(26), gyro=[0.05, -0.1, 0.0],
                        accel=(tilt @ torso).T @ np.array([0.3, 1.2, 9.81]),
                        fsr=np.r_[np.full(4, 10.0), np.zeros(4)])  # fmt: skip
    return time_call_us(lambda: est.step(frame, torso, "left"), _repeats(quick))


@stage("balance.angular_momentum")
def angular_momentum_step(quick: bool) -> dict[str, float]:
    """One :meth:`AngularMomentumController.step` (shift, bounds, frame rotation)."""
    ctrl = AngularMomentumController(NaoModel.default(), PERIOD)
    com_x = np.array([0.51, 0.15, 0.2])
    com_y = np.array([0.03, -0.1, 1.5])
    pose = (0.5, 0.05, 0.1)
    return time_call_us(lambda: ctrl.step(0.02, 0.03, com_x, com_y, pose, "left"),
                        _repeats(quick))


@stage("balance.step_timing")
def step_timing_step(quick: bool) -> dict[str, float]:
    """One :meth:`StepTimingController.step` on the nominal orbit (apex, acosh, rule)."""
    ctrl = StepTimingController(NaoModel.default(), PERIOD, step_duration=0.25)
    k = ctrl.k
    vy = 0.05 * k * math.tanh(k * 0.125) * 0.3
    return time_call_us(lambda: ctrl.step(-0.04, vy, "left", -0.1, 0.08), _repeats(quick))
