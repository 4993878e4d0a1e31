"""The experiments of the thesis' chapter 6, and two beyond it, as seeded scenarios.

Each section is declared with the skeleton of :mod:`naogait.experiments.section`: it builds
its trials (:class:`~naogait.experiments.spec.TrialSpec`) from a
:class:`~naogait.experiments.plan.Plan`, they run through a
:class:`~naogait.experiments.campaign.Campaign`, and it analyses the records into a
:class:`~naogait.experiments.results.SectionResult`: tables next to the thesis' own result,
comparisons with the thesis' claims (:mod:`naogait.experiments.claims`) whose verdicts are
computed from the numbers, metrics and figure data.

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

from collections.abc import Sequence

from naogait.errors import InvalidInput
from naogait.experiments import ball, beyond, gait, push, tilt
from naogait.experiments.campaign import Campaign
from naogait.experiments.plan import Plan
from naogait.experiments.results import SectionResult
from naogait.experiments.section import SearchSection, Section, TrialSection

__all__ = ["SECTIONS", "SECTION_ORDER", "parse_only", "run_sections"]

#: Every section by key, declared with :mod:`naogait.experiments.section`.
SECTIONS: dict[str, Section] = {s.key: s for s in (
    gait.SECTION, tilt.SECTION, push.SECTION, ball.ON_SPOT, ball.FORWARD, beyond.MAP,
    beyond.SPEEDS)}  # fmt: skip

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
    """Run the chosen sections and return their results in report order.

    All fixed trials of every chosen section go to the executor at once, then all the
    bisections side by side, so the workers stay busy across section boundaries. Each
    result records the CPU time its trials took.
    """
    mapped = [s for k in only if isinstance(s := SECTIONS[k], TrialSection)]
    searched = [s for k in only if isinstance(s := SECTIONS[k], SearchSection)]
    results: dict[str, SectionResult] = {}
    batches = []
    for section in mapped:
        specs, videos = section.specs(plan)
        batches.append((section, specs, videos))
    records = campaign.map([s for _, specs, _ in batches for s in specs],
                           desc=", ".join(s.key for s in mapped) or "trials")  # fmt: skip
    start = 0
    for section, specs, videos in batches:
        results[section.key] = section.result(plan, records[start:start + len(specs)], videos)
        start += len(specs)
    problems = [(section, section.problems(plan)) for section in searched]
    if problems:
        outcomes = campaign.bisect([p for _, ps in problems for p in ps],
                                   desc=", ".join(s.key for s in searched))  # fmt: skip
        start = 0
        for section, ps in problems:
            results[section.key] = section.result(plan, outcomes[start:start + len(ps)])
            start += len(ps)
    return [results[k] for k in only]
