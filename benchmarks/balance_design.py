"""The balance design's sweeps and measurements behind ``docs/balance-design.md``.

Every run is the thesis' protocol of one walk (``naogait.experiments.rig``: the simulated
robot of a seed, its IMU offsets from a standing calibration run, 1.5 s standing, then the
command) with one controller configuration and optional overrides of the engine's settings.
Per run it reports: the fall and when, the gyro std of 6.2, the true loaded sole's tilt
(95th percentile and largest, before any fall), the estimator's RMS error against the true
support-sole tilt (roll, pitch; closed loop, walking), and the largest AM shift.

Usage::

    python benchmarks/balance_design.py sweep --controller am --steps 0 0.05 \\
        --set angular_momentum_control.gain_sagittal=0,1,2.5 --seeds 0-9 --jobs 2
    python benchmarks/balance_design.py sweep --controller am_timing --speed 0.15,0,0 ...

``--set path=v1,v2`` sweeps a dotted ``WalkConfig`` path over values (several ``--set`` give
their product). ``--steps`` are forward step lengths [m] of the 6.2 protocol (each becomes a
speed at the 0.25 s step); ``--speed vx,vy,vtheta`` gives a command directly. Seeds 0-9 are
the training seeds of every choice (the held-out 10-29 only go through ``naogait
reproduce`` and ``held-out``). Output: one table row per configuration and command, plus
``--json`` records.

``held-out`` is the fixed report on the held-out seeds (default 10-29): every configuration
(the engine's defaults, AM + timing, AM, open loop) walking on the spot, forward at 0.08,
0.15 and 0.2 m/s and sideways at 0.1 m/s, undisturbed::

    python benchmarks/balance_design.py held-out --duration 20 --jobs 2

``held-out --set path=value`` reports the engine's defaults with one value per setting (a
variant, e.g. without one of the defaults' additions) on the same walks.
"""

from __future__ import annotations

import argparse
import dataclasses
import itertools
import json
import math
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

#: When a sweep's push starts, after the walk's start [s]: three seconds, twelve steps, once
#: the gait has settled.
PUSH_AFTER = 3.0


def parse_value(text: str):
    """A ``--set`` value: bool, ``None``, number or string."""
    if text in ("none", "None"):
        return None
    if text in ("true", "True"):
        return True
    if text in ("false", "False"):
        return False
    try:
        return float(text)
    except ValueError:
        return text


def apply_overrides(config, overrides: dict):
    """``config`` with dotted-path fields replaced, e.g. ``{"attitude.gyro_rate_noise": 0.1}``."""
    for path, value in overrides.items():
        parts = path.split(".")
        chain = [config]
        for name in parts[:-1]:
            chain.append(getattr(chain[-1], name))
        new = dataclasses.replace(chain[-1], **{parts[-1]: value})
        for parent, name in zip(reversed(chain[:-1]), reversed(parts[:-1]), strict=True):
            new = dataclasses.replace(parent, **{name: new})
        config = new
    return config


def engine_config(controller: str, overrides: dict, preset: str = "thesis"):
    """The experiments' configuration ``controller`` (or ``"default"``, the engine's own
    defaults for the simulated robot, ``naogait.sim.walk_config_for(preset)``, with its
    additions beyond the thesis) with ``overrides``."""
    from naogait.experiments import rig
    from naogait.sim import walk_config_for

    config = (walk_config_for(preset) if controller == "default"
              else rig.controller_config(controller)[0])  # fmt: skip
    return apply_overrides(config, overrides)


def walk_setup(job: dict):
    """The model, simulation and engine of ``job``, and the lead-in [s].

    The feedback configurations start with the IMU offsets of a standing run of the same
    robot with the same settings (the experiments' protocol, ``naogait.experiments.rig``).
    """
    from naogait.engine import WalkEngine
    from naogait.experiments import rig
    from naogait.sim import Simulation

    preset = job.get("preset", "thesis")
    config = engine_config(job["controller"], job["overrides"], preset)
    model = rig._model()
    calibration = None
    if job["controller"] != "open_loop":
        standing = WalkEngine(model, config)
        Simulation(model, preset=preset, seed=job["seed"], period=config.period).run(
            standing, rig.DEFAULT_TRIAL.calibration_time)
        calibration = standing.attitude.calibration
    sim = Simulation(model, preset=preset, seed=job["seed"], period=config.period)
    engine = WalkEngine(model, config, calibration=calibration)
    return model, sim, engine, rig.DEFAULT_TRIAL.lead_in


