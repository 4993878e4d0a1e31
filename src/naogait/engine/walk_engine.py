"""The walk engine: one control cycle from velocity command to joint positions (thesis 4.2).

A cycle is a sequence of stages (:mod:`naogait.engine.stages`) that hand each other their
results through one per-cycle record; each declares what it requires (this cycle), uses
(last cycle) and provides, and :class:`~naogait.engine.graph.StageGraph` orders them when
the engine is built (:mod:`naogait.engine.wiring` registers them). In order (thesis Fig.
4.1, chapter 5):

1. ``sensor_input``, ``motion``, ``calibration_hold``: the cycle's frame; the walk command
   of the request in force (a velocity, or the path controller's toward a pose,
   :mod:`naogait.walk.path`); no footstep command while walking waits for the gyro
   calibration.
2. ``schedule``: footsteps committed 0.5 s ahead, the support exchange (thesis 4.5).
3. ``mpc_state``, ``torso_kinematics``, ``attitude``, ``supervisor``: the CoM state the cycle
   starts from, the torso in the support-sole frame, the sole's tilt (5.2), the loop mode.
4. ``angular_momentum`` (5.3), ``step_timing`` (5.4), ``capture_point``,
   ``step_adjustment``, ``vertical_rate``, ``encoder_odometry``, ``heading_hold``: the
   closed-loop corrections and the measured steps.
5. ``schedule_preview``, ``zmp_reference``, ``swing``, ``com_mpc``, ``ik``: the open-loop
   pattern of chapter 4 with those corrections applied.
6. ``compliance``, ``gyro_damping``, ``swing_levelling``, ``joint_command``, ``telemetry``:
   the joint command and the record of the cycle.

With ``config.open_loop``, or as long as every ``frame`` is ``None``, the stages that read
sensors hold and the engine is the open-loop gait of chapter 4. Once a frame has arrived, a
``None`` frame is a missing reading (the estimator holds its estimate and counts a dropout),
and walking waits for the gyro calibration (:attr:`WalkEngine.mode` ``"calibrating"``).

Odometry: ``telemetry.odometry`` is the plan; ``telemetry.measured_odometry`` chains the
steps the encoders saw, with the gyro's heading once the loop is closed.

Requests: :meth:`WalkEngine.command` (a velocity), :meth:`~WalkEngine.stand`,
:meth:`~WalkEngine.walk_to` (a pose), :meth:`~WalkEngine.set_footsteps` (explicit
footsteps) and :meth:`~WalkEngine.stop` (stand after the running step). The last one made is
in force; it reaches the cycle at the next :meth:`~WalkEngine.tick`.
"""

from __future__ import annotations

import math

import numpy as np

from naogait.balance.angular_momentum import AngularMomentumController
from naogait.balance.attitude import AttitudeEstimator, Calibration
from naogait.balance.gyro_damping import GyroDamping
from naogait.balance.heading import HeadingHold
from naogait.balance.step_timing import StepTimingController
from naogait.balance.supervisor import BalanceSupervisor, LoopMode, SupervisorEvent
from naogait.balance.swing_levelling import SwingLevelling
from naogait.engine.config import WalkConfig
from naogait.engine.graph import StageGraph
from naogait.engine.stage import Stage
from naogait.engine.stages.motion import MotionRequest
from naogait.engine.telemetry import WalkTelemetry
from naogait.engine.wiring import INPUTS, EngineParts, build_stages
from naogait.errors import InvalidCommand, InvalidInput
from naogait.model.ik import LegIK
from naogait.model.joints import JOINT_INDEX, JOINT_NAMES
from naogait.model.nao import NaoModel
from naogait.signals import JointCommand, SensorFrame
from naogait.walk.com_mpc import CoMMpc
from naogait.walk.command import CommandLimits, WalkCommand, clip_command
from naogait.walk.compliance import ComplianceCompensator
from naogait.walk.footstep_requests import FootstepPlan, clip_footsteps
from naogait.walk.footsteps import FootstepPlanner
from naogait.walk.ground import GroundPose
from naogait.walk.odometry import MeasuredOdometry
from naogait.walk.path import PathController, PathProgress
from naogait.walk.reach import FootstepLimits
from naogait.walk.schedule import PhaseScheduler

