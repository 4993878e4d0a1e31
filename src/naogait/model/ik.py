"""Three-stage leg inverse kinematics of the NAO (thesis 3.6).

The NAO's legs have 11 joints (one HipYawPitch motor drives both hips), while the targets,
the CoM (3), the torso orientation (3) and the swing-sole pose (6), have 12 dimensions. The
thesis drops the torso yaw and splits the problem in three stages, all in the support-sole
frame (origin at the support ankle's projection on the sole, x forward, y left, z up):

1. **Swing-foot yaw** (thesis 3.14): a P-controller on the torso yaw tracks the swing sole's
   yaw, ``TorsoYaw_i = TorsoYaw_(i-1) + k_yaw (WFootYaw_ref - WFootYaw_FK)``, ``k_yaw = 0.5``.
   Turning the torso turns the support leg's HipYawPitch and through it the swing leg, so
   the swing-foot yaw changes about twice as fast as the torso yaw (measured slope 2.0-2.4
   with flat soles and an upright torso): 0.5 is close to a one-step correction. The slope
   grows in deep crouches with a tilted torso (up to about 4, where the fixed gain barely
   converges); the standalone solve therefore measures it and uses ``1 / slope``.
2. **CoM** (thesis 3.15): the support hip point moves by
   ``dSHipPos = (M / M^b) (CoM_ref - CoM_FK)``, with ``M^b`` the mass of everything but the
   support leg, as if the shift moved only the rest of the body.
3. **Geometry** (thesis 3.16-3.49): the closed form of :mod:`naogait.model.ik_geometry`
   places the support hip, the torso orientation (roll and pitch as commanded, yaw from
   stage 1) and the swing sole (position and normal) exactly, or as near as the joint
   limits allow (see :class:`IKStatus`).

``*_FK`` are the forward kinematics of the previous solution. Stages 1 and 2 are
fixed-point iterations: :class:`LegIK` runs one per control cycle, warm-started from the
previous cycle's solution, as the thesis does; :func:`inverse_kinematics` iterates them to
convergence (errata, chapter 3). Both evaluate the forward kinematics of each new solution
with :class:`naogait.model.kinematics.FastLegKinematics` (the upper body is held in a fixed
posture), which gives the residual errors and the next cycle's ``*_FK`` in one pass.
"""

from __future__ import annotations

import enum
import math
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from naogait.errors import InvalidInput, InvalidTarget
from naogait.model.description import NaoDescription
from naogait.model.ik_geometry import GeometricSolution, LegGeometry, solve_legs
from naogait.model.joints import JOINT_INDEX, JOINT_NAMES, LEG_JOINTS, SIDES
from naogait.model.kinematics import FastLegKinematics, joint_vector
from naogait.model.postures import UPPER_BODY_JOINTS, WALKING_COM_HEIGHT, WALKING_UPPER_BODY

__all__ = [
    "IKConfig",
    "IKResult",
    "IKStatus",
    "LegIK",
    "inverse_kinematics",
    "walking_stance",
]

_TWO_PI = 2.0 * math.pi
_SQRT8 = math.sqrt(8.0)

#: Slices of the left and right leg joints (hip to ankle) in NAOqi order.
_LEFT_LEG = slice(JOINT_INDEX["LHipYawPitch"], JOINT_INDEX["LAnkleRoll"] + 1)
_RIGHT_LEG = slice(JOINT_INDEX["RHipYawPitch"], JOINT_INDEX["RAnkleRoll"] + 1)

#: Tolerance for the orthonormality check of a standalone swing-sole target [-].
_ROTATION_CHECK_TOLERANCE = 1e-6


