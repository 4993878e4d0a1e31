"""Forward kinematics of the NAO (thesis 3.5).

The thesis chains modified Denavit-Hartenberg matrices (3.3, corrected in the errata) from the
torso along each limb. The NAO data file gives the same chain in the Aldebaran form: every
link frame is parallel to the torso at the zero pose and each joint is a translation
``origin`` followed by a rotation about ``axis``; the two parameterisations describe the same
transforms (checked against the URDF in the tests). Per link i:

    T_torso_i = T_torso_parent(i) @ Trans(origin_i) @ Rot(axis_i, q_i)          (thesis 3.4)

The whole-body CoM is the mass-weighted mean of the link CoMs (thesis 3.5). A sole frame is
the ankle frame moved down by FootHeight (thesis 3.6); it has the torso's zero-pose
orientation, so no pre-rotation (3.7) is needed in this parameterisation. Quantities in the
support-sole frame are ``inv(T_torso_sole_support) @ X_torso`` (thesis 3.11, 3.12).

:class:`FastLegKinematics` is the per-cycle path of the inverse kinematics: the same chain for
the legs only, in scalar arithmetic, with the fixed upper body's mass moment precomputed; it
gives the CoM and both soles and equals :func:`forward_kinematics` to rounding. On the NAO's
leg structure (HipRoll, HipPitch and AnkleRoll at the origin of the previous joint, the knee
and the ankle straight below it, parallel pitch axes) it chains the thigh, tibia and foot in
the plane of the pitch joints with summed pitch angles (about half the products, equal to the
general chain to rounding), and it remembers the last result of each leg.
"""

from __future__ import annotations

import math
import struct
from collections.abc import Callable, Mapping
from dataclasses import dataclass

import numpy as np

from naogait.errors import InvalidInput, ModelDataError
from naogait.model.description import NaoDescription
from naogait.model.joints import JOINT_INDEX, JOINT_NAMES, LEG_JOINTS, SIDES, other_side
from naogait.model.transforms import invert_pose, rpy_from_matrix
from naogait.native import kernels as _kernels

_FOOT_LINK = {"left": "LFoot", "right": "RFoot"}


@dataclass(frozen=True)
class KinematicFrame:
    """Body quantities expressed in one reference frame.

    Attributes:
        com: Whole-body centre of mass [m], shape (3,).
        torso: Pose of the torso frame, 4x4.
        sole: ``{"left": 4x4, "right": 4x4}`` poses of the two sole frames.
        links: Link name -> 4x4 pose of the link frame.
    """

    com: np.ndarray
    torso: np.ndarray
    sole: Mapping[str, np.ndarray]
    links: Mapping[str, np.ndarray]

    def torso_rpy(self) -> np.ndarray:
        """Roll, pitch, yaw of the torso in this frame [rad]."""
        return rpy_from_matrix(self.torso[:3, :3])

    def sole_rpy(self, side: str) -> np.ndarray:
        """Roll, pitch, yaw of ``side``'s sole in this frame [rad]."""
        return rpy_from_matrix(self.sole[side][:3, :3])


@dataclass(frozen=True)
class ForwardKinematics(KinematicFrame):
    """Result of :func:`forward_kinematics`: quantities in the support-sole frame.

    Attributes:
        support: ``"left"`` or ``"right"``, the foot whose sole frame is the reference.
        in_torso: The same quantities in the torso frame.
    """

    support: str = "left"
    in_torso: KinematicFrame | None = None

    @property
    def swing(self) -> str:
        """The foot that is not the support."""
        return other_side(self.support)


