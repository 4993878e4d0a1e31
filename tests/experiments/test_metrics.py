"""Chapter-6 metrics on synthetic logs whose answers are known in closed form."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import stats

from naogait.errors import InvalidInput
from naogait.experiments.metrics import (
    DEFAULT_METRICS,
    Bisection,
    bisect_threshold,
    gyro_std,
    largest_stable,
    out_of_step,
    rebound_reduction,
    resynchronisation_time,
    scheduled_steps,
    settling_time,
    survival_rate,
    survives_over_seeds,
    swing_load,
    tilt_settling_time,
    window_std,
)

DT = 0.01


# ----------------------------------------------------------------------------- 6.2 gyro std


def test_gyro_std_discards_the_start_and_matches_a_sinusoid_rms():
    # After 5 s the gyro is a sinusoid of amplitude a plus an offset: the std over whole
    # periods is a / sqrt(2); the violent start must be discarded.
    t = np.arange(0.0, 35.0, DT)
    a = np.array([0.3, 0.1, 0.05])
    gyro = 0.02 + a * np.sin(2 * np.pi * 2.0 * t)[:, None]
    gyro[t < 5.0] = 10.0 * np.cos(7.0 * t[t < 5.0])[:, None]
    np.testing.assert_allclose(gyro_std(t, gyro), a / math.sqrt(2.0), rtol=1e-3)


def test_gyro_std_ignores_missing_readings():
    rng = np.random.default_rng(1)
    t = np.arange(0.0, 35.0, DT)
    x = rng.normal(0.0, 0.2, t.size)
    with_gaps = x.copy()
    with_gaps[::7] = np.nan
    inside = (t >= 5.0) & (t < 35.0) & np.isfinite(with_gaps)
    assert gyro_std(t, with_gaps) == pytest.approx(np.std(x[inside]))


def test_gyro_std_short_window_config():
    t = np.arange(0.0, 8.0, DT)
    x = np.where(t < 2.0, 5.0, np.sin(2 * np.pi * t))
    cfg = replace(DEFAULT_METRICS, stability_discard=2.0, stability_window=6.0)
    assert gyro_std(t, x, cfg) == pytest.approx(1 / math.sqrt(2.0), rel=1e-3)


def test_gyro_std_rejects_a_log_shorter_than_the_window():
    t = np.arange(0.0, 20.0, DT)
    with pytest.raises(InvalidInput, match="before the stability window"):
        gyro_std(t, np.zeros(t.size))


@pytest.mark.parametrize(
    ("time", "values", "match"),
    [
        ([0.0], [1.0], "at least 2 samples"),
        ([0.0, 0.0, 1.0], [1.0, 2.0, 3.0], "strictly increasing"),
        ([0.0, np.nan], [1.0, 2.0], "time must be finite"),
        ([0.0, 1.0, 2.0], [1.0, 2.0], "3 samples"),
        ([0.0, 1.0, 2.0], [1.0, np.inf, 2.0], "infinite"),
    ],
)
def test_window_std_bad_input(time, values, match):
    with pytest.raises(InvalidInput, match=match):
        window_std(time, values, 0.0, 2.0)


def test_window_std_needs_two_samples_and_an_ordered_window():
    t = np.arange(0.0, 1.0, 0.1)
    with pytest.raises(InvalidInput, match="fewer than 2"):
        window_std(t, t, 0.0, 0.05)
    with pytest.raises(InvalidInput, match="start < stop"):
        window_std(t, t, 0.5, 0.5)


# ----------------------------------------------------------------------------- 6.3.1 tilt


def damped(t, t0, amp, sigma, omega):
    s = np.where(t >= t0, amp * np.exp(-sigma * (t - t0)) * np.sin(omega * (t - t0)), 0.0)
    return s


@pytest.mark.parametrize(("sigma", "omega"), [(0.5, 8.0), (3.0, 6.0), (4.0, 6.0)])
def test_rebound_reduction_of_a_damped_oscillation(sigma, omega):
    # Successive extrema of exp(-s t) sin(w t) are pi/w apart and their magnitudes shrink by
    # exp(-s pi / w): the rebound reduction is 100 (1 - exp(-s pi / w)).
    t = np.arange(0.0, 6.0, 0.001)
    rate = -damped(t, 1.0, 2.0, sigma, omega)  # released towards negative roll
    rebound = rebound_reduction(t, rate, 1.0)
    expected = 100.0 * (1.0 - math.exp(-sigma * math.pi / omega))
    assert rebound.reduction_percent == pytest.approx(expected, abs=0.2)
    t_peak = 1.0 + math.atan2(omega, sigma) / omega
    assert rebound.release_peak_time == pytest.approx(t_peak, abs=2e-3)
    assert rebound.rebound_peak_time == pytest.approx(t_peak + math.pi / omega, abs=2e-3)


def test_rebound_reduction_is_robust_to_gyro_noise():
    rng = np.random.default_rng(3)
    t = np.arange(0.0, 6.0, DT)
    clean = damped(t, 0.5, 1.5, 1.0, 7.0)
    noisy = clean + rng.normal(0.0, 0.01, t.size)
    expected = 100.0 * (1.0 - math.exp(-1.0 * math.pi / 7.0))
    assert rebound_reduction(t, noisy, 0.5).reduction_percent == pytest.approx(expected, abs=3)


def test_rebound_reduction_without_reversal_or_motion():
    t = np.arange(0.0, 3.0, DT)
    one_way = np.where(t > 1.0, -np.exp(-(t - 1.5) ** 2 * 20.0), 0.0)
    r = rebound_reduction(t, one_way, 1.0)
    assert r.reduction_percent == 100.0 and r.rebound_peak == 0.0
    assert r.release_peak == pytest.approx(1.0, abs=1e-3)
    still = rebound_reduction(t, np.full(t.size, 0.01), 0.0)
    assert math.isnan(still.reduction_percent)


def test_rebound_reduction_bad_input():
    t = np.arange(0.0, 1.0, DT)
    with pytest.raises(InvalidInput, match="t_release must lie inside"):
        rebound_reduction(t, np.zeros(t.size), 2.0)
    with pytest.raises(InvalidInput, match="rate must be 1-D"):
        rebound_reduction(t, np.zeros((t.size, 2)), 0.0)
    with pytest.raises(InvalidInput, match="rebound_band"):
        rebound_reduction(t, np.zeros(t.size), 0.0, replace(DEFAULT_METRICS, rebound_band=0.0))


def test_settling_time_of_an_exponential_decay():
    # |x| = A exp(-t / tau) leaves the band b for the last time at tau ln(A / b).
    t = np.arange(0.0, 10.0, 0.001)
    x = 0.8 * np.exp(-(t - 2.0) / 0.7)
    x[t < 2.0] = 0.8
    expected = 0.7 * math.log(0.8 / 0.05)
    assert settling_time(t, x, 2.0, 0.05) == pytest.approx(expected, abs=2e-3)


def test_settling_time_of_a_damped_oscillation_against_brute_force():
    # Reference: the envelope peaks of the damped sinusoid, solved independently.
    t = np.arange(0.0, 10.0, 0.0005)
    sigma, omega, amp, band = 1.2, 9.0, 1.0, 0.1
    x = damped(t, 0.0, amp, sigma, omega)
    phase = math.atan2(omega, sigma)
    peaks = [(phase + k * math.pi) / omega for k in range(200)]
    last = max(p for p in peaks if amp * math.exp(-sigma * p) * math.sin(phase) > band)
    # The band is left for the last time on the falling side of that peak: bisect it.
    lo, hi = last, last + math.pi / (2 * omega)
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if abs(damped(np.array([mid]), 0.0, amp, sigma, omega)[0]) > band \
            else (lo, mid)
    assert settling_time(t, x, 0.0, band) == pytest.approx(lo, abs=1e-3)


def test_settling_time_edges():
    t = np.arange(0.0, 2.0, DT)
    assert settling_time(t, np.zeros(t.size), 0.5, 0.1) == 0.0
    assert settling_time(t, np.ones(t.size), 0.5, 0.1) == math.inf
    assert settling_time(t, np.ones(t.size), 0.5, 0.1, final=1.0) == 0.0
    with pytest.raises(InvalidInput, match="band must be a finite positive"):
        settling_time(t, np.zeros(t.size), 0.5, -1.0)
    with pytest.raises(InvalidInput, match="t_start must lie inside"):
        settling_time(t, np.zeros(t.size), -1.0, 0.1)
    with pytest.raises(InvalidInput, match="final must be finite"):
        settling_time(t, np.zeros(t.size), 0.5, 0.1, final=math.nan)


def test_tilt_settling_is_the_later_of_rate_and_angle():
    # Tilt decays to a resting offset of 2 degrees (backlash): the angle band is centred on
    # that offset, and the rate (its derivative) settles earlier than the angle here.
    t = np.arange(0.0, 12.0, 0.001)
    rest = math.radians(2.0)
    tau = 0.6
    tilt = rest + math.radians(20.0) * np.exp(-t / tau)
    rate = -math.radians(20.0) / tau * np.exp(-t / tau)
    by_angle = tau * math.log(math.radians(20.0) / DEFAULT_METRICS.settling_angle_band)
    by_rate = tau * math.log(math.radians(20.0) / tau / DEFAULT_METRICS.settling_rate_band)
    got = tilt_settling_time(t, tilt, rate, 0.0)
    assert got == pytest.approx(max(by_angle, by_rate), abs=2e-3)


# ----------------------------------------------------------------------------- 6.3.2.1 resync


STEP = 0.25  # the synthetic gait's step [s]
WEIGHT = 50.0  # its weight [N]


def on_the_spot(t, swing_share):
    """Alternating 0.25 s steps from the left foot; ``swing_share`` of the weight on the
    foot the schedule swings at each sample. Returns (support codes, foot forces)."""
    support = (np.floor(t / STEP + 1e-9) % 2).astype(int)
    swing = swing_share * WEIGHT
    force = np.where(support[:, None] == 0, np.c_[WEIGHT - swing, swing],
                     np.c_[swing, WEIGHT - swing])  # fmt: skip
    return support, force


def brute_force_resync(t, share, t_push, end):
    """The last sample on the known step grid with phase < 0.6, after the push, whose swing
    share exceeds the bound: the expected answer, computed without the metric's code."""
    per_step = round(STEP / DT)
    last = None
    for k in range(t.size):
        phase = (k % per_step) / per_step
        if (t[k] >= t_push and phase < DEFAULT_METRICS.resync_phase_end
                and share[k] > DEFAULT_METRICS.resync_load):
            last = k
    if last is None:
        return 0.0
    return math.inf if t[last] >= end else t[last + 1] - t_push