class IKStatus(enum.Enum):
    """Outcome of an inverse-kinematics solve.

    Attributes:
        OK: Targets reached within the joint limits (residuals in the result).
        JOINT_LIMIT: At least one joint was clamped to a limit (``limited_joints``); the
            pose is the closest the clamped chain reaches, residuals say by how much.
        UNREACHABLE: A hip-to-ankle distance was beyond the leg's reach (or below its
            folded length): the leg is straightened (folded) towards the target; joints
            may also be at limits.
        NOT_CONVERGED: Standalone only: the iteration stopped at ``max_iterations`` with a
            CoM or swing-yaw error above the tolerance.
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
        tolerance: Standalone stop criterion: CoM error [m] and swing-yaw error [rad] both
            below this. 1e-7 is far below the servo resolution (about 1e-3 rad).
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


@dataclass(frozen=True)
class IKResult:
    """Joint angles and how well they reach the targets (support-sole frame, SI units).

    Attributes:
        q_vector: All 26 joints in NAOqi order [rad] (hands 0..1), (26,), read-only; upper
            body from the posture, ``RHipYawPitch == LHipYawPitch``.
        status: :class:`IKStatus`.
        limited_joints: NAOqi names of the joints held at a limit.
        support: The support foot of the solve.
        torso_yaw: Torso yaw reached (stage 1) [rad].
        com_error: ``|CoM - CoM_ref|`` [m].
        swing_position_error: ``|p_swing - p_ref|`` [m].
        swing_orientation_error: Rotation angle between reached and target swing sole [rad].
        swing_yaw_error: Stage-1 error, target minus reached swing-sole yaw [rad].
        torso_roll_error: ``|roll - roll_ref|`` of the torso [rad].
        torso_pitch_error: ``|pitch - pitch_ref|`` of the torso [rad].
        iterations: Stage 1-3 iterations run for this result.
        detail: Human-readable notes on limits, reach and fallbacks ("" when OK).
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
        return _pose_from(self.reached[3:12], self.reached[12:15])

    @property
    def ok(self) -> bool:
        """True when the status is :attr:`IKStatus.OK`."""
        return self.status is IKStatus.OK


class _Targets:
    """Parsed targets in the support-sole frame (internal, built once per call)."""

    __slots__ = ("ankle", "com", "normal", "pitch", "position", "raw_com", "raw_position",
                 "roll", "rotation", "support", "yaw")

    def __init__(self, support: str, com: tuple[float, float, float],
                 position: tuple[float, float, float], rotation: tuple[float, ...],
                 ankle: tuple[float, float, float], normal: tuple[float, float, float],
                 yaw: float, roll: float, pitch: float, raw_com: tuple[float, float, float],
                 raw_position: tuple[float, float, float]) -> None:
        self.support = support            # "left" | "right"
        self.com = com                    # CoM_ref (clipped) [m]
        self.position = position          # swing-sole position (clipped) [m]
        self.rotation = rotation          # swing-sole rotation, row-major 9-tuple
        self.ankle = ankle                # swing ankle = position + FH * normal [m]
        self.normal = normal              # swing-sole z axis (unit)
        self.yaw = yaw                    # swing-sole yaw [rad]
        self.roll = roll                  # torso roll [rad]
        self.pitch = pitch                # torso pitch [rad]
        self.raw_com = raw_com            # CoM_ref as given [m]
        self.raw_position = raw_position  # swing-sole position as given [m]


def _wrap(angle: float) -> float:
    """Angle wrapped to [-pi, pi) [rad]."""
    return (angle + math.pi) % _TWO_PI - math.pi


def _rpy_rows(roll: float, pitch: float, yaw: float) -> tuple[float, ...]:
    """``Rz(yaw) Ry(pitch) Rx(roll)`` as a row-major 9-tuple (thesis 3.8-3.10)."""
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    return (cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr,
            sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr,
            -sp, cp * sr, cp * cr)  # fmt: skip


def _upper_body_vector(upper_body: Mapping[str, float] | None) -> np.ndarray:
    """(26,) NAOqi vector with the upper-body posture and zero legs.

    Missing upper-body joints take their :data:`WALKING_UPPER_BODY` value.

    Raises:
        InvalidInput: a leg joint or an unknown name, or a non-finite angle.
    """
    posture = dict(WALKING_UPPER_BODY)
    if upper_body is not None:
        if not isinstance(upper_body, Mapping):
            raise InvalidInput(
                f"upper_body must be a mapping joint name -> rad, got {type(upper_body)!r}")
        for name, value in upper_body.items():
            if name not in UPPER_BODY_JOINTS:
                raise InvalidInput(
                    f"upper_body: {name!r} is not an upper-body joint (legs come from the IK)")
            try:
                angle = float(value)
            except (TypeError, ValueError) as exc:
                raise InvalidInput(f"upper_body[{name!r}] must be a number, got {value!r}") \
                    from exc
            if not math.isfinite(angle):
                raise InvalidInput(f"upper_body[{name!r}] must be finite [rad], got {angle!r}")
            posture[name] = angle
    out = np.zeros(len(JOINT_NAMES))
    for name, value in posture.items():
        out[JOINT_INDEX[name]] = value
    return out


