"""The command policy shared by the simulator and the LoLA client (naogait.command_safety)."""

from __future__ import annotations

import json
from importlib import resources

import numpy as np
import pytest

from naogait import command_safety
from naogait.command_safety import (
    SERVO_SATURATION_ERROR,
    CommandSafety,
    SafetyLimits,
    joint_speed_limits,
)
from naogait.errors import InvalidInput
from naogait.model import NaoModel
from naogait.model.ik import walking_stance
from naogait.model.joints import JOINT_INDEX
from naogait.model.kinematics import joint_vector
from naogait.signals import JointCommand

MODEL = NaoModel.default()
LIMITS = SafetyLimits.for_model(MODEL, 0.012)
STANCE = joint_vector(walking_stance(MODEL))
KP = np.full(26, 0.7)


def policy() -> CommandSafety:
    safety = CommandSafety(LIMITS)
    safety.reset(STANCE, KP)
    return safety


def test_speed_limits_are_the_faster_of_urdf_and_v6_datasheet():
    text = resources.files("naogait.model").joinpath("data", "nao_h25_v5.json").read_text()
    data = json.loads(text)["joints"]
    v = joint_speed_limits(MODEL)
    for name in ("LHipRoll", "LKneePitch", "LShoulderPitch", "LHand"):
        joint = data[name]
        expected = max(joint["max_velocity"],
                       joint["motor_V6_datasheet"]["joint_no_load_speed_derived"])
        assert v[JOINT_INDEX[name]] == expected
    np.testing.assert_allclose(LIMITS.max_step, v * 0.012 + 2 * SERVO_SATURATION_ERROR)
    assert LIMITS.max_step[JOINT_INDEX["LHipRoll"]] == pytest.approx(0.854, abs=1e-3)


def test_a_command_within_the_policy_is_returned_unchanged_and_uncounted():
    safety = policy()
    q = STANCE.copy()
    q[JOINT_INDEX["LKneePitch"]] += 0.5  # a large but admissible step
    command = JointCommand(q, KP, "walking")
    assert safety.filter(command) is command
    assert safety.counts.as_dict() == {"commands": 1, "altered": 0, "held_non_finite": 0,
                                       "limit_clips": 0, "step_clips": 0, "stiffness_clips": 0}


def test_non_finite_command_is_held_whole():
    safety = policy()
    q = STANCE.copy()
    q[3] += 0.1
    q[5] = np.nan
    out = safety.filter(JointCommand(q, KP, "walking"))
    np.testing.assert_array_equal(out.positions, STANCE)
    assert out.state == "walking"
    kp = KP.copy()
    kp[0] = np.inf
    safety.filter(JointCommand(STANCE, kp))
    assert safety.counts.held_non_finite == 2 == safety.counts.altered
    assert "non-finite values for" in safety.last_intervention


def test_limits_and_stiffness_are_clipped_per_joint_and_counted():
    safety = policy()
    lower, _ = MODEL.joint_limits()
    q = STANCE.copy()
    j = JOINT_INDEX["LAnkleRoll"]
    q[j] = lower[j] - 0.05
    q[JOINT_INDEX["HeadYaw"]] = 0.3
    kp = KP.copy()
    kp[:2] = (-0.2, 1.3)
    out = safety.filter(JointCommand(q, kp))
    assert out.positions[j] == lower[j]
    assert out.positions[JOINT_INDEX["HeadYaw"]] == 0.3
    np.testing.assert_array_equal(out.stiffness[:2], [0.0, 1.0])
    c = safety.counts
    assert (c.limit_clips, c.stiffness_clips, c.altered) == (1, 2, 1)
    # within the tolerance of a limit: not an intervention
    q2 = STANCE.copy()
    q2[j] = lower[j] - 5e-7
    within = JointCommand(q2, KP)
    assert safety.filter(within) is within
    assert safety.counts.limit_clips == 1


