"""The rig of a trial: the simulated robot and its engine, run and read once per cycle.

- :class:`TrialConfig`: tunables shared by every trial (reality-gap preset, lead-in, ...).
- :func:`controller_config`: the one place that maps the controller configurations
  (``open_loop``, ``am``, ``am_timing``) to :class:`naogait.WalkConfig` switches.
- :func:`setup`: a :class:`naogait.sim.Simulation` and a :class:`naogait.WalkEngine` for a
  :class:`~naogait.experiments.spec.TrialSpec`; the feedback configurations start with the
  IMU offsets of a standing calibration run of the same simulated robot
  (``TrialConfig.calibration_time``), as the thesis' robot stood calibrated before each
  experiment.
- :class:`Probe`: reads the engine's telemetry
  (:class:`naogait.engine.telemetry.WalkTelemetry`) every cycle: the estimated sole tilt, the
  step-timing delays, whether the balance loop was closed, and the planned odometry.
- :func:`simulate`, :func:`base_result` and :func:`decimate`: one run (and its video), the
  result fields every trial shares, and short time series for figures.
- :func:`from_lead_in`: a copy of a run part-way, simulated once per worker process for all
  the trials that share it (the push map's pushes of every size and direction share their
  lead-in up to the push).
"""

from __future__ import annotations

import dataclasses
import functools
import tempfile
from collections import OrderedDict
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from naogait.errors import InvalidInput
from naogait.experiments.spec import MAP_CONTROLLERS, TrialSpec

__all__ = ["DEFAULT_TRIAL", "LEAD_INS_KEPT", "Probe", "TrialConfig", "base_result",
           "controller_config", "decimate", "from_lead_in", "setup", "simulate"]  # fmt: skip


@dataclass(frozen=True)
class TrialConfig:
    """Tunables shared by every trial.

    Attributes:
        preset: Reality-gap preset (design.md: the default simulation is the thesis' robot).
        lead_in: Standing time before a walk starts [s]; the attitude estimator calibrates its
            gyro offset over 1 s of still standing (balance issue), plus 0.5 s to settle.
        series_rate: Sampling rate of the time series returned for figures [Hz]; 50 Hz keeps
            the 2 Hz gait and the rebound peaks while keeping results small.
        min_gyro_window: Shortest gyro record that still gives a standard deviation when the
            robot fell before the window's end [s]; two gait cycles.
        stop_after_fall: Simulated time kept after a fall [s]; enough to see it in a video.
        calibration_time: Standing time of the calibration run that gives the feedback
            configurations their IMU offsets [s], as the thesis' robot stood calibrated before
            each experiment; the simulated robot takes 2-3 s to settle still enough.
    """

    preset: str = "thesis"
    lead_in: float = 1.5
    series_rate: float = 50.0
    min_gyro_window: float = 1.0
    stop_after_fall: float = 0.5
    calibration_time: float = 5.0


DEFAULT_TRIAL = TrialConfig()


@functools.lru_cache(maxsize=1)
def _model():  # the NaoModel, loaded once per worker process
    from naogait.model import NaoModel

    return NaoModel.default()


#: The engine's additions beyond the thesis, off in every configuration: the heading hold,
#: the servo-compliance feed-forward, the gyro damping and the swing-foot levelling.
_BEYOND_THESIS: dict[str, bool] = {"heading": False, "compliance": False, "gyro_damping": False,
                                   "swing_levelling": False, "step_adjustment": False}

#: Feedback switches of each controller configuration, by WalkConfig field name.
_SWITCHES: dict[str, dict[str, bool]] = {
    "open_loop": {"angular_momentum": False, "step_timing": False, "open_loop": True,
                  **_BEYOND_THESIS},
    "am": {"angular_momentum": True, "step_timing": False, "open_loop": False,
           **_BEYOND_THESIS},
    "am_timing": {"angular_momentum": True, "step_timing": True, "open_loop": False,
                  **_BEYOND_THESIS},
    "am_timing_step": {"angular_momentum": True, "step_timing": True, "open_loop": False,
                       **_BEYOND_THESIS, "step_adjustment": True},
}  # fmt: skip


