"""Walking posture constants and the walking stance, checked with forward kinematics."""

from __future__ import annotations

import math

import numpy as np
import pytest

from naogait.errors import InvalidInput
from naogait.model import JOINT_NAMES, NaoModel
from naogait.model.ik import walking_stance
from naogait.model.joints import LEG_JOINTS
from naogait.model.kinematics import forward_kinematics
from naogait.model.postures import (
    UPPER_BODY_JOINTS,
    WALKING_STIFFNESS,
    WALKING_UPPER_BODY,
)


def test_upper_body_posture_is_complete_mirrored_and_within_limits(model: NaoModel) -> None:
    assert set(WALKING_UPPER_BODY) == set(UPPER_BODY_JOINTS)
    assert len(UPPER_BODY_JOINTS) + 12 == len(JOINT_NAMES)
    for name, value in WALKING_UPPER_BODY.items():
        joint = model.joints[name]
        assert joint.lower <= value <= joint.upper, name
    with pytest.raises(TypeError):
        WALKING_UPPER_BODY["HeadYaw"] = 1.0  # type: ignore[index]
    # Mirror symmetry about the sagittal plane: pitch equal, roll and yaw opposite.
    fk = forward_kinematics(model, dict(WALKING_UPPER_BODY))
    for link in ("Shoulder", "Bicep", "Elbow", "ForeArm", "Hand"):
        left = fk.in_torso.links["L" + link][:3, 3]
        right = fk.in_torso.links["R" + link][:3, 3]
        np.testing.assert_allclose(left, right * (1.0, -1.0, 1.0), atol=1e-12)


def test_arms_hang_beside_and_in_front_of_the_legs(model: NaoModel) -> None:
    q = walking_stance(model)
    fk = forward_kinematics(model, q)
    for p in ("L", "R"):
        hand = fk.in_torso.links[p + "Hand"][:3, 3]
        hip = fk.in_torso.links[p + "Hip"][:3, 3]
        # Below the shoulders, in front of the hip joint, and laterally outside the hip
        # by more than the thigh's half width (about 0.045 m) so the swinging leg clears.
        assert hand[2] < 0.0
        assert hand[0] > hip[0]
        assert abs(hand[1]) > abs(hip[1]) + 0.05


def test_stiffness_follows_the_thesis(model: NaoModel) -> None:
    legs = set(LEG_JOINTS["left"]) | set(LEG_JOINTS["right"])
    assert set(WALKING_STIFFNESS) == set(JOINT_NAMES)
    for name, value in WALKING_STIFFNESS.items():
        assert value == (0.7 if name in legs else 0.3)


@pytest.mark.parametrize("com_height", [0.22, 0.26, 0.27])
def test_walking_stance_geometry(model: NaoModel, com_height: float) -> None:
    q = walking_stance(model, com_height=com_height)
    assert set(q) == set(JOINT_NAMES)
    for name, value in WALKING_UPPER_BODY.items():
        assert q[name] == value
    for support, other, sign in (("left", "right", 1.0), ("right", "left", -1.0)):
        fk = forward_kinematics(model, q, support=support)
        # CoM over the midpoint of the ankles, at the requested height.
        np.testing.assert_allclose(fk.com, [0.0, -sign * 0.05, com_height], atol=1e-6)
        # Other sole flat, parallel and 0.1 m to the side (hip width).
        np.testing.assert_allclose(fk.sole[other][:3, :3], np.eye(3), atol=1e-9)
        np.testing.assert_allclose(fk.sole[other][:3, 3], [0.0, -sign * 0.1, 0.0], atol=1e-9)
        # Torso upright.
        np.testing.assert_allclose(fk.torso_rpy(), [0.0, 0.0, 0.0], atol=1e-7)
    # Knees bent, legs mirror images.
    assert q["LKneePitch"] > 0.3
    for lj, rj in zip(LEG_JOINTS["left"], LEG_JOINTS["right"], strict=True):
        mirror = -1.0 if "Roll" in lj else 1.0
        assert q[rj] == pytest.approx(mirror * q[lj], abs=1e-7)


def test_walking_stance_foot_separation(model: NaoModel) -> None:
    q = walking_stance(model, com_height=0.25, foot_separation=0.12)
    fk = forward_kinematics(model, q, support="left")
    np.testing.assert_allclose(fk.sole["right"][:3, 3], [0.0, -0.12, 0.0], atol=1e-9)
    np.testing.assert_allclose(fk.com, [0.0, -0.06, 0.25], atol=1e-6)


def test_walking_stance_refuses_bad_arguments(model: NaoModel) -> None:
    with pytest.raises(InvalidInput, match=r"com_height must be a finite number > 0 \[m\]"):
        walking_stance(model, com_height=math.nan)
    with pytest.raises(InvalidInput, match="com_height must be a finite number > 0"):
        walking_stance(model, com_height=-0.2)
    with pytest.raises(InvalidInput, match="foot_separation must be a finite number > 0"):
        walking_stance(model, foot_separation=0.0)
    with pytest.raises(InvalidInput, match=r"com_height=0\.35 m.* is not reachable"):
        walking_stance(model, com_height=0.35)
