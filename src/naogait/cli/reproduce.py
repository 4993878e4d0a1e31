"""``naogait reproduce``: the thesis' chapter 6 in simulation, as a report with figures."""

from __future__ import annotations

import json
import os
import time
from pathlib import Path

import click


@click.command()
@click.option("--out", type=click.Path(file_okay=False), default="report", show_default=True,
              help="Directory for report.md, metrics.json, figures/ and videos/.")
@click.option("--quick", is_flag=True,
              help="Fewer seeds, shorter runs and coarser grids (a few minutes).")
@click.option("--jobs", type=click.IntRange(min=1), default=None,
              help="Local worker processes [default: number of CPUs].")
@click.option("--cluster", metavar="ADDRESS", default=None,
              help="Run the trials on a Dask distributed scheduler (tcp://host:8786).")
@click.option("--only", metavar="SECTIONS", default=None,
              help="Comma-separated sections: 6.2, 6.3.1, 6.3.2.1, 6.3.2.2, 6.3.3, map, "
                   "speeds (a prefix such as 6.3 selects all under it).")
@click.option("--no-video", is_flag=True, help="Do not render the MP4s (and film strips).")
@click.option("--no-progress", is_flag=True, help="Hide the progress bars.")
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object on the last line.")
def reproduce(out: str, quick: bool, jobs: int | None, cluster: str | None, only: str | None,
              no_video: bool, no_progress: bool, as_json: bool) -> None:  # fmt: skip
    """Run the experiments of the thesis' chapter 6 and write DIR/report.md.

    Each section (6.2 gait stability, 6.3.1 tilt and release, 6.3.2.1 lateral push, 6.3.2.2
    ball on the spot, 6.3.3 ball walking forward, then a push-recovery map and the fastest
    speeds) runs its seeded trials per controller configuration (open loop, AM, AM + timing)
    in parallel, and the report sets each result next to the thesis' own. Exits with status 1
    if any trial raised an error (falls are results, not errors).
    """
    from dataclasses import replace

    from naogait import __version__
    from naogait.errors import InvalidInput
    from naogait.experiments.campaign import Campaign
    from naogait.experiments.executors import make_executor
    from naogait.experiments.plan import FULL, QUICK
    from naogait.experiments.report import write_report
    from naogait.experiments.results import count_verdicts
    from naogait.experiments.scenarios import parse_only, run_sections

    try:
        sections_to_run = parse_only(only)
    except InvalidInput as exc:
        raise click.BadParameter(str(exc), param_hint="--only") from exc
    plan = QUICK if quick else FULL
    if no_video:
        plan = replace(plan, videos=())
    workers = jobs if jobs is not None else (os.cpu_count() or 1)
    started = time.perf_counter()
    try:
        executor = make_executor(workers, cluster)
    except (OSError, InvalidInput) as exc:
        raise click.ClickException(f"cannot start the executor: {exc}") from exc
    where = (f"Dask cluster at {cluster} ({executor.workers} worker threads)" if cluster
             else f"{workers} local process{'es' if workers > 1 else ''}")  # fmt: skip
    click.echo(f"naogait reproduce: {plan.name} plan, sections {', '.join(sections_to_run)}, "
               f"on {where}", err=True)  # fmt: skip
    try:
        results = run_sections(plan, Campaign(executor, progress=not no_progress),
                               sections_to_run)  # fmt: skip
    finally:
        executor.close()
    elapsed = time.perf_counter() - started
    run_info = {
        "plan": plan.name, "sections": list(sections_to_run), "executor": where,
        "wall_time_s": round(elapsed, 1), "naogait": __version__,
        "mujoco": _version("mujoco"), "simulator_preset": "thesis",
    }  # fmt: skip
    report = write_report(Path(out), results, run_info)
    verdicts = count_verdicts([c for s in results for c in s.comparisons])
    errors = sum(len(s.errors) for s in results)
    trials = sum(s.trials for s in results)
    click.echo(f"wrote {report} ({trials} trials in {elapsed:.0f} s; {verdicts['agrees']} "
               f"agree, {verdicts['differs']} differ, {verdicts['undetermined']} undetermined; "
               f"{errors} errors)")  # fmt: skip
    if as_json:
        click.echo(json.dumps({"report": str(report), "wall_time_s": round(elapsed, 1),
                               "trials": trials, "errors": errors, "verdicts": verdicts,
                               "plan": plan.name}))  # fmt: skip
    if errors:
        raise SystemExit(1)


def _version(package: str) -> str:
    from importlib import metadata

    try:
        return metadata.version(package)
    except metadata.PackageNotFoundError:
        return "not installed"