def _solver_parts(model: NaoDescription, upper_q: np.ndarray) -> tuple[FastLegKinematics,
                                                                   LegGeometry]:
    """Fast FK and leg geometry for ``model`` and a posture, cached on the model."""
    key = ("leg_ik_parts", tuple(float(v) for v in upper_q))
    parts = model._cache.get(key)
    if parts is None:
        parts = (FastLegKinematics(model, upper_q), LegGeometry.from_model(model))
        model._cache[key] = parts
    return parts


class LegIK:
    """Per-cycle three-stage leg IK with warm start (thesis 3.6).

    Each :meth:`step` runs stages 1 and 2 once from the forward kinematics of the previous
    solution, then the analytic stage 3, then the forward kinematics of the new solution
    (residuals, and the next step's starting point). A change of support foot between steps
    is handled by expressing the previous solution in the new support-sole frame: the joint
    angles are stored per side, not per role, so the next step starts from the same body
    pose. :meth:`solve` iterates to convergence.

    Args:
        model: The NAO model.
        upper_body: Head and arm angles held fixed [rad]; missing joints take their
            :data:`naogait.model.postures.WALKING_UPPER_BODY` value; ``None`` is that
            posture.
        config: Tunables (:class:`IKConfig`).

    Raises:
        InvalidInput: bad ``upper_body`` (leg joint, unknown name, non-finite angle).

    Example:
        >>> ik = LegIK(NaoModel.default())
        >>> result = ik.step("left", com, swing_sole, torso_rp=(0.0, 0.0))  # doctest: +SKIP
    """

    def __init__(self, model: NaoDescription, upper_body: Mapping[str, float] | None = None,
                 config: IKConfig | None = None) -> None:
        self.model = model
        self.config = config if config is not None else IKConfig()
        upper_q = _upper_body_vector(upper_body)
        self._upper_list: list[float] = upper_q.tolist()
        self._fk_model, self._geo = _solver_parts(model, upper_q)
        if self.config.com_gain is None:
            self._com_gain = {side: self._fk_model.total_mass
                              / (self._fk_model.total_mass - self._fk_model.leg_mass[side])
                              for side in SIDES}  # fmt: skip
        else:
            self._com_gain = {side: float(self.config.com_gain) for side in SIDES}
        self._leg_index = {side: [JOINT_INDEX[n] for n in LEG_JOINTS[side]] for side in SIDES}
        self._q: dict[str, tuple[float, ...]] = {}
        self._fk: tuple = ()
        self._view: tuple | None = None
        self.reset()

    # ------------------------------------------------------------------ state
    def reset(self, q: Mapping[str, float] | np.ndarray | None = None) -> None:
        """Forget the previous solution; start the next step from ``q`` or the seed pose.

        Args:
            q: Joint angles (mapping or (26,) NAOqi vector, see
                :func:`naogait.model.kinematics.joint_vector`); only the leg angles are
                used. ``None`` uses ``config.seed_leg_angles`` for both legs.

        Raises:
            InvalidInput: malformed ``q``.
        """
        if q is None:
            seed = tuple(float(v) for v in self.config.seed_leg_angles)
            left = seed
            right = (seed[0], -seed[1], seed[2], seed[3], seed[4], -seed[5])
        else:
            qv = joint_vector(q)
            left = tuple(float(qv[i]) for i in self._leg_index["left"])
            right = tuple(float(qv[i]) for i in self._leg_index["right"])
            right = (left[0], *right[1:])
        self._set_state(left, right)

    @property
    def q_vector(self) -> np.ndarray:
        """Current solution (the next step's starting point), (26,) NAOqi order [rad]."""
        return np.array(self._full_q())

    def _set_state(self, left: tuple[float, ...], right: tuple[float, ...]) -> None:
        self._q = {"left": left, "right": right}
        self._fk = self._fk_model.com_and_soles(left, right)
        self._view = None

    def _full_q(self) -> list[float]:
        out = list(self._upper_list)
        out[_LEFT_LEG] = self._q["left"]
        out[_RIGHT_LEG] = self._q["right"]
        return out

    def _support_view(self, support: str) -> tuple:
        """FK of the current solution in ``support``'s sole frame.

        Returns ``(com, hip, torso_rotation, swing_rotation, swing_position)``.
        """
        view = self._view
        if view is not None and view[0] == support:
            return view[1]
        com_t, rl, pl, rr, pr = self._fk
        if support == "left":
            rs, ps, rw, pw = rl, pl, rr, pr
        else:
            rs, ps, rw, pw = rr, pr, rl, pl
        s00, s01, s02, s10, s11, s12, s20, s21, s22 = rs
        px, py, pz = ps

        def to_support(v: tuple[float, float, float]) -> tuple[float, float, float]:
            x, y, z = v[0] - px, v[1] - py, v[2] - pz
            return (s00 * x + s10 * y + s20 * z, s01 * x + s11 * y + s21 * z,
                    s02 * x + s12 * y + s22 * z)  # fmt: skip

        w00, w01, w02, w10, w11, w12, w20, w21, w22 = rw
        swing_rot = (
            s00 * w00 + s10 * w10 + s20 * w20, s00 * w01 + s10 * w11 + s20 * w21,
            s00 * w02 + s10 * w12 + s20 * w22,
            s01 * w00 + s11 * w10 + s21 * w20, s01 * w01 + s11 * w11 + s21 * w21,
            s01 * w02 + s11 * w12 + s21 * w22,
            s02 * w00 + s12 * w10 + s22 * w20, s02 * w01 + s12 * w11 + s22 * w21,
            s02 * w02 + s12 * w12 + s22 * w22,
        )  # fmt: skip
        out = (to_support(com_t), to_support(self._geo.hip_in_torso[support]),
               (s00, s10, s20, s01, s11, s21, s02, s12, s22), swing_rot, to_support(pw))
        self._view = (support, out)
        return out

    # ------------------------------------------------------------------ one iteration
    def _newton_yaw_gain(self, tgt: _Targets) -> float:
        """Stage-1 gain ``1 / (d swing yaw / d torso yaw)`` at the current solution.

        The slope is a central difference over two stage-3 solves with the torso yaw moved by
        ``+-config.yaw_slope_step`` (hip and swing targets as in the current solution). The
        thesis' gain of 0.5 assumes a slope of 2, true near the walking stance; in deep
        crouches the slope reaches about 4 and the fixed gain converges slowly. The gain is
        kept within ``config.yaw_gain_range``.
        """
        support = tgt.support
        _, hip_s, torso_rot, _, _ = self._support_view(support)
        torso_yaw = math.atan2(torso_rot[3], torso_rot[0])
        h = self.config.yaw_slope_step
        yaws = []
        for yaw in (torso_yaw - h, torso_yaw + h):
            sol = solve_legs(self._geo, support, hip_s, _rpy_rows(tgt.roll, tgt.pitch, yaw),
                             tgt.ankle, tgt.normal)  # fmt: skip
            q_left, q_right = ((sol.q_support, sol.q_swing) if support == "left"
                               else (sol.q_swing, sol.q_support))  # fmt: skip
            _, rl, _, rr, _ = self._fk_model.com_and_soles(q_left, q_right)
            rs, rw = (rl, rr) if support == "left" else (rr, rl)
            # Swing-sole yaw in the support frame: atan2 of (Rs^T Rw)[1, 0] and [0, 0].
            m10 = rs[1] * rw[0] + rs[4] * rw[3] + rs[7] * rw[6]
            m00 = rs[0] * rw[0] + rs[3] * rw[3] + rs[6] * rw[6]
            yaws.append(math.atan2(m10, m00))
        slope = _wrap(yaws[1] - yaws[0]) / (2.0 * h)
        lo, hi = self.config.yaw_gain_range
        if not slope > 0.0:  # at a limit the yaw does not respond: keep the thesis gain
            return self.config.yaw_gain
        return min(hi, max(lo, 1.0 / slope))

    def _iterate(self, tgt: _Targets, yaw_gain: float | None = None) -> GeometricSolution:
        """Stages 1 and 2 from the FK of the current solution, then stage 3."""
        support = tgt.support
        com_s, hip_s, torso_rot, swing_rot, _ = self._support_view(support)
        # Stage 1 (thesis 3.14): torso yaw tracks the swing-foot yaw.
        torso_yaw = math.atan2(torso_rot[3], torso_rot[0])
        yaw_error = _wrap(tgt.yaw - math.atan2(swing_rot[3], swing_rot[0]))
        gain = self.config.yaw_gain if yaw_gain is None else yaw_gain
        torso_yaw = torso_yaw + gain * yaw_error
        # Stage 2 (thesis 3.15): the support hip moves by (M / M^b) (CoM_ref - CoM_FK).
        g = self._com_gain[support]
        hip = (hip_s[0] + g * (tgt.com[0] - com_s[0]), hip_s[1] + g * (tgt.com[1] - com_s[1]),
               hip_s[2] + g * (tgt.com[2] - com_s[2]))  # fmt: skip
        # Stage 3 (thesis 3.16-3.49).
        sol = solve_legs(self._geo, support, hip, _rpy_rows(tgt.roll, tgt.pitch, torso_yaw),
                         tgt.ankle, tgt.normal)  # fmt: skip
        if support == "left":
            self._set_state(sol.q_support, sol.q_swing)
        else:
            self._set_state(sol.q_swing, sol.q_support)
        return sol

    def _errors(self, tgt: _Targets) -> tuple[float, float]:
        """CoM error [m] and swing-yaw error [rad] of the current solution."""
        com_s, _, _, swing_rot, _ = self._support_view(tgt.support)
        return math.dist(com_s, tgt.com), _wrap(tgt.yaw - math.atan2(swing_rot[3], swing_rot[0]))

    # ------------------------------------------------------------------ public
    def step(self, support: str, com: np.ndarray, swing_sole: np.ndarray,
             torso_rp: tuple[float, float] | np.ndarray = (0.0, 0.0)) -> IKResult:
        """One IK iteration for this control cycle, warm-started from the previous one.

        Args:
            support: ``"left"`` or ``"right"``.
            com: CoM target in the support-sole frame [m], (3,).
            swing_sole: Swing-sole target pose in the support-sole frame, 4x4. Only its z
                axis (normalised) and its yaw are used for the orientation, so a slightly
                non-orthonormal rotation does no harm.
            torso_rp: Torso roll and pitch in the support-sole frame [rad].

        Returns:
            The result. Never raises and never returns NaN: a malformed target (non-finite,
            wrong shape, unknown support) returns the previous solution unchanged with
            status :attr:`IKStatus.HELD_PREVIOUS` and the reason in ``detail``; finite
            targets out of reach return the nearest feasible pose within the joint limits
            (status UNREACHABLE or JOINT_LIMIT). Finite targets beyond
            ``config.max_target_distance`` are clipped to it. The residuals of a held
            result are ``inf`` (there is no valid target to measure against).
        """
        tgt = _parse_targets(support, com, swing_sole, torso_rp, self._geo.foot_height,
                             self.config.max_target_distance)  # fmt: skip
        if isinstance(tgt, str):
            return self._held(support, tgt)
        saved = (self._q["left"], self._q["right"])
        sol = self._iterate(tgt)
        for _ in range(self.config.cycle_iterations - 1):
            sol = self._iterate(tgt)
        if not all(map(math.isfinite, self._q["left"] + self._q["right"])):
            self._set_state(*saved)  # last guard: keep NaN away from the motors
            return self._held(support, "solution was not finite")
        return self._result(tgt, sol, iterations=max(1, self.config.cycle_iterations),
                            standalone=False)

    def solve(self, support: str, com: np.ndarray, swing_sole: np.ndarray,
              torso_rp: tuple[float, float] | np.ndarray = (0.0, 0.0), *,
              max_iterations: int | None = None, tolerance: float | None = None) -> IKResult:
        """Iterate stages 1-3 to convergence from the current solution (see :meth:`step`).

        Stage 1 uses the gain ``1 / (d swing yaw / d torso yaw)`` measured at each iterate
        (a Newton step on the yaw) instead of the thesis' fixed 0.5, so the yaw converges in
        a few iterations even where the fixed gain converges slowly (deep crouches).
        Stops when the CoM error [m] and the swing-yaw error [rad] are both below
        ``tolerance``, when no leg angle moves by more than ``config.stall_tolerance``, or
        after ``max_iterations``.

        Raises:
            InvalidInput: unknown ``support``, bad ``max_iterations`` or ``tolerance``.
            InvalidTarget: ``com``, ``swing_sole`` or ``torso_rp`` non-finite or mis-shaped,
                or the swing-sole rotation not orthonormal.
        """
        max_it = self.config.max_iterations if max_iterations is None else max_iterations
        tol = self.config.tolerance if tolerance is None else tolerance
        if isinstance(max_it, bool) or not isinstance(max_it, int) or max_it < 1:
            raise InvalidInput(f"max_iterations must be an int >= 1, got {max_it!r}")
        if not (isinstance(tol, (int, float)) and math.isfinite(tol) and tol > 0.0):
            raise InvalidInput(f"tolerance must be a finite number > 0 [m, rad], got {tol!r}")
        tgt = _validated_targets(support, com, swing_sole, torso_rp, self._geo.foot_height,
                                 self.config.max_target_distance)
        stall = self.config.stall_tolerance
        it = 1
        before = self._q["left"] + self._q["right"]
        sol = self._iterate(tgt, self._newton_yaw_gain(tgt))
        while it < max_it:
            com_err, yaw_err = self._errors(tgt)
            after = self._q["left"] + self._q["right"]
            if (com_err <= tol and abs(yaw_err) <= tol) or max(
                    abs(a - b) for a, b in zip(after, before, strict=True)) <= stall:
                break
            before = after
            sol = self._iterate(tgt, self._newton_yaw_gain(tgt) if abs(yaw_err) > tol else None)
            it += 1
        return self._result(tgt, sol, iterations=it, standalone=True, tolerance=tol)

    # ------------------------------------------------------------------ results
    def _held(self, support: object, reason: str) -> IKResult:
        """The previous solution unchanged; residuals are ``inf`` (no valid target)."""
        side = support if support in SIDES else "left"
        com_s, _, torso_rot, swing_rot, swing_pos = self._support_view(side)  # type: ignore[arg-type]
        unknown = math.inf
        return IKResult(
            _readonly(np.array(self._full_q())), IKStatus.HELD_PREVIOUS, (), side,  # type: ignore[arg-type]
            math.atan2(torso_rot[3], torso_rot[0]), unknown, unknown, unknown, unknown,
            unknown, unknown, 0, f"target refused, previous solution held: {reason}",
            com_s + swing_rot + swing_pos)

    def _result(self, tgt: _Targets, sol: GeometricSolution, iterations: int,
                standalone: bool, tolerance: float = 0.0) -> IKResult:
        com_s, _, torso_rot, swing_rot, swing_pos = self._support_view(tgt.support)
        # math.dist: overflow-safe Euclidean distance (huge finite targets give inf, no error).
        com_err = math.dist(com_s, tgt.raw_com)
        pos_err = math.dist(swing_pos, tgt.raw_position)
        frob = math.dist(swing_rot, tgt.rotation)
        rot_err = 2.0 * math.asin(min(1.0, frob / _SQRT8))
        yaw_err = _wrap(tgt.yaw - math.atan2(swing_rot[3], swing_rot[0]))
        pitch = math.asin(max(-1.0, min(1.0, -torso_rot[6])))
        roll = math.atan2(torso_rot[7], torso_rot[8])
        roll_err = abs(_wrap(roll - tgt.roll))
        pitch_err = abs(pitch - tgt.pitch)
        notes = list(sol.unreachable)
        if sol.unreachable:
            status = IKStatus.UNREACHABLE
        elif sol.limited_joints:
            status = IKStatus.JOINT_LIMIT
        elif standalone and (com_err > tolerance or abs(yaw_err) > tolerance):
            status = IKStatus.NOT_CONVERGED
            notes.append(f"not converged after {iterations} iterations")
        else:
            status = IKStatus.OK
        if sol.limited_joints:
            notes.append("at limit: " + ", ".join(sol.limited_joints))
        if status is not IKStatus.OK:
            notes.append(f"residual: CoM {com_err * 1e3:.2f} mm, swing sole "
                         f"{pos_err * 1e3:.2f} mm / {math.degrees(rot_err):.2f} deg, torso "
                         f"roll {math.degrees(roll_err):.2f} deg, pitch "
                         f"{math.degrees(pitch_err):.2f} deg")  # fmt: skip
        return IKResult(
            _readonly(np.array(self._full_q())), status, sol.limited_joints, tgt.support,
            math.atan2(torso_rot[3], torso_rot[0]), com_err, pos_err, rot_err, yaw_err,
            roll_err, pitch_err, iterations, "; ".join(notes), com_s + swing_rot + swing_pos)


