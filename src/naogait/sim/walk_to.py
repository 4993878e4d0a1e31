"""Walking to a pose on the simulated NAO, measured against the simulator's truth.

:func:`run_walk_to` asks the engine to walk to a target (``engine.walk_to``, right after
its reset, so the target is in the frame of the robot's pose at the start), runs the closed
loop until the walk has ended (arrived, unreachable or cancelled) and the robot has stood
for ``settle`` seconds, or until ``duration``, and measures where the robot is:

- the true pose: the torso's ground pose ``(x, y, yaw)`` (its origin's horizontal position
  and the heading of its x axis), in the frame of the true pose at the start;
- the errors against the target: ``|p - p_target|`` [m] and ``wrap(yaw - theta)`` [rad].

It also keeps, per cycle, the true, planned and measured trajectories of the torso, each in
the frame of its own torso pose at the start (the odometry's poses moved to the torso by the
engine's ``path.torso_offset``), the planned footsteps and the soles as they landed (truth),
for :func:`naogait.plotting.path.plot_walk_to`. The engine is anything with the
:class:`naogait.signals.Engine` interface and ``walk_to``, ``path_progress``, ``path``,
``telemetry.odometry``, ``telemetry.measured_odometry`` and ``scheduler.current``
(:class:`naogait.engine.WalkEngine`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from naogait.errors import InvalidInput
from naogait.sim.result import SimResult
from naogait.sim.runner import Simulation

__all__ = ["WalkToResult", "random_target", "run_walk_to"]

_SIDES = ("left", "right")


def _wrap(angle: float) -> float:
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


def _relative(origin: np.ndarray, poses: np.ndarray) -> np.ndarray:
    """Poses (x, y, yaw), (n, 3), in the frame of ``origin``; the yaw unwrapped."""
    c, s = math.cos(origin[2]), math.sin(origin[2])
    d = np.atleast_2d(np.asarray(poses, dtype=float)) - origin
    yaw = np.unwrap(d[:, 2])
    yaw -= 2.0 * math.pi * np.round(yaw[0] / (2.0 * math.pi))
    return np.column_stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1], yaw])


@dataclass
class WalkToResult:
    """A walk to a pose on the simulator, against its truth.

    Attributes:
        target: The target ``(x, y, theta)`` [m, m, rad] in the start frame.
        status: The walk's last status (``"walking"`` if the run ended first).
        arrived: The engine reported arrival.
        final_pose: The true torso ground pose at the end of the run, start frame
            [m, m, rad].
        position_error: Distance from the true final position to the target [m].
        heading_error: True final heading less the target's, wrapped [rad].
        time_to_arrive: Time from the request to the arrival [s]; ``None`` if it did not
            arrive.
        fell: The robot fell.
        result: The simulation's result (log, metrics).
        time: Time per cycle [s], (n,).
        true_path: True torso ground pose per cycle, start frame, (n, 3) (yaw unwrapped).
        plan_path: The plan's torso pose per cycle, start frame, (n, 3).
        measured_path: The measured odometry's torso pose per cycle, start frame, (n, 3).
        footsteps: The planned footsteps ``(side, x, y, yaw)``, the plan's start frame.
        landed: The true soles at each support exchange ``(side, x, y, yaw)``, start
            frame.
        progress: The engine's last report of the walk (:class:`~naogait.walk.path.PathProgress`).
    """

    target: tuple[float, float, float]
    status: str
    arrived: bool
    final_pose: tuple[float, float, float]
    position_error: float
    heading_error: float
    time_to_arrive: float | None
    fell: bool
    result: SimResult = field(repr=False)
    time: np.ndarray = field(repr=False)
    true_path: np.ndarray = field(repr=False)
    plan_path: np.ndarray = field(repr=False)
    measured_path: np.ndarray = field(repr=False)
    footsteps: list[tuple[str, float, float, float]] = field(repr=False)
    landed: list[tuple[str, float, float, float]] = field(repr=False)
    progress: Any = None

    @property
    def distance(self) -> float:
        """Straight-line distance from the start to the target [m]."""
        return math.hypot(self.target[0], self.target[1])

    def metrics(self) -> dict[str, object]:
        """The walk's keys for the JSON summary (``naogait walk --to ... --json``)."""
        return {
            "arrived": bool(self.arrived), "status": self.status,
            "target": [float(v) for v in self.target],
            "final_pose": [float(v) for v in self.final_pose],
            "position_error_m": float(self.position_error),
            "heading_error_rad": float(self.heading_error),
            "time_to_arrive_s": None if self.time_to_arrive is None
            else float(self.time_to_arrive),
            "target_distance_m": float(self.distance), "fell": bool(self.fell),
            "corrections": None if self.progress is None else int(self.progress.corrections),
            "reason": "" if self.progress is None else self.progress.reason,
        }  # fmt: skip


def random_target(seed: int, radius: float = 2.0) -> tuple[float, float, float]:
    """A seeded random target ``(x, y, theta)`` [m, m, rad] within ``radius`` and +-pi.

    Uniform over the disk of ``radius`` [m] and over ``[-pi, pi)``, drawn from
    ``numpy.random.default_rng(1000 + seed)``.
    """
    rng = np.random.default_rng(1000 + int(seed))
    r = radius * math.sqrt(rng.uniform())
    a = rng.uniform(-math.pi, math.pi)
    return r * math.cos(a), r * math.sin(a), float(rng.uniform(-math.pi, math.pi))


