"""Campaigns of seeded trials, on local processes or on a Dask distributed cluster.

A trial is described by a :class:`TrialSpec` (a small frozen dataclass: experiment section,
trial kind, seed, controller configuration and parameters) and run by a pure top-level
function ``trial(spec) -> dict`` (by default :func:`run_trial`, which imports the simulator
inside the worker). A :class:`Campaign` sends specs to an executor and collects the results
in order; :meth:`Campaign.bisect` runs many :class:`~naogait.experiments.metrics.Bisection`
searches side by side, one disturbance level (all its seeds) at a time per search.

Executors share one small interface (``submit``, ``wait_first``, ``close``):

- :class:`LocalExecutor`: ``concurrent.futures.ProcessPoolExecutor`` with ``jobs`` worker
  processes (spawned, so no state leaks from the parent); ``jobs=1`` runs in-process.
- :class:`DaskExecutor`: a ``dask.distributed.Client`` connected to a scheduler address
  (``tcp://host:8786``) or given as a client (for example on a ``LocalCluster``).

The campaign code is the same for both.
"""

from __future__ import annotations

import concurrent.futures as cf
import math
import multiprocessing
import os
import traceback
from collections import deque
from collections.abc import Callable, Iterable, Mapping, Sequence
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field
from typing import Any, Protocol

from naogait.errors import InvalidInput
from naogait.experiments.metrics import Bisection, Threshold, survives_over_seeds

__all__ = [
    "CONTROLLERS",
    "BisectionProblem",
    "Campaign",
    "DaskExecutor",
    "LocalExecutor",
    "TrialExecutor",
    "TrialRecord",
    "TrialSpec",
    "make_executor",
    "probe_trial",
    "run_trial",
]

#: Controller configurations of the thesis' chapter 6: the open-loop pattern generator; with
#: the angular-momentum controller (5.3); with angular-momentum and step-timing control (5.4).
CONTROLLERS: tuple[str, ...] = ("open_loop", "am", "am_timing")

ParamValue = float | int | str | bool | tuple


@dataclass(frozen=True)
class TrialSpec:
    """One seeded trial of an experiment.

    Attributes:
        experiment: Report section the trial belongs to (``"6.2"``, ``"6.3.1"``, ``"map"``).
        kind: Trial function to run (a key of ``naogait.experiments.trials.TRIALS``).
        seed: Seed of the simulation (reality-gap draws, noise) [-].
        controller: One of :data:`CONTROLLERS`.
        params: Sorted ``(name, value)`` pairs, values in SI units (see :meth:`make`).
    """

    experiment: str
    kind: str
    seed: int
    controller: str
    params: tuple[tuple[str, ParamValue], ...] = ()

    def __post_init__(self) -> None:
        if self.controller not in CONTROLLERS:
            raise InvalidInput(f"controller must be one of {CONTROLLERS}, got "
                               f"{self.controller!r}")  # fmt: skip
        if not isinstance(self.seed, int) or isinstance(self.seed, bool) or self.seed < 0:
            raise InvalidInput(f"seed must be a non-negative int, got {self.seed!r}")
        names = [name for name, _ in self.params]
        if len(set(names)) != len(names):
            raise InvalidInput(f"params must have unique names, got {names}")
        object.__setattr__(self, "params", tuple(sorted(self.params)))

    @classmethod
    def make(cls, experiment: str, kind: str, seed: int, controller: str,
             **params: ParamValue) -> TrialSpec:  # fmt: skip
        """Build a spec with keyword parameters (``impulse=2.0, direction=90.0``)."""
        return cls(experiment, kind, seed, controller, tuple(params.items()))

    def param(self, name: str, default: Any = ...) -> Any:
        """Value of a parameter.

        Raises:
            InvalidInput: The parameter is missing and no default is given.
        """
        for key, value in self.params:
            if key == name:
                return value
        if default is ...:
            raise InvalidInput(f"trial {self.label}: missing parameter {name!r}")
        return default

    @property
    def label(self) -> str:
        """Short readable label: ``6.2/walk/am/seed0(step=0.02,...)``."""
        args = ",".join(f"{k}={v:g}" if isinstance(v, float) else f"{k}={v}"
                        for k, v in self.params)  # fmt: skip
        return f"{self.experiment}/{self.kind}/{self.controller}/seed{self.seed}({args})"

    def as_dict(self) -> dict[str, Any]:
        """Plain JSON-able form."""
        return {"experiment": self.experiment, "kind": self.kind, "seed": self.seed,
                "controller": self.controller, "params": dict(self.params)}  # fmt: skip


def run_trial(spec: TrialSpec) -> dict[str, Any]:
    """Run one trial of the simulator (top-level and picklable; imports inside the worker).

    Args:
        spec: The trial.

    Returns:
        The trial function's result: plain numbers, booleans, strings and small numpy arrays,
        and ``cpu_time``, the trial's CPU time in its worker [s].
    """
    import time

    from naogait.experiments.trials import run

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


# --------------------------------------------------------------------------------------------
# executors


