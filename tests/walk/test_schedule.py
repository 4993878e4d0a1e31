"""Phase scheduler: queueing 0.5 s ahead, support exchanges, delayed exchanges (4.5, 5.4)."""

from __future__ import annotations

import itertools

import pytest

from naogait.walk import FootstepPlanner, PhaseScheduler, WalkCommand


def _scheduler(limits, footstep_config, queue_ticks=50):
    planner = FootstepPlanner(limits, footstep_config, 0.01)
    return planner, PhaseScheduler(planner, queue_ticks)


def _run(sched, ticks, start=1):
    events = []
    for tick in range(start, start + ticks):
        events.append((tick, sched.advance(tick), sched.current))
    return events


def test_steps_are_committed_queue_time_ahead(limits, footstep_config) -> None:
    planner, sched = _scheduler(limits, footstep_config)
    _run(sched, 10)
    assert not sched.walking  # no command: stands
    planner.set_command(WalkCommand(0.1, 0.0, 0.0))
    events = _run(sched, 300, start=11)
    starts = [tick for tick, ev, _ in events if ev.started]
    assert starts[0] == 11 + 50  # the first step starts the queue time after the command
    assert all(b - a == 25 for a, b in itertools.pairwise(starts))
    # at every tick, the committed steps start at most queue_ticks ahead
    for tick in range(311, 400):
        sched.advance(tick)
        assert sched.next_start() - sched.planner.duration_ticks - tick <= 50


def test_exchange_swaps_support_and_lands_the_foot(limits, footstep_config) -> None:
    planner, sched = _scheduler(limits, footstep_config)
    planner.set_command(WalkCommand(0.1, 0.0, 0.2))
    events = []
    for tick in range(1, 201):
        ev = sched.advance(tick)
        events.append((tick, ev, sched.current))
        if sched.current is not None:  # the support is the running step's support foot
            assert sched.support_side == sched.current.support_side
            assert sched.feet[sched.support_side] == sched.current.support
    started = [step for _, ev, step in events if ev.started]
    for a, b in itertools.pairwise(started):
        assert b.support == a.target  # the landed foot supports the next step
        assert b.support_side == a.swing_side


def test_delay_exchange_extends_the_step_by_one_cycle(limits, footstep_config) -> None:
    planner, sched = _scheduler(limits, footstep_config)
    planner.set_command(WalkCommand(0.1, 0.0, 0.0))
    assert not sched.delay_exchange()  # standing: nothing to delay
    events = _run(sched, 100)
    starts = [tick for tick, ev, _ in events if ev.started]
    first = starts[-1]
    before = [seg.start_tick for seg in sched.timeline(100)]
    assert sched.delay_exchange() and sched.delay_exchange()
    after = [seg.start_tick for seg in sched.timeline(100)]
    # the ZMP timeline: the current support holds two cycles longer, all later jumps move
    assert after[0] == before[0] == first
    assert [b + 2 for b in before[1:]] == after[1:]
    events = _run(sched, 60, start=101)
    later = [tick for tick, ev, _ in events if ev.started]
    assert later[0] == first + 25 + 2  # two cycles later
    assert later[1] == later[0] + 25  # the queue behind moved with it


def test_adjust_current_moves_the_landing_and_the_plan_after_it(limits, footstep_config) -> None:
    """The running step lands at the new point; every later step and the planner's state
    move by the same displacement, the support foot stays; the chain of supports holds."""
    from naogait.walk.ground import GroundPose

    planner, sched = _scheduler(limits, footstep_config)
    planner.set_command(WalkCommand(0.1, 0.0, 0.1))
    _run(sched, 130)
    step = sched.current
    assert step is not None and len(sched.pending) >= 1
    pending_before = list(sched.pending)
    support_before = sched.feet[sched.support_side]
    state_before = planner.state
    dx, dy = 0.012, -0.02
    assert sched.adjust_current(GroundPose(step.target.x + dx, step.target.y + dy, 9.0))
    moved = sched.current
    assert (moved.target.x, moved.target.y) == (step.target.x + dx, step.target.y + dy)
    assert moved.target.yaw == step.target.yaw  # the yaw is kept
    assert sched.feet[sched.support_side] == support_before
    for old, new in zip(pending_before, sched.pending, strict=True):
        for name in ("target", "support", "odometry_before", "odometry_after"):
            a, b = getattr(old, name), getattr(new, name)
            assert (b.x - a.x, b.y - a.y, b.yaw) == pytest.approx((dx, dy, a.yaw))
    assert sched.pending[0].start == support_before  # the support foot has not moved
    assert sched.pending[0].support == moved.target
    assert planner.state.odometry.x == pytest.approx(state_before.odometry.x + dx)
    # walking on: each step's support is the previous step's landing
    started = [ev_step for _, ev, ev_step in _run(sched, 200, start=131) if ev.started]
    for a, b in itertools.pairwise([moved, *started]):
        assert b.support == a.target
    _, sched2 = _scheduler(limits, footstep_config)
    assert not sched2.adjust_current(GroundPose(0.0, 0.0, 0.0))  # standing: nothing to move
