"""Campaigns of seeded trials: many specs at once, and parallel bisections.

A :class:`Campaign` sends :class:`~naogait.experiments.spec.TrialSpec` objects to an executor
(:mod:`naogait.experiments.executors`) and collects the records in order; the trial function
is a pure top-level ``trial(spec) -> dict``, by default :func:`run_trial`, the simulator's
(:mod:`naogait.experiments.trials`). :meth:`Campaign.bisect` runs many
:class:`~naogait.experiments.metrics.Bisection` searches side by side, one disturbance level
(all its seeds) at a time per search.
"""

from __future__ import annotations

import math
import os
import time
import traceback
from collections import deque
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any

from naogait.errors import InvalidInput
from naogait.experiments.executors import TrialExecutor
from naogait.experiments.metrics import Bisection, Threshold, survives_over_seeds
from naogait.experiments.spec import TrialRecord, TrialSpec
from naogait.experiments.trials import run

__all__ = [
    "BisectionOutcome",
    "BisectionProblem",
    "Campaign",
    "probe_trial",
    "run_trial",
]


def run_trial(spec: TrialSpec) -> dict[str, Any]:
    """Run one trial of the simulator (top-level and picklable; imports inside the worker).

    Args:
        spec: The trial.

    Returns:
        The trial function's result: plain numbers, booleans, strings and small numpy arrays,
        and ``cpu_time``, the trial's CPU time in its worker [s].
    """
    started = time.process_time()
    result = run(spec)
    result["cpu_time"] = time.process_time() - started
    return result


def probe_trial(spec: TrialSpec) -> dict[str, Any]:
    """A trial without physics, to check that an executor or a cluster runs campaigns.

    A synthetic robot survives a disturbance ``value`` below ``threshold`` (both parameters
    of the spec): ``fell = value >= threshold``. The result also names the worker process.
    """
    value = float(spec.param("value"))
    threshold = float(spec.param("threshold"))
    return {"fell": value >= threshold, "value": value, "seed": spec.seed,
            "pid": os.getpid()}  # fmt: skip


@dataclass(frozen=True)
class BisectionProblem:
    """One search for the largest survived value of a disturbance.

    Attributes:
        key: Name of the search (a row of the report's table).
        lo: Low end of the bracket (expected survived).
        hi: High end (expected to fail).
        tol: Final bracket width.
        specs: Trials of one level: value -> one spec per seed.
        quorum: Fraction of seeds that must survive a level (see
            :func:`~naogait.experiments.metrics.survives_over_seeds`).
        survived: Whether one trial counts as survived; default: ran and did not fall.
    """

    key: str
    lo: float
    hi: float
    tol: float
    specs: Callable[[float], Sequence[TrialSpec]]
    quorum: float = 1.0
    survived: Callable[[TrialRecord], bool] = field(
        default=lambda record: record.ok and not record.result.get("fell", True))


@dataclass(frozen=True)
class BisectionOutcome:
    """A finished search: its threshold and every trial it ran."""

    problem: BisectionProblem
    threshold: Threshold
    records: tuple[TrialRecord, ...]


def _collect(spec: TrialSpec, future: Any) -> TrialRecord:
    try:
        return TrialRecord(spec, dict(future.result()))
    except Exception as exc:  # a broken trial is reported, not fatal
        detail = "".join(traceback.format_exception(exc))
        return TrialRecord(spec, {}, f"{type(exc).__name__}: {exc}\n{detail}")


