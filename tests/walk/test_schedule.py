"""Phase scheduler: queueing 0.5 s ahead, support exchanges, delayed exchanges (4.5, 5.4)."""

from __future__ import annotations

import itertools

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
