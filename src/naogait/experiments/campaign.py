"""Campaigns of seeded trials: many specs at once, and parallel bisections.

A :class:`Campaign` sends :class:`~naogait.experiments.spec.TrialSpec` objects to an executor
(:mod:`naogait.experiments.executors`) and collects the records in order; the trial function
is a pure top-level ``trial(spec) -> dict``, by default :func:`run_trial`, the simulator's
(:mod:`naogait.experiments.trials`). :meth:`Campaign.bisect` runs many
:class:`~naogait.experiments.metrics.Bisection` searches side by side, one disturbance level
at a time per search, each level's seeds until its outcome is decided; it chooses the trials
to run itself so that the workers run the trials the levels need.
"""

from __future__ import annotations

import math
import os
import time
import traceback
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
    """A finished search: its threshold and the trials its levels were decided with.

    Attributes:
        problem: The search.
        threshold: Its result.
        records: The trials delivered to its levels, in order of delivery: a level stops at
            the trial that decides it, so it may hold fewer records than seeds; a trial
            shared with other searches is in each of their outcomes.
    """

    problem: BisectionProblem
    threshold: Threshold
    records: tuple[TrialRecord, ...]


@dataclass(eq=False)
class _Level:
    """The open level of one search in :meth:`Campaign.bisect`.

    Attributes:
        value: The disturbance value.
        specs: Its trials, one per seed, as the problem gives them.
        order: Indices into ``specs`` in the order they are started (:func:`_run_order`).
        started: How many of ``order`` were started (or joined, or taken from the cache).
        pending: Specs started and not delivered yet.
        records: The records delivered so far.
    """

    value: float
    specs: list[TrialSpec]
    order: list[int]
    started: int = 0
    pending: list[TrialSpec] = field(default_factory=list)
    records: list[TrialRecord] = field(default_factory=list)

    @property
    def unstarted(self) -> int:
        """Trials of the level not started yet."""
        return len(self.order) - self.started

    @property
    def next_spec(self) -> TrialSpec | None:
        """The trial the level starts next (None: all are started)."""
        return self.specs[self.order[self.started]] if self.unstarted else None


def _run_order(size: int, failed_at: dict[int, float],
               survived_at: dict[int, float]) -> list[int]:  # fmt: skip
    """The order in which a level of a search runs its seeds: the likeliest to fall first.

    Seeds are the indices of a level's trials (a problem gives them in the same seed order at
    every level). When survival falls with the value, a seed that fell at ``f`` earlier in
    the search has its threshold at or below ``f``, one that survived ``s`` above ``s``.
    Every new level lies below every failed level of the search, so the seed that fell at the
    lowest value is the likeliest to fall again, and one fall decides a failed level when
    every seed must survive (quorum 1, the push map and the speeds). Seeds that never fell
    follow, the one that survived the lowest value first (a seed that survived above the new
    level is the least likely to fall); ties keep the problem's order. The order only
    changes how many trials a level needs, never its outcome; for a quorum below 1 a
    surviving level would rather see its survivors first, which no order can know in
    advance.

    Args:
        size: Number of seeds of the level.
        failed_at: Seed -> lowest value it fell at in this search.
        survived_at: Seed -> highest value it survived in this search.
    """
    return sorted(range(size), key=lambda k: (failed_at.get(k, math.inf),
                                              survived_at.get(k, -math.inf), k))  # fmt: skip