def joint_vector(q: Mapping[str, float] | np.ndarray | None) -> np.ndarray:
    """Joint angles as a (26,) array in NAOqi order; missing joints are 0.

    ``RHipYawPitch`` follows ``LHipYawPitch`` (one motor). A mapping may give either; giving
    both with different values is an error.

    Raises:
        InvalidInput: unknown joint name, non-finite angle, wrong array shape, or
            conflicting HipYawPitch values.
    """
    if q is None:
        return np.zeros(len(JOINT_NAMES))
    if isinstance(q, Mapping):
        out = np.zeros(len(JOINT_NAMES))
        for name, value in q.items():
            idx = JOINT_INDEX.get(name)
            if idx is None:
                raise InvalidInput(f"q: unknown joint name {name!r}")
            out[idx] = float(value)
        li, ri = JOINT_INDEX["LHipYawPitch"], JOINT_INDEX["RHipYawPitch"]
        if "LHipYawPitch" in q and "RHipYawPitch" in q:
            if abs(out[li] - out[ri]) > 1e-9:
                raise InvalidInput(
                    f"q: RHipYawPitch ({out[ri]}) must equal LHipYawPitch ({out[li]}): "
                    "one motor drives both")
        elif "RHipYawPitch" in q:
            out[li] = out[ri]
        out[ri] = out[li]
    else:
        out = np.array(q, dtype=float)
        if out.shape != (len(JOINT_NAMES),):
            raise InvalidInput(f"q: array must have shape ({len(JOINT_NAMES)},), got {out.shape}")
        out[JOINT_INDEX["RHipYawPitch"]] = out[JOINT_INDEX["LHipYawPitch"]]
    if not np.all(np.isfinite(out)):
        raise InvalidInput(f"q: joint angles must be finite [rad], got {out.tolist()}")
    return out


def _plan(model: NaoDescription) -> list[tuple[int, str, str, np.ndarray, np.ndarray]]:
    """Topologically ordered (q index, parent link, child link, origin, axis) entries."""
    plan = model._cache.get("fk_plan")
    if plan is None:
        plan, placed = [], {"Torso"}
        pending = [j for j in model.joints.values() if j.child_link is not None]
        while pending:
            progressed = False
            for joint in list(pending):
                if joint.parent_link in placed:
                    plan.append((JOINT_INDEX[joint.name], joint.parent_link, joint.child_link,
                                 np.array(joint.origin), np.array(joint.axis)))  # fmt: skip
                    placed.add(joint.child_link)
                    pending.remove(joint)
                    progressed = True
            if not progressed:  # pragma: no cover - the loader validates parents
                raise InvalidInput("model: joint tree is not connected to the Torso")
        model._cache["fk_plan"] = plan
    return plan


def _axis_rotation(axis: np.ndarray, angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    x, y, z = axis
    if x == 1.0:
        return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])
    if y == 1.0:
        return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])
    if z == 1.0:
        return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    v = 1.0 - c
    return np.array(
        [
            [c + x * x * v, x * y * v - z * s, x * z * v + y * s],
            [y * x * v + z * s, c + y * y * v, y * z * v - x * s],
            [z * x * v - y * s, z * y * v + x * s, c + z * z * v],
        ]
    )


def link_poses_in_torso(model: NaoDescription, q_vector: np.ndarray) -> dict[str, np.ndarray]:
    """Pose (4x4) of every link frame in the torso frame for joint angles in NAOqi order."""
    poses = {"Torso": np.eye(4)}
    for qi, parent, child, origin, axis in _plan(model):
        tp = poses[parent]
        t = np.empty((4, 4))
        t[:3, :3] = tp[:3, :3] @ _axis_rotation(axis, q_vector[qi])
        t[:3, 3] = tp[:3, :3] @ origin + tp[:3, 3]
        t[3] = (0.0, 0.0, 0.0, 1.0)
        poses[child] = t
    return poses


def com_in_torso(model: NaoDescription, link_poses: Mapping[str, np.ndarray]) -> np.ndarray:
    """Whole-body CoM in the torso frame [m] (thesis 3.5)."""
    total = np.zeros(3)
    mass = 0.0
    for name, link in model.links.items():
        t = link_poses[name]
        total += link.mass * (t[:3, :3] @ link.com + t[:3, 3])
        mass += link.mass
    return total / mass


def sole_in_torso(model: NaoDescription, link_poses: Mapping[str, np.ndarray],
                  side: str) -> np.ndarray:
    """Pose of ``side``'s sole frame in the torso frame: ankle frame moved by -FootHeight z."""
    t = link_poses[_FOOT_LINK[side]].copy()
    t[:3, 3] -= t[:3, 2] * model.foot.foot_height
    return t


