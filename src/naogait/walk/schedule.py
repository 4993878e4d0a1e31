"""Phase scheduler: which step runs at which cycle, and when the support exchanges (4.2, 4.5).

The scheduler pulls real footsteps from the :class:`~naogait.walk.footsteps.FootstepPlanner`
once they start within the queue time (0.5 s, thesis 4.5), runs them one after the other, and
swaps the support foot at the end of each step. A step covers the ticks ``[start, end)``: at
``end`` its swing foot has landed and becomes the support of the next step.

:meth:`PhaseScheduler.delay_exchange` moves the end of the current step one cycle later; the
steps queued behind it move with it. The step-timing controller of chapter 5 uses it (thesis
5.4: exchanges are delayed one cycle at a time, never advanced).

:meth:`PhaseScheduler.drop_pending` forgets the queued steps that have not started (a stop
or new explicit footsteps): the planner goes on from the end of the running step.
:meth:`PhaseScheduler.committed` sums up where the committed steps take the robot, for a
controller that steers the walk (:mod:`naogait.walk.path`).
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable
from dataclasses import FrozenInstanceError, dataclass
from functools import partial

from naogait.walk.footsteps import Footstep, FootstepPlanner, PlanState, replaced
from naogait.walk.ground import GroundPose, wrap_angle
from naogait.walk.zmp_reference import SupportSegment, segments_from_steps


@dataclass(frozen=True)
class PhaseEvent:
    """What happened when the scheduler moved to a new tick.

    Attributes:
        exchanged: A support exchange: a step ended or started, so the support-sole frame
            may have moved (at the first step after standing it can stay on the same foot).
        started: A new step started at this tick.
        stopped: The walk ended at this tick (feet side by side, standing).
    """

    exchanged: bool = False
    started: bool = False
    stopped: bool = False


class CommittedPlan:
    """Where the committed steps take the robot, in the plan's odometry frame (immutable).

    Attributes:
        anchor: Planned robot pose at the last support exchange: the start of the running
            step, or the standing pose.
        end: Planned robot pose after the last committed step.
        stop: Planned standing pose if the command became a stop now (the strides ramp
            down after the committed steps).
        final: The committed steps end the walk (the last one closes the feet).
        anchor_turn: Yaw the heading correction has added to the plan up to ``anchor``
            [rad] (``PlanState.turn_added``).
        end_turn: The same up to ``end`` [rad].
        stop_turn: The same up to ``stop`` [rad].

    The scheduler builds it with :meth:`deferred`: ``stop`` and ``stop_turn`` (a ramp of
    planned steps down to standing) are then computed when first read, which only a
    controller steering the walk does.
    """

    __slots__ = ("_stop", "_stopping", "anchor", "anchor_turn", "end", "end_turn", "final")

    anchor: GroundPose
    end: GroundPose
    final: bool
    anchor_turn: float
    end_turn: float

    def __init__(self, anchor: GroundPose, end: GroundPose, stop: GroundPose,
                 final: bool = False, anchor_turn: float = 0.0, end_turn: float = 0.0,
                 stop_turn: float = 0.0) -> None:
        self._set(anchor, end, final, anchor_turn, end_turn, (stop, stop_turn), None)

    def _set(self, anchor: GroundPose, end: GroundPose, final: bool, anchor_turn: float,
             end_turn: float, stop: tuple[GroundPose, float] | None,
             stopping: Callable[[], PlanState] | None) -> None:
        put = object.__setattr__
        put(self, "anchor", anchor)
        put(self, "end", end)
        put(self, "final", final)
        put(self, "anchor_turn", anchor_turn)
        put(self, "end_turn", end_turn)
        put(self, "_stop", stop)
        put(self, "_stopping", stopping)

    @classmethod
    def deferred(cls, anchor: GroundPose, end: GroundPose, stopping: Callable[[], PlanState],
                 final: bool, anchor_turn: float, end_turn: float) -> CommittedPlan:
        """The plan whose stop is ``stopping()``'s standing state, computed on first read."""
        plan = object.__new__(cls)
        plan._set(anchor, end, final, anchor_turn, end_turn, None, stopping)
        return plan

    def _stop_values(self) -> tuple[GroundPose, float]:
        stop = self._stop
        if stop is None:
            state = self._stopping()  # type: ignore[misc]
            stop = (state.odometry, state.turn_added)
            object.__setattr__(self, "_stop", stop)
            object.__setattr__(self, "_stopping", None)
        return stop

    @property
    def stop(self) -> GroundPose:
        """Planned standing pose if the command became a stop now."""
        return self._stop_values()[0]

    @property
    def stop_turn(self) -> float:
        """Yaw the heading correction has added to the plan up to ``stop`` [rad]."""
        return self._stop_values()[1]

    def _values(self) -> tuple:
        return (self.anchor, self.end, self.stop, self.final, self.anchor_turn,
                self.end_turn, self.stop_turn)

    def __reduce__(self) -> tuple:
        """Copy and pickle support: the fields as they are (a deferred stop stays deferred)."""
        return (_restored_plan, (self.anchor, self.end, self.final, self.anchor_turn,
                                 self.end_turn, self._stop, self._stopping))

    def __setattr__(self, name: str, value: object) -> None:
        raise FrozenInstanceError(f"cannot assign to field {name!r}")

    def __delattr__(self, name: str) -> None:
        raise FrozenInstanceError(f"cannot delete field {name!r}")

    def __eq__(self, other: object) -> bool:
        if other.__class__ is not self.__class__:
            return NotImplemented
        return self._values() == other._values()  # type: ignore[attr-defined]

    def __hash__(self) -> int:
        return hash(self._values())

    def __repr__(self) -> str:
        a, e, s, f, at, et, st = self._values()
        return (f"CommittedPlan(anchor={a!r}, end={e!r}, stop={s!r}, final={f!r}, "
                f"anchor_turn={at!r}, end_turn={et!r}, stop_turn={st!r})")