def _readonly(arr: np.ndarray) -> np.ndarray:
    arr.setflags(write=False)
    return arr


def _pose_from(rotation: tuple[float, ...], position: tuple[float, ...]) -> np.ndarray:
    r, p = rotation, position
    return np.array([r[0], r[1], r[2], p[0], r[3], r[4], r[5], p[1], r[6], r[7], r[8], p[2],
                     0.0, 0.0, 0.0, 1.0]).reshape(4, 4)


def _targets_from_floats(support: str, com: list[float], pose: list[list[float]],
                         rp: list[float], foot_height: float, clip: float) -> _Targets:
    row0, row1, row2 = pose[0], pose[1], pose[2]
    nx, ny, nz = row0[2], row1[2], row2[2]
    norm = math.sqrt(nx * nx + ny * ny + nz * nz)
    if norm > 1e-9 and norm < math.inf:
        nx, ny, nz = nx / norm, ny / norm, nz / norm
    else:  # degenerate rotation: keep the sole flat
        nx, ny, nz = 0.0, 0.0, 1.0
    cx, cy, cz = com[0], com[1], com[2]
    px, py, pz = row0[3], row1[3], row2[3]
    lo = -clip
    c = (lo if cx < lo else (clip if cx > clip else cx),
         lo if cy < lo else (clip if cy > clip else cy),
         lo if cz < lo else (clip if cz > clip else cz))
    p = (lo if px < lo else (clip if px > clip else px),
         lo if py < lo else (clip if py > clip else py),
         lo if pz < lo else (clip if pz > clip else pz))
    return _Targets(
        support, c, p, (row0[0], row0[1], row0[2], row1[0], row1[1], row1[2],
                        row2[0], row2[1], row2[2]),
        (p[0] + foot_height * nx, p[1] + foot_height * ny, p[2] + foot_height * nz),
        (nx, ny, nz), math.atan2(row1[0], row0[0]), rp[0], rp[1], (cx, cy, cz), (px, py, pz))


