"""``naogait plan``: the open-loop walking pattern for one command, as numbers and a figure."""

from __future__ import annotations

import json
import math

import click


@click.command()
@click.option("--vx", type=float, default=0.1, show_default=True, help="Forward speed [m/s].")
@click.option("--vy", type=float, default=0.0, show_default=True, help="Sideways speed [m/s].")
@click.option("--vtheta", type=float, default=0.0, show_default=True,
              help="Turning rate [rad/s].")
@click.option("--duration", type=click.FloatRange(min=0.0), default=6.0, show_default=True,
              help="Walking time before stopping [s].")
@click.option("--period", type=click.FloatRange(min=0.001, max=0.1), default=0.01,
              show_default=True, help="Control cycle [s] (0.012 for a NAO V6).")
@click.option("--plot", "plot_path", type=click.Path(dir_okay=False), default=None,
              help="Write the figure (footsteps, ZMP, CoM, leg joints) to this PNG.")
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object on the last line.")
def plan(vx: float, vy: float, vtheta: float, duration: float, period: float,
         plot_path: str | None, as_json: bool) -> None:
    """Plan a walk at (VX, VY, VTHETA) from standing to standing, without a robot."""
    import numpy as np
    from tqdm import tqdm

    from naogait.engine import WalkConfig, WalkEngine
    from naogait.errors import InvalidCommand
    from naogait.model import NaoModel
    from naogait.plotting.plan import PlanRecord

    engine = WalkEngine(NaoModel.default(), WalkConfig(period=period))
    try:
        clipped = engine.command(vx, vy, vtheta)
    except InvalidCommand as exc:
        raise click.BadParameter(str(exc)) from exc
    total = round((duration + 4.0) / period)
    with tqdm(total=total, desc="planning", unit="cycle", leave=False) as bar:
        record = PlanRecord.run(engine, vx, vy, vtheta, duration,
                                progress=lambda n: bar.update(1))  # fmt: skip
    errors = record.zmp_errors()
    last = record.telemetry[-1]
    statuses = [t.ik_status.value for t in record.telemetry]
    summary = {
        "command": list(clipped.as_tuple()),
        "clipped": [vx, vy, vtheta] != list(clipped.as_tuple()),
        "cycles": len(record.telemetry),
        "steps": len(record.footsteps),
        "zmp_rms_error_m": float(np.sqrt(np.mean(errors**2))),
        "zmp_max_error_m": float(errors.max()),
        "final_odometry": [float(v) for v in last.odometry],
        "final_state": last.state,
        "ik_not_ok_cycles": sum(1 for s in statuses if s != "ok"),
    }
    click.echo(f"command (clipped)  vx {clipped.vx:.3f} m/s  vy {clipped.vy:.3f} m/s  "
               f"vtheta {clipped.vtheta:.3f} rad/s")  # fmt: skip
    click.echo(f"{summary['steps']} steps in {summary['cycles']} cycles; final state "
               f"{last.state}; odometry x {last.odometry[0]:.3f} m, y {last.odometry[1]:.3f} m, "
               f"theta {math.degrees(last.odometry[2]):.1f} deg")  # fmt: skip
    click.echo(f"ZMP tracking (MPC vs reference): RMS {summary['zmp_rms_error_m'] * 1e3:.1f} mm, "
               f"max {summary['zmp_max_error_m'] * 1e3:.1f} mm; IK not OK in "
               f"{summary['ik_not_ok_cycles']} cycles")  # fmt: skip
    if plot_path:
        from naogait.plotting.plan import plot_plan

        title = (f"naogait plan: vx {clipped.vx:.2f} m/s, vy {clipped.vy:.2f} m/s, "
                 f"vtheta {clipped.vtheta:.2f} rad/s for {duration:g} s, then stand")
        path = plot_plan(record, plot_path, title=title)
        click.echo(f"wrote {path}")
        summary["plot"] = str(path)
    if as_json:
        click.echo(json.dumps(summary))
