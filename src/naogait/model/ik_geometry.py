"""Stage 3 of the leg inverse kinematics: the analytic geometric solution (thesis 3.6.3).

Given the support hip position, the torso orientation and the swing sole's position and
normal, all in the support-sole frame, this module returns the eleven leg joint angles in
closed form, chain by chain from the support sole to the swing sole (thesis 3.16):

1. Support ankle roll, ankle pitch and knee (thesis 3.17-3.25): the ankle-to-hip vector ``d``
   of the support leg fixes the knee by the law of cosines,
   ``cos(knee) = (|d|^2 - THL^2 - TBL^2) / (2 THL TBL)``, and the direction of ``d`` fixes the
   ankle as for a telescopic leg, ``AnkleRoll = atan2(d_y, d_z)``,
   ``AnklePitch = atan2(v_x, v_z) - atan2(d_x, sqrt(d_y^2 + d_z^2))``, where
   ``v = (-THL sin(knee), 0, TBL + THL cos(knee))`` is the hip seen from the ankle in the tibia
   frame when the ankle joints are zero.
2. Support HipYawPitch, HipRoll and HipPitch (thesis 3.26-3.32): the hip rotation
   ``M = O_torso^T Rx(-AnkleRoll) Ry(-(knee + AnklePitch))`` equals
   ``R_hyp(q1) Rx(HipRoll) Ry(HipPitch)``. The HipYawPitch axis is ``Rx(phi) e_y`` (phi = -45
   deg left, +45 deg right), so ``R_hyp(q1) = Rx(phi) Ry(q1) Rx(-phi)`` and
   ``Rx(-phi) M = Ry(q1) Rx(HipRoll - phi) Ry(HipPitch)``: a y-x-y Euler decomposition, read
   with ``atan2`` (this replaces the printed (3.29)-(3.32), whose (3,1) entry is wrong; see
   errata). Shifting the roll by phi is the thesis' pi/4 shift of the hip roll (Fig. 3.13).
3. Swing HipRoll (thesis 3.33-3.39): HipYawPitch is shared, so the frame after the swing
   HipYawPitch is known; the swing hip-to-ankle vector expressed in it, ``e``, must lie in the
   leg's hip-knee-ankle plane after the roll: ``HipRoll = atan2(e_y, -e_z)``.
4. Swing HipPitch and knee (thesis 3.40-3.45, errata reading of 3.43): law of cosines on
   ``|e|`` for the knee, and ``HipPitch = atan2(-e_x, sqrt(e_y^2 + e_z^2))
   - atan2(TBL sin(knee), THL + TBL cos(knee))``.
5. Swing AnklePitch and AnkleRoll (thesis 3.46-3.49; 3.6.3.6 computes the roll, errata): with
   ``m`` the target sole normal in the frame after the swing knee,
   ``Ry(AnklePitch) Rx(AnkleRoll) e_z = m`` gives ``AnklePitch = atan2(m_x, m_z)`` and
   ``AnkleRoll = atan2(-m_y, sqrt(m_x^2 + m_z^2))``.

Targets outside the workspace are handled explicitly: an ``acos`` argument outside [-1, 1]
(leg too long or too short) is clamped, which straightens or folds the leg towards the target
(status UNREACHABLE), and every angle is clamped to its joint limits (status JOINT_LIMIT).
When a support-leg angle was clamped, the torso pose actually reached is recomputed from the
clamped angles before the swing leg is solved, so the swing foot is placed as well as the
support leg allows. Everything is scalar float arithmetic (no numpy in the per-cycle path),
and every branch returns finite angles for finite input.
"""

from __future__ import annotations

import math
from array import array
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, NamedTuple

from naogait.errors import ModelDataError
from naogait.model.description import NaoDescription
from naogait.model.joints import LEG_JOINTS, SIDES, other_side
from naogait.native import kernels as _kernels

if TYPE_CHECKING:
    from naogait.model.kinematics import FastLegKinematics