def _parse_targets(support: object, com: object, swing_sole: object, torso_rp: object,
                   foot_height: float, clip: float) -> _Targets | str:
    """Per-cycle target parsing: a :class:`_Targets`, or the reason it was refused."""
    if not isinstance(support, str) or (support != "left" and support != "right"):
        return f"support must be 'left' or 'right', got {support!r}"
    try:
        c = np.asarray(com, dtype=float)
        t = np.asarray(swing_sole, dtype=float)
        rp = np.asarray(torso_rp, dtype=float)
    except Exception as exc:  # whatever the object is, the control cycle must not raise
        return f"targets must be numbers ({type(exc).__name__}: {exc})"
    if c.shape != (3,) or t.shape != (4, 4) or rp.shape != (2,):
        return (f"shapes must be com (3,), swing_sole (4, 4), torso_rp (2,); got "
                f"{c.shape}, {t.shape}, {rp.shape}")  # fmt: skip
    cl, tl, rpl = c.tolist(), t.tolist(), rp.tolist()
    isfinite = math.isfinite
    if not (all(map(isfinite, cl)) and all(map(isfinite, rpl)) and all(map(isfinite, tl[0]))
            and all(map(isfinite, tl[1])) and all(map(isfinite, tl[2]))):
        return "targets must be finite"
    return _targets_from_floats(support, cl, tl, rpl, foot_height, clip)  # type: ignore[arg-type]


