"""``naogait robot``: walk a NAO V6 through LoLA, steered by options and JSON lines on stdin."""

from __future__ import annotations

import json
import math
import signal
import sys
import threading
from typing import Any

import click

#: Keys of a walk-velocity line and their units.
_VELOCITY_KEYS = {"vx": "m/s", "vy": "m/s", "vtheta": "rad/s"}


def parse_command_line(line: str) -> tuple[str, tuple[float, ...]]:
    """Parse one steering line: a JSON object on one line.

    ``{"vx": 0.1, "vy": 0.0, "vtheta": 0.2}`` walks (m/s, m/s, rad/s; missing keys are 0),
    ``{"stand": true}`` stops walking, ``{"stop": true}`` ends the run (crouch, release).

    Returns:
        ``("walk", (vx, vy, vtheta))``, ``("stand", ())`` or ``("stop", ())``.

    Raises:
        ValueError: The line is not one of these (the message says why).
    """
    try:
        obj = json.loads(line)
    except json.JSONDecodeError as exc:
        raise ValueError(f"not JSON ({exc.msg})") from None
    if not isinstance(obj, dict) or not obj:
        raise ValueError("expected a JSON object such as {\"vx\": 0.1}")
    for flag in ("stand", "stop"):
        if flag in obj:
            if len(obj) != 1 or obj[flag] is not True:
                raise ValueError(f"expected exactly {{\"{flag}\": true}}, got {obj!r}")
            return flag, ()
    unknown = sorted(set(obj) - set(_VELOCITY_KEYS))
    if unknown:
        raise ValueError(f"unknown keys {unknown}; use vx, vy, vtheta, stand or stop")
    values = []
    for key, unit in _VELOCITY_KEYS.items():
        value = obj.get(key, 0.0)
        if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(
                value):
            raise ValueError(f"{key} must be a finite number [{unit}], got {value!r}")
        values.append(float(value))
    return "walk", tuple(values)


def _read_commands(stream: Any, client: Any) -> None:
    """Forward steering lines from ``stream`` to ``client`` until end of file."""
    for number, raw in enumerate(stream, start=1):
        line = raw.strip()
        if not line:
            continue
        try:
            kind, args = parse_command_line(line)
        except ValueError as exc:
            click.echo(f"stdin line {number} ignored: {exc}", err=True)
            continue
        if kind == "walk":
            client.command(*args)
        elif kind == "stand":
            client.stand()
        else:
            client.request_stop()


@click.command()
@click.option("--socket", "socket_path", default="/tmp/robocup", show_default=True,
              help="LoLA's Unix socket.")
@click.option("--connect-timeout", type=click.FloatRange(min=0.0, min_open=True), default=5.0,
              show_default=True, help="How long to retry connecting to LoLA [s].")
@click.option("--vx", type=float, default=0.0, show_default=True, help="Forward velocity [m/s].")
@click.option("--vy", type=float, default=0.0, show_default=True, help="Sideways velocity [m/s].")
@click.option("--vtheta", type=float, default=0.0, show_default=True,
              help="Turning rate [rad/s].")
@click.option("--duration", type=float, default=None,
              help="Time from the end of the ramp-up to the stop [s]; default: until "
                   "{\"stop\": true} on stdin or Ctrl-C.")
@click.option("--log", "log_path", type=click.Path(dir_okay=False), default=None,
              help="Write the per-frame log (.npz) to this path.")
@click.option("--no-stdin", is_flag=True, help="Do not read steering lines from stdin.")
@click.option("--json", "as_json", is_flag=True,
              help="Print the summary as one JSON object on the last line.")
def robot(socket_path: str, connect_timeout: float, vx: float, vy: float, vtheta: float,
          duration: float | None, log_path: str | None, no_stdin: bool, as_json: bool) -> None:
    """Walk a NAO V6 over LoLA at (VX, VY, VTHETA).

    Stiffness ramps up from the measured pose, the engine runs at LoLA's 12 ms cycle, and the
    run ends in a crouch with the stiffness released. Standard input takes one JSON object per
    line: {"vx": 0.1, "vy": 0.0, "vtheta": 0.0} walks, {"stand": true} stands,
    {"stop": true} ends the run; other lines are reported on stderr and ignored. Ctrl-C stops
    the same way (twice: at once). The chest button stops walking.
    """
    for name, value in (("--vx", vx), ("--vy", vy), ("--vtheta", vtheta)):
        if not math.isfinite(value):
            raise click.BadParameter(f"must be finite, got {value}", param_hint=name)
    if duration is not None and not (math.isfinite(duration) and duration >= 0.0):
        raise click.BadParameter(f"must be a number of seconds >= 0, got {duration}",
                                 param_hint="--duration")
    from naogait.backends.lola import LolaClient, LolaConfig, LolaConnectionError
    from naogait.engine import WalkConfig, WalkEngine
    from naogait.model import NaoModel

    model = NaoModel.default()
    engine = WalkEngine(model, WalkConfig.nao_v6())
    config = LolaConfig(socket_path=socket_path, connect_timeout=connect_timeout)
    client = LolaClient(engine, config, model)
    if vx or vy or vtheta:
        client.command(vx, vy, vtheta)
    if not no_stdin:
        threading.Thread(target=_read_commands, args=(sys.stdin, client), daemon=True,
                         name="naogait-stdin").start()
    previous = None
    if threading.current_thread() is threading.main_thread():

        def on_interrupt(signum: int, frame: object) -> None:
            click.echo("stopping (Ctrl-C again to quit at once)", err=True)
            client.request_stop()
            signal.signal(signal.SIGINT, signal.default_int_handler)

        previous = signal.signal(signal.SIGINT, on_interrupt)
    bar = None
    if duration is not None:
        from tqdm import tqdm

        bar = tqdm(total=round(duration / client.config.period), unit="frame", leave=False,
                   desc="robot", file=sys.stderr)

    def on_frame(c: LolaClient) -> None:
        if bar is not None and c.supervisor.phase.name not in ("WAITING", "RAMP_UP"):
            bar.update(1)

    try:
        result = client.run(duration=duration, on_frame=on_frame)
    except LolaConnectionError as exc:
        raise click.ClickException(str(exc)) from None
    finally:
        if bar is not None:
            bar.close()
        if previous is not None:
            signal.signal(signal.SIGINT, previous)
    summary = result.summary()
    if log_path is not None:
        summary["log"] = str(result.log.save(log_path))
    for key, value in summary.items():
        click.echo(f"{key:20s} {value}")
    if as_json:
        click.echo(json.dumps(summary))
    if result.end_reason != "stopped":
        sys.exit(1)
