"""One seeded simulation per :class:`~naogait.experiments.spec.TrialSpec`.

Each trial kind builds a :class:`naogait.sim.Simulation` (reality-gap preset ``thesis`` unless
the spec says otherwise) and a :class:`naogait.WalkEngine` with the spec's controller
configuration, runs it, and reduces the log to plain numbers (and, when asked, a few short
time series and the MP4 bytes of the run). Results are small and picklable, so they travel
back from local worker processes or from Dask workers on other machines.

Kinds (parameters in SI units; see :mod:`naogait.experiments.scenarios`):

- ``walk``: stand ``lead_in`` seconds, then walk at ``(vx, vy, vtheta)`` for ``duration``;
  raw-gyro standard deviation over ``[lead_in + discard, lead_in + discard + window)``
  (thesis 6.2) and the progress made.
- ``tilt``: the standing robot released from ``angle`` about the outer edge of its left
  sole (thesis 6.3.1); rebound reduction and settling time of the true roll rate and roll.
- ``push``: a 0.1 s push of ``impulse`` [N s] moving the robot along ``direction`` [rad] at
  ``push_time``, while ``mode`` is ``standing``, ``on_spot`` or ``forward``; for lateral
  pushes on the spot, the resynchronisation time of the true and planned lateral CoM
  (thesis 6.3.2.1).
- ``ball``: the pendulum ball (thesis 6.3.2.2, 6.3.3) released at ``release_time``.

The feedback configurations start with the IMU offsets of a standing calibration run of the
same simulated robot (``TrialConfig.calibration_time``), as the thesis' robot stood
calibrated before each experiment. The engine is read through its telemetry
(:class:`naogait.walk.telemetry.WalkTelemetry`): the estimated sole tilt, the step-timing
delays, whether the balance loop was closed, and the planned odometry.

The metrics use the simulator's ground truth (true CoM, true gyro), so that they measure the
robot and not its sensors; the engine itself only sees the sensors through the gap.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import tempfile
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from naogait.errors import InvalidInput
from naogait.experiments.metrics import (
    DEFAULT_METRICS,
    rebound_reduction,
    resynchronisation_time,
    tilt_settling_time,
    window_std,
)
from naogait.experiments.spec import TrialSpec

__all__ = ["TRIALS", "TrialConfig", "controller_config", "run"]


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


# --------------------------------------------------------------------------------------------
# engine and simulator


@functools.lru_cache(maxsize=1)
def _model():  # the NaoModel, loaded once per worker process
    from naogait.model import NaoModel

    return NaoModel.default()


#: Feedback switches of each controller configuration, by WalkConfig field name.
_SWITCHES: dict[str, dict[str, bool]] = {
    "open_loop": {"angular_momentum": False, "step_timing": False, "heading": False,
                  "open_loop": True},
    "am": {"angular_momentum": True, "step_timing": False, "heading": False,
           "open_loop": False},
    "am_timing": {"angular_momentum": True, "step_timing": True, "heading": False,
                  "open_loop": False},
}  # fmt: skip


def controller_config(controller: str, step_duration: float | None = None
                      ) -> tuple[Any, dict[str, Any]]:  # fmt: skip
    """The engine configuration of a controller configuration, and the switches it sets.

    The one place that maps the configuration names to :class:`naogait.WalkConfig`
    switches. ``open_loop`` reads no sensors (``open_loop=True``, every feedback switch off);
    ``am`` runs the angular-momentum controller (thesis 5.3); ``am_timing`` also the
    step-timing controller (5.4). The heading hold (:mod:`naogait.balance.heading`, beyond the
    thesis) is off in all three: the experiments reproduce the thesis' system.

    Args:
        controller: ``"open_loop"``, ``"am"`` or ``"am_timing"``.
        step_duration: Scheduled step duration [s], or None for the engine's default.

    Returns:
        ``(WalkConfig, switches)``: the configuration and each switch with the value set.

    Raises:
        InvalidInput: Unknown controller.
    """
    from naogait.engine import WalkConfig

    if controller not in _SWITCHES:
        raise InvalidInput(f"controller must be one of {tuple(_SWITCHES)}, got {controller!r}")
    switches = dict(_SWITCHES[controller])
    config = WalkConfig(**switches)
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


def _setup(spec: TrialSpec, config: TrialConfig) -> tuple[Any, Any, dict[str, Any]]:
    from naogait.engine import WalkEngine
    from naogait.sim import Simulation

    walk_config, applied = controller_config(spec.controller, spec.param("step_duration", None))
    model = _model()
    preset = spec.param("preset", config.preset)
    sim = Simulation(model, preset=preset, seed=spec.seed, period=walk_config.period)
    calibration = None
    if spec.controller != "open_loop":
        calibration = _calibration(preset, spec.seed, walk_config.period,
                                   config.calibration_time)  # fmt: skip
        applied["calibrated_beforehand"] = calibration is not None
    return sim, WalkEngine(model, walk_config, calibration=calibration), applied


class _Probe:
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
        tel = self.engine.telemetry
        self.roll.append(float(tel.sole_tilt[0]))
        self.pitch.append(float(tel.sole_tilt[1]))
        self.odometry.append(np.asarray(tel.odometry, dtype=float))
        if tel.exchange_delayed:
            self.delays += 1
        self.cycles += 1
        if tel.closed_loop:
            self.closed_loop += 1


def _run(sim: Any, engine: Any, spec: TrialSpec, config: TrialConfig, duration: float,
         command: object, disturbances: list,
         ) -> tuple[Any, _Probe, bytes | None, str | None]:  # fmt: skip
    probe = _Probe(engine)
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
            probe = _Probe(engine)
            result = sim.run(engine, duration, command=command, disturbances=disturbances,
                             on_cycle=probe, stop_after_fall=config.stop_after_fall)
        if video is not None and video.exists():
            video_bytes = video.read_bytes()
    return result, probe, video_bytes, video_error


def _base(spec: TrialSpec, result: Any, applied: dict[str, Any], probe: _Probe,
          video: bytes | None, video_error: str | None) -> dict[str, Any]:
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


def _series(t: np.ndarray, sample_rate: float, /,
            **signals: np.ndarray) -> dict[str, np.ndarray]:  # fmt: skip
    """Signals decimated to about ``sample_rate`` [Hz] (float32 to keep them small)."""
    period = float(np.median(np.diff(t))) if t.size > 1 else 1.0
    step = max(1, round(1.0 / (sample_rate * period)))
    out = {"t": t[::step].astype(np.float32)}
    for name, values in signals.items():
        out[name] = np.asarray(values)[::step].astype(np.float32)
    return out


# --------------------------------------------------------------------------------------------
# trial kinds


def walk_trial(spec: TrialSpec, config: TrialConfig = DEFAULT_TRIAL) -> dict[str, Any]:
    """Stand, then walk at a constant command (thesis 6.2 and the speed search)."""
    vx, vy, vtheta = (float(spec.param(k)) for k in ("vx", "vy", "vtheta"))
    duration = float(spec.param("duration"))
    discard = float(spec.param("discard", DEFAULT_METRICS.stability_discard))
    window = float(spec.param("window", duration - discard))
    sim, engine, applied = _setup(spec, config)
    lead = config.lead_in
    result, probe, video, verr = _run(sim, engine, spec, config, lead + duration,
                                      [(0.0, None), (lead, (vx, vy, vtheta))], [])
    out = _base(spec, result, applied, probe, video, verr)
    log = result.log
    t = log["time"]
    start, stop = lead + discard, lead + discard + window
    if result.fell and result.fall_time is not None:
        stop = min(stop, float(result.fall_time))
    try:
        if stop - start < config.min_gyro_window:
            raise InvalidInput("gyro window too short")
        std = window_std(t, log["meas_gyro"], start, stop)
        out["gyro_std"] = [float(v) for v in std]
    except InvalidInput:
        out["gyro_std"] = None
    out.update(_progress(t, log, probe, lead, (vx, vy, vtheta)))
    return out


def _progress(t: np.ndarray, log: dict[str, np.ndarray], probe: _Probe, lead: float,
              command: tuple[float, float, float]) -> dict[str, float]:  # fmt: skip
    """Achieved over planned displacement along the command (1 when the command is zero)."""
    i0 = int(np.searchsorted(t, lead))
    i0 = min(i0, t.size - 1)
    yaw0 = float(log["torso_rpy"][i0, 2])
    d_world = log["torso_pos"][-1, :2] - log["torso_pos"][i0, :2]
    c, s = math.cos(yaw0), math.sin(yaw0)
    dx, dy = c * d_world[0] + s * d_world[1], -s * d_world[0] + c * d_world[1]
    dyaw = float(np.unwrap(log["torso_rpy"][i0:, 2])[-1] - yaw0) if t.size > i0 else 0.0
    odo = np.asarray(probe.odometry)
    planned = None
    if odo.shape[0] == t.size and np.all(np.isfinite(odo[[i0, -1]])):
        p0, p1 = odo[i0], odo[-1]
        co, so = math.cos(p0[2]), math.sin(p0[2])
        rel = p1[:2] - p0[:2]
        planned = np.array([co * rel[0] + so * rel[1], -so * rel[0] + co * rel[1],
                            p1[2] - p0[2]])  # fmt: skip
    elapsed = float(t[-1] - t[i0]) if t.size > i0 else 0.0
    asked = np.asarray(command) * elapsed if planned is None else planned
    achieved = np.array([dx, dy, dyaw])
    norm = float(np.linalg.norm(asked))
    progress = 1.0 if norm < 1e-6 else float(achieved @ asked) / (norm * norm)
    return {"progress": progress, "achieved": achieved.tolist(), "planned": asked.tolist()}


def tilt_trial(spec: TrialSpec, config: TrialConfig = DEFAULT_TRIAL) -> dict[str, Any]:
    """Tilt-and-release of the standing robot (thesis 6.3.1)."""
    from naogait.sim import TiltRelease

    angle = float(spec.param("angle"))
    duration = float(spec.param("duration"))
    sim, engine, applied = _setup(spec, config)  # calibrated upright beforehand
    result, probe, video, verr = _run(sim, engine, spec, config, duration, None,
                                      [TiltRelease(angle, axis="roll", edge="left")])
    out = _base(spec, result, applied, probe, video, verr)
    log = result.log
    t = log["time"]
    rate = log["true_gyro"][:, 0]
    roll = log["torso_rpy"][:, 0]
    release = float(t[0])
    rebound = rebound_reduction(t, rate, release)
    out["rebound_reduction"] = rebound.reduction_percent
    out["release_peak"] = rebound.release_peak
    out["rebound_peak"] = rebound.rebound_peak
    out["settling_time"] = (math.inf if result.fell
                            else tilt_settling_time(t, roll, rate, release))  # fmt: skip
    if spec.param("record", False):
        out["series"] = _series(t - release, config.series_rate, rate=rate, tilt=roll)
    return out


def _gait_command(spec: TrialSpec, config: TrialConfig) -> object:
    mode = spec.param("mode")
    if mode == "standing":
        return None
    if mode == "on_spot":
        return [(0.0, None), (config.lead_in, (0.0, 0.0, 0.0))]
    if mode == "forward":
        return [(0.0, None), (config.lead_in, (float(spec.param("vx")), 0.0, 0.0))]
    raise InvalidInput(f"trial {spec.label}: mode must be standing, on_spot or forward, got "
                       f"{mode!r}")  # fmt: skip


def push_trial(spec: TrialSpec, config: TrialConfig = DEFAULT_TRIAL) -> dict[str, Any]:
    """A 0.1 s push while standing or walking (thesis 6.3.2.1 and the push-recovery map)."""
    from naogait.sim import Push

    impulse = float(spec.param("impulse"))
    direction = float(spec.param("direction"))
    push_time = float(spec.param("push_time"))
    duration = float(spec.param("duration"))
    command = _gait_command(spec, config)
    pushes = [Push(push_time, impulse, direction, duration=0.1)] if impulse > 0.0 else []
    sim, engine, applied = _setup(spec, config)
    result, probe, video, verr = _run(sim, engine, spec, config, duration, command, pushes)
    out = _base(spec, result, applied, probe, video, verr)
    log = result.log
    t = log["time"]
    lateral = abs(math.sin(direction)) > 0.9
    if spec.param("mode") == "on_spot" and lateral:
        real, planned = log["com"][:, 1], log["com_ref"][:, 1]
        step = spec.param("step_duration", engine.config.footsteps.step_duration)
        out["resync_time"] = math.nan
        if not result.fell and np.all(np.isfinite(planned)):
            try:
                out["resync_time"] = resynchronisation_time(t, real, planned, push_time,
                                                            frequency=1.0 / (2.0 * step))
            except InvalidInput:
                pass
        if spec.param("record", False):
            keep = (t >= push_time - 1.5) & (t <= push_time + 4.0)
            out["series"] = _series(t[keep], 100.0, com_real_y=real[keep],
                                    com_plan_y=planned[keep])  # fmt: skip
    return out


def ball_trial(spec: TrialSpec, config: TrialConfig = DEFAULT_TRIAL) -> dict[str, Any]:
    """The pendulum ball in the back (thesis 6.3.2.2 on the spot, 6.3.3 walking forward)."""
    from naogait.sim import PendulumBall

    release = float(spec.param("release_time"))
    duration = float(spec.param("duration"))
    ball = PendulumBall(time=release, side=spec.param("side", "back"),
                        energy=float(spec.param("energy")))  # fmt: skip
    sim, engine, applied = _setup(spec, config)
    result, probe, video, verr = _run(sim, engine, spec, config, duration,
                                      _gait_command(spec, config), [ball])  # fmt: skip
    out = _base(spec, result, applied, probe, video, verr)
    impact = next((e.time for e in result.events if e.kind == "ball_impact"), None)
    out["impact_time"] = impact
    log = result.log
    t = log["time"]
    if spec.param("record", False):
        # The truth for every configuration (the thesis could plot only its estimate); the
        # engine's estimate beside it where the engine publishes one.
        pitch_true = log["torso_rpy"][:, 1] - log["torso_rpy"][0, 1]
        est = np.asarray(probe.pitch, dtype=float)
        if est.shape != t.shape:
            est = np.full(t.shape, np.nan)
        t0 = impact if impact is not None else release
        out["series"] = _series(t - t0, config.series_rate, pitch=pitch_true, pitch_est=est)
    return out


#: Trial functions by ``TrialSpec.kind``.
TRIALS: dict[str, Callable[[TrialSpec], dict[str, Any]]] = {
    "walk": walk_trial, "tilt": tilt_trial, "push": push_trial, "ball": ball_trial,
}  # fmt: skip


def run(spec: TrialSpec) -> dict[str, Any]:
    """Run ``spec`` with the trial function of its kind.

    Raises:
        InvalidInput: Unknown kind or a missing parameter.
    """
    if spec.kind not in TRIALS:
        raise InvalidInput(f"trial kind must be one of {sorted(TRIALS)}, got {spec.kind!r}")
    return TRIALS[spec.kind](spec)
