"""Lateral push while walking on the spot (thesis 6.3.2.1): resynchronisation of the CoM.

After a lateral push the phase of the real lateral CoM oscillation leaves that of the one
the MPC plans; :func:`resynchronisation_time` measures how long until it is back, from the
phase error of :func:`oscillation_phase_error` (band-pass and Hilbert transform).
"""

from __future__ import annotations

import math

import numpy as np

from naogait.errors import InvalidInput
from naogait.experiments.metrics.checks import positive, samples, time_axis, uniform_period
from naogait.experiments.metrics.config import DEFAULT_METRICS, MetricsConfig

__all__ = ["dominant_frequency", "oscillation_phase_error", "resynchronisation_time"]


def dominant_frequency(time: object, values: object) -> float:
    """Frequency of the largest non-DC peak of the amplitude spectrum [Hz].

    Args:
        time: Uniform time stamps [s], (n,).
        values: Signal, (n,).

    Returns:
        Frequency [Hz], refined by parabolic interpolation of the log-spectrum peak.

    Raises:
        InvalidInput: Malformed arrays or a constant signal.
    """
    t = time_axis(time)
    x = samples(values, t.size, "values")
    period = uniform_period(t)
    x = (x - np.mean(x)) * np.hanning(x.size)
    spectrum = np.abs(np.fft.rfft(x))
    if spectrum.size < 3 or np.max(spectrum[1:]) <= 0.0:
        raise InvalidInput("values must oscillate to have a dominant frequency")
    k = 1 + int(np.argmax(spectrum[1:]))
    offset = 0.0
    if 1 <= k < spectrum.size - 1 and np.all(spectrum[k - 1:k + 2] > 0.0):
        a, b, c = np.log(spectrum[k - 1:k + 2])
        denom = a - 2.0 * b + c
        offset = 0.5 * (a - c) / denom if denom != 0.0 else 0.0
    return float((k + offset) / (x.size * period))


def _analytic(x: np.ndarray, frequency: float, period: float, relative_bandwidth: float):
    from scipy import signal as sps  # imported here: campaign workers need no scipy

    nyquist = 0.5 / period
    low = frequency * (1.0 - relative_bandwidth)
    high = min(frequency * (1.0 + relative_bandwidth), 0.95 * nyquist)
    if not 0.0 < low < high:
        raise InvalidInput(f"band-pass [{low:g}, {high:g}] Hz is empty: frequency "
                           f"{frequency:g} Hz, sampling period {period:g} s")  # fmt: skip
    sos = sps.butter(2, [low, high], btype="bandpass", fs=1.0 / period, output="sos")
    return sps.hilbert(sps.sosfiltfilt(sos, x - np.mean(x)))


def oscillation_phase_error(time: object, real: object, planned: object, frequency: float,
                            config: MetricsConfig = DEFAULT_METRICS) -> np.ndarray:  # fmt: skip
    """Phase of the real oscillation relative to the planned one [rad], wrapped to (-pi, pi].

    Both signals are band-passed around ``frequency`` (zero-phase Butterworth, order 2, half
    width ``config.resync_relative_bandwidth * frequency``) and turned into analytic signals
    z = x + i H[x] by the Hilbert transform H; the phase error is
    ``angle(z_real * conj(z_planned))``.

    Args:
        time: Uniform time stamps [s], (n,).
        real: Real (measured or estimated) lateral CoM [m], (n,).
        planned: Planned lateral CoM (the MPC's output) [m], (n,).
        frequency: Oscillation frequency [Hz] (the gait-cycle frequency, 1 / (2 T_step)).
        config: Band-pass width.

    Returns:
        Phase error per sample [rad], (n,).

    Raises:
        InvalidInput: Malformed arrays, non-uniform sampling or an empty band.
    """
    t = time_axis(time)
    x_real = samples(real, t.size, "real")
    x_plan = samples(planned, t.size, "planned")
    if x_real.ndim != 1 or x_plan.ndim != 1:
        raise InvalidInput("real and planned must be 1-D")
    period = uniform_period(t)
    frequency = positive(frequency, "frequency", "Hz")
    bw = config.resync_relative_bandwidth
    z_real = _analytic(x_real, frequency, period, bw)
    z_plan = _analytic(x_plan, frequency, period, bw)
    return np.angle(z_real * np.conj(z_plan))


