"""Walking to a pose: the path controller behind ``WalkEngine.walk_to`` (beyond the thesis).

The controller turns a target pose into walk commands, once per cycle. The target is a pose
of the torso's ground projection (x forward, the heading of the torso's x axis), the robot's
pose as one sees it; the odometry's frame is the feet's midpoint, which the torso stands
``O`` from in the walking stance (about 17 mm behind it), so a target ``T`` given in the
torso's frame at the request is the odometry's ``P_0 (+) O (+) T (+) O^-1``. The odometry is
the measured one (:mod:`naogait.walk.odometry`) while the balance loop is closed and the
plan's otherwise; the target is kept in the frame of the odometry in use and carried over
when that changes.

**Prediction.** A command reaches only the steps planned from now on; the steps committed
0.5 s ahead (thesis 4.5) will be walked whatever it says. So the controller steers from
where the committed steps end, ``P_end``, and stops from where the walk would stand if it
stopped now, ``P_stop`` (:class:`~naogait.walk.schedule.CommittedPlan`). With the measured
odometry ``M`` (the pose at the last support exchange) they are

    P = M (+) (k_x D_x, k_y D_y, D_yaw - (u - u_A)),     D = A^-1 (+) P_plan,      (1)

the plan's motion since the last exchange ``A``, its translation scaled per axis by the
fraction of it the encoders saw on the last steps (:class:`StepEfficiency`; on a robot
whose steps land short the plan over-promises by as much), its yaw less what the heading
hold added to the plan meanwhile (``u``, ``PlanState.turn_added``): the hold turns the plan
so that the gyro's heading follows the commanded one, which is what the measured heading
does. With the plan's odometry, ``P = P_plan``.

**Velocity** (:func:`approach_velocity`), from the error ``e = P_end^-1 (+) T`` [m, m,
rad], ``d = |e_xy|``, bearing ``b = atan2(e_y, e_x)``:

    w = clip((d - d_strafe) / (d_face - d_strafe), 0, 1)
    heading goal  g = e_yaw + w wrap(b - e_yaw)      (face the target when far, w = 1;
                                                      hold the final heading when near)
    v_xy = clip(d / t_p, v_min, v_max) ((1 - w) + w max(0, 1 - |b| / b_face)) e_xy / d
    v_yaw = sign(g) clip(|g| / t_yaw, w_min, w_max)

so that it turns toward a far target and walks at it once facing it within ``b_face``,
strafes when near, slows down as
``d / t_p`` and aligns at the end; the command is clipped onto the ellipsoid of the
controller's maxima, themselves within the engine's (:mod:`naogait.walk.command`). The
planner clips each step to the footstep region (:mod:`naogait.walk.reach`).

**Stopping.** When ``P_stop`` is within half the tolerances of the target (``aim_factor``)
the controller stands. Standing, it checks the odometry's pose: within the tolerances it
has arrived; otherwise it walks again (a correction). It gives up after ``max_corrections``
corrections, or when the time to go has not shrunk by ``stall_progress``, or by
``stall_fraction`` of its best value so far where that is less (near the target, where the
time to go is under a second), in ``stall_time`` of walking; it then stands, and is
*unreachable* unless the pose it stands at is within the tolerances after all. The time to
go is
``d / v_max + (w (|b| + |wrap(e_yaw - b)|) + (1 - w) |e_yaw|) / w_max``, the turn to face
a far target and from there to the final heading, so that turning toward it counts.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from enum import StrEnum

from naogait.errors import InvalidInput
from naogait.walk.command import CommandLimits, WalkCommand, clip_command
from naogait.walk.ground import ORIGIN, GroundPose, wrap_angle
from naogait.walk.schedule import CommittedPlan

__all__ = ["OdometryView", "PathConfig", "PathController", "PathProgress", "PathStatus",
           "StepEfficiency", "approach_velocity"]


class PathStatus(StrEnum):
    """Where a walk to a pose stands."""

    WALKING = "walking"
    ARRIVED = "arrived"
    UNREACHABLE = "unreachable"
    CANCELLED = "cancelled"


@dataclass(frozen=True)
class PathConfig:
    """Tunables of the path controller (chosen on simulated robots of seeds 0-9).

    Attributes:
        forward_speed: Largest forward speed [m/s]; a quarter of the engine's 0.20 m/s:
            on the identified robot (``thesis`` preset, seeds 0-9) walks at 0.06-0.15 m/s
            fell in 1-5 of 10 robots within 10 s, at 0.03-0.04 m/s in none.
        backward_speed: Largest backward speed [m/s].
        sideways_speed: Largest sideways speed [m/s].
        turn_rate: Largest turning rate [rad/s]; long turns at 0.3 rad/s (with the heading
            hold's correction on top) made the identified robot fall, at 0.2 less often.
        min_speed: Smallest translation speed while the target is out of tolerance [m/s]:
            a 3.75 mm stride (7.5 mm on the leading steps sideways), finer than the
            tolerance, so that the last steps can stop within it.
        min_turn_rate: Smallest turning rate while the heading is out of tolerance [rad/s]:
            15 mrad on a leading step, finer than the tolerance.
        position_time: Time constant of the approach [s]: the speed is the remaining
            distance over it (three steps).
        heading_time: Time constant of the heading [s].
        face_distance: Beyond this distance the robot faces the target [m].
        face_angle: Far from the target, the robot walks at it only once it faces it within
            this angle [rad], at full speed when it faces it exactly (0.5 rad, about 30
            degrees: turning and walking at once is what the identified robot fell at).
        strafe_distance: Within this distance it keeps the final heading and strafes [m].
        position_tolerance: Arrival tolerance of the position [m].
        heading_tolerance: Arrival tolerance of the heading [rad] (about 1.1 degrees).
        aim_factor: The controller stops when the predicted standing pose is within the
            tolerances times this factor [-], so that the robot stands well inside them.
        resume_factor: A stop is taken back while walking when the predicted error leaves
            the tolerances by this factor [-] (hysteresis).
        settle_time: Standing time before the arrival is checked [s] (the last support
            exchange and the sensors' 40 ms lag are over).
        max_corrections: Walks after a stop that missed, before giving up [-].
        stall_time: Walking time without progress before giving up [s]; longer than a turn
            of pi at the smallest speeds.
        stall_progress: Progress of the time to go that counts [s].
        stall_fraction: Near the target, a shrink of the time to go by this fraction of its
            best value so far counts as progress too [-]; 0.5. With ``stall_progress`` alone,
            a time to go under 1 s could not progress, and the last corrections gave up
            after ``stall_time`` whether or not they closed in (training seeds 0-9, walking
            to random targets: 6 of 10 arrived with 0.5 against 3 without it, 5 with 0.25 and
            0.75, no fall; with the swing before its lateral lead 8 against 7, one fall
            either way).
    """

    forward_speed: float = 0.05
    backward_speed: float = 0.05
    sideways_speed: float = 0.05
    turn_rate: float = 0.2
    min_speed: float = 0.015
    min_turn_rate: float = 0.03
    position_time: float = 0.75
    heading_time: float = 0.75
    face_distance: float = 0.5
    face_angle: float = 0.5
    strafe_distance: float = 0.2
    position_tolerance: float = 0.01
    heading_tolerance: float = 0.02
    aim_factor: float = 0.5
    resume_factor: float = 2.0
    settle_time: float = 0.3
    max_corrections: int = 6
    stall_time: float = 15.0
    stall_progress: float = 1.0
    stall_fraction: float = 0.5

    def __post_init__(self) -> None:
        for name in ("forward_speed", "backward_speed", "sideways_speed", "turn_rate",
                     "face_angle", "position_time", "heading_time", "position_tolerance",
                     "heading_tolerance", "stall_time", "stall_progress"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value > 0.0):
                raise InvalidInput(f"PathConfig.{name} must be a positive number, got {value!r}")
        if not (isinstance(self.stall_fraction, int | float)
                and 0.0 < self.stall_fraction <= 1.0):
            raise InvalidInput(f"PathConfig.stall_fraction must be in (0, 1], got "
                               f"{self.stall_fraction!r}")
        if not 0.0 <= self.strafe_distance < self.face_distance:
            raise InvalidInput(f"PathConfig needs 0 <= strafe_distance < face_distance, got "
                               f"{self.strafe_distance} and {self.face_distance}")

    def limits(self, engine: CommandLimits) -> CommandLimits:
        """The controller's maxima within the engine's ellipsoid (each the smaller)."""
        return CommandLimits(forward=min(self.forward_speed, engine.forward),
                             backward=min(self.backward_speed, engine.backward),
                             sideways=min(self.sideways_speed, engine.sideways),
                             turn=min(self.turn_rate, engine.turn))  # fmt: skip


def approach_velocity(error: GroundPose, config: PathConfig,
                      limits: CommandLimits) -> WalkCommand:
    """The walk command toward a target at ``error`` in the robot's frame (module docstring).

    Args:
        error: The target in the frame of the pose the command starts from [m, m, rad].
        config: The controller's tunables.
        limits: The ellipsoid the command is clipped onto.

    Returns:
        The clipped command; a component is 0 once its error is within the tolerance
        times ``aim_factor``.
    """
    c = config
    d = math.hypot(error.x, error.y)
    yaw = wrap_angle(error.yaw)
    bearing = math.atan2(error.y, error.x) if d > 0.0 else 0.0
    w = min(1.0, max(0.0, (d - c.strafe_distance) / (c.face_distance - c.strafe_distance)))
    goal = wrap_angle(yaw + w * wrap_angle(bearing - yaw))
    vx = vy = vtheta = 0.0
    if d > c.aim_factor * c.position_tolerance:
        speed = min(max(d / c.position_time, c.min_speed), max(limits.forward, limits.sideways))
        speed *= (1.0 - w) + w * max(0.0, 1.0 - abs(bearing) / c.face_angle)
        vx, vy = speed * error.x / d, speed * error.y / d
    if abs(goal) > c.aim_factor * c.heading_tolerance:
        rate = min(max(abs(goal) / c.heading_time, c.min_turn_rate), limits.turn)
        vtheta = math.copysign(rate, goal)
    # the translation onto its own ellipse first, so that turning does not stop it alone
    x_max = limits.forward if vx >= 0.0 else limits.backward
    e = (vx / x_max) ** 2 + (vy / limits.sideways) ** 2
    if e > 1.0:
        vx, vy = vx / math.sqrt(e), vy / math.sqrt(e)
    command, _ = clip_command(vx, vy, vtheta, limits)
    return command


class StepEfficiency:
    """The fraction of the plan's translation the measured odometry sees, per axis (eq. 1).

    At each support exchange, the plan's step ``p`` and the measured one ``m`` (each in its
    own frame of the last exchange) update ``k_i = sum(m_i p_i) / sum(p_i^2)`` for the x
    and y axes, old steps forgotten by ``forget`` per step; ``k_i`` stays within
    ``[low, high]``. A prior of ratio 1 weighs as one step of ``prior`` [m].

    Args:
        forget: Weight kept of the past at each step [-].
        prior: Length of the prior's step [m].
        low: Smallest ratio [-].
        high: Largest ratio [-].
    """

    def __init__(self, forget: float = 0.8, prior: float = 0.01, low: float = 0.15,
                 high: float = 1.5) -> None:
        self.forget = forget
        self.prior = prior
        self.low = low
        self.high = high
        self.reset()

    def reset(self) -> None:
        """Back to the prior (ratio 1)."""
        self._num = [self.prior**2, self.prior**2]
        self._den = [self.prior**2, self.prior**2]

    def update(self, planned: GroundPose, measured: GroundPose) -> None:
        """Add one step: the plan's and the measured motion [m, m, rad]."""
        for i in (0, 1):
            self._num[i] = self.forget * self._num[i] + measured[i] * planned[i]
            self._den[i] = self.forget * self._den[i] + planned[i] ** 2

    @property
    def ratios(self) -> tuple[float, float]:
        """``(k_x, k_y)`` [-]."""
        kx, ky = (min(self.high, max(self.low, n / d))
                  for n, d in zip(self._num, self._den, strict=True))  # fmt: skip
        return kx, ky


@dataclass(frozen=True)
class OdometryView:
    """What the path controller reads each cycle (the engine's last cycle).

    Attributes:
        plan: The plan's robot pose.
        plan_turn: Yaw the heading hold has added to ``plan`` [rad].
        committed: The committed steps (:meth:`~naogait.walk.schedule.PhaseScheduler.committed`).
        measured: The measured robot pose (at the last support exchange); ``None`` without
            sensor frames.
        closed_loop: The balance loop is closed: the measured odometry is the one to use.
        walking: A step runs or is queued.
    """

    plan: GroundPose
    plan_turn: float
    committed: CommittedPlan
    measured: GroundPose | None
    closed_loop: bool
    walking: bool

    @property
    def uses_measured(self) -> bool:
        """The controller steers on the measured odometry."""
        return self.closed_loop and self.measured is not None


@dataclass(frozen=True)
class PathProgress:
    """Where a walk to a pose stands.

    Attributes:
        status: ``walking``, ``arrived``, ``unreachable`` or ``cancelled``.
        target: The target ``(x, y, theta)`` [m, m, rad] in the frame of the robot's pose
            when it was asked for.
        remaining_distance: Distance still to go, by the odometry in use [m] (the torso's).
        remaining_heading: Heading still to turn, by the odometry in use [rad].
        corrections: Walks after a stop that missed the tolerances.
        odometry: The odometry in use: ``"measured"`` or ``"plan"``.
        elapsed: Time since the request [s].
        reason: Why it is unreachable or cancelled (empty otherwise).
    """

    status: PathStatus
    target: tuple[float, float, float]
    remaining_distance: float
    remaining_heading: float
    corrections: int = 0
    odometry: str = "plan"
    elapsed: float = 0.0
    reason: str = ""

    def as_dict(self) -> dict[str, object]:
        """JSON-ready."""
        return {"status": self.status.value, "target": list(self.target),
                "remaining_distance": self.remaining_distance,
                "remaining_heading": self.remaining_heading, "corrections": self.corrections,
                "odometry": self.odometry, "elapsed": self.elapsed, "reason": self.reason}


class PathController:
    """Walks to one target at a time (module docstring); a small state machine.

    Args:
        config: The controller's tunables.
        limits: The engine's command ellipsoid.
        period: Control period [s].
        torso_offset: The torso's ground pose in the odometry's frame when standing, ``O``
            [m, m, rad] (module docstring).
    """

    def __init__(self, config: PathConfig, limits: CommandLimits, period: float,
                 torso_offset: GroundPose = ORIGIN) -> None:
        self.config = config
        self.limits = config.limits(limits)
        self.period = float(period)
        self.torso_offset = torso_offset
        self.efficiency = StepEfficiency()
        self.reset()

    def reset(self) -> None:
        """No target; the efficiency estimate back to its prior."""
        self.efficiency.reset()
        self.progress: PathProgress | None = None
        self._last: tuple[GroundPose, GroundPose] | None = None
        self._active = False

    @property
    def active(self) -> bool:
        """A target is being walked to."""
        return self._active

    # ------------------------------------------------------------------ estimates
    def observe(self, view: OdometryView) -> None:
        """Feed the efficiency estimate one cycle (call it every cycle, walking or not)."""
        self.observe_poses(view.committed.anchor, view.measured, view.closed_loop)

    def observe_poses(self, anchor: GroundPose, measured: GroundPose | None,
                      closed_loop: bool) -> None:
        """:meth:`observe` from the view's fields, for a caller with no view this cycle.

        Args:
            anchor: The committed plan's anchor.
            measured: The measured robot pose, ``None`` without sensor frames.
            closed_loop: The balance loop is closed.
        """
        if measured is None:
            self._last = None
            return
        if self._last is not None and (anchor, measured) != self._last:
            old_anchor, old_measured = self._last
            if closed_loop:
                self.efficiency.update(old_anchor.relative(anchor),
                                       old_measured.relative(measured))
        self._last = (anchor, measured)

    def _predict(self, view: OdometryView, plan_pose: GroundPose, turn: float) -> GroundPose:
        """Eq. (1): a pose of the plan (``turn``: its ``turn_added``) in the odometry in use."""
        if not view.uses_measured:
            return plan_pose
        committed = view.committed
        motion = committed.anchor.relative(plan_pose)
        kx, ky = self.efficiency.ratios
        return view.measured @ GroundPose(kx * motion.x, ky * motion.y,
                                          motion.yaw - (turn - committed.anchor_turn))

    def _now(self, view: OdometryView) -> GroundPose:
        """The target in the frame of the robot's pose now, by the odometry in use."""
        return self._predict(view, view.plan, view.plan_turn).relative(self._target)

    # ------------------------------------------------------------------ the walk
    def start(self, target: GroundPose, view: OdometryView, time: float) -> None:
        """Walk to ``target``, a torso pose given in the frame of the torso's pose now.

        Raises:
            InvalidInput: a component of ``target`` is not finite.
        """
        if not all(math.isfinite(v) for v in target):
            raise InvalidInput(f"target must be finite (x [m], y [m], theta [rad]), "
                               f"got {tuple(target)!r}")
        self._active = True
        self._measured = view.uses_measured
        offset = self.torso_offset
        self._target = (self._predict(view, view.plan, view.plan_turn) @ offset @ target
                        @ offset.inverse())
        self._request = (float(target.x), float(target.y), float(target.yaw))
        self._start_time = time
        self._stopped = False
        self._standing_since: float | None = None
        self._corrections = 0
        self._best = math.inf
        self._stall = 0.0
        self._giving_up: str | None = None
        self._report(view, time, PathStatus.WALKING)

    def cancel(self, reason: str, view: OdometryView, time: float) -> None:
        """Give the target up (a new request, a fall); the status becomes ``cancelled``."""
        if self._active:
            self._active = False
            self._report(view, time, PathStatus.CANCELLED, reason)

    def step(self, view: OdometryView, time: float) -> WalkCommand | None:
        """The command of this cycle: a velocity, or ``None`` (stand).

        Args:
            view: The odometry of the last cycle.
            time: Time of this cycle [s].
        """
        if not self._active:
            return None
        c = self.config
        if view.uses_measured != self._measured:  # carry the target over
            remaining = self._now(replace(view, closed_loop=self._measured))
            self._measured = view.uses_measured
            self._target = self._predict(view, view.plan, view.plan_turn) @ remaining
        now = self._now(view)
        self._watch_progress(now, view.walking)
        if self._stall > c.stall_time and self._giving_up is None:
            self._giving_up = f"no progress in {c.stall_time:.0f} s of walking"
            self._stopped = True  # stand, then judge the pose
        if not view.walking and self._stopped:
            if self._standing_since is None:
                self._standing_since = time
            if time - self._standing_since + 1e-9 < c.settle_time:
                self._report(view, time, PathStatus.WALKING)
                return None
            if self._within(now, 1.0):
                self._active = False
                self._report(view, time, PathStatus.ARRIVED)
                return None
            if self._giving_up is None and self._corrections >= c.max_corrections:
                self._giving_up = (f"still {math.hypot(now.x, now.y):.3f} m and "
                                   f"{abs(now.yaw):.3f} rad off after {c.max_corrections} "
                                   f"corrections")
            if self._giving_up is not None:
                self._active = False
                self._report(view, time, PathStatus.UNREACHABLE, self._giving_up)
                return None
            self._corrections += 1
            self._stopped = False
        self._standing_since = None
        committed = view.committed
        stop = self._predict(view, committed.stop, committed.stop_turn).relative(self._target)
        if self._giving_up is None:
            if self._stopped and not self._within(stop, c.resume_factor):
                self._stopped = False
            elif not self._stopped and self._within(stop, c.aim_factor):
                self._stopped = True
        if self._stopped:
            self._report(view, time, PathStatus.WALKING)
            return None
        end = self._predict(view, committed.end, committed.end_turn).relative(self._target)
        self._report(view, time, PathStatus.WALKING)
        return approach_velocity(end, c, self.limits)

    # ------------------------------------------------------------------ helpers
    def _within(self, error: GroundPose, factor: float) -> bool:
        c = self.config
        return (math.hypot(error.x, error.y) <= factor * c.position_tolerance
                and abs(wrap_angle(error.yaw)) <= factor * c.heading_tolerance)  # fmt: skip

    def _time_to_go(self, error: GroundPose) -> float:
        """The time to go [s] (module docstring): translation, then the turns."""
        c, lim = self.config, self.limits
        d = math.hypot(error.x, error.y)
        yaw = wrap_angle(error.yaw)
        bearing = math.atan2(error.y, error.x) if d > 0.0 else 0.0
        w = min(1.0, max(0.0, (d - c.strafe_distance) / (c.face_distance - c.strafe_distance)))
        turn = w * (abs(bearing) + abs(wrap_angle(yaw - bearing))) + (1.0 - w) * abs(yaw)
        return d / lim.forward + turn / lim.turn

    def _watch_progress(self, now: GroundPose, walking: bool) -> None:
        c = self.config
        measure = self._time_to_go(now)
        best = self._best
        if measure < best - min(c.stall_progress, c.stall_fraction * best):
            self._best = measure
            self._stall = 0.0
        elif walking:
            self._stall += self.period

    def _report(self, view: OdometryView, time: float, status: PathStatus,
                reason: str = "") -> None:
        offset = self.torso_offset
        now = offset.inverse() @ self._now(view) @ offset
        self.progress = PathProgress(
            status=status, target=self._request, remaining_distance=math.hypot(now.x, now.y),
            remaining_heading=wrap_angle(now.yaw), corrections=self._corrections,
            odometry="measured" if self._measured else "plan",
            elapsed=time - self._start_time, reason=reason)  # fmt: skip
