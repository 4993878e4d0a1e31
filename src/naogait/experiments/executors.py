"""Where trials run: local worker processes or a Dask distributed cluster.

Executors share one small interface (:class:`TrialExecutor`: ``submit``, ``wait_first``,
``cancel``, ``close``), so that a :class:`~naogait.experiments.campaign.Campaign` runs the same
code on both:

- :class:`LocalExecutor`: ``concurrent.futures.ProcessPoolExecutor`` with ``jobs`` worker
  processes (spawned, so no state leaks from the parent); ``jobs=1`` runs in-process.
- :class:`DaskExecutor`: a ``dask.distributed.Client`` connected to a scheduler address
  (``tcp://host:8786``) or given as a client (for example on a ``LocalCluster``).
"""

from __future__ import annotations

import concurrent.futures as cf
import multiprocessing
from collections.abc import Callable, Sequence
from concurrent.futures.process import BrokenProcessPool
from typing import Any, Protocol

from naogait.errors import InvalidInput
from naogait.experiments.spec import TrialSpec

__all__ = ["DaskExecutor", "LocalExecutor", "TrialExecutor", "make_executor"]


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
