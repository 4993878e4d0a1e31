"""Independent geometry for the footstep tests: sole rectangles and their overlap (SAT)."""

from __future__ import annotations

import math

import numpy as np

from naogait.model import NaoModel


def sole_corners(model: NaoModel, side: str, x: float, y: float, yaw: float,
                 margin: float = 0.0) -> np.ndarray:
    """Corners (4, 2) of ``side``'s sole rectangle placed at (x, y, yaw), grown by ``margin``."""
    x0, x1, y0, y1 = model.foot.sole_rectangle(side)
    local = np.array([[x0 - margin, y0 - margin], [x1 + margin, y0 - margin],
                      [x1 + margin, y1 + margin], [x0 - margin, y1 + margin]])
    c, s = math.cos(yaw), math.sin(yaw)
    return local @ np.array([[c, s], [-s, c]]) + (x, y)


def rectangles_overlap(a: np.ndarray, b: np.ndarray) -> bool:
    """Separating-axis test of two convex quadrilaterals (corners in order)."""
    for poly in (a, b):
        for i in range(4):
            edge = poly[(i + 1) % 4] - poly[i]
            axis = np.array([-edge[1], edge[0]])
            pa, pb = a @ axis, b @ axis
            if pa.max() < pb.min() or pb.max() < pa.min():
                return False
    return True
