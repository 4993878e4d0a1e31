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

    P = M (+) K (A^-1 (+) P_plan),       K = diag(k_x, k_y, k_yaw),                 (1)

the plan's motion since the last exchange ``A`` scaled per axis by the fraction of it the
encoders saw on the last steps (:class:`StepEfficiency`): on a robot whose steps land
short, the plan over-promises by as much. With the plan's odometry, ``K`` = 1 and ``M`` =
``A``.

**Velocity** (:func:`approach_velocity`), from the error ``e = P_end^-1 (+) T`` [m, m,
rad], ``d = |e_xy|``, bearing ``b = atan2(e_y, e_x)``:

    w = clip((d - d_strafe) / (d_face - d_strafe), 0, 1)
    heading goal  g = e_yaw + w wrap(b - e_yaw)      (face the target when far, w = 1;
                                                      hold the final heading when near)
    v_xy = clip(d / t_p, v_min, v_max) ((1 - w) + w max(0, cos b)) e_xy / d
    v_yaw = sign(g) clip(|g| / t_yaw, w_min, w_max)

so that it turns toward a far target and walks at it, strafes when near, slows down as
``d / t_p`` and aligns at the end; the command is clipped onto the ellipsoid of the
controller's maxima, themselves within the engine's (:mod:`naogait.walk.command`). The
planner clips each step to the footstep region (:mod:`naogait.walk.reach`).

**Stopping.** When ``P_stop`` is within half the tolerances of the target (``aim_factor``)
the controller stands.
Standing, it checks the odometry's pose: within the tolerances it has arrived; otherwise it
walks again (a correction). It gives up (*unreachable*) after ``max_corrections``
corrections, or when the remaining error has not shrunk for ``stall_time`` of walking.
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
        forward_speed: Largest forward speed [m/s]; below the engine's 0.20 m/s, since
            fast forward walking is what the identified robot falls at (6.2 results).
        backward_speed: Largest backward speed [m/s].
        sideways_speed: Largest sideways speed [m/s].
        turn_rate: Largest turning rate [rad/s].
        min_speed: Smallest translation speed while the target is out of tolerance [m/s]:
            a 3.75 mm stride (7.5 mm on the leading steps sideways), finer than the
            tolerance, so that the last steps can stop within it.
        min_turn_rate: Smallest turning rate while the heading is out of tolerance [rad/s]:
            15 mrad on a leading step, finer than the tolerance.
        position_time: Time constant of the approach [s]: the speed is the remaining
            distance over it (three steps).
        heading_time: Time constant of the heading [s].
        face_distance: Beyond this distance the robot faces the target [m].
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
        stall_time: Walking time without progress before giving up [s].
        stall_progress: Progress that counts [m] (heading weighted by ``heading_weight``).
        heading_weight: Metres per radian of heading in the progress measure [m/rad].
    """

    forward_speed: float = 0.12
    backward_speed: float = 0.06
    sideways_speed: float = 0.06
    turn_rate: float = 0.4
    min_speed: float = 0.015
    min_turn_rate: float = 0.03
    position_time: float = 0.75
    heading_time: float = 0.75
    face_distance: float = 0.5
    strafe_distance: float = 0.2
    position_tolerance: float = 0.01
    heading_tolerance: float = 0.02
    aim_factor: float = 0.5
    resume_factor: float = 2.0
    settle_time: float = 0.3
    max_corrections: int = 6
    stall_time: float = 10.0
    stall_progress: float = 0.01
    heading_weight: float = 0.1

    def __post_init__(self) -> None:
        for name in ("forward_speed", "backward_speed", "sideways_speed", "turn_rate",
                     "position_time", "heading_time", "position_tolerance",
                     "heading_tolerance", "stall_time", "stall_progress"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value > 0.0):
                raise InvalidInput(f"PathConfig.{name} must be a positive number, got {value!r}")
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
        speed *= (1.0 - w) + w * max(0.0, math.cos(bearing))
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
    """The fraction of the plan's motion the measured odometry sees, per axis (eq. 1).

    At each support exchange, the plan's step ``p`` and the measured one ``m`` (each in its
    own frame of the last exchange) update ``k_i = sum(m_i p_i) / sum(p_i^2)`` with old
    steps forgotten by ``forget`` per step; ``k_i`` stays within ``[low, high]``. A prior of
    ratio 1 weighs as one step of ``prior`` [m or rad].

    Args:
        forget: Weight kept of the past at each step [-].
        prior: Size of the prior's step [m, m, rad].
        low: Smallest ratio [-].
        high: Largest ratio [-].
    """

    def __init__(self, forget: float = 0.8, prior: tuple[float, float, float] = (0.01, 0.01,
                 0.02), low: float = 0.3, high: float = 1.5) -> None:  # fmt: skip
        self.forget = forget
        self.prior = prior
        self.low = low
        self.high = high
        self.reset()

    def reset(self) -> None:
        """Back to the prior (ratio 1)."""
        self._num = [p * p for p in self.prior]
        self._den = [p * p for p in self.prior]

    def update(self, planned: GroundPose, measured: GroundPose) -> None:
        """Add one step: the plan's and the measured motion [m, m, rad]."""
        for i, (p, m) in enumerate(zip(planned, measured, strict=True)):
            self._num[i] = self.forget * self._num[i] + m * p
            self._den[i] = self.forget * self._den[i] + p * p

    @property
    def ratios(self) -> tuple[float, float, float]:
        """``(k_x, k_y, k_yaw)`` [-]."""
        k = [min(self.high, max(self.low, n / d)) for n, d in zip(self._num, self._den,
                                                                   strict=True)]
        return (k[0], k[1], k[2])

    def scale(self, motion: GroundPose) -> GroundPose:
        """``K motion``: the plan's motion as the measured odometry will see it."""
        kx, ky, kyaw = self.ratios
        return GroundPose(kx * motion.x, ky * motion.y, kyaw * motion.yaw)


