"""Speed of the simulation, single core (the thread count of MuJoCo is 1 by construction).

- ``sim_physics_step_us``: one MuJoCo step of the standing NAO (2.5 ms of simulated time).
- ``sim_advance_us``: one control period of physics (10 ms: four steps and the servo law).
- ``sim_sensor_frame_us``: one :meth:`Simulation.sensor_frame` through the reality gap
  (the foot contacts and :class:`~naogait.sim.sensor_path.SensorPath`, uncached).
- ``sim_physics_realtime_factor``: simulated time over wall time of :meth:`advance` alone,
  standing.

The closed loop, measured in one walk so that its figures compare on the same machine state
(thesis preset, seed 0, the engine matched to it with every controller on, forward at
0.1 m/s for 10 s, 4 s with ``--quick``; no fall on that seed):

- ``closed_loop_tick_us``: each :meth:`WalkEngine.tick` of that walk, fed the simulator's
  frames (median and p99 over the cycles after the first second's start-up).
- ``realtime_factor``: simulated time over wall time of the whole closed loop of
  :meth:`Simulation.run` (gap, sensor frame, engine, command, physics, logging).
- ``physics_realtime_factor``: simulated time over wall time of :meth:`advance` alone, the
  same walk's commands replayed into a second simulation of the same robot (the physics and
  the servo law of a walking robot, which cost more than standing: more contacts). The
  replay runs interleaved with the walk in chunks of :data:`REPLAY_CHUNK` cycles: after
  every chunk of the walk, its commands are replayed in one run of ``advance`` calls (the
  physics alone, in the cache state it has on its own), and that time is taken out of the
  closed loop's. Both figures so cover the same seconds of the machine's state: a host
  whose speed drifts by tens of percent within a minute, as shared ones do, moves both
  alike (measured one after the other, the fraction of one code spread 0.37-0.72 over an
  hour on such a host). The replay must retrace the walk; its final state is checked
  against the walk's.
- ``closed_loop_fraction_of_physics``: ``realtime_factor / physics_realtime_factor``, the
  share of the physics' own speed that the closed loop keeps.
- ``closed_loop_fell``: whether that walk fell (then the figures are of a shorter walk).
"""

from __future__ import annotations

import hashlib
import time

import mujoco
import numpy as np

from naogait.bench import stage, time_call_us
from naogait.model import NaoModel
from naogait.sim import HoldPose, Simulation


def _standing(preset: str = "thesis") -> Simulation:
    sim = Simulation(NaoModel.default(), preset=preset, seed=0)
    hold = HoldPose(period=sim.period)
    for _ in range(50):
        sim.apply(hold.tick(sim.sensor_frame()))
        sim.advance()
    return sim


@stage("sim_physics_step_us")
def physics_step(quick: bool) -> dict[str, float]:
    """One ``mj_step`` of the standing robot."""
    sim = _standing()
    m, d = sim.mj_model, sim.mj_data
    return time_call_us(lambda: mujoco.mj_step(m, d), 500 if quick else 5000)


@stage("sim_advance_us")
def advance(quick: bool) -> dict[str, float]:
    """One control period of physics with the servo law."""
    sim = _standing()
    return time_call_us(sim.advance, 200 if quick else 2000, warmup=20)


@stage("sim_sensor_frame_us")
def sensor_frame(quick: bool) -> dict[str, float]:
    """One sensor frame through the reality gap: contacts and sensor path, never cached."""
    sim = _standing()
    d, truth, path = sim.mj_data, sim.truth, sim.sensor_path

    def frame() -> None:
        path.read(d, truth.contacts(d), sim.time)

    return time_call_us(frame, 500 if quick else 5000)


@stage("sim_physics_realtime_factor")
def physics_realtime_factor(quick: bool) -> float:
    """Simulated / wall time of physics alone (``advance``), standing."""
    sim = _standing()
    n = 200 if quick else 1000
    t0 = time.perf_counter()
    for _ in range(n):
        sim.advance()
    return n * sim.period / (time.perf_counter() - t0)