#: A joint angle that passes its limit by less than this is clamped silently [rad]
#: (rounding in the closed forms, not a real limit hit).
LIMIT_REPORT_TOLERANCE = 1e-9

#: An acos argument of the law of cosines that leaves [-1, 1] by less than this is clamped
#: silently [-] (a leg exactly straight, up to rounding, is reachable).
REACH_REPORT_TOLERANCE = 1e-12

#: Offsets that must be zero for the closed form (joint axes intersect) [m].
_ZERO_OFFSET_TOLERANCE = 1e-12


@dataclass(frozen=True)
class LegGeometry:
    """The leg dimensions and limits the closed form needs, read from the NAO model.

    Attributes:
        thigh: Hip-pitch axis to knee axis, THL [m].
        tibia: Knee axis to ankle-pitch axis, TBL [m].
        foot_height: Ankle to sole, FootHeight [m].
        hip_in_torso: Side -> hip point (HipYawPitch, HipRoll, HipPitch axes) in the torso [m].
        hyp_axis_angle: Side -> phi with HipYawPitch axis ``(0, cos phi, sin phi)`` [rad].
        roll_sign: Side -> sign of ``HipRoll - phi`` inside the joint limits (Euler branch).
        lower: Side -> six lower limits hip to ankle [rad].
        upper: Side -> six upper limits hip to ankle [rad].
        names: Side -> six NAOqi joint names hip to ankle.
    """

    thigh: float
    tibia: float
    foot_height: float
    hip_in_torso: dict[str, tuple[float, float, float]]
    hyp_axis_angle: dict[str, float]
    roll_sign: dict[str, float]
    lower: dict[str, tuple[float, ...]]
    upper: dict[str, tuple[float, ...]]
    names: dict[str, tuple[str, ...]]

    @classmethod
    def from_model(cls, model: NaoDescription) -> LegGeometry:
        """Read the leg geometry from ``model``.

        Raises:
            ModelDataError: the legs do not have the structure the closed form assumes
                (hip and ankle axes intersecting, knee and ankle offsets along -z, the two
                legs of equal length).
        """
        lengths: dict[str, tuple[float, float]] = {}
        hip, phi, sign, lower, upper = {}, {}, {}, {}, {}
        for side in SIDES:
            names = LEG_JOINTS[side]
            joints = [model.joints[n] for n in names]
            for j in (joints[1], joints[2], joints[5]):
                if max(abs(float(v)) for v in j.origin) > _ZERO_OFFSET_TOLERANCE:
                    raise ModelDataError(
                        f"joints.{j.name}.origin_xyz_in_parent: the leg IK needs intersecting "
                        f"hip and ankle axes (zero offset), got {list(j.origin)}")
            for j in (joints[3], joints[4]):
                if abs(float(j.origin[0])) + abs(float(j.origin[1])) > _ZERO_OFFSET_TOLERANCE \
                        or float(j.origin[2]) >= 0.0:
                    raise ModelDataError(
                        f"joints.{j.name}.origin_xyz_in_parent: the leg IK needs an offset "
                        f"along -z, got {list(j.origin)}")
            lengths[side] = (-float(joints[3].origin[2]), -float(joints[4].origin[2]))
            axis = joints[0].axis
            phi[side] = math.atan2(float(axis[2]), float(axis[1]))
            hip[side] = tuple(float(v) for v in joints[0].origin)
            mid_roll = 0.5 * (joints[1].lower + joints[1].upper)
            sign[side] = 1.0 if mid_roll - phi[side] > 0.0 else -1.0
            lower[side] = tuple(float(j.lower) for j in joints)
            upper[side] = tuple(float(j.upper) for j in joints)
        if max(abs(a - b) for a, b in zip(lengths["left"], lengths["right"], strict=True)) \
                > _ZERO_OFFSET_TOLERANCE:
            raise ModelDataError(
                f"joints.*KneePitch/AnklePitch: the legs differ in length {lengths}")
        thigh, tibia = lengths["left"]
        return cls(thigh=thigh, tibia=tibia, foot_height=model.foot.foot_height,
                   hip_in_torso=hip, hyp_axis_angle=phi, roll_sign=sign, lower=lower,
                   upper=upper, names={s: LEG_JOINTS[s] for s in SIDES})  # fmt: skip

    @property
    def max_reach(self) -> float:
        """Longest hip-to-ankle distance, knee straight [m]."""
        return self.thigh + self.tibia