def forward_kinematics(model: NaoDescription, q: Mapping[str, float] | np.ndarray | None = None,
                       support: str = "left") -> ForwardKinematics:
    """Forward kinematics of the whole body (thesis 3.5).

    Args:
        model: The NAO model.
        q: Joint angles [rad], a mapping from NAOqi name (missing joints at 0) or a (26,)
            array in NAOqi order.
        support: ``"left"`` or ``"right"``: the sole frame the result is expressed in.

    Returns:
        CoM, torso, sole and link poses in the support-sole frame, and (``.in_torso``) in
        the torso frame.

    Raises:
        InvalidInput: bad ``q`` (see :func:`joint_vector`) or unknown ``support``.
    """
    if support not in SIDES:
        raise InvalidInput(f"support must be 'left' or 'right', got {support!r}")
    qv = joint_vector(q)
    links_t = link_poses_in_torso(model, qv)
    com_t = com_in_torso(model, links_t)
    soles_t = {side: sole_in_torso(model, links_t, side) for side in SIDES}
    in_torso = KinematicFrame(com=com_t, torso=np.eye(4), sole=soles_t, links=links_t)
    s_from_t = invert_pose(soles_t[support])
    r, p = s_from_t[:3, :3], s_from_t[:3, 3]
    return ForwardKinematics(
        com=r @ com_t + p,
        torso=s_from_t,
        sole={side: s_from_t @ soles_t[side] for side in SIDES},
        links={name: s_from_t @ t for name, t in links_t.items()},
        support=support,
        in_torso=in_torso,
    )


# ---------------------------------------------------------------------- fast leg path
#: Leg joints hip to ankle and the rotation axis each one must have for the fast path
#: (HipYawPitch: any axis in the y-z plane; the rest along x or y of the parent frame).
_FAST_LEG_AXES: tuple[tuple[str, tuple[float, float, float] | None], ...] = (
    ("HipYawPitch", None), ("HipRoll", (1.0, 0.0, 0.0)), ("HipPitch", (0.0, 1.0, 0.0)),
    ("KneePitch", (0.0, 1.0, 0.0)), ("AnklePitch", (0.0, 1.0, 0.0)),
    ("AnkleRoll", (1.0, 0.0, 0.0)),
)  # fmt: skip

#: Tolerance on the axis checks of the fast path [-] (axes are unit vectors).
_AXIS_TOLERANCE = 1e-9


def leg_link_names(side: str) -> tuple[str, ...]:
    """Links moved by ``side``'s leg joints, hip to foot (Aldebaran names)."""
    p = "L" if side == "left" else "R"
    return tuple(f"{p}{n}" for n in ("Pelvis", "Hip", "Thigh", "Tibia", "AnklePitch", "Foot"))


