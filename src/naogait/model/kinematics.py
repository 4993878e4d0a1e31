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
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from naogait.errors import InvalidInput
from naogait.model.joints import JOINT_INDEX, JOINT_NAMES, SIDES
from naogait.model.nao import NaoModel
from naogait.model.transforms import invert_pose, rpy_from_matrix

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
        return "right" if self.support == "left" else "left"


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


def _plan(model: NaoModel) -> list[tuple[int, str, str, np.ndarray, np.ndarray]]:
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


def link_poses_in_torso(model: NaoModel, q_vector: np.ndarray) -> dict[str, np.ndarray]:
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


def com_in_torso(model: NaoModel, link_poses: Mapping[str, np.ndarray]) -> np.ndarray:
    """Whole-body CoM in the torso frame [m] (thesis 3.5)."""
    total = np.zeros(3)
    mass = 0.0
    for name, link in model.links.items():
        t = link_poses[name]
        total += link.mass * (t[:3, :3] @ link.com + t[:3, 3])
        mass += link.mass
    return total / mass


def sole_in_torso(model: NaoModel, link_poses: Mapping[str, np.ndarray], side: str) -> np.ndarray:
    """Pose of ``side``'s sole frame in the torso frame: ankle frame moved by -FootHeight z."""
    t = link_poses[_FOOT_LINK[side]].copy()
    t[:3, 3] -= t[:3, 2] * model.foot.foot_height
    return t


def forward_kinematics(model: NaoModel, q: Mapping[str, float] | np.ndarray | None = None,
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
