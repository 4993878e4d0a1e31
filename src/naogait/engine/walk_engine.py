"""The walk engine: one control cycle from velocity command to joint positions (thesis 4.2).

Per cycle, in this order (thesis Fig. 4.1):

1. **Phase scheduler** (:mod:`naogait.walk.schedule`): commits real footsteps from the
   planner 0.5 s ahead and exchanges the support foot when a step ends.
2. **Swing foot** (:mod:`naogait.walk.swing`): the swing sole's pose in the support-sole frame.
3. **ZMP reference** (:mod:`naogait.walk.zmp_reference`): the support ankles over the next
   N cycles, real footsteps then artificial ones (thesis 4.5).
4. **CoM MPC** (:mod:`naogait.walk.com_mpc`): one per world axis; the LIPM separates the two
   horizontal axes in any fixed frame, so the MPC runs in the world (odometry) frame, where
   its state stays continuous across support exchanges.
5. **Inverse kinematics** (:class:`naogait.model.ik.LegIK`): one warm-started iteration with
   the CoM and the swing sole in the support-sole frame, the torso upright (thesis 4.2).

Balance feedback (thesis chapter 5, order of ``naogait.balance``), between steps 1 and 2:

a. **Kinematics**: the torso in the support-sole frame, ``R_sole_torso``, by forward kinematics
   of the measured leg joints (the last command where a reading is NaN).
b. **Attitude estimator** (:class:`~naogait.balance.AttitudeEstimator`): the support sole's
   tilt; the gyro offset is calibrated while the engine stands.
c. **Supervisor** (:class:`~naogait.balance.supervisor.BalanceSupervisor`): loop mode, sensor
   dropouts (open-loop fallback), fall detection (safe crouch).
d. **Angular momentum** (:class:`~naogait.balance.AngularMomentumController`, if
   ``config.angular_momentum``): shifts the MPC's CoM state by ``P theta T`` (thesis 5.10).
e. **Step timing** (:class:`~naogait.balance.StepTimingController`, if ``config.step_timing``,
   while a step runs): delays the support exchange by one cycle (thesis 5.4).
f. **Heading hold** (:mod:`naogait.balance.heading`, if ``config.heading``, beyond the
   thesis): integrates the gyro's rate about the vertical and, at each support exchange,
   sets a turn correction of the footsteps that holds the heading the robot started with.

Odometry: ``telemetry.odometry`` is the plan; ``telemetry.measured_odometry``
(:mod:`naogait.walk.odometry`) chains the steps the encoders saw at each support exchange,
with the gyro's heading once the loop is closed.

Servo compliance (:mod:`naogait.walk.compliance`, the feed-forward on and the two feedbacks
off by default, see :class:`WalkConfig`): ``config.com_feedback`` moves the IK's CoM target
by the integrated error of the encoders' CoM; after the IK, ``config.compliance`` adds the
feed-forward (soft position servos stop short of their target by ``tau / kp`` under the load
``tau``, so each leg joint is commanded that much past its planned angle; it reads no sensor
and runs with ``config.open_loop`` too) and ``config.joint_tracking`` a PID on each leg
joint's tracking error. The planned angles stay the engine's reference (warm start, crouch
ramp, kinematics fallback).

Gyro damping (:mod:`naogait.balance.gyro_damping`, ``config.gyro_damping``, on): last, while
the engine stands and calibrates the gyro, the ankles get offsets proportional
to the torso's rate in the support-sole frame, which damp the soft servos' lean mode (a robot
set down rocking comes to rest for the gyro calibration).

With ``config.open_loop``, or as long as every ``frame`` is ``None``, none of a-f runs and
the engine is the open-loop gait of chapter 4. Once a frame has arrived, a ``None`` frame is a
missing reading (the estimator holds its estimate and counts a dropout), and walking waits for
the gyro calibration (:attr:`WalkEngine.mode` ``"calibrating"``).
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from naogait.balance.angular_momentum import AngularMomentumController, AngularMomentumOutput
from naogait.balance.attitude import AttitudeEstimate, AttitudeEstimator, Calibration
from naogait.balance.com_feedback import CoMFeedback
from naogait.balance.gyro_damping import GyroDamping
from naogait.balance.heading import HeadingHold, vertical_rate
from naogait.balance.joint_tracking import JointTrackingIntegrator
from naogait.balance.step_timing import StepTimingController, StepTimingDecision
from naogait.balance.supervisor import BalanceSupervisor, LoopMode, SupervisorEvent
from naogait.engine.config import WalkConfig
from naogait.engine.telemetry import WalkTelemetry
from naogait.errors import InvalidInput
from naogait.model.ik import IKResult, IKStatus, LegIK, walking_stance
from naogait.model.joints import (
    JOINT_INDEX,
    JOINT_NAMES,
    LEG_JOINT_INDEX,
    LEG_JOINTS,
    other_side,
)
from naogait.model.kinematics import FastLegKinematics
from naogait.model.nao import NaoModel
from naogait.model.postures import WALKING_UPPER_BODY
from naogait.physics import GRAVITY
from naogait.signals import JointCommand, SensorFrame
from naogait.walk.com_mpc import CoMMpc
from naogait.walk.command import WalkCommand, clip_command
from naogait.walk.compliance import ComplianceCompensator
from naogait.walk.footsteps import Footstep, FootstepPlanner
from naogait.walk.ground import GroundPose
from naogait.walk.odometry import MeasuredOdometry
from naogait.walk.reach import FootstepLimits
from naogait.walk.schedule import PhaseScheduler
from naogait.walk.swing import SwingTrajectory
from naogait.walk.zmp_reference import zmp_reference

__all__ = ["WalkEngine"]

_NAN2 = np.full(2, np.nan)
_NAN2.setflags(write=False)


def _readonly(arr: np.ndarray) -> np.ndarray:
    arr.setflags(write=False)
    return arr


def _six(pose: GroundPose) -> np.ndarray:
    return np.array([pose.x, pose.y, 0.0, 0.0, 0.0, pose.yaw])


class WalkEngine:
    """Omnidirectional open-loop walk engine for the NAO (thesis chapter 4).

    A new engine stands in the walking stance until its first :meth:`command`.

    Args:
        model: The NAO model (hip width and soles set the footstep limits).
        config: Tunables; ``None`` is :class:`WalkConfig` ().
        calibration: Known IMU offsets (e.g. from an earlier run on the same robot); the
            engine then closes the loop at the first frame without calibrating.

    Raises:
        InvalidInput: a non-positive period, or a CoM height the legs cannot reach.
    """

    def __init__(self, model: NaoModel, config: WalkConfig | None = None,
                 calibration: Calibration | None = None) -> None:
        self.model = model
        self.config = config if config is not None else WalkConfig()
        cfg = self.config
        if not (math.isfinite(cfg.period) and cfg.period > 0.0):
            raise InvalidInput(f"config.period must be a positive number [s], got {cfg.period}")
        self.period = float(cfg.period)
        self.horizon = max(1, round(cfg.mpc.preview_time / self.period))
        self.limits = FootstepLimits.from_model(model, cfg.footsteps.reach_fraction,
                                                cfg.footsteps.collision_clearance)  # fmt: skip
        height = cfg.posture.com_height
        self.mpc_x = CoMMpc(self.period, self.horizon, height, cfg.mpc.r_over_q)
        self.mpc_y = CoMMpc(self.period, self.horizon, height, cfg.mpc.r_over_q)
        self.stance = walking_stance(model, height, self.limits.nominal_width)
        self.ik = LegIK(model, upper_body=WALKING_UPPER_BODY, config=cfg.ik)
        legs = set(LEG_JOINTS["left"]) | set(LEG_JOINTS["right"])
        self.stiffness = np.array([cfg.stiffness.legs if n in legs else cfg.stiffness.upper_body
                                   for n in JOINT_NAMES])  # fmt: skip
        self.stiffness.setflags(write=False)
        self.planner = FootstepPlanner(self.limits, cfg.footsteps, self.period)
        queue_ticks = round(cfg.footsteps.queue_time / self.period)
        self.scheduler = PhaseScheduler(self.planner, queue_ticks)
        self._ref = np.empty((2, self.horizon))
        # balance feedback (thesis chapter 5)
        self.attitude = AttitudeEstimator(self.period, cfg.attitude, calibration)
        self.angular_momentum = AngularMomentumController(
            model, self.period, cfg.angular_momentum_control, com_height=height)
        self.step_timing = StepTimingController(
            model, self.period, cfg.step_timing_control, step_duration=self.planner.step_time,
            com_height=height)
        self.supervisor = BalanceSupervisor(self.period, cfg.safety, cfg.open_loop)
        stance_q = np.array([self.stance[n] for n in JOINT_NAMES])
        self._legs = FastLegKinematics(model, stance_q)
        self.compliance = ComplianceCompensator(model, stance_q, cfg.compliance_model)
        self.joint_tracking = JointTrackingIntegrator(self.period, cfg.joint_tracking_control)
        self.com_feedback = CoMFeedback(model, stance_q, self.period, cfg.com_feedback_control)
        self.gyro_damping = GyroDamping(cfg.gyro_damping_control)
        self.heading = HeadingHold(self.period, cfg.heading_control)
        self.measured_odometry = MeasuredOdometry(self._legs, self.limits.hip_half_width)
        lower, upper = model.joint_limits()
        crouch = stance_q.copy()
        for name, value in cfg.safety.crouch_posture.items():
            if name not in JOINT_INDEX:
                raise InvalidInput(f"config.safety.crouch_posture has an unknown joint "
                                   f"{name!r}")  # fmt: skip
            crouch[JOINT_INDEX[name]] = value
        self._crouch = _readonly(np.clip(crouch, lower, upper))
        self._crouch_stiffness = _readonly(np.array(
            [cfg.safety.crouch_stiffness_legs if n in legs else
             cfg.safety.crouch_stiffness_upper_body for n in JOINT_NAMES]))  # fmt: skip
        self._crouch_ticks = max(1, round(cfg.safety.crouch_duration / self.period))
        self.reset()

    # ------------------------------------------------------------------ public API
    def reset(self, odometry: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> None:
        """Stand in the walking stance at ``odometry`` ``(x, y, theta)`` [m, m, rad].

        Raises:
            InvalidInput: ``odometry`` is not three finite numbers.
        """
        try:
            x, y, yaw = (float(v) for v in odometry)
        except (TypeError, ValueError) as exc:
            raise InvalidInput(f"odometry must be (x, y, theta) [m, m, rad], got {odometry!r}") \
                from exc
        if not all(map(math.isfinite, (x, y, yaw))):
            raise InvalidInput(f"odometry must be finite, got {odometry!r}")
        self.planner.reset(GroundPose(x, y, yaw))
        self.attitude.reset()  # keeps the calibration: same robot, same sensors
        self.angular_momentum.reset()
        self.step_timing.reset()
        self.joint_tracking.reset()
        self.com_feedback.reset()
        self.supervisor.reset()
        self.heading.reset()
        self._heading_correction = 0.0
        self._walk_held = False
        self._fall_tick: int | None = None
        self._fall_positions: np.ndarray | None = None
        self.scheduler.reset()
        self.measured_odometry.reset(self.scheduler.feet[self.scheduler.support_side],
                                     self.scheduler.support_side)
        self.mpc_x.reset(np.array([x, 0.0, 0.0]))
        self.mpc_y.reset(np.array([y, 0.0, 0.0]))
        self.ik.reset(self.stance)
        self._tick = 0
        self._command: WalkCommand | None = None
        self._swing: SwingTrajectory | None = None
        self._positions = np.array([self.stance[n] for n in JOINT_NAMES])
        self._support_matrix = _readonly(self.support_pose().matrix())
        self._target_matrix: np.ndarray | None = None
        self.telemetry: WalkTelemetry | None = None

    def command(self, vx: float, vy: float, vtheta: float) -> WalkCommand:
        """Walk at ``(vx, vy, vtheta)`` [m/s, m/s, rad/s]; all zeros walks on the spot.

        The command is clipped onto the ellipsoid of ``config.command`` and applies to the
        footsteps planned from now on (they are committed 0.5 s ahead, thesis 4.5).

        Returns:
            The command in force after clipping.

        Raises:
            InvalidCommand: a component is not finite; the previous command stays.
        """
        cmd, _ = clip_command(vx, vy, vtheta, self.config.command)
        self._command = cmd
        self._sync_planner_command()
        return cmd

    def stand(self) -> None:
        """Stop: ramp the strides down and end with the feet side by side."""
        self._command = None
        self._sync_planner_command()

    def _sync_planner_command(self) -> None:
        """The planner walks the user's command unless walking is held (calibration)."""
        self.planner.set_command(None if self._walk_held else self._command)

    def recalibrate(self) -> None:
        """Calibrate the IMU offsets again at the next still standing (thesis 5.2)."""
        self.attitude.recalibrate()

    @property
    def mode(self) -> LoopMode:
        """Balance loop mode of the last cycle (:class:`~naogait.balance.supervisor.LoopMode`)."""
        return self.supervisor.mode

    @property
    def status(self) -> str:
        """:attr:`mode` as a string (``"open_loop"``, ``"closed_loop"``, ``"fallen"``, ...)."""
        return self.supervisor.mode.value

    @property
    def events(self) -> list[SupervisorEvent]:
        """Changes of loop mode since the last reset (calibration, dropouts, fall)."""
        return list(self.supervisor.events)

    @property
    def fallen(self) -> bool:
        """A fall was detected (latched until :meth:`reset`)."""
        return self.supervisor.mode is LoopMode.FALLEN

    def delay_exchange(self) -> bool:
        """Delay the current step's support exchange by one cycle (thesis 5.4).

        Returns:
            True if a step was running, False when standing.
        """
        return self.scheduler.delay_exchange()

    @property
    def time(self) -> float:
        """Time of the last cycle [s]."""
        return self._tick * self.period

    @property
    def walking(self) -> bool:
        """A step is running or queued."""
        return self.scheduler.walking

    @property
    def com_state(self) -> np.ndarray:
        """MPC CoM states in the world frame, (3, 2) [m, m/s, m/s^2].

        Rows are position, velocity and acceleration, columns the x and y axes. Writable:
        ``engine.com_state = s`` (the balance controllers shift it, thesis Fig. 5.7).
        """
        return np.column_stack([self.mpc_x.state, self.mpc_y.state])

    @com_state.setter
    def com_state(self, value: np.ndarray) -> None:
        arr = np.asarray(value, dtype=float)
        if arr.shape != (3, 2) or not np.all(np.isfinite(arr)):
            raise InvalidInput(f"com_state must be a finite (3, 2) array, got shape {arr.shape}")
        self.mpc_x.set_state(arr[:, 0])
        self.mpc_y.set_state(arr[:, 1])

    def shift_com_in_support(self, dx: float, dy: float) -> None:
        """Move the MPC's CoM position by ``(dx, dy)`` given in the support-sole frame [m].

        The angular-momentum controller's per-cycle correction (thesis 5.8-5.10, errata: the
        CoM state of the MPC is shifted by ``P theta T`` in each plane of the support sole).

        Raises:
            InvalidInput: a component is not finite.
        """
        if not (math.isfinite(dx) and math.isfinite(dy)):
            raise InvalidInput(f"shift must be finite [m], got ({dx!r}, {dy!r})")
        x, y = self.mpc_x.state, self.mpc_y.state
        # the CoM's frame with the support sole's heading; the shift is a point in it
        com_x, com_y = GroundPose(float(x[0]), float(y[0]), self.support_pose().yaw).point(dx, dy)
        self.mpc_x.set_state(np.array([com_x, x[1], x[2]]))
        self.mpc_y.set_state(np.array([com_y, y[1], y[2]]))

    def holding_command(self, measured: np.ndarray) -> np.ndarray:
        """The positions that hold a standing robot where it is, (26,) [rad].

        A position servo holding a load stands off its target by ``tau / kp``; commanding the
        measured angles of a stiff robot would take that torque away and let it sink. With
        ``config.compliance`` this is eq. (1) of :mod:`naogait.walk.compliance` at the
        measured pose, both soles on the ground and the weight under the CoM:
        ``q_hold = q_meas + tau(q_meas) / kp``; without it (stiff servos) the measured pose.
        A start-up ramp from a pose another program holds begins here (LoLA client).

        Args:
            measured: Measured joint angles in NAOqi order, (26,) [rad]; NaN entries are
                replaced by the walking stance.

        Raises:
            InvalidInput: ``measured`` is not a (26,) array.
        """
        q = np.asarray(measured, dtype=float)
        if q.shape != (len(JOINT_NAMES),):
            raise InvalidInput(f"measured must be a ({len(JOINT_NAMES)},) array [rad], "
                               f"got shape {q.shape}")  # fmt: skip
        stance = np.array([self.stance[n] for n in JOINT_NAMES])
        q = np.where(np.isfinite(q), q, stance)
        q[JOINT_INDEX["RHipYawPitch"]] = q[JOINT_INDEX["LHipYawPitch"]]
        if not self.config.compliance:
            return q
        return self.compliance.compensate(q, "left", True)

    def support_pose(self) -> GroundPose:
        """World pose of the current support sole (the frame of the IK targets)."""
        return self.scheduler.feet[self.scheduler.support_side]

    # ------------------------------------------------------------------ one cycle
    def tick(self, frame: SensorFrame | None = None) -> JointCommand:
        """Run one control cycle and return the joint targets for it.

        Args:
            frame: This cycle's sensor readings, or ``None`` (none came: a dropout once frames
                have arrived); not read with ``config.open_loop``.

        Returns:
            Positions for all 26 NAOqi joints (arms and head in ``WALKING_UPPER_BODY``) and
            the per-joint stiffness, state ``"standing"``, ``"walking"`` or ``"fallen"``
            (after a detected fall: the ramp to the crouch at the crouch stiffness). Never
            NaN: an unusable IK result holds the previous positions (``telemetry.held``).

        Raises:
            InvalidInput: ``frame`` is neither a :class:`SensorFrame` nor ``None``.
        """
        if frame is not None and not isinstance(frame, SensorFrame):
            raise InvalidInput(f"frame must be a SensorFrame or None, got {type(frame)!r}")
        tick = self._tick + 1
        sched = self.scheduler
        sup = self.supervisor
        if frame is not None and not self.config.open_loop:
            sup.frame_arrived()
        sensing = sup.sensing
        hold = sensing and not self.attitude.calibrated and sup.mode in (
            LoopMode.OPEN_LOOP, LoopMode.CALIBRATING)
        if hold != self._walk_held:
            self._walk_held = hold
            self._sync_planner_command()
        event = sched.advance(tick)
        if event.exchanged:
            readings = None if (frame is None or self.config.open_loop) \
                else frame.joint_positions
            self.measured_odometry.exchange(sched.support_side, readings, self._positions)
        step = sched.current
        support = sched.feet[sched.support_side]
        # a-c. kinematics, attitude estimate, loop mode
        est: AttitudeEstimate | None = None
        torso_tilt = math.nan
        rot: np.ndarray | None = None
        if sensing:
            rot = self._torso_in_support(frame, sched.support_side)
            est = self.attitude.step(frame, rot, sched.support_side,
                                     standing=not sched.walking)
            sup.update(tick * self.period, est, rot)
            torso_tilt = sup.tilt
        mode = sup.mode
        # d-e. balance controllers
        am_out: AngularMomentumOutput | None = None
        timing: StepTimingDecision | None = None
        if mode.closed and est is not None:
            if self.config.angular_momentum:
                am_out = self.angular_momentum.step(est.roll, est.pitch, self.mpc_x.state,
                                                    self.mpc_y.state, support,
                                                    sched.support_side)  # fmt: skip
                self.mpc_x.set_state(am_out.com_x)
                self.mpc_y.set_state(am_out.com_y)
            if self.config.step_timing and step is not None:
                timing = self._step_timing(tick, support, step)
        yaw_rate = self._vertical_rate(frame, rot, est, mode)
        self.measured_odometry.integrate(yaw_rate, self.period)
        self._heading_hold(tick, yaw_rate, est, mode, event.exchanged)
        com_feedback = self.config.com_feedback and sensing and mode is not LoopMode.FALLEN
        if com_feedback:
            self.com_feedback.update(None if frame is None else frame.joint_positions)
        # 2. swing foot, in the support-sole frame
        if event.exchanged:  # shared by the telemetry of the step's cycles: read-only
            self._support_matrix = _readonly(support.matrix())
            self._target_matrix = None if step is None else _readonly(step.target.matrix())
        if event.started and step is not None:
            self._swing = SwingTrajectory(_six(support.relative(step.start)),
                                          _six(support.relative(step.target)),
                                          step.duration_ticks * self.period, self.config.swing)
        if step is not None and self._swing is not None:
            swing_in_support = self._swing.pose_matrix((tick - sched.current_start) * self.period)
        else:
            swing_foot = sched.feet[other_side(sched.support_side)]
            swing_in_support = support.relative(swing_foot).matrix()
        # 3. ZMP reference for cycles tick .. tick + N - 1 (world frame)
        ref = zmp_reference(sched.timeline(self.horizon), tick, self.horizon, self._ref)
        # 4. CoM MPC, both world axes: state at `tick` from the state at `tick - 1`
        sx = self.mpc_x.step(None, ref[0], check=False)
        sy = self.mpc_y.step(None, ref[1], check=False)
        # 5. IK in the support-sole frame
        height = self.config.posture.com_height
        com_in_support = support.local_point(float(sx[0]), float(sy[0]))
        posture = self.config.posture
        com_x, com_y = self.com_feedback.target(sched.support_side, *com_in_support,
                                                com_feedback)
        result = self.ik.step(sched.support_side, np.array([com_x, com_y, height]),
                              swing_in_support, (posture.torso_roll, posture.torso_pitch))
        q = result.q_vector
        held = result.status is IKStatus.HELD_PREVIOUS or not np.all(np.isfinite(q))
        if not held:
            self._positions = q
        self._tick = tick
        state = "walking" if sched.walking else "standing"
        positions, stiffness = self._positions, self.stiffness
        if self.config.compliance:
            positions = self._compliance_command(positions, support, step is None, sx, sy)
        if self.config.joint_tracking and sensing and mode is not LoopMode.FALLEN:
            self.joint_tracking.update(None if frame is None else frame.joint_positions)
            positions = self.joint_tracking.apply(self._positions, positions.copy(),
                                                  sched.support_side, step is None)
        if self.config.gyro_damping and frame is not None and rot is not None \
                and self._gyro_damping_active(mode, step is None):
            positions = self.gyro_damping.apply(positions, self._gyro_rate(frame), rot,
                                                sched.support_side, step is None)
        if mode is LoopMode.FALLEN:
            state = "fallen"
            positions, stiffness = self._crouch_command(tick), self._crouch_stiffness
        tel = self._telemetry(tick, state, event.exchanged, sx, sy, ref, support,
                              swing_in_support, result, held)  # fmt: skip
        self.telemetry = self._balance_telemetry(tel, mode, est, torso_tilt, am_out, timing)
        return JointCommand(positions, stiffness, state)

    # ------------------------------------------------------------------ balance helpers
    def _compliance_command(self, q: np.ndarray, support: GroundPose, both_feet: bool,
                            sx: np.ndarray, sy: np.ndarray) -> np.ndarray:
        """``q`` plus the servo deflection under its load (:mod:`naogait.walk.compliance`).

        The ground reaction acts at the MPC's ZMP ``c - (h / g) c_ddot`` (thesis 4.3) with the
        MPC's CoM acceleration, both turned into the support-sole frame.
        """
        h_over_g = self.config.posture.com_height / GRAVITY
        zmp = support.local_point(float(sx[0] - h_over_g * sx[2]), float(sy[0] - h_over_g * sy[2]))
        acceleration = support.local_vector(float(sx[2]), float(sy[2]))
        return self.compliance.compensate(q, self.scheduler.support_side, both_feet, zmp,
                                          acceleration)

    def _gyro_damping_active(self, mode: LoopMode, standing: bool) -> bool:
        """``config.gyro_damping_control.active`` for this cycle's mode."""
        if mode is LoopMode.CALIBRATING:
            return True
        active = self.config.gyro_damping_control.active
        return mode is LoopMode.CLOSED_LOOP and (
            active == "always" or (active == "standing" and standing))

    def _gyro_rate(self, frame: SensorFrame) -> np.ndarray:
        """The frame's gyro less the calibrated offset (the raw reading before calibration)."""
        cal = self.attitude.calibration
        gyro = np.asarray(frame.gyro, dtype=float)
        return gyro if cal is None else gyro - cal.gyro_offset

    def _torso_in_support(self, frame: SensorFrame | None, support: str) -> np.ndarray:
        """``R_sole_torso`` by FK of the measured support leg, 3x3 (thesis 5.2, step a).

        A NaN reading (or no frame) is replaced by the last commanded angle of that joint.
        With ``config.tilt_kinematics == "commanded"`` the commanded angles are used
        throughout: the thesis' assumption of a torso kept as commanded relative to the sole,
        so that joint play and servo compliance count as sole tilt.
        """
        commanded = self._positions
        idx = LEG_JOINT_INDEX[support]
        if frame is None or self.config.tilt_kinematics == "commanded":
            q = [float(commanded[i]) for i in idx]
        else:
            measured = frame.joint_positions
            q = [float(measured[i]) if math.isfinite(measured[i]) else float(commanded[i])
                 for i in idx]  # fmt: skip
        _, r, _ = self._legs.leg(support, q)  # R_torso_sole, row-major
        return np.array([[r[0], r[3], r[6]], [r[1], r[4], r[7]], [r[2], r[5], r[8]]])

    def _step_timing(self, tick: int, support: GroundPose, step: Footstep) -> StepTimingDecision:
        """Step e: one cycle of the step-timing controller (thesis 5.4).

        The lateral MPC state and the next ankle go in the support-sole frame; the exchange
        is delayed one cycle when the controller says so.
        """
        x, y = self.mpc_x.state, self.mpc_y.state
        _, com_y = support.local_point(float(x[0]), float(y[0]))
        _, com_vy = support.local_vector(float(x[1]), float(y[1]))
        next_ankle_y = support.relative(step.target).y
        time_to_exchange = (self.scheduler.current_end - tick) * self.period
        decision = self.step_timing.step(com_y, com_vy, self.scheduler.support_side,
                                         next_ankle_y, time_to_exchange)  # fmt: skip
        if decision.delay:
            self.scheduler.delay_exchange()
        return decision

    def _vertical_rate(self, frame: SensorFrame | None, rot: np.ndarray | None,
                       est: AttitudeEstimate | None, mode: LoopMode) -> float | None:
        """The torso's calibrated rate about the vertical (heading eq. 1), loop closed only."""
        if not (mode.closed and est is not None and est.calibrated and not est.held
                and frame is not None and rot is not None):  # fmt: skip
            return None
        gyro = self._gyro_rate(frame)
        if not np.all(np.isfinite(gyro)):
            return None
        return vertical_rate(gyro, rot, est.roll, est.pitch)

    def _heading_hold(self, tick: int, rate: float | None, est: AttitudeEstimate | None,
                      mode: LoopMode, exchanged: bool) -> None:
        """Step f: the heading hold (:mod:`naogait.balance.heading`), loop closed only.

        The gyro's heading is integrated every cycle; the turn correction is refreshed at each
        support exchange and goes into the footstep command.
        """
        sched = self.scheduler
        if not (self.config.heading and mode.closed and est is not None):
            self.heading.reset()
            correction = 0.0
        else:
            reference = sched.odometry(tick).yaw - sched.turn_added(tick)
            self.heading.update(rate, reference, sched.walking)
            if not sched.walking:
                correction = 0.0
            elif exchanged:
                correction = self.heading.refresh()
            else:
                correction = self._heading_correction
        if correction != self._heading_correction:
            self._heading_correction = correction
            self.planner.set_turn_correction(correction)

    def _crouch_command(self, tick: int) -> np.ndarray:
        """The ramp from the positions at the fall to :data:`CROUCH_POSTURE` (safety)."""
        if self._fall_tick is None:
            self._fall_tick = tick
            self._fall_positions = self._positions.copy()
            self.stand()
        start = self._fall_positions
        fraction = min(1.0, (tick - self._fall_tick) / self._crouch_ticks)
        return start + fraction * (self._crouch - start)

    def _balance_telemetry(self, tel: WalkTelemetry, mode: LoopMode,
                           est: AttitudeEstimate | None, torso_tilt: float,
                           am_out: AngularMomentumOutput | None,
                           timing: StepTimingDecision | None) -> WalkTelemetry:
        if est is None and mode is LoopMode.OPEN_LOOP:
            return tel
        return replace(
            tel, mode=mode.value, closed_loop=mode.closed,
            calibrated=self.attitude.calibrated,
            sole_tilt=_NAN2 if est is None else np.array([est.roll, est.pitch]),
            sole_tilt_rate=_NAN2 if est is None else np.array([est.roll_rate, est.pitch_rate]),
            torso_tilt=torso_tilt, sensor_held=bool(est is not None and est.held),
            am_shift=np.zeros(2) if am_out is None else am_out.shift_applied,
            am_bounded=(False, False) if am_out is None else am_out.bounded,
            exchange_delayed=bool(timing is not None and timing.delay),
            step_delay=0.0 if timing is None else timing.step_delay,
            predicted_exchange=math.nan if timing is None else timing.predicted_remaining,
            heading_error=self.heading.error, heading_correction=self._heading_correction)

    def _telemetry(self, tick: int, state: str, exchanged: bool, sx: np.ndarray,
                   sy: np.ndarray, ref: np.ndarray, support: GroundPose,
                   swing_in_support: np.ndarray, result: IKResult, held: bool) -> WalkTelemetry:
        sched = self.scheduler
        h_over_g = self.config.posture.com_height / GRAVITY
        support_m = self._support_matrix
        swing_world = support_m @ swing_in_support
        feet = {sched.support_side: support_m,
                other_side(sched.support_side): swing_world}
        step = sched.current
        odo = sched.odometry(tick)
        cmd = self._command
        return WalkTelemetry(
            time=tick * self.period, tick=tick, state=state, support=sched.support_side,
            phase=sched.phase(tick), exchanged=exchanged,
            command=None if cmd is None else cmd.as_tuple(),
            com=np.array([sx[0], sy[0], self.config.posture.com_height]),
            com_velocity=np.array([sx[1], sy[1]]), com_acceleration=np.array([sx[2], sy[2]]),
            zmp_mpc=np.array([sx[0] - h_over_g * sx[2], sy[0] - h_over_g * sy[2]]),
            zmp_ref=np.array([ref[0, 0], ref[1, 0]]), left_sole=feet["left"],
            right_sole=feet["right"],
            swing_target=None if step is None else self._target_matrix,
            odometry=np.array([odo.x, odo.y, odo.yaw]),
            measured_odometry=np.array(self.measured_odometry.pose, dtype=float),
            ik_status=result.status,
            ik_com_error=result.com_error, held=held)  # fmt: skip