@pytest.mark.parametrize(("t_push", "lasting"), [(3.0, 0.3), (3.07, 0.55), (2.9, 1.0),
                                                  (3.13, 0.12)])
def test_resynchronisation_time_against_a_brute_force_count(t_push, lasting):
    # The weight stays on the scheduled swing foot for `lasting` seconds after the push,
    # decaying from 80 % to 30 %: the gait is back in step after the last sample, early in
    # a step, above a quarter of the weight.
    t = np.round(np.arange(0.0, 6.0, DT), 10)
    share = np.where((t >= t_push) & (t < t_push + lasting),
                     0.8 - 0.5 * (t - t_push) / lasting, 0.0)  # fmt: skip
    support, force = on_the_spot(t, share)
    end = STEP * (np.floor(t[-1] / STEP) - 1)  # start of the log's last complete step
    expected = brute_force_resync(t, share, t_push, end)
    assert resynchronisation_time(t, support, force, t_push) == pytest.approx(expected, abs=1e-9)
    assert 0.0 < expected <= lasting + DT


def test_the_load_of_a_landing_foot_late_in_the_step_is_not_out_of_step():
    # Every step the swing foot lands at phase 0.7 and takes the weight before the exchange
    # (the undisturbed gait): no desynchronisation.
    t = np.round(np.arange(0.0, 6.0, DT), 10)
    phase = (t % STEP) / STEP
    share = np.where(phase >= 0.7, 0.9, 0.01)
    support, force = on_the_spot(t, share)
    assert resynchronisation_time(t, support, force, 3.0) == 0.0


