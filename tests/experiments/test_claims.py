"""The table of the thesis' claims: valid entries, and the only source of what the report says
about the thesis (checked on a synthetic robot, no physics)."""

from __future__ import annotations

import math
import re
import string
from dataclasses import replace

import pytest
import synthetic

from naogait.errors import InvalidInput
from naogait.experiments.campaign import Campaign
from naogait.experiments.claims import (
    CLAIMS,
    EFFECT,
    RATE,
    RULES,
    UNITS,
    VALUE,
    _table,
    claims_of,
    effect_text,
    thesis_cell,
)
from naogait.experiments.executors import LocalExecutor
from naogait.experiments.metrics import survival_rate
from naogait.experiments.plan import QUICK
from naogait.experiments.results import (
    AGREES,
    DIFFERS,
    NONE_OF_GRID,
    Measured,
    judge,
    judge_section,
)
from naogait.experiments.scenarios import SECTION_ORDER, run_sections

PLAN = replace(QUICK, gait_steps=(0.0, 0.02, 0.04), tilt_duration=6.0, push_time=3.0,
               push_after=4.0, videos=())  # fmt: skip


@pytest.fixture(scope="module")
def sections():
    results = run_sections(PLAN, Campaign(LocalExecutor(1), synthetic.trial, progress=False))
    return {s.key: s for s in results}


def thesis_side(claim):
    """How the report must state the thesis' side of a claim."""
    if claim.rule == EFFECT:
        return effect_text(claim)
    if claim.rule == RATE:
        return "{}/{}".format(*claim.value)
    if claim.text:
        return claim.text
    return f"{claim.value:.{claim.digits}f} {claim.unit}".strip()


def test_every_claim_is_well_formed():
    assert list(CLAIMS) == [c.id for c in CLAIMS.values()]
    for claim in CLAIMS.values():
        assert claim.id.startswith(claim.section + "/"), claim.id
        assert claim.section in SECTION_ORDER
        assert claim.rule in RULES and claim.unit in UNITS
        assert re.match(r"^6\.\d", claim.source), claim.source  # a thesis section first
        if claim.rule == VALUE:
            assert isinstance(claim.value, float) and math.isfinite(claim.value)
            assert claim.tolerance is None or claim.tolerance > 0.0
        if claim.rule == RATE:
            survived, trials = claim.value
            assert 0 <= survived <= trials
        if claim.rule == EFFECT:
            assert claim.value is None and isinstance(claim.higher_is_better, bool)
            fields = {f for _, f, _, _ in string.Formatter().parse(claim.text) if f}
            if claim.between is None:
                assert not fields, claim.id
            else:
                assert {f.split("[")[0] for f in fields} == {"better", "worse"}, claim.id
                for ref in claim.between:
                    assert CLAIMS[ref].section == claim.section
                    assert CLAIMS[ref].rule != EFFECT and CLAIMS[ref].unit == claim.unit


def test_effects_restate_the_values_of_their_claims():
    assert effect_text(CLAIMS["6.2/forward/am_raises_speed"]) == "0.20 vs 0.08 m/s"
    assert effect_text(CLAIMS["6.2/sideways/am_raises_speed"]) == "0.10 vs 0.02 m/s"
    assert effect_text(CLAIMS["6.3.1/am_raises_rebound"]) == "88 % vs 18 %"
    assert effect_text(CLAIMS["6.3.1/am_shortens_settling"]) == "1.25 s vs about 4 s"
    assert effect_text(CLAIMS["6.3.2.2/am_turns_falls"]) == "10/10 vs 0/10"


def test_the_fastest_speeds_check_the_values_of_thesis_6_2():
    for motion in ("forward", "sideways"):
        for c in ("open_loop", "am"):
            fastest, largest = CLAIMS[f"speeds/{motion}/{c}"], CLAIMS[f"6.2/{motion}/{c}"]
            assert fastest.value == largest.value and fastest.unit == largest.unit
            assert fastest.tolerance == (0.04 if motion == "forward" else 0.02)


def test_bad_claims_are_rejected():
    good = CLAIMS["6.3.1/rebound/am"]
    with pytest.raises(InvalidInput, match="rule must be one of"):
        replace(good, rule="ratio")
    with pytest.raises(InvalidInput, match="unit must be one of"):
        replace(good, unit="km/h")
    with pytest.raises(InvalidInput, match="needs a float value and a positive tolerance"):
        replace(good, tolerance=0.0)
    with pytest.raises(InvalidInput, match=r"needs \(survived, trials\)"):
        replace(CLAIMS["6.3.2.2/survived/am"], value=(11, 10))
    with pytest.raises(InvalidInput, match="an effect claim needs a text"):
        replace(CLAIMS["6.3.1/am_raises_rebound"], higher_is_better=None)
    with pytest.raises(InvalidInput, match="must not be empty"):
        replace(good, source="")
    with pytest.raises(InvalidInput, match="ids must be unique"):
        _table([good, good])


