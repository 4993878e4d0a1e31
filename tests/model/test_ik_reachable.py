"""The standalone IK solves every target reachable by construction; the statuses' meaning.

Targets come from the forward kinematics of leg configurations drawn uniformly within the
joint limits (one HipYawPitch for both legs), as ``benchmarks/ik_reachable.py`` draws them
(that script runs 10,000). Every check goes through the generic
:func:`naogait.model.kinematics.forward_kinematics`, never through the IK's own fast FK.
"""

from __future__ import annotations

import collections
import math
from dataclasses import replace

import numpy as np
import pytest

from naogait.errors import InvalidInput
from naogait.model import JOINT_INDEX, JOINT_NAMES, LEG_JOINTS, NaoModel
from naogait.model.ik import IKConfig, IKResult, IKStatus, LegIK, inverse_kinematics
from naogait.model.ik_chain import ChainConfig, flip_knee
from naogait.model.ik_geometry import LegGeometry
from naogait.model.kinematics import forward_kinematics
from naogait.model.postures import UPPER_BODY_JOINTS
from naogait.model.transforms import pose_from_xyz_rpy

N_SAMPLES = 500
MIN_RATE = 0.999
COM_RESIDUAL = 1e-4  # m
COM_HEIGHTS = (0.20, 0.28)  # m
UPPER_BODY = {name: 0.0 for name in UPPER_BODY_JOINTS}
INDEPENDENT = LEG_JOINTS["left"] + LEG_JOINTS["right"][1:]
LIMIT_SLACK = 1e-12  # rad


def _sample(model: NaoModel, n: int, seed: int) -> list[tuple]:
    """``(q, support, com, swing_sole, (roll, pitch))`` for ``n`` kept configurations."""
    rng = np.random.default_rng(seed)
    lower, upper = model.joint_limits()
    idx = [JOINT_INDEX[name] for name in INDEPENDENT]
    out = []
    while len(out) < n:
        q = np.zeros(len(JOINT_NAMES))
        q[idx] = rng.uniform(lower[idx], upper[idx])
        q[JOINT_INDEX["RHipYawPitch"]] = q[JOINT_INDEX["LHipYawPitch"]]
        support = "left" if rng.random() < 0.5 else "right"
        fk = forward_kinematics(model, q, support)
        if COM_HEIGHTS[0] <= fk.com[2] <= COM_HEIGHTS[1]:
            roll, pitch, _ = fk.torso_rpy()
            out.append((q, support, fk.com, fk.sole[fk.swing], (roll, pitch)))
    return out


def _assert_within_limits(model: NaoModel, q: np.ndarray) -> None:
    """Finite angles, the leg joints within their limits, one HipYawPitch.

    (The upper body is the IK's input, not its output: at 0 the ElbowRoll joints are
    0.035 rad outside their limits, which the legs do not care about.)
    """
    lower, upper = model.joint_limits()
    legs = [JOINT_INDEX[name] for name in LEG_JOINTS["left"] + LEG_JOINTS["right"]]
    assert np.all(np.isfinite(q))
    assert np.all(q[legs] >= lower[legs] - LIMIT_SLACK)
    assert np.all(q[legs] <= upper[legs] + LIMIT_SLACK)
    assert q[JOINT_INDEX["RHipYawPitch"]] == q[JOINT_INDEX["LHipYawPitch"]]


def _fk_errors(model: NaoModel, result: IKResult, com: np.ndarray, sole: np.ndarray,
               rp: tuple[float, float]) -> tuple[float, float, float]:
    """CoM [m], swing-sole position [m] and torso roll/pitch [rad] errors by the generic FK."""
    fk = forward_kinematics(model, result.q, result.support)
    roll, pitch, _ = fk.torso_rpy()
    return (float(np.linalg.norm(fk.com - com)),
            float(np.linalg.norm(fk.sole[fk.swing][:3, 3] - sole[:3, 3])),
            max(abs(roll - rp[0]), abs(pitch - rp[1])))


# ---------------------------------------------------------------------- reachable targets
def test_reachable_targets_are_solved(model: NaoModel) -> None:
    samples = _sample(model, N_SAMPLES, seed=2024)
    statuses: collections.Counter[str] = collections.Counter()
    solved = 0
    worst = np.zeros(3)
    for _, support, com, sole, rp in samples:
        result = inverse_kinematics(model, support, com, sole, rp, upper_body=UPPER_BODY)
        statuses[result.status.value] += 1
        _assert_within_limits(model, result.q_vector)
        errors = _fk_errors(model, result, com, sole, rp)
        if result.ok and errors[0] < COM_RESIDUAL:
            solved += 1
            worst = np.maximum(worst, errors)
            # The IK's own residual agrees with the independent FK.
            assert result.com_error == pytest.approx(errors[0], abs=1e-12)
    print(f"\n{N_SAMPLES} reachable targets: {dict(statuses)}; worst solved: CoM "
          f"{worst[0] * 1e3:.1e} mm, swing {worst[1] * 1e3:.1e} mm, torso "
          f"{math.degrees(worst[2]):.1e} deg")
    assert solved / N_SAMPLES >= MIN_RATE, dict(statuses)
    assert worst[1] < 1e-6 and worst[2] < 1e-6


