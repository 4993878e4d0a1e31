"""The soak: hours of random walking, pushes and pendulum balls, with falls reset and counted.

A soak of ``hours`` simulated hours is cut into chunks of :attr:`SoakConfig.chunk_duration`
(the last one shorter); chunk ``i`` draws everything from ``SeedSequence(seed,
spawn_key=(i,))``: its simulated robot (the plant's seed: model error, calibration, noise),
its commands and its disturbances. The chunks do not depend on one another or on how many
run at once, so a soak gives the same events with any number of worker processes
(``naogait soak --jobs``, :mod:`naogait.cli.soak`, runs them on the experiments' executors
and merges them with :func:`summarize_chunks`). In a chunk (:func:`soak_chunk`), cycle by
cycle on the plant's low-level interface (as :meth:`naogait.sim.Simulation.run`, without its
per-cycle log):

- a new walk command every 2-10 s (uniform), drawn uniformly over the volume of the engine's
  command ellipsoid (:class:`~naogait.walk.command.CommandLimits`), or, with probability
  ``stand_probability``, a stand;
- pushes on the torso arriving as a Poisson process (``push_rate``), 0.5-2 N s (uniform)
  over 0.1 s, in a uniformly random horizontal direction;
- now and then (Poisson, ``ball_rate``) the thesis' pendulum ball (1.89 J) from a random side;
- after a fall (the plant's detection), ``after_fall`` more seconds (the engine's fall
  handling runs), then the fall is logged and robot and engine are reset (at the origin,
  standing; ``settle`` seconds of standing before the next command, as at the start);
- an exception anywhere in a cycle is logged as a crash, and the chunk goes on from a reset.

Counted at the simulator's boundary, on the commands the engine sends: non-finite commands,
and commands outside the model's joint limits (``NaoIndex.lower``/``upper`` with the slack
``naogait.command_safety.LIMIT_TOLERANCE``; RHipYawPitch, driven by LHipYawPitch, need only
be finite) or with a stiffness outside [0, 1]. Every ``engine.tick`` is timed
(``time.perf_counter_ns``). The distance is the torso's horizontal path sampled once a
simulated second, falls excluded.
Memory is the resident set (``/proc/self/statm``, else ``resource.getrusage``'s peak).
"""

from __future__ import annotations

import math
import os
import resource
import time
import traceback
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from naogait.errors import InvalidInput
from naogait.model.joints import JOINT_INDEX

#: Sides the pendulum ball may hit (:class:`~naogait.sim.disturbances.PendulumBall`).
_BALL_SIDES = ("back", "front", "left", "right")