def resynchronisation_time(time: object, real: object, planned: object, t_disturbance: float,
                           frequency: float | None = None,
                           config: MetricsConfig = DEFAULT_METRICS) -> float:  # fmt: skip
    """Time until the real lateral CoM oscillation is back in phase with the plan [s].

    Thesis 6.3.2.1 (Fig. 6.4): after a lateral push the real CoM oscillation loses its
    synchrony with the one the MPC plans; the timing controller restores it sooner. With
    e(t) the phase error of :func:`oscillation_phase_error` and e0 its circular mean over
    the undisturbed window ``[t_d - W - m, t_d - m]`` (W = ``config.resync_baseline_window``,
    m = ``config.resync_margin_periods`` / f), the deviation is d(t) = wrap(e(t) - e0) and

        T_resync = t_{j+1} - t_d,  j the last sample in [t_d, t_end - m] with |d| > tol

    (tol = ``config.resync_tolerance``); 0 if |d| never exceeds tol, ``inf`` if it still does
    at ``t_end - m`` (the log ends before the gait resynchronises). The time resolution is
    that of the band-pass, about a quarter of an oscillation period: a resynchronisation
    faster than that reads as 0 or as that resolution.

    Args:
        time: Uniform time stamps [s], (n,).
        real: Real lateral CoM [m], (n,).
        planned: Planned lateral CoM [m], (n,).
        t_disturbance: Start of the disturbance [s].
        frequency: Oscillation frequency [Hz]; default: :func:`dominant_frequency` of the
            planned signal before the disturbance.
        config: Tolerance, baseline window, margins and band-pass width.

    Returns:
        Resynchronisation time [s].

    Raises:
        InvalidInput: Malformed arrays, or a disturbance without a baseline window before it
            or an evaluation window after it.
    """
    t = time_axis(time)
    x_plan = samples(planned, t.size, "planned")
    if frequency is None:
        before = t < t_disturbance
        if np.sum(before) < 8:
            raise InvalidInput("need samples before t_disturbance to find the frequency")
        frequency = dominant_frequency(t[before], x_plan[before])
    frequency = positive(frequency, "frequency", "Hz")
    margin = config.resync_margin_periods / frequency
    base_start = t_disturbance - margin - config.resync_baseline_window
    base_stop = t_disturbance - margin
    if not (math.isfinite(t_disturbance) and base_start >= t[0]):
        raise InvalidInput(f"t_disturbance must leave a baseline window of "
                           f"{config.resync_baseline_window + margin:g} s after the log start "
                           f"{t[0]:g} s, got {t_disturbance!r}")  # fmt: skip
    end = t[-1] - margin
    if end <= t_disturbance:
        raise InvalidInput(f"the log must extend at least {margin:g} s past t_disturbance "
                           f"{t_disturbance:g} s, it ends at {t[-1]:g} s")  # fmt: skip
    error = oscillation_phase_error(t, real, x_plan, frequency, config)
    base = (t >= base_start) & (t <= base_stop)
    offset = float(np.angle(np.mean(np.exp(1j * error[base]))))
    deviation = np.abs(np.angle(np.exp(1j * (error - offset))))
    window = np.flatnonzero((t >= t_disturbance) & (t <= end))
    outside = window[deviation[window] > config.resync_tolerance]
    if outside.size == 0:
        return 0.0
    last = int(outside[-1])
    if last == int(window[-1]):
        return math.inf
    return float(t[last + 1] - t_disturbance)