def _validated_targets(support: object, com: object, swing_sole: object, torso_rp: object,
                       foot_height: float, clip: float) -> _Targets:
    """Standalone target checks; raises instead of falling back."""
    if support not in SIDES:
        raise InvalidInput(f"support must be 'left' or 'right', got {support!r}")
    arrays = {}
    for name, value, shape, unit in (("com", com, (3,), "m"),
                                     ("swing_sole", swing_sole, (4, 4), "4x4 pose"),
                                     ("torso_rp", torso_rp, (2,), "rad")):  # fmt: skip
        try:
            arr = np.asarray(value, dtype=float)
        except (TypeError, ValueError) as exc:
            raise InvalidTarget(f"{name} must be numbers [{unit}], got {value!r}") from exc
        if arr.shape != shape:
            raise InvalidTarget(f"{name} must have shape {shape} [{unit}], got {arr.shape}")
        if not np.all(np.isfinite(arr)):
            raise InvalidTarget(f"{name} must be finite [{unit}], got {arr.tolist()}")
        arrays[name] = arr
    t = arrays["swing_sole"]
    r = t[:3, :3]
    if (np.max(np.abs(r.T @ r - np.eye(3))) > _ROTATION_CHECK_TOLERANCE
            or np.linalg.det(r) <= 0.0
            or np.max(np.abs(t[3] - (0.0, 0.0, 0.0, 1.0))) > _ROTATION_CHECK_TOLERANCE):
        raise InvalidTarget(
            f"swing_sole must be a rigid 4x4 pose (orthonormal rotation, last row 0 0 0 1), "
            f"got {t.tolist()}")
    return _targets_from_floats(support, arrays["com"].tolist(), t.tolist(),  # type: ignore[arg-type]
                                arrays["torso_rp"].tolist(), foot_height, clip)


