"""One command policy at every backend boundary: what a joint command may be when it leaves.

Both backends pass every :class:`~naogait.signals.JointCommand` through a
:class:`CommandSafety` just before it reaches the motors: the simulator in
:meth:`naogait.sim.plant.Plant.apply`, the LoLA client in its safety layer
(:class:`naogait.backends.lola_safety.SafetySupervisor`), on the command it is about to send.
The policy is the one a real robot needs: keep the robot moving on a usable command rather than
freeze it, and never pass a value the motors cannot or must not follow. Per command, in order:

1. **Non-finite** (NaN or inf in any position or stiffness): the whole command is replaced by
   the last safe command (the robot holds). A NaN anywhere means the computation that made the
   command failed, so its finite entries are not trusted either.
2. **Joint limits**: each position outside ``[lower, upper]`` by more than
   :data:`LIMIT_TOLERANCE` is clipped to the limit (the mechanical stop; a motor pushed
   against it only heats). The other joints keep their values: refusing the whole command
   for one joint at its limit would freeze a walking robot for a cycle.
3. **Largest step per cycle**: each position moves at most ``max_step`` from the last safe
   command (below).
4. **Stiffness** is clipped to [0, 1] (NAOqi's range: 0 free, 1 full torque;
   ``shared/nao/servos.md``).

``RHipYawPitch`` is no motor (``LHipYawPitch`` drives both; LoLA has no entry for it), so
steps 2 and 3 leave it alone; a non-finite value there still makes the command unusable.

Largest step. ``max_step = v_max * period + 2 * SERVO_SATURATION_ERROR``, per joint:

- ``v_max`` is the larger of the URDF velocity limit (``JointSpec.max_velocity``) and the V6
  datasheet's no-load joint speed (``motor_V6_datasheet.joint_no_load_speed_derived``), both
  in ``shared/nao/nao_h25_v5.json``: 4.53 rad/s for the hip and ankle rolls and
  HipYawPitch, 6.96 for the leg pitch joints, 8.27 for ShoulderPitch. No NAO joint moves
  faster, so no motion needs a larger step of its target.
- A position servo's target is not where its joint is. The motor board's duty is
  ``u = c (q_cmd - q)``, full at an error of ``1 / c``; the smallest plausible board gain,
  c = 2.5/rad (HULKs' identified 21.1 N m/rad on a pitch joint of 8.5 N m stall torque,
  ``shared/nao/servos.md``, :class:`naogait.sim.gap.ServoConfig`), puts full duty at
  :data:`SERVO_SATURATION_ERROR` = 0.4 rad. Under load the target stands off the joint by
  up to that, and the engine's compliance feed-forward commands the standoff on purpose; it
  reverses within a cycle when the load moves from one leg to the other. Measured on the
  simulated NAO (worn, the identified servos): the engine's HipRoll target steps by
  0.14 rad in one 10 ms cycle at a support exchange, three times the no-load travel, and
  in the last cycle before a fall its KneePitch target steps by 0.77 rad
  (docs/reliability.md).

A step beyond ``max_step`` (0.85 rad for HipRoll at 12 ms, 0.88 for KneePitch) asks nothing
more of the servo than ``max_step`` does: its duty is already full towards the new target.
It only moves where the target ends up, so limiting it changes no torque in that cycle and
keeps a jump (a wrong joint order, a command for another pose, a stale command replaced by a
fresh one far away) from slamming the joint across its range. The limit is wide because the
engine's normal commands need it; a limit of one no-load travel per cycle would alter them
at every support exchange.

Every intervention is counted (:class:`SafetyCounts`) and described
(:attr:`CommandSafety.last_intervention`); a command that needs none is returned as the very
same object, so the policy changes nothing in a normal run (the simulator's reference logs
stay bit-identical).

The reference for step 3 is the last safe command: :meth:`CommandSafety.reset` sets it to the
command in force (the simulator: the pose the servos hold after a reset; LoLA: the measured
pose and stiffness of the first valid packet, since the command LoLA holds is not reported).

Only numpy: the module runs on the robot.
"""

from __future__ import annotations

import functools
import json
from dataclasses import dataclass, fields
from importlib import resources

