"""The per-cycle leg IK's fast paths against their numpy references.

- the 26 angles of a solution (head, legs and tail tuples concatenated) against the upper-body
  vector with the leg slices assigned;
- the per-cycle step's reached CoM and swing sole (the planar leg chain, transformed to the
  support sole in floats) against the generic tree :func:`forward_kinematics`;
- :func:`targets_from_floats` (the public end of both parsers) against the numpy parsing;
- :func:`make_result` (the per-cycle result) against the dataclass' own constructor.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from naogait.model import JOINT_INDEX, NaoModel
from naogait.model.ik import LegIK
from naogait.model.ik_result import IKResult, IKStatus, make_result
from naogait.model.ik_targets import parse_targets, targets_from_floats, upper_body_vector
from naogait.model.joints import LEG_JOINTS
from naogait.model.kinematics import forward_kinematics
from naogait.model.transforms import pose_from_xyz_rpy


def _random_state(rng: np.random.Generator) -> tuple[tuple[float, ...], tuple[float, ...]]:
    left = tuple(rng.uniform(-0.5, 0.5, 6).tolist())
    right = (left[0], *rng.uniform(-0.5, 0.5, 5).tolist())
    return left, right


def test_the_solution_vector_is_the_posture_with_the_legs_assigned(model: NaoModel) -> None:
    upper = {"HeadYaw": 0.3, "LShoulderPitch": 1.2, "RHand": 0.5, "RWristYaw": -0.4}
    ik = LegIK(model, upper_body=upper)
    rng = np.random.default_rng(5)
    for _ in range(20):
        left, right = _random_state(rng)
        ik._set_state(left, right)
        expected = upper_body_vector(upper)
        for side, q in (("left", left), ("right", right)):
            for name, v in zip(LEG_JOINTS[side], q, strict=True):
                expected[JOINT_INDEX[name]] = v
        assert ik.q_vector.tolist() == expected.tolist()


@pytest.mark.parametrize("support", ["left", "right"])
def test_the_steps_reached_pose_is_the_tree_forward_kinematics(model: NaoModel,
                                                               support: str) -> None:
    ik = LegIK(model)
    rng = np.random.default_rng(11)
    side = -1.0 if support == "left" else 1.0
    for _ in range(30):
        com = (float(rng.uniform(-0.02, 0.02)), side * 0.05 + float(rng.uniform(-0.02, 0.02)),
               float(rng.uniform(0.24, 0.27)))  # fmt: skip
        sole = pose_from_xyz_rpy([rng.uniform(-0.05, 0.05), side * 0.1, rng.uniform(0, 0.02)],
                                 [rng.uniform(-0.05, 0.05), rng.uniform(-0.05, 0.05),
                                  rng.uniform(-0.2, 0.2)])  # fmt: skip
        result = ik.step(support, com, sole, (0.0, 0.02))
        fk = forward_kinematics(model, result.q_vector, support=support)
        np.testing.assert_allclose(result.com, fk.com, rtol=0.0, atol=1e-14)
        swing = "right" if support == "left" else "left"
        np.testing.assert_allclose(result.swing_sole, fk.sole[swing], rtol=0.0, atol=1e-14)


def test_targets_from_floats_is_the_numpy_parsing() -> None:
    rng = np.random.default_rng(3)
    for _ in range(100):
        com = rng.uniform(-1.5, 1.5, 3)
        pose = pose_from_xyz_rpy(rng.uniform(-1.5, 1.5, 3), rng.uniform(-math.pi, math.pi, 3))
        rp = rng.uniform(-0.3, 0.3, 2)
        a = targets_from_floats("right", com.tolist(), pose.tolist(), rp.tolist(), 0.045, 1.0)
        b = parse_targets("right", com, pose, rp, 0.045, 1.0)
        assert not isinstance(b, str)
        assert {k: getattr(a, k) for k in a.__slots__} == {k: getattr(b, k) for k in b.__slots__}
        normal = pose[:3, 2] / np.linalg.norm(pose[:3, 2])
        position = np.clip(pose[:3, 3], -1.0, 1.0)
        np.testing.assert_allclose(a.normal, normal, atol=1e-15)
        np.testing.assert_allclose(a.ankle, position + 0.045 * normal, atol=1e-15)
        np.testing.assert_array_equal(a.com, np.clip(com, -1.0, 1.0))
        assert a.yaw == math.atan2(pose[1, 0], pose[0, 0])


def test_make_result_is_the_dataclass_constructor() -> None:
    values = (np.arange(26.0), IKStatus.JOINT_LIMIT, ("LKneePitch",), "right", 0.1, 0.2, 0.3,
              0.4, 0.5, 0.6, 0.7, 3, "a note", tuple(np.linspace(0.0, 1.0, 15).tolist()))
    made = make_result(*values)
    names = [f.name for f in dataclasses.fields(IKResult)]
    built = IKResult(**dict(zip(names, values, strict=True)))
    assert type(made) is IKResult and made == built
    assert all(getattr(made, n) is getattr(built, n) for n in names)
    with pytest.raises(dataclasses.FrozenInstanceError):
        made.com_error = 1.0  # type: ignore[misc]
    assert dataclasses.replace(made, com_error=1.0).com_error == 1.0
