"""``naogait walk``: walk the simulated NAO at a velocity or to a pose, and report the outcome."""

from __future__ import annotations

import json
import math
import os

import click


def _engine_config(preset: str, no_am: bool, no_timing: bool, open_loop: bool,
                   no_heading: bool = False, no_levelling: bool = False,
                   no_step_adjust: bool = False, reach_limits: bool = False):
    """The walk engine's configuration for the controller flags (all controllers on by default).

    ``open_loop`` reads no sensors at all (the chapter 4 gait); ``no_am`` and ``no_timing``
    switch off the angular-momentum and the step-timing controller (thesis 5.3, 5.4),
    ``no_heading`` the heading hold (:mod:`naogait.balance.heading`), ``no_levelling`` the
    swing-foot levelling (:mod:`naogait.balance.swing_levelling`), ``no_step_adjust`` the
    step adjustment (:mod:`naogait.balance.step_adjustment`). ``reach_limits`` clips the
    command to the legs' reach (``WalkConfig(command=None)``,
    :func:`naogait.walk.speed_limits.derived_command_limits`) instead of the thesis' best
    walks.
    """
    import dataclasses

    from naogait.engine import WalkConfig
    from naogait.sim import walk_config_for

    flags = WalkConfig.from_flags(no_am=no_am, no_timing=no_timing, open_loop=open_loop,
                                  no_heading=no_heading, no_levelling=no_levelling,
                                  no_step_adjust=no_step_adjust)
    config = walk_config_for(preset, flags)
    return dataclasses.replace(config, command=None) if reach_limits else config


#: Longest run of a walk to a pose when ``--duration`` is not given [s].
WALK_TO_DURATION = 180.0


@click.command()
@click.option("--to", "target", type=float, nargs=3, default=None, metavar="X Y THETA",
              help="Walk to this pose [m, m, rad] in the frame of the robot at the start and "
                   "stand there, instead of walking at a velocity.")
@click.option("--vx", type=float, default=0.15, show_default=True, help="Forward velocity [m/s].")
@click.option("--vy", type=float, default=0.0, show_default=True, help="Sideways velocity [m/s].")
@click.option("--vtheta", type=float, default=0.0, show_default=True,
              help="Turning rate [rad/s].")
@click.option("--duration", type=float, default=None,
              help="Simulated time [s]; default 10 s, with --to the longest run "
                   f"({WALK_TO_DURATION:.0f} s; the run ends 1 s after the walk does).")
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
@click.option("--no-levelling", is_flag=True,
              help="Switch the swing-foot levelling (learnt ankle-roll offsets) off.")
@click.option("--no-step-adjust", is_flag=True,
              help="Switch the capture-point step adjustment off.")
@click.option("--reach-limits", is_flag=True,
              help="Clip the command to the legs' reach (0.28 m/s forward and backward, "
                   "0.14 m/s sideways, 1.5 rad/s) instead of the thesis' best walks (0.2, "
                   "0.1, 0.1 m/s, 0.5 rad/s).")
@click.option("--json", "as_json", is_flag=True,
              help="Print the metrics as one JSON object on the last line.")
