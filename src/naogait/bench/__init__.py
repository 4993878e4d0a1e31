"""Benchmarks behind ``naogait bench`` and ``benchmarks/``: per-stage cost of each cycle.

Each area module defines functions decorated with :func:`stage`; :func:`run_all` runs them and
returns ``{key: {"median": us, "p99": us}}`` (or a plain number where the stage measures a
ratio, such as ``realtime_factor``), after ``compiled_kernels`` (whether the compiled kernels
of :mod:`naogait.native` run). Timings are wall-clock on the current machine; they are
never asserted in tests.
"""

from __future__ import annotations

import importlib
import time
from collections.abc import Callable

import numpy as np

_STAGES: dict[str, Callable[[bool], object]] = {}

#: Area modules that register stages, in the order their results are printed.
AREAS: tuple[str, ...] = ("model", "walk", "balance", "sim", "lola")


def stage(key: str) -> Callable:
    """Register ``fn(quick: bool) -> result`` under ``key`` in the benchmark table."""

    def wrap(fn: Callable[[bool], object]) -> Callable[[bool], object]:
        _STAGES[key] = fn
        return fn

    return wrap


def time_call_us(fn: Callable[[], object], repeats: int, warmup: int = 50) -> dict[str, float]:
    """Median and 99th percentile wall time of ``fn()`` [us] over ``repeats`` calls."""
    for _ in range(warmup):
        fn()
    samples = np.empty(repeats)
    clock = time.perf_counter
    for i in range(repeats):
        t0 = clock()
        fn()
        samples[i] = clock() - t0
    return {"median": float(np.median(samples) * 1e6),
            "p99": float(np.percentile(samples, 99) * 1e6)}  # fmt: skip


def run_all(quick: bool = False, only: tuple[str, ...] = ()) -> dict[str, object]:
    """Run every registered stage (or those whose key starts with one of ``only``).

    The results start with ``compiled_kernels``: whether this process runs the compiled
    kernels (:mod:`naogait.native`), which the engine's figures depend on.
    """
    from naogait.native import kernels

    for area in AREAS:
        importlib.import_module(f"naogait.bench.{area}")
    results: dict[str, object] = {"compiled_kernels": kernels is not None}
    for key, fn in _STAGES.items():
        if only and not any(key.startswith(o) for o in only):
            continue
        results[key] = fn(quick)
    return results