import numpy as np

from naogait.errors import InvalidInput
from naogait.model.joints import JOINT_INDEX, JOINT_NAMES
from naogait.native import kernels as _kernels
from naogait.signals import N_JOINTS, JointCommand

# The ufunc np.clip ends in, without its Python-level argument handling (same result, NaN
# and signed zeros included). Private on purpose: the public spellings cost more per call on
# these (26,) / (78,) vectors (numpy 2.4: np.clip(..., out=) ~1.6 us more, its wrapper;
# np.minimum(np.maximum(x, lo, out=buf), hi, out=buf) ~0.35 us more, two ufunc calls), and
# this runs once per physics step (servo law) or per cycle (command policy). np.clip is the
# fallback where the private module is absent: the same values.
try:
    from numpy._core.umath import clip as _clip
except ImportError:  # pragma: no cover - another numpy layout
    _clip = np.clip

_copyto, _count_nonzero = np.copyto, np.count_nonzero

#: Slack on the joint limits [rad]: a position clipped exactly to a limit by the engine (or
#: read back through float32 on the wire) is not an intervention.
LIMIT_TOLERANCE = 1e-6
#: Position error at which a NAO servo's duty is full [rad]: 1 / c with the smallest plausible
#: board gain c = 2.5/rad (module docstring).
SERVO_SATURATION_ERROR = 0.4

_HYP_R = JOINT_INDEX["RHipYawPitch"]


@functools.lru_cache(maxsize=1)
def _datasheet_speeds() -> dict[str, float]:
    """The V6 datasheet's no-load joint speeds [rad/s] by joint (0 where absent)."""
    text = resources.files("naogait.model").joinpath("data", "nao_h25_v5.json").read_text()
    out = {}
    for name, joint in json.loads(text)["joints"].items():
        motor = joint.get("motor_V6_datasheet") or {}
        out[name] = float(motor.get("joint_no_load_speed_derived", 0.0))
    return out


def joint_speed_limits(model: object) -> np.ndarray:
    """``v_max`` per joint in NAOqi order [rad/s], (26,) (module docstring).

    Args:
        model: A :class:`~naogait.model.NaoModel` (its ``joints[name].max_velocity``).
    """
    sheet = _datasheet_speeds()
    return np.array([max(float(model.joints[n].max_velocity), sheet.get(n, 0.0))
                     for n in JOINT_NAMES])  # fmt: skip


@dataclass(frozen=True)
class SafetyLimits:
    """The numbers of the policy, NAOqi order.

    Attributes:
        lower: Lower joint limits [rad], (26,).
        upper: Upper joint limits [rad], (26,).
        max_step: Largest change of a position per cycle [rad], (26,).
    """

    lower: np.ndarray
    upper: np.ndarray
    max_step: np.ndarray

    def __post_init__(self) -> None:
        for name in ("lower", "upper", "max_step"):
            arr = np.array(getattr(self, name), dtype=float)
            if arr.shape != (N_JOINTS,) or not np.all(np.isfinite(arr)):
                raise InvalidInput(f"SafetyLimits.{name} must be {N_JOINTS} finite numbers, "
                                   f"got {getattr(self, name)!r}")
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)
        if np.any(self.lower > self.upper) or np.any(self.max_step <= 0.0):
            raise InvalidInput("SafetyLimits needs lower <= upper and max_step > 0 per joint")

    @classmethod
    def for_model(cls, model: object, period: float, lower: np.ndarray | None = None,
                  upper: np.ndarray | None = None) -> SafetyLimits:
        """The policy for ``model`` at the control ``period`` [s].

        Args:
            model: A :class:`~naogait.model.NaoModel`: joint limits and velocity limits.
            period: Control cycle [s]: 0.012 on LoLA, the simulation's period in the simulator.
            lower: Lower limits to use instead of the model's [rad] (the simulator passes
                those of the plant it built), (26,).
            upper: Upper limits likewise [rad], (26,).
        """
        if not (isinstance(period, int | float) and 0.0 < period < 1.0):
            raise InvalidInput(f"period must be a number in (0, 1) [s], got {period!r}")
        model_lower, model_upper = model.joint_limits()
        return cls(lower=model_lower if lower is None else lower,
                   upper=model_upper if upper is None else upper,
                   max_step=(joint_speed_limits(model) * float(period)
                             + 2.0 * SERVO_SATURATION_ERROR))


