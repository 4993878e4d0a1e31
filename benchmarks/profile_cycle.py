"""Where a closed-loop control cycle spends its time: per stage, per simulator part, per function.

The walk is the one of ``naogait bench``'s closed-loop figures (thesis preset, seed 0, the
engine matched to it with every controller on, forward at 0.1 m/s). Five views:

- ``stages``: each engine stage's median, p99 and mean cost [us] over the cycles after the
  first second (each stage's ``update`` wrapped by a timer; the wrapping adds about 0.1 us
  per stage);
- ``exchange``: each stage's median cost [us] at the support exchanges (the cycles that set
  the tick's p99) and at the other cycles, and the difference;
- ``parts``: the simulator's parts of one cycle (sensor frame, engine tick, command, log,
  physics) [us], and the rest of :meth:`Simulation.run`'s loop;
- ``replay``: the walk's frames fed again to a new engine with no physics between its
  ticks: each stage's cost there, and the tick's live and replayed (what the physics'
  eviction of the caches costs);
- ``functions``: cProfile of the same walk, the functions with the largest own time (the
  profiler multiplies the cost of small Python calls, so read it for the ranking).

Usage::

    python benchmarks/profile_cycle.py [stages|exchange|parts|replay|functions] [--seconds 10]
        [--top 30]
"""

from __future__ import annotations

import argparse
import cProfile
import pstats
import time
from collections import defaultdict

import numpy as np

from naogait.engine import WalkEngine
from naogait.model import NaoModel
from naogait.sim import Simulation, walk_config_for
from naogait.sim import runner as sim_runner

COMMAND = (0.1, 0.0, 0.0)
#: Cycles of start-up (standing, the first steps) left out of the statistics.
SKIP = 100


def _walk() -> tuple[Simulation, WalkEngine]:
    model = NaoModel.default()
    engine = WalkEngine(model, walk_config_for("thesis"))
    return Simulation(model, preset="thesis", seed=0, period=engine.period), engine


def _table(samples: dict[str, list[float]]) -> None:
    total = 0.0
    print(f"{'':22s} {'median':>8s} {'p99':>8s} {'mean':>8s}   [us]")
    for name, values in samples.items():
        v = np.asarray(values[SKIP:]) * 1e6
        total += float(np.median(v))
        print(f"{name:22s} {np.median(v):8.1f} {np.percentile(v, 99):8.1f} {v.mean():8.1f}")
    print(f"{'sum of the medians':22s} {total:8.1f}")


def _timed_stages(engine: WalkEngine) -> dict[str, list[float]]:
    """Wrap each stage's ``update`` of ``engine`` by a timer; its samples [s] by stage."""
    samples: dict[str, list[float]] = defaultdict(list)

    def timed(update, name):
        out = samples[name]

        def run(record) -> None:
            t0 = time.perf_counter()
            update(record)
            out.append(time.perf_counter() - t0)

        return run

    engine._updates = tuple(timed(s.update, s.name) for s in engine.stages)
    return samples


def stages(seconds: float) -> None:
    """Each stage's cost."""
    sim, engine = _walk()
    samples = _timed_stages(engine)
    sim.run(engine, seconds, command=COMMAND)
    _table(samples)


def exchange(seconds: float) -> None:
    """Each stage's cost at the support exchanges and elsewhere."""
    sim, engine = _walk()
    samples = _timed_stages(engine)
    exchanged: list[bool] = []
    sim.run(engine, seconds, command=COMMAND,
            on_cycle=lambda *_: exchanged.append(engine.telemetry.exchanged))
    at = np.asarray(exchanged[SKIP:])
    print(f"{at.sum()} exchanges in {at.size} cycles")
    print(f"{'':22s} {'exchange':>9s} {'other':>8s} {'extra':>8s}   [us, medians]")
    totals = np.zeros(3)
    for name, values in samples.items():
        v = np.asarray(values[SKIP:]) * 1e6
        row = np.array((np.median(v[at]), np.median(v[~at]), 0.0))
        row[2] = row[0] - row[1]
        totals += row
        print(f"{name:22s} {row[0]:9.1f} {row[1]:8.1f} {row[2]:8.1f}")
    print(f"{'sum':22s} {totals[0]:9.1f} {totals[1]:8.1f} {totals[2]:8.1f}")