def _levels_after(problem: BisectionProblem, search: Bisection) -> int:
    """At most how many levels a search evaluates after its pending one (progress bar)."""

    def halvings(width: float) -> int:
        return 0 if width <= problem.tol else math.ceil(math.log2(width / problem.tol))

    th = search.result()
    if th.lower is None:  # pending: the low end, then the high end and the midpoints
        return 1 + halvings(problem.hi - problem.lo)
    if th.upper is None:  # pending: the high end
        return halvings(problem.hi - problem.lo)
    return halvings(0.5 * (th.upper - th.lower))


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

        Each search evaluates one level at a time and a level is decided as soon as its
        outcome no longer depends on the trials it has not seen (enough survivors for the
        quorum, or too many falls), so a level may need fewer trials than it has seeds. A
        running trial cannot be stopped, so the campaign does not fill the executor's queue:
        it keeps at most ``executor.workers`` trials in flight and picks each next one
        itself, in this order of preference:

        1. a trial that needs no worker: its spec was run already (the record is reused) or
           is running for another search (it is shared). Searches that meet at the same
           trial, such as every direction of a push map at zero impulse, run it once;
        2. the next trial of an open level that has none in flight, the searches taken in
           turn (round robin) so that all of them advance. While at least as many levels
           are open as there are workers, every trial that runs is one its level needs;
        3. only when every open level has a trial in flight and a worker is still free,
           one more trial of a level in flight, the one with the fewest in flight first:
           few searches on many workers stay as parallel as the seeds allow, at the price
           of trials that run in vain when their level is decided without them.

        Within a level the seeds run in the order of :func:`_run_order`, the seed most
        likely to fall first. The order changes the cost only: a level's outcome is the one
        its seeds give together (:meth:`_level_outcome`), whichever of them are run, so every
        search evaluates the same levels and finds the same threshold on any executor with
        any number of workers. Trials no longer wanted by any level are cancelled where they
        have not started; a trial that raises counts as not survived.

        Returns:
            One outcome per problem, in order; its records are the trials delivered to its
            levels, in order of delivery (a level stops at the trial that decides it).

        Raises:
            InvalidInput: A problem gives no trials for a level.
        """
        count = len(problems)
        searches = [Bisection(p.lo, p.hi, p.tol) for p in problems]
        all_records: list[list[TrialRecord]] = [[] for _ in problems]
        failed_at: list[dict[int, float]] = [{} for _ in problems]
        survived_at: list[dict[int, float]] = [{} for _ in problems]
        levels: dict[int, _Level] = {}
        cache: dict[TrialSpec, TrialRecord] = {}
        running: dict[TrialSpec, Any] = {}
        waiting: dict[TrialSpec, list[tuple[int, _Level, int]]] = {}
        workers = max(1, int(self.executor.workers))
        turn = 0  # the search whose turn it is to start a trial (round robin)

        def open_level(i: int) -> None:
            value = searches[i].propose()
            specs = list(problems[i].specs(value))
            if not specs:
                raise InvalidInput(f"bisection {problems[i].key}: no trials for {value!r}")
            levels[i] = _Level(value, specs, _run_order(len(specs), failed_at[i], survived_at[i]))

        def deliver(i: int, level: _Level, slot: int, record: TrialRecord) -> None:
            if levels.get(i) is not level:
                return  # that level is already decided
            level.pending.remove(record.spec)
            level.records.append(record)
            all_records[i].append(record)
            if problems[i].survived(record):
                survived_at[i][slot] = max(survived_at[i].get(slot, -math.inf), level.value)
            else:
                failed_at[i][slot] = min(failed_at[i].get(slot, math.inf), level.value)
            outcome = self._level_outcome(problems[i], level.records, len(level.specs))
            if outcome is None:
                return
            del levels[i]
            for spec in level.pending:  # trials this level no longer waits for
                subs = waiting.get(spec)
                if subs is None:
                    continue  # finished, its delivery to this level is dropped
                subs[:] = [sub for sub in subs if sub[1] is not level]
                if not subs and self.executor.cancel(running[spec]):
                    del running[spec], waiting[spec]
            searches[i].record(level.value, outcome)
            if not searches[i].done:
                open_level(i)

        def start(i: int) -> None:
            level = levels[i]
            slot = level.order[level.started]
            spec = level.specs[slot]
            level.started += 1
            level.pending.append(spec)
            if spec in cache:
                deliver(i, level, slot, cache[spec])
            elif spec in running:
                waiting[spec].append((i, level, slot))
            else:
                running[spec] = self.executor.submit(self.trial, spec)
                waiting[spec] = [(i, level, slot)]

        def schedule() -> None:
            nonlocal turn
            while True:
                order = [k % count for k in range(turn, turn + count)]
                open_ = [i for i in order if i in levels and levels[i].unstarted]
                free = [i for i in open_ if levels[i].next_spec in cache
                        or levels[i].next_spec in running]  # fmt: skip
                if free:
                    start(free[0])
                    continue
                if not open_ or len(running) >= workers:
                    return
                idle = [i for i in open_ if not levels[i].pending]
                i = idle[0] if idle else min(open_, key=lambda j: len(levels[j].pending))
                turn = i + 1
                start(i)

        def bound(ran: int) -> int:
            """Trials run, running or still possible: the progress bar's total (at most)."""
            left = sum(level.unstarted
                       + len(level.specs) * _levels_after(problems[i], searches[i])
                       for i, level in levels.items())  # fmt: skip
            return ran + len(running) + left

        for i in range(count):
            open_level(i)
        with self._bar(bound(0), desc) as bar:
            schedule()
            while running:
                done = self.executor.wait_first(list(running.values()))
                finished = [spec for spec, future in running.items() if future in done]
                arrived = []
                for spec in finished:
                    record = _collect(spec, running.pop(spec))
                    cache[spec] = record
                    arrived += [(sub, record) for sub in waiting.pop(spec)]
                for (i, level, slot), record in arrived:
                    deliver(i, level, slot, record)
                schedule()
                bar.total = bound(bar.n + len(finished))
                bar.update(len(finished))
        if levels:
            raise RuntimeError(f"bisection stopped with open levels: "
                               f"{sorted(problems[i].key for i in levels)}")  # fmt: skip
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
