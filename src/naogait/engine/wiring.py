"""The engine's components and stages, chosen by the configuration: the one registration.

:class:`EngineParts` builds the components once (planner, scheduler, MPCs, IK, estimator,
controllers); :func:`build_stages` registers the stages of the cycle over them, in the order
of the cycle, and the feature switches of :class:`~naogait.engine.config.WalkConfig` choose
which stage provides a field: the controller's stage when it is on, a
:class:`~naogait.engine.stage.StandIn` (the unshifted state, no delay, no correction, the
positions passed through) when it is off. ``open_loop`` makes the sensor input a stand-in
that provides no frame, so every stage that reads the sensors holds.

How to add a controller
-----------------------
A controller that acts on the plan (e.g. a capture-point step adjustment) is one module and
one registration:

1. A module with the controller and its stage, e.g. ``naogait/engine/stages/<name>.py``
   (or the controller in ``naogait/balance/<name>.py``, pure, beside its stage): the stage
   subclasses :class:`~naogait.engine.stage.Stage` and declares the fields it ``requires``
   (this cycle: e.g. ``loop_mode``, ``attitude``, ``support_pose``, ``step``,
   ``com_state_corrected``), ``uses`` (last cycle) and ``provides`` (its result, a new field
   such as ``footstep_adjustment``).
2. One line in :func:`build_stages`: the stage, or its stand-in when its switch is off.

The stage that owns what the controller changes reads the new field and applies it itself
(here the schedule, which would require ``footstep_adjustment`` and move its committed
step); a controller never writes into another stage. :class:`~naogait.engine.graph.StageGraph`
then places the new stage, or names the missing provider, the field provided twice or the
cycle. The telemetry stage may require the field to report it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from naogait.balance.angular_momentum import AngularMomentumController
from naogait.balance.attitude import AttitudeEstimator, Calibration
from naogait.balance.capture_point import CapturePointEstimator
from naogait.balance.gyro_damping import GyroDamping
from naogait.balance.heading import HeadingHold
from naogait.balance.lipm import pendulum_rate
from naogait.balance.step_adjustment import StepAdjustment
from naogait.balance.step_timing import StepTimingController
from naogait.balance.supervisor import BalanceSupervisor
from naogait.balance.swing_levelling import SwingLevelling
from naogait.engine.config import WalkConfig
from naogait.engine.stage import Stage, StandIn
from naogait.engine.stages.controllers import (
    AngularMomentumStage,
    CapturePointStage,
    HeadingStage,
    StepAdjustmentStage,
    StepTimingStage,
)
from naogait.engine.stages.joints import (
    ComplianceStage,
    GyroDampingStage,
    JointCommandStage,
    SwingLevellingStage,
)
from naogait.engine.stages.motion import MotionStage
from naogait.engine.stages.pattern import (
    ComMpcStage,
    IKStage,
    MpcStateStage,
    SchedulePreview,
    ScheduleStage,
    SwingStage,
    ZmpReferenceStage,
)
from naogait.engine.stages.sensing import (
    AttitudeStage,
    CalibrationHold,
    EncoderOdometry,
    MeasuredTorsoKinematics,
    SensorInput,
    SupervisorStage,
    VerticalRate,
)
from naogait.engine.telemetry import TelemetryStage
from naogait.errors import InvalidInput
from naogait.model.ik import LegIK, walking_stance
from naogait.model.joints import JOINT_INDEX, JOINT_NAMES, LEG_JOINTS, SIDES
from naogait.model.kinematics import FastLegKinematics
from naogait.model.nao import NaoModel
from naogait.model.postures import WALKING_UPPER_BODY
from naogait.physics import GRAVITY
from naogait.walk.com_mpc import CoMMpc
from naogait.walk.command import CommandLimits
from naogait.walk.compliance import ComplianceCompensator
from naogait.walk.footsteps import FootstepConfig, FootstepPlanner
from naogait.walk.ground import GroundPose
from naogait.walk.odometry import MeasuredOdometry
from naogait.walk.path import PathController
from naogait.walk.reach import FootstepLimits, footstep_region
from naogait.walk.schedule import PhaseScheduler
from naogait.walk.speed_limits import derived_command_limits

__all__ = ["INPUTS", "EngineParts", "build_stages"]

#: Fields the engine writes at the start of each cycle: the cycle counter, the sensor frame
#: (``None`` when none came) and the request in force
#: (:class:`~naogait.engine.stages.motion.MotionRequest`: a velocity, stand, walk to a pose,
#: footsteps or stop).
INPUTS = ("tick", "frame", "request")


def _readonly(arr: np.ndarray) -> np.ndarray:
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True)
class EngineParts:
    """The components the stages wrap and the engine's public API reads.

    Every component is built whether its stage is registered or not, so the engine's
    read-only views (``WalkEngine.heading``, ``WalkEngine.compliance``, ...) always answer; a
    component whose switch is off stays as its reset left it.

    Attributes:
        period: Control period [s].
        horizon: MPC preview [cycles].
        limits: Footstep region of the model.
        command_limits: The command's clipping ellipsoid (``config.command``, or derived
            from the legs' reach).
        planner: Footstep planner.
        scheduler: Phase scheduler over the planner.
        mpc_x: CoM MPC of the world x axis.
        mpc_y: CoM MPC of the world y axis.
        stance: The walking stance, NAOqi joint name -> angle [rad].
        stance_q: The walking stance, (26,) [rad], read-only.
        ik: Leg IK.
        legs: Leg kinematics at the walking upper-body posture.
        attitude: Attitude estimator.
        supervisor: Loop mode and fall detection.
        angular_momentum: Angular-momentum controller.
        step_timing: Step-timing controller.
        capture_point: Measured capture point of the step adjustment.
        step_adjustment: Capture-point step adjustment.
        heading: Heading hold.
        compliance: Compliance feed-forward.
        gyro_damping: Gyro damping.
        swing_levelling: Swing-foot levelling.
        measured_odometry: Encoder odometry.
        path: Path controller of ``walk_to``.
        stiffness: Walking stiffness per joint, (26,), read-only.
        crouch: Crouch posture within the joint limits, (26,) [rad], read-only.
        crouch_stiffness: Crouch stiffness per joint, (26,), read-only.
        crouch_ticks: Ramp to the crouch [cycles].
        joint_limits: Lower and upper joint limits, (26,) each [rad], read-only.
    """

    period: float
    horizon: int
    limits: FootstepLimits
    command_limits: CommandLimits
    planner: FootstepPlanner
    scheduler: PhaseScheduler
    mpc_x: CoMMpc
    mpc_y: CoMMpc
    stance: dict[str, float]
    stance_q: np.ndarray
    ik: LegIK
    legs: FastLegKinematics
    attitude: AttitudeEstimator
    supervisor: BalanceSupervisor
    angular_momentum: AngularMomentumController
    step_timing: StepTimingController
    capture_point: CapturePointEstimator
    step_adjustment: StepAdjustment
    heading: HeadingHold
    compliance: ComplianceCompensator
    gyro_damping: GyroDamping
    swing_levelling: SwingLevelling
    measured_odometry: MeasuredOdometry
    path: PathController
    stiffness: np.ndarray
    crouch: np.ndarray
    crouch_stiffness: np.ndarray
    crouch_ticks: int
    joint_limits: tuple[np.ndarray, np.ndarray]

    @classmethod
    def build(cls, model: NaoModel, config: WalkConfig,
              calibration: Calibration | None = None) -> EngineParts:
        """The components for ``model`` and ``config``.

        Raises:
            InvalidInput: a non-positive period, a CoM height the legs cannot reach, or an
                unknown joint in the crouch posture.
        """
        cfg = config
        if not (math.isfinite(cfg.period) and cfg.period > 0.0):
            raise InvalidInput(f"config.period must be a positive number [s], got {cfg.period}")
        period = float(cfg.period)
        horizon = max(1, round(cfg.mpc.preview_time / period))
        limits = FootstepLimits.from_model(model, cfg.footsteps.reach_fraction,
                                           cfg.footsteps.collision_clearance)  # fmt: skip
        height = cfg.posture.com_height
        command_limits = cfg.command if cfg.command is not None else _derived_limits(
            model, cfg.footsteps, height, period, cfg.swing.horizontal_end_fraction)
        mpc_x = CoMMpc(period, horizon, height, cfg.mpc.r_over_q)
        mpc_y = CoMMpc(period, horizon, height, cfg.mpc.r_over_q)
        stance = walking_stance(model, height, limits.nominal_width)
        ik = LegIK(model, upper_body=WALKING_UPPER_BODY, config=cfg.ik)
        legs_set = set(LEG_JOINTS["left"]) | set(LEG_JOINTS["right"])
        stiffness = _readonly(np.array([cfg.stiffness.legs if n in legs_set
                                        else cfg.stiffness.upper_body for n in JOINT_NAMES]))
        planner = FootstepPlanner(limits, cfg.footsteps, period)
        scheduler = PhaseScheduler(planner, round(cfg.footsteps.queue_time / period))
        stance_q = np.array([stance[n] for n in JOINT_NAMES])
        legs = FastLegKinematics(model, stance_q)
        lower, upper = model.joint_limits()
        crouch = stance_q.copy()
        for name, value in cfg.safety.crouch_posture.items():
            if name not in JOINT_INDEX:
                raise InvalidInput(f"config.safety.crouch_posture has an unknown joint "
                                   f"{name!r}")  # fmt: skip
            crouch[JOINT_INDEX[name]] = value
        safety = cfg.safety
        return cls(
            period=period, horizon=horizon, limits=limits, command_limits=command_limits,
            planner=planner,
            scheduler=scheduler, mpc_x=mpc_x, mpc_y=mpc_y, stance=stance,
            stance_q=_readonly(stance_q.copy()), ik=ik, legs=legs,
            attitude=AttitudeEstimator(period, cfg.attitude, calibration),
            supervisor=BalanceSupervisor(period, safety),
            angular_momentum=AngularMomentumController(
                model, period, cfg.angular_momentum_control, com_height=height),
            step_timing=StepTimingController(
                model, period, cfg.step_timing_control, step_duration=planner.step_time,
                com_height=height),
            capture_point=CapturePointEstimator(legs, period,
                                                pendulum_rate(height, GRAVITY),
                                                cfg.capture_point),
            step_adjustment=StepAdjustment(
                footstep_region(limits),
                {side: model.foot.sole_rectangle(side) for side in SIDES}, period,
                cfg.step_adjustment_control, com_height=height),
            heading=HeadingHold(period, cfg.heading_control),
            compliance=ComplianceCompensator(model, stance_q, cfg.compliance_model),
            gyro_damping=GyroDamping(cfg.gyro_damping_control),
            swing_levelling=SwingLevelling(cfg.swing_levelling_control),
            measured_odometry=MeasuredOdometry(legs, limits.hip_half_width),
            path=PathController(cfg.path, command_limits, period,
                                _torso_offset(model, stance)),
            stiffness=stiffness, crouch=_readonly(np.clip(crouch, lower, upper)),
            crouch_stiffness=_readonly(np.array(
                [safety.crouch_stiffness_legs if n in legs_set
                 else safety.crouch_stiffness_upper_body for n in JOINT_NAMES])),
            crouch_ticks=max(1, round(safety.crouch_duration / period)),
            joint_limits=(_readonly(lower.copy()), _readonly(upper.copy())))  # fmt: skip


#: Derived command limits by (model, planner settings, CoM height, period); the derivation
#: solves the IK some fifty times, the same for every engine of one robot and gait.
_DERIVED: dict[tuple, tuple[NaoModel, CommandLimits]] = {}


def _derived_limits(model: NaoModel, footsteps: FootstepConfig, com_height: float,
                    period: float, horizontal_end_fraction: float) -> CommandLimits:
    key = (id(model), footsteps, com_height, period, horizontal_end_fraction)
    cached = _DERIVED.get(key)
    if cached is None or cached[0] is not model:
        cached = (model, derived_command_limits(model, footsteps, com_height, period,
                                                horizontal_end_fraction))
        _DERIVED[key] = cached
    return cached[1]


def _torso_offset(model: NaoModel, stance: dict[str, float]) -> GroundPose:
    """The torso's ground pose relative to the CoM in the walking stance [m, m, rad].

    Standing, the plan holds the CoM over the feet's midpoint, the odometry's origin.
    """
    fk = model.forward_kinematics(stance, support="left")
    return GroundPose(float(fk.torso[0, 3] - fk.com[0]), float(fk.torso[1, 3] - fk.com[1]), 0.0)


def build_stages(config: WalkConfig, parts: EngineParts) -> list[Stage]:
    """The stages of one cycle for ``config``, in the order of the cycle.

    Args:
        config: The engine configuration (its feature switches choose the providers).
        parts: The components the stages wrap.

    Returns:
        The stages, for :class:`~naogait.engine.graph.StageGraph` with :data:`INPUTS`.
    """
    c, p = config, parts
    return [
        StandIn("open_loop_input", sensor_frame=None, sensing=False) if c.open_loop
        else SensorInput(),
        MotionStage(p.path, p.period),
        CalibrationHold(),
        ScheduleStage(p.planner, p.scheduler),
        MpcStateStage(p.mpc_x, p.mpc_y),
        MeasuredTorsoKinematics(p.legs),
        AttitudeStage(p.attitude),
        SupervisorStage(p.supervisor, p.period),
        AngularMomentumStage(p.angular_momentum) if c.angular_momentum
        else StandIn("no_angular_momentum", copies={"com_state_corrected": "com_state_start"},
                     com_shift=None),
        StepTimingStage(p.step_timing, p.period, c.posture.com_height) if c.step_timing
        else StandIn("no_step_timing", exchange_timing=None),
        *((CapturePointStage(p.capture_point), StepAdjustmentStage(p.step_adjustment, p.period))
          if c.step_adjustment else
          (StandIn("no_step_adjustment", capture_point=None, footstep_adjustment=None,
                   speed_scale=1.0),)),
        VerticalRate(),
        EncoderOdometry(p.measured_odometry, p.period),
        HeadingStage(p.heading) if c.heading
        else StandIn("no_heading_hold", turn_correction=0.0, heading_error=0.0),
        SchedulePreview(p.planner, p.scheduler, p.horizon),
        ZmpReferenceStage(p.horizon),
        SwingStage(p.period, c.swing),
        ComMpcStage(p.mpc_x, p.mpc_y),
        IKStage(p.ik, p.stance_q, c.posture.com_height,
                (c.posture.torso_roll, c.posture.torso_pitch)),
        ComplianceStage(p.compliance, c.posture.com_height) if c.compliance
        else StandIn("no_compliance", copies={"feedforward_positions": "planned_positions"}),
        GyroDampingStage(p.gyro_damping) if c.gyro_damping
        else StandIn("no_gyro_damping", copies={"damped_positions": "feedforward_positions"}),
        SwingLevellingStage(p.swing_levelling, p.legs) if c.swing_levelling
        else StandIn("no_swing_levelling", copies={"levelled_positions": "damped_positions"}),
        JointCommandStage(p.stiffness, p.crouch, p.crouch_stiffness, p.crouch_ticks,
                          *p.joint_limits),
        TelemetryStage(p.period, c.posture.com_height),
    ]  # fmt: skip
