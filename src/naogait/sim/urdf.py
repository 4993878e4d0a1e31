"""The simulated NAO from an external URDF (``Simulation.from_urdf``).

The description must use NAOqi joint names (all 26) and the ROS frame names ``torso``,
``l_sole`` and ``r_sole``, as the ros-naoqi NAO URDFs do (``shared/nao/urdf/nao_v5.urdf``).
What the URDF supplies: the kinematic tree, link masses, CoMs and inertias, joint axes and
limits, the sole frames and, where present, the FSR (``LFsrFL_frame`` ...) and IMU
(``ImuTorsoAccelerometer_frame``, ``ImuTorsoGyrometer_frame``) frames.

What is replaced or added, before MuJoCo's URDF importer runs:

* visual and collision elements are dropped (their meshes are not shipped; MuJoCo cannot read
  ``.dae`` anyway); the collision shapes of :func:`naogait.sim.builder.finish_spec` (sole boxes
  from the ``NaoModel`` foot outline at the URDF sole frames, limb capsules) replace them;
* the finger joints that mimic ``LHand``/``RHand`` and their 2e-6 kg placeholder links are
  removed (tiny moving bodies destabilise the integrator, ``shared/notes/tooling.md``); the
  hand-opening joint stays;
* a massless root link fixed to ``torso`` (``base_link``) is removed so ``torso`` is the root;
  it gets the floating base;
* the URDF ``effort`` limits are not used as joint force limits: their meaning is undocumented
  (``shared/nao/servos.md``); the servo model of the reality gap applies instead;
* servos, gear play, sensors, floor, ball and camera are added by ``finish_spec``.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import mujoco
import numpy as np

from naogait.errors import InvalidInput
from naogait.model.joints import JOINT_NAMES
from naogait.model.nao import NaoModel
from naogait.sim.builder import FSR_SITES, RobotFrames, SceneConfig, finish_spec
from naogait.sim.gap import RealityGap

_SOLE_FRAMES = {"left": "l_sole", "right": "r_sole"}
_IMU_FRAMES = ("ImuTorsoAccelerometer_frame", "ImuTorsoGyrometer_frame")


def _origin_xyz(joint: ET.Element) -> np.ndarray:
    origin = joint.find("origin")
    if origin is None:
        return np.zeros(3)
    rpy = [float(v) for v in origin.get("rpy", "0 0 0").split()]
    if any(abs(a) > 1e-9 for a in rpy):
        raise InvalidInput(f"URDF frame joint {joint.get('name')!r} must not rotate its frame "
                           f"(rpy {rpy}); sensor and sole frames are parallel to their link")
    return np.array([float(v) for v in origin.get("xyz", "0 0 0").split()])


def spec_from_urdf(path: str | Path, model: NaoModel, gap: RealityGap,
                   scene: SceneConfig | None = None) -> mujoco.MjSpec:
    """Build the simulation spec from a NAO URDF (see the module docstring).

    Args:
        path: URDF file.
        model: NAO model for the parts the URDF lacks (sole outline, shape sizes, default FSR
            and IMU positions).
        gap: Reality gap (servo and play parameters).
        scene: Physics options and shapes.

    Returns:
        The spec, ready to compile.

    Raises:
        InvalidInput: the file does not exist, is not a URDF, or lacks a NAOqi joint or one of
            the frames ``torso``, ``l_sole``, ``r_sole``.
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
    child_joint = {j.find("child").get("link"): j for j in joints.values()
                   if j.find("child") is not None}  # fmt: skip

    def fixed_offset(frame: str, parent: str | None = None) -> np.ndarray | None:
        joint = child_joint.get(frame)
        if joint is None or joint.get("type") != "fixed":
            return None
        if parent is not None and joint.find("parent").get("link") != parent:
            return None
        return _origin_xyz(joint)

    foot_link = {side: child_joint[_SOLE_FRAMES[side]].find("parent").get("link")
                 for side in _SOLE_FRAMES}  # fmt: skip
    sole = {}
    for side, frame in _SOLE_FRAMES.items():
        offset = fixed_offset(frame)
        if offset is None:
            raise InvalidInput(f"{path}: frame {frame!r} must hang on a fixed joint")
        sole[side] = offset
    fsr = {}
    for site, full in zip(FSR_SITES, _fsr_full_names(), strict=True):
        side = "left" if site.startswith("L") else "right"
        offset = fixed_offset(f"{site}_frame", foot_link[side])
        fsr[site] = offset if offset is not None else np.array(model.foot.fsr_positions[full])
    accel = fixed_offset(_IMU_FRAMES[0], "torso")
    gyro = fixed_offset(_IMU_FRAMES[1], "torso")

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
    torso_parent = child_joint.get("torso")
    if torso_parent is not None:
        parent = torso_parent.find("parent").get("link")
        plink = links.get(parent)
        if torso_parent.get("type") != "fixed" or plink is None or plink.find("inertial") \
                is not None or parent in child_joint:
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
    spec = mujoco.MjSpec.from_string(ET.tostring(root, encoding="unicode"))
    spec.compiler.degree = False
    torso = spec.body("torso")
    if torso is None:
        raise InvalidInput(f"{path}: 'torso' did not import as a body")
    torso.add_freejoint(name="root")
    torso.pos = [0.0, 0.0, 0.35]
    for joint in spec.joints:
        joint.actfrclimited = mujoco.mjtLimited.mjLIMITED_FALSE
    link_body = {}
    for name, link in model.links.items():
        body = link.urdf_name
        if spec.body(body) is None:
            raise InvalidInput(f"{path}: URDF lacks the link {body!r} ({name})")
        link_body[name] = body
    frames = RobotFrames(
        link_body=link_body, sole=sole, fsr=fsr,
        accelerometer=accel if accel is not None else np.array(model.imu.accelerometer),
        gyrometer=gyro if gyro is not None else np.array(model.imu.gyrometer))
    finish_spec(spec, model, gap, frames, scene=scene, couple_hip_yaw_pitch=not has_mimic)
    spec.modelname = root.get("name", "nao_urdf")
    return spec


def _fsr_full_names() -> tuple[str, ...]:
    from naogait.model.nao import FSR_NAMES

    return FSR_NAMES