def test_resynchronisation_edges():
    t = np.round(np.arange(0.0, 6.0, DT), 10)
    support, force = on_the_spot(t, np.zeros(t.size))
    assert resynchronisation_time(t, support, force, 3.0) == 0.0
    # Out of step until the log ends: never resynchronised within it.
    support, force = on_the_spot(t, np.where(t >= 3.0, 0.6, 0.0))
    assert resynchronisation_time(t, support, force, 3.0) == math.inf
    with pytest.raises(InvalidInput, match="no complete scheduled step"):
        resynchronisation_time(t, support, force, 5.9)
    with pytest.raises(InvalidInput, match="finite"):
        resynchronisation_time(t, support, force, math.nan)
    with pytest.raises(InvalidInput, match=r"\(n, 2\)"):
        resynchronisation_time(t, support, force[:, :1], 3.0)
    bad = force.copy()
    bad[10, 0] = math.nan
    with pytest.raises(InvalidInput, match="finite"):
        resynchronisation_time(t, support, bad, 3.0)
    with pytest.raises(InvalidInput, match="support codes"):
        resynchronisation_time(t, support + 1, force, 3.0)


def test_swing_load_and_the_schedule_steps():
    support = np.array([-1, -1, 0, 0, 1, 1, 1, 0, 0, -1])
    force = np.array([[20, 20], [20, 20], [40, 10], [30, 0], [0, 50], [5, 45], [0, 0],
                      [10, 30], [45, 5], [25, 25]], dtype=float)  # fmt: skip
    np.testing.assert_allclose(swing_load(support, force),
                               [0, 0, 0.2, 0, 0, 0.1, 0, 0.75, 0.1, 0])  # fmt: skip
    # the left run [2, 4) follows standing: incomplete; [4, 7) is a complete right step;
    # [7, 9) ends in standing: incomplete
    assert scheduled_steps(support) == [(4, 7)]
    # out of step only inside the complete step, early in it, above a quarter of the weight:
    # sample 5 (phase 1/3, 10 % on the swing foot) is not; with 40 % it is
    assert not out_of_step(support, force).any()
    force[5] = [20, 30]
    assert list(np.flatnonzero(out_of_step(support, force))) == [5]