class Campaign:
    """Runs trial specs on an executor, with a progress bar.

    Args:
        executor: Where the trials run.
        trial: The trial function (top-level, picklable); default :func:`run_trial`.
        progress: Show tqdm progress bars (on stderr).
    """

    def __init__(self, executor: TrialExecutor,
                 trial: Callable[[TrialSpec], dict] = run_trial,
                 progress: bool = True) -> None:  # fmt: skip
        self.executor = executor
        self.trial = trial
        self.progress = progress

    def _bar(self, total: int, desc: str):
        from tqdm import tqdm

        return tqdm(total=total, desc=desc, unit="trial", disable=not self.progress,
                    dynamic_ncols=True, leave=True)  # fmt: skip

    def map(self, specs: Iterable[TrialSpec], desc: str = "trials") -> list[TrialRecord]:
        """Run every spec; return the records in the order of ``specs``."""
        specs = list(specs)
        futures = {self.executor.submit(self.trial, s): i for i, s in enumerate(specs)}
        records: list[TrialRecord | None] = [None] * len(specs)
        with self._bar(len(specs), desc) as bar:
            pending = list(futures)
            while pending:
                done = self.executor.wait_first(pending)
                for f in done:
                    i = futures[f]
                    records[i] = _collect(specs[i], f)
                    bar.update(1)
                pending = [f for f in pending if f not in done]
        return [r for r in records if r is not None]

    def bisect(self, problems: Sequence[BisectionProblem],
               desc: str = "bisection") -> list[BisectionOutcome]:  # fmt: skip
        """Run every bisection side by side; return their outcomes in order.

        Each search evaluates one level (all of its seeds in parallel) at a time; as soon as
        a level's outcome is decided (enough survivors, or too many falls for the quorum),
        its remaining trials are cancelled (where not started yet) and the next level is
        started. Equal specs are run once and shared: searches that meet at the same trial
        (for example every direction of a push map at zero impulse) reuse its record.
        """
        searches = [Bisection(p.lo, p.hi, p.tol) for p in problems]
        all_records: list[list[TrialRecord]] = [[] for _ in problems]
        level: dict[int, list[TrialRecord]] = {}
        size: dict[int, int] = {}
        current: dict[int, float] = {}
        cache: dict[TrialSpec, TrialRecord] = {}
        running: dict[TrialSpec, Any] = {}
        waiting: dict[TrialSpec, list[tuple[int, float]]] = {}
        deliveries: deque[tuple[int, float, TrialRecord]] = deque()
        estimate = sum(
            (2 + math.ceil(math.log2(max((p.hi - p.lo) / p.tol, 1.0))))
            * max(1, len(p.specs(p.lo)))
            for p in problems
        )

        def launch(i: int) -> None:
            value = searches[i].propose()
            specs = list(problems[i].specs(value))
            if not specs:
                raise InvalidInput(f"bisection {problems[i].key}: no trials for {value!r}")
            level[i], size[i], current[i] = [], len(specs), value
            for spec in specs:
                if spec in cache:
                    deliveries.append((i, value, cache[spec]))
                elif spec in running:
                    waiting[spec].append((i, value))
                else:
                    running[spec] = self.executor.submit(self.trial, spec)
                    waiting[spec] = [(i, value)]

        def settle(i: int, value: float, outcome: bool) -> None:
            for spec, subs in list(waiting.items()):
                subs[:] = [sub for sub in subs if sub != (i, value)]
                if not subs and self.executor.cancel(running[spec]):
                    del running[spec], waiting[spec]
            searches[i].record(value, outcome)
            if not searches[i].done:
                launch(i)

        for i, search in enumerate(searches):
            if not search.done:
                launch(i)
        with self._bar(estimate, desc) as bar:
            while deliveries or running:
                while deliveries:
                    i, value, record = deliveries.popleft()
                    if current.get(i) != value or searches[i].done:
                        continue  # that level is already decided
                    all_records[i].append(record)
                    level[i].append(record)
                    outcome = self._level_outcome(problems[i], level[i], size[i])
                    if outcome is not None:
                        current.pop(i)
                        settle(i, value, outcome)
                if not running:
                    break
                done = self.executor.wait_first(list(running.values()))
                for spec in [s for s, f in running.items() if f in done]:
                    record = _collect(spec, running.pop(spec))
                    cache[spec] = record
                    bar.update(1)
                    for i, value in waiting.pop(spec, []):
                        deliveries.append((i, value, record))
            bar.total = bar.n
            bar.refresh()
        return [BisectionOutcome(p, s.result(), tuple(r))
                for p, s, r in zip(problems, searches, all_records, strict=True)]  # fmt: skip

    @staticmethod
    def _level_outcome(problem: BisectionProblem, records: list[TrialRecord],
                       size: int) -> bool | None:  # fmt: skip
        """Survived (True), failed (False) or still open (None) for one level."""
        survived = sum(1 for r in records if problem.survived(r))
        failed = len(records) - survived
        needed = math.ceil(problem.quorum * size - 1e-12)
        if survived >= needed:
            return True
        if failed > size - needed:
            return False
        if len(records) == size:
            return survives_over_seeds([problem.survived(r) for r in records], problem.quorum)
        return None
