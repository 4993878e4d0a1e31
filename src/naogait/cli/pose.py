"""``naogait pose``: forward kinematics of one pose, printed and drawn as a stick figure."""

from __future__ import annotations

import json
import math
from pathlib import Path

import click

from naogait.model.postures import WALKING_COM_HEIGHT


def _load_q(text: str) -> dict[str, float]:
    """Parse ``--q``: a JSON object (joint name -> rad), inline or in a file."""
    source = text
    path = Path(text)
    if not text.lstrip().startswith("{") and path.is_file():
        source = path.read_text()
    try:
        data = json.loads(source)
    except json.JSONDecodeError as exc:
        raise click.BadParameter(f"not a JSON object or a file holding one ({exc})",
                                 param_hint="--q") from exc
    if not isinstance(data, dict):
        raise click.BadParameter("must be a JSON object joint name -> rad", param_hint="--q")
    out = {}
    for name, value in data.items():
        if isinstance(value, bool) or not isinstance(value, (int, float)) \
                or not math.isfinite(value):
            raise click.BadParameter(f"{name!r} must be a finite number [rad], got {value!r}",
                                     param_hint="--q")
        out[str(name)] = float(value)
    return out


@click.command()
@click.option("--q", "q_text", default=None, metavar="JSON",
              help="Joint angles [rad] as a JSON object (or a file holding one); joints not "
                   "given keep their walking-stance value.")
@click.option("--com-height", type=float, default=WALKING_COM_HEIGHT, show_default=True,
              help="CoM height of the walking stance [m].")
@click.option("--support", type=click.Choice(["left", "right"]), default="left",
              show_default=True, help="Support foot: the sole frame of the output.")
@click.option("--plot", "plot_path", type=click.Path(dir_okay=False), default=None,
              help="Write the stick figure to this PNG.")
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object on the last line.")
def pose(q_text: str | None, com_height: float, support: str, plot_path: str | None,
         as_json: bool) -> None:
    """Forward kinematics of a pose (default: the walking stance): CoM, soles, torso."""
    from naogait.errors import InvalidInput
    from naogait.model import NaoModel
    from naogait.model.ik import walking_stance

    model = NaoModel.default()
    try:
        q = walking_stance(model, com_height=com_height)
    except InvalidInput as exc:
        raise click.BadParameter(str(exc), param_hint="--com-height") from exc
    if q_text is not None:
        given = _load_q(q_text)
        if "RHipYawPitch" in given and "LHipYawPitch" not in given:
            given["LHipYawPitch"] = given["RHipYawPitch"]
        elif "LHipYawPitch" in given and "RHipYawPitch" not in given:
            given["RHipYawPitch"] = given["LHipYawPitch"]
        unknown = sorted(set(given) - set(q))
        if unknown:
            raise click.BadParameter(f"unknown joint names {unknown}", param_hint="--q")
        q.update(given)
    try:
        fk = model.forward_kinematics(q, support=support)
    except InvalidInput as exc:
        raise click.BadParameter(str(exc), param_hint="--q") from exc
    swing = fk.swing
    roll, pitch, yaw = fk.torso_rpy()
    click.echo(f"support {support}; frame: {support} sole (x forward, y left, z up)")
    click.echo("CoM          [m]   " + "  ".join(f"{v:+.4f}" for v in fk.com))
    click.echo(f"{swing} sole   [m]   " + "  ".join(f"{v:+.4f}" for v in fk.sole[swing][:3, 3])
               + "   rpy [deg] " + "  ".join(f"{math.degrees(v):+.2f}"
                                             for v in fk.sole_rpy(swing)))  # fmt: skip
    click.echo("torso rpy  [deg]   " + "  ".join(f"{math.degrees(v):+.2f}"
                                                 for v in (roll, pitch, yaw)))  # fmt: skip
    written = None
    if plot_path is not None:
        from naogait.plotting.pose import plot_pose

        try:
            written = plot_pose(model, q, plot_path, support=support)
        except InvalidInput as exc:
            raise click.BadParameter(str(exc), param_hint="--plot") from exc
        click.echo(f"wrote {written}")
    if as_json:
        click.echo(json.dumps({
            "support": support,
            "com": fk.com.tolist(),
            "swing_sole_position": fk.sole[swing][:3, 3].tolist(),
            "swing_sole_rpy": fk.sole_rpy(swing).tolist(),
            "torso_rpy": [roll, pitch, yaw],
            "q": q,
            "plot": str(written) if written is not None else None,
        }))