def test_the_three_stages_alone_miss_some_of_them(model: NaoModel) -> None:
    """Without the full-chain fallback the thesis' algorithm alone leaves targets unsolved.

    Among the first 40 samples some need the fallback: the check that the sampling above
    does exercise it (a sampling the three stages alone solved would prove nothing).
    """
    config = IKConfig(chain_fallback=False)
    results = [inverse_kinematics(model, support, com, sole, rp, upper_body=UPPER_BODY,
                                  config=config)
               for _, support, com, sole, rp in _sample(model, 40, seed=2024)]  # fmt: skip
    missed = [r for r in results if not r.ok]
    assert missed
    for r in missed:
        _assert_within_limits(model, r.q_vector)
        assert "residual" in r.detail


def test_a_slow_fixed_point_is_finished_by_the_fallback(model: NaoModel) -> None:
    """One stage 1-3 iteration misses a walking target; the fallback then reaches it."""
    sole = pose_from_xyz_rpy([0.03, -0.11, 0.02], [0.0, 0.0, 0.2])
    com, rp = np.array([0.01, -0.05, 0.25]), (0.05, -0.02)
    alone = inverse_kinematics(model, "left", com, sole, rp, max_iterations=1,
                               config=IKConfig(chain_fallback=False))  # fmt: skip
    assert alone.status is IKStatus.NOT_CONVERGED
    assert "not converged after 1 iterations" in alone.detail
    polished = inverse_kinematics(model, "left", com, sole, rp, max_iterations=1)
    assert polished.status is IKStatus.OK
    assert "solved by the full-chain least squares" in polished.detail
    assert _fk_errors(model, polished, com, sole, rp)[0] < 1e-7


# ---------------------------------------------------------------------- unreachable targets
UNREACHABLE = {
    # name: (support, com, swing sole xyz)
    "com 0.40 m high": ("left", (0.0, -0.05, 0.40), (0.0, -0.10, 0.0)),
    "swing sole 0.5 m away": ("right", (0.0, 0.05, 0.25), (0.5, 0.10, 0.0)),
}


@pytest.mark.parametrize("case", list(UNREACHABLE))
def test_unreachable_targets_keep_the_nearest_pose(model: NaoModel, case: str) -> None:
    support, com, xyz = UNREACHABLE[case]
    sole = pose_from_xyz_rpy(xyz, (0.0, 0.0, 0.0))
    result = inverse_kinematics(model, support, com, sole, (0.0, 0.0))
    assert result.status is IKStatus.UNREACHABLE, result.detail
    assert "beyond reach" in result.detail and "residual" in result.detail
    _assert_within_limits(model, result.q_vector)
    errors = _fk_errors(model, result, np.array(com), sole, (0.0, 0.0))
    assert result.com_error == pytest.approx(errors[0], abs=1e-9)
    assert result.swing_position_error == pytest.approx(errors[1], abs=1e-9)
    # The leg that cannot reach is straight (knee within 0.01 rad of 0).
    leg = support if case.startswith("com") else ("left" if support == "right" else "right")
    knee = result.q[("L" if leg == "left" else "R") + "KneePitch"]
    assert abs(knee) < 0.01
    # Nearest: no error is larger than the three stages' own pose's.
    alone = inverse_kinematics(model, support, com, sole, (0.0, 0.0),
                               config=IKConfig(chain_fallback=False))  # fmt: skip
    assert alone.status is IKStatus.UNREACHABLE
    for name in ("com_error", "swing_position_error", "swing_orientation_error",
                 "torso_roll_error", "torso_pitch_error"):
        assert getattr(result, name) <= getattr(alone, name) + 1e-12, name


# ---------------------------------------------------------------------- JOINT_LIMIT
def _crouch_at_knee_limit(model: NaoModel) -> np.ndarray:
    """Both knees at their upper limit, torso upright, soles flat, feet side by side."""
    q = np.zeros(len(JOINT_NAMES))
    knee = model.joints["LKneePitch"].upper
    for p in ("L", "R"):
        q[JOINT_INDEX[p + "KneePitch"]] = knee
        q[JOINT_INDEX[p + "HipPitch"]] = -0.5 * knee
        q[JOINT_INDEX[p + "AnklePitch"]] = -0.5 * knee
    return q


def _stance_with(model: NaoModel, joint: str, bound: str) -> np.ndarray:
    """Knees bent 0.8 rad, torso upright, soles flat, ``joint`` at its ``bound``."""
    q = np.zeros(len(JOINT_NAMES))
    for p in ("L", "R"):
        q[JOINT_INDEX[p + "KneePitch"]] = 0.8
        q[JOINT_INDEX[p + "HipPitch"]] = -0.4
        q[JOINT_INDEX[p + "AnklePitch"]] = -0.4
    q[JOINT_INDEX[joint]] = getattr(model.joints[joint], bound)
    return q


@pytest.mark.parametrize(("joint", "bound"), [
    ("RAnklePitch", "upper"), ("RAnklePitch", "lower"), ("LHipRoll", "lower"),
    ("LKneePitch", "crouch")])
