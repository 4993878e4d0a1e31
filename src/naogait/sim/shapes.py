"""The robot's shapes, placed in the NAO convention of each link whatever its body's axes.

The shapes of :func:`add_robot_shapes` (collision and visual geoms: torso box, head sphere,
limb capsules, soles) are written in the NAO link convention (x forward, y left, z up in the
zero pose; ``model/data/nao_h25_v5.json``) and the sole shapes in the sole frame. A MuJoCo
body need not have those axes (a URDF exported from a CAD tool often gives each link its joint
axis as z): :class:`BodyAxes` maps what is given in a set of axes ``a`` with the same origin as
the body ``b`` into the body frame,

    ``p_b = R_ba p_a``,  ``q_b = q(R_ba) * q_a``,

for positions, capsule end points, camera axes and orientations (``q`` a unit quaternion,
``*`` the quaternion product). When ``R_ba`` is the identity nothing is computed, so the
data-file model (:func:`naogait.sim.builder.build_spec`) gets exactly the values it is written
with.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import mujoco
import numpy as np

from naogait.sim.soles import sole_pads

if TYPE_CHECKING:
    from naogait.model.nao import NaoModel
    from naogait.sim.builder import RobotFrames, SceneConfig
    from naogait.sim.gap import ContactConfig

__all__ = ["BodyAxes", "Materials", "add_robot_shapes", "matrix_quat"]


@dataclass
class Materials:
    """Colours of the robot (NAO: white shell, grey joints and feet, dark visor)."""

    shell: tuple = (0.93, 0.93, 0.95, 1.0)
    joint: tuple = (0.45, 0.47, 0.50, 1.0)
    foot: tuple = (0.30, 0.32, 0.35, 1.0)
    accent: tuple = (0.95, 0.55, 0.15, 1.0)
    visor: tuple = (0.10, 0.10, 0.12, 1.0)
    ball: tuple = (0.95, 0.95, 0.30, 1.0)
    extra: dict = field(default_factory=dict)


def matrix_quat(rotation: np.ndarray) -> np.ndarray:
    """Unit quaternion (w, x, y, z) of a rotation matrix, (4,)."""
    quat = np.empty(4)
    mujoco.mju_mat2Quat(quat, np.ascontiguousarray(rotation, dtype=float).reshape(-1))
    return quat


class BodyAxes:
    """A body and the axes ``a`` its shapes are given in: ``R_ba``, the axes in the body frame.

    Args:
        body: The MuJoCo body.
        rotation: ``R_ba`` (3x3): columns are the axes ``a`` in body coordinates.
    """

    def __init__(self, body: mujoco.MjsBody, rotation: np.ndarray) -> None:
        self.body = body
        rot = np.asarray(rotation, dtype=float)
        self._rot = None if np.array_equal(rot, np.eye(3)) else rot
        self._quat = None if self._rot is None else matrix_quat(rot)

    def local(self, p_b) -> np.ndarray:
        """``p_a = R_ba^T p_b`` [m], (3,)."""
        p_b = np.asarray(p_b, dtype=float)
        return p_b if self._rot is None else self._rot.T @ p_b

    def _placed(self, kwargs: dict) -> dict:
        """``kwargs`` with ``pos``, ``fromto``, ``xyaxes`` or ``quat`` in the body frame."""
        if self._rot is None:
            return kwargs
        rot = self._rot
        out = dict(kwargs)
        if "pos" in out:
            out["pos"] = (rot @ np.asarray(out["pos"], dtype=float)).tolist()
        if "fromto" in out:  # the end points give the orientation
            ends = np.asarray(out["fromto"], dtype=float).reshape(2, 3)
            out["fromto"] = (ends @ rot.T).reshape(-1).tolist()
        elif "xyaxes" in out:
            axes = np.asarray(out["xyaxes"], dtype=float).reshape(2, 3)
            out["xyaxes"] = (axes @ rot.T).reshape(-1).tolist()
        else:
            quat = np.empty(4)
            mujoco.mju_mulQuat(quat, self._quat,
                               np.asarray(out.get("quat", (1.0, 0.0, 0.0, 0.0)), dtype=float))
            out["quat"] = quat.tolist()
        return out

    def add_geom(self, **kwargs) -> mujoco.MjsGeom:
        """``body.add_geom`` with the placement given in the axes ``a``."""
        return self.body.add_geom(**self._placed(kwargs))

    def add_frame_site(self, position, **kwargs) -> mujoco.MjsSite:
        """``body.add_site``: a site with the axes ``a`` at ``position`` (body coordinates) [m]."""
        if self._quat is not None:
            kwargs["quat"] = self._quat.tolist()
        return self.body.add_site(pos=list(position), **kwargs)

    def add_camera(self, **kwargs) -> mujoco.MjsCamera:
        """``body.add_camera`` with ``pos`` and ``xyaxes`` given in the axes ``a``."""
        return self.body.add_camera(**self._placed(kwargs))


def _capsule(axes: BodyAxes, name: str, a, b, radius: float, rgba) -> None:
    axes.add_geom(name=name, type=mujoco.mjtGeom.mjGEOM_CAPSULE,
                  fromto=[*a, *b], size=[radius, 0.0, 0.0], rgba=list(rgba),
                  contype=1, conaffinity=0, density=0.0)  # fmt: skip


def _visual(axes: BodyAxes, **kwargs) -> None:
    axes.add_geom(contype=0, conaffinity=0, density=0.0, group=1, **kwargs)


def add_robot_shapes(spec: mujoco.MjSpec, model: NaoModel, frames: RobotFrames,
                     scene: SceneConfig, colors: Materials, contact: ContactConfig) -> None:
    """Collision and visual shapes of the robot, each in its link's NAO convention.

    The torso box and the head sphere come from ``scene``, the limb capsules run from a link's
    origin to its child joint's origin in the data file (``model.joints[...].origin``), the
    soles from the ``model`` foot outline at the sole frames of ``frames``
    (:func:`_add_sole`).
    """
    lb = frames.link_body

    def axes(link: str) -> BodyAxes:
        return BodyAxes(spec.body(lb[link]), frames.link_axes(link))

    box = scene.torso_box
    torso = axes("Torso")
    torso.add_geom(name="torso", type=mujoco.mjtGeom.mjGEOM_BOX,
                   pos=[(box[0] + box[1]) / 2, (box[2] + box[3]) / 2, (box[4] + box[5]) / 2],
                   size=[(box[1] - box[0]) / 2, (box[3] - box[2]) / 2, (box[5] - box[4]) / 2],
                   rgba=list(colors.shell), contype=1, conaffinity=0, density=0.0)
    _visual(torso, type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[0.018, 0, 0],
            pos=[box[1] - 0.004, 0.0, 0.06], rgba=list(colors.accent))  # chest button
    for sign in (1.0, -1.0):
        _visual(torso, type=mujoco.mjtGeom.mjGEOM_CYLINDER, size=[0.03, 0.012, 0],
                pos=[0.0, sign * (model.lengths["ShoulderOffsetY"] - 0.012),
                     model.lengths["ShoulderOffsetZ"]],
                quat=[0.7071068, 0.7071068, 0.0, 0.0], rgba=list(colors.joint))
    hx, hy, hz, hr = scene.head_sphere
    head = axes("Head")
    head.add_geom(name="head", type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[hr, 0, 0],
                  pos=[hx, hy, hz], rgba=list(colors.shell), contype=1, conaffinity=0,
                  density=0.0)
    _visual(head, type=mujoco.mjtGeom.mjGEOM_ELLIPSOID, size=[0.02, 0.05, 0.022],
            pos=[hx + hr - 0.014, hy, hz + 0.008], rgba=list(colors.visor))
    for prefix in ("L", "R"):
        j = model.joints
        _capsule(axes(f"{prefix}Thigh"), f"{prefix}Thigh", [0, 0, 0],
                 list(j[f"{prefix}KneePitch"].origin), scene.thigh_radius, colors.shell)
        tibia = axes(f"{prefix}Tibia")
        _capsule(tibia, f"{prefix}Tibia", [0, 0, 0],
                 list(j[f"{prefix}AnklePitch"].origin), scene.tibia_radius, colors.shell)
        _visual(tibia, type=mujoco.mjtGeom.mjGEOM_SPHERE,
                size=[scene.tibia_radius + 0.004, 0, 0], rgba=list(colors.joint))
        _capsule(axes(f"{prefix}Bicep"), f"{prefix}Bicep", [0.01, 0, 0],
                 list(j[f"{prefix}ElbowYaw"].origin), scene.arm_radius, colors.shell)
        _capsule(axes(f"{prefix}ForeArm"), f"{prefix}ForeArm", [0, 0, 0],
                 list(j[f"{prefix}WristYaw"].origin), scene.forearm_radius, colors.shell)
        _capsule(axes(f"{prefix}Hand"), f"{prefix}Hand", [0, 0, 0],
                 list(j[f"{prefix}Hand"].origin), scene.forearm_radius * 0.9, colors.joint)
        side = "left" if prefix == "L" else "right"
        sole = frames.sole[side]
        # The sole shapes are given in the sole frame's axes at the foot body's origin, where
        # the sole frame's origin is R_bs^T p_bs.
        in_sole = BodyAxes(spec.body(lb[f"{prefix}Foot"]), sole.rotation)
        _add_sole(in_sole, prefix, model.foot.sole_rectangle(side),
                  model.foot.sole_outline(side), in_sole.local(sole.position), contact, scene,
                  colors)


def _add_sole(foot: BodyAxes, prefix: str, rectangle: tuple[float, float, float, float],
              outline: np.ndarray, sole: np.ndarray, contact: ContactConfig,
              scene: SceneConfig, colors: Materials) -> None:
    """The sole plate of one foot and the shapes it touches the floor with.

    ``foot`` has the sole frame's axes; ``sole`` is the sole frame's origin in them [m].
    ``contact.sole == "box"``: the plate itself (the outline's bounding box) is the collision
    shape ``<prefix>Sole``; ``"outline"``: spheres of radius ``scene.sole_pad_radius`` on the
    vertices of :func:`~naogait.sim.soles.sole_pads`, their bottoms on the sole plane,
    ``<prefix>SolePad<k>``, and the plate is only drawn. The collision shapes carry
    ``contact.solref`` and the floor's friction, with priority over the floor's contact
    parameters.
    """
    x0, x1, y0, y1 = rectangle
    t = scene.sole_thickness
    plate = {"pos": [sole[0] + (x0 + x1) / 2, sole[1] + (y0 + y1) / 2, sole[2] + t / 2],
             "size": [(x1 - x0) / 2, (y1 - y0) / 2, t / 2], "rgba": list(colors.foot)}
    touch = {"contype": 3, "conaffinity": 2, "density": 0.0, "priority": 1,
             "solref": list(contact.solref), "friction": list(scene.floor_friction)}
    if contact.sole == "box":
        foot.add_geom(name=f"{prefix}Sole", type=mujoco.mjtGeom.mjGEOM_BOX, **plate, **touch)
    else:
        _visual(foot, type=mujoco.mjtGeom.mjGEOM_BOX, **plate)
        r = scene.sole_pad_radius
        for k, (x, y) in enumerate(sole_pads(outline)):
            foot.add_geom(name=f"{prefix}SolePad{k}", type=mujoco.mjtGeom.mjGEOM_SPHERE,
                          size=[r, 0.0, 0.0], pos=[sole[0] + x, sole[1] + y, sole[2] + r],
                          rgba=list(colors.foot), group=3, **touch)  # fmt: skip
    top = -sole[2] - t
    _visual(foot, type=mujoco.mjtGeom.mjGEOM_BOX,
            pos=[sole[0] + (x0 + x1) / 2 - 0.01, sole[1] + (y0 + y1) / 2,
                 sole[2] + t + top * 0.35],
            size=[(x1 - x0) / 2 - 0.015, (y1 - y0) / 2 - 0.006, top * 0.35],
            rgba=list(colors.shell))  # fmt: skip
