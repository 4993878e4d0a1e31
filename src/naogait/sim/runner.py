"""The closed loop: :class:`Simulation` runs a walking engine on the simulated NAO.

:class:`Simulation` is the physics backend :class:`~naogait.sim.plant.Plant` plus
:meth:`Simulation.run`. One control cycle (``period``, 10 ms as on a NAOqi NAO) of the run:

1. the walk command schedule reaches the engine (``engine.command`` / ``engine.stand``);
2. disturbances act (:mod:`naogait.sim.disturbances`, ``before_cycle``);
3. :meth:`~naogait.sim.plant.Plant.sensor_frame`: true sensors -> reality gap (calibration
   errors, noise, quantisation) -> sensor delay line -> :class:`~naogait.signals.SensorFrame`
   (:mod:`naogait.sim.sensor_path`);
4. ``engine.tick(frame)`` -> :class:`~naogait.signals.JointCommand`;
5. :meth:`~naogait.sim.plant.Plant.apply`: the command policy (:mod:`naogait.command_safety`,
   the LoLA client's too) holds a non-finite command, clips to the joint limits, limits the
   step per cycle and clips stiffness (each intervention counted and recorded as an event);
   the result enters the command delay line (:mod:`naogait.sim.servos`);
6. the cycle is logged (:class:`~naogait.sim.result.RunLog`);
7. :meth:`~naogait.sim.plant.Plant.advance`: ``period / timestep`` physics steps; at each step
   the servo law ``tau = clip(kp (q_cmd - q_out), +-s tau_max)`` (``s`` the commanded
   stiffness; see :class:`~naogait.sim.gap.ServoConfig`) sets the motor torques from the
   delayed command and the joint output angles; then fall detection;
8. disturbances see the outcome (``after_cycle``), a video frame is captured if one is due.

The engine is anything with the :class:`naogait.signals.Engine` interface
(:class:`naogait.engine.WalkEngine`, :class:`~naogait.sim.hold_pose.HoldPose`).
"""

from __future__ import annotations

import copy
import math
from collections.abc import Callable, Iterable, Mapping, Sequence
from pathlib import Path

import numpy as np

from naogait.errors import InvalidInput
from naogait.signals import Engine, JointCommand, SensorFrame
from naogait.sim.disturbances import Disturbance, PendulumBall, Push, TiltRelease
from naogait.sim.faults import SensorFault, SensorFaults
from naogait.sim.plant import Plant
from naogait.sim.result import RunLog, SimResult, summarize
from naogait.sim.video import VideoRecorder


def _schedule(command: object) -> list[tuple[float, tuple[float, float, float] | None]]:
    """Normalise ``command`` to a time-sorted list of (time, (vx, vy, vtheta) or None)."""

    def vel(v: object, where: str) -> tuple[float, float, float] | None:
        if v is None:
            return None
        try:
            arr = np.asarray(v, dtype=float)
        except (TypeError, ValueError) as exc:
            raise InvalidInput(f"{where} must be (vx, vy, vtheta) or None, got {v!r}") from exc
        if arr.shape != (3,) or not np.all(np.isfinite(arr)):
            raise InvalidInput(f"{where} must be 3 finite numbers (vx [m/s], vy [m/s], "
                               f"vtheta [rad/s]) or None, got {v!r}")
        return (float(arr[0]), float(arr[1]), float(arr[2]))

    if command is None:
        return [(0.0, None)]
    if isinstance(command, Sequence | np.ndarray) and len(command) and all(
            isinstance(c, int | float | np.floating) for c in command):
        return [(0.0, vel(command, "command"))]
    if not isinstance(command, Iterable):
        raise InvalidInput(f"command must be (vx, vy, vtheta), a list of (time, (vx, vy, "
                           f"vtheta)) or None, got {command!r}")
    out = []
    for item in command:
        if not (isinstance(item, Sequence) and len(item) == 2):
            raise InvalidInput(f"command list entries must be (time, (vx, vy, vtheta)), "
                               f"got {item!r}")
        t = item[0]
        if not isinstance(t, int | float | np.floating) or not math.isfinite(t) or t < 0:
            raise InvalidInput(f"command time must be a finite number >= 0 [s], got {t!r}")
        out.append((float(t), vel(item[1], f"command at t={t}")))
    out.sort(key=lambda e: e[0])
    return out or [(0.0, None)]