class FastLegKinematics:
    """Forward kinematics of both legs in unrolled float arithmetic, upper body fixed.

    The per-cycle inverse kinematics needs, for one joint configuration, only the whole-body
    CoM and the two sole poses in the torso frame. With the head and arms held in a fixed
    posture, their mass moment ``sum_i m_i C_i`` (thesis 3.4, 3.5) is constant and is computed
    once here; each call then chains the six leg joints of each side with the same
    ``Trans(origin) Rot(axis, q)`` products as :func:`link_poses_in_torso`, written out as
    scalar arithmetic (a numpy call on a 3x3 costs about 1 us in CPython, more than the
    arithmetic it does). Results equal :func:`forward_kinematics` to rounding (tested).

    Rotations are 9-tuples in row-major order, positions 3-tuples, all in the torso frame.

    Args:
        model: The NAO model. Its legs must have the NAO structure (HipYawPitch axis in the
            torso's y-z plane, roll joints about x, pitch joints about y).
        upper_body_q: Joint angles in NAOqi order, (26,) [rad]; only the non-leg entries are
            used (they fix the head and arm posture).

    Raises:
        ModelDataError: the model's legs do not have the NAO joint structure.
    """

    def __init__(self, model: NaoDescription, upper_body_q: np.ndarray) -> None:
        qv = np.asarray(upper_body_q, dtype=float)
        leg_links = set(leg_link_names("left")) | set(leg_link_names("right"))
        poses = link_poses_in_torso(model, qv)
        moment = np.zeros(3)
        for name, link in model.links.items():
            if name not in leg_links:
                t = poses[name]
                moment += link.mass * (t[:3, :3] @ link.com + t[:3, 3])
        self.total_mass: float = model.total_mass
        self.upper_body_moment: tuple[float, float, float] = tuple(float(v) for v in moment)
        self.foot_height: float = model.foot.foot_height
        self._params: dict[str, tuple[float, ...]] = {}
        self.hip_in_torso: dict[str, tuple[float, float, float]] = {}
        self.leg_mass: dict[str, float] = {}
        for side in SIDES:
            prefix = "L" if side == "left" else "R"
            values: list[float] = []
            for k, (short, axis_needed) in enumerate(_FAST_LEG_AXES):
                joint = model.joints[prefix + short]
                axis = np.asarray(joint.axis, dtype=float)
                if axis_needed is None:
                    if abs(axis[0]) > _AXIS_TOLERANCE:
                        raise ModelDataError(
                            f"joints.{joint.name}.axis: the leg kinematics needs an axis in "
                            f"the y-z plane, got {axis.tolist()}")
                    origin_values = [float(v) for v in joint.origin]
                    values += [*origin_values, float(axis[1]), float(axis[2])]
                    self.hip_in_torso[side] = tuple(origin_values)
                else:
                    if np.max(np.abs(axis - np.array(axis_needed))) > _AXIS_TOLERANCE:
                        raise ModelDataError(
                            f"joints.{joint.name}.axis: the leg kinematics needs "
                            f"{list(axis_needed)}, got {axis.tolist()}")
                    if k > 0:
                        values += [float(v) for v in joint.origin]
            mass = 0.0
            for link_name in leg_link_names(side):
                link = model.links[link_name]
                values.append(link.mass)
                values += [float(link.mass * c) for c in link.com]
                mass += link.mass
            values.append(self.foot_height)
            self._params[side] = tuple(values)
            self.leg_mass[side] = mass
        self._chains: dict[str, tuple[_Chain, tuple[float, ...]]] = {
            side: _chain_for(self._params[side]) for side in SIDES}
        self._memo: dict[str, list] = {side: [None, None] for side in SIDES}  # (angles, result)
        #: Per side, the parameters of the compiled NAO chain, or ``None`` (a Python chain).
        self.compiled_params = {side: p if _kernels is not None and c is _kernels.nao_leg_chain
                                else None for side, (c, p) in self._chains.items()}  # fmt: skip
        self._left_chain, self._left_params = self._chains["left"]
        self._right_chain, self._right_params = self._chains["right"]

    def _leg(self, side: str, q: tuple[float, ...]) -> _LegResult:
        """The chain of ``side`` at the six angles ``q``, or the last result if ``q`` repeats.

        Two legs' calls in a cycle often read the same angles (the torso kinematics and the
        capture point both use the measured support leg). A repeat is the same floats bit for
        bit (``==`` and, for a zero, the same sign), so the remembered result is exact.
        """
        memo = self._memo[side]
        last = memo[0]
        # with a zero, the same zero signs: packed doubles compare 7 times faster than copysign
        if q == last and (0.0 not in q or _pack_six(*q) == _pack_six(*last)):
            return memo[1]
        chain, params = self._chains[side]
        out = chain(params, *q)
        memo[0], memo[1] = q, out
        return out

    def leg(self, side: str, q: tuple[float, ...] | list[float]) -> tuple[
            tuple[float, float, float], tuple[float, ...], tuple[float, float, float]]:
        """Mass moment, sole rotation and sole position of one leg in the torso frame.

        Args:
            side: ``"left"`` or ``"right"``.
            q: The six leg angles hip to ankle [rad]: HipYawPitch, HipRoll, HipPitch,
                KneePitch, AnklePitch, AnkleRoll.

        Returns:
            ``(sum_i m_i C_i [kg m], R_torso_sole (9-tuple), p_torso_sole [m])``.
        """
        return self._leg(side, (q[0], q[1], q[2], q[3], q[4], q[5]))

    def com_and_soles(self, q_left: tuple[float, ...] | list[float],
                      q_right: tuple[float, ...] | list[float]) -> tuple[
            tuple[float, float, float], tuple[float, ...], tuple[float, float, float],
            tuple[float, ...], tuple[float, float, float]]:
        """Whole-body CoM and both sole poses in the torso frame (thesis 3.5, 3.6).

        Args:
            q_left: Left leg angles hip to ankle [rad] (see :meth:`leg`).
            q_right: Right leg angles hip to ankle [rad].

        Returns:
            ``(com [m], R_left (9-tuple), p_left [m], R_right, p_right)``, torso frame.
        """
        (ml, rl, pl) = self._leg("left", tuple(q_left))
        (mr, rr, pr) = self._leg("right", tuple(q_right))
        um = self.upper_body_moment
        inv_m = 1.0 / self.total_mass
        com = ((um[0] + ml[0] + mr[0]) * inv_m, (um[1] + ml[1] + mr[1]) * inv_m,
               (um[2] + ml[2] + mr[2]) * inv_m)  # fmt: skip
        return com, rl, pl, rr, pr

    def fresh_com_and_soles(self, q_left: tuple[float, ...],
                            q_right: tuple[float, ...]) -> _ComAndSoles:
        """:meth:`com_and_soles` of new angles, without the memo.

        Both chains are evaluated, the memo neither read nor written: the inverse kinematics'
        solutions differ every call, the memo keeps the measured legs the sensing reads.
        ``q_left`` and ``q_right`` are tuples of six angles each (see :meth:`leg`) [rad].
        """
        (ml, rl, pl) = self._left_chain(self._left_params, *q_left)
        (mr, rr, pr) = self._right_chain(self._right_params, *q_right)
        um = self.upper_body_moment
        inv_m = 1.0 / self.total_mass
        com = ((um[0] + ml[0] + mr[0]) * inv_m, (um[1] + ml[1] + mr[1]) * inv_m,
               (um[2] + ml[2] + mr[2]) * inv_m)  # fmt: skip
        return com, rl, pl, rr, pr

    def com_and_soles_numpy(self, q: Mapping[str, float] | np.ndarray) -> tuple[
            np.ndarray, dict[str, np.ndarray]]:
        """:meth:`com_and_soles` from a full joint vector, as numpy arrays.

        The upper-body entries of ``q`` are ignored (the posture is fixed at construction).

        Returns:
            ``(com (3,), {"left": 4x4, "right": 4x4})`` in the torso frame.
        """
        qv = joint_vector(q)
        legs = [[float(qv[JOINT_INDEX[n]]) for n in LEG_JOINTS[side]] for side in SIDES]
        com, rl, pl, rr, pr = self.com_and_soles(legs[0], legs[1])
        soles = {}
        for side, r, p in (("left", rl, pl), ("right", rr, pr)):
            t = np.eye(4)
            t[:3, :3] = np.array(r).reshape(3, 3)
            t[:3, 3] = p
            soles[side] = t
        return np.array(com), soles


