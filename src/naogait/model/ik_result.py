"""What the leg IK is tuned with and what it returns: :class:`IKConfig`, :class:`IKResult`.

The solver itself is :mod:`naogait.model.ik` (thesis 3.6); it re-exports these names.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field

import numpy as np

from naogait.errors import InvalidInput
from naogait.model.ik_chain import ChainConfig
from naogait.model.ik_geometry import GeometricSolution
from naogait.model.ik_targets import IKTargets
from naogait.model.joints import JOINT_NAMES
from naogait.records import record_maker

__all__ = ["IKConfig", "IKResult", "IKStatus", "judged_result", "make_result", "pose_from"]

_TWO_PI = 2.0 * math.pi
_SQRT8 = math.sqrt(8.0)


class IKStatus(enum.Enum):
    """Outcome of an inverse-kinematics solve.

    A result is judged by its residuals: every error (CoM, swing-sole position and
    orientation, torso roll and pitch) at most the tolerance (``IKConfig.tolerance``, or the
    standalone ``tolerance`` argument) is OK, whatever limit a joint sits at. The other
    statuses say why a pose misses its target.

    Attributes:
        OK: Targets reached within the joint limits: every error at most the tolerance.
        JOINT_LIMIT: The pose misses the target by more than the tolerance, and a joint had
            to be clipped to its limit (``limited_joints``): the pose is the nearest the
            solver found with the joints within their limits; residuals say by how much.
        UNREACHABLE: The pose misses the target by more than the tolerance, and on its
            final geometry a hip-to-ankle distance is beyond the leg's reach (or below its
            folded length): the leg is straightened (folded) towards the target; joints
            may also be at limits.
        NOT_CONVERGED: Standalone only: the pose misses the target by more than the
            tolerance although no joint is at a limit and the legs reach (a local minimum,
            or the iteration cap).
        HELD_PREVIOUS: Per-cycle only: the target was malformed (non-finite, wrong shape,
            unknown support); the previous solution is returned unchanged.
    """

    OK = "ok"
    JOINT_LIMIT = "joint_limit"
    UNREACHABLE = "unreachable"
    NOT_CONVERGED = "not_converged"
    HELD_PREVIOUS = "held_previous"


@dataclass(frozen=True)
class IKConfig:
    """Tunables of the three-stage IK.

    Attributes:
        yaw_gain: Stage-1 gain on the swing-foot yaw error [-] (thesis 3.14: 0.5).
        com_gain: Stage-2 gain from CoM error to hip shift [-]; ``None`` uses ``M / M^b``
            (thesis 3.15).
        cycle_iterations: Stage 1-3 iterations per :meth:`LegIK.step` [-]. The thesis
            runs one (its targets move little between 10 ms cycles); each extra one costs
            about 30 us and divides the CoM lag of a fast walk by about 20.
        max_iterations: Iteration cap of a standalone solve [-]; convergence is linear and
            fast (the CoM error drops about 20x per iteration), 50 leaves a wide margin.
        tolerance: What a reached target is [m, rad]: a result is OK when its CoM and
            swing-sole position errors [m] and its swing-sole orientation and torso roll and
            pitch errors [rad] are all at most this (the standalone solve's stop criterion).
            1e-7 is far below the servo resolution (about 1e-3 rad).
        stall_tolerance: A standalone solve also stops when no leg angle moves more than
            this in one iteration [rad] (a limit holds the pose).
        yaw_slope_step: Torso-yaw step of the central difference a standalone solve uses to
            measure d(swing yaw)/d(torso yaw) [rad]; 1e-5 keeps truncation and rounding
            errors near 1e-10.
        yaw_gain_range: Bounds of the standalone stage-1 gain ``1 / slope`` [-] (slopes in
            the walking workspace lie between about 1.5 and 4).
        max_target_distance: CoM and swing-sole targets are clipped to this box around the
            support sole before solving [m] (the leg reaches about 0.25 m); far larger finite
            numbers would overflow the squares of the closed form. Residuals are measured
            against the targets as given.
        seed_leg_angles: Leg angles hip to ankle the solver starts from before any solution
            [rad]: HipYawPitch, HipRoll, HipPitch, KneePitch, AnklePitch, AnkleRoll; a crouch
            with the CoM about 0.27 m above the soles, near the walking workspace.
        chain_fallback: When the three stages of a standalone solve miss the target, solve
            it again by least squares on the full leg chain within the joint limits
            (:mod:`naogait.model.ik_chain`). ``False`` returns the three stages' pose. The
            per-cycle :meth:`~naogait.model.ik.LegIK.step` never runs it.
        chain: Tunables of that fallback (:class:`~naogait.model.ik_chain.ChainConfig`).
    """

    yaw_gain: float = 0.5
    com_gain: float | None = None
    cycle_iterations: int = 1
    max_iterations: int = 50
    tolerance: float = 1e-7
    stall_tolerance: float = 1e-12
    yaw_slope_step: float = 1e-5
    yaw_gain_range: tuple[float, float] = (0.1, 1.0)
    max_target_distance: float = 1.0
    seed_leg_angles: tuple[float, float, float, float, float, float] = (
        0.0, 0.0, -0.35, 0.7, -0.35, 0.0)  # fmt: skip
    chain_fallback: bool = True
    chain: ChainConfig = field(default_factory=ChainConfig)

    def __post_init__(self) -> None:
        for name in ("yaw_gain", "tolerance", "stall_tolerance", "max_target_distance"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0.0):
                raise InvalidInput(f"IKConfig.{name} must be a finite number >= 0, got {value!r}")
        if self.com_gain is not None and not (
                isinstance(self.com_gain, (int, float)) and math.isfinite(self.com_gain)
                and self.com_gain > 0.0):
            raise InvalidInput(f"IKConfig.com_gain must be None or > 0, got {self.com_gain!r}")
        for name in ("cycle_iterations", "max_iterations"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise InvalidInput(f"IKConfig.{name} must be an int >= 1, got {value!r}")
        seed = self.seed_leg_angles
        if len(seed) != 6 or not all(math.isfinite(float(v)) for v in seed):
            raise InvalidInput(f"IKConfig.seed_leg_angles must be 6 finite angles, got {seed!r}")
        if not isinstance(self.chain_fallback, bool):
            raise InvalidInput(
                f"IKConfig.chain_fallback must be a bool, got {self.chain_fallback!r}")
        if not isinstance(self.chain, ChainConfig):
            raise InvalidInput(f"IKConfig.chain must be a ChainConfig, got {self.chain!r}")


@dataclass(frozen=True, slots=True)
class IKResult:
    """Joint angles and how well they reach the targets (support-sole frame, SI units).

    Attributes:
        q_vector: All 26 joints in NAOqi order [rad] (hands 0..1), (26,), read-only; upper
            body from the posture, ``RHipYawPitch == LHipYawPitch``.
        status: :class:`IKStatus`.
        limited_joints: NAOqi names of the joints clipped to a limit (per cycle and by the
            three stages), or, for a standalone result that misses its target after the
            full-chain fallback, of the joints at a limit in the pose returned.
        support: The support foot of the solve.
        torso_yaw: Torso yaw reached (stage 1) [rad].
        com_error: ``|CoM - CoM_ref|`` [m].
        swing_position_error: ``|p_swing - p_ref|`` [m].
        swing_orientation_error: Rotation angle between reached and target swing sole [rad].
        swing_yaw_error: Stage-1 error, target minus reached swing-sole yaw [rad].
        torso_roll_error: ``|roll - roll_ref|`` of the torso [rad].
        torso_pitch_error: ``|pitch - pitch_ref|`` of the torso [rad].
        iterations: Stage 1-3 iterations run for this result, plus the full-chain fallback's
            least-squares iterations when it ran.
        detail: Human-readable notes on limits, reach and fallbacks ("" when the three
            stages reach the target; a note when the fallback did).
        reached: CoM (3) then swing-sole rotation (9, row-major) and position (3) reached;
            read them as :attr:`com` and :attr:`swing_sole`.
    """

    q_vector: np.ndarray
    status: IKStatus
    limited_joints: tuple[str, ...]
    support: str
    torso_yaw: float
    com_error: float
    swing_position_error: float
    swing_orientation_error: float
    swing_yaw_error: float
    torso_roll_error: float
    torso_pitch_error: float
    iterations: int
    detail: str
    reached: tuple[float, ...] = field(repr=False)

    @property
    def q(self) -> dict[str, float]:
        """All 26 NAOqi joint names -> angle [rad] (a new dict on each access)."""
        return dict(zip(JOINT_NAMES, self.q_vector.tolist(), strict=True))

    @property
    def com(self) -> np.ndarray:
        """CoM reached in the support-sole frame [m], (3,)."""
        return np.array(self.reached[:3])

    @property
    def swing_sole(self) -> np.ndarray:
        """Swing-sole pose reached in the support-sole frame, 4x4."""
        return pose_from(self.reached[3:12], self.reached[12:15])

    @property
    def ok(self) -> bool:
        """True when the status is :attr:`IKStatus.OK`."""
        return self.status is IKStatus.OK


_make_result = record_maker(IKResult)
#: The per-cycle status, read once (an enum member's lookup costs ~0.4 us in Python 3.11).
_OK = IKStatus.OK


def make_result(q_vector: np.ndarray, status: IKStatus, limited_joints: tuple[str, ...],
                support: str, torso_yaw: float, com_error: float, swing_position_error: float,
                swing_orientation_error: float, swing_yaw_error: float,
                torso_roll_error: float, torso_pitch_error: float, iterations: int,
                detail: str, reached: tuple[float, ...]) -> IKResult:
    """An :class:`IKResult`, as ``IKResult(...)`` builds it, for the per-cycle path.

    Made by :func:`naogait.records.record_maker` (the frozen dataclass' ``__init__`` sets each
    of the 14 fields through ``object.__setattr__``). The arguments are trusted (the solver
    builds them).
    """
    return _make_result(q_vector, status, limited_joints, support, torso_yaw, com_error,
                        swing_position_error, swing_orientation_error, swing_yaw_error,
                        torso_roll_error, torso_pitch_error, iterations, detail, reached)


def judged_result(tgt: IKTargets, sol: GeometricSolution, view: tuple, q_vector: np.ndarray,
                  iterations: int, standalone: bool, tolerance: float) -> IKResult:
    """The result of a solution, its status from the residuals.

    OK when the CoM and swing-sole position errors [m] and the swing-sole orientation
    and torso roll and pitch errors [rad] are all at most ``tolerance``; otherwise
    UNREACHABLE if stage 3 found a hip-to-ankle distance out of range, JOINT_LIMIT if
    it clipped a joint, NOT_CONVERGED for a standalone solve, and OK per cycle (where
    the CoM error is the lag of one iteration a cycle behind a moving target).

    Args:
        tgt: The targets.
        sol: The stage-3 solution (what it clamped, what it could not reach).
        view: Forward kinematics of the solution in the support-sole frame,
            ``(com, hip, torso_rotation, swing_rotation, swing_position)`` (row-major
            9-tuples for the rotations).
        q_vector: The solution's 26 angles, read-only (kept by the result).
        iterations: Iterations run for it.
        standalone: A standalone solve (else one per-cycle iteration).
        tolerance: What a reached target is [m, rad].
    """
    com_s, _, torso_rot, swing_rot, swing_pos = view
    dist, atan2, pi = math.dist, math.atan2, math.pi
    # math.dist: overflow-safe Euclidean distance (huge finite targets give inf, no error).
    com_err = dist(com_s, tgt.raw_com)
    pos_err = dist(swing_pos, tgt.raw_position)
    # The clips below are min(1.0, x) and max(-1.0, min(1.0, x)) as comparisons; the wraps
    # wrap angles to [-pi, pi).
    x = dist(swing_rot, tgt.rotation) / _SQRT8
    rot_err = 2.0 * math.asin(x if x < 1.0 else 1.0)
    yaw_err = (tgt.yaw - atan2(swing_rot[3], swing_rot[0]) + pi) % _TWO_PI - pi
    x = -torso_rot[6]
    x = x if x < 1.0 else 1.0
    pitch = math.asin(x if x > -1.0 else -1.0)
    roll = atan2(torso_rot[7], torso_rot[8])
    roll_err = abs((roll - tgt.roll + pi) % _TWO_PI - pi)
    pitch_err = abs(pitch - tgt.pitch)
    if not (standalone or sol.unreachable or sol.limited_joints):
        # Per cycle, nothing clipped: the CoM error is the lag of one iteration a cycle
        # behind a moving target, by design.
        return make_result(q_vector, _OK, (), tgt.support,
                           atan2(torso_rot[3], torso_rot[0]), com_err, pos_err, rot_err,
                           yaw_err, roll_err, pitch_err, iterations, "",
                           com_s + swing_rot + swing_pos)  # fmt: skip
    if max(com_err, pos_err, rot_err, roll_err, pitch_err) <= tolerance:
        status = IKStatus.OK
    elif sol.unreachable:
        status = IKStatus.UNREACHABLE
    elif sol.limited_joints:
        status = IKStatus.JOINT_LIMIT
    else:
        status = IKStatus.NOT_CONVERGED
    detail = ""
    if status is not IKStatus.OK:
        notes = list(sol.unreachable)
        if sol.limited_joints:
            notes.append("at limit: " + ", ".join(sol.limited_joints))
        if status is IKStatus.NOT_CONVERGED:
            notes.append(f"not converged after {iterations} iterations")
        notes.append(f"residual: CoM {com_err * 1e3:.2f} mm, swing sole "
                     f"{pos_err * 1e3:.2f} mm / {math.degrees(rot_err):.2f} deg, torso "
                     f"roll {math.degrees(roll_err):.2f} deg, pitch "
                     f"{math.degrees(pitch_err):.2f} deg")  # fmt: skip
        detail = "; ".join(notes)
    return make_result(q_vector, status, sol.limited_joints, tgt.support,
                       math.atan2(torso_rot[3], torso_rot[0]), com_err, pos_err, rot_err,
                       yaw_err, roll_err, pitch_err, iterations, detail,
                       com_s + swing_rot + swing_pos)  # fmt: skip


def pose_from(rotation: tuple[float, ...], position: tuple[float, ...]) -> np.ndarray:
    """The 4x4 pose of a row-major 9-tuple rotation and a position [m]."""
    r, p = rotation, position
    return np.array([r[0], r[1], r[2], p[0], r[3], r[4], r[5], p[1], r[6], r[7], r[8], p[2],
                     0.0, 0.0, 0.0, 1.0]).reshape(4, 4)