def run_walk(job: dict) -> dict:
    """One walk; ``job`` has controller, overrides, seed, command, duration, preset."""
    from naogait.model.transforms import roll_pitch

    _, sim, engine, lead_in = walk_setup(job)
    rows: list[tuple] = []

    def on_cycle(s, frame, cmd) -> None:
        t = engine.telemetry
        if t is None or t.state != "walking" or s.time < lead_in + 0.5:
            return
        _, rot = s.truth.sole_pose(s.mj_data, t.support)
        roll, pitch = roll_pitch(rot)
        closed = bool(t.closed_loop)
        rows.append((roll, pitch, float(t.sole_tilt[0]) if closed else math.nan,
                     float(t.sole_tilt[1]) if closed else math.nan,
                     float(np.hypot(*t.am_shift))))

    result = sim.run(engine, lead_in + job["duration"], on_cycle=on_cycle,
                     command=[(0.0, None), (lead_in, tuple(job["command"]))],
                     disturbances=push_of(job, lead_in), stop_after_fall=0.0)  # fmt: skip
    a = np.array(rows, dtype=float).reshape(-1, 5)
    true_tilt = np.degrees(np.hypot(a[:, 0], a[:, 1]))
    err = np.degrees(a[:, 2:4] - a[:, 0:2])
    err = err[np.all(np.isfinite(err), axis=1)]
    rms = np.sqrt(np.mean(err**2, axis=0)) if len(err) else np.full(2, np.nan)
    return {**{k: job[k] for k in ("controller", "overrides", "seed", "command", "push")},
            "fell": bool(result.fell),
            "fall_time": float(result.fall_time - lead_in) if result.fell else None,
            "gyro_std": float(result.gyro_std),
            "tilt_p95_deg": float(np.percentile(true_tilt, 95)) if len(a) else math.nan,
            "tilt_max_deg": float(true_tilt.max()) if len(a) else math.nan,
            "rms_roll_deg": float(rms[0]), "rms_pitch_deg": float(rms[1]),
            "am_shift_max_mm": float(a[:, 4].max() * 1e3) if len(a) else 0.0}  # fmt: skip


def push_of(job: dict, lead_in: float) -> list:
    """The job's push, ``[impulse N s, direction]``, ``PUSH_AFTER`` after the walk's start,
    as the simulator's disturbance list; empty without one."""
    from naogait.sim import Push

    if not job.get("push"):
        return []
    impulse, direction = job["push"]
    return [Push(time=lead_in + PUSH_AFTER, impulse=impulse, direction=direction)]