@dataclass
class SafetyCounts:
    """What the policy did since it was made (never reset: a run's totals).

    Attributes:
        commands: Commands filtered.
        altered: Commands changed in any way.
        held_non_finite: Commands with a non-finite value, replaced by the last safe one.
        limit_clips: Joint positions clipped to the joint limits (one per joint and cycle).
        step_clips: Joint positions whose change from the last safe command was limited.
        stiffness_clips: Stiffness values clipped to [0, 1].
    """

    commands: int = 0
    altered: int = 0
    held_non_finite: int = 0
    limit_clips: int = 0
    step_clips: int = 0
    stiffness_clips: int = 0

    def as_dict(self) -> dict[str, int]:
        """The counters as a JSON-friendly mapping."""
        return {f.name: int(getattr(self, f.name)) for f in fields(self)}


class CommandSafety:
    """The policy of the module docstring, with the last safe command as its state.

    Call :meth:`reset` with the command in force, then :meth:`filter` once per cycle on the
    command about to be sent.
    """

    def __init__(self, limits: SafetyLimits) -> None:
        """Create the policy; the reference is unset until :meth:`reset`.

        Args:
            limits: Joint limits and largest steps.
        """
        self.limits = limits
        self.counts = SafetyCounts()
        self.last_intervention = ""
        motor = np.ones(N_JOINTS, dtype=bool)
        motor[_HYP_R] = False
        self._motor = motor
        self._low = np.where(motor, limits.lower - LIMIT_TOLERANCE, -np.inf)
        self._high = np.where(motor, limits.upper + LIMIT_TOLERANCE, np.inf)
        self._step = np.where(motor, limits.max_step, np.inf)
        self._last: JointCommand | None = None
        # The quick check of filter(): v = [q, q - q_last, kp] lies in [gate_low, gate_high]
        # exactly when the command is finite and needs nothing (steps 1-4); the unbounded
        # RHipYawPitch entries are bounded by the largest float, so that only a non-finite
        # value falls outside.
        big = np.finfo(float).max
        self._gate_low = np.concatenate([np.maximum(self._low, -big),
                                         np.maximum(-self._step, -big), np.zeros(N_JOINTS)])
        self._gate_high = np.concatenate([np.minimum(self._high, big),
                                          np.minimum(self._step, big), np.ones(N_JOINTS)])
        self._gate = np.empty(3 * N_JOINTS)
        # the gate's three parts, views made once
        self._gate_q = self._gate[:N_JOINTS]
        self._gate_step = self._gate[N_JOINTS:2 * N_JOINTS]
        self._gate_kp = self._gate[2 * N_JOINTS:]
        self._gate_clipped = np.empty(3 * N_JOINTS)
        self._gate_moved = np.empty(3 * N_JOINTS, dtype=bool)

    @property
    def last_safe(self) -> JointCommand | None:
        """The last command :meth:`filter` returned (or the reference), None before any."""
        return self._last

    def reset(self, positions: np.ndarray, stiffness: np.ndarray) -> None:
        """Take ``positions`` [rad] and ``stiffness`` (26,) as the command in force.

        Non-finite entries become the middle of the joint range and stiffness 0; positions are
        clipped to the limits. The counters are kept.
        """
        q = np.array(positions, dtype=float).reshape(N_JOINTS)
        kp = np.array(stiffness, dtype=float).reshape(N_JOINTS)
        mid = 0.5 * (self.limits.lower + self.limits.upper)
        q = np.clip(np.where(np.isfinite(q), q, mid), self.limits.lower, self.limits.upper)
        kp = np.clip(np.where(np.isfinite(kp), kp, 0.0), 0.0, 1.0)
        self._last = JointCommand(positions=q, stiffness=kp)

    def screen(self, command: JointCommand) -> bool:
        """True if ``command`` is finite; else count it as held (step 1) and return False.

        For a caller that keeps its own last command (the LoLA safety layer, which holds and
        counts a non-finite engine command as a stale frame) and must not use this one.
        """
        if command.is_finite():
            return True
        self.counts.held_non_finite += 1
        self.counts.altered += 1
        self.last_intervention = f"non-finite values for {', '.join(_non_finite(command))}: held"
        return False

    def filter(self, command: JointCommand) -> JointCommand:
        """The command to send instead of ``command`` (the same object if it needs nothing).

        Raises:
            InvalidInput: Called before :meth:`reset`.
        """
        last = self._last
        if last is None:
            raise InvalidInput("CommandSafety.filter needs a reference: call reset() first")
        counts = self.counts
        counts.commands += 1
        if self._passes(command.positions, command.stiffness, last.positions):
            self._last = command
            return command
        if not command.is_finite():
            counts.held_non_finite += 1
            counts.altered += 1
            self.last_intervention = (f"non-finite values for "
                                      f"{', '.join(_non_finite(command))}: held")
            held = JointCommand(positions=last.positions, stiffness=last.stiffness,
                                state=command.state)
            self._last = held
            return held
        q, kp = command.positions, command.stiffness
        out_low, out_high = q < self._low, q > self._high
        step = self._step
        delta = q - last.positions
        # the tolerance never lets a step through: |delta| is checked against the clipped value
        far = np.abs(delta) > step
        bad_kp = (kp < 0.0) | (kp > 1.0)
        if not (out_low.any() or out_high.any() or far.any() or bad_kp.any()):
            self._last = command
            return command
        notes = []
        limits = self.limits
        clipped = np.where(out_low, limits.lower, np.where(out_high, limits.upper, q))
        n_limit = int(out_low.sum() + out_high.sum())
        if n_limit:
            notes.append("clipped to joint limits: " + _joints(out_low | out_high, q))
        delta = clipped - last.positions
        far = np.abs(delta) > step
        safe_q = np.where(far, last.positions + np.clip(delta, -step, step), clipped)
        n_step = int(far.sum())
        if n_step:
            notes.append("step limited: " + _joints(far, delta))
        n_kp = int(bad_kp.sum())
        safe_kp = np.clip(kp, 0.0, 1.0) if n_kp else kp
        if n_kp:
            notes.append("stiffness clipped to [0, 1]: " + _joints(bad_kp, kp))
        counts.limit_clips += n_limit
        counts.step_clips += n_step
        counts.stiffness_clips += n_kp
        counts.altered += 1
        self.last_intervention = "; ".join(notes)
        safe = JointCommand(positions=safe_q, stiffness=safe_kp, state=command.state)
        self._last = safe
        return safe

    def _passes(self, q: np.ndarray, kp: np.ndarray, last_q: np.ndarray) -> bool:
        """True if positions ``q`` and stiffness ``kp`` are finite and need no step of the policy.

        ``v = [q, q - last_q, kp]`` equals ``clip(v, gate_low, gate_high)`` exactly when every
        entry is inside its bounds: ``low <= q <= high`` (step 2), ``|q - last_q| <= max_step``
        (step 3), ``0 <= kp <= 1`` (step 4); a NaN or an infinity is outside (step 1).
        """
        if _kernels is not None:  # the same test, compiled (naogait.native)
            passes = _kernels.command_gate(q, kp, last_q, self._gate_low, self._gate_high)
            if passes is not None:
                return passes
        v, clipped, moved = self._gate, self._gate_clipped, self._gate_moved
        _copyto(self._gate_q, q)
        np.subtract(q, last_q, out=self._gate_step)
        _copyto(self._gate_kp, kp)
        _clip(v, self._gate_low, self._gate_high, out=clipped)
        np.not_equal(clipped, v, out=moved)
        return not _count_nonzero(moved)  # moved.any(), without its reduction's wrapper


def _non_finite(command: JointCommand) -> list[str]:
    bad = ~(np.isfinite(command.positions) & np.isfinite(command.stiffness))
    return [JOINT_NAMES[i] for i in np.nonzero(bad)[0]]


def _joints(mask: np.ndarray, values: np.ndarray) -> str:
    return ", ".join(f"{JOINT_NAMES[i]}={values[i]:.4f}" for i in np.nonzero(mask)[0])
