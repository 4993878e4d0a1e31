"""The reproduction report: ``report.md``, PNG figures, ``metrics.json`` and MP4 videos.

:func:`write_report` turns a list of :class:`~naogait.experiments.results.SectionResult`
into a directory::

    DIR/report.md          one section per experiment, numbered as in the thesis
    DIR/metrics.json       every number of the report (NaN and infinity as null)
    DIR/figures/*.png      figures mirroring thesis Figs. 6.1-6.7, the map and the speeds
    DIR/videos/*.mp4       one trial per key scenario

Every verdict in the report comes from a :class:`~naogait.experiments.results.Comparison`,
whose rule is printed next to it; the text around it only restates those verdicts.
"""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from naogait.experiments.figures import FIGURES, FILMSTRIPS, filmstrip
from naogait.experiments.results import (
    AGREES,
    DIFFERS,
    UNDETERMINED,
    SectionResult,
    Table,
    count_verdicts,
)
from naogait.experiments.spec import CONTROLLER_NAMES

__all__ = ["jsonable", "write_report"]


# --------------------------------------------------------------------------------------------
# JSON


def jsonable(value: Any) -> Any:
    """``value`` as plain JSON: numpy to Python, NaN and infinity to None, tuples to lists."""
    if isinstance(value, Mapping):
        return {str(k): jsonable(v) for k, v in value.items()}
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return jsonable(dataclasses.asdict(value))
    if isinstance(value, list | tuple):
        return [jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return jsonable(value.tolist())
    if isinstance(value, bytes):
        return f"<{len(value)} bytes>"
    if isinstance(value, np.bool_ | bool):
        return bool(value)
    if isinstance(value, np.integer | int):
        return int(value)
    if isinstance(value, np.floating | float):
        v = float(value)
        return v if math.isfinite(v) else None
    return value


# --------------------------------------------------------------------------------------------
# Markdown


def _md_table(table: Table) -> list[str]:
    lines = [f"*{table.title}*", "", "| " + " | ".join(table.columns) + " |",
             "|" + "|".join("---" for _ in table.columns) + "|"]  # fmt: skip
    lines += ["| " + " | ".join(str(c) for c in row) + " |" for row in table.rows]
    return [*lines, ""]


_VERDICT_MARK = {AGREES: "agrees", DIFFERS: "**differs**", UNDETERMINED: "undetermined"}


def _section_md(section: SectionResult, figures: Sequence[tuple[str, str]],
                videos: Sequence[str]) -> list[str]:  # fmt: skip
    number = section.key if section.key[0].isdigit() else ""
    lines = [f"## {number + ' ' if number else ''}{section.title}", "", section.summary, ""]
    lines.append(f"Seeds: {', '.join(str(s) for s in section.seeds) or '-'}; "
                 f"trials run: {section.trials}.")
    lines.append("")
    lines.append("Configuration: " + "; ".join(
        f"{k} = {_plain(v)}" for k, v in section.configuration.items()) + ".")
    lines.append("")
    for table in section.tables:
        lines += _md_table(table)
    if section.comparisons:
        lines += ["*Against the thesis*", "",
                  "| claim | thesis | simulation | rule | verdict |", "|---|---|---|---|---|"]
        for c in section.comparisons:
            lines.append(f"| {c.claim} | {c.thesis} | {c.simulated} | {c.rule} | "
                         f"{_VERDICT_MARK[c.verdict]} |")
        lines.append("")
        agree = [c for c in section.comparisons if c.verdict == AGREES]
        differ = [c for c in section.comparisons if c.verdict == DIFFERS]
        unknown = [c for c in section.comparisons if c.verdict == UNDETERMINED]
        if agree:
            lines.append("The simulation agrees with the thesis on: "
                         + "; ".join(c.claim for c in agree) + ".")
            lines.append("")
        if differ:
            lines.append("It differs on:")
            lines.append("")
            for c in differ:
                how = {"higher": "higher than the thesis", "lower": "lower than the thesis",
                       "opposite": "the effect is absent or reversed"}.get(c.direction or "", "")
                lines.append(f"- {c.claim}: simulation {c.simulated}, thesis {c.thesis} ({how}). "
                             f"Possible reason: {c.reason or 'not known.'}")
            lines.append("")
        if unknown:
            lines.append("Not determined (no data, for example every trial fell or errored): "
                         + "; ".join(c.claim for c in unknown) + ".")
            lines.append("")
    for caption, name in figures:
        lines += [f"![{caption}](figures/{name})", "", f"*{caption}*", ""]
    for note in section.notes:
        lines += [note, ""]
    for name in videos:
        lines.append(f"Video: [videos/{name}](videos/{name})")
        lines.append("")
    if section.errors:
        lines.append(f"{len(section.errors)} trial(s) raised an error:")
        lines.append("")
        lines += [f"- `{e}`" for e in section.errors[:20]]
        lines.append("")
    return lines


def _plain(value: Any) -> str:
    if isinstance(value, float):
        return f"{value:g}"
    if isinstance(value, list | tuple):
        return "[" + ", ".join(_plain(v) for v in value) + "]"
    if isinstance(value, Mapping):
        return "{" + ", ".join(f"{k}: {_plain(v)}" for k, v in value.items()) + "}"
    return str(value)


#: Below this mean fraction of closed-loop cycles a feedback configuration is flagged [-]: its
#: trials then mostly ran open loop (calibrating, sensors lost), whatever its switches say.
CLOSED_LOOP_WARNING = 0.5


def _controllers_md(sections: Sequence[SectionResult]) -> list[str]:
    """What each controller configuration really was, from the trials' own records."""
    realised: dict[str, dict[str, Any]] = {}
    fractions: dict[str, list[float]] = {}
    for s in sections:
        for name, info in s.realised.items():
            realised.setdefault(name, info)
            if info.get("closed_loop_fraction") is not None:
                fractions.setdefault(name, []).append(info["closed_loop_fraction"])
    if not realised:
        return []
    lines = ["Controller configurations as the trials set them:", ""]
    warnings = []
    for name, info in realised.items():
        switches = ", ".join(f"{k}={v}" for k, v in info["switches"].items()) or "no switches"
        text = f"- {CONTROLLER_NAMES.get(name, name)}: {switches}"
        if name in fractions:
            closed = float(np.mean(fractions[name]))
            text += f"; balance loop closed in {100 * closed:.0f} % of the cycles"
            if name != "open_loop" and closed < CLOSED_LOOP_WARNING:
                warnings.append(f"{CONTROLLER_NAMES.get(name, name)} ran closed loop in only "
                                f"{100 * closed:.0f} % of the cycles")
        lines.append(text)
    lines.append("")
    if warnings:
        lines.append("**Caution: " + "; ".join(warnings) + ". Those configurations' results "
                     "show the engine as it ran, not the controllers they are named after.**")
        lines.append("")
    return lines


def write_report(out: str | Path, sections: Sequence[SectionResult],
                 run_info: Mapping[str, Any]) -> Path:  # fmt: skip
    """Write ``report.md``, ``metrics.json``, the figures and the videos into ``out``.

    Args:
        out: Output directory (created if needed).
        sections: Section results in report order.
        run_info: Facts of the run printed in the header and stored in ``metrics.json``
            (plan name, wall time [s], jobs or cluster, versions, simulator preset, ...).

    Returns:
        Path of ``report.md``.
    """
    out = Path(out)
    fig_dir, video_dir = out / "figures", out / "videos"
    fig_dir.mkdir(parents=True, exist_ok=True)
    written_figures: dict[str, list[tuple[str, str]]] = {}
    written_videos: dict[str, list[str]] = {}
    for section in sections:
        names = []
        for name, data in section.videos.items():
            video_dir.mkdir(parents=True, exist_ok=True)
            (video_dir / name).write_bytes(data)
            names.append(name)
        written_videos[section.key] = names
        figs: list[tuple[str, str]] = []
        missing: list[str] = []
        for key, data in section.figures.items():
            if key in FIGURES:
                caption, plot = FIGURES[key]
                plot(data, fig_dir / f"{key}.png")
                figs.append((caption, f"{key}.png"))
            elif key in FILMSTRIPS:
                made = filmstrip(data, fig_dir / f"{key}.png", video_dir, FILMSTRIPS[key])
                if made is not None:
                    figs.append((FILMSTRIPS[key], f"{key}.png"))
                else:
                    missing.append(f"{FILMSTRIPS[key]}: not drawn, the filmed trial "
                                   f"ended (fell) before the event at {data['event']:g} s.")
        written_figures[section.key] = sorted(figs, key=lambda f: f[1])
        section.notes.extend(missing)
    totals = count_verdicts([c for s in sections for c in s.comparisons])
    lines = ["# naogait: the thesis' chapter 6 reproduced in simulation", ""]
    lines.append("Every experiment of chapter 6 of J. J. Alcaraz-Jiménez's thesis (2014) run in "
                 "the MuJoCo simulation of naogait, next to the thesis' own results, then a "
                 "push-recovery map and the fastest speeds. Verdicts are computed from the "
                 "numbers by the rule printed beside each; nothing was tuned to match.")
    lines.append("")
    lines += [f"- {k}: {_plain(v)}" for k, v in run_info.items()]
    lines.append("")
    lines += _controllers_md(sections)
    lines += ["| section | trials | agrees | differs | undetermined | errors | CPU time [s] |",
              "|---|---|---|---|---|---|---|"]
    for s in sections:
        v = count_verdicts(s.comparisons)
        lines.append(f"| {s.key} {s.title} | {s.trials} | {v[AGREES]} | {v[DIFFERS]} | "
                     f"{v[UNDETERMINED]} | {len(s.errors)} | {s.cpu_time:.0f} |")
    lines.append(f"| all | {sum(s.trials for s in sections)} | {totals[AGREES]} | "
                 f"{totals[DIFFERS]} | {totals[UNDETERMINED]} | "
                 f"{sum(len(s.errors) for s in sections)} | "
                 f"{sum(s.cpu_time for s in sections):.0f} |")
    lines.append("")
    for s in sections:
        lines += _section_md(s, written_figures[s.key], written_videos[s.key])
    report = out / "report.md"
    report.write_text("\n".join(lines))
    metrics = {
        "run": jsonable(dict(run_info)),
        "verdicts": totals,
        "sections": {s.key: jsonable({
            "title": s.title, "seeds": list(s.seeds), "trials": s.trials,
            "cpu_time_s": s.cpu_time, "controllers": s.realised,
            "configuration": s.configuration, "metrics": s.metrics,
            "comparisons": [dataclasses.asdict(c) for c in s.comparisons],
            "errors": s.errors,
            "figures": [f for _, f in written_figures[s.key]],
            "videos": written_videos[s.key]}) for s in sections},
    }  # fmt: skip
    (out / "metrics.json").write_text(json.dumps(metrics, indent=1, allow_nan=False))
    return report
