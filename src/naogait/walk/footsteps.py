"""Footstep planner: alternating footsteps from a velocity command (thesis 4.3).

Each step lasts ``T_s`` (250 ms by default; longer for a turn faster than
``FootstepConfig.max_turn_acceleration`` allows at it, :func:`naogait.walk.command.
command_step_ticks`) and has a *stride* ``d = v T_s`` [m, m, rad], the command times the step
duration. Consecutive strides differ by at most a per-component limit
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

Instead of the command, the planner can follow explicit footsteps
(:mod:`naogait.walk.footstep_requests`; :func:`plan_explicit_step`), each landing where it
was asked relative to the other foot, and then close the feet (:func:`plan_closing_step`):
the free foot lands beside the other and the robot stands. :meth:`FootstepPlanner.close`
asks for that closing step alone (stop after the running step).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol, TypeVar

from naogait.errors import InvalidInput
from naogait.model.joints import other_side
from naogait.walk.command import WalkCommand, command_step_ticks
from naogait.walk.footstep_config import FootstepConfig
from naogait.walk.ground import ORIGIN, GroundPose, wrap_angle
from naogait.walk.landing import landing
from naogait.walk.reach import FootstepLimits

#: A swing foot closer than this to its closing target already stands beside the other
#: [m] (well below the IK's and the servos' precision).
_CLOSED_POSITION = 1e-4
#: The same for the yaw [rad].
_CLOSED_YAW = 1e-4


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

    @classmethod
    def after(cls, step: Footstep, left: GroundPose, right: GroundPose) -> PlanState:
        """The state once ``step`` has landed, the feet before it at ``left`` and ``right``."""
        swing = step.swing_side
        return cls(odometry=step.odometry_after,
                   left=step.target if swing == "left" else left,
                   right=step.target if swing == "right" else right,
                   next_swing=other_side(swing), stride=step.stride, walking=not step.final,
                   turn_added=step.turn_after)  # fmt: skip


def _rate_limit(previous: tuple[float, float, float], target: tuple[float, float, float],
                config: FootstepConfig) -> tuple[float, float, float]:
    """``previous + clip(target - previous, -m, m)`` per component (x, y, yaw)."""
    return (_limited(previous[0], target[0], config.max_stride_change_x),
            _limited(previous[1], target[1], config.max_stride_change_y),
            _limited(previous[2], target[2], config.max_stride_change_yaw))


def _limited(previous: float, target: float, m: float) -> float:
    change = target - previous
    return previous + (m if change > m else (-m if change < -m else change))


_new_object = object.__new__
_Frozen = TypeVar("_Frozen", "Footstep", "PlanState")


def _new_footstep(swing_side: str, start: GroundPose, target: GroundPose,
                  support: GroundPose, stride: tuple[float, float, float],
                  odometry_before: GroundPose, odometry_after: GroundPose,
                  duration_ticks: int, clipped: bool, final: bool, turn_before: float,
                  turn_after: float, artificial: bool = False) -> Footstep:
    """``Footstep(...)`` of a planned step, for the planner's own (trusted) values.

    The same frozen dataclass instance, its field dictionary filled in one update (the
    generated ``__init__`` sets each of the 13 fields through ``object.__setattr__``).
    """
    step = _new_object(Footstep)
    step.__dict__.update(
        swing_side=swing_side, start=start, target=target, support=support, stride=stride,
        odometry_before=odometry_before, odometry_after=odometry_after,
        duration_ticks=duration_ticks, clipped=clipped, final=final, artificial=artificial,
        turn_before=turn_before, turn_after=turn_after)  # fmt: skip
    return step


def _new_state(odometry: GroundPose, left: GroundPose, right: GroundPose, next_swing: str,
               stride: tuple[float, float, float], walking: bool,
               turn_added: float) -> PlanState:
    """``PlanState(...)`` for the planner's own values (as :func:`_new_footstep`)."""
    state = _new_object(PlanState)
    state.__dict__.update(odometry=odometry, left=left, right=right, next_swing=next_swing,
                          stride=stride, walking=walking, turn_added=turn_added)  # fmt: skip
    return state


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
              extra_yaw: float = 0.0, *,
              artificial: bool = False) -> tuple[Footstep | None, PlanState]:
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
        artificial: Mark the step as artificial (it only fills the preview).

    Returns:
        ``(footstep, new_state)``; ``footstep`` is ``None`` when the robot is (now) standing.
    """
    if command is None:
        if not state.walking:
            return None, state
        if state.stride == (0.0, 0.0, 0.0):  # the last step closed the feet: stand
            return None, _new_state(state.odometry, state.left, state.right,
                                    state.next_swing, state.stride, False, state.turn_added)
        goal = (0.0, 0.0, 0.0)
    else:
        goal = (command.vx * step_time, command.vy * step_time, command.vtheta * step_time)
        if not state.walking:
            state = replaced(state, next_swing=_first_swing(command, config))
    stride = _rate_limit(state.stride, goal, config)
    swing = state.next_swing
    left = swing == "left"
    sign = 1.0 if left else -1.0
    dx, dy, dyaw = stride
    final = command is None and stride == (0.0, 0.0, 0.0)
    yaw = _opening(sign, dyaw)
    added = 0.0
    if extra_yaw != 0.0 and not final:
        added = _opening(sign, dyaw + extra_yaw) - yaw
        yaw += added
    # other_side(swing), state.foot(support_side) and state.foot(swing)
    support_side, support, start = (("right", state.right, state.left) if left
                                    else ("left", state.left, state.right))  # fmt: skip
    target, odometry_after, clipped = landing(state.odometry, support, dx, _opening(sign, dy),
                                              yaw, sign, limits)  # fmt: skip
    turn_after = state.turn_added + added
    step = _new_footstep(swing, start, target, support, stride, state.odometry,
                         odometry_after, duration_ticks, clipped, final, state.turn_added,
                         turn_after, artificial)  # fmt: skip
    new_state = _new_state(odometry_after, target if left else state.left,
                           state.right if left else target, support_side, stride,
                           not final, turn_after)  # fmt: skip
    return step, new_state


def _landed(state: PlanState, swing: str, target: GroundPose, odometry: GroundPose,
            stride: tuple[float, float, float], walking: bool) -> PlanState:
    return replaced(state, odometry=odometry,
                    left=target if swing == "left" else state.left,
                    right=target if swing == "right" else state.right,
                    next_swing=other_side(swing), stride=stride, walking=walking)  # fmt: skip


def plan_explicit_step(state: PlanState, step: ExplicitFootstep,
                       limits: FootstepLimits) -> tuple[Footstep, PlanState]:
    """The footstep of an explicit request after ``state``; pure function.

    The swing foot lands at ``support @ (x, y, yaw)``, the support being the other foot. The
    robot's pose after the step is the landed sole's moved half the hip width to the middle,
    as for the planner's own steps, and the step's stride is the velocity-equivalent one:
    the pose's motion with its sideways and turning parts halved (a walk moves them on
    every other step).

    Args:
        state: Planner state after the last planned step (standing, either foot may swing).
        step: The clipped request (:func:`naogait.walk.footstep_requests.clip_footsteps`).
        limits: The footstep region (its hip half-width).
    """
    swing = step.side
    sign = 1.0 if swing == "left" else -1.0
    support = state.foot(other_side(swing))
    target = support @ step.pose
    odometry_after = target @ GroundPose(0.0, -sign * limits.hip_half_width, 0.0)
    move = state.odometry.relative(odometry_after)
    stride = (move.x, 0.5 * move.y, 0.5 * move.yaw)
    footstep = Footstep(swing_side=swing, start=state.foot(swing), target=target,
                        support=support, stride=stride, odometry_before=state.odometry,
                        odometry_after=odometry_after, duration_ticks=step.duration_ticks,
                        clipped=step.clipped, turn_before=state.turn_added,
                        turn_after=state.turn_added)  # fmt: skip
    return footstep, _landed(state, swing, target, odometry_after, stride, True)


def plan_closing_step(state: PlanState, limits: FootstepLimits,
                      duration_ticks: int) -> tuple[Footstep | None, PlanState]:
    """The step that puts the free foot beside the other, then stand; pure function.

    The free foot (``state.next_swing``) lands at ``O (+) (0, s w, 0)``, beside the other
    at the nominal width around the robot's pose ``O``; the step is final.

    Args:
        state: Planner state after the last planned step.
        limits: The footstep region (its hip half-width).
        duration_ticks: Step duration [cycles].

    Returns:
        ``(footstep, standing state)``; ``footstep`` is ``None`` when the robot is standing
        or its feet already stand side by side.
    """
    standing = replaced(state, stride=(0.0, 0.0, 0.0), walking=False)
    swing = state.next_swing
    sign = 1.0 if swing == "left" else -1.0
    target = state.odometry @ GroundPose(0.0, sign * limits.hip_half_width, 0.0)
    start = state.foot(swing)
    if (math.hypot(start.x - target.x, start.y - target.y) < _CLOSED_POSITION
            and abs(wrap_angle(start.yaw - target.yaw)) < _CLOSED_YAW):  # fmt: skip
        return None, standing
    footstep = Footstep(swing_side=swing, start=start, target=target,
                        support=state.foot(other_side(swing)), stride=(0.0, 0.0, 0.0),
                        odometry_before=state.odometry, odometry_after=state.odometry,
                        duration_ticks=duration_ticks, final=True,
                        turn_before=state.turn_added, turn_after=state.turn_added)  # fmt: skip
    return footstep, _landed(standing, swing, target, state.odometry, (0.0, 0.0, 0.0), False)


def stopping_state(state: PlanState, limits: FootstepLimits, config: FootstepConfig,
                   duration_ticks: int, step_time: float, max_steps: int = 16) -> PlanState:
    """The standing state the plan reaches if the command becomes a stop after ``state``.

    The strides ramp down at their rate limit, then a zero stride closes the feet
    (:func:`plan_step` with no command, repeated); its ``odometry`` is where the robot
    stands.
    """
    for _ in range(max_steps):
        step, state = plan_step(state, None, limits, config, duration_ticks, step_time)
        if step is None:
            break
    return state


def replaced(obj: _Frozen, **changes: object) -> _Frozen:
    """``dataclasses.replace(obj, **changes)`` for :class:`Footstep` and :class:`PlanState`.

    The same frozen dataclass instance, its field dictionary copied and updated
    (``replace`` goes through ``fields()`` and the generated ``__init__``, several times
    dearer). Neither class has a ``__post_init__`` or derived fields; ``changes`` must
    name fields.
    """
    out = _new_object(type(obj))
    values = out.__dict__
    values.update(obj.__dict__)
    values.update(changes)
    return out


def _as_artificial(step: Footstep) -> Footstep:
    """``replace(step, artificial=True)``."""
    return replaced(step, artificial=True)


class ExplicitFootstep(Protocol):
    """An explicit footstep as the planner needs it (a ``ClippedFootstep``).

    :class:`~naogait.walk.footstep_requests.ClippedFootstep` is one.
    """

    @property
    def side(self) -> str:
        """The foot that swings."""
        ...

    @property
    def pose(self) -> GroundPose:
        """Its landing pose in the support sole's frame [m, m, rad]."""
        ...

    @property
    def duration_ticks(self) -> int:
        """Its duration [cycles]."""
        ...

    @property
    def clipped(self) -> bool:
        """It was clipped to the footstep region."""
        ...