class GeometricSolution(NamedTuple):
    """Stage-3 output.

    Attributes:
        q_support: Support leg angles hip to ankle [rad] (HipYawPitch first).
        q_swing: Swing leg angles hip to ankle [rad] (same HipYawPitch).
        limited_joints: NAOqi names of joints that were clamped to a limit.
        unreachable: Human-readable notes on ``acos`` arguments that left [-1, 1].
    """

    q_support: tuple[float, ...]
    q_swing: tuple[float, ...]
    limited_joints: tuple[str, ...]
    unreachable: tuple[str, ...]


_new_tuple = tuple.__new__


def _clamp(value: float, lo: float, hi: float, name: str, hits: list[str]) -> float:
    if value < lo:
        if value < lo - LIMIT_REPORT_TOLERANCE:
            hits.append(name)
        return lo
    if value > hi:
        if value > hi + LIMIT_REPORT_TOLERANCE:
            hits.append(name)
        return hi
    return value


def _knee_from_length(geo: LegGeometry, length_sq: float, leg: str,
                      notes: list[str]) -> float:
    """Knee angle for a hip-to-ankle distance, law of cosines (thesis 3.22, 3.45) [rad]."""
    thl, tbl = geo.thigh, geo.tibia
    cos_knee = (length_sq - thl * thl - tbl * tbl) / (2.0 * thl * tbl)
    if cos_knee > 1.0 + REACH_REPORT_TOLERANCE:
        notes.append(f"{leg} leg: hip-ankle distance {math.sqrt(length_sq):.4f} m beyond "
                     f"reach {thl + tbl:.4f} m")  # fmt: skip
        cos_knee = 1.0
    elif cos_knee < -1.0 - REACH_REPORT_TOLERANCE:
        notes.append(f"{leg} leg: hip-ankle distance {math.sqrt(length_sq):.4f} m below "
                     f"{abs(thl - tbl):.4f} m")  # fmt: skip
        cos_knee = -1.0
    return math.acos(max(-1.0, min(1.0, cos_knee)))


class _SideConstants(NamedTuple):
    """What :func:`solve_legs` reads for one support side, looked up once per model."""

    lo_s: tuple[float, ...]
    hi_s: tuple[float, ...]
    names_s: tuple[str, ...]
    lo_w: tuple[float, ...]
    hi_w: tuple[float, ...]
    names_w: tuple[str, ...]
    phi: float
    cos_phi: float
    sin_phi: float
    sigma: float
    hip_offset: tuple[float, float, float]  # swing hip minus support hip, torso frame [m]
    cos_phi_w: float
    sin_phi_w: float
    #: The floats ``naogait._kernels.solve_legs_fast`` reads: ``lo_s``, ``hi_s``, ``lo_w``,
    #: ``hi_w``, ``phi``, ``cos_phi``, ``sin_phi``, ``sigma``, ``hip_offset``, ``cos_phi_w``,
    #: ``sin_phi_w``, thigh, tibia and foot height.
    kernel_constants: tuple[float, ...]


