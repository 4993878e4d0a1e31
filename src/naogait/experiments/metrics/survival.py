"""Survival counts with a Wilson interval, survival over seeds, and stable grid ranges."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from naogait.errors import InvalidInput

__all__ = ["Survival", "largest_stable", "survival_rate", "survives_over_seeds"]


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