@dataclass(frozen=True)
class OdometryView:
    """What the path controller reads each cycle (the engine's last cycle).

    Attributes:
        plan: The plan's robot pose.
        committed: The committed steps (:meth:`~naogait.walk.schedule.PhaseScheduler.committed`).
        measured: The measured robot pose (at the last support exchange); ``None`` without
            sensor frames.
        closed_loop: The balance loop is closed: the measured odometry is the one to use.
        walking: A step runs or is queued.
    """

    plan: GroundPose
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
        if view.measured is None:
            self._last = None
            return
        anchor, measured = view.committed.anchor, view.measured
        if self._last is not None and (anchor, measured) != self._last:
            old_anchor, old_measured = self._last
            if view.closed_loop:
                self.efficiency.update(old_anchor.relative(anchor),
                                       old_measured.relative(measured))
        self._last = (anchor, measured)

    def _predict(self, view: OdometryView, plan_pose: GroundPose) -> GroundPose:
        """Eq. (1): ``plan_pose`` (a pose of the plan) in the odometry in use."""
        if not view.uses_measured:
            return plan_pose
        anchor = view.committed.anchor
        return view.measured @ self.efficiency.scale(anchor.relative(plan_pose))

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
        self._target = self._predict(view, view.plan) @ offset @ target @ offset.inverse()
        self._request = (float(target.x), float(target.y), float(target.yaw))
        self._start_time = time
        self._stopped = False
        self._standing_since: float | None = None
        self._corrections = 0
        self._best = math.inf
        self._stall = 0.0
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
            old = replace(view, closed_loop=self._measured)
            remaining = self._predict(old, view.plan).relative(self._target)
            self._measured = view.uses_measured
            self._target = self._predict(view, view.plan) @ remaining
        now = self._predict(view, view.plan).relative(self._target)
        self._watch_progress(now, view.walking)
        if self._stall > c.stall_time:
            return self._give_up(view, time, f"no progress in {c.stall_time:.0f} s of walking")
        if not view.walking and self._stopped:
            if self._standing_since is None:
                self._standing_since = time
            if time - self._standing_since + 1e-9 < c.settle_time:
                return self._report(view, time, PathStatus.WALKING)
            if self._within(now, 1.0):
                self._active = False
                return self._report(view, time, PathStatus.ARRIVED)
            self._corrections += 1
            if self._corrections > c.max_corrections:
                return self._give_up(view, time, f"still {math.hypot(now.x, now.y):.3f} m and "
                                     f"{abs(now.yaw):.3f} rad off after {c.max_corrections} "
                                     f"corrections")
            self._stopped = False
        self._standing_since = None
        stop = self._predict(view, view.committed.stop).relative(self._target)
        if self._stopped and not self._within(stop, c.resume_factor):
            self._stopped = False
        elif not self._stopped and self._within(stop, c.aim_factor):
            self._stopped = True
        if self._stopped:
            self._report(view, time, PathStatus.WALKING)
            return None
        end = self._predict(view, view.committed.end).relative(self._target)
        self._report(view, time, PathStatus.WALKING)
        return approach_velocity(end, c, self.limits)

    # ------------------------------------------------------------------ helpers
    def _within(self, error: GroundPose, factor: float) -> bool:
        c = self.config
        return (math.hypot(error.x, error.y) <= factor * c.position_tolerance
                and abs(wrap_angle(error.yaw)) <= factor * c.heading_tolerance)  # fmt: skip

    def _watch_progress(self, now: GroundPose, walking: bool) -> None:
        c = self.config
        measure = math.hypot(now.x, now.y) + c.heading_weight * abs(wrap_angle(now.yaw))
        if measure < self._best - c.stall_progress:
            self._best = measure
            self._stall = 0.0
        elif walking:
            self._stall += self.period

    def _give_up(self, view: OdometryView, time: float, reason: str) -> None:
        self._active = False
        self._report(view, time, PathStatus.UNREACHABLE, reason)

    def _report(self, view: OdometryView, time: float, status: PathStatus,
                reason: str = "") -> None:
        offset = self.torso_offset
        now = offset.inverse() @ self._predict(view, view.plan).relative(self._target) @ offset
        self.progress = PathProgress(
            status=status, target=self._request, remaining_distance=math.hypot(now.x, now.y),
            remaining_heading=wrap_angle(now.yaw), corrections=self._corrections,
            odometry="measured" if self._measured else "plan",
            elapsed=time - self._start_time, reason=reason)  # fmt: skip