def trace(job: dict, every: int = 5) -> list[str]:
    """A per-cycle log of one walk (every ``every``-th cycle after the lead-in), as text.

    Columns: time after the walk's start [s], support side and phase, the true and estimated
    support-sole roll and pitch [deg], the AM shift applied this cycle [mm], the true CoM
    minus the planned one (the model's CoM of the commanded angles) in the support sole's
    frame [mm], the true ZMP minus the reference ZMP (world x, y) [mm], and the torso's
    pitch and roll [deg].
    """
    from naogait.model.transforms import roll_pitch

    model, sim, engine, lead_in = walk_setup(job)
    probe: list[tuple] = []

    def on_cycle(s, frame, cmd) -> None:
        t = engine.telemetry
        pos, rot = s.truth.sole_pose(s.mj_data, t.support)
        # CoM in the support sole's frame: true (simulator) against planned (the model's
        # CoM of the commanded joint angles, what the IK aimed at)
        true_com = rot.T @ (s.truth.com(s.mj_data) - pos)
        plan_com = model.forward_kinematics(cmd.positions, t.support).com
        probe.append((t.support[0], t.phase, t.state[:4], *roll_pitch(rot), *t.sole_tilt,
                      *t.am_shift, true_com[0] - plan_com[0], true_com[1] - plan_com[1]))

    result = sim.run(engine, lead_in + job["duration"], on_cycle=on_cycle,
                     command=[(0.0, None), (lead_in, tuple(job["command"]))],
                     disturbances=push_of(job, lead_in), stop_after_fall=0.1)  # fmt: skip
    log = result.log
    d = np.degrees
    lines = ["    t s  ph   st   | true r    p | est r    p | AM mm x  y "
             "| CoM-plan in sole, mm x y | ZMP-ref world mm x y | torso p  r"]
    for k, (side, phase, state, r, p, er, ep, ax, ay, cx, cy) in enumerate(probe):
        time = log["time"][k] - lead_in
        if time < -0.2 or k % every:
            continue
        c = np.array([cx, cy]) * 1e3
        z = (log["zmp"][k, :2] - log["zmp_ref"][k, :2]) * 1e3
        rpy = d(log["torso_rpy"][k])
        lines.append(f"{time:5.2f} {side} {phase:4.2f} {state} | {d(r):5.1f} {d(p):5.1f} | "
                     f"{d(er):5.1f} {d(ep):5.1f} | {ax * 1e3:5.2f} {ay * 1e3:5.2f} | "
                     f"{c[0]:6.1f} {c[1]:6.1f} | {z[0]:6.1f} {z[1]:6.1f} | "
                     f"{rpy[1]:5.1f} {rpy[0]:5.1f}")
    lines.append(f"fell: {result.fell}, at {result.fall_time}")
    return lines


def seeds_arg(text: str) -> list[int]:
    if "-" in text:
        lo, hi = text.split("-")
        return list(range(int(lo), int(hi) + 1))
    return [int(s) for s in text.split(",")]


def _sweep_key(r: dict) -> tuple[str, ...]:
    return json.dumps(r["overrides"]), str(tuple(r["command"])), str(r.get("push") or "-")


def summarise(records: list[dict], key=_sweep_key,
              labels: tuple[str, ...] = ("settings", "command", "push")) -> list[str]:
    """One table row per group of records (``key(record)``, labelled ``labels``), in the
    order the groups first appear: falls, fall times, medians of the gyro std, the loaded
    sole's tilt and the estimator's RMS error."""
    groups: dict[tuple, list[dict]] = {}
    for r in records:
        groups.setdefault(key(r), []).append(r)
    lines = ["| " + " | ".join(labels) + " | falls | fall times [s] | gyro std | "
             "tilt p95 [deg] | est RMS roll/pitch [deg] |", "|---" * (len(labels) + 5) + "|"]
    for group, rs in groups.items():
        falls = sum(r["fell"] for r in rs)
        times = sorted(round(r["fall_time"], 1) for r in rs if r["fell"])
        gs = np.median([r["gyro_std"] for r in rs])
        tp = np.median([r["tilt_p95_deg"] for r in rs])
        rr = np.nanmedian([r["rms_roll_deg"] for r in rs])
        rp = np.nanmedian([r["rms_pitch_deg"] for r in rs])
        lines.append("| " + " | ".join(group) + f" | {falls}/{len(rs)} | {times} | {gs:.3f} | "
                     f"{tp:.2f} | {rr:.2f} / {rp:.2f} |")
    return lines


#: The fixed walks of the held-out report: on the spot, the 6.2 forward step sizes at the
#: 0.25 s step (0.08, 0.15 and 0.2 m/s) and 0.1 m/s sideways.
HELD_OUT_COMMANDS = ((0.0, 0.0, 0.0), (0.08, 0.0, 0.0), (0.15, 0.0, 0.0), (0.2, 0.0, 0.0),
                     (0.0, 0.1, 0.0))
#: Its configurations: the engine's defaults and the thesis' three.
HELD_OUT_CONTROLLERS = ("default", "am_timing", "am", "open_loop")