#: The switches of :class:`naogait.WalkConfig` a configuration reports (``applied``).
_SWITCH_NAMES: tuple[str, ...] = tuple(_SWITCHES["open_loop"])


def controller_config(controller: str, step_duration: float | None = None,
                      preset: str = "thesis") -> tuple[Any, dict[str, Any]]:  # fmt: skip
    """The engine configuration of a controller configuration, and the switches it sets.

    The one place that maps the configuration names to :class:`naogait.WalkConfig`
    switches. ``open_loop`` reads no sensors (``open_loop=True``, every feedback switch off);
    ``am`` runs the angular-momentum controller (thesis 5.3); ``am_timing`` also the
    step-timing controller (5.4); ``am_timing_step`` (the push map's fourth configuration,
    beyond the thesis) adds the capture-point step adjustment
    (:mod:`naogait.balance.step_adjustment`); ``defaults`` (the map's fifth) is the engine's
    own configuration for the simulated robot (:func:`naogait.sim.walk_config_for` of
    ``preset``: every addition beyond the thesis on, the engine's swing). The engine's other
    additions beyond the thesis are off in the first four (the heading hold,
    :mod:`naogait.balance.heading`; the servo-compliance feed-forward,
    :mod:`naogait.walk.compliance`; the gyro damping, :mod:`naogait.balance.gyro_damping`;
    the swing-foot levelling, :mod:`naogait.balance.swing_levelling`), and the swing has the
    thesis' shape (:data:`~naogait.engine.config.THESIS_SWING`, not the engine's
    :data:`~naogait.engine.config.ENGINE_SWING`): the experiments reproduce the thesis'
    system, whose open loop is the gait the plant identification measures
    (``naogait identify``).

    Args:
        controller: ``"open_loop"``, ``"am"``, ``"am_timing"``, ``"am_timing_step"`` or
            ``"defaults"``.
        step_duration: Scheduled step duration [s], or None for the engine's default.
        preset: The simulated robot ``defaults`` is matched to (the others ignore it).

    Returns:
        ``(WalkConfig, switches)``: the configuration and each switch with the value set.

    Raises:
        InvalidInput: Unknown controller.
    """
    from naogait.engine import WalkConfig

    if controller not in MAP_CONTROLLERS:  # every configuration a trial may name
        raise InvalidInput(f"controller must be one of {MAP_CONTROLLERS}, got {controller!r}")
    from naogait.engine.config import THESIS_SWING

    if controller == "defaults":
        from naogait.sim import walk_config_for

        config = walk_config_for(preset)
        switches = {name: getattr(config, name) for name in _SWITCH_NAMES}
    else:
        switches = dict(_SWITCHES[controller])
        config = WalkConfig(**switches, swing=THESIS_SWING)
    if step_duration is not None:
        config = dataclasses.replace(
            config, footsteps=dataclasses.replace(config.footsteps, step_duration=step_duration))
    return config, switches


@functools.lru_cache(maxsize=64)
def _calibration(preset: str, seed: int, period: float, duration: float) -> Any:
    """IMU offsets of the simulated robot ``(preset, seed)``, from a standing run (or None).

    The same robot (same seed) has the same sensor errors in every run, so the offsets are
    measured once per worker process and handed to each engine, like offsets kept from an
    earlier session on a real NAO (``WalkEngine(calibration=...)``).
    """
    from naogait.engine import WalkEngine
    from naogait.sim import Simulation

    walk_config, _ = controller_config("am")
    walk_config = dataclasses.replace(walk_config, period=period)
    engine = WalkEngine(_model(), walk_config)
    Simulation(_model(), preset=preset, seed=seed, period=period).run(engine, duration)
    return engine.attitude.calibration


