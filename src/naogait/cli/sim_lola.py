"""``naogait sim-lola``: serve the simulated NAO behind a LoLA-compatible socket."""

from __future__ import annotations

import json
import math
import os
import signal
import sys
import threading

import click


@click.command("sim-lola")
@click.option("--socket", "socket_path", default="/tmp/robocup", show_default=True,
              help="Unix socket to serve (LoLA's path on the robot).")
@click.option("--preset", type=click.Choice(["ideal", "thesis", "harsh"]), default="thesis",
              show_default=True, help="Reality gap of the simulation.")
@click.option("--seed", type=click.IntRange(min=0), default=0, show_default=True,
              help="Seed of the model error, sensor calibration and noise.")
@click.option("--realtime", is_flag=True,
              help="Send a packet every 12 ms of wall clock (default: lockstep, each packet "
                   "waits for the client's answer).")
@click.option("--duration", type=float, default=None,
              help="Stop after this many simulated seconds of packets [s]; default: never.")
@click.option("--clients", type=click.IntRange(min=1), default=None,
              help="Stop after this many clients have left; default: keep serving.")
@click.option("--reset-on-connect", is_flag=True,
              help="Reset the robot for every new client (default: only the first).")
@click.option("--settle", type=float, default=3.0, show_default=True,
              help="Simulated time the robot stands before the first packet [s].")
@click.option("--json", "as_json", is_flag=True,
              help="Print the counters as one JSON object on the last line.")
def sim_lola(socket_path: str, preset: str, seed: int, realtime: bool, duration: float | None,
             clients: int | None, reset_on_connect: bool, settle: float,
             as_json: bool) -> None:
    """Serve the MuJoCo NAO (through the reality gap) as LoLA does on a NAO V6.

    896-byte sensor packets go out every 12 ms of simulated time; the actuator maps that come
    back are applied through the reality gap. Any LoLA client can connect, e.g.
    `naogait robot --socket PATH`. Ctrl-C stops.
    """
    if duration is not None and not (math.isfinite(duration) and duration > 0.0):
        raise click.BadParameter(f"must be a positive number of seconds, got {duration}",
                                 param_hint="--duration")
    if not (math.isfinite(settle) and settle >= 0.0):
        raise click.BadParameter(f"must be a number of seconds >= 0, got {settle}",
                                 param_hint="--settle")
    os.environ.setdefault("MUJOCO_GL", "egl")
    from naogait.backends.lola_peer import LolaPeer, PeerConfig
    from naogait.errors import InvalidInput
    from naogait.model import NaoModel
    from naogait.sim import Simulation

    model = NaoModel.default()
    sim = Simulation(model, preset=preset, seed=seed, period=0.012)
    peer = LolaPeer(sim, PeerConfig(socket_path=socket_path, realtime=realtime,
                                    settle_time=settle, reset_on_connect=reset_on_connect))
    previous = None
    if threading.current_thread() is threading.main_thread():

        def on_interrupt(signum: int, frame: object) -> None:
            peer.stop()
            signal.signal(signal.SIGINT, signal.default_int_handler)

        previous = signal.signal(signal.SIGINT, on_interrupt)
    mode = "real time" if realtime else "lockstep"
    click.echo(f"serving the simulated NAO ({preset}, seed {seed}, {mode}) on {socket_path}",
               err=True)
    try:
        result = peer.serve(duration=duration, max_clients=clients)
    except InvalidInput as exc:
        raise click.ClickException(str(exc)) from None
    finally:
        if previous is not None:
            signal.signal(signal.SIGINT, previous)
    summary = result.summary()
    summary.update(preset=preset, seed=seed, realtime=realtime)
    for key, value in summary.items():
        click.echo(f"{key:12s} {value}")
    if as_json:
        click.echo(json.dumps(summary))
    sys.stdout.flush()