#: The scheduler's events, built once (frozen): (exchanged, started, stopped) -> event.
_EVENTS = {(e, b, s): PhaseEvent(e, b, s) for e in (False, True) for b in (False, True)
           for s in (False, True)}  # fmt: skip


def _restored_plan(anchor: GroundPose, end: GroundPose, final: bool, anchor_turn: float,
                   end_turn: float, stop: tuple[GroundPose, float] | None,
                   stopping: Callable[[], PlanState] | None) -> CommittedPlan:
    """A :class:`CommittedPlan` from its fields (:meth:`CommittedPlan.__reduce__`)."""
    plan = object.__new__(CommittedPlan)
    plan._set(anchor, end, final, anchor_turn, end_turn, stop, stopping)
    return plan


class PhaseScheduler:
    """Runs the committed footsteps tick by tick.

    Args:
        planner: The footstep planner to pull steps from.
        queue_ticks: How far ahead real steps are committed [cycles] (0.5 s, thesis 4.5).
    """

    def __init__(self, planner: FootstepPlanner, queue_ticks: int) -> None:
        self.planner = planner
        self.queue_ticks = int(queue_ticks)
        self.reset()

    def reset(self) -> None:
        """Standing, feet as the planner's state, nothing queued; support on the right foot."""
        state = self.planner.state
        self.feet = {"left": state.left, "right": state.right}
        self.current: Footstep | None = None
        self.current_start = 0
        self.current_end = 0
        self.pending: deque[Footstep] = deque()
        self.first_start = 0  # start tick of pending[0] when no step runs
        self.support_side = "right"
        self.standing_odometry = state.odometry
        self.standing_turn_added = state.turn_added
        self._version = 0  # bumped whenever the committed steps or their timing change
        self._timeline_key: tuple | None = None
        self._timeline: list[SupportSegment] = []
        self._committed_key: tuple | None = None
        self._committed: CommittedPlan | None = None
        self._queued_key = -1  # _version of _queued_ticks
        self._due_key = -1  # _version of _due_tick
        self._due_tick = 0  # walking, the tick the next step is committed at
        self._queued_ticks = 0  # sum of the pending steps' durations [cycles]
        self._blend_step: Footstep | None = None  # the step of _blend
        self._blend: tuple[float, ...] = ()

    # ------------------------------------------------------------------ queries
    @property
    def walking(self) -> bool:
        """A step runs or is queued."""
        return self.current is not None or bool(self.pending)

    def phase(self, tick: int) -> float:
        """Fraction of the current step's nominal duration elapsed at ``tick`` [-].

        0 when standing; it stays at 1 while a delayed exchange waits.
        """
        if self.current is None:
            return 0.0
        return min(1.0, (tick - self.current_start) / self.current.duration_ticks)

    def swing_time(self, tick: int, period: float) -> float:
        """Time since the current step's lift-off [s]."""
        return (tick - self.current_start) * period

    def odometry(self, tick: int) -> GroundPose:
        """Planned robot pose at ``tick``: blended over the current step by its phase."""
        if self.current is None:
            return self.standing_odometry
        return self.current.odometry_before.interpolate(self.current.odometry_after,
                                                        self.phase(tick))  # fmt: skip

    def turn_added(self, tick: int) -> float:
        """Yaw the heading correction has added to :meth:`odometry` at ``tick`` [rad]."""
        if self.current is None:
            return self.standing_turn_added
        step = self.current
        return step.turn_before + (step.turn_after - step.turn_before) * self.phase(tick)

    def progress(self, tick: int) -> tuple[float, GroundPose, float]:
        """``(phase(tick), odometry(tick), turn_added(tick))``, the phase computed once.

        The blend of :meth:`GroundPose.interpolate` written out, its differences
        ``after - before`` (the yaw's wrapped) taken once per step: bit for bit
        ``odometry(tick)`` and ``turn_added(tick)``.
        """
        step = self.current
        if step is None:
            return 0.0, self.standing_odometry, self.standing_turn_added
        if step is not self._blend_step:
            self._blend = _blend_of(step)
            self._blend_step = step
        x0, dx, y0, dy, yaw0, dyaw, turn0, dturn, duration = self._blend
        phase = min(1.0, (tick - self.current_start) / duration)
        return (phase, _new_pose(GroundPose, (x0 + phase * dx, y0 + phase * dy,
                                              yaw0 + phase * dyaw)),
                turn0 + dturn * phase)

    def next_start(self) -> int:
        """Tick at which the next pending (or next planned) step starts."""
        if self.current is not None:
            end = self.current_end
        else:
            end = self.first_start
        return end + self._queued_duration()

    def _queued_duration(self) -> int:
        """The queued steps' total duration [cycles], kept while ``_version`` stays."""
        if self._queued_key != self._version:  # the queue changes only with _version
            self._queued_ticks = sum(step.duration_ticks for step in self.pending)
            self._queued_key = self._version
        return self._queued_ticks

    def timeline(self, horizon: int) -> list[SupportSegment]:
        """Support timeline covering the ``horizon`` cycles the ZMP reference reads.

        Real steps (running and queued), then artificial ones repeating the command in force
        (thesis 4.5; as many as :meth:`_preview_steps` says), then the standing midpoint if
        the walk ends. Cached until the queue, its timing, the command or the explicit
        footsteps change.
        """
        planner = self.planner
        key = (self._version, planner.command, planner.turn_correction, horizon,
               planner.footsteps, planner.closing, planner.held)
        if key != self._timeline_key:
            self._timeline = self._build_timeline(horizon)
            self._timeline_key = key
        return self._timeline

    def _build_timeline(self, horizon: int) -> list[SupportSegment]:
        steps: list[Footstep] = []
        durations: list[int] = []
        if self.current is not None:
            first = self.current_start
            steps.append(self.current)
            durations.append(self.current_end - self.current_start)  # delays included
            before = None
        else:
            first = self.first_start
            mid = self.standing_odometry
            before = (mid.x, mid.y)
        steps.extend(self.pending)
        if not (steps and steps[-1].final):
            steps.extend(self.planner.artificial(self._preview_steps(horizon)))
        if not steps:
            mid = self.standing_odometry
            return [SupportSegment(-(2**62), mid.x, mid.y)]
        durations.extend(step.duration_ticks for step in steps[len(durations):])
        return segments_from_steps(first, steps, before, durations)

    def _preview_steps(self, horizon: int) -> int:
        """How many artificial steps the timeline of ``horizon`` cycles needs.

        While a step runs, the timeline is read up to the running step's end plus
        ``horizon - 1`` cycles: it is built again at the exchange at the latest (a new
        version; a delay is one too), and the ZMP reference reads ``horizon`` cycles from each
        tick. The queued steps, the artificial ones and, after the last of them, its landing
        pose (the support of the step after it, for one more step of ``d`` cycles) must
        cover those ``horizon`` cycles: ``ceil((horizon - queued - d) / d)`` artificial
        steps of the planner's ``d``. The timeline up to there is the same whatever the
        count, since each step is planned from the one before. Standing, held, or with
        explicit footsteps or a closing step still to plan (their steps' durations are their
        own), a timeline can be read for many cycles: then ``horizon // d + 2``, which covers
        ``horizon`` cycles from wherever the steps begin with a step to spare.
        """
        planner = self.planner
        d = planner.duration_ticks
        if self.current is None or planner.footsteps or planner.closing:
            return horizon // d + 2
        return max(0, -(-(horizon - self._queued_duration() - d) // d))

    def committed(self) -> CommittedPlan:
        """The committed steps: from the last exchange's pose to the pose after the last one.

        Cached until the committed steps change (``_version``) or the planner's state does.
        """
        state = self.planner.state
        key = self._committed_key
        if key is not None and key[0] == self._version and key[1] is state:
            return self._committed  # type: ignore[return-value]
        if self.current is not None:
            anchor, anchor_turn = self.current.odometry_before, self.current.turn_before
        else:
            anchor, anchor_turn = self.standing_odometry, self.standing_turn_added
        last = self.pending[-1] if self.pending else self.current
        plan = CommittedPlan.deferred(anchor, state.odometry,
                                      partial(self.planner.stopping_state, state),
                                      last is not None and last.final, anchor_turn,
                                      state.turn_added)  # fmt: skip
        self._committed_key, self._committed = (self._version, state), plan
        return plan

    # ------------------------------------------------------------------ control
    def drop_pending(self) -> None:
        """Forget the queued steps that have not started; plan on from the running step.

        The planner restarts from the state after the running step (or from standing),
        keeping its command, footsteps and turn correction.
        """
        self.pending.clear()
        self._version += 1
        left, right = self.feet["left"], self.feet["right"]
        if self.current is not None:
            state = PlanState.after(self.current, left, right)
        else:
            state = PlanState(odometry=self.standing_odometry, left=left, right=right,
                              next_swing=self.planner.config.first_swing,
                              turn_added=self.standing_turn_added)  # fmt: skip
        self.planner.restart_from(state)

    def adjust_current(self, target: GroundPose) -> bool:
        """Move the running step's landing point to ``target`` (its yaw is kept).

        The step adjustment's order (:mod:`naogait.balance.step_adjustment`). The plan after
        the step moves with the landed foot: every queued step, the planner's state and so
        the preview are translated by the landing point's displacement, except the support
        foot, which has not moved.

        Returns:
            True if a step was running and was changed.
        """
        step = self.current
        if step is None:
            return False
        dx, dy = target.x - step.target.x, target.y - step.target.y
        self.current = replaced(step, target=GroundPose(target.x, target.y, step.target.yaw),
                                odometry_after=_shifted(step.odometry_after, dx, dy))
        support_side = step.support_side
        unmoved = self.feet[support_side]
        pending = []
        for queued in self.pending:
            start = queued.start if queued.start == unmoved else _shifted(queued.start, dx, dy)
            pending.append(replaced(queued, start=start,
                                    target=_shifted(queued.target, dx, dy),
                                    support=_shifted(queued.support, dx, dy),
                                    odometry_before=_shifted(queued.odometry_before, dx, dy),
                                    odometry_after=_shifted(queued.odometry_after, dx, dy)))
        self.pending = deque(pending)
        state = self.planner.state
        swung = {step.swing_side} | {queued.swing_side for queued in pending}
        left = _shifted(state.left, dx, dy) if "left" in swung else state.left
        right = _shifted(state.right, dx, dy) if "right" in swung else state.right
        self.planner.restart_from(replaced(state, odometry=_shifted(state.odometry, dx, dy),
                                           left=left, right=right))
        self._version += 1
        return True

    def delay_exchange(self) -> bool:
        """Delay the end of the current step by one cycle (thesis 5.4).

        Returns:
            True if a step was running and was extended, False when standing.
        """
        if self.current is None:
            return False
        self.current_end += 1
        self._version += 1
        return True

    def advance(self, tick: int) -> PhaseEvent:
        """Move to ``tick``: commit real steps within the queue time, exchange supports."""
        self._commit(tick)
        exchanged = started = stopped = False
        if self.current is not None and tick >= self.current_end:
            step = self.current
            self.feet[step.swing_side] = step.target
            self.support_side = step.swing_side
            self.current = None
            self.first_start = tick
            exchanged = True
            if not self.pending:
                self.standing_odometry = step.odometry_after
                self.standing_turn_added = step.turn_after
                stopped = True
        if self.current is None and self.pending and tick >= self.first_start:
            step = self.pending.popleft()
            self.current = step
            self.current_start = tick
            self.current_end = tick + step.duration_ticks
            self.support_side = step.support_side
            started = exchanged = True
            stopped = False
        if exchanged:
            self._version += 1
        return _EVENTS[exchanged, started, stopped]

    def _commit(self, tick: int) -> None:
        """Commit the steps that start within the queue time: ``next_start - tick <= queue``.

        Walking, the tick the next one is due at (``next_start - queue``) is kept until the
        queue or its timing change (``_version``): the cycles before it return at once.
        """
        if not self.walking:  # (the standing timeline does not depend on first_start)
            self.first_start = tick + self.queue_ticks
        elif self._due_key == self._version and tick < self._due_tick:
            return
        while True:
            due = self.next_start() - self.queue_ticks
            if tick < due:
                if self.walking:
                    self._due_key, self._due_tick = self._version, due
                return
            step = self.planner.plan_real()
            if step is None:
                return
            self.pending.append(step)
            self._version += 1


_new_pose = tuple.__new__


def _blend_of(step: Footstep) -> tuple[float, ...]:
    """What :meth:`PhaseScheduler.progress` blends over ``step``.

    ``(x0, x1 - x0, y0, y1 - y0, yaw0, wrap(yaw1 - yaw0), turn0, turn1 - turn0, duration)``
    of the planned odometry before (0) and after (1) the step and of its ``turn_added``.
    """
    before, after = step.odometry_before, step.odometry_after
    return (before.x, after.x - before.x, before.y, after.y - before.y, before.yaw,
            wrap_angle(after.yaw - before.yaw), step.turn_before,
            step.turn_after - step.turn_before, step.duration_ticks)


def _shifted(pose: GroundPose, dx: float, dy: float) -> GroundPose:
    """``pose`` translated by ``(dx, dy)`` in the world frame, its yaw kept."""
    return GroundPose(pose.x + dx, pose.y + dy, pose.yaw)
