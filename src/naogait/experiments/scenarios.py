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
from typing import Any

from naogait.errors import InvalidInput
from naogait.experiments import ball, beyond, gait, push, tilt
from naogait.experiments.campaign import BisectionOutcome, BisectionProblem, Campaign, TrialSpec
from naogait.experiments.common import CONTROLLER_NAMES
from naogait.experiments.plan import Plan
from naogait.experiments.results import SectionResult

__all__ = ["CONTROLLER_NAMES", "SECTIONS", "SECTION_ORDER", "parse_only", "run_sections"]


@dataclass(frozen=True)
class Section:
    """One experiment: how to run it and analyse it.

    Attributes:
        key: Section number (``"6.2"``) or name (``"map"``).
        title: Title.
        run: ``(plan, campaign) -> SectionResult``.
    """

    key: str
    title: str
    run: Callable[[Plan, Campaign], SectionResult]


def _mapped(specs_fn: Callable[[Plan], tuple[list[TrialSpec], dict[TrialSpec, str]]],
            analyse: Callable[..., SectionResult], key: str,
            **extra: Any) -> Callable[[Plan, Campaign], SectionResult]:  # fmt: skip
    def run(plan: Plan, campaign: Campaign) -> SectionResult:
        specs, videos = specs_fn(plan)
        records = campaign.map(specs, desc=key)
        return analyse(plan, records, videos, **extra)

    return run


def _bisected(problems_fn: Callable[[Plan], list[BisectionProblem]],
              analyse: Callable[[Plan, Sequence[BisectionOutcome]], SectionResult],
              key: str) -> Callable[[Plan, Campaign], SectionResult]:  # fmt: skip
    def run(plan: Plan, campaign: Campaign) -> SectionResult:
        return analyse(plan, campaign.bisect(problems_fn(plan), desc=key))

    return run


SECTIONS: dict[str, Section] = {
    "6.2": Section("6.2", "Gait stability", _mapped(gait.specs, gait.analyse, "6.2")),
    "6.3.1": Section("6.3.1", "Tilt and release", _mapped(tilt.specs, tilt.analyse, "6.3.1")),
    "6.3.2.1": Section("6.3.2.1", "Lateral push on the spot",
                       _mapped(push.specs, push.analyse, "6.3.2.1")),
    "6.3.2.2": Section("6.3.2.2", "Ball in the back on the spot",
                       _mapped(lambda p: ball.specs(p, "6.3.2.2"), ball.analyse, "6.3.2.2",
                               section="6.3.2.2")),
    "6.3.3": Section("6.3.3", "Ball from behind, walking forward",
                     _mapped(lambda p: ball.specs(p, "6.3.3"), ball.analyse, "6.3.3",
                             section="6.3.3")),
    "map": Section("map", "Push-recovery map",
                   _bisected(beyond.map_problems, beyond.map_analyse, "map")),
    "speeds": Section("speeds", "Fastest speeds",
                      _bisected(beyond.speed_problems, beyond.speeds_analyse, "speeds")),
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


def run_sections(plan: Plan, campaign: Campaign,
                 only: Sequence[str] = SECTION_ORDER) -> list[SectionResult]:  # fmt: skip
    """Run the chosen sections in report order (each result records its wall time)."""
    import time

    results = []
    for key in only:
        started = time.perf_counter()
        result = SECTIONS[key].run(plan, campaign)
        result.wall_time = time.perf_counter() - started
        results.append(result)
    return results