def setup(spec: TrialSpec, config: TrialConfig) -> tuple[Any, Any, dict[str, Any]]:
    """The simulation and the engine of a trial.

    Args:
        spec: The trial: its seed, controller configuration and, optionally, ``preset``,
            ``step_duration`` [s] and ``command_limits`` (``"default"``, the
            configuration's own; ``"reach"``, the legs' reach, ``WalkConfig(command=None)``).
        config: Shared tunables (default preset, calibration time).

    Returns:
        ``(Simulation, WalkEngine, applied)``: ``applied`` holds the switches the
        configuration set and, for the feedback configurations, whether the engine started
        with the calibration of a standing run (``calibrated_beforehand``).

    Raises:
        InvalidInput: an unknown ``command_limits``, or a trial whose command (``vx``,
            ``vy``, ``vtheta``) the engine would clip: it would walk another speed than the
            one it reports.
    """
    from naogait.engine import WalkEngine
    from naogait.sim import Simulation
    from naogait.walk.command import clip_command

    preset = spec.param("preset", config.preset)
    walk_config, applied = controller_config(spec.controller, spec.param("step_duration", None),
                                             preset)  # fmt: skip
    limits = spec.param("command_limits", "default")
    if limits == "reach":
        walk_config = dataclasses.replace(walk_config, command=None)
    elif limits != "default":
        raise InvalidInput(f"trial {spec.label}: command_limits must be 'default' or 'reach', "
                           f"got {limits!r}")  # fmt: skip
    model = _model()
    sim = Simulation(model, preset=preset, seed=spec.seed, period=walk_config.period)
    calibration = None
    if spec.controller != "open_loop":
        calibration = _calibration(preset, spec.seed, walk_config.period,
                                   config.calibration_time)  # fmt: skip
        applied["calibrated_beforehand"] = calibration is not None
    engine = WalkEngine(model, walk_config, calibration=calibration)
    command = tuple(float(spec.param(k, 0.0)) for k in ("vx", "vy", "vtheta"))
    if clip_command(*command, engine.command_limits)[1]:
        raise InvalidInput(f"trial {spec.label}: the command {command} is beyond the command "
                           f"limits {engine.command_limits} (command_limits='reach' walks "
                           f"up to the legs' reach)")  # fmt: skip
    return sim, engine, applied


class Probe:
    """Per-cycle reader of the engine's telemetry (estimated tilt, odometry, step delays)."""

    def __init__(self, engine: Any) -> None:
        self.engine = engine
        self.pitch: list[float] = []
        self.roll: list[float] = []
        self.odometry: list[np.ndarray] = []
        self.delays = 0
        self.cycles = 0
        self.closed_loop = 0

    def __call__(self, sim: Any, frame: Any, cmd: Any) -> None:
        """Record this cycle's telemetry (called by the simulation after each tick)."""
        tel = self.engine.telemetry
        self.roll.append(float(tel.sole_tilt[0]))
        self.pitch.append(float(tel.sole_tilt[1]))
        self.odometry.append(np.asarray(tel.odometry, dtype=float))
        if tel.exchange_delayed:
            self.delays += 1
        self.cycles += 1
        if tel.closed_loop:
            self.closed_loop += 1


#: Lead-ins kept per worker process (:func:`from_lead_in`), the least recently used dropped
#: first. The push map has 60 distinct lead-ins (4 gaits x 5 configurations x 3 seeds), all in
#: use at once while its searches run side by side; one lead-in holds about 7 MB (the
#: simulation, the engine and the log), so 64 of them take under 0.5 GB per worker.
LEAD_INS_KEPT = 64

_lead_ins: OrderedDict[tuple, Any] = OrderedDict()


def from_lead_in(spec: TrialSpec, config: TrialConfig, until: float, duration: float,
                 command: object, free: tuple[str, ...],
                 ) -> tuple[Any, Probe, dict[str, Any]]:  # fmt: skip
    """The run of ``spec`` (set up as :func:`setup`, without disturbances) at ``until`` [s].

    Trials that differ only in the parameters named in ``free`` (a push's size and direction)
    share their run up to ``until`` (the push's start): it is simulated once per worker
    process and kept (the last :data:`LEAD_INS_KEPT`), and each trial gets a copy
    (:meth:`naogait.sim.runner.ClosedLoop.snapshot`), which goes on bit for bit as a run from
    the start would. The caller adds its disturbances (those that act from ``until`` on) and
    runs the copy to the end.

    Returns:
        ``(run, probe, applied)``: the copied :class:`~naogait.sim.runner.ClosedLoop` (ended
        already if the robot fell before ``until``), its :class:`Probe` and what
        :func:`setup` set.
    """
    key = (spec.kind, spec.seed, spec.controller, config, until, duration, repr(command),
           tuple(p for p in spec.params if p[0] not in free))  # fmt: skip
    kept = _lead_ins.get(key)
    if kept is None:
        sim, engine, applied = setup(spec, config)
        run = sim.start_run(engine, duration, command=command, on_cycle=Probe(engine),
                            stop_after_fall=config.stop_after_fall)  # fmt: skip
        run.run_until(until)
        kept = (run, applied)
        _lead_ins[key] = kept
        while len(_lead_ins) > LEAD_INS_KEPT:
            _lead_ins.popitem(last=False)
    else:
        _lead_ins.move_to_end(key)
    run, applied = kept
    copy = run.snapshot()
    return copy, copy.on_cycle, dict(applied)


