"""The encoder feedbacks: joint tracking (``balance.joint_tracking``) and CoM feedback
(``balance.com_feedback``), alone and in the engine.

References: hand-computed integrals for the tracking PID; the CoM of the general forward
kinematics (``model.forward_kinematics``) for the CoM feedback.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from naogait.balance.com_feedback import CoMFeedback, CoMFeedbackConfig
from naogait.balance.joint_tracking import JointTrackingConfig, JointTrackingIntegrator
from naogait.engine import WalkConfig, WalkEngine
from naogait.errors import InvalidInput
from naogait.model import JOINT_NAMES, NaoModel
from naogait.model.ik import walking_stance

G = 9.81


@pytest.fixture(scope="module")
def model() -> NaoModel:
    return NaoModel.default()


@pytest.fixture(scope="module")
def stance_q(model: NaoModel) -> np.ndarray:
    stance = walking_stance(model, 0.26)
    return np.array([stance[n] for n in JOINT_NAMES])


def test_bad_feedback_configs_raise():
    with pytest.raises(InvalidInput, match=r"JointTrackingConfig\.gain"):
        JointTrackingConfig(gain=-1.0)
    with pytest.raises(InvalidInput, match=r"JointTrackingConfig\.lag must be a non-negative"):
        JointTrackingConfig(lag=-1)
    with pytest.raises(InvalidInput, match=r"CoMFeedbackConfig\.lag must be a positive int"):
        CoMFeedbackConfig(lag=0)
    with pytest.raises(InvalidInput, match=r"CoMFeedbackConfig\.limit"):
        CoMFeedbackConfig(limit=float("inf"))


def test_joint_tracking_integrates_per_leg_and_role():
    cfg = JointTrackingConfig(gain=2.0, lag=2, limit=0.5)
    fb = JointTrackingIntegrator(0.01, cfg)
    planned = np.zeros(26)
    measured = np.zeros(26)
    knee = JOINT_NAMES.index("LKneePitch")
    measured[knee] = -0.1  # reads 0.1 rad short of the plan
    measured[JOINT_NAMES.index("RKneePitch")] = np.nan
    for _ in range(10):
        fb.update(measured)
        cmd = fb.apply(planned, planned.copy(), "left", both_feet=False)
    # an update needs the plan of lag cycles before: it starts at the 4th cycle, 7 updates
    integ = fb.integrals
    assert integ[("left", "support")][3] == pytest.approx(7 * 2.0 * 0.01 * 0.1)
    assert integ[("left", "swing")][3] == 0.0
    assert integ[("right", "swing")][2] == 0.0  # NaN readings skipped (no HYP on the right)
    assert cmd[knee] == pytest.approx(integ[("left", "support")][3])
    cmd = fb.apply(planned, planned.copy(), "right", both_feet=False)  # left now swings
    assert cmd[knee] == 0.0
    fb.reset()
    assert all(v == 0.0 for values in fb.integrals.values() for v in values)


def test_com_feedback_measures_the_com_of_the_encoders(model, stance_q):
    cfg = CoMFeedbackConfig(gain=5.0, lag=3, limit=0.02)
    fb = CoMFeedback(model, stance_q, 0.01, cfg)
    plan = model.forward_kinematics(stance_q, "left").com
    bent = stance_q.copy()
    bent[JOINT_NAMES.index("LAnklePitch")] += 0.05  # the support shank leans
    truth = model.forward_kinematics(bent, "left").com
    com = fb.measured_com(bent, "left")
    np.testing.assert_allclose(com, truth[:2], atol=1e-12)
    for _ in range(cfg.lag - 1):
        assert fb.target("left", plan[0], plan[1]) == (plan[0], plan[1])
        fb.update(bent)  # too early: the plan of lag cycles before is not there yet
    assert fb.offsets["left"] == (0.0, 0.0)
    fb.target("left", plan[0], plan[1])
    fb.update(bent)
    error = truth[:2] - plan[:2]
    np.testing.assert_allclose(fb.error, error, atol=1e-12)
    np.testing.assert_allclose(fb.offsets["left"], 5.0 * 0.01 * error, atol=1e-12)
    np.testing.assert_allclose(fb.target("left", plan[0], plan[1]),
                               plan[:2] - 5.0 * 0.01 * error, atol=1e-12)  # fmt: skip
    assert fb.offsets["right"] == (0.0, 0.0)
    nan = bent.copy()
    nan[JOINT_NAMES.index("RKneePitch")] = np.nan
    before = fb.offsets
    fb.update(nan)
    assert fb.offsets == before


def test_engine_feedbacks_read_the_encoders(model):
    from naogait.signals import SensorFrame

    cfg = replace(WalkConfig(), compliance=False, joint_tracking=True, com_feedback=True)
    engine = WalkEngine(model, cfg)
    knee = JOINT_NAMES.index("LKneePitch")
    ankle = JOINT_NAMES.index("RAnkleRoll")
    planned = engine.planned_positions.copy()
    for k in range(60):
        joints = planned - np.where(np.arange(26) == knee, 0.05, 0.0)  # the knee reads short
        if k % 7 == 0:
            joints[ankle] = np.nan  # a missing reading
        frame = SensorFrame(time=k * engine.period, joint_positions=joints, gyro=np.zeros(3),
                            accel=np.array([0.0, 0.0, G]), fsr=np.full(8, 10.0))  # fmt: skip
        cmd = engine.tick(frame)
        assert np.all(np.isfinite(cmd.positions))
        planned = engine.planned_positions.copy()
    assert engine.mode.value == "calibrating"  # standing: both feedbacks run already
    integral = engine.joint_tracking.integrals[("left", "support")][3]
    assert integral > 0.0  # pushes the knee further
    planned = engine.planned_positions
    assert cmd.positions[knee] - planned[knee] == pytest.approx(integral, abs=1e-9)
    # the short knee moves the measured CoM; the IK target is moved the other way
    assert np.all(np.isfinite(engine.com_feedback.error))
    offset = engine.com_feedback.offsets[engine.telemetry.support]
    assert np.sign(offset[0]) == np.sign(engine.com_feedback.error[0]) != 0.0
