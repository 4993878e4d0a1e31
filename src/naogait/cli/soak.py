"""``naogait soak``: hours of random walking with pushes and balls; falls, crashes, tick times."""

from __future__ import annotations

import json
import os
import time
from pathlib import Path
from typing import Any

import click


def run_soak(hours: float, seed: int, preset: str = "thesis", jobs: int = 1,
             progress: bool = False, config: Any = None) -> Any:
    """Run the chunks of a soak on ``jobs`` local processes and merge them.

    At most ``jobs`` chunks are out at a time, so the bar moves as each one ends (with one
    job the chunks run in this process, one after the other). The chunks' results do not
    depend on ``jobs`` (:mod:`naogait.sim.soak`).

    Args:
        hours: Simulated hours (> 0).
        seed: Seed of the soak (>= 0).
        preset: Reality gap (ignored when ``config`` is given).
        jobs: Worker processes (>= 1).
        progress: Show a progress bar (simulated minutes).
        config: A :class:`~naogait.sim.soak.SoakConfig` (default: the defaults, ``preset``).

    Returns:
        The :class:`~naogait.sim.soak.SoakReport`; a chunk that failed as a whole is a crash.

    Raises:
        InvalidInput: bad hours, seed, preset or jobs.
    """
    from naogait.experiments.executors import LocalExecutor
    from naogait.sim.soak import SoakConfig, chunk_specs, soak_chunk, summarize_chunks

    config = config if config is not None else SoakConfig(preset=preset)
    specs = chunk_specs(hours, seed, config)
    started = time.perf_counter()
    executor = LocalExecutor(jobs)
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=round(hours * 60.0, 2), unit="sim min", desc="soak",
                   bar_format="{l_bar}{bar}| {n:.1f}/{total:.1f} sim min "
                              "[{elapsed}<{remaining}]")  # fmt: skip
    results: list[dict[str, Any]] = []
    failed: list[dict[str, Any]] = []
    queue = list(specs)
    pending: dict[Any, Any] = {}
    try:
        while queue or pending:
            while queue and len(pending) < executor.workers:
                spec = queue.pop(0)
                pending[executor.submit(soak_chunk, spec)] = spec  # type: ignore[arg-type]
            for future in executor.wait_first(list(pending)):
                spec = pending.pop(future)
                try:
                    results.append(future.result())
                except Exception as exc:  # a chunk (or its worker) died: a crash
                    failed.append({"chunk": spec.index, "time": None,
                                   "type": type(exc).__name__, "message": str(exc),
                                   "where": "chunk"})  # fmt: skip
                if bar is not None:
                    bar.update(spec.duration / 60.0)
    finally:
        executor.close()
        if bar is not None:
            bar.close()
    return summarize_chunks(results, failed, time.perf_counter() - started, hours, seed,
                            config, jobs)


def write_soak_report(out: Path, report: Any) -> tuple[Path, Path]:
    """Write ``soak.json`` (summary, crashes, chunks with their events) and ``soak.md``."""
    out.mkdir(parents=True, exist_ok=True)
    data = {"summary": report.summary, "crashes": report.crashes, "chunks": report.chunks}
    json_path = out / "soak.json"
    json_path.write_text(json.dumps(data, indent=1) + "\n")
    s = report.summary
    tick = s["tick_us"]
    lines = [
        f"# naogait soak: {s['hours']} h, seed {s['seed']}, preset {s['preset']}", "",
        f"- simulated: {s['sim_hours']:.3f} h in {s['chunks']} chunks, {s['jobs']} job(s), "
        f"wall time {s['wall_time_s']:.0f} s",
        f"- falls: {s['falls']} ({s['falls_per_hour']} per hour)",
        f"- distance walked: {s['distance_m']:.1f} m",
        f"- commands {s['commands']}, pushes {s['pushes']}, pendulum balls {s['balls']}",
        f"- crashes: {s['crashes']}; non-finite commands: {s['nonfinite_commands']}; "
        f"joint-limit violations: {s['limit_violations']}",
        f"- engine tick: p50 {tick['p50']} us, p99 {tick['p99']} us, max {tick['max']} us "
        f"({s['cycles']} ticks)",
        f"- resident memory growth: {s['rss_growth_mb']} MiB", "",
    ]  # fmt: skip
    if report.crashes:
        lines += ["## Crashes", ""] + [
            f"- chunk {c.get('chunk')}, t = {c.get('time')} s: {c['type']}: {c['message']} "
            f"({c['where']})" for c in report.crashes] + [""]
    falls = [(c["index"], e[0], e[2]) for c in report.chunks for e in c["events"]
             if e[1] == "fall"]
    if falls:
        lines += ["## Falls", "", "| chunk | time [s] | detail |", "|---|---|---|"]
        lines += [f"| {i} | {t:.2f} | {d} |" for i, t, d in falls] + [""]
    md_path = out / "soak.md"
    md_path.write_text("\n".join(lines))
    return json_path, md_path


