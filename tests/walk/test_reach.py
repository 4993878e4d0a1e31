"""Footstep region (thesis 4.3, Fig. 4.2): reach circle, collision wedge, nearest point."""

from __future__ import annotations

import math

import numpy as np
import pytest
from walk_geometry import rectangles_overlap, sole_corners

from naogait.walk import FootstepLimits, is_feasible, nearest_feasible
from naogait.walk.reach import in_collision_wedge, swing_hip


def test_limits_come_from_the_model(model, limits: FootstepLimits, footstep_config) -> None:
    assert limits.hip_half_width == model.lengths["HipOffsetY"]
    assert limits.nominal_width == pytest.approx(0.1)
    assert limits.toe_x == model.foot.toe_x and limits.heel_x == model.foot.heel_x
    assert limits.inner_half_width == pytest.approx(
        abs(model.foot.inner_y) + footstep_config.collision_clearance / 2)
    leg = model.lengths["ThighLength"] + model.lengths["TibiaLength"]
    assert limits.reach_radius == pytest.approx(footstep_config.reach_fraction * leg)


def test_side_by_side_stance_is_feasible(limits) -> None:
    for sign in (1.0, -1.0):
        assert is_feasible(limits, sign, 0.0, sign * limits.nominal_width, 0.0)
        # under the swing hip
        hx, hy = swing_hip(limits, sign, 0.0)
        assert (hx, hy) == pytest.approx((0.0, sign * limits.nominal_width))


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_wedge_contains_every_colliding_position(model, limits, sign) -> None:
    """Conservative: any ankle position where the sole rectangles overlap is in the wedge."""
    rng = np.random.default_rng(3)
    swing_side = "left" if sign > 0 else "right"
    support_side = "right" if sign > 0 else "left"
    support = sole_corners(model, support_side, 0.0, 0.0, 0.0)
    collisions = 0
    for _ in range(1500):
        yaw = rng.uniform(-0.5, 0.5)
        x, y = rng.uniform(-0.2, 0.2), sign * rng.uniform(-0.05, 0.2)
        if rectangles_overlap(support, sole_corners(model, swing_side, x, y, yaw)):
            collisions += 1
            assert in_collision_wedge(limits, sign, x, y, yaw), (x, y, yaw)
    assert collisions > 50


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_wedge_apex_is_the_corner_contact(model, limits, sign) -> None:
    """At the apex the two inner heel (turning out) or toe (turning in) corners coincide."""
    from naogait.walk.reach import collision_apex

    w = limits.inner_half_width
    for yaw, corner_x in ((sign * 0.2, limits.heel_x), (-sign * 0.2, limits.toe_x)):
        ax, ay, *_ = collision_apex(limits, sign, yaw)
        c, s = math.cos(yaw), math.sin(yaw)
        swing_corner = (ax + c * corner_x - s * (-sign * w), ay + s * corner_x + c * (-sign * w))
        assert swing_corner == pytest.approx((corner_x, sign * w), abs=1e-15)


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_nearest_feasible_is_feasible_and_nearest(limits, sign) -> None:
    """Against a brute-force search over a fine grid of feasible points."""
    rng = np.random.default_rng(11)
    r = limits.reach_radius
    for _ in range(12):
        yaw = rng.uniform(-0.3, 0.3)
        hx, hy = swing_hip(limits, sign, yaw)
        tx, ty = hx + rng.uniform(-2.5, 2.5) * r, hy + rng.uniform(-2.5, 2.5) * r
        x, y, clipped = nearest_feasible(limits, sign, tx, ty, yaw)
        assert is_feasible(limits, sign, x, y, yaw)
        assert clipped == (not is_feasible(limits, sign, tx, ty, yaw, tolerance=0.0))
        gx, gy = np.meshgrid(np.linspace(hx - r, hx + r, 101), np.linspace(hy - r, hy + r, 101))
        ok = [is_feasible(limits, sign, a, b, yaw, tolerance=0.0)
              for a, b in zip(gx.ravel(), gy.ravel(), strict=True)]
        pts = np.column_stack([gx.ravel(), gy.ravel()])[np.array(ok)]
        best = np.hypot(pts[:, 0] - tx, pts[:, 1] - ty).min()
        # no grid point of the allowed region is nearer than the returned one
        assert math.hypot(x - tx, y - ty) <= best + 1e-12


def test_feasible_point_is_left_alone(limits) -> None:
    x, y, clipped = nearest_feasible(limits, 1.0, 0.03, 0.11, 0.05)
    assert (x, y, clipped) == (0.03, 0.11, False)
