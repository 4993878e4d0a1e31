"""The MuJoCo model of the NAO, built with ``mujoco.MjSpec`` from :class:`~naogait.model.NaoModel`.

Sources: the NAO data file (``model/data/nao_h25_v5.json``: links, masses, CoMs, full inertia
tensors about the CoM, joint origins, axes and limits, sole extents, FSR and IMU positions),
``shared/nao/servos.md`` (servo model) and :mod:`naogait.sim.gap` (reality gap).

The model:

* A floating ``Torso`` (free joint) and one body per link, named as in Aldebaran's
  documentation; every joint carries its NAOqi name, limits from the data file, and the
  servo's armature, damping and dry friction on the motor side.
* Gear play (:class:`~naogait.sim.gap.BacklashConfig`): a second, unactuated hinge
  ``<joint>_play`` on the same axis in the same body, free within +-width/2. The body's
  rotation is motor angle + play; the encoders read the sum.
* ``RHipYawPitch`` follows ``LHipYawPitch`` through a joint equality as stiff as the play stops
  (one motor drives both through gears; the motor's armature, damping and friction are on
  ``LHipYawPitch`` alone).
* One torque actuator per motor, named after its joint (no ``RHipYawPitch``). The position
  servo law runs in the simulation loop because the NAO closes it on the output angle, behind
  the play (:class:`~naogait.sim.gap.ServoConfig`).
* Collision shapes (:mod:`naogait.sim.shapes`): the soles (a box spanning the sole outline's
  extents, or pads on the outline), capsules for thighs, shins and arms, a box for the torso
  and a sphere for the head. Robot shapes touch the floor and the pendulum ball; the two feet
  also touch each other; nothing else self-collides.
* Sites ``imu`` (accelerometer), ``gyrometer``, ``l_sole``, ``r_sole``, one per FSR
  (``LFsrFL`` ...) and ``torso`` (the torso's NAO frame); sensors ``gyro`` and
  ``accelerometer`` on the IMU sites, whose axes are the torso's, and the whole-robot CoM
  (``com``). FSR loads come from the sole contact forces (:mod:`naogait.sim.sensors`).
* A floor with rubber-on-carpet friction, a pendulum ball parked out of the way
  (:class:`~naogait.sim.disturbances.PendulumBall`), a camera ``follow`` that tracks the robot.

Another description (:mod:`naogait.sim.urdf`) may give its bodies other axes than the NAO
links': :class:`~naogait.sim.frames.RobotFrames` holds each body's NAO axes, and shapes,
sites and the camera are placed in those axes.

Integrator, step and friction cone: ``implicitfast`` with a step of at most 1/300 s (3.33 ms
for the 10 ms NAOqi cycle, 3 ms for the 12 ms LoLA cycle: three or four steps per control
cycle), elliptic friction cones. The servos' damping and the stiff contact and play stops are
the stiff parts; ``implicitfast`` integrates joint damping implicitly (stable at large steps
for one factorisation per step, which the constraint solver needs anyway) and costs a
fraction of RK4 (``shared/notes/tooling.md``). A 3.3 ms step resolves the fastest servo mode
(the ``ideal`` preset's kp 300 N m/rad on 0.005 kg m^2: 245 rad/s, 0.8 rad a step, inside the
stability bound of 2) and the 20 ms contact time constant (six steps). Standing lean, 2 Hz
lag, pendulum-ball response and walking outcomes agree between 2, 2.5 and 3.3 ms steps (same
lean and lag within 1 ms, fall or no fall alike; the fall time of a marginal gait moves by up
to 1 s, as chaotic dynamics do under any change), and 3.3 ms is 40 % cheaper than 2 ms.
Elliptic cones make friction isotropic (pyramids are not) at no extra cost with the Newton
solver. The play stops use the stiffest constraint MuJoCo allows at the step (time constant of
two steps).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import mujoco
import numpy as np

from naogait.errors import InvalidInput
from naogait.model.joints import JOINT_NAMES
from naogait.model.nao import FSR_NAMES, NaoModel
from naogait.physics import GRAVITY
from naogait.sim.frames import BodyAxes, FramePose, RobotFrames
from naogait.sim.gap import ContactConfig, RealityGap
from naogait.sim.motors import servo_law
from naogait.sim.shapes import Materials, add_robot_shapes

#: Short FSR site names in the order of :data:`naogait.model.nao.FSR_NAMES`.
FSR_SITES: tuple[str, ...] = ("LFsrFL", "LFsrFR", "LFsrRL", "LFsrRR",
                              "RFsrFL", "RFsrFR", "RFsrRL", "RFsrRR")  # fmt: skip

_HAND_CHILD = {"LHand": "LFingers", "RHand": "RFingers"}

#: MuJoCo integrators by :attr:`SceneConfig.integrator` name.
#: The HipYawPitch motor's joint, and the joint it drives through the coupling (no motor of
#: its own: no actuator, and none of the motor's armature, damping or friction).
_HYP_MOTOR, _HYP_FOLLOWER = "LHipYawPitch", "RHipYawPitch"

_INTEGRATORS = {"implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST,
                "implicit": mujoco.mjtIntegrator.mjINT_IMPLICIT,
                "rk4": mujoco.mjtIntegrator.mjINT_RK4}  # fmt: skip

# Contact sensor encoding (mjsSensor.intprm = [data field bits, reduction, slots]).
_CONTACT_FOUND = 1 << int(mujoco.mjtConDataField.mjCONDATA_FOUND)
_CONTACT_FORCE = 1 << int(mujoco.mjtConDataField.mjCONDATA_FORCE)
_CONTACT_POS = 1 << int(mujoco.mjtConDataField.mjCONDATA_POS)
_REDUCE_NETFORCE = 3  # "netforce": one synthetic contact at the force-weighted centroid


@dataclass(frozen=True)
class SceneConfig:
    """Physics options and the scene around the robot.

    Attributes:
        max_timestep: Longest physics step [s]; the simulation uses the largest step that
            divides its control period (see the module docstring).
        integrator: MuJoCo integrator: ``"implicitfast"`` (see the module docstring),
            ``"implicit"`` or ``"rk4"`` (for checking that results do not depend on it).
        floor_friction: Sliding, torsional, rolling friction of the floor (rubber soles on
            carpet: sliding 1.0, assumed; MuJoCo's defaults for the other two).
        sole_thickness: Height of the sole plate [m] (the NAO sole plate, assumed).
        sole_pad_radius: Radius of the outline's contact pads [m] (small against the foot:
            the pads stand for the edge of the rubber sole).
        torso_box: Torso collision box (x_min, x_max, y_min, y_max, z_min, z_max) in the torso
            frame [m] (NAO chest outline, about 110 x 140 mm from the hips to the neck;
            assumed from the H25 drawings).
        head_sphere: Head sphere (x, y, z, radius) in the head frame [m] (assumed).
        thigh_radius: Thigh capsule radius [m] (assumed).
        tibia_radius: Shin capsule radius [m] (assumed).
        arm_radius: Upper-arm capsule radius [m] (assumed).
        forearm_radius: Forearm and hand capsule radius [m] (assumed).
        fingers_mass: Mass of the body the hand-opening joint moves [kg] (the URDF's 2e-6 kg
            placeholder: the fingers' mass is part of the hand link).
        ball_park: Position of the pendulum pivot when no ball is used [m].
        offscreen_size: Largest offscreen frame (width, height) [px].
        stop_solref: Constraint time constant [s] and damping ratio of the gear-play stops
            and of the HipYawPitch coupling (metal teeth meeting: as stiff as the 3.3 ms
            step allows, two steps).
        stop_solimp: Constraint impedance of the play stops and of the HipYawPitch coupling
            (near-hard: 99-99.9 %).
        camera_offset: Position of the ``follow`` camera relative to the robot CoM, world
            axes [m] (front left, slightly above, looking at the CoM).
    """

    max_timestep: float = 1.0 / 300.0
    integrator: str = "implicitfast"
    floor_friction: tuple[float, float, float] = (1.0, 0.005, 0.0001)
    sole_thickness: float = 0.012
    sole_pad_radius: float = 0.002
    torso_box: tuple[float, float, float, float, float, float] = (
        -0.055, 0.055, -0.07, 0.07, -0.065, 0.115)
    head_sphere: tuple[float, float, float, float] = (0.0, 0.0, 0.055, 0.068)
    thigh_radius: float = 0.035
    tibia_radius: float = 0.03
    arm_radius: float = 0.026
    forearm_radius: float = 0.022
    fingers_mass: float = 2e-6
    ball_park: tuple[float, float, float] = (0.0, 50.0, 4.29)
    offscreen_size: tuple[int, int] = (1280, 720)
    camera_offset: tuple[float, float, float] = (0.6, -1.1, 0.3)
    stop_solref: tuple[float, float] = (0.0067, 1.0)
    stop_solimp: tuple[float, float, float, float, float] = (0.99, 0.999, 0.001, 0.5, 2.0)

    def __post_init__(self) -> None:
        if self.integrator not in _INTEGRATORS:
            raise InvalidInput(f"SceneConfig.integrator must be one of {sorted(_INTEGRATORS)}, "
                               f"got {self.integrator!r}")  # fmt: skip


@dataclass(frozen=True)
class BallConfig:
    """The thesis' pendulum ball (6.3.2.2, Fig. 6.5).

    Attributes:
        mass: Ball mass [kg] (450 g, 10 % of the robot).
        radius: Ball radius [m] (200 mm diameter).
        cord_length: Pivot to ball centre [m] (4 m nylon cords).
    """

    mass: float = 0.45
    radius: float = 0.10
    cord_length: float = 4.0


def nao_frames(model: NaoModel) -> RobotFrames:
    """The :class:`~naogait.sim.frames.RobotFrames` of a model built by :func:`build_spec`."""
    fh = model.foot.foot_height
    return RobotFrames(
        link_body={name: name for name in model.links},
        nao_axes={name: np.eye(3) for name in (*model.links, *_HAND_CHILD.values())},
        sole={side: FramePose(np.array([0.0, 0.0, -fh])) for side in ("left", "right")},
        fsr={site: np.array(model.foot.fsr_positions[full])
             for site, full in zip(FSR_SITES, FSR_NAMES, strict=True)},
        accelerometer=FramePose(np.array(model.imu.accelerometer)),
        gyrometer=FramePose(np.array(model.imu.gyrometer)),
    )  # fmt: skip


def build_spec(model: NaoModel, gap: RealityGap, scene: SceneConfig | None = None,
               ball: BallConfig | None = None) -> mujoco.MjSpec:
    """Build the NAO MuJoCo model from ``model`` with the servos and play of ``gap``.

    The model error of the gap is applied later, to the compiled model
    (:func:`apply_model_error`), so one spec serves every seed.

    Args:
        model: The NAO description.
        gap: Reality gap (servo and backlash parameters are used here).
        scene: Physics options and shapes; default :class:`SceneConfig`.
        ball: Pendulum ball; default :class:`BallConfig`.

    Returns:
        The complete spec (robot, floor, ball, sensors, camera), ready to compile.
    """
    scene = scene or SceneConfig()
    spec = mujoco.MjSpec()
    spec.modelname = "nao_h25"
    spec.compiler.degree = False  # every angle in radians
    torso = spec.worldbody.add_body(name="Torso", pos=[0.0, 0.0, 0.35])
    torso.add_freejoint(name="root")
    _set_inertial(torso, model.links["Torso"])
    bodies = {"Torso": torso}
    pending = [j for j in model.joints.values()]
    while pending:
        for joint in list(pending):
            if joint.parent_link not in bodies:
                continue
            pending.remove(joint)
            parent = bodies[joint.parent_link]
            child_name = joint.child_link or _HAND_CHILD[joint.name]
            body = parent.add_body(name=child_name, pos=list(joint.origin))
            if joint.child_link is None:
                body.mass = scene.fingers_mass
                body.ipos = [0.0, 0.0, 0.0]
                body.inertia = [scene.fingers_mass * 1e-4] * 3
                body.explicitinertial = True
            else:
                _set_inertial(body, model.links[joint.child_link])
            body.add_joint(name=joint.name, type=mujoco.mjtJoint.mjJNT_HINGE,
                           axis=list(joint.axis), range=[joint.lower, joint.upper],
                           limited=mujoco.mjtLimited.mjLIMITED_TRUE)  # fmt: skip
            bodies[child_name] = body
    finish_spec(spec, model, gap, nao_frames(model), scene=scene, ball=ball)
    return spec


def _set_inertial(body: mujoco.MjsBody, link) -> None:
    body.mass = float(link.mass)
    body.ipos = list(link.com)
    i = link.inertia
    body.fullinertia = [i[0, 0], i[1, 1], i[2, 2], i[0, 1], i[0, 2], i[1, 2]]
    body.explicitinertial = True


def finish_spec(spec: mujoco.MjSpec, model: NaoModel, gap: RealityGap, frames: RobotFrames,
                scene: SceneConfig | None = None, ball: BallConfig | None = None,
                couple_hip_yaw_pitch: bool = True) -> None:
    """Complete a robot spec: servos, play, coupling, shapes, sites, sensors, scene.

    The spec's bodies must carry the NAO joints under their NAOqi names.

    Shared by :func:`build_spec` and :func:`naogait.sim.urdf.spec_from_urdf`.

    Args:
        spec: Spec with the robot's bodies and NAOqi-named hinge joints; root body = torso.
        model: NAO description (shape extents, foot outline, joint order).
        gap: Servo and backlash parameters.
        frames: The links' NAO axes in their bodies, and where soles, FSRs and the IMU sit.
        scene: Physics options and shapes.
        ball: Pendulum ball.
        couple_hip_yaw_pitch: Add the RHipYawPitch = LHipYawPitch equality (False when the
            source description already has it, e.g. a URDF ``<mimic>``).
    """
    scene = scene or SceneConfig()
    ball = ball or BallConfig()
    colors = Materials()
    spec.option.timestep = scene.max_timestep
    spec.option.integrator = _INTEGRATORS[scene.integrator]
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    spec.option.gravity = [0.0, 0.0, -GRAVITY]
    spec.visual.global_.offwidth = scene.offscreen_size[0]
    spec.visual.global_.offheight = scene.offscreen_size[1]
    spec.visual.quality.shadowsize = 0
    if couple_hip_yaw_pitch:
        spec.add_equality(type=mujoco.mjtEq.mjEQ_JOINT, name1=_HYP_FOLLOWER,
                          name2=_HYP_MOTOR, data=[0.0, 1.0, 0.0, 0.0, 0.0] + [0.0] * 7)
    _stiffen_hip_yaw_pitch_coupling(spec, scene)
    _add_floor(spec, scene)
    _add_joint_dynamics(spec, gap, scene)
    for name in JOINT_NAMES:
        if name == _HYP_FOLLOWER:
            continue
        limit = servo_law(gap.servo, name).torque_limit
        act = spec.add_actuator(name=name, target=name,
                                trntype=mujoco.mjtTrn.mjTRN_JOINT)
        act.set_to_motor()
        act.ctrlrange = [-limit, limit]
        act.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
    add_robot_shapes(spec, model, frames, scene, colors, gap.contact)
    _add_sites(spec, frames)
    spec.add_sensor(name="gyro", type=mujoco.mjtSensor.mjSENS_GYRO, objname="gyrometer",
                    objtype=mujoco.mjtObj.mjOBJ_SITE)
    spec.add_sensor(name="accelerometer", type=mujoco.mjtSensor.mjSENS_ACCELEROMETER,
                    objname="imu", objtype=mujoco.mjtObj.mjOBJ_SITE)
    spec.add_sensor(name="com", type=mujoco.mjtSensor.mjSENS_SUBTREECOM,
                    objname=frames.link_body["Torso"], objtype=mujoco.mjtObj.mjOBJ_BODY)
    _add_contact_sensors(spec, frames, gap.contact)
    _add_ball(spec, scene, ball, colors, frames.link_body["Torso"])
    offset = np.asarray(scene.camera_offset)
    torso = BodyAxes(spec.body(frames.link_body["Torso"]), frames.link_axes("Torso"))
    torso.add_camera(name="follow", mode=mujoco.mjtCamLight.mjCAMLIGHT_TRACKCOM,
                     pos=list(offset), xyaxes=camera_xyaxes(-offset))


def _stiffen_hip_yaw_pitch_coupling(spec: mujoco.MjSpec, scene: SceneConfig) -> None:
    """Make the HipYawPitch coupling a gear: as stiff as the play stops (``stop_solref``).

    MuJoCo's default equality (0.02 s time constant) is a number of the library, not of the
    robot's gears (with it, and the motor's damping on both joints, RHipYawPitch trailed by
    0.035 rad at 1.6 rad/s); with the right joint undamped it let the thesis' open loop fall
    at every step size (``docs/plant-identification.md``). The coupling is found by its
    joints, whether added here or imported from a URDF ``<mimic>``.

    Raises:
        InvalidInput: the description has no joint equality between the two joints.
    """
    pair = {_HYP_MOTOR, _HYP_FOLLOWER}
    found = [eq for eq in spec.equalities
             if eq.type == mujoco.mjtEq.mjEQ_JOINT and {eq.name1, eq.name2} == pair]
    if not found:
        raise InvalidInput(f"the description does not couple {_HYP_FOLLOWER} to {_HYP_MOTOR}")
    for eq in found:
        eq.solref = list(scene.stop_solref)
        eq.solimp = list(scene.stop_solimp)


def _add_sites(spec: mujoco.MjSpec, frames: RobotFrames) -> None:
    """Sites ``imu``, ``gyrometer``, ``l_sole``, ``r_sole``, one per FSR, and ``torso``.

    ``torso`` is the torso's NAO frame at the torso body's origin (``nao_axes``): the
    torso's pose in the world for the sensors, the log and fall detection.
    """
    torso = spec.body(frames.link_body["Torso"])
    accel, gyro = frames.accelerometer, frames.gyrometer
    BodyAxes(torso, accel.rotation).add_frame_site(accel.position, name="imu",
                                                   size=[0.006] * 3, rgba=[1, 0, 0, 1],
                                                   group=4)  # fmt: skip
    BodyAxes(torso, gyro.rotation).add_frame_site(gyro.position, name="gyrometer",
                                                  size=[0.005] * 3, group=4)
    for side, link in (("left", "LFoot"), ("right", "RFoot")):
        sole = frames.sole[side]
        BodyAxes(spec.body(frames.link_body[link]), sole.rotation).add_frame_site(
            sole.position, name=f"{side[0]}_sole", size=[0.005] * 3, group=4)
    for site, pos in frames.fsr.items():
        link = "LFoot" if site.startswith("L") else "RFoot"
        spec.body(frames.link_body[link]).add_site(name=site, pos=list(pos),
                                                   size=[0.004] * 3, group=4)
    BodyAxes(torso, frames.link_axes("Torso")).add_frame_site(
        np.zeros(3), name="torso", size=[0.005] * 3, group=4)


def _add_joint_dynamics(spec: mujoco.MjSpec, gap: RealityGap, scene: SceneConfig) -> None:
    """The motors' armature, back-EMF damping and gear friction, and the gear play.

    One motor drives both HipYawPitch joints: its terms go on ``LHipYawPitch`` only, so the
    coupled pair has the motor's no-load speed (on both joints it had half of it).
    """
    servo, play = gap.servo, gap.backlash
    for name in JOINT_NAMES:
        joint = spec.joint(name)
        if name != _HYP_FOLLOWER:
            joint.armature = servo.armature
            joint.damping = [servo_law(servo, name).damping, 0.0, 0.0]
            joint.frictionloss = servo.frictionloss
        width = play.width(name)
        if width > 0.0:
            body = joint.parent
            body.add_joint(name=f"{name}_play", type=mujoco.mjtJoint.mjJNT_HINGE,
                           axis=list(joint.axis), pos=list(joint.pos),
                           range=[-0.5 * width, 0.5 * width],
                           limited=mujoco.mjtLimited.mjLIMITED_TRUE,
                           armature=play.play_armature,
                           damping=[play.play_damping, 0.0, 0.0],
                           frictionloss=play.play_friction,
                           solref_limit=list(scene.stop_solref),
                           solimp_limit=list(scene.stop_solimp))  # fmt: skip


def _add_floor(spec: mujoco.MjSpec, scene: SceneConfig) -> None:
    spec.add_texture(name="grid", type=mujoco.mjtTexture.mjTEXTURE_2D,
                     builtin=mujoco.mjtBuiltin.mjBUILTIN_CHECKER, width=512, height=512,
                     rgb1=[0.20, 0.45, 0.22], rgb2=[0.17, 0.40, 0.19],
                     mark=mujoco.mjtMark.mjMARK_EDGE, markrgb=[0.85, 0.90, 0.85])
    mat = spec.add_material(name="grid", texrepeat=[10, 10], texuniform=True,
                            reflectance=0.0)
    mat.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = "grid"
    spec.add_texture(name="sky", type=mujoco.mjtTexture.mjTEXTURE_SKYBOX,
                     builtin=mujoco.mjtBuiltin.mjBUILTIN_GRADIENT, width=256, height=256,
                     rgb1=[0.75, 0.85, 0.95], rgb2=[0.35, 0.45, 0.60])
    spec.worldbody.add_geom(name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE,
                            size=[0.0, 0.0, 0.05], material="grid",
                            friction=list(scene.floor_friction), contype=0, conaffinity=1)
    spec.worldbody.add_light(name="sun", pos=[0.0, 0.0, 4.0], dir=[0.3, 0.2, -1.0],
                             type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL, castshadow=False,
                             diffuse=[0.7, 0.7, 0.7], ambient=[0.3, 0.3, 0.3])


def _add_contact_sensors(spec: mujoco.MjSpec, frames: RobotFrames, contact: ContactConfig
                         ) -> None:  # fmt: skip
    """Contact sensors: per-foot sole-floor force and centroid, any robot-floor contact.

    A foot's sensor sums its sole box, or every pad of its outline (the foot body's geoms:
    its other shapes are drawn only). The sensor of the ball touching the robot is added in
    :func:`_add_ball`.
    """
    for prefix in ("L", "R"):
        if contact.sole == "box":
            obj = {"objtype": mujoco.mjtObj.mjOBJ_GEOM, "objname": f"{prefix}Sole"}
        else:
            obj = {"objtype": mujoco.mjtObj.mjOBJ_BODY,
                   "objname": frames.link_body[f"{prefix}Foot"]}
        spec.add_sensor(name=f"{prefix}SoleContact", type=mujoco.mjtSensor.mjSENS_CONTACT,
                        **obj,
                        reftype=mujoco.mjtObj.mjOBJ_GEOM, refname="floor",
                        intprm=[_CONTACT_FOUND | _CONTACT_FORCE | _CONTACT_POS,
                                _REDUCE_NETFORCE, 1])  # fmt: skip
    spec.add_sensor(name="RobotFloorContact", type=mujoco.mjtSensor.mjSENS_CONTACT,
                    objtype=mujoco.mjtObj.mjOBJ_XBODY, objname=frames.link_body["Torso"],
                    reftype=mujoco.mjtObj.mjOBJ_GEOM, refname="floor",
                    intprm=[_CONTACT_FOUND, 0, 1])


def _add_ball(spec: mujoco.MjSpec, scene: SceneConfig, ball: BallConfig,
              colors: Materials, torso: str) -> None:
    pivot = spec.worldbody.add_body(name="ball_pivot", pos=list(scene.ball_park))
    pivot.add_geom(type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[0.01, 0, 0], contype=0,
                   conaffinity=0, density=0.0, rgba=[0.3, 0.3, 0.3, 1])
    body = pivot.add_body(name="ball", pos=[0.0, 0.0, -ball.cord_length])
    body.add_joint(name="ball_swing", type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0.0, 1.0, 0.0],
                   pos=[0.0, 0.0, ball.cord_length])
    body.mass = ball.mass
    body.ipos = [0.0, 0.0, 0.0]
    shell = 2.0 / 3.0 * ball.mass * ball.radius**2  # thin shell (soccer ball)
    body.inertia = [shell, shell, shell]
    body.explicitinertial = True
    body.add_geom(name="ball", type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[ball.radius, 0, 0],
                  rgba=list(colors.ball), contype=1, conaffinity=1, density=0.0)
    spec.add_sensor(name="BallContact", type=mujoco.mjtSensor.mjSENS_CONTACT,
                    objtype=mujoco.mjtObj.mjOBJ_GEOM, objname="ball",
                    reftype=mujoco.mjtObj.mjOBJ_XBODY, refname=torso,
                    intprm=[_CONTACT_FOUND, 0, 1])
    body.add_geom(type=mujoco.mjtGeom.mjGEOM_CAPSULE, fromto=[0, 0, 0, 0, 0, ball.cord_length],
                  size=[0.002, 0, 0], contype=0, conaffinity=0, density=0.0,
                  rgba=[0.9, 0.9, 0.9, 0.6], group=1)


def apply_model_error(m: mujoco.MjModel, link_bodies: list[int], gap: RealityGap,
                      rng: np.random.Generator, nao_axes: Sequence[np.ndarray]
                      ) -> dict[str, np.ndarray]:  # fmt: skip
    """Perturb link masses, inertias and CoMs of the compiled model in place (seeded).

    ``m_i <- m_i (1 + e_i)``, ``e_i ~ N(0, mass_std)`` clipped to +-3 std, inertia scaled by the
    same factor; ``c_i <- c_i + R_i o_i``, ``o_i ~ N(0, com_std)`` per axis of the link's NAO
    axes (``R_i = R_body_nao``, ``RobotFrames.nao_axes``: a seed moves the same CoMs the
    same way whatever the description's body axes). Call ``mj_setConst`` afterwards.

    Args:
        m: The compiled model.
        link_bodies: Ids of the bodies to perturb.
        gap: Reality gap (its model error).
        rng: Random generator.
        nao_axes: ``R_body_nao`` (3x3) of each body in ``link_bodies``.

    Returns:
        ``{"mass_factor": (n,), "com_offset": (n, 3)}`` for the listed bodies, the CoM offsets
        in their NAO axes [m].
    """
    err = gap.model_error
    n = len(link_bodies)
    factor = np.ones(n)
    offset = np.zeros((n, 3))
    if err.mass_std > 0.0:
        factor = 1.0 + np.clip(rng.normal(0.0, err.mass_std, n), -3 * err.mass_std,
                               3 * err.mass_std)
    if err.com_std > 0.0:
        offset = rng.normal(0.0, err.com_std, (n, 3))
    for k, b in enumerate(link_bodies):
        m.body_mass[b] *= factor[k]
        m.body_inertia[b] *= factor[k]
        rot = nao_axes[k]
        m.body_ipos[b] += offset[k] if np.array_equal(rot, np.eye(3)) else rot @ offset[k]
    return {"mass_factor": factor, "com_offset": offset}


def camera_xyaxes(direction: np.ndarray) -> list[float]:
    """``xyaxes`` of a camera looking along ``direction`` with the world z axis up."""
    f = np.asarray(direction, dtype=float)
    f = f / np.linalg.norm(f)
    x = np.cross(f, [0.0, 0.0, 1.0])
    x = x / np.linalg.norm(x)
    y = np.cross(x, f)
    return [*x, *y]


__all__ = ["FSR_SITES", "BallConfig", "SceneConfig", "apply_model_error", "build_spec",
           "finish_spec", "nao_frames"]
