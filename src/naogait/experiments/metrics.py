"""Metrics of the experiments of the thesis' chapter 6, as pure functions on numpy arrays.

Every function takes plain arrays (time stamps [s] and signals in SI units) and returns
numbers or small frozen dataclasses, so the metrics can be checked on synthetic logs with
known answers and applied to any log (simulation or real robot).

- Gait stability (thesis 6.2): standard deviation of the raw gyro over a window that starts
  after discarding the first seconds of the walk, :func:`gyro_std`.
- Tilt and release (thesis 6.3.1): reduction of the peak tilt rate from the release swing
  to the first rebound, :func:`rebound_reduction`; settling time, :func:`settling_time` and
  :func:`tilt_settling_time`.
- Lateral push while walking on the spot (thesis 6.3.2.1): time until the phase of the real
  lateral CoM oscillation is back on the planned one, :func:`resynchronisation_time`.
- Survival counts with a Wilson interval, :func:`survival_rate`; the largest survived value
  of a disturbance by bisection, :class:`Bisection` and :func:`bisect_threshold`; the largest
  stable value of a grid (step size, speed), :func:`largest_stable`.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from naogait.errors import InvalidInput

__all__ = [
    "DEFAULT_METRICS",
    "Bisection",
    "MetricsConfig",
    "Rebound",
    "Survival",
    "Threshold",
    "bisect_threshold",
    "dominant_frequency",
    "gyro_std",
    "largest_stable",
    "oscillation_phase_error",
    "rebound_reduction",
    "resynchronisation_time",
    "settling_time",
    "survival_rate",
    "survives_over_seeds",
    "tilt_settling_time",
    "window_std",
]


@dataclass(frozen=True)
class MetricsConfig:
    """Tunables of the chapter-6 metrics, each with its unit and reason.

    Attributes:
        stability_discard: Start of the walk discarded before the gyro statistics [s]
            (thesis 6.2: the first 5 s of each 35 s record).
        stability_window: Length of the gyro statistics window [s] (thesis 6.2: 30 s).
        rebound_band: Hysteresis band on the tilt rate that separates the release swing from
            the rebound [rad/s]; 0.05 rad/s (about 3 deg/s) lies above the gyro noise of a
            NAO (about 0.01 rad/s) and far below the release peak of any tilt worth testing.
        settling_rate_band: Tilt-rate band that counts as settled [rad/s]; 0.1 rad/s
            (about 6 deg/s) is the rate at which a NAO rocks on gear backlash while standing.
        settling_angle_band: Tilt band around the final tilt that counts as settled [rad];
            1 degree, a quarter of the 4 degree roll backlash of the leg (thesis 3.4.2).
        settling_final_window: End of the log whose mean tilt is the final tilt [s]; one
            second averages out backlash rattle.
        resync_tolerance: Phase error between real and planned lateral CoM oscillation that
            counts as synchronised [rad]; pi/4 is an eighth of a gait cycle (62 ms at the
            thesis' 250 ms steps), half of the 150 ms desynchronisation of thesis Fig. 6.4.
        resync_relative_bandwidth: Half width of the band-pass around the oscillation
            frequency, relative to it [-]; 0.5 keeps the step frequency and rejects the
            double-support harmonic at twice it.
        resync_baseline_window: Window before the disturbance whose mean phase error is the
            undisturbed offset between real and planned CoM [s]; two gait cycles at 2 Hz.
        resync_margin_periods: Oscillation periods excluded before the disturbance (from the
            baseline) and at the end of the log (filter and Hilbert edge effects) [-].
    """

    stability_discard: float = 5.0
    stability_window: float = 30.0
    rebound_band: float = 0.05
    settling_rate_band: float = 0.1
    settling_angle_band: float = math.radians(1.0)
    settling_final_window: float = 1.0
    resync_tolerance: float = math.pi / 4.0
    resync_relative_bandwidth: float = 0.5
    resync_baseline_window: float = 1.0
    resync_margin_periods: float = 1.0


DEFAULT_METRICS = MetricsConfig()


# --------------------------------------------------------------------------------------------
# input checks


def _time_axis(time: object, name: str = "time") -> np.ndarray:
    t = np.asarray(time, dtype=float)
    if t.ndim != 1 or t.size < 2:
        raise InvalidInput(f"{name} must be a 1-D array of at least 2 samples [s], got shape "
                           f"{t.shape}")  # fmt: skip
    if not np.all(np.isfinite(t)):
        raise InvalidInput(f"{name} must be finite [s], got non-finite samples")
    if np.any(np.diff(t) <= 0.0):
        raise InvalidInput(f"{name} must be strictly increasing [s]")
    return t


def _series(values: object, n: int, name: str, *, allow_nan: bool = False) -> np.ndarray:
    v = np.asarray(values, dtype=float)
    if v.ndim not in (1, 2) or v.shape[0] != n:
        raise InvalidInput(f"{name} must have {n} samples along its first axis (one per time "
                           f"stamp), got shape {v.shape}")  # fmt: skip
    bad = np.isinf(v) if allow_nan else ~np.isfinite(v)
    if np.any(bad):
        what = "infinite" if allow_nan else "non-finite"
        raise InvalidInput(f"{name} must be finite, got {what} samples")
    return v


def _positive(value: float, name: str, unit: str) -> float:
    if not (math.isfinite(value) and value > 0.0):
        raise InvalidInput(f"{name} must be a finite positive number [{unit}], got {value!r}")
    return float(value)


def _uniform_period(t: np.ndarray) -> float:
    dt = np.diff(t)
    period = float(np.median(dt))
    if np.max(np.abs(dt - period)) > 1e-6 * max(period, 1e-12) + 1e-9:
        raise InvalidInput("time must be uniformly sampled for the phase analysis")
    return period


# --------------------------------------------------------------------------------------------
# 6.2 gait stability


def window_std(time: object, values: object, start: float, stop: float) -> np.ndarray:
    """Standard deviation of each column of ``values`` over ``start <= t < stop``.

    sigma = sqrt(mean((x - mean(x))^2)) over the samples in the window (population form);
    NaN samples (missing readings) are left out.

    Args:
        time: Time stamps [s], (n,), strictly increasing.
        values: Signal, (n,) or (n, k).
        start: Window start [s].
        stop: Window end [s] (exclusive).

    Returns:
        Standard deviation per column, shape () for 1-D input or (k,).

    Raises:
        InvalidInput: Malformed arrays, or fewer than 2 finite samples in the window.
    """
    t = _time_axis(time)
    v = _series(values, t.size, "values", allow_nan=True)
    if not (math.isfinite(start) and math.isfinite(stop) and stop > start):
        raise InvalidInput(f"window must satisfy start < stop [s], got ({start!r}, {stop!r})")
    inside = (t >= start) & (t < stop)
    chunk = v[inside]
    finite = np.sum(np.isfinite(chunk), axis=0)
    if np.any(finite < 2):
        raise InvalidInput(f"window [{start:g}, {stop:g}) s holds fewer than 2 finite samples")
    return np.nanstd(chunk, axis=0)


def gyro_std(time: object, gyro: object, config: MetricsConfig = DEFAULT_METRICS) -> np.ndarray:
    """Gait-stability measure of thesis 6.2: raw-gyro standard deviation per axis [rad/s].

    The first ``config.stability_discard`` seconds are discarded (start-up transient) and the
    standard deviation is taken over the next ``config.stability_window`` seconds. Using the
    standard deviation and not the mean removes the gyro's zero offset.

    Args:
        time: Time stamps [s], (n,).
        gyro: Raw gyro rates [rad/s], (n,) or (n, 3).
        config: Window lengths.

    Returns:
        Standard deviation per axis [rad/s].

    Raises:
        InvalidInput: Malformed arrays, or a log that ends before the window does.
    """
    t = _time_axis(time)
    start = float(t[0]) + config.stability_discard
    stop = start + config.stability_window
    period = float(np.median(np.diff(t)))
    if t[-1] + period < stop - 1e-9:
        raise InvalidInput(f"gyro log ends at {t[-1]:g} s, before the stability window "
                           f"[{start:g}, {stop:g}) s")  # fmt: skip
    return window_std(t, gyro, start, stop)


# --------------------------------------------------------------------------------------------
# 6.3.1 tilt and release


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
    t = _time_axis(time)
    w = _series(rate, t.size, "rate")
    if w.ndim != 1:
        raise InvalidInput(f"rate must be 1-D, got shape {w.shape}")
    if not (math.isfinite(t_release) and t[0] <= t_release < t[-1]):
        raise InvalidInput(f"t_release must lie inside the log [{t[0]:g}, {t[-1]:g}) s, got "
                           f"{t_release!r}")  # fmt: skip
    band = _positive(config.rebound_band, "config.rebound_band", "rad/s")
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
    t = _time_axis(time)
    x = _series(values, t.size, "values")
    if x.ndim != 1:
        raise InvalidInput(f"values must be 1-D, got shape {x.shape}")
    band = _positive(band, "band", "signal unit")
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
    t = _time_axis(time)
    theta = _series(tilt, t.size, "tilt")
    tail = t >= t[-1] - config.settling_final_window
    final = float(np.mean(theta[tail]))
    by_rate = settling_time(t, rate, t_release, config.settling_rate_band)
    by_angle = settling_time(t, theta, t_release, config.settling_angle_band, final)
    return max(by_rate, by_angle)


# --------------------------------------------------------------------------------------------
# 6.3.2.1 resynchronisation of the real and planned CoM oscillation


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
    t = _time_axis(time)
    x = _series(values, t.size, "values")
    period = _uniform_period(t)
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
    t = _time_axis(time)
    x_real = _series(real, t.size, "real")
    x_plan = _series(planned, t.size, "planned")
    if x_real.ndim != 1 or x_plan.ndim != 1:
        raise InvalidInput("real and planned must be 1-D")
    period = _uniform_period(t)
    frequency = _positive(frequency, "frequency", "Hz")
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
    t = _time_axis(time)
    x_plan = _series(planned, t.size, "planned")
    if frequency is None:
        before = t < t_disturbance
        if np.sum(before) < 8:
            raise InvalidInput("need samples before t_disturbance to find the frequency")
        frequency = dominant_frequency(t[before], x_plan[before])
    frequency = _positive(frequency, "frequency", "Hz")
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


# --------------------------------------------------------------------------------------------
# survival, thresholds, stable ranges


@dataclass(frozen=True)
class Survival:
    """Survival count over trials with a 95 % Wilson score interval.

    Attributes:
        survived: Trials that did not fall.
        trials: Trials run.
        rate: survived / trials [-] (NaN for no trials).
        low: Lower end of the interval [-].
        high: Upper end of the interval [-].
    """

    survived: int
    trials: int
    rate: float
    low: float
    high: float


#: Two-sided 95 % normal quantile, for the Wilson interval.
_Z95 = 1.959963984540054


def survival_rate(fell: Sequence[bool]) -> Survival:
    """Fraction of trials that did not fall, with its 95 % Wilson score interval.

    With k survivors of n trials, p = k / n and z the 97.5 % normal quantile,
    centre = (p + z^2/(2n)) / (1 + z^2/n) and
    half width = z sqrt(p (1 - p) / n + z^2 / (4 n^2)) / (1 + z^2/n).

    Args:
        fell: One flag per trial, True if the robot fell.

    Returns:
        The count, the rate and the interval (NaN rate and [0, 1] for no trials).

    Raises:
        InvalidInput: Entries that are not booleans.
    """
    flags = list(fell)
    for f in flags:
        if not isinstance(f, bool | np.bool_):
            raise InvalidInput(f"fell must hold booleans, got {f!r}")
    n = len(flags)
    k = n - int(sum(bool(f) for f in flags))
    if n == 0:
        return Survival(0, 0, float("nan"), 0.0, 1.0)
    p = k / n
    z2 = _Z95 * _Z95
    denom = 1.0 + z2 / n
    centre = (p + z2 / (2.0 * n)) / denom
    half = _Z95 * math.sqrt(p * (1.0 - p) / n + z2 / (4.0 * n * n)) / denom
    return Survival(k, n, p, max(0.0, centre - half), min(1.0, centre + half))


def survives_over_seeds(survived: Sequence[bool], quorum: float = 1.0) -> bool:
    """Whether a disturbance level counts as survived over its seeds.

    Survived if at least ``quorum`` of the trials survived (1.0: every seed, the default of
    the push-recovery map; 0.5: the median robot).

    Args:
        survived: One flag per seed, True if that trial did not fall.
        quorum: Required fraction of survivors, in (0, 1].

    Returns:
        True if survived.

    Raises:
        InvalidInput: No trials or a quorum outside (0, 1].
    """
    flags = [bool(s) for s in survived]
    if not flags:
        raise InvalidInput("survived must hold at least one trial")
    if not (0.0 < quorum <= 1.0):
        raise InvalidInput(f"quorum must lie in (0, 1], got {quorum!r}")
    return sum(flags) >= quorum * len(flags) - 1e-12


@dataclass(frozen=True)
class Threshold:
    """Outcome of a bisection for the largest survived value of a disturbance.

    Attributes:
        lower: Largest evaluated value that survived (None: none did, censored below).
        upper: Smallest evaluated value that failed (None: none did, censored above).
        censored: ``"below"`` if the bracket's low end already failed (threshold < lo),
            ``"above"`` if its high end survived (threshold >= hi), else None.
        evaluations: Every (value, survived) pair, in evaluation order.
    """

    lower: float | None
    upper: float | None
    censored: str | None
    evaluations: tuple[tuple[float, bool], ...] = field(default=())

    @property
    def value(self) -> float:
        """The largest survived value [unit of the bracket]; NaN when censored below."""
        return float("nan") if self.lower is None else float(self.lower)


class Bisection:
    """Bisection for the largest value of a disturbance that is still survived.

    A stateful search that proposes values and is told the outcomes, so that many searches
    can run side by side in a parallel campaign (see
    :func:`naogait.experiments.campaign.run_bisections`). :func:`bisect_threshold` drives one
    with a callable.

    The bracket ``[lo, hi]`` is checked first: ``lo`` must survive and ``hi`` must fail,
    otherwise the search stops at once, censored (``"below"``: even ``lo`` fails; ``"above"``:
    even ``hi`` survives). Then each midpoint replaces the end with the same outcome until
    ``upper - lower <= tol``.

    Monotonicity: bisection assumes that survival falls monotonically with the value. A
    simulated robot does not obey this strictly: a larger push can happen to land the swing
    foot better than a smaller one. When it does not, the result is still a true change of
    outcome (``lower`` survived, ``upper`` failed, ``upper - lower <= tol``) but not
    necessarily the smallest failing value; requiring every seed to survive at a level
    (:func:`survives_over_seeds` with quorum 1) makes the predicate closer to monotone.

    Args:
        lo: Low end of the bracket (expected to survive).
        hi: High end (expected to fail).
        tol: Final bracket width, in the value's unit (> 0).
    """

    def __init__(self, lo: float, hi: float, tol: float) -> None:
        if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
            raise InvalidInput(f"bracket must be finite with lo < hi, got ({lo!r}, {hi!r})")
        self._tol = _positive(tol, "tol", "value unit")
        self._lo, self._hi = float(lo), float(hi)
        self._lower: float | None = None
        self._upper: float | None = None
        self._censored: str | None = None
        self._evaluations: list[tuple[float, bool]] = []
        self._pending: float | None = None

    @property
    def done(self) -> bool:
        """True once the bracket is narrow enough or the search is censored."""
        if self._censored is not None:
            return True
        if self._lower is None or self._upper is None:
            return False
        return self._upper - self._lower <= self._tol

    def propose(self) -> float:
        """The next value to evaluate (the same value until :meth:`record` is called).

        Raises:
            InvalidInput: The search is done.
        """
        if self.done:
            raise InvalidInput("bisection is done: nothing left to propose")
        if self._pending is None:
            if self._lower is None:
                self._pending = self._lo
            elif self._upper is None:
                self._pending = self._hi
            else:
                self._pending = 0.5 * (self._lower + self._upper)
        return self._pending

    def record(self, value: float, survived: bool) -> None:
        """Record the outcome of the proposed value.

        Raises:
            InvalidInput: ``value`` is not the pending proposal.
        """
        if self._pending is None or value != self._pending:
            raise InvalidInput(f"record expects the proposed value {self._pending!r}, got "
                               f"{value!r}")  # fmt: skip
        self._pending = None
        self._evaluations.append((float(value), bool(survived)))
        if self._lower is None and self._upper is None:  # the low end of the bracket
            if survived:
                self._lower = value
            else:
                self._upper, self._censored = value, "below"
        elif self._upper is None and value == self._hi:  # the high end
            if survived:
                self._lower, self._censored = value, "above"
            else:
                self._upper = value
        elif survived:
            self._lower = value
        else:
            self._upper = value

    def result(self) -> Threshold:
        """The outcome so far (final once :attr:`done`)."""
        return Threshold(self._lower, self._upper, self._censored, tuple(self._evaluations))


def bisect_threshold(survives: Callable[[float], bool], lo: float, hi: float, tol: float,
                     max_evaluations: int = 64) -> Threshold:  # fmt: skip
    """Largest value in ``[lo, hi]`` that ``survives`` accepts, by bisection.

    See :class:`Bisection` for the bracket checks, censoring and the monotonicity caveat.
    At most ``2 + ceil(log2((hi - lo) / tol))`` calls for a well-formed bracket.

    Args:
        survives: Predicate on a value (for example: every seed survives this impulse).
        lo: Low end of the bracket.
        hi: High end of the bracket.
        tol: Final bracket width (> 0).
        max_evaluations: Safety cap on the number of calls.

    Returns:
        The bracket around the threshold.

    Raises:
        InvalidInput: Malformed bracket or tolerance.
    """
    search = Bisection(lo, hi, tol)
    for _ in range(max_evaluations):
        if search.done:
            break
        value = search.propose()
        search.record(value, bool(survives(value)))
    return search.result()


def largest_stable(values: Sequence[float], stable: Sequence[bool]) -> float | None:
    """Largest grid value up to which every value is stable (thesis 6.2's top step size).

    max { v : stable(u) for every grid value u <= v }; None if the smallest is unstable.
    A stable value above an unstable one does not count: the gait must hold at every
    smaller step too.

    Args:
        values: Grid values (step sizes [m], speeds [m/s], ...), any order.
        stable: One flag per value.

    Returns:
        The largest stable value, or None.

    Raises:
        InvalidInput: Lengths differ, the grid is empty or has non-finite values.
    """
    v = np.asarray(values, dtype=float)
    s = [bool(x) for x in stable]
    if v.ndim != 1 or v.size == 0 or v.size != len(s):
        raise InvalidInput(f"values and stable must be non-empty and of equal length, got "
                           f"{v.size} and {len(s)}")  # fmt: skip
    if not np.all(np.isfinite(v)):
        raise InvalidInput("values must be finite")
    flags = np.asarray(s, dtype=bool)
    best: float | None = None
    for value in np.unique(v):  # sorted; every repeat of a value (seeds) must be stable
        if not np.all(flags[v == value]):
            break
        best = float(value)
    return best