def _leg_chain(params: tuple[float, ...], q1: float, q2: float, q3: float, q4: float,
               q5: float, q6: float) -> tuple[tuple[float, float, float], tuple[float, ...],
                                              tuple[float, float, float]]:
    """One leg, torso to sole: ``T_i = T_(i-1) Trans(o_i) Rot(axis_i, q_i)`` (thesis 3.4, 3.6).

    Joint 1 rotates about (0, ay, az) (Rodrigues' formula), joints 2 and 6 about x, joints
    3-5 about y. Returns the links' mass moment ``sum m_i (p_i + R_i c_i)``, the sole rotation
    (row-major 9-tuple) and the sole position (ankle moved by -FootHeight along its z axis).
    """
    (px, py, pz, ay, az,
     o2x, o2y, o2z, o3x, o3y, o3z, o4x, o4y, o4z, o5x, o5y, o5z, o6x, o6y, o6z,
     m1, k1x, k1y, k1z, m2, k2x, k2y, k2z, m3, k3x, k3y, k3z,
     m4, k4x, k4y, k4z, m5, k5x, k5y, k5z, m6, k6x, k6y, k6z, fh) = params  # fmt: skip
    cos, sin = math.cos, math.sin
    # Joint 1: rotation about (0, ay, az).
    c, s = cos(q1), sin(q1)
    v = 1.0 - c
    a00, a01, a02 = c, -az * s, ay * s
    a10, a11, a12 = az * s, c + ay * ay * v, ay * az * v
    a20, a21, a22 = -ay * s, ay * az * v, c + az * az * v
    mx = m1 * px + a00 * k1x + a01 * k1y + a02 * k1z
    my = m1 * py + a10 * k1x + a11 * k1y + a12 * k1z
    mz = m1 * pz + a20 * k1x + a21 * k1y + a22 * k1z
    # Joint 2: translate by o2, roll about x (columns 1 and 2 mix).
    px += a00 * o2x + a01 * o2y + a02 * o2z
    py += a10 * o2x + a11 * o2y + a12 * o2z
    pz += a20 * o2x + a21 * o2y + a22 * o2z
    c, s = cos(q2), sin(q2)
    a01, a02 = c * a01 + s * a02, c * a02 - s * a01
    a11, a12 = c * a11 + s * a12, c * a12 - s * a11
    a21, a22 = c * a21 + s * a22, c * a22 - s * a21
    mx += m2 * px + a00 * k2x + a01 * k2y + a02 * k2z
    my += m2 * py + a10 * k2x + a11 * k2y + a12 * k2z
    mz += m2 * pz + a20 * k2x + a21 * k2y + a22 * k2z
    # Joint 3: translate by o3, pitch about y (columns 0 and 2 mix).
    px += a00 * o3x + a01 * o3y + a02 * o3z
    py += a10 * o3x + a11 * o3y + a12 * o3z
    pz += a20 * o3x + a21 * o3y + a22 * o3z
    c, s = cos(q3), sin(q3)
    a00, a02 = c * a00 - s * a02, s * a00 + c * a02
    a10, a12 = c * a10 - s * a12, s * a10 + c * a12
    a20, a22 = c * a20 - s * a22, s * a20 + c * a22
    mx += m3 * px + a00 * k3x + a01 * k3y + a02 * k3z
    my += m3 * py + a10 * k3x + a11 * k3y + a12 * k3z
    mz += m3 * pz + a20 * k3x + a21 * k3y + a22 * k3z
    # Joint 4 (knee): translate by o4, pitch about y.
    px += a00 * o4x + a01 * o4y + a02 * o4z
    py += a10 * o4x + a11 * o4y + a12 * o4z
    pz += a20 * o4x + a21 * o4y + a22 * o4z
    c, s = cos(q4), sin(q4)
    a00, a02 = c * a00 - s * a02, s * a00 + c * a02
    a10, a12 = c * a10 - s * a12, s * a10 + c * a12
    a20, a22 = c * a20 - s * a22, s * a20 + c * a22
    mx += m4 * px + a00 * k4x + a01 * k4y + a02 * k4z
    my += m4 * py + a10 * k4x + a11 * k4y + a12 * k4z
    mz += m4 * pz + a20 * k4x + a21 * k4y + a22 * k4z
    # Joint 5 (ankle pitch): translate by o5, pitch about y.
    px += a00 * o5x + a01 * o5y + a02 * o5z
    py += a10 * o5x + a11 * o5y + a12 * o5z
    pz += a20 * o5x + a21 * o5y + a22 * o5z
    c, s = cos(q5), sin(q5)
    a00, a02 = c * a00 - s * a02, s * a00 + c * a02
    a10, a12 = c * a10 - s * a12, s * a10 + c * a12
    a20, a22 = c * a20 - s * a22, s * a20 + c * a22
    mx += m5 * px + a00 * k5x + a01 * k5y + a02 * k5z
    my += m5 * py + a10 * k5x + a11 * k5y + a12 * k5z
    mz += m5 * pz + a20 * k5x + a21 * k5y + a22 * k5z
    # Joint 6 (ankle roll): translate by o6, roll about x.
    px += a00 * o6x + a01 * o6y + a02 * o6z
    py += a10 * o6x + a11 * o6y + a12 * o6z
    pz += a20 * o6x + a21 * o6y + a22 * o6z
    c, s = cos(q6), sin(q6)
    a01, a02 = c * a01 + s * a02, c * a02 - s * a01
    a11, a12 = c * a11 + s * a12, c * a12 - s * a11
    a21, a22 = c * a21 + s * a22, c * a22 - s * a21
    mx += m6 * px + a00 * k6x + a01 * k6y + a02 * k6z
    my += m6 * py + a10 * k6x + a11 * k6y + a12 * k6z
    mz += m6 * pz + a20 * k6x + a21 * k6y + a22 * k6z
    # Sole frame: the ankle moved by FootHeight against the foot's z axis (thesis 3.6).
    return ((mx, my, mz), (a00, a01, a02, a10, a11, a12, a20, a21, a22),
            (px - fh * a02, py - fh * a12, pz - fh * a22))  # fmt: skip


