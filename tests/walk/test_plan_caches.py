"""The planner's and the scheduler's caches give what a fresh computation gives, bit for bit.

``FootstepPlanner.artificial`` keeps its cached steps after a real step was committed from
them; ``PhaseScheduler.committed`` is cached until the committed steps or the plan change.
"""

from __future__ import annotations

from dataclasses import FrozenInstanceError, replace

import numpy as np
import pytest

from naogait.walk import FootstepPlanner, PhaseScheduler, WalkCommand
from naogait.walk.footsteps import _as_artificial, replaced
from naogait.walk.schedule import CommittedPlan


def _fresh_artificial(planner: FootstepPlanner, count: int):
    """The artificial steps of a planner with no cache, in the same state."""
    fresh = FootstepPlanner(planner.limits, planner.config, 0.01)
    fresh.state, fresh.command = planner.state, planner.command
    fresh.turn_correction, fresh.footsteps = planner.turn_correction, planner.footsteps
    fresh.closing, fresh.held = planner.closing, planner.held
    return fresh.artificial(count)


def _fresh_committed(sched: PhaseScheduler) -> CommittedPlan:
    sched._committed_key = None
    return sched.committed()


def test_artificial_steps_and_committed_plan_match_a_fresh_computation(
        limits, footstep_config) -> None:
    planner = FootstepPlanner(limits, footstep_config, 0.01)
    sched = PhaseScheduler(planner, 50)
    rng = np.random.default_rng(7)
    commands = [WalkCommand(0.1, 0.0, 0.0), WalkCommand(0.05, 0.03, 0.2),
                WalkCommand(-0.04, -0.02, -0.3), None, WalkCommand(0.08, 0.0, 0.1)]
    planner.set_command(commands[0])
    for tick in range(1, 900):
        if tick % 150 == 0:
            planner.set_command(commands[(tick // 150) % len(commands)])
        if tick % 97 == 0:
            planner.set_turn_correction(float(rng.uniform(-0.2, 0.2)))
        sched.advance(tick)
        if tick % 41 == 0 and sched.current is not None:
            target = sched.current.target
            sched.adjust_current(target._replace(x=target.x + 0.003))
        timeline = sched.timeline(100)
        cached = planner.artificial(6)
        fresh = _fresh_artificial(planner, 6)
        assert repr(cached) == repr(fresh)  # bit for bit, the signs of zeros included
        assert cached == fresh
        assert repr(sched.committed()) == repr(_fresh_committed(sched))
        key = sched._timeline_key
        sched._timeline_key = None
        assert repr(sched.timeline(100)) == repr(timeline)
        sched._timeline_key = key


def test_as_artificial_equals_replace(limits, footstep_config) -> None:
    planner = FootstepPlanner(limits, footstep_config, 0.01)
    planner.set_command(WalkCommand(0.1, 0.02, 0.1))
    step = planner.plan_real()
    assert step is not None
    copy = _as_artificial(step)
    assert copy == replace(step, artificial=True)
    assert copy.artificial and not step.artificial


def test_deferred_committed_plan_computes_its_stop_on_first_read(limits,
                                                                 footstep_config) -> None:
    planner = FootstepPlanner(limits, footstep_config, 0.01)
    planner.set_command(WalkCommand(0.1, 0.0, 0.2))
    for _ in range(3):
        planner.plan_real()
    state = planner.state
    calls = []

    def stopping():
        calls.append(1)
        return planner.stopping_state(state)

    plan = CommittedPlan.deferred(state.odometry, state.odometry, stopping, False, 0.1,
                                  state.turn_added)
    planner.plan_real()  # the planner moves on: the plan keeps its own state
    assert not calls
    stop = planner.stopping_state(state)
    eager = CommittedPlan(state.odometry, state.odometry, stop.odometry, False, 0.1,
                          state.turn_added, stop.turn_added)
    assert plan == eager and hash(plan) == hash(eager) and repr(plan) == repr(eager)
    assert plan.stop == stop.odometry and plan.stop_turn == stop.turn_added
    assert len(calls) == 1  # computed once
    with pytest.raises(FrozenInstanceError):
        plan.end = stop.odometry  # type: ignore[misc]


def test_progress_is_phase_odometry_and_turn(limits, footstep_config) -> None:
    planner = FootstepPlanner(limits, footstep_config, 0.01)
    sched = PhaseScheduler(planner, 50)
    planner.set_command(WalkCommand(0.08, 0.02, 0.3))
    planner.set_turn_correction(0.1)
    for tick in range(1, 300):
        sched.advance(tick)
        if tick % 50 == 3:
            sched.delay_exchange()
        phase, odometry, turn = sched.progress(tick)
        assert phase == sched.phase(tick)
        assert repr(odometry) == repr(sched.odometry(tick))
        assert repr(turn) == repr(sched.turn_added(tick))


def test_replaced_equals_dataclasses_replace(limits, footstep_config) -> None:
    planner = FootstepPlanner(limits, footstep_config, 0.01)
    planner.set_command(WalkCommand(0.1, 0.02, 0.1))
    step = planner.plan_real()
    state = planner.state
    assert step is not None
    moved = step.target._replace(x=step.target.x + 0.01)
    for obj, changes in ((step, {"target": moved, "final": True}),
                         (state, {"odometry": moved, "walking": False}), (step, {})):
        fast, plain = replaced(obj, **changes), replace(obj, **changes)
        assert type(fast) is type(plain) and fast == plain and repr(fast) == repr(plain)
        assert hash(fast) == hash(plain) and fast is not obj
