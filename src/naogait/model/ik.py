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
convergence (errata, chapter 3).

A result is judged by its residuals (:class:`IKStatus`): OK when every error is at most the
tolerance. When the three stages of a standalone solve miss (the closed form's branch needs
a joint past its limit, or the fixed point is slow or reaches a HipYawPitch limit), least
squares on the full leg chain within the limits solves again (:mod:`naogait.model.ik_chain`;
never per cycle). If that misses too, the nearest pose is kept and one more three-stage
iteration from it checks the reach on that final geometry (:meth:`LegIK.solve`).

Both paths evaluate the forward kinematics of each new solution
with :class:`naogait.model.kinematics.FastLegKinematics` (the upper body is held in a fixed
posture), which gives the residual errors and the next cycle's ``*_FK`` in one pass.

The tunables and the result (:class:`IKConfig`, :class:`IKResult`, :class:`IKStatus`) live in
:mod:`naogait.model.ik_result` and are re-exported here; the parsing of the targets is
:mod:`naogait.model.ik_targets`.
"""

from __future__ import annotations

import math
import struct
from collections.abc import Mapping, Sequence
from dataclasses import replace

import numpy as np

from naogait.errors import InvalidInput
from naogait.model.description import NaoDescription
from naogait.model.ik_chain import StartTable, solve_chain
from naogait.model.ik_geometry import (
    FK_SIZES,
    LIMIT_REPORT_TOLERANCE,
    VIEW_SIZES,
    GeometricSolution,
    LegGeometry,
    kernel_setup,
    nested_floats,
    solve_legs,
)
from naogait.model.ik_result import IKConfig, IKResult, IKStatus, judged_result, make_result
from naogait.model.ik_targets import (
    IKTargets,
    cycle_targets,
    upper_body_vector,
    validated_targets,
)
from naogait.model.joints import JOINT_INDEX, LEG_JOINTS, SIDES, other_side
from naogait.model.kinematics import FastLegKinematics, joint_vector
from naogait.model.postures import WALKING_COM_HEIGHT
from naogait.native import kernels as _kernels

__all__ = [
    "IKConfig",
    "IKResult",
    "IKStatus",
    "LegIK",
    "inverse_kinematics",
    "walking_stance",
]

_TWO_PI = 2.0 * math.pi
#: The per-cycle status, read once (an enum member's lookup costs ~0.4 us in Python 3.11).
_OK = IKStatus.OK

#: Slices of the left and right leg joints (hip to ankle) in NAOqi order.
_LEFT_LEG = slice(JOINT_INDEX["LHipYawPitch"], JOINT_INDEX["LAnkleRoll"] + 1)
_RIGHT_LEG = slice(JOINT_INDEX["RHipYawPitch"], JOINT_INDEX["RAnkleRoll"] + 1)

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
        upper_q = upper_body_vector(upper_body)
        self._upper_list: list[float] = upper_q.tolist()
        # The joints before the left leg and after the right leg (NAOqi order: the legs
        # are contiguous, left then right).
        self._head = tuple(self._upper_list[:_LEFT_LEG.start])
        self._tail = tuple(self._upper_list[_RIGHT_LEG.stop:])
        self._fk_model, self._geo = _solver_parts(model, upper_q)
        if self.config.com_gain is None:
            self._com_gain = {side: self._fk_model.total_mass
                              / (self._fk_model.total_mass - self._fk_model.leg_mass[side])
                              for side in SIDES}  # fmt: skip
        else:
            self._com_gain = {side: float(self.config.com_gain) for side in SIDES}
        self._leg_index = {side: [JOINT_INDEX[n] for n in LEG_JOINTS[side]] for side in SIDES}
        self._kernel_setup = kernel_setup(self._fk_model, self._geo, self._com_gain,
                                          self._upper_list)
        self._q: dict[str, tuple[float, ...]] = {}
        self._fk: tuple | bytes = ()  # (the kernel's as packed doubles)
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

    def _q_vector(self) -> np.ndarray:
        """:meth:`_full_q` read-only, (26,): a view of the packed doubles (the same floats)."""
        q = self._q
        return _frombuffer(_pack_joints(*self._head, *q["left"], *q["right"], *self._tail))

    def _full_q(self) -> tuple[float, ...]:
        """The 26 angles of the current solution in NAOqi order."""
        q = self._q
        return self._head + q["left"] + q["right"] + self._tail

    def _support_view(self, support: str) -> tuple:
        """FK of the current solution in ``support``'s sole frame.

        Returns ``(com, hip, torso_rotation, swing_rotation, swing_position)``.
        """
        view = self._view
        if view is not None and view[0] == support:
            return nested_floats(view[1], VIEW_SIZES)
        com_t, rl, pl, rr, pr = nested_floats(self._fk, FK_SIZES)
        if support == "left":
            rs, ps, rw, pw = rl, pl, rr, pr
        else:
            rs, ps, rw, pw = rr, pr, rl, pl
        s00, s01, s02, s10, s11, s12, s20, s21, s22 = rs
        px, py, pz = ps
        # v in the support frame: Rs^T (v - ps), for the CoM, the support hip, the swing sole.
        x, y, z = com_t[0] - px, com_t[1] - py, com_t[2] - pz
        com_s = (s00 * x + s10 * y + s20 * z, s01 * x + s11 * y + s21 * z,
                 s02 * x + s12 * y + s22 * z)  # fmt: skip
        hip_t = self._geo.hip_in_torso[support]
        x, y, z = hip_t[0] - px, hip_t[1] - py, hip_t[2] - pz
        hip_s = (s00 * x + s10 * y + s20 * z, s01 * x + s11 * y + s21 * z,
                 s02 * x + s12 * y + s22 * z)  # fmt: skip
        x, y, z = pw[0] - px, pw[1] - py, pw[2] - pz
        swing_pos = (s00 * x + s10 * y + s20 * z, s01 * x + s11 * y + s21 * z,
                     s02 * x + s12 * y + s22 * z)  # fmt: skip
        # Rs^T Rw, row-major.
        w00, w01, w02, w10, w11, w12, w20, w21, w22 = rw
        swing_rot = (
            s00 * w00 + s10 * w10 + s20 * w20, s00 * w01 + s10 * w11 + s20 * w21,
            s00 * w02 + s10 * w12 + s20 * w22,
            s01 * w00 + s11 * w10 + s21 * w20, s01 * w01 + s11 * w11 + s21 * w21,
            s01 * w02 + s11 * w12 + s21 * w22,
            s02 * w00 + s12 * w10 + s22 * w20, s02 * w01 + s12 * w11 + s22 * w21,
            s02 * w02 + s12 * w12 + s22 * w22,
        )  # fmt: skip
        out = (com_s, hip_s, (s00, s10, s20, s01, s11, s21, s02, s12, s22), swing_rot,
               swing_pos)  # fmt: skip
        self._view = (support, out)
        return out

    # ------------------------------------------------------------------ one iteration
    def _newton_yaw_gain(self, tgt: IKTargets) -> float:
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

    def _iterate(self, tgt: IKTargets, yaw_gain: float | None = None) -> GeometricSolution:
        """Stages 1 and 2 from the FK of the current solution, then stage 3."""
        support = tgt.support
        com_s, hip_s, torso_rot, swing_rot, _ = self._support_view(support)
        # Stage 1 (thesis 3.14): torso yaw tracks the swing-foot yaw.
        torso_yaw = math.atan2(torso_rot[3], torso_rot[0])
        # _wrap inline: the error in [-pi, pi).
        yaw_error = (tgt.yaw - math.atan2(swing_rot[3], swing_rot[0]) + math.pi) % _TWO_PI \
            - math.pi
        gain = self.config.yaw_gain if yaw_gain is None else yaw_gain
        torso_yaw = torso_yaw + gain * yaw_error
        # Stage 2 (thesis 3.15): the support hip moves by (M / M^b) (CoM_ref - CoM_FK).
        g = self._com_gain[support]
        hip = (hip_s[0] + g * (tgt.com[0] - com_s[0]), hip_s[1] + g * (tgt.com[1] - com_s[1]),
               hip_s[2] + g * (tgt.com[2] - com_s[2]))  # fmt: skip
        # Stage 3 (thesis 3.16-3.49).
        sol = solve_legs(self._geo, support, hip, _rpy_rows(tgt.roll, tgt.pitch, torso_yaw),
                         tgt.ankle, tgt.normal)  # fmt: skip
        left, right = ((sol.q_support, sol.q_swing) if support == "left"
                       else (sol.q_swing, sol.q_support))  # fmt: skip
        # _set_state, with the chains of the new angles evaluated without the memo.
        self._q = {"left": left, "right": right}
        self._fk = self._fk_model.fresh_com_and_soles(left, right)
        self._view = None
        return sol

    def _errors(self, tgt: IKTargets) -> tuple[float, float]:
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

        Compiled (:mod:`naogait.native`), the usual cycle (CoM and roll-pitch tuples or float64
        vectors, a float64 pose, all finite, stage 3's usual case) is ``_kernels.ik_step``.
        """
        setup = self._kernel_setup
        if setup is not None and type(support) is str and support in setup:
            cfg = self.config  # _kernels.ik_step: this method's usual cycle, the same floats
            out = _kernels.ik_step(  # type: ignore[union-attr]
                setup[support], self._fk, com, swing_sole, torso_rp, self._geo.foot_height,
                cfg.max_target_distance, cfg.yaw_gain, cfg.cycle_iterations)
            if out is not None:
                q_support, q_swing, self._fk, view, errors, reached, joints = out
                self._q = ({"left": q_support, "right": q_swing} if support == "left"
                           else {"left": q_swing, "right": q_support})  # fmt: skip
                self._view = (support, view)  # joints: _q_vector's packed doubles
                return make_result(_frombuffer(joints), _OK, (),
                                   support, *errors, max(1, cfg.cycle_iterations), "",
                                   reached)  # fmt: skip
        tgt = cycle_targets(support, com, swing_sole, torso_rp, self._geo.foot_height,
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
                            standalone=False, tolerance=self.config.tolerance)

    def solve(self, support: str, com: np.ndarray, swing_sole: np.ndarray,
              torso_rp: tuple[float, float] | np.ndarray = (0.0, 0.0), *,
              max_iterations: int | None = None, tolerance: float | None = None) -> IKResult:
        """Iterate stages 1-3 to convergence from the current solution (see :meth:`step`).

        Stage 1 uses the gain ``1 / (d swing yaw / d torso yaw)`` measured at each iterate
        (a Newton step on the yaw) instead of the thesis' fixed 0.5, so the yaw converges in
        a few iterations even where the fixed gain converges slowly (deep crouches).
        Stops when the CoM error [m] and the swing-yaw error [rad] are both below
        ``tolerance``, when no leg angle moves by more than ``config.stall_tolerance``, or
        after ``max_iterations``. A pose that then misses any target by more than
        ``tolerance`` goes to the full-chain fallback (``config.chain_fallback``).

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
        tgt = validated_targets(support, com, swing_sole, torso_rp, self._geo.foot_height,
                                 self.config.max_target_distance)
        stall = self.config.stall_tolerance
        it = 1
        start = (self._q["left"], self._q["right"])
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
        result = self._result(tgt, sol, iterations=it, standalone=True, tolerance=tol)
        if result.status is IKStatus.OK or not self.config.chain_fallback:
            return result
        return self._second_attempt(tgt, result, start, tol)

    def _leg_vector(self, support: str) -> list[float]:
        """The current solution as the 11 angles of :mod:`.ik_chain` (support leg first)."""
        return [*self._q[support], *self._q[other_side(support)][1:]]

    def _set_leg_vector(self, support: str, x: Sequence[float]) -> None:
        xs = [float(v) for v in x]
        q_support, q_swing = tuple(xs[:6]), (xs[0], *xs[6:])
        if support == "left":
            self._set_state(q_support, q_swing)
        else:
            self._set_state(q_swing, q_support)

    def _start_table(self) -> StartTable:
        """The start table of this model, posture and fallback config (cached on the model)."""
        cfg = self.config.chain
        key = ("leg_ik_start_table", tuple(self._upper_list), cfg.table_size,
               cfg.orientation_length)  # fmt: skip
        if key not in self.model._cache:
            lo, hi, w = self._geo.lower, self._geo.upper, other_side
            limits = {s: (lo[s] + lo[w(s)][1:], hi[s] + hi[w(s)][1:]) for s in SIDES}
            self.model._cache[key] = StartTable(self._fk_model, limits, cfg.table_size,
                                                cfg.orientation_length)  # fmt: skip
        return self.model._cache[key]

    def _second_attempt(self, tgt: IKTargets, first: IKResult,
                        start: tuple[tuple[float, ...], tuple[float, ...]],
                        tol: float) -> IKResult:
        """Full-chain least squares after the three stages missed (:mod:`.ik_chain`).

        Starts: the three stages' last iterate, the solve's initial pose, then the start
        table's nearest entries (built on first use, cached on the model). A solving pose
        is OK. Otherwise the three stages' pose and status are kept (exact in torso tilt
        and swing sole, legs straightened or clipped towards the rest), unless the least
        squares found a pose at least as near in every error ("nearer" is not weighed
        across errors). That pose is returned with one more three-stage iteration from it
        (thesis 3.14-3.49) as the reach check on the final geometry: UNREACHABLE if a
        hip-to-ankle distance is out of range there, JOINT_LIMIT if a joint is at a limit,
        NOT_CONVERGED otherwise.
        """
        support, swing = tgt.support, other_side(tgt.support)
        geo, cfg = self._geo, self.config.chain
        lower = geo.lower[support] + geo.lower[swing][1:]
        upper = geo.upper[support] + geo.upper[swing][1:]
        names = geo.names[support] + geo.names[swing][1:]
        starts: list[Sequence[float]] = [self._leg_vector(support)]
        if start != (self._q["left"], self._q["right"]):
            starts.append([*start[0 if support == "left" else 1],
                           *start[1 if support == "left" else 0][1:]])  # fmt: skip
        chain = solve_chain(self._fk_model, support, lower, upper, tgt.com,
                            (tgt.roll, tgt.pitch), tgt.position, tgt.rotation, starts, tol,
                            cfg, self._start_table(), (geo.thigh, geo.tibia))  # fmt: skip
        iterations = first.iterations + chain.iterations
        if not chain.solved and any(
                e > f for e, f in zip(chain.errors, chain.first_errors, strict=True)):
            return replace(first, iterations=iterations, detail=(
                first.detail + "; the full-chain least squares found no nearer pose"))
        self._set_leg_vector(support, chain.x)
        x = chain.x.tolist()
        q_support, q_swing = tuple(x[:6]), (x[0], *x[6:])
        if chain.solved:
            sol = GeometricSolution(q_support, q_swing, (), ())
            result = self._result(tgt, sol, iterations, standalone=True, tolerance=tol)
            if result.status is IKStatus.OK:
                return replace(result, detail=(
                    f"three stages: {first.status.value}; solved by the full-chain least "
                    f"squares (start {chain.start})"))  # fmt: skip
        at_limit = tuple(n for n, v, lo, hi in zip(names, x, lower, upper, strict=True)
                         if v <= lo + LIMIT_REPORT_TOLERANCE
                         or v >= hi - LIMIT_REPORT_TOLERANCE)  # fmt: skip
        final = (self._q["left"], self._q["right"])
        check = self._iterate(tgt)  # the reach check on the final geometry
        self._set_state(*final)
        sol = GeometricSolution(q_support, q_swing, at_limit, check.unreachable)
        return self._result(tgt, sol, iterations, standalone=True, tolerance=tol)

    # ------------------------------------------------------------------ results
    def _held(self, support: object, reason: str) -> IKResult:
        """The previous solution unchanged; residuals are ``inf`` (no valid target)."""
        side = support if support in SIDES else "left"
        com_s, _, torso_rot, swing_rot, swing_pos = self._support_view(side)  # type: ignore[arg-type]
        unknown = math.inf
        return IKResult(
            self._q_vector(), IKStatus.HELD_PREVIOUS, (), side,  # type: ignore[arg-type]
            math.atan2(torso_rot[3], torso_rot[0]), unknown, unknown, unknown, unknown,
            unknown, unknown, 0, f"target refused, previous solution held: {reason}",
            com_s + swing_rot + swing_pos)

    def _result(self, tgt: IKTargets, sol: GeometricSolution, iterations: int,
                standalone: bool, tolerance: float) -> IKResult:
        """The result of the current solution (:func:`.ik_result.judged_result`)."""
        return judged_result(tgt, sol, self._support_view(tgt.support),
                             self._q_vector(), iterations,
                             standalone, tolerance)  # fmt: skip


#: The 26 joint angles packed as doubles, and the read-only array viewing such bytes.
_pack_joints = struct.Struct("26d").pack
_frombuffer = np.frombuffer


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
        com_height: CoM height above the soles [m]
            (:data:`~naogait.model.postures.WALKING_COM_HEIGHT`, thesis Table 4.1).
        foot_separation: Lateral ankle distance [m]; ``None`` is the hip width
            (2 HipOffsetY = 0.1 m), which keeps the legs vertical in the frontal plane.
        upper_body: Head and arm posture (default ``WALKING_UPPER_BODY``).

    Returns:
        All 26 NAOqi joints -> angle [rad].

    Raises:
        InvalidInput: non-finite or non-positive arguments, or a stance the legs cannot
            reach within their limits (the message gives the IK's residuals).
    """
    geo = _solver_parts(model, upper_body_vector(upper_body))[1]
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
