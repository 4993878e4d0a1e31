"""ZMP reference trajectory over the preview interval (thesis 4.5, Fig. 4.5).

During a step the reference is the ground projection of the support foot's ankle (the origin
of the support-sole frame), not the sole's centre: the NAO's ankle is nearer the heel, and a ZMP
away from the ankle would load its motors continuously (thesis 4.5). No double-support phase
is assumed, so the reference jumps from one ankle to the other at each support exchange
(errata for chapter 4). While the robot stands, the reference is the midpoint of the two
ankles.

The timeline is a list of :class:`SupportSegment`, each valid from its ``start_tick`` until the
next one starts; the last holds for ever.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

from naogait.native import kernels as _kernels
from naogait.walk.footsteps import Footstep


class SupportSegment(NamedTuple):
    """The ZMP reference ``(x, y)`` [m] (world frame) from ``start_tick`` [cycles] on."""

    start_tick: int
    x: float
    y: float


_new_segment = tuple.__new__


def segments_from_steps(first_start: int, steps: Sequence[Footstep],
                        before: tuple[float, float] | None = None,
                        durations: Sequence[int] | None = None) -> list[SupportSegment]:
    """Timeline of a sequence of consecutive steps.

    Args:
        first_start: Tick at which ``steps[0]`` starts [cycles].
        steps: Consecutive steps (each starts when the previous one ends).
        before: Reference before ``first_start`` (standing midpoint), if any.
        durations: Actual duration of each step [cycles] (a delayed exchange lengthens
            one); default each step's ``duration_ticks``.

    Returns:
        Segments: each step's support ankle; after the last step, the midpoint of the feet if
        it ended the walk, otherwise the ankle of the foot it landed (the next support).
    """
    seg = _new_segment  # SupportSegment(start_tick, x, y) without the generated __new__
    out: list[SupportSegment] = []
    if before is not None:
        out.append(seg(SupportSegment, (-(2**62), before[0], before[1])))
    tick = first_start
    if durations is None:
        durations = [step.duration_ticks for step in steps]
    elif len(durations) != len(steps):
        durations = [durations[i] for i in range(len(steps))]  # (IndexError if too short)
    for step, duration in zip(steps, durations, strict=True):
        support = step.support
        out.append(seg(SupportSegment, (tick, support.x, support.y)))
        tick += duration
    if steps:
        last = steps[-1]
        if last.final:
            point = (0.5 * (last.support.x + last.target.x),
                     0.5 * (last.support.y + last.target.y))
        else:
            point = (last.target.x, last.target.y)
        out.append(seg(SupportSegment, (tick, point[0], point[1])))
    return out


def zmp_reference(segments: Sequence[SupportSegment], first_tick: int, horizon: int,
                  out: np.ndarray | None = None) -> np.ndarray:
    """Sample the reference at ticks ``first_tick .. first_tick + horizon - 1``.

    Args:
        segments: Timeline sorted by ``start_tick``; the first must start at or before
            ``first_tick``.
        first_tick: First sampled tick [cycles].
        horizon: Number of samples N.
        out: Optional (2, N) array to fill in place.

    Returns:
        (2, N) array: row 0 the x, row 1 the y reference [m] (world frame). Without ``out``,
        with the compiled kernels, a timeline of float positions that covers the horizon is
        ``naogait._kernels.zmp_samples``: the same samples, read-only.
    """
    if out is None and _kernels is not None and type(segments) is list:
        packed = _kernels.zmp_samples(segments, first_tick, horizon)
        if packed is not None:
            return np.frombuffer(packed).reshape(2, horizon)
    xs: list[float] = []
    ys: list[float] = []
    counts: list[int] = []
    spans: list[tuple[int, int]] = []
    n = len(segments)
    for i, seg in enumerate(segments):
        a = seg.start_tick - first_tick
        b = segments[i + 1].start_tick - first_tick if i + 1 < n else horizon
        if a >= horizon:
            break
        a = 0 if a < 0 else a
        if b > horizon:
            b = horizon
        if b <= a:
            continue
        xs.append(seg.x)
        ys.append(seg.y)
        counts.append(b - a)
        spans.append((a, b))
    if spans and spans[0][0] == 0 and sum(counts) == horizon:
        # the segments cover the horizon: each value repeated over its span, one call
        samples = np.repeat(np.array((xs, ys), dtype=float), counts, axis=1)
        if out is None:
            return samples
        out[:] = samples
        return out
    ref = np.empty((2, horizon)) if out is None else out
    for x, y, (a, b) in zip(xs, ys, spans, strict=True):
        ref[0, a:b] = x
        ref[1, a:b] = y
    return ref