def test_a_pose_at_a_limit_that_reaches_the_target_is_ok(model: NaoModel, joint: str,
                                                         bound: str) -> None:
    """A joint at its limit is no failure: the status is decided by the residuals.

    In the first three poses the three stages' last iteration clips the joint (it comes
    from past the limit) while every error is within the tolerance: this was JOINT_LIMIT.
    """
    q = _crouch_at_knee_limit(model) if bound == "crouch" else _stance_with(model, joint,
                                                                            bound)
    fk = forward_kinematics(model, q, "left")
    roll, pitch, _ = fk.torso_rpy()
    limit = q[JOINT_INDEX[joint]]
    result = inverse_kinematics(model, "left", fk.com, fk.sole["right"], (roll, pitch),
                                upper_body=UPPER_BODY)  # fmt: skip
    assert result.status is IKStatus.OK, result.detail
    assert result.detail == ""
    assert result.q[joint] == pytest.approx(limit, abs=1e-5)
    assert _fk_errors(model, result, fk.com, fk.sole["right"], (roll, pitch))[0] < 1e-7
    # The per-cycle path agrees once it has converged onto the limit.
    ik = LegIK(model, upper_body=UPPER_BODY)
    for _ in range(60):
        step = ik.step("left", fk.com, fk.sole["right"], (roll, pitch))
    assert step.status is IKStatus.OK, step.detail
    assert step.q[joint] == pytest.approx(limit, abs=1e-4)


def test_a_target_past_a_limit_is_joint_limit(model: NaoModel) -> None:
    """The same crouch 1 cm lower needs the knees past their limit: clipped and missed."""
    fk = forward_kinematics(model, _crouch_at_knee_limit(model), "left")
    com = fk.com - (0.0, 0.0, 0.01)
    result = inverse_kinematics(model, "left", com, fk.sole["right"], (0.0, 0.0),
                                upper_body=UPPER_BODY)  # fmt: skip
    assert result.status is IKStatus.JOINT_LIMIT, result.detail
    assert "LKneePitch" in result.limited_joints and "LKneePitch" in result.detail
    _assert_within_limits(model, result.q_vector)
    assert result.com_error > 1e-3
    assert result.com_error == pytest.approx(
        _fk_errors(model, result, com, fk.sole["right"], (0.0, 0.0))[0], abs=1e-12)
    ik = LegIK(model, upper_body=UPPER_BODY)
    for _ in range(20):
        step = ik.step("left", com, fk.sole["right"], (0.0, 0.0))
    assert step.status is IKStatus.JOINT_LIMIT and "LKneePitch" in step.limited_joints


def test_flip_knee_keeps_the_sole_poses(model: NaoModel) -> None:
    """The knee-mirrored leg ends where it did: same sole pose (thesis 3.40-3.45 triangle).

    The CoM moves (the thigh and tibia swing to the other side of the hip-ankle line), so
    only the sole poses are compared.
    """
    geo = LegGeometry.from_model(model)
    rng = np.random.default_rng(11)
    lower, upper = model.joint_limits()
    idx = [JOINT_INDEX[name] for name in INDEPENDENT]
    for _ in range(50):
        x = rng.uniform(lower[idx], upper[idx])
        for hip_pitch in (2, 7):
            y = flip_knee(x, hip_pitch, geo.thigh, geo.tibia)
            assert y[hip_pitch + 1] == -x[hip_pitch + 1]
            soles = []
            for v in (x, y):
                q = np.zeros(len(JOINT_NAMES))
                q[idx] = v
                q[JOINT_INDEX["RHipYawPitch"]] = v[0]
                soles.append(forward_kinematics(model, q, "left").in_torso.sole)
            for side in ("left", "right"):
                np.testing.assert_allclose(soles[1][side], soles[0][side], atol=1e-12)


# ---------------------------------------------------------------------- config
@pytest.mark.parametrize(("field", "value", "message"), [
    ("orientation_length", 0.0, "orientation_length must be a finite number > 0"),
    ("max_iterations", 0, "max_iterations must be an int >= 1"),
    ("table_size", 1000, "table_size must be a power of 2"),
    ("table_starts", 0, "table_starts must be an int >= 1"),
    ("bound_margin", 0.1, "bound_margin must be in"),
    ("flip_starts", -1, "flip_starts must be an int >= 0"),
    ("flip_knee_max", math.nan, "flip_knee_max must be a number >= 0"),
])
def test_chain_config_is_validated(field: str, value: object, message: str) -> None:
    with pytest.raises(InvalidInput, match=message):
        ChainConfig(**{field: value})


def test_ik_config_checks_the_fallback_fields() -> None:
    with pytest.raises(InvalidInput, match="chain_fallback must be a bool"):
        IKConfig(chain_fallback=1)  # type: ignore[arg-type]
    with pytest.raises(InvalidInput, match="chain must be a ChainConfig"):
        IKConfig(chain={"max_iterations": 3})  # type: ignore[arg-type]
    assert replace(IKConfig(), chain=ChainConfig(table_starts=2)).chain.table_starts == 2