def parts(seconds: float) -> None:
    """The simulator's parts of a cycle."""
    sim, engine = _walk()
    samples: dict[str, list[float]] = defaultdict(list)

    def timed(fn, name):
        out = samples[name]

        def run(*args):
            t0 = time.perf_counter()
            value = fn(*args)
            out.append(time.perf_counter() - t0)
            return value

        return run

    sim.sensor_frame = timed(sim.sensor_frame, "sim.sensor_frame")
    engine.tick = timed(engine.tick, "engine.tick")
    sim.apply = timed(sim.apply, "sim.apply")
    sim.advance = timed(sim.advance, "sim.advance")
    record = sim_runner.RunLog.record
    sim_runner.RunLog.record = timed(record, "log.record")
    try:
        t0 = time.perf_counter()
        result = sim.run(engine, seconds, command=COMMAND)
        wall = time.perf_counter() - t0
    finally:
        sim_runner.RunLog.record = record
    _table(samples)
    cycles = len(samples["engine.tick"])
    timed_total = sum(sum(v) for v in samples.values())
    print(f"{'rest of the loop':22s} {(wall - timed_total) / cycles * 1e6:8.1f} (mean)")
    print(f"closed loop {result.duration / wall:.1f} x real time")


def replay(seconds: float) -> None:
    """The tick live and replayed: the walk's frames fed again to a new engine, no physics."""
    sim, engine = _walk()
    frames: list = []
    live: list[float] = []
    tick = engine.tick

    def recorded(frame):
        frames.append(frame)
        t0 = time.perf_counter()
        command = tick(frame)
        live.append(time.perf_counter() - t0)
        return command

    engine.tick = recorded
    sim.run(engine, seconds, command=COMMAND)
    replayed: list[float] = []
    for timed_stages in (False, True):  # the tick bare, then each stage timed
        again = WalkEngine(NaoModel.default(), walk_config_for("thesis"))
        again.command(*COMMAND)  # as the run gives it, before its first cycle
        samples = _timed_stages(again) if timed_stages else {}
        for frame in frames:
            t0 = time.perf_counter()
            again.tick(frame)
            if not timed_stages:
                replayed.append(time.perf_counter() - t0)
        if not np.array_equal(again.planned_positions, engine.planned_positions):
            raise RuntimeError("the replay did not retrace the walk")
    _table(samples)
    for name, values in (("tick, live", live), ("tick, replayed", replayed)):
        v = np.asarray(values[SKIP:]) * 1e6
        print(f"{name:22s} {np.median(v):8.1f} {np.percentile(v, 99):8.1f} {v.mean():8.1f}")


def functions(seconds: float, top: int) -> None:
    """cProfile of the walk."""
    sim, engine = _walk()
    profile = cProfile.Profile()
    profile.enable()
    sim.run(engine, seconds, command=COMMAND)
    profile.disable()
    pstats.Stats(profile).sort_stats("tottime").print_stats(top)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("view", nargs="?", default="stages",
                        choices=("stages", "exchange", "parts", "replay", "functions"))
    parser.add_argument("--seconds", type=float, default=10.0)
    parser.add_argument("--top", type=int, default=30)
    args = parser.parse_args()
    if args.view == "stages":
        stages(args.seconds)
    elif args.view == "exchange":
        exchange(args.seconds)
    elif args.view == "parts":
        parts(args.seconds)
    elif args.view == "replay":
        replay(args.seconds)
    else:
        functions(args.seconds, args.top)


if __name__ == "__main__":
    main()