class Simulation(Plant):
    """The NAO in MuJoCo with the reality gap, and the closed loop that runs an engine on it.

    The constructor's arguments are those of :class:`~naogait.sim.plant.Plant`.
    """

    def run(self, engine: Engine, duration: float, command: object = None,
            disturbances: Sequence[Disturbance] = (),
            video: str | Path | None = None, log: str | Path | None = None,
            progress: bool = False, pose: Mapping[str, float] | np.ndarray | None = None,
            stop_after_fall: float = 1.0,
            on_cycle: Callable[[Simulation, SensorFrame | None, JointCommand], None] | None = None,
            start: Callable[[Engine], None] | None = None,
            until: Callable[[Simulation], bool] | None = None,
            faults: SensorFaults | Sequence[SensorFault] = (),
            ) -> SimResult:
        """Run ``engine`` in closed loop for ``duration`` seconds.

        The same as ``start_run(...)``, :meth:`ClosedLoop.run_until` to the end and
        :meth:`ClosedLoop.finish`.

        Args:
            engine: A walking engine (:class:`naogait.signals.Engine`); its period must be
                the simulation's.
            duration: Simulated time [s] (> 0).
            command: ``(vx, vy, vtheta)`` [m/s, m/s, rad/s] from t = 0, a list of
                ``(time, (vx, vy, vtheta))`` or ``None`` (stand; also as a list entry).
            disturbances: :class:`Push`, :class:`PendulumBall`, :class:`TiltRelease`.
            video: MP4 path: render the ``follow`` camera at 30 fps.
            log: ``.npz`` path for the log.
            progress: Show a progress bar.
            pose: Initial pose (default: the engine's ``stance``; if that is ``None``, the
                walking stance).
            stop_after_fall: Keep simulating this long after a fall, then stop [s].
            on_cycle: Called every cycle after ``apply`` with (sim, frame, command).
            start: Called once with the engine before its first cycle, after the commands
                due at t = 0 (e.g. ``lambda e: e.walk_to(1.0, 0.0, 0.0)``).
            until: Called at the end of every cycle; the run ends at the first cycle it
                returns True.
            faults: Sensor faults on the frames the engine receives
                (:mod:`naogait.sim.faults`): a :class:`~naogait.sim.faults.SensorFaults` or a
                sequence of faults (then seeded with the simulation's seed). The frame the
                engine got is what the log's ``meas_*`` hold (NaN for a dropped frame).

        Returns:
            The :class:`~naogait.sim.result.SimResult`. Its ``log`` holds per-cycle arrays:
            ``time``; ``walk_command`` (vx, vy, vtheta); ``cmd_positions``, ``cmd_stiffness``
            (what the engine sent); ``meas_joints``, ``meas_gyro``, ``meas_accel``, ``meas_fsr``,
            ``meas_torso_angles`` (the frame the engine received); ``true_joints`` (output
            angles), ``motor_joints``, ``true_gyro``, ``true_accel``, ``true_fsr``,
            ``torso_pos``, ``torso_rpy``, ``com``, ``zmp`` (net CoP), ``cop_left``,
            ``cop_right`` (world), ``foot_force`` (2,), ``sole_tilt`` (2,), ``sole_pos``
            (2, 3), ``sole_heading`` (2,) (the soles' x axes' headings in the world),
            ``com_ref``, ``zmp_ref``, ``support_ref`` (the planned support sole's ``(x, y,
            yaw)``; engine telemetry in the engine's frame, NaN if none), ``support`` (0 left,
            1 right, -1 unknown), ``fallen``; with faults also ``frame_faults``
            (per cycle the bit mask of the faults that changed the frame).

        Raises:
            InvalidInput: bad duration, command, disturbance, fault, or an engine period that
                differs from the simulation's.
        """
        loop = self.start_run(engine, duration, command, disturbances, video=video,
                              progress=progress, pose=pose, stop_after_fall=stop_after_fall,
                              on_cycle=on_cycle, start=start, until=until, faults=faults)
        try:
            loop.run_until()
        except BaseException:
            loop.close()
            raise
        return loop.finish(log)

    def start_run(self, engine: Engine, duration: float, command: object = None,
                  disturbances: Sequence[Disturbance] = (),
                  video: str | Path | None = None, progress: bool = False,
                  pose: Mapping[str, float] | np.ndarray | None = None,
                  stop_after_fall: float = 1.0,
                  on_cycle: Callable[[Simulation, SensorFrame | None, JointCommand], None]
                  | None = None,
                  start: Callable[[Engine], None] | None = None,
                  until: Callable[[Simulation], bool] | None = None,
                  faults: SensorFaults | Sequence[SensorFault] = (),
                  ) -> ClosedLoop:  # fmt: skip
        """Reset the robot and the engine and begin a run of :meth:`run` (no cycle yet).

        The arguments are those of :meth:`run` (without ``log``, which
        :meth:`ClosedLoop.finish` takes). The run then goes on cycle by cycle
        (:meth:`ClosedLoop.step`, :meth:`ClosedLoop.run_until`); it can be copied part-way
        (:meth:`ClosedLoop.snapshot`) to go on from there more than once, with other
        disturbances added (:meth:`ClosedLoop.add_disturbance`).

        Raises:
            InvalidInput: as :meth:`run`.
        """
        return ClosedLoop(self, engine, duration, command, disturbances, video, progress,
                          pose, stop_after_fall, on_cycle, start, until, faults)


