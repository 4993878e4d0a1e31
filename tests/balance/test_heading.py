"""Heading hold (naogait.balance.heading): eq. (1) against the rotation it stands for, the
hold's bookkeeping, and in the simulation a walk that drifts in yaw without it and holds its
heading with it."""

from __future__ import annotations

import math

import numpy as np
import pytest

from naogait.balance.heading import HeadingConfig, HeadingHold, vertical_rate
from naogait.errors import InvalidInput
from naogait.model.transforms import rot_x, rot_y, rot_z


def test_vertical_rate_is_the_world_z_of_the_torso_rate():
    # reference: the torso's world rotation built explicitly, its rate taken to the world
    rng = np.random.default_rng(3)
    for _ in range(50):
        roll, pitch = rng.uniform(-0.3, 0.3, 2)
        torso_in_sole = rot_z(rng.uniform(-1, 1)) @ rot_y(rng.uniform(-0.4, 0.4)) \
            @ rot_x(rng.uniform(-0.3, 0.3))
        sole_in_world = rot_z(rng.uniform(-3, 3)) @ rot_y(pitch) @ rot_x(roll)
        omega = rng.normal(0.0, 1.0, 3)
        expected = (sole_in_world @ torso_in_sole @ omega)[2]
        assert vertical_rate(omega, torso_in_sole, roll, pitch) == pytest.approx(expected,
                                                                                 abs=1e-12)


def test_standing_aligns_and_walking_integrates():
    hold = HeadingHold(0.01)
    hold.update(0.5, planned_yaw=0.2, walking=False)  # standing: aligned, the rate ignored
    assert hold.heading == pytest.approx(0.2) and hold.error == 0.0
    for _ in range(100):  # 1 s at 0.05 rad/s while the plan stays at 0.2
        hold.update(0.05, planned_yaw=0.2, walking=True)
    assert hold.error == pytest.approx(0.05)
    # eq. (2) on the mean error over the cycles since the last refresh (a ramp 0.0005..0.05)
    assert hold.refresh() == pytest.approx(-0.02525)  # gain 1/s turns it back
    hold.update(0.0, planned_yaw=0.2, walking=True)
    assert hold.refresh() == pytest.approx(-0.05)  # one cycle since: its error
    hold.update(None, planned_yaw=0.2, walking=True)  # a missing reading holds the heading
    assert hold.error == pytest.approx(0.05)
    hold.update(float("nan"), planned_yaw=0.2, walking=True)
    assert hold.error == pytest.approx(0.05)
    hold.update(0.0, planned_yaw=0.2 + 2 * math.pi, walking=True)  # wrapped
    assert hold.error == pytest.approx(0.05)


def test_the_yaw_swing_within_a_stride_does_not_make_the_correction_chatter():
    # the torso yaws from one end of a +-0.025 rad swing to the other in every 0.25 s step
    # (ends at the exchanges, as in the simulation), about a steady error of 0.04 rad
    amplitude, step_time, period = 0.025, 0.25, 0.01
    hold = HeadingHold(period)
    hold.update(0.0, 0.0, walking=False)
    hold.update(0.0, -0.04 - amplitude, walking=True)  # start at 0.04 + one end of the swing
    corrections, at_exchange = [], []
    for step in range(8):
        for k in range(25):
            t = (step * 25 + k + 1) * period
            rate = -amplitude * (math.pi / step_time) * math.sin(math.pi * t / step_time)
            hold.update(rate, -0.04 - amplitude, walking=True)
        at_exchange.append(hold.error)
        corrections.append(hold.refresh())
    assert np.ptp(at_exchange) == pytest.approx(2 * amplitude, rel=0.05)  # what it would chatter
    np.testing.assert_allclose(corrections, -0.04, atol=0.003)  # the step means do not


def test_correction_is_clipped():
    hold = HeadingHold(0.01, HeadingConfig(gain=2.0, max_correction=0.1))
    hold.update(0.0, 0.0, walking=False)
    hold.update(-50.0, 0.0, walking=True)  # 0.5 rad to the right in one cycle
    assert hold.refresh() == pytest.approx(0.1)
    hold.update(0.0, 0.0, walking=False)
    assert hold.correction == 0.0


def test_a_robot_that_lags_the_planned_turn_keeps_the_correction_turning_it():
    """The plan turns 1.5 rad/s, the robot 1.0: 30 s later the lag is 15 rad, and the
    correction still adds turn at every step (unbounded, the error wrapped at -pi after
    6 s and the correction took turn away for 6 s out of each 12.6)."""
    period, step = 0.01, 25
    hold = HeadingHold(period, HeadingConfig())
    hold.update(0.0, 0.0, walking=False)
    corrections, errors = [], []
    for k in range(1, 3001):
        hold.update(1.0, 1.5 * k * period, walking=True)
        errors.append(hold.error)
        if k % step == 0:
            corrections.append(hold.refresh())
    assert min(errors) == pytest.approx(-0.5 * math.pi)
    assert max(errors) < 0.0
    np.testing.assert_allclose(corrections[20:], 0.1)  # saturated, the right way
    assert min(corrections) > 0.0
    # the robot catches up: the error shrinks at once, no quarter turn to walk back first
    for k in range(200):
        hold.update(1.5 + 0.5, 1.5 * (3001 + k) * period, walking=True)
    assert hold.error == pytest.approx(-0.5 * math.pi + 1.0, abs=0.02)  # 0.5 rad/s for 2 s


@pytest.mark.parametrize("kwargs", [{"gain": -1.0}, {"max_correction": math.nan},
                                    {"gain": "1"}, {"max_error": math.pi},
                                    {"max_error": 0.0}])
def test_config_rejects_bad_values(kwargs):
    with pytest.raises(InvalidInput):
        HeadingConfig(**kwargs)


def test_period_must_be_positive():
    with pytest.raises(InvalidInput):
        HeadingHold(0.0)


def _turned(heading: bool) -> tuple[float, float]:
    """Torso yaw change [rad] and the largest |yaw| of a 20 s sideways walk (seed 2 of the
    identified robot)."""
    pytest.importorskip("mujoco")
    from dataclasses import replace

    from naogait.engine import WalkConfig, WalkEngine
    from naogait.model import NaoModel
    from naogait.sim import Simulation, walk_config_for

    model = NaoModel.default()
    config = replace(walk_config_for("thesis", WalkConfig()), heading=heading)
    engine = WalkEngine(model, config)
    result = Simulation(model, preset="thesis", seed=2).run(engine, 20.0,
                                                           command=(0.0, 0.05, 0.0))
    assert not result.fell
    yaw = np.unwrap(result.log["torso_rpy"][:, 2])
    return float(yaw[-1] - yaw[0]), float(np.max(np.abs(yaw - yaw[0])))


def test_a_walk_that_drifts_in_yaw_holds_its_heading_with_the_hold():
    # physics as the reference: the same robot and command, the hold on and off
    drift, _ = _turned(heading=False)
    held, largest = _turned(heading=True)
    # the identified robot drifts 0.16 rad in 20 s without the hold, 0.06 with it; its largest
    # excursion on the way is not smaller (0.25 against 0.19 rad). The walk is chaotic: with
    # CPython 3.12's builds it drifts 0.09 rad without the hold and 0.004 with it
    assert abs(drift) > 0.05, drift
    assert abs(held) < 0.5 * abs(drift) and largest < 0.35, (held, drift, largest)
