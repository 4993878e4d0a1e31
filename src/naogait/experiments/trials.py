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
  ``push_time``, while ``mode`` is ``standing``, ``on_spot``, ``forward`` or ``forward_fast``
  (both walking at ``vx``); for lateral pushes on the spot, the resynchronisation time of
  the true and planned lateral CoM (thesis 6.3.2.1).
- ``ball``: the pendulum ball (thesis 6.3.2.2, 6.3.3) released at ``release_time``.

The simulator and the engine of a trial are set up, run and read by
:mod:`naogait.experiments.rig`.

The metrics use the simulator's ground truth (true CoM, true gyro), so that they measure the
robot and not its sensors; the engine itself only sees the sensors through the gap.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

from naogait.errors import InvalidInput
from naogait.experiments.metrics import (
    DEFAULT_METRICS,
    out_of_step,
    rebound_reduction,
    resynchronisation_time,
    swing_load,
    tilt_settling_time,
    window_std,
)
from naogait.experiments.rig import (
    DEFAULT_TRIAL,
    Probe,
    TrialConfig,
    base_result,
    decimate,
    from_lead_in,
    setup,
    simulate,
)
from naogait.experiments.spec import TrialSpec

__all__ = ["TRIALS", "ball_trial", "push_trial", "run", "tilt_trial", "walk_trial"]


def walk_trial(spec: TrialSpec, config: TrialConfig = DEFAULT_TRIAL) -> dict[str, Any]:
    """Stand, then walk at a constant command (thesis 6.2 and the speed search)."""
    vx, vy, vtheta = (float(spec.param(k)) for k in ("vx", "vy", "vtheta"))
    duration = float(spec.param("duration"))
    discard = float(spec.param("discard", DEFAULT_METRICS.stability_discard))
    window = float(spec.param("window", duration - discard))
    sim, engine, applied = setup(spec, config)
    lead = config.lead_in
    result, probe, video, verr = simulate(sim, engine, spec, config, lead + duration,
                                          [(0.0, None), (lead, (vx, vy, vtheta))], [])
    out = base_result(result, applied, probe, video, verr)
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


def _progress(t: np.ndarray, log: dict[str, np.ndarray], probe: Probe, lead: float,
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
    sim, engine, applied = setup(spec, config)  # calibrated upright beforehand
    result, probe, video, verr = simulate(sim, engine, spec, config, duration, None,
                                          [TiltRelease(angle, axis="roll", edge="left")])
    out = base_result(result, applied, probe, video, verr)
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
        out["series"] = decimate(t - release, config.series_rate, rate=rate, tilt=roll)
    return out


def _gait_command(spec: TrialSpec, config: TrialConfig) -> object:
    mode = spec.param("mode")
    if mode == "standing":
        return None
    if mode == "on_spot":
        return [(0.0, None), (config.lead_in, (0.0, 0.0, 0.0))]
    if mode in ("forward", "forward_fast"):
        return [(0.0, None), (config.lead_in, (float(spec.param("vx")), 0.0, 0.0))]
    raise InvalidInput(f"trial {spec.label}: mode must be standing, on_spot, forward or "
                       f"forward_fast, got {mode!r}")  # fmt: skip


def push_trial(spec: TrialSpec, config: TrialConfig = DEFAULT_TRIAL) -> dict[str, Any]:
    """A 0.1 s push while standing or walking (thesis 6.3.2.1 and the push-recovery map)."""
    from naogait.sim import Push

    impulse = float(spec.param("impulse"))
    direction = float(spec.param("direction"))
    push_time = float(spec.param("push_time"))
    duration = float(spec.param("duration"))
    command = _gait_command(spec, config)
    pushes = [Push(push_time, impulse, direction, duration=0.1)] if impulse > 0.0 else []
    if spec.param("video", False):
        sim, engine, applied = setup(spec, config)
        result, probe, video, verr = simulate(sim, engine, spec, config, duration, command,
                                              pushes)  # fmt: skip
    else:  # every size and direction of push shares the run up to the push
        run, probe, applied = from_lead_in(spec, config, push_time, duration, command,
                                           ("impulse", "direction", "record"))  # fmt: skip
        if not run.ended:
            for push in pushes:
                run.add_disturbance(push)
            run.run_until()
        result, video, verr = run.finish(), None, None
    out = base_result(result, applied, probe, video, verr)
    log = result.log
    t = log["time"]
    lateral = abs(math.sin(direction)) > 0.9
    if spec.param("mode") == "on_spot" and lateral:
        real, planned = log["com"][:, 1], log["com_ref"][:, 1]
        out["resync_time"] = math.nan
        if not result.fell:
            try:
                out["resync_time"] = resynchronisation_time(t, log["support"],
                                                            log["foot_force"], push_time)
            except InvalidInput:
                pass
        if spec.param("record", False):
            keep = (t >= push_time - 1.5) & (t <= push_time + 4.0)
            load = np.where(out_of_step(log["support"], log["foot_force"]),
                            swing_load(log["support"], log["foot_force"]), 0.0)
            out["series"] = decimate(t[keep], 100.0, com_real_y=real[keep],
                                     com_plan_y=planned[keep],
                                     out_of_step_load=load[keep])  # fmt: skip
    return out


def ball_trial(spec: TrialSpec, config: TrialConfig = DEFAULT_TRIAL) -> dict[str, Any]:
    """The pendulum ball in the back (thesis 6.3.2.2 on the spot, 6.3.3 walking forward)."""
    from naogait.sim import PendulumBall

    release = float(spec.param("release_time"))
    duration = float(spec.param("duration"))
    ball = PendulumBall(time=release, side=spec.param("side", "back"),
                        energy=float(spec.param("energy")))  # fmt: skip
    sim, engine, applied = setup(spec, config)
    result, probe, video, verr = simulate(sim, engine, spec, config, duration,
                                          _gait_command(spec, config), [ball])  # fmt: skip
    out = base_result(result, applied, probe, video, verr)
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
        out["series"] = decimate(t - t0, config.series_rate, pitch=pitch_true, pitch_est=est)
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