def _side_constants(geo: LegGeometry, support: str) -> _SideConstants:
    """The per-side constants of ``geo`` (cached on it: the geometry is immutable)."""
    cache = geo.__dict__.get("_solve_constants")
    if cache is None:
        cache = {}
        for side in SIDES:
            swing = other_side(side)
            hs, hw = geo.hip_in_torso[side], geo.hip_in_torso[swing]
            phi, phi_w = geo.hyp_axis_angle[side], geo.hyp_axis_angle[swing]
            offset = (hw[0] - hs[0], hw[1] - hs[1], hw[2] - hs[2])
            floats = (phi, math.cos(phi), math.sin(phi), geo.roll_sign[side])
            tail = (math.cos(phi_w), math.sin(phi_w))
            kernel = tuple(float(v) for v in (
                *geo.lower[side], *geo.upper[side], *geo.lower[swing], *geo.upper[swing],
                *floats, *offset, *tail, geo.thigh, geo.tibia, geo.foot_height))
            cache[side] = _SideConstants(
                geo.lower[side], geo.upper[side], geo.names[side], geo.lower[swing],
                geo.upper[swing], geo.names[swing], *floats, offset, *tail,
                kernel)  # fmt: skip
        # frozen dataclass: a derived cache, not a field (equality and repr ignore it)
        object.__setattr__(geo, "_solve_constants", cache)
    return cache[support]