def test_thesis_cells():
    assert thesis_cell("6.2/forward/am", ".2f") == "0.20"
    assert thesis_cell("6.2/forward/am_timing", ".2f") == "-"
    assert thesis_cell("6.3.1/settling/open_loop") == "4"
    assert thesis_cell("6.3.2.2/survived/open_loop") == "0/10"
    with pytest.raises(InvalidInput, match="an effect has no value"):
        thesis_cell("6.3.1/am_raises_rebound")


def test_judge_applies_the_claims_rule_and_tolerance():
    reasons = {"higher": "up", "lower": "down"}
    speed = CLAIMS["6.2/forward/am"]  # tolerance: the run's grid step
    with pytest.raises(InvalidInput, match="none was measured"):
        judge(speed, Measured(0.2, reasons))
    cmp = judge(speed, Measured(0.16, reasons, resolution=0.04))
    assert (cmp.verdict, cmp.rule, cmp.thesis) == (AGREES, "|sim - thesis| <= 0.04 m/s",
                                                   "0.20 m/s")  # fmt: skip
    fastest = CLAIMS["speeds/forward/am"]  # 0.04 m/s, widened to a coarser search
    assert judge(fastest, Measured(0.1, reasons, resolution=0.1)).verdict == AGREES
    assert judge(fastest, Measured(0.1, reasons, resolution=0.01)).rule.endswith("0.04 m/s")
    at_limit = judge(fastest, Measured(0.2, reasons, resolution=0.1, lower_bound=True))
    assert at_limit.simulated == ">= 0.20 m/s (engine limit)"
    none = judge(CLAIMS["6.3.1/largest_tilt/am"], Measured(NONE_OF_GRID, reasons))
    assert (none.verdict, none.reason) == (DIFFERS, "down")
    rate = judge(CLAIMS["6.3.2.2/survived/am"], Measured(survival_rate([True] * 4), reasons))
    assert (rate.verdict, rate.direction, rate.thesis) == (DIFFERS, "lower", "10/10")
    effect = judge(CLAIMS["6.3.1/am_shortens_settling"], Measured((2.0, 1.0), {"opposite": "o"}))
    assert (effect.verdict, effect.reason, effect.rule) == (DIFFERS, "o", "sim: better < worse")


def test_a_section_measures_exactly_its_claims():
    reasons = {"higher": "", "lower": ""}
    measured = {c.id: Measured(survival_rate([False]), reasons) for c in claims_of("6.3.3")
                if c.rule == RATE}  # fmt: skip
    with pytest.raises(InvalidInput, match="measured claims must be"):
        judge_section("6.3.3", measured)
    with pytest.raises(InvalidInput, match="measured claims must be"):
        judge_section("map", measured)
    assert judge_section("map", {}) == []


def test_every_claim_the_report_states_comes_from_the_table(sections):
    assert set(sections) == set(SECTION_ORDER)
    for key, section in sections.items():
        claims = claims_of(key)
        assert [c.claim for c in section.comparisons] == [c.quantity for c in claims], key
        for comparison, claim in zip(section.comparisons, claims, strict=True):
            assert comparison.thesis == thesis_side(claim), claim.id
            if claim.rule == VALUE:
                tolerance = float(comparison.rule.split("<= ")[1].split()[0])
                assert claim.tolerance is None or tolerance >= claim.tolerance
                assert comparison.rule.endswith(f" {claim.unit}")
            elif claim.rule == RATE:
                assert comparison.rule == "thesis rate inside the simulation's 95 % Wilson " \
                                          "interval"
            else:
                sign = ">" if claim.higher_is_better else "<"
                assert comparison.rule == f"sim: better {sign} worse"


def test_every_thesis_value_in_a_table_comes_from_the_table(sections):
    for key, section in sections.items():
        allowed = {"-"} | {thesis_cell(c.id, spec) for c in claims_of(key) if c.rule != EFFECT
                           for spec in ("g", ".2f")}  # fmt: skip
        for table in section.tables:
            for i, column in enumerate(table.columns):
                if column.startswith("thesis"):
                    cells = {row[i] for row in table.rows}
                    assert cells <= allowed, (key, table.title, cells - allowed)
