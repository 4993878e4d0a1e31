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
            (2, 3), ``com_ref``, ``zmp_ref`` (engine telemetry, NaN if none), ``support``
            (0 left, 1 right, -1 unknown), ``fallen``; with faults also ``frame_faults``
            (per cycle the bit mask of the faults that changed the frame).

        Raises:
            InvalidInput: bad duration, command, disturbance, fault, or an engine period that
                differs from the simulation's.
        """
        try:
            duration = float(duration)
        except (TypeError, ValueError) as exc:
            raise InvalidInput(f"duration must be a number [s], got {duration!r}") from exc
        if not math.isfinite(duration) or duration <= 0.0:
            raise InvalidInput(f"duration must be a finite positive number [s], got {duration}")
        schedule = _schedule(command)
        disturbances = list(disturbances)
        for dist in disturbances:
            if not isinstance(dist, Push | PendulumBall | TiltRelease):
                raise InvalidInput(f"disturbances must be Push, PendulumBall or TiltRelease, "
                                   f"got {type(dist).__name__}")
        if not isinstance(faults, SensorFaults):
            faults = SensorFaults(faults)
        engine_period = engine.period
        if abs(float(engine_period) - self.period) > 1e-9:
            raise InvalidInput(f"engine.period {engine_period} s differs from the simulation's "
                               f"period {self.period} s")
        self.reset(engine.stance if pose is None else pose)
        engine.reset()
        for dist in disturbances:
            dist.start(self)
        n = max(1, round(duration / self.period))
        logger = RunLog(n, self)
        injector = faults.injector(self.seed) if faults else None
        fault_mask = np.zeros(n, dtype=np.int64) if injector is not None else None
        recorder = None if video is None else VideoRecorder(self, video)
        bar = None
        if progress:
            from tqdm import tqdm

            bar = tqdm(total=n, unit="cycle", desc="simulating", leave=False)
        next_cmd = 0
        walk = np.zeros(3)
        start_position = self.mj_data.xpos[self.index.torso_body].copy()
        heading0 = self.torso_yaw()
        try:
            for k in range(n):
                while next_cmd < len(schedule) and schedule[next_cmd][0] <= self.time + 1e-9:
                    vel = schedule[next_cmd][1]
                    if vel is None:
                        engine.stand()
                        walk = np.zeros(3)
                    else:
                        walk = np.array(engine.command(*vel).as_tuple(), dtype=float)
                    self.record_event("command", "stand" if vel is None else
                                      f"vx={vel[0]:.3g} vy={vel[1]:.3g} vtheta={vel[2]:.3g}")
                    next_cmd += 1
                if k == 0 and start is not None:
                    start(engine)
                for dist in disturbances:
                    dist.before_cycle(self)
                frame: SensorFrame | None = self.sensor_frame()
                if injector is not None:
                    frame = injector.apply(self, frame)
                    fault_mask[k] = injector.mask
                cmd = engine.tick(frame)
                self.apply(cmd)
                if on_cycle is not None:
                    on_cycle(self, frame, cmd)
                logger.record(k, frame, cmd, walk, engine.telemetry)
                self.advance()
                for dist in disturbances:
                    dist.after_cycle(self)
                if recorder is not None:
                    recorder.maybe_capture(self.time)
                if bar is not None:
                    bar.update(1)
                fall_time = self.fall_time
                if fall_time is not None and self.time >= fall_time + stop_after_fall - 1e-9:
                    logger.truncate(k + 1)
                    break
                if until is not None and until(self):
                    logger.truncate(k + 1)
                    break
        finally:
            if bar is not None:
                bar.close()
            if recorder is not None:
                recorder.close()
        arrays = logger.arrays()
        if injector is not None:
            injector.finish(self)
            arrays["frame_faults"] = fault_mask[:logger.n]
        result = summarize(self, arrays, start_position, heading0)
        if log is not None:
            result.save_log(log)
        return result
