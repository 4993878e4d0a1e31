"""The plant identification behind ``docs/plant-identification.md``, from scratch.

Runs, with ``--jobs`` worker processes, and writes Markdown tables and a JSON record to
``--out`` (default ``out/identification``):

- ``fit``: the thesis preset on the fitting seeds 0-9 and the candidates around it (each
  fitted parameter one step down and up in its plausible range): what chose the values;
- ``held_out``: every preset (thesis, worn, harsh, ideal) on seeds 10-29, which no choice saw;
- ``ablation``: the thesis' open loop on the spot and at 20 mm forward steps, each gap
  component removed and each alone, on the identified robot and on ``worn`` (seeds 0-9);
- ``numerics``: the thesis preset with half the physics step and with RK4 (seeds 0-4).

Usage: ``python benchmarks/identify_plant.py [fit held_out ablation numerics] [--jobs 2]``.
About an hour of wall time on two cores for everything.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import time
from pathlib import Path

from naogait.experiments.identification import (
    DEFAULT_IDENTIFICATION,
    ablation_gaps,
    format_table,
    identify,
    measure_all,
    numerics_configs,
)
from naogait.sim.gap import ideal, resolve_gap, thesis

DEG = math.pi / 180.0
FIT_SEEDS = list(range(10))
HELD_OUT = list(range(10, 30))


def _rows(results) -> list[dict]:
    return [{"key": r.target.key, "measured": r.measured if math.isfinite(r.measured) else None,
             "met": bool(r.met), "detail": r.detail} for r in results]  # fmt: skip


def _candidates() -> dict[str, object]:
    """The identified preset and its neighbours, one fitted parameter changed at a time."""
    base = thesis()
    r = dataclasses.replace
    servo, play, contact = base.servo, base.backlash, base.contact
    return {
        "thesis": base,
        "board gain 10": r(base, servo=r(servo, board_gain=10.0)),
        "board gain 14": r(base, servo=r(servo, board_gain=14.0)),
        "pitch play 8 deg": r(base, backlash=r(play, pitch_chain=8.0 * DEG)),
        "pitch play 10 deg": r(base, backlash=r(play, pitch_chain=10.0 * DEG)),
        "roll play 4 deg": r(base, backlash=r(play, roll_chain=4.0 * DEG)),
        "rubber damping 1.0": r(base, contact=r(contact, solref=(contact.solref[0], 1.0))),
        "loop on the output": r(base, servo=r(servo, feedback="output")),
    }  # fmt: skip


def fit(jobs: int, out: Path, record: dict) -> None:
    text = ["# Fit (seeds 0-9)\n"]
    record["fit"] = {}
    for name, gap in _candidates().items():
        t = time.time()
        results = identify(gap, FIT_SEEDS, jobs, progress=True)
        met = sum(r.met for r in results)
        text += [f"\n## {name}: {met}/{len(results)} targets met ({time.time() - t:.0f} s)\n",
                 format_table(results)]
        record["fit"][name] = _rows(results)
        print(f"fit {name}: {met}/{len(results)}", flush=True)
    (out / "fit.md").write_text("\n".join(text) + "\n")


def held_out(jobs: int, out: Path, record: dict) -> None:
    text = ["# Held-out seeds 10-29\n"]
    record["held_out"] = {}
    for preset in ("thesis", "worn", "harsh", "ideal"):
        results = identify(resolve_gap(preset), HELD_OUT, jobs, progress=True)
        met = sum(r.met for r in results)
        text += [f"\n## {preset}: {met}/{len(results)} targets met\n", format_table(results)]
        record["held_out"][preset] = _rows(results)
        print(f"held out {preset}: {met}/{len(results)}", flush=True)
    (out / "held_out.md").write_text("\n".join(text) + "\n")


def ablation(jobs: int, out: Path, record: dict) -> None:
    config = dataclasses.replace(DEFAULT_IDENTIFICATION, step_sizes_forward=(0.0, 0.02),
                                 step_sizes_sideways=())  # fmt: skip
    rows = ["| plant | on the spot: fell | 20 mm forward: fell | standing still [deg/s] |",
            "|---|---|---|---|"]
    record["ablation"] = {}
    variants = {f"{base} {name}": gap for base in ("thesis", "worn")
                for name, gap in ablation_gaps(resolve_gap(base), ideal()).items()}
    for name, gap in variants.items():
        raw = measure_all(gap, FIT_SEEDS, jobs, config, kinds=("walk", "still"),
                          progress=True, label=name)  # fmt: skip
        falls = {0.0: [], 0.02: []}
        times = {0.0: [], 0.02: []}
        still = []
        for kind, _seed, params, value in raw:
            if kind == "still":
                still.append(value)
            else:
                falls[params[1]].append(value["fell"])
                if value["fell"]:
                    times[params[1]].append(value["fall_time"] - config.lead_in)
        cells = []
        for step in (0.0, 0.02):
            f = falls[step]
            when = f" (median {sorted(times[step])[len(times[step]) // 2]:.1f} s)" \
                if times[step] else ""
            cells.append(f"{sum(f)}/{len(f)}{when}")
        rows.append(f"| {name} | {cells[0]} | {cells[1]} | {max(still):.2f} |")
        record["ablation"][name] = {"falls_on_spot": int(sum(falls[0.0])),
                                    "falls_20mm": int(sum(falls[0.02])),
                                    "still": float(max(still))}
        print(f"ablation {name}: {cells}", flush=True)
    (out / "ablation.md").write_text("# Ablation (seeds 0-9)\n\n" + "\n".join(rows) + "\n")


def numerics(jobs: int, out: Path, record: dict) -> None:
    text = ["# Numerics (seeds 0-4)\n"]
    record["numerics"] = {}
    for name, config in numerics_configs().items():
        results = identify(thesis(), list(range(5)), jobs, config=config, progress=True)
        met = sum(r.met for r in results)
        text += [f"\n## {name}: {met}/{len(results)} targets met\n", format_table(results)]
        record["numerics"][name] = _rows(results)
        print(f"numerics {name}: {met}/{len(results)}", flush=True)
    (out / "numerics.md").write_text("\n".join(text) + "\n")


PARTS = {"fit": fit, "held_out": held_out, "ablation": ablation, "numerics": numerics}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("parts", nargs="*", default=list(PARTS),
                        help=f"what to run, of {list(PARTS)} (default: all)")
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--out", type=Path, default=Path("out/identification"))
    args = parser.parse_args()
    unknown = [p for p in args.parts if p not in PARTS]
    if unknown:
        parser.error(f"unknown parts {unknown}; choose from {list(PARTS)}")
    args.out.mkdir(parents=True, exist_ok=True)
    record: dict = {}
    for part in args.parts:
        PARTS[part](args.jobs, args.out, record)
        (args.out / f"{part}.json").write_text(json.dumps(record[part], indent=1))


if __name__ == "__main__":
    main()
