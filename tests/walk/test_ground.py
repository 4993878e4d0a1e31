"""Planar poses: composition, inverse, and points and vectors between frames."""

from __future__ import annotations

import math

import numpy as np
import pytest

from naogait.walk.ground import GroundPose, wrap_angle


@pytest.mark.parametrize("seed", range(5))
def test_local_point_and_vector_undo_point_and_rotation(seed: int) -> None:
    rng = np.random.default_rng(seed)
    frame = GroundPose(*rng.uniform(-2.0, 2.0, 2), float(rng.uniform(-math.pi, math.pi)))
    x, y = rng.uniform(-1.0, 1.0, 2)
    assert frame.local_point(*frame.point(x, y)) == pytest.approx((x, y), abs=1e-12)
    c, s = math.cos(frame.yaw), math.sin(frame.yaw)
    vx, vy = frame.local_vector(x, y)
    assert (c * vx - s * vy, s * vx + c * vy) == pytest.approx((x, y), abs=1e-12)
    other = GroundPose(x, y, 0.3)
    rel = frame.relative(other)
    assert (rel.x, rel.y) == frame.local_point(x, y)
    assert rel.yaw == pytest.approx(wrap_angle(0.3 - frame.yaw))
    back = frame @ rel
    assert (back.x, back.y) == pytest.approx((x, y), abs=1e-12)
