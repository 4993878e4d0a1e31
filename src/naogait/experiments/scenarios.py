"""The experiments of the thesis' chapter 6, and two beyond it, as seeded scenarios.

Each section builds its trials (:class:`~naogait.experiments.campaign.TrialSpec`) from a
:class:`~naogait.experiments.plan.Plan`, runs them through a
:class:`~naogait.experiments.campaign.Campaign` and analyses the records into a
:class:`~naogait.experiments.results.SectionResult`: tables next to the thesis' own result,
comparisons whose verdicts are computed from the numbers, metrics and figure data.

Sections (numbered as in the thesis):

- ``6.2`` gait stability: raw-gyro standard deviation against step size, forward and
  sideways, and the largest stable step size, per controller configuration (Fig. 6.1).
- ``6.3.1`` tilt and release of the standing robot: rebound peak-rate reduction, settling
  time and the largest recovered tilt (Fig. 6.2).
- ``6.3.2.1`` lateral push while walking on the spot: resynchronisation of the real and
  planned CoM oscillation and survival against impulse (Figs. 6.3, 6.4).
- ``6.3.2.2`` pendulum ball in the back while walking on the spot (Figs. 6.5, 6.6).
- ``6.3.3`` the ball from behind while walking forward (Fig. 6.7).
- ``map`` push-recovery map: largest survived impulse in 8 directions while standing,
  walking on the spot and walking forward, by bisection over seeds.
- ``speeds`` fastest forward, sideways and turning speeds, by bisection.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

from naogait.errors import InvalidInput
from naogait.experiments import ball, beyond, gait, push, tilt
from naogait.experiments.campaign import BisectionProblem, Campaign
from naogait.experiments.plan import Plan
from naogait.experiments.results import SectionResult
from naogait.experiments.spec import TrialRecord, TrialSpec

__all__ = ["SECTIONS", "SECTION_ORDER", "parse_only", "run_sections"]


@dataclass(frozen=True)
class Section:
    """One experiment: its trials (a list, or bisections) and how to analyse them.

    Attributes:
        key: Section number (``"6.2"``) or name (``"map"``).
        title: Title.
        specs: ``plan -> (specs, video names)`` for a section of fixed trials, or None.
        problems: ``plan -> bisection problems`` for a section of searches, or None.
        analyse: ``(plan, records, videos) -> SectionResult`` for fixed trials, or
            ``(plan, outcomes) -> SectionResult`` for searches.
    """

    key: str
    title: str
    analyse: Callable[..., SectionResult]
    specs: Callable[[Plan], tuple[list[TrialSpec], dict[TrialSpec, str]]] | None = None
    problems: Callable[[Plan], list[BisectionProblem]] | None = None


SECTIONS: dict[str, Section] = {
    "6.2": Section("6.2", "Gait stability", gait.analyse, specs=gait.specs),
    "6.3.1": Section("6.3.1", "Tilt and release", tilt.analyse, specs=tilt.specs),
    "6.3.2.1": Section("6.3.2.1", "Lateral push on the spot", push.analyse, specs=push.specs),
    "6.3.2.2": Section("6.3.2.2", "Ball in the back on the spot",
                       lambda plan, records, videos: ball.analyse(plan, records, videos,
                                                                  "6.3.2.2"),
                       specs=lambda plan: ball.specs(plan, "6.3.2.2")),
    "6.3.3": Section("6.3.3", "Ball from behind, walking forward",
                     lambda plan, records, videos: ball.analyse(plan, records, videos, "6.3.3"),
                     specs=lambda plan: ball.specs(plan, "6.3.3")),
    "map": Section("map", "Push-recovery map", beyond.map_analyse,
                   problems=beyond.map_problems),
    "speeds": Section("speeds", "Fastest speeds", beyond.speeds_analyse,
                      problems=beyond.speed_problems),
}

#: Report order: as in the thesis, then the map and the speeds.
SECTION_ORDER: tuple[str, ...] = tuple(SECTIONS)


def parse_only(only: str | Sequence[str] | None) -> tuple[str, ...]:
    """Section keys to run from ``--only``; None or empty: all.

    Comma-separated keys; a prefix such as ``6.3`` selects every section under it.

    Raises:
        InvalidInput: A key that matches no section.
    """
    if not only:
        return SECTION_ORDER
    items = only.split(",") if isinstance(only, str) else list(only)
    chosen: list[str] = []
    for item in (i.strip() for i in items):
        if not item:
            continue
        matches = [k for k in SECTION_ORDER if k == item or k.startswith(item + ".")]
        if not matches:
            raise InvalidInput(f"--only: unknown section {item!r}; choose from "
                               f"{', '.join(SECTION_ORDER)}")  # fmt: skip
        chosen.extend(m for m in matches if m not in chosen)
    return tuple(k for k in SECTION_ORDER if k in chosen)


def _cpu_time(records: Sequence[TrialRecord]) -> float:
    return float(sum(r.result.get("cpu_time", 0.0) for r in records if r.ok))


def run_sections(plan: Plan, campaign: Campaign,
                 only: Sequence[str] = SECTION_ORDER) -> list[SectionResult]:  # fmt: skip
    """Run the chosen sections and return their results in report order.

    All fixed trials of every chosen section go to the executor at once, then all the
    bisections side by side, so the workers stay busy across section boundaries. Each
    result records the CPU time its trials took.
    """
    mapped = [SECTIONS[k] for k in only if SECTIONS[k].specs is not None]
    searched = [SECTIONS[k] for k in only if SECTIONS[k].problems is not None]
    results: dict[str, SectionResult] = {}
    batches = []
    for section in mapped:
        specs, videos = section.specs(plan)
        batches.append((section, specs, videos))
    records = campaign.map([s for _, specs, _ in batches for s in specs],
                           desc=", ".join(s.key for s in mapped) or "trials")  # fmt: skip
    start = 0
    for section, specs, videos in batches:
        mine = records[start:start + len(specs)]
        start += len(specs)
        results[section.key] = section.analyse(plan, mine, videos)
        results[section.key].cpu_time = _cpu_time(mine)
    problems = [(section, section.problems(plan)) for section in searched]
    if problems:
        outcomes = campaign.bisect([p for _, ps in problems for p in ps],
                                   desc=", ".join(s.key for s in searched))  # fmt: skip
        start = 0
        for section, ps in problems:
            mine = outcomes[start:start + len(ps)]
            start += len(ps)
            results[section.key] = section.analyse(plan, mine)
            unique = {r.spec: r for o in mine for r in o.records}
            results[section.key].cpu_time = _cpu_time(list(unique.values()))
    return [results[k] for k in only]
