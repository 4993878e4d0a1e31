"""Configuration of the walk engine: the feature switches and one frozen config per stage.

Override any field with :func:`dataclasses.replace`; nothing is read from globals.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

from naogait.balance.angular_momentum import AngularMomentumConfig
from naogait.balance.attitude import AttitudeConfig
from naogait.balance.capture_point import CapturePointConfig
from naogait.balance.gyro_damping import GyroDampingConfig
from naogait.balance.heading import HeadingConfig
from naogait.balance.step_adjustment import StepAdjustmentConfig
from naogait.balance.step_timing import StepTimingConfig
from naogait.balance.supervisor import SafetyConfig
from naogait.balance.swing_levelling import SwingLevellingConfig
from naogait.errors import InvalidInput
from naogait.model.ik import IKConfig
from naogait.model.postures import LEG_STIFFNESS, UPPER_BODY_STIFFNESS, WALKING_COM_HEIGHT
from naogait.walk.com_mpc import MpcConfig
from naogait.walk.command import CommandLimits
from naogait.walk.compliance import ComplianceConfig
from naogait.walk.footsteps import FootstepConfig
from naogait.walk.path import PathConfig
from naogait.walk.swing import SwingConfig


@dataclass(frozen=True)
class PostureConfig:
    """Body posture of the gait.

    Attributes:
        com_height: CoM height above the support sole [m]
            (:data:`~naogait.model.postures.WALKING_COM_HEIGHT`, thesis Table 4.1). The MPC's
            cart-table height and the IK's CoM target.
        torso_roll: Torso roll in the support-sole frame [rad]; 0, upright (thesis 4.2).
        torso_pitch: Torso pitch in the support-sole frame [rad]; 0, upright (thesis 4.2).
    """

    com_height: float = WALKING_COM_HEIGHT
    torso_roll: float = 0.0
    torso_pitch: float = 0.0


@dataclass(frozen=True)
class StiffnessConfig:
    """Joint stiffness while walking, 0..1 (NAOqi's fraction of the maximum torque).

    Attributes:
        legs: Leg joints (:data:`~naogait.model.postures.LEG_STIFFNESS`, thesis 3.4.2).
        upper_body: Head and arm joints
            (:data:`~naogait.model.postures.UPPER_BODY_STIFFNESS`, thesis 3.4.2).
    """

    legs: float = LEG_STIFFNESS
    upper_body: float = UPPER_BODY_STIFFNESS


#: The engine's swing: 25 mm high, its horizontal motion done by 85 % of the step (the
#: thesis' :class:`~naogait.walk.swing.SwingConfig` is 20 mm and 90 %). On the identified
#: robot the swing foot leaves the floor late and lands early (in the air 0.155 s of a
#: 0.25 s step walking sideways at 0.1 m/s, training seed 0): what the horizontal motion
#: still had to do after the touchdown was lost, and a sideways step landed 17 mm short of
#: its 47 mm opening. Chosen on the training seeds 0-9 (``docs/balance-design.md``
#: section 11): 60 walks of 30 s at six commands (forward 0.2 and 0.25 m/s, backward 0.15,
#: sideways 0.1, turning 0.5 rad/s and a mixed command, the legs' reach as the command
#: limits) passed 50 times against 36 with the thesis' swing (3 falls each), and the
#: 1.5 N s pushes in 8 directions (240 walks) were survived 176 times against 174.
#: Its lateral coordinate runs 20 ms ahead of the step's clock (``lateral_lead``, swing (L)):
#: walking sideways the foot still landed before its lateral motion was done, and the walk
#: covered 79-81 % of the commanded distance at 0.1 m/s (section 12). On the same training
#: walks (30 s, with sideways at -0.1 m/s added: 70 walks) 65 passed against 58, with 4 falls
#: either way; the pushes 173 against 176 of 240 (178 with 30 ms); 15-30 ms is a plateau, and
#: 40 ms made 9 of 10 walks at the sideways reach (0.14 m/s) fall. A lead of the forward
#: coordinate too (20 ms) made all 10 walks at 0.25 m/s fall: the forward strides are not
#: short (they land long from 0.2 m/s on).
#: A retargeted step is a catching step (swing (A) and the catching step's apex,
#: ``docs/balance-design.md`` section 18): its correction runs 30 ms ahead of the step's
#: clock, and a short step (planned travel up to 80 mm, walking up to about 0.16 m/s)
#: moved more than 20 mm (beyond the undisturbed gait's capture-point noise of about 1 cm)
#: before its apex lifts to 35 mm. Pushed backward, the swing foot had touched down 4-5 cm
#: short of its catching step. Chosen on the training seeds 0-9 (1.5 N s pushes in 8
#: directions, 240 walks): 198 survived against 173; 202 with the apex raised on every
#: step, but that made forward walks at 0.2-0.25 m/s, whose strides the adjustment shortens
#: by 5-6 cm in a quarter of the steps, cover 0.92 and 0.83 of the distance against 0.99 and
#: 0.93. 20 and 40 ms of lead, and 45 mm of apex, were as good (200-204); 30 mm was not
#: (190); a lower apex (10-15 mm) made nearly every backward push fall.
ENGINE_SWING = SwingConfig(step_height=0.025, horizontal_end_fraction=0.85,
                           lateral_lead=0.02, adjustment_lead=0.03, catch_step_height=0.035,
                           catch_distance=0.02, catch_max_travel=0.08)
#: The thesis' swing (4.4: 20 mm, the horizontal motion done by 90 % of the step), which the
#: experiments run.
THESIS_SWING = SwingConfig()


@dataclass(frozen=True)
class WalkConfig:
    """Everything the engine can tune: the feature switches and one frozen config per stage.

    Override with :func:`dataclasses.replace`, e.g.
    ``replace(cfg, swing=replace(cfg.swing, step_height=0.015))``.

    Feature switches (thesis chapter 5 and beyond) choose the stages of the cycle
    (:mod:`naogait.engine.wiring`): a switch that is off replaces its stage by a stand-in
    that leaves the plan as it is (no shift, no delay, no correction, no offset). With
    ``open_loop`` set, or while no sensor frame has arrived, the engine is the open-loop gait
    of chapter 4 exactly (it reads no sensor, not even for fall detection). Otherwise the
    attitude estimator runs on every frame and the switches add the controllers one by one.
    :meth:`from_flags` builds a configuration from command-line style flags.

    Attributes:
        angular_momentum: Run the angular-momentum controller (thesis 5.3).
        step_timing: Run the step-timing controller (thesis 5.4).
        step_adjustment: Move the running step's landing point with the capture point
            (:mod:`naogait.balance.step_adjustment`, beyond the thesis): a wider, longer or
            shorter step, and a slower walk after a large adjustment. Runs with the loop
            closed only.
        open_loop: Read no sensors at all: the chapter 4 gait.
        compliance: Add the servo-compliance feed-forward to the leg commands
            (:mod:`naogait.walk.compliance`): each joint is commanded past its planned angle
            by the deflection of a soft servo under the planned configuration's load,
            ``tau / kp`` with ``compliance_model.kp`` the robot's servo gain. A feed-forward:
            it reads no sensor and also runs with ``open_loop``. On by default: on the
            simulated robot before the plant identification (today's ``worn`` preset) it
            removes the static sag (knees, torso lean); there, with ``compliance_model.kp``
            16.9, 41-45 of 50 walks of 30 s passed (no fall, 80 % of the commanded distance),
            against 2 of 25 without it (:mod:`naogait.walk.compliance`; measured with the
            estimator's torso taken as commanded, since removed). A robot with stiff servos (the
            simulator's ``ideal`` preset, kp 300) needs it off (:meth:`stiff_servos`), or it
            over-compensates about 17 times.
        gyro_damping: Add the gyro damping of the body's lean to the ankle commands
            (:mod:`naogait.balance.gyro_damping`, beyond the thesis): ankle offsets
            proportional to the torso's rate in the support-sole frame, while the engine stands
            and calibrates the gyro (a robot set down rocking comes to rest sooner). Needs
            sensor frames.
        heading: Hold the heading against yaw drift (:mod:`naogait.balance.heading`, beyond
            the thesis): the gyro's yaw about the vertical against the plan's, fed back as a
            turn rate added to the footstep command (at most 0.1 rad/s). Runs with the loop
            closed only. On the simulated robot before the plant identification (today's
            ``worn`` preset) it kept 30 s walks within 0.15 rad of the heading they started
            with, against up to 1.4 rad without it.
        swing_levelling: Land the swing sole parallel to the ground
            (:mod:`naogait.balance.swing_levelling`, beyond the thesis): ankle offsets on the
            swing leg, learnt over the steps from the swing sole's tilt that the encoders and
            the attitude estimate measure. Learns with the loop closed only.
        period: Control cycle [s]; 10 ms on the NAO V5 (thesis Table 4.1), 12 ms on the
            V6 (LoLA, see :meth:`nao_v6`). The MPC period follows it, and the preview,
            queue and step durations are converted to cycles of it.
        command: Command clipping ellipsoid (read back as ``WalkEngine.command_limits``).
            ``None`` derives it from the legs' reach at the planner's step duration
            (:func:`naogait.walk.speed_limits.derived_command_limits`: 0.28 m/s forward and
            backward, 0.14 m/s sideways at the 0.25 s step, and 1.5 rad/s on the 0.30 s
            steps of a fast turn, ``FootstepConfig.max_turn_acceleration``, whose opening
            is the largest the gait walks, ``FootstepConfig.max_turn_opening``). The default
            is
            the thesis' best walks (:class:`~naogait.walk.command.CommandLimits`): on the
            identified robot the gait falls well inside the legs' reach (held-out seeds
            10-29, 30 s, the engine's defaults: forward at 0.28 m/s 11 of 20 walks kept
            80 % of the distance and 4 fell, against 18 and 2 at 0.2 m/s; sideways at
            0.14 m/s none, covering about 55 %; backward at 0.2 m/s 19 of 20,
            ``docs/balance-design.md`` section 11), so the reach is not yet the limit.
        footsteps: Footstep planner.
        swing: Swing-foot trajectory; :data:`ENGINE_SWING` (the experiments run the
            thesis' shape, :data:`THESIS_SWING`).
        mpc: CoM MPC.
        posture: CoM height and torso orientation.
        stiffness: Joint stiffness.
        ik: Leg inverse kinematics.
        attitude: Attitude estimator (thesis 5.2).
        angular_momentum_control: Angular-momentum controller (thesis 5.3); the engine gives
            it the gait's CoM height (``posture.com_height``).
        step_timing_control: Step-timing controller (thesis 5.4); the engine gives it the
            gait's step duration (``footsteps.step_duration`` in whole cycles) and CoM height.
        step_adjustment_control: Step adjustment; the engine gives it the footstep region
            and the gait's CoM height.
        capture_point: The measured capture point of ``step_adjustment``.
        safety: Calibration wait, sensor dropouts, fall detection and the safe crouch.
        compliance_model: The engine's model of the leg servos (stiffness ``kp``) for
            ``compliance``.
        gyro_damping_control: The gains of ``gyro_damping``.
        heading_control: The gains of ``heading``.
        swing_levelling_control: The learning of ``swing_levelling``.
        path: The path controller of :meth:`WalkEngine.walk_to` (:mod:`naogait.walk.path`).
    """

    period: float = 0.01
    angular_momentum: bool = True
    step_timing: bool = True
    step_adjustment: bool = True
    open_loop: bool = False
    compliance: bool = True
    gyro_damping: bool = True
    heading: bool = True
    swing_levelling: bool = True
    command: CommandLimits | None = field(default_factory=CommandLimits)
    footsteps: FootstepConfig = field(default_factory=FootstepConfig)
    swing: SwingConfig = ENGINE_SWING
    mpc: MpcConfig = field(default_factory=MpcConfig)
    posture: PostureConfig = field(default_factory=PostureConfig)
    stiffness: StiffnessConfig = field(default_factory=StiffnessConfig)
    ik: IKConfig = field(default_factory=IKConfig)
    attitude: AttitudeConfig = field(default_factory=AttitudeConfig)
    angular_momentum_control: AngularMomentumConfig = field(
        default_factory=AngularMomentumConfig)
    step_timing_control: StepTimingConfig = field(default_factory=StepTimingConfig)
    step_adjustment_control: StepAdjustmentConfig = field(
        default_factory=StepAdjustmentConfig)
    capture_point: CapturePointConfig = field(default_factory=CapturePointConfig)
    safety: SafetyConfig = field(default_factory=SafetyConfig)
    compliance_model: ComplianceConfig = field(default_factory=ComplianceConfig)
    gyro_damping_control: GyroDampingConfig = field(default_factory=GyroDampingConfig)
    heading_control: HeadingConfig = field(default_factory=HeadingConfig)
    swing_levelling_control: SwingLevellingConfig = field(
        default_factory=SwingLevellingConfig)
    path: PathConfig = field(default_factory=PathConfig)

    def __post_init__(self) -> None:
        for name in ("angular_momentum", "step_timing", "step_adjustment", "open_loop",
                     "compliance", "gyro_damping", "heading", "swing_levelling"):
            value = getattr(self, name)
            if not isinstance(value, bool):
                raise InvalidInput(f"WalkConfig.{name} must be True or False, got {value!r}")

    def stiff_servos(self) -> WalkConfig:
        """This configuration for a robot with stiff servos: no feed-forward, no damping.

        No compliance feed-forward and no gyro damping. For the simulator's ``ideal`` preset
        (servo gain 300 N m/rad), where the feed-forward sized for the NAO's soft servos
        would over-compensate, and the damping gains (an ankle offset per rad/s, i.e. a
        damper of ``kp`` times the gain) would damp 14 times harder than intended, on a body
        that has no soft lean mode to damp.
        """
        return replace(self, compliance=False, gyro_damping=False)

    @classmethod
    def nao_v6(cls) -> WalkConfig:
        """The NAO V6 cycle: its LoLA interface exchanges one packet every 12 ms."""
        return cls(period=0.012)

    @classmethod
    def from_flags(cls, *, no_am: bool = False, no_timing: bool = False,
                   open_loop: bool = False, no_heading: bool = False,
                   no_levelling: bool = False, no_step_adjust: bool = False,
                   base: WalkConfig | None = None) -> WalkConfig:
        """The configuration of the command line's controller switches.

        ``--no-am``, ``--no-timing``, ``--no-heading``, ``--no-levelling``,
        ``--no-step-adjust``, ``--open-loop``.

        Args:
            no_am: Switch the angular-momentum controller off.
            no_timing: Switch the step-timing controller off.
            open_loop: Read no sensors at all (implies the others).
            no_heading: Switch the heading hold off.
            no_levelling: Switch the swing-foot levelling off.
            no_step_adjust: Switch the step adjustment off.
            base: Configuration to start from; ``None`` is ``WalkConfig()``.

        Returns:
            ``base`` with the six switches set.

        Raises:
            InvalidInput: a flag is not a bool.
        """
        flags = {"no_am": no_am, "no_timing": no_timing, "open_loop": open_loop,
                 "no_heading": no_heading, "no_levelling": no_levelling,
                 "no_step_adjust": no_step_adjust}
        for name, value in flags.items():
            if not isinstance(value, bool):
                raise InvalidInput(f"{name} must be True or False, got {value!r}")
        base = base if base is not None else cls()
        return replace(base, angular_momentum=not (no_am or open_loop),
                       step_timing=not (no_timing or open_loop),
                       heading=not (no_heading or open_loop),
                       swing_levelling=not (no_levelling or open_loop),
                       step_adjustment=not (no_step_adjust or open_loop), open_loop=open_loop)
