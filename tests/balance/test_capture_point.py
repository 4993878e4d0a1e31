"""The measured capture point (:mod:`naogait.balance.capture_point`).

The measured CoM against the model's full forward kinematics (an independent
implementation: ``NaoModel.forward_kinematics`` over every link); the gait's own capture
point learnt over repeated steps; a departure from it reported whole; missing readings.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from naogait.balance.capture_point import CapturePointConfig, CapturePointEstimator
from naogait.errors import InvalidInput
from naogait.model.joints import JOINT_INDEX, JOINT_NAMES
from naogait.model.kinematics import FastLegKinematics
from naogait.model.nao import NaoModel
from naogait.model.postures import WALKING_COM_HEIGHT, WALKING_UPPER_BODY
from naogait.model.transforms import rot_x, rot_y
from naogait.physics import GRAVITY
from naogait.walk.ground import GroundPose

PERIOD = 0.01
OMEGA = math.sqrt(GRAVITY / WALKING_COM_HEIGHT)


@pytest.fixture(scope="module")
def model() -> NaoModel:
    return NaoModel.default()


@pytest.fixture(scope="module")
def stance(model) -> np.ndarray:
    from naogait.model.ik import walking_stance

    pose = walking_stance(model, WALKING_COM_HEIGHT, 2 * model.lengths["HipOffsetY"])
    q = np.zeros(len(JOINT_NAMES))
    for name, value in {**WALKING_UPPER_BODY, **pose}.items():
        q[JOINT_INDEX[name]] = value
    return q


def estimator(model, stance, **config) -> CapturePointEstimator:
    legs = FastLegKinematics(model, stance)
    return CapturePointEstimator(legs, PERIOD, OMEGA, CapturePointConfig(**config))


def test_measured_com_is_the_forward_kinematics(model, stance):
    est = estimator(model, stance)
    q = stance.copy()
    q[JOINT_INDEX["LAnklePitch"]] += 0.05
    q[JOINT_INDEX["LHipRoll"]] -= 0.03
    pose = GroundPose(0.2, -0.1, 0.4)
    tilt = rot_y(0.03) @ rot_x(-0.02)
    x, y = est.measured_com("left", pose, tilt, q, stance)
    fk = model.forward_kinematics(dict(zip(JOINT_NAMES, q, strict=True)), support="left")
    ground = tilt @ fk.com  # CoM in the support-sole frame, turned to the ground
    assert (x, y) == pytest.approx(pose.point(ground[0], ground[1]), abs=1e-9)
    # a missing reading takes the fallback's angle
    nan_q = q.copy()
    nan_q[JOINT_INDEX["LAnklePitch"]] = math.nan
    fallback = q.copy()
    assert est.measured_com("left", pose, tilt, nan_q, fallback) == pytest.approx((x, y))


def walk(est, stance, steps, lean=None, lean_from=None):
    """Steps of 25 cycles alternating from the right support, joints held (the CoM at rest
    over each foot); ``lean`` is added to the support AnklePitch from step ``lean_from``."""
    out = []
    feet = {"left": GroundPose(0.0, 0.05, 0.0), "right": GroundPose(0.0, -0.05, 0.0)}
    for k in range(steps):
        side = "right" if k % 2 == 0 else "left"
        q = stance.copy()
        if lean is not None and k >= lean_from:
            q[JOINT_INDEX[("L" if side == "left" else "R") + "AnklePitch"]] += lean
        for i in range(25):
            out.append((k, i, est.update(side, feet[side], np.eye(3), q, stance, i / 25)))
    return out


def test_gait_is_learnt_then_a_departure_is_reported(model, stance):
    est = estimator(model, stance, warmup_steps=4)
    log = walk(est, stance, 12, lean=0.05, lean_from=10)
    # warming up: until the first bin of the fourth step of each foot (k = 7) is learnt
    assert all(e.error == (0.0, 0.0) for k, _, e in log if k < 7)
    assert est.ready
    settled = [e for k, i, e in log if k in (8, 9) and i > 10]
    assert max(abs(v) for e in settled for v in e.error) < 1e-9
    # the lean moves the CoM over the sole: the error is that displacement once the
    # velocity's low-pass has settled
    fk = [model.forward_kinematics(dict(zip(JOINT_NAMES, q, strict=True)), support="left").com
          for q in (stance, _leaned(stance, 0.05))]
    shift = fk[1][0] - fk[0][0]
    late = [e for k, i, e in log if k == 10 and i > 15]
    assert late[-1].error[0] == pytest.approx(shift, rel=0.02)
    assert abs(shift) > 0.005


def _leaned(stance, lean):
    q = stance.copy()
    q[JOINT_INDEX["LAnklePitch"]] += lean
    return q


@pytest.mark.parametrize("field, value", [("velocity_filter", 0.0), ("nominal_rate", 1.5),
                                          ("nominal_bins", 0), ("warmup_steps", 0)])
def test_config_validation(field, value):
    with pytest.raises(InvalidInput):
        CapturePointConfig(**{field: value})


def test_the_stage_with_missing_or_bad_readings(model, stance):
    """No frame, a held (dropout) estimate or an open loop: no capture point, and the
    velocity restarts; a NaN encoder takes the planned angle and the estimate stays
    finite."""
    from types import SimpleNamespace

    from naogait.balance.supervisor import LoopMode
    from naogait.engine.stages.controllers import CapturePointStage
    from naogait.model.joints import both_leg_angles

    est = estimator(model, stance)
    stage = CapturePointStage(est)
    attitude = SimpleNamespace(held=False, roll=0.0, pitch=0.0)
    joints = stance.copy()
    joints[JOINT_INDEX["RKneePitch"]] = math.nan

    def record(**changes):
        # the legs' angles as the torso kinematics stage reads them (NaN: the planned angle)
        base = dict(loop_mode=LoopMode.CLOSED_LOOP, attitude=attitude,
                    attitude_trig=(1.0, 0.0, 1.0, 0.0),
                    sensor_frame=SimpleNamespace(joint_positions=joints),
                    measured_leg_angles=both_leg_angles(joints, stance),
                    support_side="right", support_pose=GroundPose(0.1, 0.0, 0.2),
                    step=None, step_phase=0.0)
        return SimpleNamespace(**{**base, **changes})

    good = record()
    stage.update(good)
    assert good.capture_point is not None
    assert all(math.isfinite(v) for v in good.capture_point.measured)
    for bad in (record(sensor_frame=None), record(attitude=None),
                record(attitude=SimpleNamespace(held=True, roll=0.0, pitch=0.0)),
                record(loop_mode=LoopMode.OPEN_LOOP)):
        stage.update(bad)
        assert bad.capture_point is None
        # the velocity restarts: the robot 1 cm further on the next good frame has moved
        # over no cycle, so its capture point relative to the sole is the one before
        moved = record(support_pose=GroundPose(0.11, 0.0, 0.2))
        stage.update(moved)
        assert moved.capture_point.measured == pytest.approx(good.capture_point.measured,
                                                             abs=1e-12)
        stage.update(record(support_pose=GroundPose(0.1, 0.0, 0.2)))  # back, then bad again
        stage.update(bad)
