"""``naogait demo``: the README's main job."""

from __future__ import annotations

from pathlib import Path

import click


@click.command()
@click.option("--out", type=click.Path(file_okay=False), default="out", show_default=True,
              help="Directory for the outputs.")
def demo(out: str) -> None:
    """Render the NAO in its walking stance (pose.png) into OUT."""
    from naogait.model import NaoModel
    from naogait.model.ik import walking_stance
    from naogait.plotting.pose import plot_pose

    out_dir = Path(out)
    out_dir.mkdir(parents=True, exist_ok=True)
    model = NaoModel.default()
    q = walking_stance(model)
    path = plot_pose(model, q, out_dir / "pose.png")
    click.echo(f"wrote {path}")