@dataclass(frozen=True)
class SoakConfig:
    """What a soak does; every rate and range with its reason.

    Attributes:
        preset: Reality gap of the simulation (``"ideal"``, ``"thesis"``, ``"harsh"``).
        command_interval: Shortest and longest time between two walk commands [s]; 2-10 s:
            long enough to reach the commanded speed (the gait ramps within a few steps),
            short enough that an hour sees some 700 commands.
        stand_probability: Probability that a new command is a stand [-]; 0.1, so that walk
            starts from standing are exercised too.
        push_rate: Mean arrival rate of pushes [1/s]; 1/30: some 120 pushes an hour, rare
            enough that most land on a robot walking steadily.
        push_impulse: Smallest and largest push impulse [N s]; 0.5-2 N s, the range of the
            thesis' push experiments (6.3.2.1).
        push_duration: Time the push impulse is spread over [s]; 0.1 s, a hand push.
        ball_rate: Mean arrival rate of the pendulum ball [1/s]; 1/180: some 20 balls an hour.
        ball_energy: Energy of the ball at release [J]; 1.89 J, the thesis' (6.3.2.2).
        after_fall: Time simulated after a fall before the reset [s]; 1 s lets the engine
            detect it and crouch.
        settle: Standing time after a reset before the first command and disturbance [s];
            2 s: the robot set down settles into its stance (about 0.5 s) and the attitude
            estimate starts from a still robot, as after an operator stands the robot up.
        chunk_duration: Simulated time of one chunk [s]; 120 s: a bar that moves every
            chunk, and one chunk (about 20 s of CPU) is the unit that runs in parallel.
        distance_sample: Period of the torso position samples of the distance [s]; 1 s
            (two steps), so that the lateral sway of each step does not add to the path.
    """

    preset: str = "thesis"
    command_interval: tuple[float, float] = (2.0, 10.0)
    stand_probability: float = 0.1
    push_rate: float = 1.0 / 30.0
    push_impulse: tuple[float, float] = (0.5, 2.0)
    push_duration: float = 0.1
    ball_rate: float = 1.0 / 180.0
    ball_energy: float = 1.89
    after_fall: float = 1.0
    settle: float = 2.0
    chunk_duration: float = 120.0
    distance_sample: float = 1.0

    def __post_init__(self) -> None:
        from naogait.sim.gap import PRESETS

        if self.preset not in PRESETS:
            raise InvalidInput(f"SoakConfig.preset must be one of {sorted(PRESETS)}, "
                               f"got {self.preset!r}")
        for name in ("command_interval", "push_impulse"):
            lo, hi = getattr(self, name)
            if not (math.isfinite(lo) and math.isfinite(hi) and 0.0 < lo <= hi):
                raise InvalidInput(f"SoakConfig.{name} must be (low, high) with "
                                   f"0 < low <= high, got {(lo, hi)!r}")
        if not 0.0 <= self.stand_probability <= 1.0:
            raise InvalidInput(f"SoakConfig.stand_probability must be in [0, 1], "
                               f"got {self.stand_probability!r}")
        for name in ("push_rate", "ball_rate"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                raise InvalidInput(f"SoakConfig.{name} must be a rate >= 0 [1/s], "
                                   f"got {value!r}")
        if not (math.isfinite(self.settle) and self.settle >= 0.0):
            raise InvalidInput(f"SoakConfig.settle must be a time >= 0 [s], got {self.settle!r}")
        for name in ("push_duration", "ball_energy", "after_fall", "chunk_duration",
                     "distance_sample"):  # fmt: skip
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise InvalidInput(f"SoakConfig.{name} must be a positive number, "
                                   f"got {value!r}")


@dataclass(frozen=True)
class ChunkSpec:
    """One chunk of a soak: soak seed, chunk index, simulated time [s], configuration."""

    seed: int
    index: int
    duration: float
    config: SoakConfig


def chunk_specs(hours: float, seed: int, config: SoakConfig) -> list[ChunkSpec]:
    """The chunks of a soak of ``hours`` simulated hours (module docstring).

    Raises:
        InvalidInput: ``hours`` not positive and finite, or a negative or non-integer seed.
    """
    if isinstance(hours, bool) or not isinstance(hours, int | float) or \
            not math.isfinite(hours) or hours <= 0.0:
        raise InvalidInput(f"hours must be a positive number of simulated hours, got {hours!r}")
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
        raise InvalidInput(f"seed must be an integer >= 0, got {seed!r}")
    total = hours * 3600.0
    n = max(1, math.ceil(total / config.chunk_duration - 1e-9))
    return [ChunkSpec(int(seed), i, min(config.chunk_duration, total - i * config.chunk_duration),
                      config) for i in range(n)]  # fmt: skip


def rss_kb() -> float:
    """Resident set size of this process [KiB] (``/proc/self/statm``; else peak RSS)."""
    try:
        with open("/proc/self/statm") as f:
            pages = int(f.read().split()[1])
        return pages * os.sysconf("SC_PAGE_SIZE") / 1024.0
    except (OSError, ValueError, IndexError):
        return float(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)


def random_command(rng: np.random.Generator, limits: Any) -> tuple[float, float, float]:
    """A command uniform over the volume of the command ellipsoid (rejection sampling).

    Args:
        rng: The generator.
        limits: :class:`~naogait.walk.command.CommandLimits` (forward, backward, sideways,
            turn) [m/s, m/s, m/s, rad/s].
    """
    while True:
        vx = rng.uniform(-limits.backward, limits.forward)
        vy = rng.uniform(-limits.sideways, limits.sideways)
        vt = rng.uniform(-limits.turn, limits.turn)
        x_max = limits.forward if vx >= 0.0 else limits.backward
        if (vx / x_max) ** 2 + (vy / limits.sideways) ** 2 + (vt / limits.turn) ** 2 <= 1.0:
            return float(vx), float(vy), float(vt)


class _Chunk:
    """The state of one running chunk (see :func:`soak_chunk`)."""

    def __init__(self, spec: ChunkSpec) -> None:
        from naogait.command_safety import LIMIT_TOLERANCE
        from naogait.engine import WalkConfig, WalkEngine
        from naogait.model import NaoModel
        from naogait.sim.engine_match import walk_config_for
        from naogait.sim.runner import Simulation

        self.spec = spec
        cfg = spec.config
        ss = np.random.SeedSequence(spec.seed, spawn_key=(spec.index,))
        self.sim_seed = int(ss.generate_state(1)[0])
        self.rng = np.random.default_rng(ss)
        model = NaoModel.default()
        self.engine = WalkEngine(model, walk_config_for(cfg.preset, WalkConfig()))
        self.sim = Simulation(model, preset=cfg.preset, seed=self.sim_seed,
                              period=self.engine.period)
        ix = self.sim.index
        self.low = ix.lower - LIMIT_TOLERANCE
        self.high = ix.upper + LIMIT_TOLERANCE
        hyp = JOINT_INDEX["RHipYawPitch"]
        self.low[hyp], self.high[hyp] = -np.inf, np.inf
        self.limits = self.engine.command_limits
        self.events: list[list[Any]] = []
        self.crashes: list[dict[str, Any]] = []
        self.falls = 0
        self.nonfinite = 0
        self.violations = 0
        self.distance = 0.0
        self.offset = 0.0  # chunk time at the start of the segment [s]

    def start_segment(self) -> None:
        """Reset robot and engine; draw the first command and the next arrivals."""
        sim, engine, rng, cfg = self.sim, self.engine, self.rng, self.spec.config
        sim.reset(engine.stance)
        engine.reset()
        self.disturbances: list[Any] = []
        self.next_command = cfg.settle
        self.next_push = cfg.settle + (rng.exponential(1.0 / cfg.push_rate) if cfg.push_rate
                                       else math.inf)  # fmt: skip
        self.next_ball = cfg.settle + (rng.exponential(1.0 / cfg.ball_rate) if cfg.ball_rate
                                       else math.inf)  # fmt: skip
        self.last_sample = sim.mj_data.xpos[sim.index.torso_body][:2].copy()
        self.next_sample = cfg.distance_sample

    def end_segment(self) -> None:
        """Keep the segment's events (in chunk time) and move the clock on."""
        for e in self.sim.events:
            self.events.append([round(self.offset + e.time, 6), e.kind, e.detail])
        self.offset += self.sim.time

    def cycle(self, ticks: list[int]) -> None:
        """One control cycle of the soak (module docstring)."""
        from naogait.sim.disturbances import PendulumBall, Push

        sim, engine, rng, cfg = self.sim, self.engine, self.rng, self.spec.config
        t = sim.time
        if t >= self.next_command - 1e-9:
            if rng.random() < cfg.stand_probability:
                engine.stand()
                sim.record_event("command", "stand")
            else:
                vx, vy, vt = random_command(rng, self.limits)
                engine.command(vx, vy, vt)
                sim.record_event("command", f"vx={vx:.3g} vy={vy:.3g} vtheta={vt:.3g}")
            self.next_command = t + rng.uniform(*cfg.command_interval)
        if t >= self.next_push - 1e-9:
            self.disturbances.append(Push(time=t, impulse=rng.uniform(*cfg.push_impulse),
                                          direction=rng.uniform(-math.pi, math.pi),
                                          duration=cfg.push_duration))  # fmt: skip
            self.next_push = t + rng.exponential(1.0 / cfg.push_rate)
        if t >= self.next_ball - 1e-9:
            ball = PendulumBall(time=t, side=_BALL_SIDES[int(rng.integers(4))],
                                energy=cfg.ball_energy)  # fmt: skip
            ball.start(sim)
            self.disturbances.append(ball)
            self.next_ball = t + rng.exponential(1.0 / cfg.ball_rate)
        for dist in self.disturbances:
            dist.before_cycle(sim)
        frame = sim.sensor_frame()
        t0 = time.perf_counter_ns()
        cmd = engine.tick(frame)
        ticks.append(time.perf_counter_ns() - t0)
        pos, stiff = cmd.positions, cmd.stiffness
        if not (np.all(np.isfinite(pos)) and np.all(np.isfinite(stiff))):
            self.nonfinite += 1
        elif not (np.all((pos >= self.low) & (pos <= self.high))
                  and np.all((stiff >= 0.0) & (stiff <= 1.0))):  # fmt: skip
            self.violations += 1
        sim.apply(cmd)
        sim.advance()
        for dist in self.disturbances:
            dist.after_cycle(sim)
        # A push is over after its window; a ball is left to swing (or caught) after 30 s.
        now = sim.time
        self.disturbances = [d for d in self.disturbances if now < d.time + (
            d.duration if isinstance(d, Push) else 30.0) + sim.period]
        if not sim.fallen and now >= self.next_sample - 1e-9:
            pos_xy = sim.mj_data.xpos[sim.index.torso_body][:2]
            self.distance += float(np.hypot(*(pos_xy - self.last_sample)))
            self.last_sample = pos_xy.copy()
            self.next_sample += cfg.distance_sample


def soak_chunk(spec: ChunkSpec) -> dict[str, Any]:
    """Run one chunk (module docstring); a plain dict for the executors.

    Returns:
        ``index``, ``seed`` (the soak's), ``sim_seed`` (the plant's), ``sim_time`` [s],
        ``cycles``, ``falls``, ``crashes`` (list of ``{"time", "type", "message", "where"}``),
        ``nonfinite_commands``, ``limit_violations``, ``distance_m``, ``events`` (``[time [s],
        kind, detail]`` in chunk time), ``tick_ns`` (int64 array, one per cycle), ``pid``,
        ``rss_warm_kb`` (after the first 10 s), ``rss_end_kb``, ``wall_time_s``.
    """
    started = time.perf_counter()
    chunk = _Chunk(spec)
    sim = chunk.sim
    cfg = spec.config
    n = max(1, round(spec.duration / sim.period))
    warm_cycle = min(n, round(10.0 / sim.period))
    ticks: list[int] = []
    rss_warm = rss_kb()
    chunk.start_segment()
    for k in range(n):
        try:
            chunk.cycle(ticks)
            fall = sim.fall_time
            if fall is not None and sim.time >= fall + cfg.after_fall - 1e-9:
                chunk.falls += 1
                chunk.end_segment()
                chunk.start_segment()
        except Exception as exc:  # a soak counts every exception and goes on
            where = traceback.extract_tb(exc.__traceback__)[-1]
            chunk.crashes.append({"time": round(chunk.offset + sim.time, 6),
                                  "type": type(exc).__name__, "message": str(exc),
                                  "where": f"{where.filename}:{where.lineno}"})  # fmt: skip
            chunk.end_segment()
            chunk.start_segment()
        if k + 1 == warm_cycle:
            rss_warm = rss_kb()
    chunk.end_segment()
    return {
        "index": spec.index, "seed": spec.seed, "sim_seed": chunk.sim_seed,
        "sim_time": round(chunk.offset, 6), "cycles": n, "falls": chunk.falls,
        "crashes": chunk.crashes, "nonfinite_commands": chunk.nonfinite,
        "limit_violations": chunk.violations, "distance_m": chunk.distance,
        "events": chunk.events, "tick_ns": np.asarray(ticks, dtype=np.int64),
        "pid": os.getpid(), "rss_warm_kb": rss_warm, "rss_end_kb": rss_kb(),
        "wall_time_s": time.perf_counter() - started,
    }  # fmt: skip


@dataclass
class SoakReport:
    """The outcome of a soak (:func:`summarize_chunks`).

    Attributes:
        summary: The JSON summary (``sim_hours``, ``falls``, ``falls_per_hour``,
            ``distance_m``, ``crashes``, ``nonfinite_commands``, ``limit_violations``,
            ``tick_us`` (``p50``, ``p99``, ``max``), ``rss_growth_mb``, ``wall_time_s``, ...).
        chunks: Each chunk's result (:func:`soak_chunk`) without its tick times, in order.
        crashes: Every crash (in a cycle, or a chunk that failed as a whole).
    """

    summary: dict[str, Any]
    chunks: list[dict[str, Any]]
    crashes: list[dict[str, Any]]


def summarize_chunks(results: list[dict[str, Any]], failed: list[dict[str, Any]],
                     wall: float, hours: float, seed: int, config: SoakConfig,
                     jobs: int) -> SoakReport:
    """Merge the chunks' results into a :class:`SoakReport`.

    ``rss_growth_mb`` is, over the worker processes, the largest growth of the resident set
    from the end of the first 10 s of its first chunk to the end of its last chunk [MiB].
    """
    results = sorted(results, key=lambda r: r["index"])
    ticks = np.concatenate([r["tick_ns"] for r in results]) if results else np.zeros(0)
    sim_time = sum(r["sim_time"] for r in results)
    falls = sum(r["falls"] for r in results)
    crashes = [dict(c, chunk=r["index"]) for r in results for c in r["crashes"]] + failed
    growth = 0.0
    for pid in {r["pid"] for r in results}:
        mine = [r for r in results if r["pid"] == pid]
        growth = max(growth, (mine[-1]["rss_end_kb"] - mine[0]["rss_warm_kb"]) / 1024.0)
    sim_hours = sim_time / 3600.0

    def us(q: float) -> float | None:
        return round(float(np.percentile(ticks, q)) / 1000.0, 1) if len(ticks) else None

    summary = {
        "sim_hours": round(sim_hours, 6), "falls": falls,
        "falls_per_hour": round(falls / sim_hours, 3) if sim_hours > 0 else None,
        "distance_m": round(sum(r["distance_m"] for r in results), 3),
        "crashes": len(crashes),
        "nonfinite_commands": sum(r["nonfinite_commands"] for r in results),
        "limit_violations": sum(r["limit_violations"] for r in results),
        "tick_us": {"p50": us(50), "p99": us(99),
                    "max": round(float(ticks.max()) / 1000.0, 1) if len(ticks) else None},
        "rss_growth_mb": round(growth, 2), "wall_time_s": round(wall, 1),
        "seed": seed, "hours": hours, "preset": config.preset, "jobs": jobs,
        "chunks": len(results) + len(failed), "cycles": len(ticks),
        "pushes": sum(1 for r in results for e in r["events"] if e[1] == "push"),
        "balls": sum(1 for r in results for e in r["events"] if e[1] == "ball_release"),
        "commands": sum(1 for r in results for e in r["events"] if e[1] == "command"),
        "config": asdict(config),
    }  # fmt: skip
    chunks = [{k: v for k, v in r.items() if k != "tick_ns"} for r in results]
    return SoakReport(summary, chunks, crashes)
