"""Speeds, pushes and the pendulum ball with and without the capture-point step adjustment.

The targets of the step adjustment and speed work, measured on the engine's defaults for
the simulated robot (``naogait.sim.walk_config_for(preset)``), with the step adjustment on
and off; the robot of each seed, 1.5 s standing, then the command:

- ``speeds``: 30 s at each command (forward, backward, sideways, turning); a walk passes
  with no fall and at least 80 % of the commanded displacement (or turn) counted from the
  first step (the walk's start plus the 0.5 s queue time). The engine clips the command to
  its limits (``--reach-limits``: those of the legs' reach instead of the defaults).
- ``pushes``: a 1.5 N s push (0.1 s pulse on the torso) in each of 8 directions, 3.5 s after
  the walk's start, on the spot, forward at 0.1 m/s and forward at 0.25 m/s, then 4 s;
  survived without a fall (the walks of the pushes and the balls have the legs' reach as
  their command limits, so 0.25 m/s is walked, not clipped to the default 0.2 m/s). The
  pushes (and the balls) of one robot and gait start from one
  copy of the walk up to the disturbance (``Simulation.start_run``; bit for bit a whole
  run).
- ``ball``: the pendulum ball from behind at 1.89 J (thesis 6.3.3) on the spot and forward at
  0.12 m/s, and the survival against the ball's energy from 1 J up.

Seeds default to the held-out 10-29 (choices were made on 0-9). Usage::

    python benchmarks/step_adjustment.py speeds --seeds 10-29 --jobs 2
    python benchmarks/step_adjustment.py pushes --preset harsh --seeds 10-29
    python benchmarks/step_adjustment.py ball --energies 1,1.89,2.5,3,4
    python benchmarks/step_adjustment.py recovery --seed 2 --out docs/step-adjustment
    python benchmarks/step_adjustment.py speeds --reach-limits --commands "0.2,0,0;0,0.1,0" \
        --set swing.step_height=0.02 --set swing.horizontal_end_fraction=0.9

``--commands`` replaces the speed targets by other commands; ``--set path=value`` (repeated)
overrides one engine setting, e.g. the thesis' swing and the 30 mm slowdown of
``docs/balance-design.md`` section 11's "before".

``recovery`` walks one push with the adjustment on and off (same robot, same push) and
writes the video of the adjusted walk and a figure of the true capture point against the
support polygon through the recovery.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
from balance_design import apply_overrides, parse_value  # the benchmarks' --set, one parser

#: Standing before the command [s], as the experiments' protocol.
LEAD_IN = 1.5
#: The first step starts the planner's queue time after the command [s] (thesis 4.5).
QUEUE = 0.5
#: Speed commands: name -> (vx, vy, vtheta); the issue's targets.
SPEEDS = {"forward 0.35 m/s": (0.35, 0.0, 0.0), "backward 0.20 m/s": (-0.2, 0.0, 0.0),
          "sideways 0.20 m/s": (0.0, 0.2, 0.0), "turn 1.5 rad/s": (0.0, 0.0, 1.5)}
#: Push modes: name -> forward speed [m/s].
MODES = {"on the spot": 0.0, "forward 0.1 m/s": 0.1, "forward 0.25 m/s": 0.25}
DIRECTIONS = tuple(k * math.pi / 4.0 for k in range(8))
PUSH_AFTER = 3.5
PUSH_IMPULSE = 1.5


def seeds_arg(text: str) -> list[int]:
    """``10-29`` or ``1,2,3``."""
    if "-" in text:
        a, b = text.split("-")
        return list(range(int(a), int(b) + 1))
    return [int(v) for v in text.split(",")]


def set_arg(text: str) -> tuple[str, object]:
    """``path=value``: a dotted WalkConfig field and its value (``balance_design``'s parse)."""
    path, _, value = text.partition("=")
    if not path or not value:
        raise argparse.ArgumentTypeError(f"expected path=value, got {text!r}")
    return path, parse_value(value)


def _engine(preset: str, adjust: bool, seed: int, scene=None, reach_limits: bool = False,
            pitch_gain: float | None = None, sets: tuple = ()):
    from naogait.engine import WalkEngine
    from naogait.model import NaoModel
    from naogait.sim import Simulation, walk_config_for

    model = NaoModel.default()
    config = apply_overrides(dataclasses.replace(walk_config_for(preset),
                                                 step_adjustment=adjust), dict(sets))
    if pitch_gain is not None:  # the swing sole's pitch feedback (swing_levelling eq. (3))
        config = dataclasses.replace(config, swing_levelling_control=dataclasses.replace(
            config.swing_levelling_control, pitch_gain=pitch_gain))
    if reach_limits:  # the command limits of the legs' reach (naogait.walk.speed_limits)
        config = dataclasses.replace(config, command=None)
    engine = WalkEngine(model, config)
    sim = Simulation(model, preset=preset, seed=seed, period=config.period, scene=scene)
    return engine, sim


def speed_walk(job: dict) -> dict:
    """30 s at one command: fell, and the progress from the first step."""
    engine, sim = _engine(job["preset"], job["adjust"], job["seed"],
                          reach_limits=job["reach_limits"], pitch_gain=job.get("pitch_gain"),
                          sets=job.get("sets", ()))
    command = tuple(job["command"])
    duration = job["duration"]
    track: dict = {"start": None, "yaw": 0.0, "last": None}

    def ground_pose(s) -> tuple[float, float, float]:
        p = s.mj_data.xpos[s.index.torso_body]
        return float(p[0]), float(p[1]), float(s.torso_yaw())

    def on_cycle(s, frame, cmd) -> None:  # the yaw unwrapped, from the first step
        x, y, yaw = ground_pose(s)
        if track["start"] is None:
            if s.time >= LEAD_IN + QUEUE:
                track["start"], track["last"] = (x, y, yaw), yaw
            return
        track["yaw"] += math.remainder(yaw - track["last"], math.tau)
        track["last"] = yaw

    result = sim.run(engine, LEAD_IN + duration, command=[(0.0, None), (LEAD_IN, command)],
                     on_cycle=on_cycle, stop_after_fall=0.0)  # fmt: skip
    start = track["start"] or ground_pose(sim)
    end = ground_pose(sim)
    walked = duration - QUEUE
    c, s_ = math.cos(start[2]), math.sin(start[2])
    dx, dy = end[0] - start[0], end[1] - start[1]
    along = (c * dx + s_ * dy, -s_ * dx + c * dy, track["yaw"])  # in the start's frame
    vx, vy, vt = command
    norm = math.hypot(vx, vy)
    if vt != 0.0:
        progress = along[2] / (vt * walked)
    elif norm > 0.0:
        progress = (along[0] * vx + along[1] * vy) / (norm * norm * walked)
    else:  # on the spot nothing is asked: 1, as the experiments' progress
        progress = 1.0
    return {**job, "fell": bool(result.fell), "progress": float(progress),
            "passed": bool(not result.fell and progress >= 0.8)}


def _check_walked(engine, vx: float) -> None:
    """Refuse a forward speed [m/s] the engine's command limits would clip.

    Raises:
        ValueError: the limits clip ``vx``: the walk would go at another speed.
    """
    from naogait.walk.command import clip_command

    if clip_command(vx, 0.0, 0.0, engine.command_limits)[1]:
        raise ValueError(f"forward {vx} m/s is beyond the command limits "
                         f"{engine.command_limits}")


def _lead_in(job: dict, duration: float):
    """The walk of ``job`` up to the disturbance, shared by every disturbance of the job.

    The walk runs with the legs' reach as its command limits (``WalkConfig(command=None)``):
    the engine's default ellipsoid (0.2 m/s forward) would clip the 0.25 m/s mode to
    0.2 m/s. On the spot and at 0.1 m/s the two limits give the same walk.

    Raises:
        ValueError: the reach limits would still clip the job's speed.
    """
    engine, sim = _engine(job["preset"], job["adjust"], job["seed"], reach_limits=True,
                          pitch_gain=job.get("pitch_gain"), sets=job.get("sets", ()))
    _check_walked(engine, job["vx"])
    run = sim.start_run(engine, duration, command=[(0.0, None), (LEAD_IN, (job["vx"], 0.0, 0.0))],
                        stop_after_fall=0.0)  # fmt: skip
    run.run_until(LEAD_IN + job.get("push_after", PUSH_AFTER))
    return run


def _disturbed(run, disturbance) -> object:
    """A copy of the lead-in with ``disturbance``, run to the end (bit for bit a whole run)."""
    copy = run.snapshot()
    if not copy.ended:
        copy.add_disturbance(disturbance)
        copy.run_until()
    return copy.finish()


def push_walk(job: dict) -> list[dict]:
    """Pushes in every direction of ``job["directions"]``: survived or not."""
    from naogait.sim import Push

    t = LEAD_IN + job.get("push_after", PUSH_AFTER)
    run = _lead_in(job, t + 4.0)
    out = []
    for direction in job["directions"]:
        result = _disturbed(run, Push(time=t, impulse=job["impulse"], direction=direction))
        out.append({**job, "direction": direction, "fell": bool(result.fell),
                    "fell_before_push": bool(result.fell and result.fall_time < t)})
    return out


def ball_walk(job: dict) -> list[dict]:
    """The pendulum ball from behind at each of ``job["energies"]``: survived or not."""
    from naogait.sim import PendulumBall

    t = LEAD_IN + PUSH_AFTER
    run = _lead_in(job, t + 5.0)
    return [{**job, "energy": energy,
             "fell": bool(_disturbed(run, PendulumBall(t, side="back", energy=energy)).fell)}
            for energy in job["energies"]]  # fmt: skip


def recovery(preset: str, seed: int, vx: float, impulse: float, direction: float,
             out: Path) -> dict:
    """One push with the adjustment on and off: video (on) and capture-point figure (both)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Polygon

    from naogait.physics import GRAVITY
    from naogait.sim import Push
    from naogait.sim.builder import SceneConfig

    out.mkdir(parents=True, exist_ok=True)
    push_time = LEAD_IN + PUSH_AFTER
    fig, axes = plt.subplots(1, 2, figsize=(11, 5.5), sharex=True, sharey=True)
    summary = {}
    # the camera in front of the robot (it walks along +x), a little to its right, for a
    # push with a sideways part: a sideways step shows; for a push forward or backward at its
    # right side, a little ahead: the adjusted stride shows (the camera does not touch the
    # physics)
    sagittal = abs(math.cos(direction)) > 0.9
    scene = SceneConfig(camera_offset=(0.35, -1.1, 0.3) if sagittal else (1.1, -0.35, 0.3))
    for ax, adjust in zip(axes, (False, True), strict=True):
        engine, sim = _engine(preset, adjust, seed, scene, reach_limits=True)
        _check_walked(engine, vx)
        omega = math.sqrt(GRAVITY / engine.config.posture.com_height)
        corners = {}
        for side in ("left", "right"):
            x0, x1, y0, y1 = sim.model.foot.sole_rectangle(side)
            corners[side] = np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]])
        rows, soles, last = [], [], {"com": None, "support": None}

        def on_cycle(s, frame, cmd, rows=rows, soles=soles, last=last, omega=omega,
                     engine=engine, corners=corners) -> None:
            t = engine.telemetry
            if t is None or not (push_time - 0.5 <= s.time <= push_time + 2.5):
                return
            com = s.truth.com(s.mj_data)
            velocity = (com - last["com"]) / s.period if last["com"] is not None else 0 * com
            last["com"] = com
            xi = com[:2] + velocity[:2] / omega
            rows.append((s.time, *xi, float(np.hypot(*t.step_offset))))
            if t.support != last["support"]:
                last["support"] = t.support
                pos, rot = s.truth.sole_pose(s.mj_data, t.support)
                soles.append((s.time, pos[:2] + corners[t.support] @ rot[:2, :2].T))

        push = Push(time=push_time, impulse=impulse, direction=direction)
        video = str(out / "recovery.mp4") if adjust else None
        result = sim.run(engine, push_time + 2.5, video=video, on_cycle=on_cycle,
                         command=[(0.0, None), (LEAD_IN, (vx, 0.0, 0.0))],
                         disturbances=[push])  # fmt: skip
        a = np.array(rows)
        colours = plt.cm.viridis(np.linspace(0, 1, len(soles)))
        for (t0, poly), colour in zip(soles, colours, strict=True):
            ax.add_patch(Polygon(poly, closed=True, fill=False, edgecolor=colour, lw=1.5))
            ax.text(*poly.mean(axis=0), f"{t0 - push_time:+.2f}", fontsize=6, ha="center")
        if len(a):
            after = a[:, 0] >= push_time
            ax.plot(a[~after, 1], a[~after, 2], color="0.6", lw=1, label="before the push")
            ax.plot(a[after, 1], a[after, 2], color="tab:red", lw=1.5,
                    label="capture point after the push")
        outcome = (f"fell {result.fall_time - push_time:.2f} s after the push" if result.fell
                   else "survived")
        ax.set_title(f"step adjustment {'on' if adjust else 'off'}: {outcome}")
        ax.set_aspect("equal")
        ax.set_xlabel("x [m]")
        ax.legend(loc="lower right", fontsize=7)
        summary["on" if adjust else "off"] = {
            "fell": bool(result.fell),
            "largest_adjustment_mm": float(a[:, 3].max() * 1e3) if len(a) else 0.0}
    axes[0].set_ylabel("y [m]")
    fig.suptitle(f"{impulse:g} N s push toward {math.degrees(direction):.0f} deg at "
                 f"{vx:g} m/s ({preset}, seed {seed}); soles at each support exchange, "
                 f"labelled with the time from the push [s]", fontsize=9)
    fig.tight_layout()
    fig.savefig(out / "recovery.png", dpi=120)
    return summary


def run_all(function, jobs: list[dict], workers: int) -> list[dict]:
    with ProcessPoolExecutor(workers) as pool:
        return list(pool.map(function, jobs, chunksize=1))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("part", choices=["speeds", "pushes", "ball", "recovery"])
    parser.add_argument("--preset", default="thesis")
    parser.add_argument("--seeds", type=seeds_arg, default=list(range(10, 30)))
    parser.add_argument("--duration", type=float, default=30.0, help="speeds: walk [s]")
    parser.add_argument("--energies", default="1.89", help="ball: energies [J], comma list")
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--reach-limits", action="store_true",
                        help="speeds: the command limits of the legs' reach (command=None)")
    parser.add_argument("--pitch-gain", type=float, default=None,
                        help="the swing sole's pitch feedback gain (0: off; default: the "
                             "engine's)")
    parser.add_argument("--commands", default=None,
                        help='speeds: "vx,vy,vt;..." instead of the targets')
    parser.add_argument("--set", dest="sets", type=set_arg, action="append", default=[],
                        help="override an engine setting: path=value (repeatable)")
    parser.add_argument("--json", type=Path)
    parser.add_argument("--seed", type=int, default=2, help="recovery: the robot")
    parser.add_argument("--vx", type=float, default=0.1, help="recovery: speed [m/s]")
    parser.add_argument("--impulse", type=float, default=None,
                        help="recovery (default 2.0) and pushes (default 1.5): [N s]")
    parser.add_argument("--direction", type=float, default=90.0, help="recovery: [deg]")
    parser.add_argument("--directions", default=None,
                        help="pushes: directions [deg], comma list (default: all 8)")
    parser.add_argument("--push-after", type=float, default=PUSH_AFTER,
                        help=f"pushes: the push's time after the walk's start [s] (default "
                             f"{PUSH_AFTER:g})")
    parser.add_argument("--adjustment", choices=["both", "on", "off"], default="both",
                        help="run with the step adjustment on, off or both (default)")
    parser.add_argument("--out", type=Path, default=Path("out/step-adjustment"))
    args = parser.parse_args()
    if args.part == "recovery":
        impulse = 2.0 if args.impulse is None else args.impulse
        print(json.dumps(recovery(args.preset, args.seed, args.vx, impulse,
                                  math.radians(args.direction), args.out)))
        return
    rows, out = [], []
    directions = DIRECTIONS if args.directions is None else tuple(
        math.radians(float(d)) for d in args.directions.split(","))
    for adjust in {"both": (False, True), "on": (True,), "off": (False,)}[args.adjustment]:
        label = "step adjustment " + ("on" if adjust else "off")
        if args.part == "speeds":
            speeds = SPEEDS if args.commands is None else {
                c: tuple(float(v) for v in c.split(",")) for c in args.commands.split(";")}
            for name, command in speeds.items():
                jobs = [{"preset": args.preset, "adjust": adjust, "seed": s,
                         "command": command, "duration": args.duration,
                         "reach_limits": args.reach_limits, "pitch_gain": args.pitch_gain,
                         "sets": args.sets} for s in args.seeds]  # fmt: skip
                res = run_all(speed_walk, jobs, args.jobs)
                out += res
                rows.append((label, name, f"{sum(r['passed'] for r in res)}/{len(res)}",
                             f"{sum(r['fell'] for r in res)}",
                             f"{np.median([r['progress'] for r in res]):.2f}"))
        elif args.part == "pushes":
            for mode, vx in MODES.items():
                jobs = [{"preset": args.preset, "adjust": adjust, "seed": s, "vx": vx,
                         "impulse": PUSH_IMPULSE if args.impulse is None else args.impulse,
                         "directions": directions, "push_after": args.push_after,
                         "pitch_gain": args.pitch_gain, "sets": args.sets}
                        for s in args.seeds]  # fmt: skip
                res = [r for walks in run_all(push_walk, jobs, args.jobs) for r in walks]
                out += res
                for direction in directions:
                    these = [r for r in res if r["direction"] == direction]
                    survived = sum(not r["fell"] for r in these)
                    early = sum(r["fell_before_push"] for r in these)
                    rows.append((label, mode, f"{math.degrees(direction):.0f}",
                                 f"{survived}/{len(these)}", str(early)))
        else:
            energies = [float(e) for e in args.energies.split(",")]
            for mode, vx in (("on the spot", 0.0), ("forward 0.12 m/s", 0.12)):
                jobs = [{"preset": args.preset, "adjust": adjust, "seed": s, "vx": vx,
                         "energies": energies, "pitch_gain": args.pitch_gain,
                         "sets": args.sets} for s in args.seeds]  # fmt: skip
                res = [r for walks in run_all(ball_walk, jobs, args.jobs) for r in walks]
                out += res
                for energy in energies:
                    these = [r for r in res if r["energy"] == energy]
                    rows.append((label, mode, f"{energy:g}",
                                 f"{sum(not r['fell'] for r in these)}/{len(these)}"))
    headers = {"speeds": ("configuration", "command", "passed", "falls", "median progress"),
               "pushes": ("configuration", "mode", "direction [deg]", "survived",
                          "fell before the push"),
               "ball": ("configuration", "mode", "energy [J]", "survived")}[args.part]
    print(f"{args.part}, preset {args.preset}, seeds {args.seeds[0]}-{args.seeds[-1]}")
    print("| " + " | ".join(headers) + " |")
    print("|" + "---|" * len(headers))
    for row in rows:
        print("| " + " | ".join(row) + " |")
    if args.json:
        args.json.write_text(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