def simulate(sim: Any, engine: Any, spec: TrialSpec, config: TrialConfig, duration: float,
             command: object, disturbances: list,
             ) -> tuple[Any, Probe, bytes | None, str | None]:  # fmt: skip
    """Run a trial's simulation with a :class:`Probe`, filmed if the spec asks for a video.

    Args:
        sim: The simulation.
        engine: The engine.
        spec: The trial (``video=True`` renders an MP4).
        config: Shared tunables (time kept after a fall).
        duration: Simulated time [s].
        command: Walk command schedule of :meth:`naogait.sim.Simulation.run`.
        disturbances: Disturbances of the run.

    Returns:
        ``(SimResult, probe, video bytes or None, video error or None)``; without a renderer
        the run is repeated unfilmed and the error says why.
    """
    probe = Probe(engine)
    video_bytes, video_error = None, None
    with tempfile.TemporaryDirectory() as tmp:
        video = Path(tmp) / "trial.mp4" if spec.param("video", False) else None
        try:
            result = sim.run(engine, duration, command=command, disturbances=disturbances,
                             video=video, on_cycle=probe,
                             stop_after_fall=config.stop_after_fall)  # fmt: skip
        except ImportError as exc:  # no renderer: run again without the video
            if video is None:
                raise
            video, video_error = None, f"{type(exc).__name__}: {exc}"
            probe = Probe(engine)
            result = sim.run(engine, duration, command=command, disturbances=disturbances,
                             on_cycle=probe, stop_after_fall=config.stop_after_fall)
        if video is not None and video.exists():
            video_bytes = video.read_bytes()
    return result, probe, video_bytes, video_error


def base_result(result: Any, applied: dict[str, Any], probe: Probe, video: bytes | None,
                video_error: str | None) -> dict[str, Any]:
    """The result fields every trial kind shares.

    Args:
        result: The simulation's result.
        applied: What :func:`setup` set.
        probe: The run's telemetry.
        video: MP4 bytes of the run, or None.
        video_error: Why the run could not be filmed, or None.

    Returns:
        ``fell``, ``fall_time`` [s], ``duration`` [s], ``distance`` [m], ``preset``,
        ``controller`` (``applied``), ``timing_delays`` [cycles], ``closed_loop_fraction``
        [-], ``bad_commands`` and, when present, ``video_mp4`` and ``video_error``.
    """
    out: dict[str, Any] = {
        "fell": bool(result.fell),
        "fall_time": float(result.fall_time) if result.fell and result.fall_time is not None
        else None,
        "duration": float(result.duration), "distance": float(result.distance),
        "preset": result.preset, "controller": applied, "timing_delays": probe.delays,
        "closed_loop_fraction": probe.closed_loop / probe.cycles if probe.cycles else 0.0,
        "bad_commands": int(result.bad_commands),
    }  # fmt: skip
    if video is not None:
        out["video_mp4"] = video
    if video_error is not None:
        out["video_error"] = video_error
    return out


def decimate(t: np.ndarray, sample_rate: float, /,
             **signals: np.ndarray) -> dict[str, np.ndarray]:  # fmt: skip
    """Signals decimated to about ``sample_rate`` [Hz] (float32 to keep them small)."""
    period = float(np.median(np.diff(t))) if t.size > 1 else 1.0
    step = max(1, round(1.0 / (sample_rate * period)))
    out = {"t": t[::step].astype(np.float32)}
    for name, values in signals.items():
        out[name] = np.asarray(values)[::step].astype(np.float32)
    return out
