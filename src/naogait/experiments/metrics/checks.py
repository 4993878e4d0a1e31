"""Input checks shared by the metrics: time axes, signals, positive numbers.

Each check raises :class:`~naogait.errors.InvalidInput` naming the argument, what it must be
and what it got.
"""

from __future__ import annotations

import math

import numpy as np

from naogait.errors import InvalidInput

__all__ = ["positive", "samples", "time_axis"]


def time_axis(time: object, name: str = "time") -> np.ndarray:
    """``time`` as a 1-D, finite, strictly increasing array of at least 2 stamps [s]."""
    t = np.asarray(time, dtype=float)
    if t.ndim != 1 or t.size < 2:
        raise InvalidInput(f"{name} must be a 1-D array of at least 2 samples [s], got shape "
                           f"{t.shape}")  # fmt: skip
    if not np.all(np.isfinite(t)):
        raise InvalidInput(f"{name} must be finite [s], got non-finite samples")
    if np.any(np.diff(t) <= 0.0):
        raise InvalidInput(f"{name} must be strictly increasing [s]")
    return t


def samples(values: object, n: int, name: str, *, allow_nan: bool = False) -> np.ndarray:
    """``values`` as an (n,) or (n, k) array of finite samples (NaN allowed if ``allow_nan``)."""
    v = np.asarray(values, dtype=float)
    if v.ndim not in (1, 2) or v.shape[0] != n:
        raise InvalidInput(f"{name} must have {n} samples along its first axis (one per time "
                           f"stamp), got shape {v.shape}")  # fmt: skip
    bad = np.isinf(v) if allow_nan else ~np.isfinite(v)
    if np.any(bad):
        what = "infinite" if allow_nan else "non-finite"
        raise InvalidInput(f"{name} must be finite, got {what} samples")
    return v


def positive(value: float, name: str, unit: str) -> float:
    """``value`` as a float, checked finite and positive (``unit`` names it in the error)."""
    if not (math.isfinite(value) and value > 0.0):
        raise InvalidInput(f"{name} must be a finite positive number [{unit}], got {value!r}")
    return float(value)