# ----------------------------------------------------------------------------- survival


@pytest.mark.parametrize(("k", "n"), [(0, 10), (3, 10), (10, 10), (17, 40), (1, 1)])
def test_survival_rate_matches_scipy_wilson(k, n):
    fell = [False] * k + [True] * (n - k)
    s = survival_rate(fell)
    ci = stats.binomtest(k, n).proportion_ci(confidence_level=0.95, method="wilson")
    assert (s.survived, s.trials) == (k, n)
    assert s.rate == pytest.approx(k / n)
    assert s.low == pytest.approx(ci.low, abs=1e-9)
    assert s.high == pytest.approx(ci.high, abs=1e-9)


def test_survival_rate_edges():
    s = survival_rate([])
    assert s.trials == 0 and math.isnan(s.rate)
    with pytest.raises(InvalidInput, match="booleans"):
        survival_rate([0, 1])


def test_survives_over_seeds():
    assert survives_over_seeds([True, True, True])
    assert not survives_over_seeds([True, False, True])
    assert survives_over_seeds([True, False, True], quorum=0.5)
    assert not survives_over_seeds([True, False, False], quorum=0.5)
    with pytest.raises(InvalidInput, match="at least one"):
        survives_over_seeds([])
    with pytest.raises(InvalidInput, match="quorum"):
        survives_over_seeds([True], quorum=0.0)


