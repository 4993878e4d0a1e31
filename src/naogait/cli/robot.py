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

#: The lines that are one flag: the key, and what it does.
_FLAGS = {"stand": "stand", "stop_walk": "stop_walk", "stop": "stop"}

#: What the lines do, for the messages.
_LINES = ("vx/vy/vtheta, walk_to, footsteps, stand, stop_walk or stop")


def _finite(value: object, name: str, unit: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(
            value):
        raise ValueError(f"{name} must be a finite number [{unit}], got {value!r}")
    return float(value)


def parse_command_line(line: str) -> tuple[str, tuple]:
    """Parse one steering line: a JSON object on one line.

    - ``{"vx": 0.1, "vy": 0.0, "vtheta": 0.2}`` walks (m/s, m/s, rad/s; missing keys are 0);
    - ``{"walk_to": [x, y, theta]}`` walks to that pose (m, m, rad) in the frame of the
      robot when the engine receives it, and stands there;
    - ``{"footsteps": [{"side": "left", "x": 0.04, "y": 0.1, "yaw": 0.0}, ...]}`` walks
      these footsteps (each relative to the previous one, optionally with a ``duration`` in
      s; or ``["left", 0.04, 0.1, 0.0]``), then stands;
    - ``{"stand": true}`` stops walking (the strides ramp down);
    - ``{"stop_walk": true}`` finishes the running step and stands with the feet together;
    - ``{"stop": true}`` ends the run (crouch, release).

    Returns:
        ``("walk", (vx, vy, vtheta))``, ``("walk_to", (x, y, theta))``,
        ``("footsteps", (FootstepRequest, ...))``, ``("stand", ())``, ``("stop_walk", ())``
        or ``("stop", ())``.

    Raises:
        ValueError: The line is not one of these (the message says why).
    """
    try:
        obj = json.loads(line)
    except json.JSONDecodeError as exc:
        raise ValueError(f"not JSON ({exc.msg})") from None
    if not isinstance(obj, dict) or not obj:
        raise ValueError("expected a JSON object such as {\"vx\": 0.1}")
    for flag, kind in _FLAGS.items():
        if flag in obj:
            if len(obj) != 1 or obj[flag] is not True:
                raise ValueError(f"expected exactly {{\"{flag}\": true}}, got {obj!r}")
            return kind, ()
    if "walk_to" in obj:
        pose = obj["walk_to"]
        if len(obj) != 1 or not isinstance(pose, list) or len(pose) != 3:
            raise ValueError(f"expected exactly {{\"walk_to\": [x, y, theta]}}, got {obj!r}")
        return "walk_to", tuple(_finite(v, name, unit) for v, name, unit in
                                zip(pose, ("x", "y", "theta"), ("m", "m", "rad"),
                                    strict=True))  # fmt: skip
    if "footsteps" in obj:
        steps = obj["footsteps"]
        if len(obj) != 1 or not isinstance(steps, list) or not steps:
            raise ValueError(f"expected exactly {{\"footsteps\": [step, ...]}} with at least "
                             f"one step, got {obj!r}")
        from naogait.errors import InvalidInput
        from naogait.walk.footstep_requests import FootstepRequest

        try:
            return "footsteps", tuple(FootstepRequest.parse(step, i)
                                      for i, step in enumerate(steps))  # fmt: skip
        except InvalidInput as exc:
            raise ValueError(str(exc)) from None
    unknown = sorted(set(obj) - set(_VELOCITY_KEYS))
    if unknown:
        raise ValueError(f"unknown keys {unknown}; use {_LINES}")
    values = [_finite(obj.get(key, 0.0), key, unit) for key, unit in _VELOCITY_KEYS.items()]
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
        elif kind == "walk_to":
            client.walk_to(*args)
        elif kind == "footsteps":
            client.set_footsteps(args)
        elif kind == "stand":
            client.stand()
        elif kind == "stop_walk":
            client.stop_walking()
        else:
            client.request_stop()


@click.command()
@click.option("--socket", "socket_path", default="/tmp/robocup", show_default=True,
              help="LoLA's Unix socket.")
@click.option("--connect-timeout", type=click.FloatRange(min=0.0, min_open=True), default=5.0,
              show_default=True, help="How long to retry connecting to LoLA [s].")
@click.option("--to", "target", type=float, nargs=3, default=None, metavar="X Y THETA",
              help="Walk to this pose [m, m, rad] in the frame of the robot after the "
                   "ramp-up and stand there; without --duration the run then ends.")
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
def robot(socket_path: str, connect_timeout: float, target: tuple[float, float, float] | None,
          vx: float, vy: float, vtheta: float, duration: float | None, log_path: str | None,
          no_stdin: bool, as_json: bool) -> None:
    """Walk a NAO V6 over LoLA at (VX, VY, VTHETA), or to a pose (--to).

    Stiffness ramps up from the measured pose, the engine runs at LoLA's 12 ms cycle, and the
    run ends in a crouch with the stiffness released. Standard input takes one JSON object per
    line: {"vx": 0.1, "vy": 0.0, "vtheta": 0.0} walks, {"walk_to": [x, y, theta]} walks to a
    pose, {"footsteps": [{"side": "left", "x": 0.04, "y": 0.1, "yaw": 0.0}, ...]} walks
    footsteps, {"stand": true} stands, {"stop_walk": true} finishes the step and stands,
    {"stop": true} ends the run; other lines are reported on stderr and ignored. Ctrl-C stops
    the same way (twice: at once). The chest button stops walking.
    """
    for name, value in (("--vx", vx), ("--vy", vy), ("--vtheta", vtheta)):
        if not math.isfinite(value):
            raise click.BadParameter(f"must be finite, got {value}", param_hint=name)
    if target is not None:
        if vx or vy or vtheta:
            raise click.UsageError("--to walks to a pose; it takes no --vx, --vy, --vtheta")
        if not all(map(math.isfinite, target)):
            raise click.BadParameter(f"must be three finite numbers, got {target}",
                                     param_hint="--to")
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
    if target is not None:
        client.walk_to(*target)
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
        if target is not None and duration is None:
            progress = engine.path_progress
            if progress is not None and progress.status != "walking":
                c.request_stop()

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
    if engine.path_progress is not None:
        summary["walk_to"] = engine.path_progress.as_dict()
    if log_path is not None:
        summary["log"] = str(result.log.save(log_path))
    for key, value in summary.items():
        click.echo(f"{key:20s} {value}")
    if as_json:
        click.echo(json.dumps(summary))
    if result.end_reason != "stopped":
        sys.exit(1)