class TrialExecutor(Protocol):
    """What a :class:`Campaign` needs from an executor."""

    workers: int

    def submit(self, fn: Callable[[TrialSpec], dict], spec: TrialSpec) -> Any:
        """Start ``fn(spec)``; return a future with ``result()`` and ``cancel()``."""

    def wait_first(self, futures: Sequence[Any]) -> set[Any]:
        """Block until at least one future is done; return the done ones."""

    def cancel(self, future: Any) -> bool:
        """Cancel a trial; True if it will not deliver (the caller forgets the future)."""

    def close(self) -> None:
        """Release the workers (or the cluster connection)."""


class LocalExecutor:
    """Trials on local worker processes (``jobs`` of them); ``jobs=1`` runs in-process.

    Workers are spawned (not forked), so a parent holding threads, GL contexts or a Dask
    client cannot leave them in a broken state.

    Args:
        jobs: Number of worker processes (>= 1).
    """

    def __init__(self, jobs: int = 1) -> None:
        if not isinstance(jobs, int) or jobs < 1:
            raise InvalidInput(f"jobs must be an int >= 1, got {jobs!r}")
        self.workers = jobs
        self._pool: cf.ProcessPoolExecutor | None = self._new_pool() if jobs > 1 else None

    def _new_pool(self) -> cf.ProcessPoolExecutor:
        return cf.ProcessPoolExecutor(max_workers=self.workers,
                                      mp_context=multiprocessing.get_context("spawn"))

    def submit(self, fn: Callable[[TrialSpec], dict], spec: TrialSpec) -> cf.Future:
        """Start ``fn(spec)`` (in-process and at once when ``jobs == 1``).

        A worker that dies (a crash in native code) breaks the pool: the trials it held
        fail with ``BrokenProcessPool`` (recorded as errors) and a fresh pool takes the rest.
        """
        if self._pool is not None:
            try:
                return self._pool.submit(fn, spec)
            except BrokenProcessPool:
                self._pool.shutdown(wait=False, cancel_futures=True)
                self._pool = self._new_pool()
                return self._pool.submit(fn, spec)
        future: cf.Future = cf.Future()
        try:
            future.set_result(fn(spec))
        except Exception as exc:  # delivered through the future, like a pool
            future.set_exception(exc)
        return future

    def wait_first(self, futures: Sequence[cf.Future]) -> set[cf.Future]:
        """Block until at least one future is done."""
        done, _ = cf.wait(futures, return_when=cf.FIRST_COMPLETED)
        return set(done)

    def cancel(self, future: cf.Future) -> bool:
        """Cancel a trial that has not started yet (a running one cannot be stopped)."""
        return future.cancel()

    def close(self) -> None:
        """Shut the pool down (cancelling trials not yet started)."""
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None


class DaskExecutor:
    """Trials on a Dask distributed cluster.

    Every worker must have naogait installed (same version). Futures are submitted with
    ``pure=False``: two trials with equal specs are both run.

    Args:
        cluster: Scheduler address (``"tcp://host:8786"``) or a ``dask.distributed.Client``.
    """

    def __init__(self, cluster: str | Any) -> None:
        from dask import distributed

        self._distributed = distributed
        if isinstance(cluster, str):
            if not cluster:
                raise InvalidInput("cluster address must not be empty")
            self._client = distributed.Client(cluster)
            self._owns_client = True
        else:
            self._client = cluster
            self._owns_client = False
        threads = self._client.nthreads()
        self.workers = max(1, sum(threads.values()))

    def submit(self, fn: Callable[[TrialSpec], dict], spec: TrialSpec) -> Any:
        """Start ``fn(spec)`` on the cluster."""
        return self._client.submit(fn, spec, pure=False)

    def wait_first(self, futures: Sequence[Any]) -> set[Any]:
        """Block until at least one future is done."""
        done, _ = self._distributed.wait(list(futures), return_when="FIRST_COMPLETED")
        return set(done)

    def cancel(self, future: Any) -> bool:
        """Ask the scheduler to drop a trial; it never delivers afterwards."""
        future.cancel()
        return True

    def close(self) -> None:
        """Close the client if this executor opened it."""
        if self._owns_client:
            self._client.close()


def make_executor(jobs: int = 1, cluster: str | None = None) -> TrialExecutor:
    """A :class:`DaskExecutor` if ``cluster`` is given, else a :class:`LocalExecutor`."""
    if cluster:
        return DaskExecutor(cluster)
    return LocalExecutor(jobs)


# --------------------------------------------------------------------------------------------
# the campaign


@dataclass(frozen=True)
class TrialRecord:
    """A spec with its outcome.

    Attributes:
        spec: The trial.
        result: The trial function's result (empty if it raised).
        error: ``"Type: message"`` and the traceback if the trial raised, else None.
    """

    spec: TrialSpec
    result: Mapping[str, Any] = field(default_factory=dict)
    error: str | None = None

    @property
    def ok(self) -> bool:
        """True if the trial ran to the end (whether or not the robot fell)."""
        return self.error is None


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
