"""The simulated NAO from an external URDF (``Simulation.from_urdf``).

The description must use NAOqi joint names (all 26) and the ROS frame names ``torso``,
``l_sole`` and ``r_sole``, as the ros-naoqi NAO URDFs do (``shared/nao/urdf/nao_v5.urdf``).
What the URDF supplies: the kinematic tree, link masses, CoMs and inertias, joint axes and
limits, the sole frames and, where present, the FSR (``LFsrFL_frame`` ...) and IMU
(``ImuTorsoAccelerometer_frame``, ``ImuTorsoGyrometer_frame``) positions.

Frames may be rotated: a joint origin may carry any ``rpy`` (a description exported from
Webots or a CAD tool often gives each link its joint axis as z), and a sole, FSR or IMU frame
may hang on a chain of fixed joints. A frame's pose in the link it hangs from is the product
of the fixed joints' origins, ``T_link_frame = T_link_a T_a_b ... T_y_frame`` (each
``T = [R(rpy), xyz]``, ``R(rpy) = Rz(yaw) Ry(pitch) Rx(roll)``), which is also where MuJoCo
fuses such frames. The simulator works in the NAO link convention (x forward, y left, z up in
the zero pose; ``shared/nao/README.md``), so :func:`nao_axes` finds each link's NAO axes
in its URDF frame from the zero pose (:class:`~naogait.sim.frames.RobotFrames`); the sole
frames keep their URDF pose, the FSR and IMU frames give positions, and the IMU reads along
the torso's NAO axes (the NAO's inertial board reports in the torso frame).

What is replaced or added, before MuJoCo's URDF importer runs:

* visual and collision elements are dropped (their meshes are not shipped; MuJoCo cannot read
  ``.dae`` anyway); the collision shapes of :func:`naogait.sim.builder.finish_spec` (sole boxes
  from the ``NaoModel`` foot outline at the URDF sole frames, limb capsules) replace them;
* the finger joints that mimic ``LHand``/``RHand`` and their 2e-6 kg placeholder links are
  removed (tiny moving bodies destabilise the integrator, ``shared/notes/tooling.md``); the
  hand-opening joint stays;
* a massless root link fixed to ``torso`` (``base_link``) is removed so ``torso`` is the root;
  it gets the floating base, upright in ``qpos0``;
* the URDF ``effort`` limits are not used as joint force limits: their meaning is undocumented
  (``shared/nao/servos.md``); the servo model of the reality gap applies instead;
* servos, gear play, sensors, floor, ball and camera are added by ``finish_spec``.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections.abc import Iterable, Mapping
from pathlib import Path

import mujoco
import numpy as np

from naogait.errors import InvalidInput
from naogait.model.joints import JOINT_NAMES
from naogait.model.nao import FSR_NAMES, NaoModel
from naogait.sim.builder import FSR_SITES, SceneConfig, finish_spec
from naogait.sim.frames import FramePose, RobotFrames, matrix_quat
from naogait.sim.gap import RealityGap

_SOLE_FRAMES = {"left": "l_sole", "right": "r_sole"}
_IMU_FRAMES = ("ImuTorsoAccelerometer_frame", "ImuTorsoGyrometer_frame")

#: Largest angle between the two sole frames in the zero pose [rad]: the NAO convention has
#: them parallel; 1e-3 rad admits angles written to four decimals (1.5708 for pi/2).
SOLE_PARALLEL_TOLERANCE = 1e-3

#: A rigid transform ``(R, p)``: ``x_parent = R x_child + p`` (R 3x3, p [m] (3,)).
Transform = tuple[np.ndarray, np.ndarray]


def rpy_matrix(rpy: np.ndarray) -> np.ndarray:
    """URDF roll-pitch-yaw [rad] as a rotation matrix: ``R = Rz(yaw) Ry(pitch) Rx(roll)``."""
    cr, sr = math.cos(rpy[0]), math.sin(rpy[0])
    cp, sp = math.cos(rpy[1]), math.sin(rpy[1])
    cy, sy = math.cos(rpy[2]), math.sin(rpy[2])
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [-sp, cp * sr, cp * cr]])  # fmt: skip


def _triple(element: ET.Element, attr: str, unit: str, where: str) -> np.ndarray:
    text = element.get(attr, "0 0 0")
    try:
        values = np.array([float(v) for v in text.split()])
    except ValueError:
        values = np.empty(0)
    if values.shape != (3,) or not np.all(np.isfinite(values)):
        raise InvalidInput(f"{where} <origin {attr}> must be 3 finite numbers {unit}, "
                           f"got {text!r}")
    return values


def _origin(joint: ET.Element, where: str) -> Transform:
    """``T_parent_child`` of a joint at zero from its ``<origin xyz rpy>``."""
    origin = joint.find("origin")
    if origin is None:
        return np.eye(3), np.zeros(3)
    what = f"{where}: joint {joint.get('name')!r}"
    return rpy_matrix(_triple(origin, "rpy", "[rad]", what)), _triple(origin, "xyz", "[m]", what)


def _walk_up(link: str, stop: str, parent_joint: Mapping[str, ET.Element],
             origins: Mapping[str, Transform], fixed_only: bool, where: str
             ) -> tuple[str, Transform]:  # fmt: skip
    """From ``link`` towards the root: the ancestor reached and ``T_ancestor_link``.

    ``T_ancestor_link = T_ancestor_a T_a_b ... T_y_link`` over the joints at zero. The walk
    stops at ``stop``, at the root, or (``fixed_only``) before the first joint that moves.
    """
    rot, pos = np.eye(3), np.zeros(3)
    seen = {link}
    while link != stop:
        joint = parent_joint.get(link)
        if joint is None or (fixed_only and joint.get("type") != "fixed"):
            break
        r, p = origins[joint.get("name")]
        rot, pos = r @ rot, r @ pos + p
        link = joint.find("parent").get("link")
        if link in seen:
            raise InvalidInput(f"{where}: joint {joint.get('name')!r} closes a kinematic loop")
        seen.add(link)
    return link, (rot, pos)


def nao_axes(links: Iterable[str], parent_joint: Mapping[str, ET.Element],
             origins: Mapping[str, Transform], where: str) -> dict[str, np.ndarray]:
    """Each link's NAO axes in its URDF frame, ``R_b_nao`` (3x3), from the zero pose.

    In the NAO convention every link frame is parallel to the torso frame in the zero pose,
    and the sole frames (x forward, z up) are too: the NAO axes of every link are the left
    sole frame's axes in the zero pose. With ``R_t_b`` the URDF frame of link ``b`` and
    ``R_t_s`` the left sole frame in the torso's URDF frame (products of the joint origins'
    rotations from the torso, all joints at zero: ``R_t_b = R_t_a R_a_c ... R_y_b``),

        ``R_b_nao = R_t_b^T R_t_s``

    (the torso's is ``R_t_s``). The right sole frame must agree with the left within
    :data:`SOLE_PARALLEL_TOLERANCE`.

    Args:
        links: URDF link names; those not below ``torso`` are left out of the result.
        parent_joint: URDF link name -> the joint it is the child of.
        origins: URDF joint name -> its origin ``T_parent_child``.
        where: The file, for messages.

    Returns:
        URDF link name -> ``R_b_nao`` for the links below ``torso`` (and ``torso``).

    Raises:
        InvalidInput: the sole frames are not below ``torso`` or not parallel in the zero
            pose.
    """
    zero_pose = {}
    for link in links:
        top, (rot, _) = _walk_up(link, "torso", parent_joint, origins, False, where)
        if top == "torso":
            zero_pose[link] = rot
    for frame in _SOLE_FRAMES.values():
        if frame not in zero_pose:
            raise InvalidInput(f"{where}: frame {frame!r} must be below 'torso'")
    left, right = zero_pose["l_sole"], zero_pose["r_sole"]
    cos_angle = 0.5 * (float(np.trace(left.T @ right)) - 1.0)
    angle = math.acos(min(1.0, max(-1.0, cos_angle)))
    if angle > SOLE_PARALLEL_TOLERANCE:
        raise InvalidInput(f"{where}: the frames 'l_sole' and 'r_sole' must be parallel in the "
                           f"zero pose (within {SOLE_PARALLEL_TOLERANCE} rad), they are "
                           f"{angle:.4g} rad apart")
    return {link: rot.T @ left for link, rot in zero_pose.items()}


def spec_from_urdf(path: str | Path, model: NaoModel, gap: RealityGap,
                   scene: SceneConfig | None = None) -> tuple[mujoco.MjSpec, RobotFrames]:
    """Build the simulation spec from a NAO URDF (see the module docstring).

    Args:
        path: URDF file.
        model: NAO model for the parts the URDF lacks (sole outline, shape sizes, default FSR
            and IMU positions).
        gap: Reality gap (servo and play parameters).
        scene: Physics options and shapes.

    Returns:
        The spec, ready to compile, and its :class:`~naogait.sim.frames.RobotFrames`.

    Raises:
        InvalidInput: the file does not exist, is not a URDF, lacks a NAOqi joint, a link of
            ``model`` or one of the frames ``torso``, ``l_sole``, ``r_sole``, has a malformed
            joint origin, a sole, FSR or IMU frame that does not hang on fixed joints from its
            foot or the torso, or sole frames that are not parallel in the zero pose.
    """
    path = Path(path)
    if not path.is_file():
        raise InvalidInput(f"URDF file {str(path)!r} does not exist")
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as exc:
        raise InvalidInput(f"{path}: not valid XML ({exc})") from exc
    if root.tag != "robot":
        raise InvalidInput(f"{path}: root element must be <robot>, got <{root.tag}>")
    links = {link.get("name"): link for link in root.findall("link")}
    joints = {joint.get("name"): joint for joint in root.findall("joint")}
    missing = [n for n in JOINT_NAMES if n not in joints]
    if missing:
        raise InvalidInput(f"{path}: URDF lacks the NAOqi joints {missing}")
    for frame in ("torso", *_SOLE_FRAMES.values()):
        if frame not in links:
            raise InvalidInput(f"{path}: URDF lacks the frame (link) {frame!r}")
    frames = _robot_frames(links, joints, model, str(path))

    # Strip what cannot or should not be imported.
    for link in root.findall("link"):
        for tag in ("visual", "collision"):
            for el in link.findall(tag):
                link.remove(el)
    for tag in ("gazebo", "transmission", "mujoco"):
        for el in root.findall(tag):
            root.remove(el)
    hands = {"LHand", "RHand"}
    removed_links: set[str] = set()
    for joint in list(joints.values()):
        mimic = joint.find("mimic")
        if mimic is not None and mimic.get("joint") in hands:
            root.remove(joint)
            removed_links.add(joint.find("child").get("link"))
    parent_joint = _parent_joints(joints)
    torso_parent = parent_joint.get("torso")
    if torso_parent is not None:
        parent = torso_parent.find("parent").get("link")
        plink = links.get(parent)
        if torso_parent.get("type") != "fixed" or plink is None or plink.find("inertial") \
                is not None or parent in parent_joint:
            raise InvalidInput(f"{path}: 'torso' must be the root link or hang on a fixed "
                               f"joint from a massless root")
        root.remove(torso_parent)
        removed_links.add(parent)
    for name in removed_links:
        if name in links:
            root.remove(links[name])
    has_mimic = joints["RHipYawPitch"].find("mimic") is not None
    compiler = ET.SubElement(ET.SubElement(root, "mujoco"), "compiler")
    compiler.set("angle", "radian")
    compiler.set("discardvisual", "false")
    compiler.set("balanceinertia", "true")
    try:
        spec = mujoco.MjSpec.from_string(ET.tostring(root, encoding="unicode"))
    except ValueError as exc:
        raise InvalidInput(f"{path}: MuJoCo cannot import the URDF ({exc})") from exc
    spec.compiler.degree = False
    for name, body in frames.link_body.items():
        if spec.body(body) is None:
            raise InvalidInput(f"{path}: link {body!r} ({name}) did not import as a body")
    torso = spec.body("torso")
    torso.add_freejoint(name="root")
    torso.pos = [0.0, 0.0, 0.35]
    torso.quat = matrix_quat(frames.link_axes("Torso").T).tolist()  # NAO axes = world's
    for joint in spec.joints:
        joint.actfrclimited = mujoco.mjtLimited.mjLIMITED_FALSE
    finish_spec(spec, model, gap, frames, scene=scene, couple_hip_yaw_pitch=not has_mimic)
    spec.modelname = root.get("name", "nao_urdf")
    return spec, frames


def _parent_joints(joints: Mapping[str, ET.Element]) -> dict[str, ET.Element]:
    """URDF link name -> the joint it is the child of."""
    return {j.find("child").get("link"): j for j in joints.values()
            if j.find("child") is not None}  # fmt: skip


def _robot_frames(links: Mapping[str, ET.Element], joints: Mapping[str, ET.Element],
                  model: NaoModel, where: str) -> RobotFrames:
    """The links' NAO axes (:func:`nao_axes`), the sole frames, FSR and IMU positions.

    FSR and IMU frames the URDF lacks are taken from ``model`` (NAO axes of the foot or the
    torso): ``p_body = R_body_nao p_nao``.
    """
    link_body = {}
    for name, link in model.links.items():
        if link.urdf_name not in links:
            raise InvalidInput(f"{where}: URDF lacks the link {link.urdf_name!r} ({name})")
        link_body[name] = link.urdf_name
    parent_joint = _parent_joints(joints)
    origins = {name: _origin(joint, where) for name, joint in joints.items()}
    axes = nao_axes(links, parent_joint, origins, where)
    for name, body in link_body.items():
        if body not in axes:
            raise InvalidInput(f"{where}: link {body!r} ({name}) must be below 'torso'")

    def fixed_pose(frame: str, link: str) -> FramePose | None:
        """``T_body_frame`` over fixed joints; ``None`` if the URDF has no ``frame``."""
        if frame not in links:
            return None
        top, (rot, pos) = _walk_up(frame, link_body[link], parent_joint, origins, True, where)
        if top != link_body[link]:
            raise InvalidInput(f"{where}: frame {frame!r} must hang on fixed joints from "
                               f"{link_body[link]!r} ({link}), it hangs from {top!r}")
        return FramePose(pos, rot)

    def position(frame: str, link: str, default: np.ndarray) -> np.ndarray:
        pose = fixed_pose(frame, link)
        return pose.position if pose is not None else axes[link_body[link]] @ default

    torso_axes = axes[link_body["Torso"]]
    return RobotFrames(
        link_body=link_body, nao_axes=axes,
        sole={"left": fixed_pose("l_sole", "LFoot"), "right": fixed_pose("r_sole", "RFoot")},
        fsr={site: position(f"{site}_frame", "LFoot" if site.startswith("L") else "RFoot",
                            np.asarray(model.foot.fsr_positions[full]))
             for site, full in zip(FSR_SITES, FSR_NAMES, strict=True)},
        accelerometer=FramePose(position(_IMU_FRAMES[0], "Torso",
                                         np.asarray(model.imu.accelerometer)), torso_axes),
        gyrometer=FramePose(position(_IMU_FRAMES[1], "Torso", np.asarray(model.imu.gyrometer)),
                            torso_axes),
    )  # fmt: skip