class ClosedLoop:
    """A run of :meth:`Simulation.run` in progress, one control cycle per :meth:`step`.

    Made by :meth:`Simulation.start_run`. A run part-way can be copied
    (:meth:`snapshot`): the copy goes on exactly as the original would, bit for bit, so runs
    that share a beginning (the lead-in of pushes of many sizes) simulate it once.

    Attributes:
        sim: The simulation (reset when the run began).
        engine: The engine.
        on_cycle: The per-cycle callback (in a copy, a callable object is the copy's own).
        n: Cycles of the whole run.
        k: Cycles done.
        ended: The run is over: all cycles done, stopped after a fall, or ``until`` said so.
    """

    def __init__(self, sim: Simulation, engine: Engine, duration: float, command: object,
                 disturbances: Sequence[Disturbance], video: str | Path | None,
                 progress: bool, pose: Mapping[str, float] | np.ndarray | None,
                 stop_after_fall: float,
                 on_cycle: Callable[[Simulation, SensorFrame | None, JointCommand], None]
                 | None,
                 start: Callable[[Engine], None] | None,
                 until: Callable[[Simulation], bool] | None,
                 faults: SensorFaults | Sequence[SensorFault]) -> None:  # fmt: skip
        try:
            duration = float(duration)
        except (TypeError, ValueError) as exc:
            raise InvalidInput(f"duration must be a number [s], got {duration!r}") from exc
        if not math.isfinite(duration) or duration <= 0.0:
            raise InvalidInput(f"duration must be a finite positive number [s], got {duration}")
        self._schedule = _schedule(command)
        disturbances = list(disturbances)
        for dist in disturbances:
            _check_disturbance(dist)
        if not isinstance(faults, SensorFaults):
            faults = SensorFaults(faults)
        engine_period = engine.period
        if abs(float(engine_period) - sim.period) > 1e-9:
            raise InvalidInput(f"engine.period {engine_period} s differs from the simulation's "
                               f"period {sim.period} s")
        self.sim, self.engine = sim, engine
        self.on_cycle, self._start, self._until = on_cycle, start, until
        self._stop_after_fall = stop_after_fall
        sim.reset(engine.stance if pose is None else pose)
        engine.reset()
        for dist in disturbances:
            dist.start(sim)
        self._disturbances = disturbances
        self.n = max(1, round(duration / sim.period))
        self.k = 0
        self.ended = False
        self._logger = RunLog(self.n, sim)
        self._injector = faults.injector(sim.seed) if faults else None
        self._fault_mask = (np.zeros(self.n, dtype=np.int64) if self._injector is not None
                            else None)  # fmt: skip
        self._recorder = None if video is None else VideoRecorder(sim, video)
        self._bar = None
        if progress:
            from tqdm import tqdm

            self._bar = tqdm(total=self.n, unit="cycle", desc="simulating", leave=False)
        self._next_cmd = 0
        self._walk = np.zeros(3)
        self._start_position = sim.mj_data.xpos[sim.index.torso_body].copy()
        self._heading0 = sim.torso_yaw()

    def step(self) -> bool:
        """Run one control cycle (the module docstring's steps 1-8).

        Returns:
            False once the run has ended (then nothing more is done).
        """
        if self.ended:
            return False
        sim, engine, k = self.sim, self.engine, self.k
        schedule = self._schedule
        while self._next_cmd < len(schedule) and schedule[self._next_cmd][0] <= sim.time + 1e-9:
            vel = schedule[self._next_cmd][1]
            if vel is None:
                engine.stand()
                self._walk = np.zeros(3)
            else:
                self._walk = np.array(engine.command(*vel).as_tuple(), dtype=float)
            sim.record_event("command", "stand" if vel is None else
                             f"vx={vel[0]:.3g} vy={vel[1]:.3g} vtheta={vel[2]:.3g}")
            self._next_cmd += 1
        if k == 0 and self._start is not None:
            self._start(engine)
        disturbances = self._disturbances
        for dist in disturbances:
            dist.before_cycle(sim)
        frame: SensorFrame | None = sim.sensor_frame()
        injector = self._injector
        if injector is not None:
            frame = injector.apply(sim, frame)
            self._fault_mask[k] = injector.mask
        cmd = engine.tick(frame)
        sim.apply(cmd)
        if self.on_cycle is not None:
            self.on_cycle(sim, frame, cmd)
        self._logger.record(k, frame, cmd, self._walk, engine.telemetry)
        sim.advance()
        for dist in disturbances:
            dist.after_cycle(sim)
        if self._recorder is not None:
            self._recorder.maybe_capture(sim.time)
        if self._bar is not None:
            self._bar.update(1)
        self.k = k = k + 1
        fall_time = sim.fall_time
        if (k >= self.n
                or (fall_time is not None
                    and sim.time >= fall_time + self._stop_after_fall - 1e-9)
                or (self._until is not None and self._until(sim))):  # fmt: skip
            self._logger.truncate(k)
            self.ended = True
        return not self.ended

    def run_until(self, time: float | None = None) -> None:
        """Run cycles until the simulation time reaches ``time`` [s] or the run ends.

        Args:
            time: Stop before the first cycle that starts at or after ``time``; None: run to
                the end.
        """
        step = self.step
        sim = self.sim
        if time is None:
            while step():
                pass
            return
        while not self.ended and sim.time < time - 1e-9:
            step()

    def add_disturbance(self, disturbance: Disturbance) -> None:
        """Let ``disturbance`` act from the next cycle on (it is started now).

        A :class:`Push` or a :class:`PendulumBall` added before its ``time`` acts as if it had
        been given to :meth:`Simulation.start_run`: neither does anything before its time.

        Raises:
            InvalidInput: not a disturbance, or the run has ended.
        """
        _check_disturbance(disturbance)
        if self.ended:
            raise InvalidInput("the run has ended: no disturbance can be added")
        disturbance.start(self.sim)
        self._disturbances.append(disturbance)

    def snapshot(self) -> ClosedLoop:
        """A copy of the run as it is now (simulation, engine, log, callbacks' objects).

        The copy is independent and goes on bit for bit as this run would. Shared, not
        copied: the compiled scene's spec, the controller's NAO model, the engine's
        configuration (``engine.config``, where it has one) and the disturbances (all
        immutable). Callbacks that are plain functions are shared too; a callable object
        (such as a per-cycle probe that reads the engine) is copied with the run, so it reads
        the copy's engine.

        Raises:
            InvalidInput: the run records a video or shows a progress bar (neither can be
                copied).
        """
        if self._recorder is not None or self._bar is not None:
            raise InvalidInput("a run that records a video or shows a progress bar cannot "
                               "be copied")
        sim = self.sim
        shared: list[object] = [sim.spec, sim.model, *self._disturbances]
        config = getattr(self.engine, "config", None)
        if config is not None:
            shared.append(config)
        memo = {id(obj): obj for obj in shared}
        return copy.deepcopy(self, memo)

    def close(self) -> None:
        """Close the progress bar and finish the video, if any (idempotent)."""
        if self._bar is not None:
            self._bar.close()
            self._bar = None
        if self._recorder is not None:
            self._recorder.close()
            self._recorder = None

    def finish(self, log: str | Path | None = None) -> SimResult:
        """End the run (where it is) and return its result (see :meth:`Simulation.run`).

        Args:
            log: ``.npz`` path for the log.
        """
        self.close()
        self._logger.truncate(self.k)
        self.ended = True
        arrays = self._logger.arrays()
        if self._injector is not None:
            self._injector.finish(self.sim)
            arrays["frame_faults"] = self._fault_mask[:self._logger.n]
        result = summarize(self.sim, arrays, self._start_position, self._heading0)
        if log is not None:
            result.save_log(log)
        return result


def _check_disturbance(dist: object) -> None:
    if not isinstance(dist, Push | PendulumBall | TiltRelease):
        raise InvalidInput(f"disturbances must be Push, PendulumBall or TiltRelease, "
                           f"got {type(dist).__name__}")