_pack_six = struct.Struct("6d").pack
_LegResult = tuple[tuple[float, float, float], tuple[float, ...], tuple[float, float, float]]
_Chain = Callable[..., _LegResult]
#: ``(com, R_left, p_left, R_right, p_right)`` in the torso frame.
_ComAndSoles = tuple[tuple[float, float, float], tuple[float, ...],
                     tuple[float, float, float], tuple[float, ...], tuple[float, float, float]]


def _chain_for(params: tuple[float, ...]) -> tuple[_Chain, tuple[float, ...]]:
    """The chain for a leg's :func:`_leg_chain` parameters, and its parameters.

    :func:`_nao_leg_chain` where the NAO's offsets allow it (HipRoll, HipPitch and AnkleRoll
    at the previous joint's origin, knee and ankle pitch offsets along z only, a hip origin
    without a negative zero), else the general :func:`_leg_chain`; the former compiled
    (``naogait._kernels.nao_leg_chain``, the same floats) with :mod:`naogait.native`.
    """
    (px, py, pz, ay, az,
     o2x, o2y, o2z, o3x, o3y, o3z, o4x, o4y, o4z, o5x, o5y, o5z, o6x, o6y, o6z,
     m1, k1x, k1y, k1z, m2, k2x, k2y, k2z, m3, k3x, k3y, k3z,
     m4, k4x, k4y, k4z, m5, k5x, k5y, k5z, m6, k6x, k6y, k6z, fh) = params  # fmt: skip
    zero = (o2x, o2y, o2z, o3x, o3y, o3z, o4x, o4y, o5x, o5y, o6x, o6y, o6z)
    if any(v != 0.0 for v in zero) or any(math.copysign(1.0, v) < 0.0 and v == 0.0
                                          for v in (px, py, pz)):  # fmt: skip
        return _leg_chain, params
    # Joint 1's axis products, M_leg p and the moments' sums no rotation of the plane mixes.
    mass = m1 + m2 + m3 + m4 + m5 + m6
    nao = (px, py, pz, ay, az, -ay, -az, ay * ay, ay * az, az * az, o4z, o5z,
           mass * px, mass * py, mass * pz, k1x, k1y, k1z, k2x, k2y + k3y + k4y + k5y, k2z,
           k3x, k3z, m4, k4x, k4z, m5 + m6, k5x + k6x, k5z, k6y, k6z, fh)  # fmt: skip
    return (_nao_leg_chain if _kernels is None else _kernels.nao_leg_chain), nao