def _ground_pose(sim: Simulation) -> np.ndarray:
    """The true torso ground pose (x, y, yaw) in the world."""
    p = sim.mj_data.xpos[sim.index.torso_body]
    return np.array([p[0], p[1], sim.torso_yaw()])


def _sole_pose(sim: Simulation, side: str) -> np.ndarray:
    site = sim.truth.sole_sites[_SIDES.index(side)]
    p = sim.mj_data.site_xpos[site]
    r = sim.mj_data.site_xmat[site]
    return np.array([p[0], p[1], math.atan2(r[3], r[0])])


def _torso_paths(odometry: np.ndarray, offset: tuple[float, float, float]) -> np.ndarray:
    """Odometry poses (n, 3) as torso poses in the torso's start frame: ``O^-1 P O``."""
    ox, oy, oyaw = offset
    c, s = np.cos(odometry[:, 2]), np.sin(odometry[:, 2])
    x = odometry[:, 0] + c * ox - s * oy
    y = odometry[:, 1] + s * ox + c * oy
    return _relative(np.array([ox, oy, oyaw]), np.column_stack([x, y, odometry[:, 2] + oyaw]))


def run_walk_to(sim: Simulation, engine: Any, target: tuple[float, float, float],
                duration: float, settle: float = 1.0, video: str | Path | None = None,
                log: str | Path | None = None, progress: bool = False) -> WalkToResult:
    """Walk ``engine`` to ``target`` on ``sim`` and measure the arrival (module docstring).

    Args:
        sim: The simulation (its preset and seed set the robot).
        engine: The walking engine (its period must be the simulation's).
        target: ``(x, y, theta)`` [m, m, rad] in the frame of the robot at the start.
        duration: Longest simulated time [s].
        settle: Standing time after the walk has ended, before the pose is taken [s].
        video: MP4 path, if any.
        log: ``.npz`` path for the simulation's log, if any.
        progress: Show a progress bar.

    Raises:
        InvalidInput: a target that is not three finite numbers, a bad ``duration`` or
            ``settle``, or what :meth:`Simulation.run` refuses.
    """
    try:
        goal = tuple(float(v) for v in target)
    except (TypeError, ValueError) as exc:
        raise InvalidInput(f"target must be (x, y, theta) [m, m, rad], got {target!r}") from exc
    if len(goal) != 3 or not all(map(math.isfinite, goal)):
        raise InvalidInput(f"target must be three finite numbers (x [m], y [m], theta [rad]), "
                           f"got {target!r}")
    if not (math.isfinite(settle) and settle >= 0.0):
        raise InvalidInput(f"settle must be a number of seconds >= 0, got {settle!r}")
    rows: list[np.ndarray] = []
    footsteps: list[tuple[str, float, float, float]] = []
    landed: list[tuple[str, float, float, float]] = []
    state: dict[str, Any] = {"start": None, "ended": None, "step": None, "support": None}

    def begin(eng: Any) -> None:
        state["start"] = _ground_pose(sim)
        eng.walk_to(*goal)

    def on_cycle(s: Simulation, frame: object, command: object) -> None:
        tel = engine.telemetry
        rows.append(np.concatenate([[s.time], _ground_pose(s), tel.odometry,
                                    tel.measured_odometry]))
        step = engine.scheduler.current
        if step is not None and step is not state["step"]:
            g = step.target
            footsteps.append((step.swing_side, g.x, g.y, g.yaw))
        state["step"] = step
        if tel.support != state["support"]:
            state["support"] = tel.support
            x, y, yaw = _relative(state["start"], _sole_pose(s, tel.support))[0]
            landed.append((tel.support, float(x), float(y), float(yaw)))

    def until(s: Simulation) -> bool:
        report = engine.path_progress
        if state["ended"] is None and report is not None and report.status != "walking":
            state["ended"] = s.time
        return state["ended"] is not None and s.time >= state["ended"] + settle - 1e-9

    result = sim.run(engine, duration, video=video, log=log, progress=progress,
                     on_cycle=on_cycle, start=begin, until=until)
    data = np.array(rows) if rows else np.empty((0, 10))
    offset = tuple(engine.path.torso_offset)
    origin = np.array(offset)
    soles = np.array([f[1:] for f in footsteps]).reshape(-1, 3)
    soles = _relative(origin, soles) if len(soles) else soles
    start = state["start"]
    final = _relative(start, _ground_pose(sim))[0]
    report = engine.path_progress
    status = "walking" if report is None else report.status.value
    arrived = status == "arrived"
    return WalkToResult(
        target=goal, status=status, arrived=arrived,
        final_pose=(float(final[0]), float(final[1]), float(final[2])),
        position_error=math.hypot(final[0] - goal[0], final[1] - goal[1]),
        heading_error=_wrap(float(final[2]) - goal[2]),
        time_to_arrive=float(report.elapsed) if arrived else None, fell=result.fell,
        result=result, time=data[:, 0],
        true_path=_relative(start, data[:, 1:4]) if len(data) else data[:, 1:4],
        plan_path=_torso_paths(data[:, 4:7], offset) if len(data) else data[:, 4:7],
        measured_path=_torso_paths(data[:, 7:10], offset) if len(data) else data[:, 7:10],
        footsteps=[(f[0], *map(float, p)) for f, p in zip(footsteps, soles, strict=True)],
        landed=landed, progress=report)  # fmt: skip