# ----------------------------------------------------------------------------- bisection


@settings(max_examples=60, deadline=None)
@given(threshold=st.floats(0.01, 9.99), tol=st.floats(0.001, 0.5))
def test_bisection_brackets_a_step_threshold(threshold, tol):
    calls = []

    def survives(x):
        calls.append(x)
        return x < threshold

    res = bisect_threshold(survives, 0.0, 10.0, tol)
    assert res.censored is None
    assert res.lower < threshold <= res.upper
    assert res.upper - res.lower <= tol
    assert res.value == res.lower
    assert len(calls) <= 2 + math.ceil(math.log2(10.0 / tol))
    assert [v for v, _ in res.evaluations] == calls


def test_bisection_censoring():
    above = bisect_threshold(lambda x: True, 1.0, 3.0, 0.1)
    assert above.censored == "above" and above.lower == 3.0 and above.upper is None
    below = bisect_threshold(lambda x: False, 1.0, 3.0, 0.1)
    assert below.censored == "below" and below.lower is None and below.upper == 1.0
    assert math.isnan(below.value)
    assert len(below.evaluations) == 1


def test_bisection_on_a_non_monotone_predicate_still_finds_a_change_of_outcome():
    # Survives on [0, 1) and on (2, 3): the answer is one of the two changes of outcome.
    def survives(x):
        return x < 1.0 or 2.0 < x < 3.0

    res = bisect_threshold(survives, 0.0, 4.0, 0.01)
    assert survives(res.lower) and not survives(res.upper)
    assert res.upper - res.lower <= 0.01
    assert any(abs(res.upper - edge) <= 0.01 for edge in (1.0, 2.0, 3.0))


def test_bisection_state_machine_protocol():
    b = Bisection(0.0, 1.0, 0.3)
    assert b.propose() == 0.0 and b.propose() == 0.0  # pending until recorded
    with pytest.raises(InvalidInput, match="proposed value"):
        b.record(0.5, True)
    b.record(0.0, True)
    assert b.propose() == 1.0
    b.record(1.0, False)
    assert b.propose() == 0.5
    b.record(0.5, False)
    assert b.propose() == 0.25
    b.record(0.25, True)
    assert b.done
    assert (b.result().lower, b.result().upper) == (0.25, 0.5)
    with pytest.raises(InvalidInput, match="done"):
        b.propose()


@pytest.mark.parametrize(("lo", "hi", "tol", "match"), [
    (1.0, 1.0, 0.1, "lo < hi"), (0.0, math.inf, 0.1, "finite"), (0.0, 1.0, 0.0, "tol"),
])
def test_bisection_bad_input(lo, hi, tol, match):
    with pytest.raises(InvalidInput, match=match):
        bisect_threshold(lambda x: True, lo, hi, tol)


# ----------------------------------------------------------------------------- stable range


@settings(max_examples=100, deadline=None)
@given(st.lists(st.tuples(st.integers(0, 10), st.booleans()), min_size=1, max_size=12))
def test_largest_stable_against_brute_force(pairs):
    values = [v * 0.01 for v, _ in pairs]
    flags = [f for _, f in pairs]
    expected = None
    for v in sorted(set(values)):
        if all(f for u, f in zip(values, flags, strict=True) if u <= v):
            expected = v
    assert largest_stable(values, flags) == expected


def test_largest_stable_bad_input():
    with pytest.raises(InvalidInput, match="equal length"):
        largest_stable([0.0, 0.01], [True])
    with pytest.raises(InvalidInput, match="finite"):
        largest_stable([0.0, math.nan], [True, True])