def solve_legs(geo: LegGeometry, support: str, hip: tuple[float, float, float],
               torso: tuple[float, ...], swing_ankle: tuple[float, float, float],
               swing_normal: tuple[float, float, float]) -> GeometricSolution:
    """Closed-form leg angles for a support hip position, torso orientation and swing sole.

    Args:
        geo: Leg geometry.
        support: ``"left"`` or ``"right"``.
        hip: Support hip point in the support-sole frame, SHipPos [m].
        torso: Torso rotation in the support-sole frame, row-major 9-tuple, O_torso.
        swing_ankle: Swing ankle target in the support-sole frame [m]: the swing sole
            position moved up by FootHeight along the sole normal (thesis 3.34).
        swing_normal: Unit z axis of the swing sole in the support-sole frame, WFootZOri.

    Returns:
        The eleven angles (support and swing HipYawPitch are equal) and what was clamped.

    With the compiled kernels (:mod:`naogait.native`) the usual case, nothing clamped and
    both knees within reach, is ``naogait._kernels.solve_legs_fast``, this function's
    transcription (the same floats bit for bit); it declines every other case to the code
    below.
    """
    (lo_s, hi_s, names_s, lo_w, hi_w, names_w, phi, cp, sp, sigma, (ox, oy, oz), cw,
     sw, kernel_constants) = _side_constants(geo, support)
    if _kernels is not None:
        legs = _kernels.solve_legs_fast(kernel_constants, hip, torso, swing_ankle,
                                        swing_normal)  # fmt: skip
        if legs is not None:
            return _new_tuple(GeometricSolution, (legs[0], legs[1], (), ()))
    thl, tbl, fh = geo.thigh, geo.tibia, geo.foot_height
    # the law of cosines' terms, as _knee_from_length computes them
    thl2, tbl2, two_thl_tbl = thl * thl, tbl * tbl, 2.0 * thl * tbl
    hits: list[str] = []
    notes: list[str] = []
    cos, sin, atan2, sqrt, acos = math.cos, math.sin, math.atan2, math.sqrt, math.acos
    # Each angle is checked against its limits inline and only clamped (``_clamp``, which
    # records the hit) when outside them; likewise the knees' acos arguments
    # (``_knee_from_length`` when outside [-1, 1]).

    # --- 1. support ankle and knee (3.17-3.25): d = SHipPos - (0, 0, FootHeight).
    dx, dy, dz = hip[0], hip[1], hip[2] - fh
    length_sq = dx * dx + dy * dy + dz * dz
    cos_knee = (length_sq - thl2 - tbl2) / two_thl_tbl
    if -1.0 <= cos_knee <= 1.0:
        knee = acos(cos_knee)
    else:
        knee = _knee_from_length(geo, length_sq, "support", notes)
    if knee < lo_s[3] or knee > hi_s[3]:
        knee = _clamp(knee, lo_s[3], hi_s[3], names_s[3], hits)
    vx, vz = -thl * sin(knee), tbl + thl * cos(knee)
    ankle_roll = atan2(dy, dz)
    if ankle_roll < lo_s[5] or ankle_roll > hi_s[5]:
        ankle_roll = _clamp(ankle_roll, lo_s[5], hi_s[5], names_s[5], hits)
    ankle_pitch = atan2(vx, vz) - atan2(dx, sqrt(dy * dy + dz * dz))
    if ankle_pitch < lo_s[4] or ankle_pitch > hi_s[4]:
        ankle_pitch = _clamp(ankle_pitch, lo_s[4], hi_s[4], names_s[4], hits)

    # --- 2. support hip (3.26-3.32): M = O^T Rx(-ankle_roll) Ry(-(knee + ankle_pitch)).
    t00, t01, t02, t10, t11, t12, t20, t21, t22 = torso
    ca, sa = cos(-ankle_roll), sin(-ankle_roll)
    beta = -(knee + ankle_pitch)
    cb, sb = cos(beta), sin(beta)
    # X = Rx(a) Ry(b) = [[cb, 0, sb], [sa sb, ca, -sa cb], [-ca sb, sa, ca cb]]
    x00, x02 = cb, sb
    x10, x11, x12 = sa * sb, ca, -sa * cb
    x20, x21, x22 = -ca * sb, sa, ca * cb
    # M = O^T X; only the entries the decomposition reads.
    m01 = t10 * x11 + t20 * x21
    m11 = t11 * x11 + t21 * x21
    m21 = t12 * x11 + t22 * x21
    m10 = t01 * x00 + t11 * x10 + t21 * x20
    m12 = t01 * x02 + t11 * x12 + t21 * x22
    m20 = t02 * x00 + t12 * x10 + t22 * x20
    m22 = t02 * x02 + t12 * x12 + t22 * x22
    # N = Rx(-phi) M = Ry(q1) Rx(b) Ry(c).
    n01 = m01
    n21 = -sp * m11 + cp * m21
    n10 = cp * m10 + sp * m20
    n11 = cp * m11 + sp * m21
    n12 = cp * m12 + sp * m22
    b = sigma * atan2(sqrt(n10 * n10 + n12 * n12), n11)
    hyp = atan2(sigma * n01, sigma * n21)
    hip_roll, hip_pitch = b + phi, atan2(sigma * n10, -sigma * n12)
    if hyp < lo_s[0] or hyp > hi_s[0]:
        hyp_free = hyp
        hyp = _clamp(hyp, lo_s[0], hi_s[0], names_s[0], hits)
        if hyp != hyp_free:
            # HipYawPitch at its limit: the torso can no longer reach the full orientation,
            # but its yaw is free (stage 1's job); keep roll and pitch exact if possible.
            hip_roll, hip_pitch = _hip_for_torso_tilt(geo, support, hyp, torso,
                                                      knee + ankle_pitch, ankle_roll,
                                                      hip_roll)  # fmt: skip
    if hip_roll < lo_s[1] or hip_roll > hi_s[1]:
        hip_roll = _clamp(hip_roll, lo_s[1], hi_s[1], names_s[1], hits)
    if hip_pitch < lo_s[2] or hip_pitch > hi_s[2]:
        hip_pitch = _clamp(hip_pitch, lo_s[2], hi_s[2], names_s[2], hits)
    q_support = (hyp, hip_roll, hip_pitch, knee, ankle_pitch, ankle_roll)

    if hits or notes:
        # A clamped support leg does not reach (hip, torso): continue from what it reaches.
        torso, hip = support_leg_pose(geo, support, q_support)
        t00, t01, t02, t10, t11, t12, t20, t21, t22 = torso

    # --- 3. swing hip roll (3.33-3.39): e = R_hyp_w(q1)^T O^T (WAnklePos - WHipPos).
    ax, ay, az = swing_ankle[0] - hip[0], swing_ankle[1] - hip[1], swing_ankle[2] - hip[2]
    ex = t00 * ax + t10 * ay + t20 * az - ox
    ey = t01 * ax + t11 * ay + t21 * az - oy
    ez = t02 * ax + t12 * ay + t22 * az - oz
    nx, ny, nz = swing_normal
    nx, ny, nz = t00 * nx + t10 * ny + t20 * nz, t01 * nx + t11 * ny + t21 * nz, \
        t02 * nx + t12 * ny + t22 * nz
    cq, sq = cos(hyp), sin(hyp)
    # R_hyp_w(q1)^T = Rx(phi_w) Ry(-q1) Rx(-phi_w), applied to e and to the normal.
    # Rx(-phi_w):
    ey, ez = cw * ey + sw * ez, -sw * ey + cw * ez
    ny, nz = cw * ny + sw * nz, -sw * ny + cw * nz
    # Ry(-q1):
    ex, ez = cq * ex - sq * ez, sq * ex + cq * ez
    nx, nz = cq * nx - sq * nz, sq * nx + cq * nz
    # Rx(phi_w):
    ey, ez = cw * ey - sw * ez, sw * ey + cw * ez
    ny, nz = cw * ny - sw * nz, sw * ny + cw * nz
    hip_roll_w = atan2(ey, -ez)
    if hip_roll_w < lo_w[1] or hip_roll_w > hi_w[1]:
        hip_roll_w = _clamp(hip_roll_w, lo_w[1], hi_w[1], names_w[1], hits)

    # --- 4. swing hip pitch and knee (3.40-3.45).
    length_sq = ex * ex + ey * ey + ez * ez
    cos_knee = (length_sq - thl2 - tbl2) / two_thl_tbl
    if -1.0 <= cos_knee <= 1.0:
        knee_w = acos(cos_knee)
    else:
        knee_w = _knee_from_length(geo, length_sq, "swing", notes)
    if knee_w < lo_w[3] or knee_w > hi_w[3]:
        knee_w = _clamp(knee_w, lo_w[3], hi_w[3], names_w[3], hits)
    hip_pitch_w = atan2(-ex, sqrt(ey * ey + ez * ez)) - atan2(tbl * sin(knee_w),
                                                              thl + tbl * cos(knee_w))
    if hip_pitch_w < lo_w[2] or hip_pitch_w > hi_w[2]:
        hip_pitch_w = _clamp(hip_pitch_w, lo_w[2], hi_w[2], names_w[2], hits)

    # --- 5. swing ankle pitch and roll (3.46-3.49): m = Ry(-(p + k)) Rx(-roll) n.
    cr, sr = cos(hip_roll_w), sin(hip_roll_w)
    ck, sk = cos(hip_pitch_w + knee_w), sin(hip_pitch_w + knee_w)
    my, mz = cr * ny + sr * nz, -sr * ny + cr * nz             # Rx(-roll)
    mx, mz = ck * nx - sk * mz, sk * nx + ck * mz              # Ry(-(pitch + knee))
    ankle_pitch_w = atan2(mx, mz)
    if ankle_pitch_w < lo_w[4] or ankle_pitch_w > hi_w[4]:
        ankle_pitch_w = _clamp(ankle_pitch_w, lo_w[4], hi_w[4], names_w[4], hits)
    ankle_roll_w = atan2(-my, sqrt(mx * mx + mz * mz))
    if ankle_roll_w < lo_w[5] or ankle_roll_w > hi_w[5]:
        ankle_roll_w = _clamp(ankle_roll_w, lo_w[5], hi_w[5], names_w[5], hits)
    q_swing = (hyp, hip_roll_w, hip_pitch_w, knee_w, ankle_pitch_w, ankle_roll_w)
    if hits:
        return GeometricSolution(q_support, q_swing, tuple(dict.fromkeys(hits)), tuple(notes))
    if notes:
        return GeometricSolution(q_support, q_swing, (), tuple(notes))
    # The usual cycle: the named tuple without its Python-level __new__ (the same object).
    return _new_tuple(GeometricSolution, (q_support, q_swing, (), ()))