def inverse_kinematics(model: NaoDescription, support: str, com: np.ndarray,
                       swing_sole: np.ndarray,
                       torso_rp: tuple[float, float] | np.ndarray = (0.0, 0.0), *,
                       upper_body: Mapping[str, float] | None = None,
                       max_iterations: int | None = None, tolerance: float | None = None,
                       config: IKConfig | None = None,
                       initial_q: Mapping[str, float] | np.ndarray | None = None) -> IKResult:
    """Three-stage leg IK iterated to convergence (thesis 3.6; errata, chapter 3).

    Args:
        model: The NAO model.
        support: ``"left"`` or ``"right"``: the foot on the ground; targets are in its sole
            frame.
        com: CoM target [m], (3,).
        swing_sole: Swing-sole target pose, 4x4 (rigid).
        torso_rp: Torso roll and pitch [rad]; the torso yaw is left to stage 1.
        upper_body: Head and arm posture (see :class:`LegIK`).
        max_iterations: Iteration cap (default ``config.max_iterations``).
        tolerance: Stop when the CoM error [m] and the swing-yaw error [rad] are both below
            this (default ``config.tolerance``).
        config: Tunables (:class:`IKConfig`).
        initial_q: Starting joint angles (default: ``config.seed_leg_angles``).

    Returns:
        :class:`IKResult`; out-of-reach targets give the nearest feasible pose within the
        joint limits and status UNREACHABLE / JOINT_LIMIT with the residuals.

    Raises:
        InvalidInput: unknown ``support``, bad ``upper_body``, ``initial_q``,
            ``max_iterations`` or ``tolerance``.
        InvalidTarget: non-finite or mis-shaped targets, or a non-rigid ``swing_sole``.

    Example:
        >>> model = NaoModel.default()
        >>> sole = pose_from_xyz_rpy([0.02, -0.1, 0.02], [0.0, 0.0, 0.1])  # doctest: +SKIP
        >>> r = inverse_kinematics(model, "left", [0.0, -0.05, 0.26], sole)  # doctest: +SKIP
    """
    ik = LegIK(model, upper_body=upper_body, config=config)
    if initial_q is not None:
        ik.reset(initial_q)
    return ik.solve(support, com, swing_sole, torso_rp, max_iterations=max_iterations,
                    tolerance=tolerance)


