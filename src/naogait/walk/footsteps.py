"""Footstep planner: alternating footsteps from a velocity command (thesis 4.3).

Each step lasts ``T_s`` (250 ms by default) and has a *stride* ``d = v T_s`` [m, m, rad], the
command times the step duration. Consecutive strides differ by at most a per-component limit
(thesis 4.3: "we limit the maximum variation in each component"):

    d_k = d_{k-1} + clip(v T_s - d_{k-1}, -delta_max, +delta_max).

The planner keeps the robot's planned ground pose ``O`` (odometry). The support foot of a step
is always at ``O (+) (0, -s w, 0)`` (s = +1 when the left foot swings, w = hip half-width). A step
moves ``O`` by

    (d_x,  2 d_y if s d_y > 0 else 0,  2 d_yaw if s d_yaw > 0 else 0)

so sideways motion and turning are led by the foot on that side and the other foot closes
(both average ``d`` per step), and it puts the swing foot at ``O_next (+) (0, s w, 0)``. That
target is moved to the nearest point of the footstep region if needed, keeping its yaw
(:mod:`naogait.walk.reach`); ``O_next`` then follows the foot actually placed. A zero stride
puts the feet side by side: walking on the spot. Starting chooses the first swing foot on the
side of the motion; stopping ramps the stride to zero and ends after a zero-stride step, with
the feet side by side (standing).

Footsteps are real (committed, thesis 4.5: queued 0.5 s ahead) or *artificial*: the steps the
planner would make if the command stayed as it is, used only to fill the MPC's preview.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

from naogait.errors import InvalidInput
from naogait.model.joints import other_side
from naogait.walk.command import WalkCommand
from naogait.walk.ground import ORIGIN, GroundPose
from naogait.walk.reach import FootstepLimits, nearest_feasible


@dataclass(frozen=True)
class FootstepConfig:
    """Tunables of the footstep planner (thesis 4.3).

    Attributes:
        step_duration: Duration of one step [s]; 250 ms (thesis 6.2). Rounded to whole cycles.
        max_stride_change_x: Largest change of the forward stride between steps [m]; 20 mm
            reaches the full 50 mm stride in three steps, smoothing the CoM's acceleration.
        max_stride_change_y: Largest change of the sideways stride between steps [m]; 10 mm,
            smaller than forward because the lateral ZMP range (sole width) is smaller.
        max_stride_change_yaw: Largest change of the turning stride between steps [rad]; 0.06.
        queue_time: How far ahead real footsteps are committed [s]; 0.5 s (thesis 4.5). The
            first step after standing starts this long after the command.
        reach_fraction: Reach radius over ThighLength + TibiaLength [-]; 0.35 (71 mm on the
            NAO) leaves margin for the hips, which are not above the support ankle at touchdown.
        collision_clearance: Gap kept between the soles [m]; 5 mm for tracking errors.
        first_swing: Foot that starts a walk when the command has no side to lead [-].
    """

    step_duration: float = 0.25
    max_stride_change_x: float = 0.02
    max_stride_change_y: float = 0.01
    max_stride_change_yaw: float = 0.06
    queue_time: float = 0.5
    reach_fraction: float = 0.35
    collision_clearance: float = 0.005
    first_swing: str = "left"


@dataclass(frozen=True)
class Footstep:
    """One planned step, in the world (odometry) frame.

    Attributes:
        swing_side: Foot that swings and lands (``"left"``/``"right"``).
        start: Swing sole's pose at lift-off.
        target: Swing sole's landing pose.
        support: Support sole's pose during the step.
        stride: Rate-limited stride ``(dx, dy, dyaw)`` [m, m, rad] the step was planned with.
        odometry_before: Planned robot pose at lift-off.
        odometry_after: Planned robot pose at touchdown.
        duration_ticks: Step duration [cycles].
        clipped: The target was moved into the footstep region.
        final: The last step of a walk (feet side by side afterwards).
        artificial: Only fills the preview; never executed as such.
        turn_before: Yaw the heading correction has added to the plan up to lift-off [rad]
            (:meth:`FootstepPlanner.set_turn_correction`; included in ``odometry_before``).
        turn_after: The same up to touchdown [rad].
    """

    swing_side: str
    start: GroundPose
    target: GroundPose
    support: GroundPose
    stride: tuple[float, float, float]
    odometry_before: GroundPose
    odometry_after: GroundPose
    duration_ticks: int
    clipped: bool = False
    final: bool = False
    artificial: bool = False
    turn_before: float = 0.0
    turn_after: float = 0.0

    @property
    def support_side(self) -> str:
        """The foot that supports the robot during the step."""
        return other_side(self.swing_side)


@dataclass(frozen=True)
class PlanState:
    """Planner state after the last planned step (world frame).

    Attributes:
        odometry: Planned robot pose ``O``.
        left: Left sole pose.
        right: Right sole pose.
        next_swing: Foot that swings next.
        stride: Stride of the last planned step [m, m, rad].
        walking: A walk is in progress (a step has been planned since standing).
        turn_added: Yaw the turn correction has added to ``odometry`` so far [rad].
    """

    odometry: GroundPose = ORIGIN
    left: GroundPose = ORIGIN
    right: GroundPose = ORIGIN
    next_swing: str = "left"
    stride: tuple[float, float, float] = (0.0, 0.0, 0.0)
    walking: bool = False
    turn_added: float = 0.0

    @classmethod
    def standing(cls, odometry: GroundPose, limits: FootstepLimits,
                 next_swing: str = "left") -> PlanState:
        """Feet side by side at the nominal width around ``odometry``."""
        w = limits.hip_half_width
        return cls(odometry=odometry, left=odometry @ GroundPose(0.0, w, 0.0),
                   right=odometry @ GroundPose(0.0, -w, 0.0), next_swing=next_swing)  # fmt: skip

    def foot(self, side: str) -> GroundPose:
        """Pose of one sole."""
        return self.left if side == "left" else self.right


def _rate_limit(previous: tuple[float, float, float], target: tuple[float, float, float],
                config: FootstepConfig) -> tuple[float, float, float]:
    limits = (config.max_stride_change_x, config.max_stride_change_y,
              config.max_stride_change_yaw)  # fmt: skip
    out = []
    for p, t, m in zip(previous, target, limits, strict=True):
        change = t - p
        out.append(p + (m if change > m else (-m if change < -m else change)))
    return (out[0], out[1], out[2])


def _first_swing(command: WalkCommand, config: FootstepConfig) -> str:
    """The foot on the side of the motion leads; otherwise ``config.first_swing``."""
    for value in (command.vy, command.vtheta):
        if value > 0.0:
            return "left"
        if value < 0.0:
            return "right"
    return config.first_swing


def _opening(sign: float, value: float) -> float:
    """A stride component in one step: twice the stride's if the swing foot leads, else 0.

    ``sign`` is the swing foot's side (+1 left); the other foot closes up.
    """
    return 2.0 * value if sign * value > 0.0 else 0.0


def plan_step(state: PlanState, command: WalkCommand | None, limits: FootstepLimits,
              config: FootstepConfig, duration_ticks: int, step_time: float,
              extra_yaw: float = 0.0) -> tuple[Footstep | None, PlanState]:
    """Plan the next step after ``state`` (thesis 4.3); pure function.

    ``extra_yaw`` [rad] is added to the stride's yaw after the rate limit (the heading
    correction, :meth:`FootstepPlanner.set_turn_correction`); the yaw it adds to the plan is
    accumulated in ``PlanState.turn_added``, and the rate limit keeps acting on the command's
    strides alone. Walking on the spot or stopping, it is ignored for the closing step.

    Args:
        state: Planner state after the last planned step.
        command: Velocity in force, or ``None`` to stop.
        limits: Footstep region geometry.
        config: Planner tunables.
        duration_ticks: Step duration [cycles].
        step_time: Step duration [s] (``duration_ticks`` times the period).
        extra_yaw: Heading correction for this step [rad].

    Returns:
        ``(footstep, new_state)``; ``footstep`` is ``None`` when the robot is (now) standing.
    """
    if command is None:
        if not state.walking:
            return None, state
        if state.stride == (0.0, 0.0, 0.0):  # the last step closed the feet: stand
            return None, replace(state, walking=False)
        goal = (0.0, 0.0, 0.0)
    else:
        goal = (command.vx * step_time, command.vy * step_time, command.vtheta * step_time)
        if not state.walking:
            state = replace(state, next_swing=_first_swing(command, config))
    stride = _rate_limit(state.stride, goal, config)
    swing = state.next_swing
    sign = 1.0 if swing == "left" else -1.0
    dx, dy, dyaw = stride
    final = command is None and stride == (0.0, 0.0, 0.0)
    yaw = _opening(sign, dyaw)
    added = 0.0
    if extra_yaw != 0.0 and not final:
        added = _opening(sign, dyaw + extra_yaw) - yaw
        yaw += added
    move = GroundPose(dx, _opening(sign, dy), yaw)
    w = limits.hip_half_width
    target = state.odometry @ move @ GroundPose(0.0, sign * w, 0.0)
    support_side = other_side(swing)
    support = state.foot(support_side)
    rel = support.relative(target)
    x, y, clipped = nearest_feasible(limits, sign, rel.x, rel.y, rel.yaw)
    if clipped:
        target = support @ GroundPose(x, y, rel.yaw)
    odometry_after = target @ GroundPose(0.0, -sign * w, 0.0)
    turn_after = state.turn_added + added
    step = Footstep(swing_side=swing, start=state.foot(swing), target=target, support=support,
                    stride=stride, odometry_before=state.odometry,
                    odometry_after=odometry_after, duration_ticks=duration_ticks,
                    clipped=clipped, final=final, turn_before=state.turn_added,
                    turn_after=turn_after)  # fmt: skip
    new_state = PlanState(
        odometry=odometry_after,
        left=target if swing == "left" else state.left,
        right=target if swing == "right" else state.right,
        next_swing=support_side, stride=stride, walking=not final,
        turn_added=turn_after)  # fmt: skip
    return step, new_state


class FootstepPlanner:
    """Stateful planner: the command in force and the state after the last real step.

    Args:
        limits: Footstep region geometry (from the NAO model).
        config: Planner tunables.
        period: Control period [s]; the step duration is rounded to whole cycles.
        odometry: Initial robot pose (feet side by side around it).
    """

    def __init__(self, limits: FootstepLimits, config: FootstepConfig, period: float,
                 odometry: GroundPose = ORIGIN) -> None:
        self.limits = limits
        self.config = config
        self.duration_ticks = max(1, round(config.step_duration / period))
        self.step_time = self.duration_ticks * period
        self.state = PlanState.standing(odometry, limits, config.first_swing)
        self.command: WalkCommand | None = None
        self.turn_correction = 0.0
        self._artificial_key: tuple | None = None
        self._artificial: tuple[Footstep, ...] = ()

    def reset(self, odometry: GroundPose = ORIGIN) -> None:
        """Stand at ``odometry`` with no command and no turn correction."""
        self.state = PlanState.standing(odometry, self.limits, self.config.first_swing)
        self.command = None
        self.turn_correction = 0.0
        self._artificial_key = None

    def set_command(self, command: WalkCommand | None) -> None:
        """Velocity for the steps planned from now on (``None``: stop)."""
        self.command = command

    def set_turn_correction(self, rate: float) -> None:
        """Turn rate [rad/s] added to the steps planned from now on (the heading hold).

        It adds ``rate * step_time`` to each stride's yaw after the rate limit; the yaw it
        puts into the plan is tracked apart (``PlanState.turn_added``,
        ``Footstep.turn_before``/``turn_after``), so that a heading reference without it can
        be recovered from the odometry.

        Raises:
            InvalidInput: ``rate`` is not a finite number.
        """
        if not (isinstance(rate, int | float) and math.isfinite(rate)):
            raise InvalidInput(f"turn correction must be a finite number [rad/s], got {rate!r}")
        self.turn_correction = float(rate)

    def plan_real(self) -> Footstep | None:
        """Plan and commit the next real step; ``None`` when standing."""
        step, self.state = plan_step(self.state, self.command, self.limits, self.config,
                                     self.duration_ticks, self.step_time,
                                     self.turn_correction * self.step_time)  # fmt: skip
        return step

    def artificial(self, count: int) -> tuple[Footstep, ...]:
        """Up to ``count`` steps after the last real one, repeating the command in force.

        They end early (with the robot standing) if the command is a stop. Cached until the
        state or the command changes.
        """
        key = (self.state, self.command, self.turn_correction, count)
        if key != self._artificial_key:
            steps = []
            state = self.state
            for _ in range(count):
                step, state = plan_step(state, self.command, self.limits, self.config,
                                        self.duration_ticks, self.step_time,
                                        self.turn_correction * self.step_time)  # fmt: skip
                if step is None:
                    break
                steps.append(replace(step, artificial=True))
            self._artificial = tuple(steps)
            self._artificial_key = key
        return self._artificial