@click.command()
@click.option("--hours", type=float, default=1.0, show_default=True,
              help="Simulated hours.")
@click.option("--seed", type=click.IntRange(min=0), default=0, show_default=True,
              help="Seed of the soak: robots, commands, pushes, balls.")
@click.option("--preset", type=click.Choice(["ideal", "thesis", "harsh"]), default="thesis",
              show_default=True, help="Reality gap of the simulation.")
@click.option("--jobs", type=click.IntRange(min=1), default=None,
              help="Local worker processes [default: number of CPUs].")
@click.option("--out", type=click.Path(file_okay=False), default="soak", show_default=True,
              help="Directory for soak.json and soak.md.")
@click.option("--no-progress", is_flag=True, help="Hide the progress bar.")
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object on the last line.")
def soak(hours: float, seed: int, preset: str, jobs: int | None, out: str, no_progress: bool,
         as_json: bool) -> None:
    """Walk the simulated NAO for HOURS simulated hours at random commands, pushed now and then.

    Commands change every 2-10 s over the engine's whole command range, pushes arrive at
    random (0.5-2 N s), the pendulum ball now and then; after a fall the robot is reset and
    the soak goes on. Writes OUT/soak.json and OUT/soak.md. Exits with status 1 if anything
    raised, a command was not finite or a command left the joint limits (falls are results).
    """
    import math

    from naogait.errors import InvalidInput

    if not (math.isfinite(hours) and hours > 0.0):
        raise click.BadParameter(f"must be a positive number of hours, got {hours}",
                                 param_hint="--hours")
    os.environ.setdefault("MUJOCO_GL", "egl")
    workers = jobs if jobs is not None else (os.cpu_count() or 1)
    click.echo(f"naogait soak: {hours} simulated h, seed {seed}, preset {preset}, "
               f"{workers} job(s)", err=True)
    try:
        report = run_soak(hours, seed, preset, workers, progress=not no_progress)
    except InvalidInput as exc:
        raise click.ClickException(str(exc)) from exc
    json_path, md_path = write_soak_report(Path(out), report)
    s = report.summary
    click.echo(f"{s['sim_hours']:.3f} simulated h in {s['wall_time_s']:.0f} s: {s['falls']} "
               f"falls ({s['falls_per_hour']}/h), {s['distance_m']:.0f} m, {s['crashes']} "
               f"crashes, {s['nonfinite_commands']} non-finite commands, "
               f"{s['limit_violations']} limit violations; tick p50 {s['tick_us']['p50']} us, "
               f"p99 {s['tick_us']['p99']} us; RSS growth {s['rss_growth_mb']} MiB")
    click.echo(f"wrote {json_path} and {md_path}")
    if as_json:
        click.echo(json.dumps(s))
    if s["crashes"] or s["nonfinite_commands"] or s["limit_violations"]:
        raise SystemExit(1)
