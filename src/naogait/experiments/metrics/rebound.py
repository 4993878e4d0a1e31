"""Tilt and release of the standing robot (thesis 6.3.1): rebound reduction, settling time.

After the release the tilt rate swings one way and rebounds the other way;
:func:`rebound_reduction` compares the two peaks (thesis: 18 % without the angular-momentum
controller, 88 % with it). :func:`settling_time` and :func:`tilt_settling_time` measure how
long the robot takes to come to rest.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from naogait.errors import InvalidInput
from naogait.experiments.metrics.checks import positive, samples, time_axis
from naogait.experiments.metrics.config import DEFAULT_METRICS, MetricsConfig

__all__ = ["Rebound", "rebound_reduction", "settling_time", "tilt_settling_time"]


@dataclass(frozen=True)
class Rebound:
    """The release swing and the first rebound of a tilt-and-release (thesis 6.3.1).

    Attributes:
        release_peak: Largest |tilt rate| of the release swing [rad/s] (NaN: no motion).
        release_peak_time: When it occurs [s].
        rebound_peak: Largest |tilt rate| of the first rebound, the next lobe of opposite
            sign [rad/s]; 0 when the rate never reverses.
        rebound_peak_time: When it occurs [s] (NaN: no rebound).
        reduction_percent: 100 (1 - rebound_peak / release_peak) [%].
    """

    release_peak: float
    release_peak_time: float
    rebound_peak: float
    rebound_peak_time: float
    reduction_percent: float


def _lobe_end(signed: np.ndarray, begin: int, band: float) -> int:
    """First index >= begin where ``signed`` drops below -band (len if never)."""
    idx = np.flatnonzero(signed[begin:] < -band)
    return begin + int(idx[0]) if idx.size else signed.size


def rebound_reduction(time: object, rate: object, t_release: float,
                      config: MetricsConfig = DEFAULT_METRICS) -> Rebound:  # fmt: skip
    """Peak-rate reduction from the release swing to the first rebound (thesis 6.3.1).

    After the release at ``t_release`` the tilt rate w(t) swings one way (the release lobe)
    and then rebounds the other way. With s the sign of the first sample where |w| exceeds
    the hysteresis band b (``config.rebound_band``), the release lobe runs until s w < -b and
    the rebound lobe from there until s w > b again. With the peaks
    ``W1 = max s w`` over the release lobe and ``W2 = max -s w`` over the rebound lobe,

        reduction = 100 (1 - W2 / W1)  [%]

    (thesis: 18 % without the angular-momentum controller, 88 % with it). For a damped
    oscillation ``exp(-sigma t) sin(omega t)`` this is 100 (1 - exp(-sigma pi / omega)).
    A rate that never reverses beyond the band (or a rebound smaller than b) gives W2 = 0
    and 100 %: a trial that fell must be judged apart, not by this number.

    Args:
        time: Time stamps [s], (n,).
        rate: Tilt rate in the plane of the tilt [rad/s], (n,).
        t_release: Release instant [s].
        config: Hysteresis band.

    Returns:
        The two peaks, their times and the reduction. All NaN if |w| never exceeds b after
        the release.

    Raises:
        InvalidInput: Malformed arrays or a release time outside the log.
    """
    t = time_axis(time)
    w = samples(rate, t.size, "rate")
    if w.ndim != 1:
        raise InvalidInput(f"rate must be 1-D, got shape {w.shape}")
    if not (math.isfinite(t_release) and t[0] <= t_release < t[-1]):
        raise InvalidInput(f"t_release must lie inside the log [{t[0]:g}, {t[-1]:g}) s, got "
                           f"{t_release!r}")  # fmt: skip
    band = positive(config.rebound_band, "config.rebound_band", "rad/s")
    after = t >= t_release
    t, w = t[after], w[after]
    moving = np.flatnonzero(np.abs(w) > band)
    if moving.size == 0:
        nan = float("nan")
        return Rebound(nan, nan, nan, nan, nan)
    first = int(moving[0])
    signed = np.sign(w[first]) * w
    end_release = _lobe_end(signed, first, band)
    i1 = first + int(np.argmax(signed[first:end_release]))
    peak1 = float(signed[i1])
    if end_release >= w.size:
        return Rebound(peak1, float(t[i1]), 0.0, float("nan"), 100.0)
    end_rebound = _lobe_end(-signed, end_release, band)
    i2 = end_release + int(np.argmax(-signed[end_release:end_rebound]))
    peak2 = float(-signed[i2])
    return Rebound(peak1, float(t[i1]), peak2, float(t[i2]), 100.0 * (1.0 - peak2 / peak1))


def settling_time(time: object, values: object, t_start: float, band: float,
                  final: float = 0.0) -> float:  # fmt: skip
    """Time from ``t_start`` until ``values`` stays within ``final +- band`` for good [s].

    T_s = t_{j+1} - t_start, where j is the last sample with |x_j - final| > band and
    t_{j+1} the next time stamp (the first of the settled tail). 0 if no sample after
    ``t_start`` leaves the band; ``inf`` if the last sample is still outside it (the log
    ends before the signal settles).

    Args:
        time: Time stamps [s], (n,).
        values: Signal, (n,).
        t_start: Start of the count [s] (for example the release).
        band: Half width of the settled band, in the signal's unit (> 0).
        final: Centre of the band, in the signal's unit.

    Returns:
        Settling time [s].

    Raises:
        InvalidInput: Malformed arrays, a non-positive band or ``t_start`` outside the log.
    """
    t = time_axis(time)
    x = samples(values, t.size, "values")
    if x.ndim != 1:
        raise InvalidInput(f"values must be 1-D, got shape {x.shape}")
    band = positive(band, "band", "signal unit")
    if not (math.isfinite(t_start) and t[0] <= t_start < t[-1]):
        raise InvalidInput(f"t_start must lie inside the log [{t[0]:g}, {t[-1]:g}) s, got "
                           f"{t_start!r}")  # fmt: skip
    if not math.isfinite(final):
        raise InvalidInput(f"final must be finite, got {final!r}")
    after = np.flatnonzero(t >= t_start)
    outside = after[np.abs(x[after] - final) > band]
    if outside.size == 0:
        return 0.0
    last = int(outside[-1])
    if last == t.size - 1:
        return math.inf
    return float(t[last + 1] - t_start)


def tilt_settling_time(time: object, tilt: object, rate: object, t_release: float,
                       config: MetricsConfig = DEFAULT_METRICS) -> float:  # fmt: skip
    """Settling time after a tilt-and-release (thesis 6.3.1: 1.25 s with the controller) [s].

    The later of two settling times (:func:`settling_time`): the tilt rate within
    ``config.settling_rate_band`` of 0 and the tilt within ``config.settling_angle_band`` of
    its final value (the mean over the last ``config.settling_final_window`` seconds, which
    absorbs a resting offset on gear backlash).

    Args:
        time: Time stamps [s], (n,).
        tilt: Tilt angle in the plane of the release [rad], (n,).
        rate: Its rate [rad/s], (n,).
        t_release: Release instant [s].
        config: Bands and final window.

    Returns:
        Settling time [s]; ``inf`` if the log ends first.

    Raises:
        InvalidInput: Malformed arrays or a release time outside the log.
    """
    t = time_axis(time)
    theta = samples(tilt, t.size, "tilt")
    tail = t >= t[-1] - config.settling_final_window
    final = float(np.mean(theta[tail]))
    by_rate = settling_time(t, rate, t_release, config.settling_rate_band)
    by_angle = settling_time(t, theta, t_release, config.settling_angle_band, final)
    return max(by_rate, by_angle)
