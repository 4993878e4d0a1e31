"""Gait stability (thesis 6.2): standard deviation of the raw gyro over a window.

The first seconds of the walk are discarded (start-up transient) and the standard deviation
is taken over the next window; using the standard deviation and not the mean removes the
gyro's zero offset.
"""

from __future__ import annotations

import math

import numpy as np

from naogait.errors import InvalidInput
from naogait.experiments.metrics.checks import samples, time_axis
from naogait.experiments.metrics.config import DEFAULT_METRICS, MetricsConfig

__all__ = ["gyro_std", "window_std"]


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
    t = time_axis(time)
    v = samples(values, t.size, "values", allow_nan=True)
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
    t = time_axis(time)
    start = float(t[0]) + config.stability_discard
    stop = start + config.stability_window
    period = float(np.median(np.diff(t)))
    if t[-1] + period < stop - 1e-9:
        raise InvalidInput(f"gyro log ends at {t[-1]:g} s, before the stability window "
                           f"[{start:g}, {stop:g}) s")  # fmt: skip
    return window_std(t, gyro, start, stop)
