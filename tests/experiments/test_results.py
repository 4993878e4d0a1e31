"""Verdict rules of the thesis comparisons."""

from __future__ import annotations

import math

from naogait.experiments.metrics import survival_rate
from naogait.experiments.results import (
    AGREES,
    DIFFERS,
    NONE_OF_GRID,
    UNDETERMINED,
    compare_effect,
    compare_rate,
    compare_value,
    count_verdicts,
)

REASONS = {"higher": "up", "lower": "down"}


def test_compare_value():
    assert compare_value("x", 0.20, 0.17, 0.04, "m/s", REASONS).verdict == AGREES
    assert compare_value("x", 0.20, 0.24, 0.04, "m/s", REASONS).verdict == AGREES  # edge
    high = compare_value("x", 0.20, 0.30, 0.04, "m/s", REASONS)
    assert (high.verdict, high.direction, high.reason) == (DIFFERS, "higher", "up")
    none = compare_value("x", 0.08, NONE_OF_GRID, 0.04, "m/s", REASONS)
    assert (none.verdict, none.direction, none.simulated) == (DIFFERS, "lower", "none")
    assert compare_value("x", 1.25, math.inf, 0.5, "s", REASONS).simulated == "not reached"
    assert compare_value("x", 0.2, None, 0.04, "m/s", REASONS).verdict == UNDETERMINED
    assert compare_value("x", 0.2, math.nan, 0.04, "m/s", REASONS).verdict == UNDETERMINED


def test_compare_rate_uses_the_wilson_interval():
    # 8/10 survived: interval [0.49, 0.94]; the thesis' 10/10 lies outside, 7/10 inside.
    sim = survival_rate([False] * 8 + [True] * 2)
    assert compare_rate("ball", 10, 10, sim, REASONS).verdict == DIFFERS
    assert compare_rate("ball", 10, 10, sim, REASONS).direction == "lower"
    assert compare_rate("ball", 7, 10, sim, REASONS).verdict == AGREES
    assert compare_rate("ball", 0, 10, survival_rate([]), REASONS).verdict == UNDETERMINED


def test_compare_effect():
    assert compare_effect("e", "t", 0.2, 0.08, True, "m/s", "r").verdict == AGREES
    assert compare_effect("e", "t", 0.08, 0.2, True, "m/s", "r").direction == "opposite"
    assert compare_effect("e", "t", 1.0, 4.0, False, "s", "r").verdict == AGREES
    assert compare_effect("e", "t", 0.2, 0.2, True, "m/s", "r").verdict == DIFFERS
    assert compare_effect("e", "t", 0.0, NONE_OF_GRID, True, "m/s", "r").verdict == AGREES
    assert compare_effect("e", "t", NONE_OF_GRID, NONE_OF_GRID, True, "", "r").verdict \
        == UNDETERMINED
    assert compare_effect("e", "t", 0.25, 0.2, True, "m/s", "r", margin=0.1).verdict == DIFFERS
    assert compare_effect("e", "t", None, 0.2, True, "m/s", "r").verdict == UNDETERMINED
    verdicts = count_verdicts([compare_effect("e", "t", 1.0, 0.0, True, "", "r"),
                               compare_effect("e", "t", None, 0.0, True, "", "r")])
    assert verdicts == {AGREES: 1, DIFFERS: 0, UNDETERMINED: 1}
