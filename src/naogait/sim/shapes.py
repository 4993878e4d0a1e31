"""The robot's collision and visual shapes, each in its link's NAO axes.

Torso box, head sphere, limb capsules and the soles (:func:`add_robot_shapes`) are written in
the NAO link convention, the sole shapes in the sole frame;
:class:`~naogait.sim.frames.BodyAxes` puts them into bodies whose axes may differ.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Protocol

import mujoco
import numpy as np

from naogait.sim.frames import BodyAxes, RobotFrames
from naogait.sim.soles import sole_pads

if TYPE_CHECKING:
    from naogait.model.nao import NaoModel
    from naogait.sim.gap import ContactConfig

__all__ = ["Materials", "ShapeSizes", "add_robot_shapes"]


class ShapeSizes(Protocol):
    """The sizes the shapes take from the scene (:class:`naogait.sim.builder.SceneConfig`).

    Attributes:
        torso_box: Torso box (x_min, x_max, y_min, y_max, z_min, z_max), torso frame [m].
        head_sphere: Head sphere (x, y, z, radius), head frame [m].
        thigh_radius, tibia_radius, arm_radius, forearm_radius: Capsule radii [m].
        sole_thickness: Height of the sole plate [m].
        sole_pad_radius: Radius of the outline's contact pads [m].
        floor_friction: Sliding, torsional, rolling friction of the sole-floor contact.
    """

    torso_box: tuple[float, float, float, float, float, float]
    head_sphere: tuple[float, float, float, float]
    thigh_radius: float
    tibia_radius: float
    arm_radius: float
    forearm_radius: float
    sole_thickness: float
    sole_pad_radius: float
    floor_friction: tuple[float, float, float]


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


def _capsule(axes: BodyAxes, name: str, a, b, radius: float, rgba) -> None:
    axes.add_geom(name=name, type=mujoco.mjtGeom.mjGEOM_CAPSULE,
                  fromto=[*a, *b], size=[radius, 0.0, 0.0], rgba=list(rgba),
                  contype=1, conaffinity=0, density=0.0)  # fmt: skip


def _visual(axes: BodyAxes, **kwargs) -> None:
    axes.add_geom(contype=0, conaffinity=0, density=0.0, group=1, **kwargs)


def add_robot_shapes(spec: mujoco.MjSpec, model: NaoModel, frames: RobotFrames,
                     scene: ShapeSizes, colors: Materials, contact: ContactConfig) -> None:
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
              scene: ShapeSizes, colors: Materials) -> None:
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
