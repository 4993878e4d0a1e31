"""``naogait identify``: the simulated NAO measured the way the thesis measured its robot.

Prints each target of :mod:`naogait.experiments.identification` next to the thesis' value;
``--ablation`` adds the open-loop outcome with each gap component removed and alone,
``--numerics`` the targets with half the physics step and with RK4.
"""

from __future__ import annotations

import json
import math

import click


def parse_seeds(text: str) -> list[int]:
    """Seeds from ``"10-29"``, ``"0,3,5"`` or a mix (``"0-2,7"``).

    Raises:
        click.BadParameter: malformed text, negative seeds or an empty set.
    """
    seeds: list[int] = []
    try:
        for part in text.split(","):
            lo, _, hi = part.strip().partition("-")
            a = int(lo)
            b = int(hi) if hi else a
            if a < 0 or b < a:
                raise ValueError(part)
            seeds.extend(range(a, b + 1))
    except ValueError as exc:
        raise click.BadParameter(f"seeds must look like '10-29' or '0,3,5', got {text!r}") \
            from exc
    return seeds


def _rows(results: list) -> list[dict]:
    return [{"key": r.target.key, "quantity": r.target.quantity, "thesis": r.target.bound(),
             "measured": r.measured if math.isfinite(r.measured) else None, "unit": r.target.unit,
             "met": bool(r.met), "detail": r.detail} for r in results]  # fmt: skip


@click.command()
@click.option("--preset", default="thesis", show_default=True,
              help="Reality-gap preset (ideal, thesis, worn, harsh).")
@click.option("--seeds", default="10-29", show_default=True,
              help="Seeds of the simulated robots ('10-29', '0,3,5'); 0-9 are for fitting.")
@click.option("--jobs", default=2, show_default=True, type=click.IntRange(1),
              help="Worker processes.")
@click.option("--ablation", is_flag=True,
              help="Also the open-loop targets with each gap component removed and alone.")
@click.option("--numerics", is_flag=True,
              help="Also every target with half the physics step and with RK4.")
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object on the last line.")
def identify(preset: str, seeds: str, jobs: int, ablation: bool, numerics: bool,
             as_json: bool) -> None:
    """Measure the simulated NAO against the thesis' hardware and open-loop results."""
    from naogait.experiments.identification import (
        ablation_gaps,
        format_table,
        numerics_configs,
    )
    from naogait.experiments.identification import identify as run_identification
    from naogait.experiments.identification.run import OPEN_LOOP_KINDS
    from naogait.sim.gap import ideal, resolve_gap

    gap = resolve_gap(preset)
    seed_list = parse_seeds(seeds)
    out: dict = {"preset": gap.name, "seeds": seed_list}
    results = run_identification(gap, seed_list, jobs, progress=True)
    click.echo(f"## {gap.name}, seeds {seeds}\n")
    click.echo(format_table(results))
    out["targets"] = _rows(results)
    out["met"] = sum(r.met for r in results)
    if ablation:
        out["ablation"] = {}
        for name, variant in ablation_gaps(gap, ideal()).items():
            rows = run_identification(variant, seed_list, jobs, progress=True,
                                      kinds=OPEN_LOOP_KINDS)
            rows = [r for r in rows if r.detail != "not measured"]
            click.echo(f"\n### ablation: {name}\n")
            click.echo(format_table(rows))
            out["ablation"][name] = _rows(rows)
    if numerics:
        out["numerics"] = {}
        for name, config in numerics_configs().items():
            if name == "default":
                continue
            rows = run_identification(gap, seed_list, jobs, config=config, progress=True)
            click.echo(f"\n### numerics: {name}\n")
            click.echo(format_table(rows))
            out["numerics"][name] = _rows(rows)
    if as_json:
        click.echo(json.dumps(out))