def _hip_for_torso_tilt(geo: LegGeometry, support: str, hyp: float, torso: tuple[float, ...],
                        pitch_below: float, ankle_roll: float,
                        hip_roll_hint: float) -> tuple[float, float]:
    """Support HipRoll and HipPitch that give the torso its roll and pitch for a fixed q1.

    Roll and pitch fix where the support sole's normal (world up) points in the torso frame,
    ``g = O_torso^T e_z``. With ``w = Ry(knee + AnklePitch) Rx(AnkleRoll) e_z`` and
    ``u = R_hyp(q1)^T g``, the hip must satisfy ``Rx(roll) Ry(pitch) w = u``: the y row gives
    ``w_y = cos(roll) u_y + sin(roll) u_z`` (two roots, the one nearer ``hip_roll_hint`` is
    taken; the acos argument is clamped when no root exists), the x-z plane then gives the
    pitch. Torso yaw is left free.
    """
    gx, gy, gz = torso[6], torso[7], torso[8]  # third row of O = O^T e_z
    phi = geo.hyp_axis_angle[support]
    cp, sp = math.cos(phi), math.sin(phi)
    cq, sq = math.cos(hyp), math.sin(hyp)
    # u = Rx(phi) Ry(-q1) Rx(-phi) g
    gy, gz = cp * gy + sp * gz, -sp * gy + cp * gz
    gx, gz = cq * gx - sq * gz, sq * gx + cq * gz
    uy, uz = cp * gy - sp * gz, sp * gy + cp * gz
    ux = gx
    # w = Ry(pitch_below) Rx(ankle_roll) e_z = (sin(pb) cos(ar), -sin(ar), cos(pb) cos(ar))
    car = math.cos(ankle_roll)
    wx, wy, wz = math.sin(pitch_below) * car, -math.sin(ankle_roll), math.cos(pitch_below) * car
    rho = math.hypot(uy, uz)
    theta = math.atan2(uz, uy)
    ratio = wy / rho if rho > 0.0 else 1.0
    delta = math.acos(max(-1.0, min(1.0, ratio)))
    roll_a, roll_b = theta + delta, theta - delta
    hint = hip_roll_hint
    roll = roll_a if abs(_wrap_pi(roll_a - hint)) <= abs(_wrap_pi(roll_b - hint)) else roll_b
    roll = hint + _wrap_pi(roll - hint)
    cr, sr = math.cos(roll), math.sin(roll)
    vz = -sr * uy + cr * uz
    pitch = math.atan2(ux, vz) - math.atan2(wx, wz)
    return roll, _wrap_pi(pitch)


