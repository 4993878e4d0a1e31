"""The sole outline as contact pads: the fewest outline vertices that keep its support area.

A sole's support polygon is the convex hull of the points where it can push on the floor.
MuJoCo's plane contact of a convex mesh keeps four of its vertices, which cuts the outline's
rounded toe and heel (about a quarter of its area for the NAO sole); a small sphere per
vertex gives one contact each. :func:`sole_pads` chooses the vertices: starting from the whole
outline it drops, one at a time, the vertex whose removal loses the least hull area, and stops
before the hull would keep less than ``keep`` of the outline's area. For the NAO's 32-point
outline (HULKs) and ``keep = 0.97`` that leaves 10 vertices: the toe, the heel and the inner and
outer edges stay where they are.

The search costs about 40 ms for that outline and every simulation builds both soles, so the
answer is kept per outline and ``keep`` (a read-only array).
"""

from __future__ import annotations

import functools

import numpy as np

from naogait.errors import InvalidInput

__all__ = ["polygon_area", "sole_pads"]


def polygon_area(points: np.ndarray) -> float:
    """Area of the polygon through ``points`` (n, 2), in order [m^2] (shoelace formula)."""
    x, y = points[:, 0], points[:, 1]
    return 0.5 * abs(float(np.dot(x, np.roll(y, 1)) - np.dot(y, np.roll(x, 1))))


def sole_pads(outline: np.ndarray, keep: float = 0.97) -> np.ndarray:
    """Vertices of ``outline`` (n, 2) whose polygon keeps ``keep`` of its area, in order.

    Raises:
        InvalidInput: fewer than three points, or ``keep`` outside (0, 1].
    """
    pts = np.asarray(outline, dtype=float)
    if pts.ndim != 2 or pts.shape[1] != 2 or len(pts) < 3:
        raise InvalidInput(f"outline must be (n >= 3, 2) [m], got shape {pts.shape}")
    if not 0.0 < keep <= 1.0:
        raise InvalidInput(f"keep must be in (0, 1], got {keep!r}")
    return _pads(pts.tobytes(), len(pts), float(keep))


@functools.lru_cache(maxsize=16)
def _pads(outline: bytes, n: int, keep: float) -> np.ndarray:
    """:func:`sole_pads` of the outline given as the bytes of a float (n, 2) array."""
    pts = np.frombuffer(outline, dtype=float).reshape(n, 2)
    full = polygon_area(pts)
    kept = list(range(len(pts)))
    while len(kept) > 3:
        areas = [polygon_area(pts[kept[:j] + kept[j + 1:]]) for j in range(len(kept))]
        j = int(np.argmax(areas))
        if areas[j] < keep * full:
            break
        kept.pop(j)
    pads = pts[kept]
    pads.flags.writeable = False
    return pads
