"""Capture-point step adjustment (:mod:`naogait.balance.step_adjustment`).

The geometry against a numerically integrated LIPM (an independent reference for the
closed-form divergence the controller uses): a footstep moved by the controller lands with
the capture point where the undisturbed gait has it relative to its foot, so inside the new
sole whenever one step can reach it; the footstep region is honoured for any error; the
error the ankle holds, the speed scale and the bad-input paths.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from naogait.balance.step_adjustment import (
    StepAdjustment,
    StepAdjustmentConfig,
    adjusted_footstep,
)
from naogait.errors import InvalidInput
from naogait.model.nao import NaoModel
from naogait.physics import GRAVITY
from naogait.walk.reach import FootstepLimits, footstep_region, is_feasible

HEIGHT = 0.26
OMEGA = math.sqrt(GRAVITY / HEIGHT)
PERIOD = 0.01
#: Left sole edges from the ankle (heel, toe, inner, outer) [m], the NAO's rounded.
SOLE = (-0.055, 0.1, -0.039, 0.052)
#: Both soles as (x_min, x_max, y_min, y_max), the right one mirrored.
SOLES = {"left": SOLE, "right": (SOLE[0], SOLE[1], -SOLE[3], -SOLE[2])}
EXACT = StepAdjustmentConfig(zmp_reach=0.0)


def controller(limits, config=EXACT) -> StepAdjustment:
    return StepAdjustment(footstep_region(limits), SOLES, PERIOD, config, com_height=HEIGHT)


@pytest.fixture(scope="module")
def limits() -> FootstepLimits:
    return FootstepLimits.from_model(NaoModel.default(), 0.35, 0.005)


def lipm_capture_point(c: np.ndarray, v: np.ndarray, zmp: np.ndarray, duration: float,
                       dt: float = 1e-4) -> np.ndarray:
    """The capture point after ``duration`` of c_dd = omega^2 (c - zmp), by explicit
    integration (semi-implicit Euler at 0.1 ms)."""
    c, v = c.astype(float).copy(), v.astype(float).copy()
    for _ in range(round(duration / dt)):
        v += OMEGA**2 * (c - zmp) * dt
        c += v * dt
    return c + v / OMEGA


def decide(limits, error, remaining=0.2, nominal=(0.03, 0.1), config=EXACT, phase=0.2):
    return controller(limits, config).step((0, "left"), "left", nominal, 0.0, error,
                                           remaining, phase)


def test_capture_point_lands_where_the_gait_has_it(limits):
    """A push changes the CoM's velocity; the adjusted step lands at the nominal offset from
    the capture point at touchdown (LIPM about the support ankle, integrated)."""
    rng = np.random.default_rng(0)
    nominal = np.array([0.03, 0.1])
    c0, v0 = np.array([0.0, 0.04]), np.array([0.1, 0.05])
    checked = 0
    for _ in range(200):
        dv = rng.uniform(-0.15, 0.15, 2)
        remaining = rng.uniform(0.05, 0.2)
        error = tuple(dv / OMEGA)  # the capture point moves by dv / omega now
        xi_plan = lipm_capture_point(c0, v0, np.zeros(2), remaining)
        xi_push = lipm_capture_point(c0, v0 + dv, np.zeros(2), remaining)
        d = decide(limits, error, remaining, tuple(nominal))
        if d.shortfall > 0.0:
            continue  # beyond one step: tested below
        checked += 1
        target = np.array(d.target)
        # the capture point relative to the landed foot is the gait's own
        np.testing.assert_allclose(xi_push - target, xi_plan - nominal, atol=2e-4)
        # so it is inside the new sole when the gait's is
        offset = xi_push - target
        if limits.heel_x < (xi_plan - nominal)[0] < limits.toe_x:
            assert limits.heel_x < offset[0] < limits.toe_x
    assert checked > 50


def test_footstep_region_is_honoured(limits):
    rng = np.random.default_rng(1)
    for _ in range(500):
        error = tuple(rng.uniform(-0.2, 0.2, 2))
        for side, nominal in (("left", (0.02, 0.1)), ("right", (0.02, -0.1))):
            d = controller(limits).step((0, side), side, nominal, 0.0, error, 0.2, 0.1)
            sign = 1.0 if side == "left" else -1.0
            assert is_feasible(limits, sign, *d.target, 0.0, tolerance=1e-9)
            desired = np.array(nominal) + np.array(error) * math.exp(OMEGA * 0.2)
            gap = float(np.hypot(*(desired - np.array(d.target))))
            assert d.shortfall == pytest.approx(gap if d.shortfall else 0.0, abs=1e-12)


def test_beyond_reach_goes_as_far_as_the_region_allows(limits):
    d = decide(limits, (0.0, 0.1))  # far outward for the left foot
    assert d.shortfall > 0.0
    x, y, _ = adjusted_footstep(footstep_region(limits), "left", (0.03, 0.1), 0.0, (0.0, 1.0))
    assert d.target == pytest.approx((x, y), abs=0.01)


def test_the_ankle_holds_what_the_sole_reaches(limits):
    """(3): per axis, only the error beyond zmp_reach of the ankle-to-edge distance in the
    error's direction grows into a step; the left foot swings, the right supports."""
    cfg = StepAdjustmentConfig(zmp_reach=0.3)
    heel, toe, inner, outer = SOLE
    growth = math.exp(OMEGA * 0.1)
    cases = {(0.02, 0.0): 0.0,  # within 0.3 x toe = 30 mm
             (0.05, 0.0): (0.05 - 0.3 * toe) * growth,
             (-0.02, 0.0): -(0.02 - 0.3 * -heel) * growth}
    for error, dx in cases.items():
        d = decide(limits, error, remaining=0.1, config=cfg)
        assert d.offset[0] == pytest.approx(dx) and d.offset[1] == 0.0
    # lateral, the right support: +y is its inner edge, -y its outer edge
    d = decide(limits, (0.0, 0.03), remaining=0.1, config=cfg)
    assert d.offset[1] == pytest.approx((0.03 - 0.3 * -inner) * growth)
    d = decide(limits, (0.0, -0.01), remaining=0.1, config=cfg)
    assert d.offset == (0.0, 0.0)
    d = decide(limits, (0.0, -0.03), remaining=0.1, nominal=(0.03, 0.13), config=cfg)
    assert d.offset[1] == pytest.approx(-(0.03 - 0.3 * outer) * growth)
    late = decide(limits, (0.1, 0.0), config=cfg, phase=0.7)
    assert late.offset == (0.0, 0.0) and not late.changed


