"""The identification's bookkeeping: targets, seeds, reductions, the lag estimator."""

from __future__ import annotations

import math

import click
import numpy as np
import pytest

from naogait.cli.identify import parse_seeds
from naogait.errors import InvalidInput
from naogait.experiments.identification import TARGETS, Target, ablation_gaps, summarise
from naogait.experiments.identification.measure import xcorr_lag
from naogait.sim.gap import ideal, thesis


def test_target_kinds() -> None:
    value = Target("k", "q", 40.0, 5.0, "ms", "value", "s")
    assert value.met(44.9) and value.met(35.0) and not value.met(45.1)
    assert not value.met(math.nan)
    at_most = Target("k", "q", 1.0, 0.5, "%", "at_most", "s")
    assert at_most.met(1.5) and not at_most.met(1.6)
    at_least = Target("k", "q", 50.0, 0.0, "%", "at_least", "s")
    assert at_least.met(50.0) and not at_least.met(49.9)
    with pytest.raises(InvalidInput, match=r"Target\.kind"):
        Target("k", "q", 1.0, 0.0, "-", "about", "s")


def test_target_keys_are_unique_and_sourced() -> None:
    keys = [t.key for t in TARGETS]
    assert len(keys) == len(set(keys))
    assert all(t.source for t in TARGETS)


def test_parse_seeds() -> None:
    assert parse_seeds("10-12") == [10, 11, 12]
    assert parse_seeds("0,3,5") == [0, 3, 5]
    assert parse_seeds("0-1,7") == [0, 1, 7]
    for bad in ("", "a", "3-1", "-2"):
        with pytest.raises(click.BadParameter):
            parse_seeds(bad)


def test_xcorr_lag_finds_a_known_delay() -> None:
    """A 2 Hz sinusoid delayed by 37 ms, sampled every 10 ms: the parabola-refined peak."""
    t = np.arange(0.0, 3.0, 0.01)
    command = np.sin(2 * np.pi * 2.0 * t)
    reading = 0.8 * np.sin(2 * np.pi * 2.0 * (t - 0.037)) + 0.1
    assert xcorr_lag(command, reading, 0.01) == pytest.approx(0.037, abs=0.002)


def _walk(fell: bool) -> dict:
    return {"fell": fell, "fall_time": 3.0 if fell else None, "gyro_std": 10.0}


def test_summarise_envelope_and_tilt() -> None:
    """Ten robots: one falls at 10 mm (within the allowed tenth), three at 20 mm."""
    raw = []
    for seed in range(10):
        raw.append(("walk", seed, ("forward", 0.0), _walk(False)))
        raw.append(("walk", seed, ("forward", 0.01), _walk(seed == 4)))
        raw.append(("walk", seed, ("forward", 0.02), _walk(seed < 3)))
        raw.append(("walk", seed, ("forward", 0.03), _walk(seed < 6)))
        raw.append(("tilt", seed, (10.0,), {"fell": seed == 9, "rebound": 20.0 + seed,
                                             "settling": 3.0}))
        raw.append(("lag_unloaded", seed, (), 40.0 + seed))
    found = {r.target.key: r for r in summarise(raw)}
    assert found["stable_forward"].measured == pytest.approx(10.0)
    assert not found["stable_forward"].met
    assert found["falls_forward_30"].measured == pytest.approx(60.0)
    assert found["falls_forward_30"].met
    assert found["rebound"].measured == pytest.approx(np.median(20.0 + np.arange(9)))
    assert found["lag_unloaded"].measured == pytest.approx(44.5)
    assert math.isnan(found["play_roll"].measured) and not found["play_roll"].met


def test_ablation_swaps_one_component() -> None:
    base, off = thesis(), ideal()
    gaps = ablation_gaps(base, off)
    assert gaps["all"] == base and gaps["none (ideal)"] == off
    without_play = gaps["without play"]
    assert without_play.backlash == off.backlash and without_play.servo == base.servo
    play_alone = gaps["play alone"]
    assert play_alone.backlash == base.backlash and play_alone.servo == off.servo
