"""``naogait bench``: per-cycle cost of each stage (see :mod:`naogait.bench`)."""

from __future__ import annotations

import json

import click


@click.command()
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object on the last line.")
@click.option("--quick", is_flag=True, help="Fewer repetitions (rougher figures).")
@click.option("--only", multiple=True, help="Run only stages whose key starts with this.")
def bench(as_json: bool, quick: bool, only: tuple[str, ...]) -> None:
    """Measure median and p99 cost [us] of each engine stage on this machine."""
    from naogait.bench import run_all

    results = run_all(quick=quick, only=only)
    for key, value in results.items():
        if isinstance(value, dict) and "median" in value:
            click.echo(f"{key:32s} median {value['median']:9.1f} us   p99 {value['p99']:9.1f} us")
        else:
            click.echo(f"{key:32s} {value}")
    if as_json:
        click.echo(json.dumps(results))