def _wrap_pi(angle: float) -> float:
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


def _rx(v: tuple[float, float, float], c: float, s: float) -> tuple[float, float, float]:
    """``Rx(a) v`` with ``c = cos a``, ``s = sin a``."""
    return (v[0], c * v[1] - s * v[2], s * v[1] + c * v[2])


def _ry(v: tuple[float, float, float], c: float, s: float) -> tuple[float, float, float]:
    """``Ry(a) v`` with ``c = cos a``, ``s = sin a``."""
    return (c * v[0] + s * v[2], v[1], -s * v[0] + c * v[2])


def _matmul(a: tuple[float, ...], b: tuple[float, ...]) -> tuple[float, ...]:
    """The 3x3 product of two row-major 9-tuples.

    Each entry is ``0.0 + a_i0 b_0j + a_i1 b_1j + a_i2 b_2j`` added left to right, what
    ``sum()`` gave up to Python 3.11 (3.12's ``sum()`` compensates the rounding of floats),
    so that the IK's numbers are the same on every Python.
    """
    return tuple(0.0 + a[3 * i] * b[j] + a[3 * i + 1] * b[3 + j] + a[3 * i + 2] * b[6 + j]
                 for i in range(3) for j in range(3))  # fmt: skip


def _rot_x(q: float) -> tuple[float, ...]:
    c, s = math.cos(q), math.sin(q)
    return (1.0, 0.0, 0.0, 0.0, c, -s, 0.0, s, c)


def _rot_y(q: float) -> tuple[float, ...]:
    c, s = math.cos(q), math.sin(q)
    return (c, 0.0, s, 0.0, 1.0, 0.0, -s, 0.0, c)


