"""A run cycle by cycle (``Simulation.start_run``) and its copies part-way.

The reference is the whole run from the start (``Simulation.run``): a copy taken part-way,
with a disturbance added at the copy, must go on bit for bit as that run does: every log
column, every event, the engine's telemetry read each cycle, the fall.
"""

from __future__ import annotations

import numpy as np
import pytest
from sim_helpers import MODEL

from naogait.engine import WalkEngine
from naogait.errors import InvalidInput
from naogait.sim import PendulumBall, Push, Simulation, walk_config_for

COMMAND = [(0.0, None), (0.5, (0.1, 0.0, 0.0))]
DURATION = 3.0


class TiltReader:
    """A per-cycle callback object that reads the engine (copied with the run)."""

    def __init__(self, engine: WalkEngine) -> None:
        self.engine = engine
        self.tilt: list[tuple[float, float]] = []

    def __call__(self, sim, frame, cmd) -> None:
        tilt = self.engine.telemetry.sole_tilt
        self.tilt.append((float(tilt[0]), float(tilt[1])))


def new_run(disturbances=(), seed: int = 4):
    sim = Simulation(MODEL, preset="thesis", seed=seed)
    engine = WalkEngine(MODEL, walk_config_for("thesis"))
    reader = TiltReader(engine)
    return sim.start_run(engine, DURATION, command=COMMAND, disturbances=disturbances,
                         on_cycle=reader, stop_after_fall=0.3)  # fmt: skip


def from_start(disturbances=()):
    run = new_run(disturbances)
    run.run_until()
    return run.finish(), run.on_cycle.tilt


def assert_same(result, tilt, reference) -> None:
    ref_result, ref_tilt = reference
    assert set(result.log) == set(ref_result.log)
    for key, values in ref_result.log.items():
        assert np.array_equal(result.log[key], values, equal_nan=True), key
    assert [(e.time, e.kind, e.detail) for e in result.events] == \
        [(e.time, e.kind, e.detail) for e in ref_result.events]
    assert tilt == ref_tilt
    assert (result.fell, result.fall_time) == (ref_result.fall_time is not None,
                                               ref_result.fall_time)  # fmt: skip


def test_copies_part_way_go_on_as_runs_from_the_start() -> None:
    run = new_run()
    run.run_until(1.5)
    assert run.k == 150 and not run.ended
    pushes = (Push(1.5, 1.2, 1.57), Push(1.5, 4.0, 0.0))  # a survived one and a fall
    for push in pushes:
        copy = run.snapshot()
        assert copy.sim is not run.sim and copy.engine is not run.engine
        assert copy.on_cycle is not run.on_cycle and copy.on_cycle.engine is copy.engine
        copy.add_disturbance(push)
        copy.run_until()
        reference = from_start([push])
        assert_same(copy.finish(), copy.on_cycle.tilt, reference)
    fell = [from_start([p])[0].fell for p in pushes]
    assert fell == [False, True]  # both outcomes were compared
    run.run_until()  # the original, after its copies ran, is unchanged
    assert_same(run.finish(), run.on_cycle.tilt, from_start())


def test_a_copy_with_the_ball_in_flight_goes_on_as_the_run() -> None:
    ball = PendulumBall(0.8, side="back", energy=1.89)
    run = new_run([ball])
    run.run_until(1.6)  # released at 0.8 s, about to hit
    copy = run.snapshot()
    copy.run_until()
    result = copy.finish()
    assert any(e.kind == "ball_impact" for e in result.events)
    assert_same(result, copy.on_cycle.tilt, from_start([ball]))


def test_run_until_stops_before_the_cycle_at_the_time_and_at_the_end() -> None:
    run = new_run()
    run.run_until(0.25)
    assert run.k == 25 and run.sim.time == pytest.approx(0.25)
    run.run_until(0.1)  # already past: nothing
    assert run.k == 25
    run.run_until(10.0)
    assert run.ended and run.k == round(DURATION / 0.01)
    assert not run.step()
    assert run.finish().log["time"].size == run.k


def test_bad_use_is_refused(tmp_path) -> None:
    run = new_run()
    with pytest.raises(InvalidInput, match="Push, PendulumBall or TiltRelease"):
        run.add_disturbance("push")
    run.run_until()
    with pytest.raises(InvalidInput, match="ended"):
        run.add_disturbance(Push(2.0, 1.0, 0.0))
    sim = Simulation(MODEL, preset="ideal", seed=0)
    engine = WalkEngine(MODEL)
    shown = sim.start_run(engine, 0.2, progress=True)
    with pytest.raises(InvalidInput, match="progress bar"):
        shown.snapshot()
    shown.close()
    with pytest.raises(InvalidInput, match="duration"):
        sim.start_run(engine, -1.0)
