"""ZMP reference (thesis 4.5): support ankles over the preview, jumps at the exchanges."""

from __future__ import annotations

import numpy as np

from naogait.walk import FootstepPlanner, WalkCommand, segments_from_steps, zmp_reference
from naogait.walk.zmp_reference import SupportSegment


def _lookup(segments, tick):
    """Brute force: the last segment that started at or before ``tick``."""
    current = None
    for seg in segments:
        if seg.start_tick <= tick:
            current = seg
    return current.x, current.y


def test_sampling_matches_lookup() -> None:
    segments = [SupportSegment(-100, 0.0, 0.0), SupportSegment(5, 0.1, -0.05),
                SupportSegment(30, 0.2, 0.05), SupportSegment(55, 0.3, -0.05)]
    for first in (-3, 0, 4, 5, 29, 54, 70):
        ref = zmp_reference(segments, first, 40)
        expected = np.array([_lookup(segments, first + i) for i in range(40)]).T
        np.testing.assert_array_equal(ref, expected)


def test_steps_give_support_ankles_and_standing_midpoint(limits, footstep_config) -> None:
    planner = FootstepPlanner(limits, footstep_config, 0.01)
    planner.set_command(WalkCommand(0.1, 0.0, 0.0))
    steps = [planner.plan_real() for _ in range(4)]
    planner.set_command(None)
    while (step := planner.plan_real()) is not None:
        steps.append(step)
    assert steps[-1].final
    segments = segments_from_steps(50, steps, before=(0.0, 0.0))
    ref = zmp_reference(segments, 0, 50 + 25 * len(steps) + 30)
    assert np.all(ref[:, :50] == 0.0)  # standing: midpoint of the ankles
    for i, step in enumerate(steps):  # during each step: its support ankle, constant
        block = ref[:, 50 + 25 * i: 50 + 25 * (i + 1)]
        np.testing.assert_array_equal(block, np.array([[step.support.x], [step.support.y]])
                                      * np.ones((1, 25)))
    last = steps[-1]
    mid = (0.5 * (last.support.x + last.target.x), 0.5 * (last.support.y + last.target.y))
    np.testing.assert_allclose(ref[:, -1], mid)
    # the reference jumps (no double support): one value change per exchange
    changes = np.count_nonzero(np.any(np.diff(ref, axis=1) != 0.0, axis=0))
    assert changes == len(steps) + 1


def _sliced_reference(segments, first_tick, horizon, out):
    """The reference filled span by span (the plain formulation of ``zmp_reference``)."""
    n = len(segments)
    for i, seg in enumerate(segments):
        a = seg.start_tick - first_tick
        b = segments[i + 1].start_tick - first_tick if i + 1 < n else horizon
        a, b = max(a, 0), min(b, horizon)
        if a < b:
            out[0, a:b] = seg.x
            out[1, a:b] = seg.y
    return out


def test_zmp_reference_equals_the_span_by_span_fill() -> None:
    rng = np.random.default_rng(11)
    for trial in range(200):
        ticks = np.sort(rng.integers(-50, 150, rng.integers(1, 10))).tolist()
        if trial % 3:
            ticks[0] = -(2**62)  # covers the start (the engine's timelines)
        segments = [SupportSegment(int(t), *rng.uniform(-0.3, 0.3, 2).tolist()) for t in ticks]
        first, horizon = int(rng.integers(-20, 60)), int(rng.integers(1, 120))
        base = rng.uniform(size=(2, horizon))
        expected = _sliced_reference(segments, first, horizon, base.copy())
        np.testing.assert_array_equal(zmp_reference(segments, first, horizon, base.copy()),
                                      expected)
        if segments[0].start_tick <= first:
            got = zmp_reference(segments, first, horizon)
            assert got.dtype == float and got.shape == (2, horizon)
            np.testing.assert_array_equal(got, expected)
    ints = [SupportSegment(-(2**62), 1, 2), SupportSegment(3, 4, 5)]
    assert zmp_reference(ints, 0, 6).dtype == float


def test_the_compiled_sampling_is_the_python_one(monkeypatch) -> None:
    """``naogait._kernels.zmp_samples`` against the numpy path, sample by sample (bytes)."""
    import importlib

    from naogait.native import kernels

    module = importlib.import_module("naogait.walk.zmp_reference")

    if kernels is None:
        return
    rng = np.random.default_rng(12)
    cases = []
    for trial in range(300):
        ticks = np.sort(rng.integers(-50, 150, rng.integers(1, 10))).tolist()
        ticks[0] = -(2**62) if trial % 4 else ticks[0]
        values = rng.uniform(-0.3, 0.3, (len(ticks), 2))
        values[rng.random(values.shape) < 0.05] = -0.0
        segments = [SupportSegment(int(t), *v)
                    for t, v in zip(ticks, values.tolist(), strict=True)]
        cases.append((segments, int(rng.integers(-20, 60)), int(rng.integers(1, 120))))
    compiled = [zmp_reference(*case) for case in cases]
    declined = sum(kernels.zmp_samples(*case) is None for case in cases)
    monkeypatch.setattr(module, "_kernels", None)
    for case, got in zip(cases, compiled, strict=True):
        segments, first, _ = case
        if segments[0].start_tick <= first:  # (else the Python path leaves samples unset)
            assert got.tobytes() == zmp_reference(*case).tobytes()
    assert 0 < declined < len(cases)  # the timelines that start late are declined
    # declined: integer positions, a tuple of segments, a segment starting after the first
    # sample, and an empty horizon
    ints = [SupportSegment(-(2**62), 1, 2), SupportSegment(3, 4, 5)]
    late = [SupportSegment(2, 0.1, 0.2)]
    for args in ((ints, 0, 6), (late, 0, 6), (late, 0, 0)):
        assert kernels.zmp_samples(*args) is None
    assert zmp_reference(tuple(ints), 0, 6).dtype == float
