"""``naogait walk``: walk the simulated NAO at a commanded velocity and report the outcome."""

from __future__ import annotations

import json
import math
import os

import click


def _engine_config(preset: str, no_am: bool, no_timing: bool, open_loop: bool,
                   no_heading: bool = False):
    """The walk engine's configuration for the controller flags (all controllers on by default).

    ``open_loop`` reads no sensors at all (the chapter 4 gait); ``no_am`` and ``no_timing``
    switch off the angular-momentum and the step-timing controller (thesis 5.3, 5.4),
    ``no_heading`` the heading hold (:mod:`naogait.balance.heading`).
    """
    from naogait.engine import WalkConfig
    from naogait.sim import walk_config_for

    flags = WalkConfig.from_flags(no_am=no_am, no_timing=no_timing, open_loop=open_loop,
                                  no_heading=no_heading)
    return walk_config_for(preset, flags)


@click.command()
@click.option("--vx", type=float, default=0.15, show_default=True, help="Forward velocity [m/s].")
@click.option("--vy", type=float, default=0.0, show_default=True, help="Sideways velocity [m/s].")
@click.option("--vtheta", type=float, default=0.0, show_default=True,
              help="Turning rate [rad/s].")
@click.option("--duration", type=float, default=10.0, show_default=True,
              help="Simulated time [s].")
@click.option("--preset", type=click.Choice(["ideal", "thesis", "harsh"]), default="thesis",
              show_default=True, help="Reality gap of the simulation.")
@click.option("--seed", type=click.IntRange(min=0), default=0, show_default=True,
              help="Seed of the model error, sensor calibration and noise.")
@click.option("--video", type=click.Path(dir_okay=False), default=None,
              help="Write an MP4 of the run to this path.")
@click.option("--log", "log_path", type=click.Path(dir_okay=False), default=None,
              help="Write the per-cycle log (.npz) to this path.")
@click.option("--plot", type=click.Path(dir_okay=False), default=None,
              help="Write a plot of the key signals (PNG/PDF/SVG) to this path.")
@click.option("--open-loop", is_flag=True,
              help="Read no sensors: the open-loop gait (thesis ch. 4).")
@click.option("--no-am", is_flag=True, help="Switch the angular-momentum controller off.")
@click.option("--no-timing", is_flag=True, help="Switch the step-timing controller off.")
@click.option("--no-heading", is_flag=True,
              help="Switch the heading hold (gyro yaw feedback) off.")
@click.option("--json", "as_json", is_flag=True,
              help="Print the metrics as one JSON object on the last line.")
def walk(vx: float, vy: float, vtheta: float, duration: float, preset: str, seed: int,
         video: str | None, log_path: str | None, plot: str | None, open_loop: bool,
         no_am: bool, no_timing: bool, no_heading: bool, as_json: bool) -> None:
    """Walk the simulated NAO at (VX, VY, VTHETA) for DURATION seconds.

    A fall is a result, not an error: the exit status is 0 and the summary says when.
    """
    if not (math.isfinite(duration) and duration > 0.0):
        raise click.BadParameter(f"must be a positive number of seconds, got {duration}",
                                 param_hint="--duration")
    for name, value in (("--vx", vx), ("--vy", vy), ("--vtheta", vtheta)):
        if not math.isfinite(value):
            raise click.BadParameter(f"must be finite, got {value}", param_hint=name)
    os.environ.setdefault("MUJOCO_GL", "egl")
    from naogait.engine import WalkEngine
    from naogait.model import NaoModel
    from naogait.sim import Simulation

    model = NaoModel.default()
    engine = WalkEngine(model, _engine_config(preset, no_am, no_timing, open_loop,
                                                  no_heading))
    sim = Simulation(model, preset=preset, seed=seed, period=engine.period)
    result = sim.run(engine, duration, command=(vx, vy, vtheta), video=video, log=log_path,
                     progress=True)
    if plot is not None:
        from naogait.sim.plots import plot_run

        plot_run(result, plot, title=f"naogait walk vx={vx} vy={vy} vtheta={vtheta} "
                                     f"({preset}, seed {seed})")
    outcome = (f"fell at t = {result.fall_time:.2f} s (simulated until "
               f"{result.duration:.2f} s)") if result.fell else "did not fall"
    click.echo(f"{duration:.1f} s at vx={vx} m/s vy={vy} m/s vtheta={vtheta} rad/s, "
               f"preset {preset}, seed {seed}: {outcome}")
    click.echo(f"  distance {result.distance:.3f} m (forward {result.forward_distance:.3f} m), "
               f"mean velocity {result.mean_velocity:.3f} m/s, heading change "
               f"{math.degrees(result.heading_change):.1f} deg")
    click.echo(f"  gyro std {result.gyro_std:.4f} rad/s, max sole tilt "
               f"{math.degrees(result.max_sole_tilt):.1f} deg, CoM error "
               f"{result.com_error_rms * 1000:.1f} mm, ZMP error "
               f"{result.zmp_error_rms * 1000:.1f} mm (RMS)")
    if result.bad_commands:
        click.echo(f"  {result.bad_commands} refused commands (held the last good one)")
    for path, what in ((video, "video"), (log_path, "log"), (plot, "plot")):
        if path is not None:
            click.echo(f"  wrote {what} {path}")
    if as_json:
        metrics = result.metrics()
        metrics["open_loop"] = open_loop
        metrics["angular_momentum"] = engine.config.angular_momentum
        metrics["step_timing"] = engine.config.step_timing
        metrics["heading"] = engine.config.heading
        metrics["command"] = [vx, vy, vtheta]
        click.echo(json.dumps(metrics))