class FootstepPlanner:
    """Stateful planner: the command or explicit footsteps, and the state after the last step.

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
        self.period = float(period)
        self.duration_ticks = config.step_ticks(period)
        self.step_time = self.duration_ticks * period
        self.reset(odometry)

    def reset(self, odometry: GroundPose = ORIGIN) -> None:
        """Stand at ``odometry`` with no command, no footsteps and no turn correction."""
        self.state = PlanState.standing(odometry, self.limits, self.config.first_swing)
        self.command: WalkCommand | None = None
        self.step_ticks = self.duration_ticks
        self._given: WalkCommand | None = None  # set_command's last arguments
        self._given_scale = 1.0
        self.turn_correction = 0.0
        self.footsteps: tuple[ExplicitFootstep, ...] = ()
        self.closing = False
        self.held = False
        self._artificial_key: tuple | None = None
        self._artificial: tuple[Footstep, ...] = ()
        # (state, footsteps, closing) after each artificial step
        self._artificial_chain: list[tuple[PlanState, tuple, bool]] = []
        self._stop_key: PlanState | None = None
        self._stop_state = self.state

    def set_command(self, command: WalkCommand | None, speed_scale: float = 1.0) -> None:
        """Velocity for the steps planned from now on (``None``: stop).

        ``speed_scale`` scales it (the step adjustment's slowdown); the steps' duration
        follows the command as given (:meth:`command_ticks`), so that a slowdown does not
        change the step's rhythm while the robot catches itself.

        Raises:
            InvalidInput: ``speed_scale`` is not a finite number in [0, 1].
        """
        if command is self._given and speed_scale == self._given_scale:
            return  # the same command again (every cycle while walking)
        if not (isinstance(speed_scale, int | float) and 0.0 <= speed_scale <= 1.0):
            raise InvalidInput(f"speed_scale must be a number in [0, 1], got {speed_scale!r}")
        self._given, self._given_scale = command, speed_scale
        self.step_ticks = self.command_ticks(command)
        if command is not None and speed_scale != 1.0:
            command = WalkCommand(command.vx * speed_scale, command.vy * speed_scale,
                                  command.vtheta * speed_scale)  # fmt: skip
        self.command = command

    def set_footsteps(self, steps: Sequence[ExplicitFootstep]) -> None:
        """Plan these footsteps next, in order, then a closing step (the command waits)."""
        self.footsteps = tuple(steps)
        self.closing = True

    def close(self) -> None:
        """Plan a closing step next (the free foot beside the other), then stand."""
        self.footsteps = ()
        self.closing = True

    def clear_footsteps(self) -> None:
        """Forget the explicit footsteps and the closing step not planned yet."""
        self.footsteps = ()
        self.closing = False

    def hold(self, held: bool) -> None:
        """While held, no explicit or closing step is planned (walking waits)."""
        self.held = bool(held)

    def restart_from(self, state: PlanState) -> None:
        """Plan the next steps from ``state`` (the scheduler dropped its queued steps)."""
        self.state = state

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

    def command_ticks(self, command: WalkCommand | None) -> int:
        """Duration of a step of ``command`` [cycles] (:func:`command_step_ticks`)."""
        if command is None:
            return self.duration_ticks
        c = self.config
        return command_step_ticks(command.vtheta, self.duration_ticks, self.period,
                                  c.max_turn_acceleration, c.max_step_duration)

    @property
    def explicit(self) -> bool:
        """Explicit footsteps or a closing step are still to be planned."""
        return bool(self.footsteps) or self.closing

    def _next(self, state: PlanState, footsteps: tuple[ExplicitFootstep, ...],
              closing: bool, artificial: bool = False
              ) -> tuple[Footstep | None, PlanState, tuple, bool]:
        """The step after ``state``: an explicit one, the closing one, or the command's.

        ``artificial`` marks the command's step as artificial (not the others).
        """
        if footsteps:
            step, state = plan_explicit_step(state, footsteps[0], self.limits)
            return step, state, footsteps[1:], closing
        if closing:
            step, state = plan_closing_step(state, self.limits, self.duration_ticks)
            return step, state, (), False
        ticks = self.step_ticks
        step_time = ticks * self.period
        step, state = plan_step(state, self.command, self.limits, self.config, ticks,
                                step_time, self.turn_correction * step_time,
                                artificial=artificial)  # fmt: skip
        return step, state, (), False

    def plan_real(self) -> Footstep | None:
        """Plan and commit the next real step; ``None`` when standing (or held)."""
        if self.held and self.explicit:
            return None
        step, self.state, self.footsteps, self.closing = self._next(
            self.state, self.footsteps, self.closing)
        return step

    def artificial(self, count: int) -> tuple[Footstep, ...]:
        """Up to ``count`` steps after the last real one, as the planner would go on.

        The remaining explicit footsteps and the closing step, or the command in force
        repeated; they end early (with the robot standing) at a stop. Cached until the
        state, the command or the footsteps change. When the state moved on by exactly the
        first cached step (it was committed as a real one, nothing else changed), the
        cached steps after it are kept and only the last one is planned.
        """
        key = (self.state, self.command, self.step_ticks, self.turn_correction, count,
               self.footsteps, self.closing, self.held)
        if key != self._artificial_key:
            steps: list[Footstep] = []
            chain: list[tuple[PlanState, tuple, bool]] = []
            state, footsteps, closing = self.state, self.footsteps, self.closing
            if not (self.held and self.explicit):
                old, old_chain = self._artificial, self._artificial_chain
                if (old_chain and self._artificial_key is not None
                        and key[1:] == (self._artificial_key[1:5] + old_chain[0][1:]
                                        + (self.held,))
                        and old_chain[0][0] == state):  # fmt: skip
                    steps, chain = list(old[1:]), old_chain[1:]
                    if len(old) < count:  # the cached plan stopped early: so does this one
                        count = len(steps)
                    state, footsteps, closing = chain[-1] if chain else (state, footsteps,
                                                                         closing)
                while len(steps) < count:
                    step, state, footsteps, closing = self._next(state, footsteps, closing,
                                                                 True)  # fmt: skip
                    if step is None:
                        break
                    steps.append(step if step.artificial else _as_artificial(step))
                    chain.append((state, footsteps, closing))
            self._artificial = tuple(steps)
            self._artificial_chain = chain
            self._artificial_key = key
        return self._artificial

    def stopping_state(self, state: PlanState | None = None) -> PlanState:
        """Where the plan would stand if the command became a stop now (:func:`stopping_state`).

        Args:
            state: The plan's state to stop from; ``None`` is the current one.

        Cached until the state changes.
        """
        if state is None:
            state = self.state
        if state != self._stop_key:
            self._stop_state = stopping_state(state, self.limits, self.config,
                                              self.duration_ticks, self.step_time)
            self._stop_key = state
        return self._stop_state
