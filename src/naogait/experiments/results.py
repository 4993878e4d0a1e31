"""What an experiment section produces, and how it is compared with the thesis.

A :class:`SectionResult` holds the tables, the metrics for ``metrics.json``, the data for the
figures and a list of :class:`Comparison` objects. A comparison's verdict is computed from
the numbers by a stated rule (:func:`compare_value`, :func:`compare_rate`,
:func:`compare_effect`), so the report can never say "agrees" where the numbers do not.
:func:`judge` applies the rule of a thesis claim (:mod:`naogait.experiments.claims`) to the
simulation's side of it, a :class:`Measured`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

from naogait.errors import InvalidInput
from naogait.experiments.claims import EFFECT, RATE, Claim, claims_of, effect_text
from naogait.experiments.metrics import Survival

__all__ = [
    "AGREES",
    "DIFFERS",
    "NONE_OF_GRID",
    "UNDETERMINED",
    "Comparison",
    "Measured",
    "SectionResult",
    "Table",
    "compare_effect",
    "compare_rate",
    "compare_value",
    "count_verdicts",
    "judge",
    "judge_section",
]

AGREES = "agrees"
DIFFERS = "differs"
UNDETERMINED = "undetermined"


@dataclass(frozen=True)
class Comparison:
    """One claim of the thesis checked against the simulation.

    Attributes:
        claim: The quantity or claim (``"largest stable forward speed, AM on"``).
        thesis: The thesis' value, as text with its unit.
        simulated: The simulated value, as text with its unit.
        rule: How the verdict is decided (``"|sim - thesis| <= 0.04 m/s"``).
        verdict: :data:`AGREES`, :data:`DIFFERS` or :data:`UNDETERMINED` (no data).
        direction: ``"higher"``/``"lower"`` when the simulation differs upwards/downwards,
            ``"opposite"`` for an effect of the other sign, else None.
        reason: Why the simulation may differ (chosen by ``direction``); empty if it agrees.
    """

    claim: str
    thesis: str
    simulated: str
    rule: str
    verdict: str
    direction: str | None = None
    reason: str = ""


@dataclass(frozen=True)
class Table:
    """A Markdown table.

    Attributes:
        title: Caption.
        columns: Column headers.
        rows: One sequence of cells (already formatted text) per row.
    """

    title: str
    columns: tuple[str, ...]
    rows: tuple[tuple[str, ...], ...]


@dataclass
class SectionResult:
    """Everything one experiment section reports.

    Attributes:
        key: Section number as in the thesis (``"6.2"``) or ``"map"``/``"speeds"``.
        title: Section title.
        summary: What was run, in one paragraph (computed from the plan).
        configuration: Parameters of the runs (for the report and ``metrics.json``).
        seeds: Seeds used.
        tables: The section's tables.
        comparisons: Claims of the thesis checked against the numbers.
        metrics: Plain JSON-able numbers for ``metrics.json``.
        figures: Data for the figures, by figure name (arrays, curves), used by the report.
        videos: MP4 bytes by file name (one trial per key scenario).
        errors: Trials that raised, as ``label: message``.
        trials: Number of trials run.
        realised: Per controller configuration, the engine switches its trials really set
            and the mean fraction of cycles the balance loop was closed (``{"switches",
            "closed_loop_fraction"}``).
        cpu_time: CPU time of the section's trials, summed over the workers [s].
        notes: Remarks the report prints after the figures (a figure that could not be
            drawn, and why).
    """

    key: str
    title: str
    summary: str = ""
    configuration: dict[str, Any] = field(default_factory=dict)
    seeds: tuple[int, ...] = ()
    tables: list[Table] = field(default_factory=list)
    comparisons: list[Comparison] = field(default_factory=list)
    metrics: dict[str, Any] = field(default_factory=dict)
    figures: dict[str, Any] = field(default_factory=dict)
    videos: dict[str, bytes] = field(default_factory=dict)
    errors: list[str] = field(default_factory=list)
    trials: int = 0
    realised: dict[str, dict[str, Any]] = field(default_factory=dict)
    cpu_time: float = 0.0
    notes: list[str] = field(default_factory=list)


#: Stands for "none of the grid" in a comparison (no stable step size, no recovered tilt):
#: below every value, so "none" is lower than any thesis value and worse than any grid value.
NONE_OF_GRID = -math.inf


def _fmt(value: float | None, unit: str, digits: int) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "n/a"
    if value == NONE_OF_GRID:
        return "none"
    if math.isinf(value):
        return "not reached"
    return f"{value:.{digits}f} {unit}".strip()


def compare_value(claim: str, thesis: float, simulated: float | None, tolerance: float,
                  unit: str, reasons: Mapping[str, str], digits: int = 2,
                  thesis_text: str | None = None) -> Comparison:  # fmt: skip
    """A number against the thesis' number, within an absolute tolerance.

    Verdict: agrees if ``|simulated - thesis| <= tolerance`` (plus a rounding allowance of
    1e-9 relative, so that grid values on the tolerance's edge count); undetermined if the
    simulated value is missing (None or NaN); otherwise differs, ``direction`` higher or lower.

    Args:
        claim: The quantity.
        thesis: The thesis' value (in ``unit``).
        simulated: The simulated value (in ``unit``); ``inf`` counts as higher,
            :data:`NONE_OF_GRID` (none of the grid qualified) as lower.
        tolerance: Allowed absolute difference (in ``unit``), stated in the rule.
        unit: Unit text.
        reasons: Reason texts keyed ``"higher"`` and ``"lower"``.
        digits: Decimals in the text.
        thesis_text: Text for the thesis' value (default: formatted number).
    """
    rule = f"|sim - thesis| <= {tolerance:g} {unit}".strip()
    thesis_str = thesis_text or _fmt(thesis, unit, digits)
    if simulated is None or (isinstance(simulated, float) and math.isnan(simulated)):
        return Comparison(claim, thesis_str, "n/a", rule, UNDETERMINED)
    if abs(simulated - thesis) <= tolerance + 1e-9 * max(1.0, abs(thesis)):
        return Comparison(claim, thesis_str, _fmt(simulated, unit, digits), rule, AGREES)
    direction = "higher" if simulated > thesis else "lower"
    return Comparison(claim, thesis_str, _fmt(simulated, unit, digits), rule, DIFFERS,
                      direction, reasons.get(direction, ""))  # fmt: skip


def compare_rate(claim: str, thesis_survived: int, thesis_trials: int, simulated: Survival,
                 reasons: Mapping[str, str]) -> Comparison:  # fmt: skip
    """A survival count against the thesis' count.

    Verdict: agrees if the thesis' rate lies inside the simulation's 95 % Wilson interval
    (:func:`~naogait.experiments.metrics.survival_rate`); undetermined without trials.

    Args:
        claim: The quantity.
        thesis_survived: Trials the thesis' robot survived.
        thesis_trials: Trials the thesis ran.
        simulated: The simulated survival.
        reasons: Reason texts keyed ``"higher"`` and ``"lower"``.
    """
    rate = thesis_survived / thesis_trials
    rule = "thesis rate inside the simulation's 95 % Wilson interval"
    thesis_str = f"{thesis_survived}/{thesis_trials}"
    if simulated.trials == 0:
        return Comparison(claim, thesis_str, "n/a", rule, UNDETERMINED)
    sim_str = (f"{simulated.survived}/{simulated.trials} "
               f"[{simulated.low:.2f}, {simulated.high:.2f}]")  # fmt: skip
    if simulated.low - 1e-12 <= rate <= simulated.high + 1e-12:
        return Comparison(claim, thesis_str, sim_str, rule, AGREES)
    direction = "higher" if simulated.rate > rate else "lower"
    return Comparison(claim, thesis_str, sim_str, rule, DIFFERS, direction,
                      reasons.get(direction, ""))  # fmt: skip


def compare_effect(claim: str, thesis_text: str, better: float | None, worse: float | None,
                   higher_is_better: bool, unit: str, reason: str,
                   digits: int = 2, margin: float = 0.0) -> Comparison:  # fmt: skip
    """The sign of an effect the thesis reports (controller A better than B).

    Verdict: agrees if ``better`` beats ``worse`` by more than ``margin`` in the stated
    direction (higher or lower is better); undetermined if either is missing; otherwise
    differs with direction ``"opposite"``.

    Args:
        claim: The effect (``"AM raises the largest stable forward speed"``).
        thesis_text: The thesis' numbers behind it.
        better: Simulated value of the configuration the thesis found better.
        worse: Simulated value of the one it found worse.
        higher_is_better: Direction of "better".
        unit: Unit text.
        reason: Why the simulation may show no or the opposite effect.
        digits: Decimals in the text.
        margin: Required difference (in ``unit``) for the effect to count.
    """
    sign = ">" if higher_is_better else "<"
    rule = f"sim: better {sign} worse" + (f" by more than {margin:g} {unit}" if margin else "")
    if better is None or worse is None or math.isnan(better) or math.isnan(worse):
        return Comparison(claim, thesis_text, "n/a", rule, UNDETERMINED)
    sim_text = f"{_fmt(better, unit, digits)} vs {_fmt(worse, unit, digits)}"
    diff = (better - worse) if higher_is_better else (worse - better)
    if math.isnan(diff):  # inf - inf: both not reached
        return Comparison(claim, thesis_text, sim_text, rule, UNDETERMINED)
    if diff > margin:
        return Comparison(claim, thesis_text, sim_text, rule, AGREES)
    return Comparison(claim, thesis_text, sim_text, rule, DIFFERS, "opposite", reason)


def count_verdicts(comparisons: Sequence[Comparison]) -> dict[str, int]:
    """Number of comparisons per verdict."""
    out = {AGREES: 0, DIFFERS: 0, UNDETERMINED: 0}
    for c in comparisons:
        out[c.verdict] += 1
    return out


@dataclass(frozen=True)
class Measured:
    """The simulation's side of one claim of the thesis.

    Attributes:
        value: For a value claim the number in the claim's unit (None or NaN: no data,
            :data:`NONE_OF_GRID`: none of the grid qualified, infinity: not reached); for a
            rate claim the :class:`~naogait.experiments.metrics.Survival`; for an effect the
            values ``(better, worse)`` of the configurations the thesis found better and
            worse.
        reasons: Why the simulation may differ, by :attr:`Comparison.direction`:
            ``"higher"`` and ``"lower"`` (value and rate claims) or ``"opposite"`` (effects).
        resolution: The run's resolution in the claim's unit (a grid step, a search's
            tolerance): the tolerance is the larger of it and the claim's; a claim without
            a tolerance needs it.
        lower_bound: The value is only a lower bound (a search that ended at the top of its
            bracket, the engine's command limit).
    """

    value: Any
    reasons: Mapping[str, str]
    resolution: float | None = None
    lower_bound: bool = False


def judge(claim: Claim, measured: Measured) -> Comparison:
    """The verdict on one claim, by the claim's rule.

    Raises:
        InvalidInput: A value claim without a tolerance and no resolution measured.
    """
    if claim.rule == RATE:
        survived, trials = claim.value
        return compare_rate(claim.quantity, survived, trials, measured.value, measured.reasons)
    if claim.rule == EFFECT:
        better, worse = measured.value
        return compare_effect(claim.quantity, effect_text(claim), better, worse,
                              bool(claim.higher_is_better), claim.unit,
                              measured.reasons.get("opposite", ""), digits=claim.digits)
    tolerance = claim.tolerance
    if measured.resolution is not None:
        tolerance = (measured.resolution if tolerance is None
                     else max(tolerance, measured.resolution))  # fmt: skip
    if tolerance is None:
        raise InvalidInput(f"claim {claim.id}: its tolerance is the run's resolution, but none "
                           f"was measured")  # fmt: skip
    out = compare_value(claim.quantity, claim.value, measured.value, tolerance, claim.unit,
                        measured.reasons, digits=claim.digits, thesis_text=claim.text)
    if measured.lower_bound:
        out = replace(out, simulated=f">= {out.simulated} (engine limit)")
    return out


def judge_section(section: str, measured: Mapping[str, Measured]) -> list[Comparison]:
    """The verdicts on every claim of a section, in the claims' order.

    Raises:
        InvalidInput: ``measured`` does not hold exactly the section's claims.
    """
    claims = claims_of(section)
    expected = [c.id for c in claims]
    if set(measured) != set(expected):
        raise InvalidInput(f"section {section}: measured claims must be {sorted(expected)}, "
                           f"got {sorted(measured)}")  # fmt: skip
    return [judge(c, measured[c.id]) for c in claims]