def test_target_held_after_retarget_end_and_reset_on_a_new_step(limits):
    ctl = controller(limits)
    first = ctl.step((0, "left"), "left", (0.03, 0.1), 0.0, (0.01, 0.0), 0.2, 0.3)
    held = ctl.step((0, "left"), "left", (0.03, 0.1), 0.0, (0.05, 0.0), 0.05, 0.8)
    assert held.target == first.target and not held.changed
    fresh = ctl.step((25, "right"), "right", (0.03, -0.1), 0.0, (0.0, 0.0), 0.25, 0.0)
    assert fresh.target == (0.03, -0.1)


def test_speed_scale_after_a_large_adjustment(limits):
    cfg = StepAdjustmentConfig(zmp_reach=0.0, slowdown_distance=0.03, slowdown_factor=0.3,
                               slowdown_recovery=2.0)
    ctl = controller(limits, cfg)
    d = ctl.step((0, "left"), "left", (0.03, 0.1), 0.0, (0.02, 0.0), 0.25, 0.1)
    assert math.hypot(*d.offset) > 0.03 and d.speed_scale == 0.3
    for _ in range(100):  # 1 s without a step
        scale = ctl.idle()
    assert scale == pytest.approx(0.3 + 0.7 / 2.0 * 1.0)
    for _ in range(200):
        scale = ctl.idle()
    assert scale == 1.0


def test_non_finite_input_keeps_the_target(limits):
    ctl = controller(limits)
    good = ctl.step((0, "left"), "left", (0.03, 0.1), 0.0, (0.01, 0.0), 0.2, 0.1)
    for bad in ((math.nan, 0.0), (0.0, math.inf)):
        d = ctl.step((0, "left"), "left", (0.03, 0.1), 0.0, bad, 0.2, 0.1)
        assert d.target == good.target and all(map(math.isfinite, d.target))
        assert d.capture_error == (0.0, 0.0)
    with pytest.raises(InvalidInput):
        ctl.step((0, "up"), "up", (0.03, 0.1), 0.0, (0.0, 0.0), 0.2, 0.1)


@pytest.mark.parametrize("field, value", [("gain", 0.0), ("zmp_reach", -0.01),
                                          ("retarget_end", 1.5), ("slowdown_factor", 0.0),
                                          ("slowdown_recovery", math.nan)])
def test_config_validation(field, value):
    with pytest.raises(InvalidInput):
        StepAdjustmentConfig(**{field: value})
