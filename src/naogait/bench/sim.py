"""Speed of the simulation, single core (the thread count of MuJoCo is 1 by construction).

- ``sim_physics_step_us``: one MuJoCo step of the standing NAO (2.5 ms of simulated time).
- ``sim_advance_us``: one control period of physics (10 ms: four steps and the servo law).
- ``sim_sensor_frame_us``: one :meth:`Simulation.sensor_frame` through the reality gap
  (the foot contacts and :class:`~naogait.sim.sensor_path.SensorPath`, uncached).
- ``sim_physics_realtime_factor``: simulated time over wall time of :meth:`advance` alone.
- ``realtime_factor``: simulated time over wall time of the closed loop of
  :meth:`Simulation.run` (thesis preset: gap, sensor frame, ``WalkEngine.tick``, command,
  physics, logging) walking forward at 0.1 m/s for 4 s (2 s with ``--quick``), before the
  current gait's first fall in that preset. Target at least 10.
"""

from __future__ import annotations

import time

import mujoco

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


@stage("realtime_factor")
def realtime_factor(quick: bool) -> float:
    """Simulated / wall time of the closed loop: engine + physics + gap + logging."""
    from naogait.engine import WalkEngine

    model = NaoModel.default()
    engine = WalkEngine(model)
    sim = Simulation(model, preset="thesis", seed=0, period=engine.period)
    duration = 2.0 if quick else 4.0
    t0 = time.perf_counter()
    result = sim.run(engine, duration, command=(0.1, 0.0, 0.0), stop_after_fall=duration)
    return result.duration / (time.perf_counter() - t0)