def held_out(seeds: list[int], duration: float, jobs: int, json_path: Path | None,
             overrides: dict | None = None) -> None:
    """The undisturbed walks of ``HELD_OUT_COMMANDS`` for every configuration on the
    held-out seeds: falls, the loaded sole's tilt, the gyro std and the estimator's error.
    A measurement, no choice: nothing in it is swept. With ``overrides`` (one value per
    setting) only the engine's defaults run, with them: the report of a variant, such as
    the defaults without one of their additions."""
    if any(s < 10 for s in seeds):
        raise SystemExit("the held-out report runs on seeds 10-29 only")
    controllers = ("default",) if overrides else HELD_OUT_CONTROLLERS
    jobs_list = [{"controller": c, "overrides": overrides or {}, "seed": s, "command": cmd,
                  "duration": duration, "preset": "thesis", "push": None}
                 for c in controllers for cmd in HELD_OUT_COMMANDS for s in seeds]
    with ProcessPoolExecutor(jobs) as pool:
        records = list(pool.map(run_walk, jobs_list))
    lines = summarise(records, key=lambda r: (r["controller"], str(tuple(r["command"]))),
                      labels=("configuration", "command"))
    print("\n".join(lines), flush=True)
    if json_path:
        json_path.write_text(json.dumps(records, indent=1))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("part", choices=["sweep", "trace", "held-out"])
    parser.add_argument("--controller", default="am")
    parser.add_argument("--preset", default="thesis")
    parser.add_argument("--set", action="append", default=[], dest="sets")
    parser.add_argument("--steps", type=float, nargs="*", default=[])
    parser.add_argument("--sidesteps", type=float, nargs="*", default=[])
    parser.add_argument("--speed", action="append", default=[])
    parser.add_argument("--seeds", type=seeds_arg, default=None,
                        help="default: the training seeds 0-9 (sweep, trace), the held-out "
                             "10-29 (held-out)")
    parser.add_argument("--duration", type=float, default=20.0)
    parser.add_argument("--push", action="append", default=[],
                        help="IMPULSE,DIRECTION (N s; forward/backward/left/right or rad), "
                             f"{PUSH_AFTER} s after the walk starts; repeat for several")
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--json", type=Path)
    parser.add_argument("--every", type=int, default=5, help="trace: every n-th cycle")
    args = parser.parse_args()
    if args.part == "held-out":
        overrides = {}
        for item in args.sets:
            path, value = item.split("=")
            if "," in value:
                parser.error("held-out: one value per --set (it reports, it does not sweep)")
            overrides[path] = parse_value(value)
        seeds = list(range(10, 30)) if args.seeds is None else args.seeds
        if any(s < 10 for s in seeds):  # asked for training seeds: refused, not replaced
            parser.error("held-out reports on the held-out seeds 10-29 only")
        held_out(seeds, args.duration, args.jobs, args.json, overrides)
        return
    if args.seeds is None:
        args.seeds = list(range(10))
    if any(s >= 10 for s in args.seeds):
        parser.error("design sweeps use the training seeds 0-9 only")
    step_duration = 0.25
    commands = [(s / step_duration, 0.0, 0.0) for s in args.steps]
    commands += [(0.0, s / (2 * step_duration), 0.0) for s in args.sidesteps]
    commands += [tuple(float(v) for v in s.split(",")) for s in args.speed]
    commands = commands or [(0.0, 0.0, 0.0)]
    axes = []
    for item in args.sets:
        path, values = item.split("=")
        axes.append([(path, parse_value(v)) for v in values.split(",")])
    variants = [dict(combo) for combo in itertools.product(*axes)] if axes else [{}]
    pushes = [[float(p.split(",")[0]), parse_value(p.split(",")[1])] for p in args.push]
    pushes = pushes or [None]
    jobs = [{"controller": args.controller, "overrides": v, "seed": s, "command": c,
             "duration": args.duration, "preset": args.preset, "push": push}
            for v in variants for c in commands for push in pushes for s in args.seeds]
    if args.part == "trace":
        print("\n".join(trace(jobs[0], args.every)))
        return
    records = []
    with ProcessPoolExecutor(args.jobs) as pool:
        for r in pool.map(run_walk, jobs):
            records.append(r)
    print("\n".join(summarise(records)), flush=True)
    if args.json:
        args.json.write_text(json.dumps(records, indent=1))


if __name__ == "__main__":
    main()