__all__ = ["WalkEngine"]


class WalkEngine:
    """Omnidirectional walk engine for the NAO (thesis chapters 4 and 5).

    A new engine stands in the walking stance until its first :meth:`command`.

    Args:
        model: The NAO model (hip width and soles set the footstep limits).
        config: Tunables and feature switches; ``None`` is :class:`WalkConfig` ().
        calibration: Known IMU offsets (e.g. from an earlier run on the same robot); the
            engine then closes the loop at the first frame without calibrating.

    Raises:
        InvalidInput: a non-positive period, a CoM height the legs cannot reach, or an
            unknown joint in the crouch posture.
        StageGraphError: the stages do not form a valid cycle (a missing provider, a field
            provided twice, a cycle).
    """

    def __init__(self, model: NaoModel, config: WalkConfig | None = None,
                 calibration: Calibration | None = None) -> None:
        self.model = model
        self.config = config if config is not None else WalkConfig()
        self._parts = EngineParts.build(model, self.config, calibration)
        self._graph = StageGraph(self._stages(), inputs=INPUTS)
        self._record = self._graph.new_record()
        self._updates = tuple(stage.update for stage in self._graph.stages)
        self.reset()

    def _stages(self) -> list[Stage]:
        """The stages of the cycle (:func:`~naogait.engine.wiring.build_stages`)."""
        return build_stages(self.config, self._parts)

    @property
    def stages(self) -> tuple[Stage, ...]:
        """The stages in the order they run each cycle (their declarations say what flows)."""
        return self._graph.stages

    # ------------------------------------------------------------------ public API
    def reset(self, odometry: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> None:
        """Stand in the walking stance at ``odometry`` ``(x, y, theta)`` [m, m, rad].

        The IMU calibration is kept (same robot, same sensors).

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
        parts = self._parts
        parts.planner.reset(GroundPose(x, y, yaw))
        parts.mpc_x.reset(np.array([x, 0.0, 0.0]))
        parts.mpc_y.reset(np.array([y, 0.0, 0.0]))
        self._graph.reset(self._record)
        self._tick = 0
        self._request = MotionRequest("stand")
        self._fall_handled = False
        self.telemetry: WalkTelemetry | None = None

    def command(self, vx: float, vy: float, vtheta: float) -> WalkCommand:
        """Walk at ``(vx, vy, vtheta)`` [m/s, m/s, rad/s]; all zeros walks on the spot.

        The command is clipped onto the ellipsoid of :attr:`command_limits` and applies to the
        footsteps planned from the next cycle on (they are committed 0.5 s ahead, thesis
        4.5). It cancels a :meth:`walk_to` under way and the explicit footsteps not yet
        committed.

        Returns:
            The command in force after clipping.

        Raises:
            InvalidCommand: a component is not finite; the previous request stays.
        """
        cmd, _ = clip_command(vx, vy, vtheta, self._parts.command_limits)
        self._request = MotionRequest("velocity", command=cmd)
        return cmd

    @property
    def command_limits(self) -> CommandLimits:
        """The command's clipping ellipsoid.

        ``config.command``, or derived from the legs' reach
        (:func:`naogait.walk.speed_limits.derived_command_limits`).
        """
        return self._parts.command_limits

    def stand(self) -> None:
        """Stop: ramp the strides down and end with the feet side by side.

        It cancels a :meth:`walk_to` under way and the explicit footsteps not yet committed.
        """
        self._request = MotionRequest("stand")

    def walk_to(self, x: float, y: float, theta: float) -> None:
        """Walk to the pose ``(x, y, theta)`` [m, m, rad] and stand there.

        The pose is given in the frame of the robot's pose when the call is made (x forward,
        y left, theta counter-clockwise). The path controller (:mod:`naogait.walk.path`,
        tunables ``config.path``) turns toward a far target and walks at it, strafes near
        it, slows down, aligns the heading and stops standing, on the measured odometry
        while the balance loop is closed and on the plan's otherwise. Its progress is
        :attr:`path_progress`; a new velocity command, :meth:`stand`, :meth:`stop`,
        :meth:`set_footsteps` or another :meth:`walk_to` cancels it.

        Raises:
            InvalidCommand: a component is not a finite number; the previous request stays.
        """
        values = []
        for name, value, unit in (("x", x, "m"), ("y", y, "m"), ("theta", theta, "rad")):
            if isinstance(value, bool) or not isinstance(value, int | float | np.number):
                raise InvalidCommand(f"walk_to {name} must be a finite number [{unit}], got "
                                     f"{value!r}")
            if not math.isfinite(value):
                raise InvalidCommand(f"walk_to {name} must be finite [{unit}], got {value!r}; "
                                     f"the previous request stays in force")
            values.append(float(value))
        self._request = MotionRequest("walk_to", target=GroundPose(*values))

    def set_footsteps(self, steps: object) -> FootstepPlan:
        """Walk these footsteps in order, then close the feet and stand.

        Each footstep is ``(side, x, y, yaw[, duration])`` or a mapping with those keys (or
        a :class:`~naogait.walk.footstep_requests.FootstepRequest`): the swing foot, its
        landing pose in the frame of the previous footstep's sole [m, m, rad] (the support
        foot of that step) and the step's duration [s] (default: the gait's). The sides
        alternate; while a step runs, the first footstep must swing the foot that supports
        it. Each footstep is clipped to the footstep region (yaw, reach, foot collision,
        duration; :func:`~naogait.walk.footstep_requests.clip_footsteps`). The queued steps
        that have not started are dropped: the footsteps follow the running step. A new
        request cancels the footsteps not yet committed.

        Returns:
            The footsteps as they will be walked, with what was clipped
            (:meth:`FootstepPlan.report`).

        Raises:
            InvalidInput: a malformed footstep (non-finite, unknown side, sides that do not
                alternate, a wrong first foot); the previous request stays.
        """
        plan = clip_footsteps(steps, self._parts.limits, self.config.footsteps,
                              self._parts.period)  # fmt: skip
        current = self._parts.scheduler.current
        if current is not None and not current.final:
            first = current.support_side
            if plan.steps[0].requested.side != first:
                raise InvalidInput(f"the first footstep must swing the {first} foot: the "
                                   f"{current.swing_side} foot is landing")
        self._request = MotionRequest("footsteps", plan=plan)
        return plan

    def stop(self) -> None:
        """Finish the running step, then put the feet side by side and stand.

        The queued steps that have not started are dropped (unlike :meth:`stand`, which
        ramps the strides down). It cancels a :meth:`walk_to` under way and the explicit
        footsteps not yet walked.
        """
        self._request = MotionRequest("stop")

    @property
    def path_progress(self) -> PathProgress | None:
        """The last :meth:`walk_to`'s status and distance to go (``None`` before the first).

        ``status`` is ``"walking"``, ``"arrived"``, ``"unreachable"`` or ``"cancelled"``,
        as of the last cycle (:class:`~naogait.walk.path.PathProgress`).
        """
        return self._parts.path.progress

    @property
    def request(self) -> str:
        """The kind of request in force.

        ``"velocity"``, ``"stand"``, ``"walk_to"``, ``"footsteps"`` or ``"stop"``.
        """
        return self._request.kind

    def recalibrate(self) -> None:
        """Calibrate the IMU offsets again at the next still standing (thesis 5.2)."""
        self._graph.stage("attitude").recalibrate(self._record)

    def tick(self, frame: SensorFrame | None = None) -> JointCommand:
        """Run one control cycle and return the joint targets for it.

        Args:
            frame: This cycle's sensor readings, or ``None`` (none came: a dropout once frames
                have arrived); not read with ``config.open_loop``.

        Returns:
            Positions for all 26 NAOqi joints (arms and head in ``WALKING_UPPER_BODY``) and
            the per-joint stiffness, state ``"standing"``, ``"walking"`` or ``"fallen"``
            (after a detected fall: the ramp to the crouch at the crouch stiffness; the
            request is dropped for standing). Never NaN: an unusable IK result holds the previous
            positions (``telemetry.held``).

        Raises:
            InvalidInput: ``frame`` is neither a :class:`SensorFrame` nor ``None``.
        """
        if frame is not None and not isinstance(frame, SensorFrame):
            raise InvalidInput(f"frame must be a SensorFrame or None, got {type(frame)!r}")
        record = self._record
        record.tick = self._tick + 1
        record.frame = frame
        record.request = self._request
        for update in self._updates:
            update(record)
        self._tick = record.tick
        if record.walk_state == "fallen" and not self._fall_handled:
            self._request = MotionRequest("stand")  # the fall ends the walk
            self._fall_handled = True
        self.telemetry = record.telemetry
        return record.joint_command

    # ------------------------------------------------------------------ state
    @property
    def mode(self) -> LoopMode:
        """Balance loop mode of the last cycle (:class:`~naogait.balance.supervisor.LoopMode`)."""
        return self._parts.supervisor.mode

    @property
    def status(self) -> str:
        """:attr:`mode` as a string (``"open_loop"``, ``"closed_loop"``, ``"fallen"``, ...)."""
        return self._parts.supervisor.mode.value

    @property
    def events(self) -> list[SupervisorEvent]:
        """Changes of loop mode since the last reset (calibration, dropouts, fall)."""
        return list(self._parts.supervisor.events)

    @property
    def fallen(self) -> bool:
        """A fall was detected (latched until :meth:`reset`)."""
        return self._parts.supervisor.mode is LoopMode.FALLEN

    @property
    def period(self) -> float:
        """Control period [s]."""
        return self._parts.period

    @property
    def time(self) -> float:
        """Time of the last cycle [s]."""
        return self._tick * self._parts.period

    @property
    def walking(self) -> bool:
        """A step is running or queued."""
        return self._parts.scheduler.walking

    def support_pose(self) -> GroundPose:
        """World pose of the current support sole (the frame of the IK targets)."""
        sched = self._parts.scheduler
        return sched.feet[sched.support_side]

    @property
    def planned_positions(self) -> np.ndarray:
        """The IK's angles of the last cycle, (26,) [rad], read-only.

        The plan the joint command is built on (compliance, gyro damping and crouch on top).
        """
        return self._record.planned_positions

    # ------------------------------------------------------------------ the CoM
    @property
    def com_state(self) -> np.ndarray:
        """MPC CoM states in the world frame, (3, 2) [m, m/s, m/s^2].

        Rows are position, velocity and acceleration, columns the x and y axes. Writable:
        ``engine.com_state = s`` sets the state the next cycle starts from.
        """
        return np.column_stack([self._parts.mpc_x.state, self._parts.mpc_y.state])

    @com_state.setter
    def com_state(self, value: np.ndarray) -> None:
        arr = np.asarray(value, dtype=float)
        if arr.shape != (3, 2) or not np.all(np.isfinite(arr)):
            raise InvalidInput(f"com_state must be a finite (3, 2) array, got shape {arr.shape}")
        self._parts.mpc_x.set_state(arr[:, 0])
        self._parts.mpc_y.set_state(arr[:, 1])

    def shift_com_in_support(self, dx: float, dy: float) -> None:
        """Move the MPC's CoM position by ``(dx, dy)`` given in the support-sole frame [m].

        The angular-momentum controller's kind of correction (thesis 5.8-5.10, errata: the
        CoM state of the MPC is shifted by ``P theta T`` in each plane of the support sole),
        applied to the state the next cycle starts from.

        Raises:
            InvalidInput: a component is not finite.
        """
        if not (math.isfinite(dx) and math.isfinite(dy)):
            raise InvalidInput(f"shift must be finite [m], got ({dx!r}, {dy!r})")
        mpc_x, mpc_y = self._parts.mpc_x, self._parts.mpc_y
        x, y = mpc_x.state, mpc_y.state
        # the CoM's frame with the support sole's heading; the shift is a point in it
        com_x, com_y = GroundPose(float(x[0]), float(y[0]), self.support_pose().yaw).point(dx, dy)
        mpc_x.set_state(np.array([com_x, x[1], x[2]]))
        mpc_y.set_state(np.array([com_y, y[1], y[2]]))

    def delay_exchange(self) -> bool:
        """Delay the current step's support exchange by one cycle (thesis 5.4).

        Returns:
            True if a step was running, False when standing.
        """
        return self._parts.scheduler.delay_exchange()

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
        q = np.where(np.isfinite(q), q, self._parts.stance_q)
        q[JOINT_INDEX["RHipYawPitch"]] = q[JOINT_INDEX["LHipYawPitch"]]
        if not self.config.compliance:
            return q
        return self._parts.compliance.compensate(q, "left", True)

    # ------------------------------------------------------------------ read-only views
    @property
    def horizon(self) -> int:
        """MPC preview [cycles]."""
        return self._parts.horizon

    @property
    def limits(self) -> FootstepLimits:
        """Footstep region of the model."""
        return self._parts.limits

    @property
    def stance(self) -> dict[str, float]:
        """The walking stance, NAOqi joint name -> angle [rad]."""
        return self._parts.stance

    @property
    def stiffness(self) -> np.ndarray:
        """Walking stiffness per joint, (26,), read-only."""
        return self._parts.stiffness

    @property
    def planner(self) -> FootstepPlanner:
        """The footstep planner (read it; the ``schedule`` stage drives it)."""
        return self._parts.planner

    @property
    def scheduler(self) -> PhaseScheduler:
        """The phase scheduler (read it; the ``schedule`` stages drive it)."""
        return self._parts.scheduler

    @property
    def mpc_x(self) -> CoMMpc:
        """The CoM MPC of the world x axis."""
        return self._parts.mpc_x

    @property
    def mpc_y(self) -> CoMMpc:
        """The CoM MPC of the world y axis."""
        return self._parts.mpc_y

    @property
    def ik(self) -> LegIK:
        """The leg IK."""
        return self._parts.ik

    @property
    def attitude(self) -> AttitudeEstimator:
        """The attitude estimator (its ``calibration`` can be kept for a later engine)."""
        return self._parts.attitude

    @property
    def supervisor(self) -> BalanceSupervisor:
        """The loop-mode supervisor."""
        return self._parts.supervisor

    @property
    def angular_momentum(self) -> AngularMomentumController:
        """The angular-momentum controller (idle with ``config.angular_momentum`` off)."""
        return self._parts.angular_momentum

    @property
    def step_timing(self) -> StepTimingController:
        """The step-timing controller (idle with ``config.step_timing`` off)."""
        return self._parts.step_timing

    @property
    def heading(self) -> HeadingHold:
        """The heading hold (idle with ``config.heading`` off)."""
        return self._parts.heading

    @property
    def compliance(self) -> ComplianceCompensator:
        """The compliance feed-forward (idle with ``config.compliance`` off)."""
        return self._parts.compliance

    @property
    def gyro_damping(self) -> GyroDamping:
        """The gyro damping (idle with ``config.gyro_damping`` off)."""
        return self._parts.gyro_damping

    @property
    def swing_levelling(self) -> SwingLevelling:
        """The swing-foot levelling (idle with ``config.swing_levelling`` off)."""
        return self._parts.swing_levelling

    @property
    def measured_odometry(self) -> MeasuredOdometry:
        """The encoder odometry."""
        return self._parts.measured_odometry

    @property
    def path(self) -> PathController:
        """The path controller of :meth:`walk_to` (read it; the ``motion`` stage drives it)."""
        return self._parts.path
