"""The largest survived value of a disturbance, by bisection.

:class:`Bisection` is a stateful search that proposes values and is told their outcomes, so
that many searches run side by side in a parallel campaign
(:meth:`naogait.experiments.campaign.Campaign.bisect`); :func:`bisect_threshold` drives one
with a callable.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

from naogait.errors import InvalidInput
from naogait.experiments.metrics.checks import positive

__all__ = ["Bisection", "Threshold", "bisect_threshold"]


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
    :meth:`naogait.experiments.campaign.Campaign.bisect`). :func:`bisect_threshold` drives one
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
        self._tol = positive(tol, "tol", "value unit")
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