def support_leg_pose(geo: LegGeometry, support: str, q: tuple[float, ...]) -> tuple[
        tuple[float, ...], tuple[float, float, float]]:
    """Torso rotation and support hip point in the support-sole frame for leg angles ``q``.

    ``O_torso = (R_hyp(q1) Rx(q2) Ry(q3 + q4 + q5) Rx(q6))^T`` and
    ``SHipPos = (0, 0, FH) + Rx(-q6) Ry(-q5) (-THL sin q4, 0, TBL + THL cos q4)``.

    Args:
        geo: Leg geometry.
        support: The support side.
        q: Support leg angles hip to ankle [rad].

    Returns:
        ``(O_torso row-major 9-tuple, SHipPos [m])``.
    """
    phi = geo.hyp_axis_angle[support]
    r_hyp = _matmul(_matmul(_rot_x(phi), _rot_y(q[0])), _rot_x(-phi))
    r_foot = _matmul(_matmul(_matmul(r_hyp, _rot_x(q[1])), _rot_y(q[2] + q[3] + q[4])),
                     _rot_x(q[5]))  # fmt: skip
    torso = (r_foot[0], r_foot[3], r_foot[6], r_foot[1], r_foot[4], r_foot[7],
             r_foot[2], r_foot[5], r_foot[8])  # fmt: skip
    v = (-geo.thigh * math.sin(q[3]), 0.0, geo.tibia + geo.thigh * math.cos(q[3]))
    d = _rx(_ry(v, math.cos(q[4]), -math.sin(q[4])), math.cos(q[5]), -math.sin(q[5]))
    return torso, (d[0], d[1], d[2] + geo.foot_height)


def kernel_setup(fk: FastLegKinematics, geo: LegGeometry, com_gain: Mapping[str, float],
                 joints: Sequence[float]) -> dict[str, bytes] | None:
    """The constants ``naogait._kernels.ik_step`` reads, or ``None`` without it.

    For :class:`naogait.model.ik.LegIK`: per support side, one ``bytes`` of doubles in the
    kernel's ``IterationSetup`` order (solve constants, hip in torso, com gain, 1.0 if the
    side is left else 0.0, the left and the right chain's parameters, upper-body mass moment,
    1 / total mass, and ``joints``: the 26 angles in NAOqi order whose upper-body ones the
    kernel keeps and whose legs it fills in), packed once so that the cycle reads them in one
    copy. ``None`` too when a leg does not take the NAO chain (the kernel computes only that
    one).
    """
    if _kernels is None or any(fk._chains[side][0] is not _kernels.nao_leg_chain
                               for side in SIDES):  # fmt: skip
        return None
    chains = (*fk._chains["left"][1], *fk._chains["right"][1], *fk.upper_body_moment,
              1.0 / fk.total_mass)  # fmt: skip
    return {side: array("d", (*_side_constants(geo, side).kernel_constants,
                              *geo.hip_in_torso[side], com_gain[side],
                              1.0 if side == "left" else 0.0, *chains, *joints)).tobytes()
            for side in SIDES}  # fmt: skip


#: The lengths of the leg kinematics' parts ``(com, R_left, p_left, R_right, p_right)`` and of
#: a support view's ``(com, hip, torso_rotation, swing_rotation, swing_position)``.
FK_SIZES, VIEW_SIZES = (3, 9, 3, 9, 3), (3, 3, 9, 9, 3)


def nested_floats(packed: bytes | tuple, sizes: tuple[int, ...]) -> tuple:
    """``packed`` as a tuple of float tuples of ``sizes``; a tuple is returned as it is.

    ``naogait._kernels.ik_step`` keeps the IK's kinematics and view as packed doubles; the
    Python path reads them as the tuples it builds itself (the same floats).
    """
    if type(packed) is tuple:
        return packed
    flat = array("d", packed).tolist()
    out, k = [], 0
    for n in sizes:
        out.append(tuple(flat[k:k + n]))
        k += n
    return tuple(out)
