"""The balance stages in the per-cycle order documented in ``naogait.balance`` with the CoM MPC."""

from __future__ import annotations

import math

import numpy as np
import pytest

from naogait.balance import (
    AngularMomentumController,
    AttitudeEstimator,
    Calibration,
    StepTimingController,
)
from naogait.model import NaoModel
from naogait.model.transforms import rot_y
from naogait.signals import SensorFrame

com_mpc = pytest.importorskip("naogait.walk.com_mpc")

T = 0.01
G = 9.81


def test_mpc_absorbs_the_angular_momentum_offset():
    """Standing with the ZMP reference at the ankle: a brief toe-down tilt makes the AM
    controller yield the CoM forward; once the sole is flat again the MPC brings it back
    (thesis 5.3.4: the offset "is rapidly reduced")."""
    model = NaoModel.default()
    est = AttitudeEstimator(T, calibration=Calibration(np.zeros(3), np.zeros(3)))
    am = AngularMomentumController(model, T)
    timing = StepTimingController(model, T, step_duration=0.25)
    mpc_x, mpc_y = com_mpc.CoMMpc(period=T), com_mpc.CoMMpc(period=T)
    zmp_ref = np.zeros(mpc_x.horizon)
    xs = []
    for k in range(300):
        t = k * T
        phase = (t - 0.2) / 0.3  # a smooth 0.3 s toe-down tilt of 0.05 rad
        inside = 0.0 <= phase <= 1.0
        pitch = 0.05 * math.sin(math.pi * phase) ** 2 if inside else 0.0
        tilt_rate = 0.05 * math.pi / 0.3 * math.sin(2 * math.pi * phase) if inside else 0.0
        frame = SensorFrame(time=t, joint_positions=np.zeros(26), gyro=[0.0, tilt_rate, 0.0],
                            accel=rot_y(pitch).T @ np.array([0.0, 0.0, G]),
                            fsr=np.r_[np.full(4, 10.0), np.zeros(4)])
        e = est.step(frame, np.eye(3), "left")  # 1-2: kinematics, attitude
        assert e.valid
        out = am.step(e.roll, e.pitch, mpc_x.state, mpc_y.state, (0.0, 0.0, 0.0), "left")
        mpc_x.set_state(out.com_x)  # 3: write the shifted state into the MPC
        mpc_y.set_state(out.com_y)
        d = timing.step(mpc_y.state[0], mpc_y.state[1], "left", -0.1, 1.0)  # 4
        assert not d.delay  # standing still: the schedule is never late
        mpc_x.step(None, zmp_ref)  # 5
        mpc_y.step(None, zmp_ref)
        xs.append(mpc_x.state[0])
    xs = np.array(xs)
    assert xs.max() > 0.002  # the controller yielded forward (toe down -> CoM forward)
    assert all(math.isfinite(v) for v in xs)
    assert abs(xs[-1]) < 0.02 * xs.max()  # and the MPC brought it back within 2.5 s