def _nao_leg_chain(params: tuple[float, ...], q1: float, q2: float, q3: float, q4: float,
                   q5: float, q6: float) -> _LegResult:
    """:func:`_leg_chain` for the NAO's leg structure, in the plane of the pitch joints.

    HipRoll, HipPitch and AnkleRoll sit at the previous joint's origin and the three pitch
    axes are parallel, so after the hip roll (frame 2, origin at the hip point ``p``) the
    thigh, the tibia and the foot move in one plane: with ``t3 = q3``, ``t4 = q3 + q4``,
    ``t5 = q3 + q4 + q5`` the rotations are ``Ry(t3)``, ``Ry(t4)``, ``Ry(t5)``, the knee is
    at ``l4 (sin t3, 0, cos t3)`` and the ankle ``l5 (sin t4, 0, cos t4)`` below it. The
    mass moment of links 3-6 about ``p`` in frame 2 is

        S = Ry(t3) k3 + Ry(t4) k4 + Ry(t5) (k5 + Rx(q6) k6) + m4 knee + (m5 + m6) ankle

    and, with ``A1 = Rot(axis_1, q1)`` and ``A2 = A1 Rx(q2)``,

        sum_i m_i C_i = M_leg p + A1 (k1 + Rx(q2) (k2 + S)),
        R_sole = A2 Ry(t5) Rx(q6),    p_sole = p + A2 ankle - FootHeight R_sole e_z:

    the transforms of :func:`_leg_chain` (thesis 3.4, 3.6) with about half the products,
    equal to it to rounding (a few 1e-16, tested).
    """
    (px, py, pz, ay, az, nay, naz, ayy, ayz, azz, l4, l5, mpx, mpy, mpz,
     k1x, k1y, k1z, k2x, ky, k2z, k3x, k3z, m4, k4x, k4z, m56, k56x, k5z, k6y, k6z,
     fh) = params  # fmt: skip
    cos, sin = math.cos, math.sin
    # A1: rotation about (0, ay, az) (Rodrigues' formula); it is symmetric in (1, 2), (2, 1).
    c, s = cos(q1), sin(q1)
    v = 1.0 - c
    a00, a01, a02 = c, naz * s, ay * s
    a10, a11, a12 = az * s, c + ayy * v, ayz * v
    a20, a22 = nay * s, c + azz * v
    # A2 = A1 Rx(q2): columns 1 and 2 mix (column 0 is A1's).
    c2, s2 = cos(q2), sin(q2)
    b01, b02 = c2 * a01 + s2 * a02, c2 * a02 - s2 * a01
    b11, b12 = c2 * a11 + s2 * a12, c2 * a12 - s2 * a11
    b21, b22 = c2 * a12 + s2 * a22, c2 * a22 - s2 * a12
    # The pitch plane: cumulative pitch angles t3, t4, t5.
    c3, s3 = cos(q3), sin(q3)
    t = q3 + q4
    c4, s4 = cos(t), sin(t)
    t += q5
    c5, s5 = cos(t), sin(t)
    c6, s6 = cos(q6), sin(q6)
    kx, kz = l4 * s3, l4 * c3              # knee
    ax, az_ = kx + l5 * s4, kz + l5 * c4   # ankle
    # w = k5 + Rx(q6) k6 (x: the constant k5x + k6x); wy is S's y, the constant k2y..k5y in ky.
    wy = ky + c6 * k6y - s6 * k6z
    wz = k5z + s6 * k6y + c6 * k6z
    sx = (k2x + c3 * k3x + s3 * k3z + c4 * k4x + s4 * k4z + c5 * k56x + s5 * wz
          + m4 * kx + m56 * ax)  # fmt: skip
    sz = (k2z - s3 * k3x + c3 * k3z - s4 * k4x + c4 * k4z - s5 * k56x + c5 * wz
          + m4 * kz + m56 * az_)  # fmt: skip
    # u = k1 + Rx(q2) (k2 + S), in frame 1.
    ux, uy, uz = k1x + sx, k1y + c2 * wy - s2 * sz, k1z + s2 * wy + c2 * sz
    # R_sole = A2 M with M = Ry(t5) Rx(q6) = [[c5, s5 s6, s5 c6], [0, c6, -s6],
    # [-s5, c5 s6, c5 c6]].
    m01, m02, m21, m22 = s5 * s6, s5 * c6, c5 * s6, c5 * c6
    r02 = a00 * m02 - b01 * s6 + b02 * m22
    r12 = a10 * m02 - b11 * s6 + b12 * m22
    r22 = a20 * m02 - b21 * s6 + b22 * m22
    return ((mpx + a00 * ux + a01 * uy + a02 * uz, mpy + a10 * ux + a11 * uy + a12 * uz,
             mpz + a20 * ux + a12 * uy + a22 * uz),
            (a00 * c5 - b02 * s5, a00 * m01 + b01 * c6 + b02 * m21, r02,
             a10 * c5 - b12 * s5, a10 * m01 + b11 * c6 + b12 * m21, r12,
             a20 * c5 - b22 * s5, a20 * m01 + b21 * c6 + b22 * m21, r22),
            # The sole: the ankle A2 (ax, 0, az) moved by FootHeight against R_sole e_z.
            (px + a00 * ax + b02 * az_ - fh * r02, py + a10 * ax + b12 * az_ - fh * r12,
             pz + a20 * ax + b22 * az_ - fh * r22))  # fmt: skip