@click.pass_context
def walk(ctx: click.Context, target: tuple[float, float, float] | None, vx: float, vy: float,
         vtheta: float, duration: float | None, preset: str, seed: int, video: str | None,
         log_path: str | None, plot: str | None, open_loop: bool, no_am: bool,
         no_timing: bool, no_heading: bool, no_levelling: bool, no_step_adjust: bool,
         reach_limits: bool, as_json: bool) -> None:
    """Walk the simulated NAO at (VX, VY, VTHETA) for DURATION seconds, or to a pose (--to).

    A fall is a result, not an error: the exit status is 0 and the summary says when.
    """
    if target is not None:
        given = [f"--{name}" for name in ("vx", "vy", "vtheta")
                 if ctx.get_parameter_source(name) is not click.core.ParameterSource.DEFAULT]
        if given:
            raise click.UsageError(f"--to walks to a pose; it takes no {', '.join(given)}")
        for name, value in zip(("X", "Y", "THETA"), target, strict=True):
            if not math.isfinite(value):
                raise click.BadParameter(f"{name} must be finite, got {value}",
                                         param_hint="--to")
        duration = WALK_TO_DURATION if duration is None else duration
    duration = 10.0 if duration is None else duration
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
    from naogait.walk.command import clip_command

    model = NaoModel.default()
    engine = WalkEngine(model, _engine_config(preset, no_am, no_timing, open_loop,
                                                  no_heading, no_levelling,
                                                  no_step_adjust, reach_limits))
    sim = Simulation(model, preset=preset, seed=seed, period=engine.period)
    if target is not None:
        _walk_to(model, engine, sim, target, duration, video, log_path, plot, open_loop,
                 as_json)
        return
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
    limits = engine.command_limits
    used, clipped = clip_command(vx, vy, vtheta, limits)
    if clipped:
        click.echo(f"  the command was clipped to vx={used.vx:.3f} vy={used.vy:.3f} "
                   f"vtheta={used.vtheta:.3f} by the limits (forward {limits.forward:.2f}, "
                   f"backward {limits.backward:.2f}, sideways {limits.sideways:.2f} m/s, "
                   f"turn {limits.turn:.2f} rad/s"
                   + ("" if reach_limits else "; --reach-limits for the legs' reach") + ")")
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
        metrics = _metrics(result, engine, open_loop)
        metrics["command"] = [vx, vy, vtheta]
        click.echo(json.dumps(metrics))


def _metrics(result, engine, open_loop: bool) -> dict:
    """The run's metrics and the controller switches, for ``--json``."""
    metrics = result.metrics()
    metrics["open_loop"] = open_loop
    metrics["angular_momentum"] = engine.config.angular_momentum
    metrics["step_timing"] = engine.config.step_timing
    metrics["heading"] = engine.config.heading
    return metrics


def _walk_to(model, engine, sim, target: tuple[float, float, float], duration: float,
             video: str | None, log_path: str | None, plot: str | None, open_loop: bool,
             as_json: bool) -> None:
    """``--to``: walk to the pose, report against the simulator's truth."""
    from naogait.sim.walk_to import run_walk_to

    walked = run_walk_to(sim, engine, target, duration, video=video, log=log_path,
                         progress=True)
    result = walked.result
    x, y, theta = target
    if plot is not None:
        from naogait.plotting.path import plot_walk_to

        plot_walk_to(walked, plot, model.foot.sole_rectangle("left"),
                     title=f"naogait walk --to {x} {y} {theta} ({sim.gap.name}, seed "
                           f"{sim.seed})")
    arrival = (f"arrived in {walked.time_to_arrive:.1f} s" if walked.arrived
               else walked.status)
    fall = f", fell at t = {result.fall_time:.2f} s" if result.fell else ""
    click.echo(f"walk to ({x}, {y}, {theta}) [m, m, rad], preset {sim.gap.name}, seed "
               f"{sim.seed}: {arrival}{fall}")
    fx, fy, ftheta = walked.final_pose
    click.echo(f"  true final pose ({fx:.3f}, {fy:.3f}, {ftheta:.3f}): error "
               f"{walked.position_error * 100:.1f} cm, "
               f"{math.degrees(walked.heading_error):.1f} deg")
    progress = walked.progress
    if progress is not None:
        click.echo(f"  by the {progress.odometry} odometry: "
                   f"{progress.remaining_distance * 100:.1f} cm and "
                   f"{math.degrees(progress.remaining_heading):.1f} deg to go, "
                   f"{progress.corrections} corrections"
                   + (f" ({progress.reason})" if progress.reason else ""))
    for path, what in ((video, "video"), (log_path, "log"), (plot, "plot")):
        if path is not None:
            click.echo(f"  wrote {what} {path}")
    if as_json:
        metrics = _metrics(result, engine, open_loop)
        metrics.update(walked.metrics())
        click.echo(json.dumps(metrics))