def test_jump_is_spread_over_cycles_and_right_hip_yaw_pitch_is_left_alone():
    safety = policy()
    j = JOINT_INDEX["LShoulderPitch"]
    step = LIMITS.max_step[j]
    q = STANCE.copy()
    q[j] = STANCE[j] + 1.5 * step if STANCE[j] + 1.5 * step < MODEL.joint_limits()[1][j] \
        else STANCE[j] - 1.5 * step
    q[JOINT_INDEX["RHipYawPitch"]] = 5.0  # no motor: neither clipped nor step-limited
    first = safety.filter(JointCommand(q, KP))
    assert abs(first.positions[j] - STANCE[j]) == pytest.approx(step)
    assert first.positions[JOINT_INDEX["RHipYawPitch"]] == 5.0
    second = safety.filter(JointCommand(q, KP))
    assert second.positions[j] == q[j]  # exact once within a step
    assert safety.counts.step_clips == 1 and safety.counts.limit_clips == 0


def test_filter_needs_a_reference_and_limits_are_checked():
    with pytest.raises(InvalidInput, match="call reset"):
        CommandSafety(LIMITS).filter(JointCommand(STANCE, KP))
    with pytest.raises(InvalidInput, match="max_step"):
        SafetyLimits(lower=LIMITS.lower, upper=LIMITS.upper, max_step=np.zeros(26))
    with pytest.raises(InvalidInput, match="period"):
        SafetyLimits.for_model(MODEL, 0.0)


def _needs_nothing(safety: CommandSafety, q: np.ndarray, kp: np.ndarray) -> bool:
    """The policy's steps 1-4 written out with numpy (the reference of the quick check)."""
    if not (np.all(np.isfinite(q)) and np.all(np.isfinite(kp))):
        return False
    last = safety.last_safe.positions
    return not ((q < safety._low).any() or (q > safety._high).any()
                or (np.abs(q - last) > safety._step).any() or ((kp < 0.0) | (kp > 1.0)).any())


@pytest.mark.parametrize("compiled", [True, False])
def test_quick_check_agrees_with_the_policy_steps_on_random_commands(compiled, monkeypatch):
    """Both paths of the quick check: the compiled gate (where built) and numpy's."""
    if compiled and command_safety._kernels is None:
        pytest.skip("naogait._kernels is not built")
    if not compiled:
        monkeypatch.setattr(command_safety, "_kernels", None)
    rng = np.random.default_rng(11)
    safety = policy()
    last = safety.last_safe.positions
    specials = [np.nan, np.inf, -np.inf, 0.0, -0.0, 1.0, 1e308, -1e308]
    for trial in range(3000):
        q = last + rng.normal(0.0, 0.3, 26) * (trial % 3)
        kp = rng.uniform(-0.05, 1.05, 26) if trial % 4 == 0 else rng.uniform(0.0, 1.0, 26)
        if trial % 5 == 0:  # on the bounds exactly, and special values
            j = rng.integers(26)
            q[j] = rng.choice([LIMITS.lower[j] - 1e-6, LIMITS.upper[j] + 1e-6,
                               last[j] + safety._step[j], last[j] - safety._step[j],
                               *specials])
            kp[rng.integers(26)] = rng.choice([0.0, -0.0, 1.0, np.nan, np.inf])
        q = np.asarray(q, dtype=float)
        assert safety._passes(q, kp, last) is _needs_nothing(safety, q, kp), trial


def test_compiled_gate_declines_what_it_cannot_read():
    if command_safety._kernels is None:
        pytest.skip("naogait._kernels is not built")
    safety = policy()
    gate, last = command_safety._kernels.command_gate, safety.last_safe.positions
    bounds = (safety._gate_low, safety._gate_high)
    assert gate(STANCE, KP, last, *bounds) is True
    assert gate(STANCE[:25], KP, last, *bounds) is None  # lengths that do not match
    assert gate(STANCE.astype(np.float32), KP, last, *bounds) is None
    assert gate(STANCE[::2], KP[::2], last[::2], *bounds) is None  # not contiguous
    assert safety._passes(STANCE.astype(np.float32), KP, last) is True  # numpy decides


def test_non_finite_right_hip_yaw_pitch_is_still_held():
    safety = policy()
    for bad in (np.nan, np.inf, -np.inf):
        q = STANCE.copy()
        q[JOINT_INDEX["RHipYawPitch"]] = bad
        out = safety.filter(JointCommand(positions=q, stiffness=KP))
        assert out.is_finite()
        assert safety.counts.held_non_finite >= 1