def walking_stance(model: NaoDescription, com_height: float = WALKING_COM_HEIGHT,
                   foot_separation: float | None = None, *,
                   upper_body: Mapping[str, float] | None = None) -> dict[str, float]:
    """The standing walking pose: feet side by side, knees bent, CoM over the ankles.

    Both soles are flat on the ground and parallel, ``foot_separation`` apart (ankle to
    ankle); the CoM is ``com_height`` above the soles, over the midpoint between the ankles;
    the torso is upright (roll = pitch = 0; yaw 0 by symmetry). Solved with the left foot as
    support and the right sole as the swing target.

    Args:
        model: The NAO model.
        com_height: CoM height above the soles [m] (default 0.26, thesis Table 4.1).
        foot_separation: Lateral ankle distance [m]; ``None`` is the hip width
            (2 HipOffsetY = 0.1 m), which keeps the legs vertical in the frontal plane.
        upper_body: Head and arm posture (default ``WALKING_UPPER_BODY``).

    Returns:
        All 26 NAOqi joints -> angle [rad].

    Raises:
        InvalidInput: non-finite or non-positive arguments, or a stance the legs cannot
            reach within their limits (the message gives the IK's residuals).
    """
    geo = _solver_parts(model, _upper_body_vector(upper_body))[1]
    if foot_separation is None:
        foot_separation = geo.hip_in_torso["left"][1] - geo.hip_in_torso["right"][1]
    for name, value in (("com_height", com_height), ("foot_separation", foot_separation)):
        if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0.0):
            raise InvalidInput(f"{name} must be a finite number > 0 [m], got {value!r}")
    swing = np.eye(4)
    swing[1, 3] = -float(foot_separation)
    com = np.array([0.0, -0.5 * float(foot_separation), float(com_height)])
    result = inverse_kinematics(model, "left", com, swing, (0.0, 0.0), upper_body=upper_body)
    if result.status is not IKStatus.OK:
        raise InvalidInput(
            f"walking_stance: com_height={com_height} m, foot_separation={foot_separation} m "
            f"is not reachable ({result.status.value}: {result.detail})")
    return dict(result.q)
