"""Walking to a pose on the simulated NAO: arrival errors against the truth, falls, time.

For each seed, the robot of that seed (its model error, calibration and noise) walks to the
seeded random target of that seed (``naogait.sim.walk_to.random_target``: within 2 m,
heading within +-pi) with the engine's defaults for the preset (``walk_config_for``), and
the arrival is measured against the simulator's truth (the torso's ground pose in the frame
of its pose at the start). Reported: per seed the target, the status, the true errors, the
error the measured odometry still saw, the time to arrive; over the seeds the median and
largest errors, the falls, and the time to arrive against the straight-line distance (a
least-squares line).

The path controller's settings were chosen on seeds 0-9; the held-out seeds are 10-19.

Usage::

    python benchmarks/walk_to.py --preset thesis --seeds 10-19 [--json] [--jobs 2]
        [--plots out/walk_to]

About 10 s of wall time per seed on ``ideal``, 20 s on ``thesis`` (one core).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

#: The issue's targets: median and largest position [m] and heading [rad] errors.
TARGETS = {"median_position_m": 0.03, "max_position_m": 0.06,
           "median_heading_rad": math.radians(3.0), "max_heading_rad": math.radians(6.0)}


def parse_seeds(text: str) -> list[int]:
    """``"10-19"``, ``"0,3,5"`` or a mix (``"0-2,7"``)."""
    seeds: list[int] = []
    for part in text.split(","):
        lo, _, hi = part.partition("-")
        seeds.extend(range(int(lo), int(hi or lo) + 1))
    return seeds


def one(preset: str, seed: int, duration: float, plots: str | None) -> dict:
    """Walk the robot of ``seed`` to its target; the row of the table."""
    from naogait.engine import WalkEngine
    from naogait.model import NaoModel
    from naogait.sim import Simulation, walk_config_for
    from naogait.sim.walk_to import random_target, run_walk_to

    model = NaoModel.default()
    engine = WalkEngine(model, walk_config_for(preset))
    sim = Simulation(model, preset=preset, seed=seed, period=engine.period)
    target = random_target(seed)
    t0 = time.perf_counter()
    result = run_walk_to(sim, engine, target, duration)
    row = result.metrics()
    progress = result.progress
    row.update(seed=seed, wall_s=time.perf_counter() - t0,
               odometry_position_m=None if progress is None else progress.remaining_distance,
               odometry_heading_rad=None if progress is None else progress.remaining_heading)
    if plots is not None:
        from naogait.plotting.path import plot_walk_to

        out = Path(plots) / f"walk_to_{preset}_seed{seed}.png"
        plot_walk_to(result, out, model.foot.sole_rectangle("left"),
                     title=f"walk to ({target[0]:.2f}, {target[1]:.2f}, {target[2]:.2f}), "
                           f"{preset}, seed {seed}")
        row["plot"] = str(out)
    return row


def summarize(rows: list[dict]) -> dict:
    """Median and largest errors, falls, and the time to arrive against the distance."""
    position = [r["position_error_m"] for r in rows]
    heading = [abs(r["heading_error_rad"]) for r in rows]
    arrived = [r for r in rows if r["arrived"]]
    summary = {
        "seeds": [r["seed"] for r in rows], "arrived": len(arrived),
        "falls": sum(r["fell"] for r in rows),
        "median_position_m": statistics.median(position), "max_position_m": max(position),
        "median_heading_rad": statistics.median(heading), "max_heading_rad": max(heading),
    }  # fmt: skip
    summary["met"] = {k: summary[k] <= v for k, v in TARGETS.items()}
    summary["met"]["no_fall"] = summary["falls"] == 0
    if len(arrived) >= 2:
        d = [r["target_distance_m"] for r in arrived]
        t = [r["time_to_arrive_s"] for r in arrived]
        slope, intercept = statistics.linear_regression(d, t)
        summary["time_vs_distance"] = {"intercept_s": intercept, "slope_s_per_m": slope,
                                       "median_s_per_m": statistics.median(
                                           ti / max(di, 1e-9) for di, ti in zip(d, t,
                                                                                 strict=True))}
    return summary


def table(preset: str, rows: list[dict], summary: dict) -> str:
    """The rows and the summary as Markdown."""
    lines = [f"### {preset}, seeds {summary['seeds'][0]}-{summary['seeds'][-1]}", "",
             "| seed | target (x, y, theta) | distance [m] | status | fell | error [cm] | "
             "heading error [deg] | odometry's error [cm] | time to arrive [s] |",
             "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        x, y, th = r["target"]
        odo = r["odometry_position_m"]
        arrive = r["time_to_arrive_s"]
        lines.append(
            f"| {r['seed']} | ({x:.2f}, {y:.2f}, {th:.2f}) | {r['target_distance_m']:.2f} | "
            f"{r['status']} | {'yes' if r['fell'] else 'no'} | "
            f"{100 * r['position_error_m']:.1f} | {math.degrees(r['heading_error_rad']):.1f} | "
            f"{'-' if odo is None else f'{100 * odo:.1f}'} | "
            f"{'-' if arrive is None else f'{arrive:.1f}'} |")
    s = summary
    lines += ["", f"- arrived {s['arrived']} of {len(rows)}, falls {s['falls']}",
              f"- position error: median {100 * s['median_position_m']:.1f} cm, largest "
              f"{100 * s['max_position_m']:.1f} cm (targets 3 and 6 cm)",
              f"- heading error: median {math.degrees(s['median_heading_rad']):.1f} deg, "
              f"largest {math.degrees(s['max_heading_rad']):.1f} deg (targets 3 and 6 deg)"]
    if "time_vs_distance" in s:
        tv = s["time_vs_distance"]
        lines.append(f"- time to arrive = {tv['intercept_s']:.1f} s + "
                     f"{tv['slope_s_per_m']:.1f} s/m x distance (least squares over the "
                     f"arrivals; median {tv['median_s_per_m']:.1f} s/m)")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--preset", choices=["ideal", "thesis", "harsh"], default="thesis")
    parser.add_argument("--seeds", default="10-19", help="e.g. 10-19 or 0,3,5 (default 10-19)")
    parser.add_argument("--duration", type=float, default=240.0,
                        help="longest run per seed [s] (default 240)")
    parser.add_argument("--jobs", type=int, default=1, help="worker processes (default 1)")
    parser.add_argument("--plots", default=None, help="write one path figure per seed here")
    parser.add_argument("--json", action="store_true",
                        help="print one JSON object (rows and summary) on the last line")
    args = parser.parse_args()
    seeds = parse_seeds(args.seeds)
    if args.jobs > 1:
        with ProcessPoolExecutor(args.jobs) as pool:
            rows = list(pool.map(one, [args.preset] * len(seeds), seeds,
                                 [args.duration] * len(seeds), [args.plots] * len(seeds)))
    else:
        rows = [one(args.preset, seed, args.duration, args.plots) for seed in seeds]
    summary = summarize(rows)
    print(table(args.preset, rows, summary))
    if args.json:
        print(json.dumps({"preset": args.preset, "rows": rows, "summary": summary}))


if __name__ == "__main__":
    main()