#: Cycles of the walk between two replays of its commands (1 s): long enough that the
#: replayed physics runs as it does alone, short against the host's drift.
REPLAY_CHUNK = 100


class _TimedEngine:
    """An engine that times each of its ticks and replays its commands into ``replay``.

    Every :data:`REPLAY_CHUNK` ticks the commands since the last replay are applied to
    ``replay`` and simulated there (:meth:`flush`); ``physics`` sums the wall time of the
    replay's ``advance`` calls, ``outside`` the time the replays took from the closed loop.
    """

    def __init__(self, engine, replay: Simulation) -> None:
        self.engine = engine
        self.replay = replay
        self.samples: list[float] = []
        self.pending: list = []
        self.physics = 0.0
        self.outside = 0.0
        self.cycles = 0

    def __getattr__(self, name: str):
        return getattr(self.engine, name)

    def tick(self, frame):
        t0 = time.perf_counter()
        command = self.engine.tick(frame)
        t1 = time.perf_counter()
        self.samples.append(t1 - t0)
        self.pending.append(command)
        if len(self.pending) >= REPLAY_CHUNK:
            self.flush()
            self.outside += time.perf_counter() - t1
        return command

    def flush(self) -> None:
        """Replay the pending commands (the physics alone, timed)."""
        replay, clock = self.replay, time.perf_counter
        for command in self.pending:
            replay.apply(command)
            t0 = clock()
            replay.advance()
            self.physics += clock() - t0
        self.cycles += len(self.pending)
        self.pending.clear()


def closed_loop(quick: bool) -> dict[str, object]:
    """The closed-loop walk and its interleaved physics replay (see the module docstring)."""
    from naogait.engine import WalkEngine
    from naogait.sim import walk_config_for

    model = NaoModel.default()
    walk_engine = WalkEngine(model, walk_config_for("thesis"))
    replay = Simulation(model, preset="thesis", seed=0, period=walk_engine.period)
    replay.reset(walk_engine.stance)
    engine = _TimedEngine(walk_engine, replay)
    sim = Simulation(model, preset="thesis", seed=0, period=engine.period)
    duration = 4.0 if quick else 10.0
    t0 = time.perf_counter()
    result = sim.run(engine, duration, command=(0.1, 0.0, 0.0), stop_after_fall=duration)
    loop_wall = time.perf_counter() - t0 - engine.outside
    engine.flush()  # the last chunk's commands
    final = sim.mj_data.qpos.copy()
    if not np.array_equal(replay.mj_data.qpos, final):
        raise RuntimeError("the physics replay did not retrace the closed-loop walk")
    ticks = np.array(engine.samples[round(1.0 / engine.period):]) * 1e6
    loop_rtf = result.duration / loop_wall
    physics_rtf = engine.cycles * replay.period / engine.physics
    return {"closed_loop_tick_us": {"median": float(np.median(ticks)),
                                    "p99": float(np.percentile(ticks, 99))},
            "realtime_factor": loop_rtf, "physics_realtime_factor": physics_rtf,
            "closed_loop_fraction_of_physics": loop_rtf / physics_rtf,
            "closed_loop_fell": result.fell,
            "final_state": hashlib.sha256(final.tobytes()).hexdigest()}  # fmt: skip


_CLOSED_LOOP: dict[bool, dict[str, object]] = {}


def _closed_loop_key(key: str):
    """A benchmark stage reading ``key`` of the (once per run) closed-loop measurement."""

    def measure(quick: bool) -> object:
        if quick not in _CLOSED_LOOP:
            _CLOSED_LOOP[quick] = closed_loop(quick)
        return _CLOSED_LOOP[quick][key]

    return measure


for _key in ("closed_loop_tick_us", "realtime_factor", "physics_realtime_factor",
             "closed_loop_fraction_of_physics", "closed_loop_fell"):
    stage(_key)(_closed_loop_key(_key))
