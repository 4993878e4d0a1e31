"""``naogait demo``: the README's main job.

Walks the simulated NAO forward for 20 s with the default (realistic) reality gap and all
feedback controllers on, and writes a video, a plot of the key signals, a picture of the walking
stance and a JSON summary.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import click


@click.command()
@click.option("--out", type=click.Path(file_okay=False), default="out", show_default=True,
              help="Directory for the outputs.")
@click.option("--vx", type=float, default=0.15, show_default=True, help="Forward velocity [m/s].")
@click.option("--duration", type=float, default=20.0, show_default=True,
              help="Simulated time [s].")
@click.option("--preset", type=click.Choice(["ideal", "thesis", "harsh"]), default="thesis",
              show_default=True, help="Reality gap of the simulation.")
@click.option("--seed", type=click.IntRange(min=0), default=0, show_default=True)
@click.option("--no-video", is_flag=True, help="Skip the MP4 (rendering is the slow part).")
def demo(out: str, vx: float, duration: float, preset: str, seed: int, no_video: bool) -> None:
    """Walk the simulated NAO forward and write walk.mp4, walk.png, pose.png, summary.json."""
    os.environ.setdefault("MUJOCO_GL", "egl")
    from naogait.engine import WalkConfig, WalkEngine
    from naogait.model import NaoModel
    from naogait.model.ik import walking_stance
    from naogait.plotting.pose import plot_pose
    from naogait.sim import Simulation, walk_config_for
    from naogait.sim.plots import plot_run

    out_dir = Path(out)
    out_dir.mkdir(parents=True, exist_ok=True)
    model = NaoModel.default()
    pose_path = plot_pose(model, walking_stance(model), out_dir / "pose.png")
    engine = WalkEngine(model, walk_config_for(preset, WalkConfig()))
    sim = Simulation(model, preset=preset, seed=seed, period=engine.period)
    video = None if no_video else out_dir / "walk.mp4"
    click.echo(f"walking the simulated NAO at {vx} m/s for {duration} s "
               f"(preset {preset}, seed {seed}, all controllers on)")
    result = sim.run(engine, duration, command=(vx, 0.0, 0.0), video=video,
                     log=out_dir / "walk.npz", progress=True)
    plot_path = out_dir / "walk.png"
    plot_run(result, plot_path, title=f"naogait demo: vx = {vx} m/s ({preset}, seed {seed})")
    metrics = result.metrics()
    metrics["command"] = [vx, 0.0, 0.0]
    (out_dir / "summary.json").write_text(json.dumps(metrics, indent=1) + "\n")
    outcome = f"fell at t = {result.fall_time:.2f} s" if result.fell else "did not fall"
    click.echo(f"summary: {outcome}; walked {result.distance:.3f} m "
               f"(commanded {vx * duration:.2f} m), mean velocity {result.mean_velocity:.3f} m/s, "
               f"gyro std {result.gyro_std:.3f} rad/s")
    for path in (video, plot_path, pose_path, out_dir / "walk.npz", out_dir / "summary.json"):
        if path is not None:
            click.echo(f"  wrote {path}")
