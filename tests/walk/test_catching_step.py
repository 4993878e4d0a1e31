"""The catching step of a retargeted swing: the correction run ahead (A) and the higher apex.

References: the same trajectory built without the lead or the catching step, retargeted the
same way, and the path as first planned; the correction (A) is written out from them.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from naogait.engine.config import ENGINE_SWING
from naogait.errors import InvalidInput
from naogait.walk import SwingConfig, SwingTrajectory

DURATION = 0.25
#: On the spot: the swing foot lands beside the support foot where it left (no travel).
START = np.array([0.0, 0.09, 0.0, 0.0, 0.0, 0.0])
TARGET = np.array([0.002, 0.091, 0.0, 0.0, 0.0, 0.0])
#: A long forward stride (travel 0.12 m).
LONG_START = np.array([-0.06, 0.09, 0.0, 0.0, 0.0, 0.0])
LONG_TARGET = np.array([0.06, 0.09, 0.0, 0.0, 0.0, 0.0])
BACKWARD = np.array([-0.05, 0.0, 0.0, 0.0, 0.0, 0.0])  # a catching step's move
LEAD = 0.03
PLAIN = SwingConfig(step_height=0.025, horizontal_end_fraction=0.85)
LED = dataclasses.replace(PLAIN, adjustment_lead=LEAD)
CATCH = dataclasses.replace(PLAIN, catch_step_height=0.035, catch_distance=0.02,
                            catch_max_travel=0.08)


def _retargeted(config: SwingConfig, t: float, target: np.ndarray,
                start: np.ndarray = START, planned: np.ndarray = TARGET) -> SwingTrajectory:
    swing = SwingTrajectory(start, planned, DURATION, config)
    swing.retarget(t, target)
    return swing


def test_without_a_retarget_nothing_changes() -> None:
    plain = SwingTrajectory(START, TARGET, DURATION, PLAIN)
    both = dataclasses.replace(CATCH, adjustment_lead=LEAD)
    other = SwingTrajectory(START, TARGET, DURATION, both)
    for t in np.linspace(0.0, DURATION, 26):
        np.testing.assert_array_equal(other.pose(t), plain.pose(t))
        np.testing.assert_array_equal(other.velocity(t), plain.velocity(t))


def test_the_correction_runs_ahead_by_the_lead() -> None:
    t_r, moved = 0.08, TARGET + BACKWARD
    led = _retargeted(LED, t_r, moved)
    plain = _retargeted(PLAIN, t_r, moved)  # b
    planned = SwingTrajectory(START, TARGET, DURATION, PLAIN)  # b_0
    for t in np.linspace(t_r, DURATION, 41):
        ahead = min(t + LEAD, DURATION)
        # (A): b(t) + d(t + tau_a) - d(t), d = b - b_0
        expected = (plain.pose(t) + (plain.pose(ahead) - planned.pose(ahead))
                    - (plain.pose(t) - planned.pose(t)))
        np.testing.assert_allclose(led.pose(t), expected, atol=1e-12)
    np.testing.assert_allclose(led.pose(DURATION), moved, atol=1e-15)
    # the correction is done ``LEAD`` before the horizontal motion ends; the path without
    # the lead is still short of it then
    t = PLAIN.horizontal_end_fraction * DURATION - LEAD
    correction = moved - TARGET
    np.testing.assert_allclose(led.pose(t) - planned.pose(t), correction, atol=1e-12)
    assert plain.pose(t)[0] - planned.pose(t)[0] > correction[0] + 1e-3


def test_at_the_retarget_the_reference_moves_by_the_correction_of_one_lead() -> None:
    t_r, moved = 0.08, TARGET + BACKWARD
    led = _retargeted(LED, t_r, moved)
    plain = _retargeted(PLAIN, t_r, moved)
    jump = led.pose(t_r) - plain.pose(t_r)
    # d starts at rest: the cubic Hermite of the move, h01(s) = 3 s^2 - 2 s^3, s = tau_a / T_rest
    s = LEAD / (PLAIN.horizontal_end_fraction * DURATION - t_r)
    assert jump[0] == pytest.approx(BACKWARD[0] * (3 * s**2 - 2 * s**3), abs=1e-12)
    np.testing.assert_allclose(jump[1:], 0.0, atol=1e-12)


def test_the_led_velocity_is_the_derivative_of_the_led_pose() -> None:
    led = _retargeted(LED, 0.08, TARGET + BACKWARD)
    eps = 1e-6
    for t in np.linspace(0.09, DURATION - 0.01, 15):
        numeric = (led.pose(t + eps) - led.pose(t - eps)) / (2.0 * eps)
        np.testing.assert_allclose(led.velocity(t), numeric, atol=2e-5)


def _apex(config: SwingConfig, moves: list[tuple[float, np.ndarray]],
          start: np.ndarray = START, planned: np.ndarray = TARGET) -> float:
    """The highest the reference goes over a step retargeted at each ``(time, target)``."""
    swing = SwingTrajectory(start, planned, DURATION, config)
    t_apex = config.apex_fraction * DURATION
    times = np.sort(np.append(np.linspace(0.0, DURATION, 251), t_apex))
    highest, pending = -np.inf, list(moves)
    for t in times:
        while pending and pending[0][0] <= t:
            swing.retarget(*pending.pop(0))
        highest = max(highest, swing.pose(t)[2])
    return highest


def test_a_short_step_moved_far_before_its_apex_lifts_higher() -> None:
    assert _apex(CATCH, [(0.06, TARGET + BACKWARD)]) == pytest.approx(0.035, abs=1e-12)
    caught = _retargeted(CATCH, 0.06, TARGET + BACKWARD)
    t_apex = PLAIN.apex_fraction * DURATION
    assert caught.pose(t_apex)[2] == pytest.approx(START[2] + 0.035, abs=1e-12)
    # position and velocity are continuous at the retarget: the rise starts from where it was
    plain = SwingTrajectory(START, TARGET, DURATION, PLAIN)
    np.testing.assert_allclose(caught.pose(0.06), plain.pose(0.06), atol=1e-15)
    np.testing.assert_allclose(caught.velocity(0.06), plain.velocity(0.06), atol=1e-12)
    np.testing.assert_allclose(caught.pose(DURATION), TARGET + BACKWARD, atol=1e-15)


@pytest.mark.parametrize("case", ["small move", "after the apex", "long stride"])
def test_other_steps_keep_their_height(case: str) -> None:
    if case == "small move":  # 15 mm: within catch_distance
        apex = _apex(CATCH, [(0.06, TARGET + np.array([-0.015, 0, 0, 0, 0, 0]))])
    elif case == "after the apex":
        apex = _apex(CATCH, [(0.12, TARGET + BACKWARD)])
    else:  # travel 0.12 m > catch_max_travel
        apex = _apex(CATCH, [(0.06, LONG_TARGET + BACKWARD)], LONG_START, LONG_TARGET)
    assert apex == pytest.approx(0.025, abs=1e-12)


def test_a_catching_step_stays_one_when_its_target_comes_back() -> None:
    apex = _apex(CATCH, [(0.05, TARGET + BACKWARD), (0.07, TARGET)])
    assert apex == pytest.approx(0.035, abs=1e-12)


def test_the_engine_swing_has_the_catching_step() -> None:
    assert ENGINE_SWING.adjustment_lead > 0.0
    assert ENGINE_SWING.catch_step_height > ENGINE_SWING.step_height
    default = SwingConfig()  # the thesis' swing has neither
    assert default.adjustment_lead == 0.0 and default.catch_step_height is None


@pytest.mark.parametrize(("field", "value"), [
    ("adjustment_lead", -0.01), ("adjustment_lead", float("nan")),
    ("adjustment_lead", float("inf")), ("adjustment_lead", "0.03"),
    ("catch_step_height", 0.0), ("catch_step_height", -0.02),
    ("catch_step_height", float("nan")), ("catch_step_height", float("inf")),
    ("catch_distance", -0.01), ("catch_distance", float("nan")),
    ("catch_max_travel", 0.0), ("catch_max_travel", float("nan")),
    ("catch_max_travel", "far"),
])  # fmt: skip
def test_bad_settings_are_refused(field: str, value: object) -> None:
    with pytest.raises(InvalidInput, match=field):
        SwingConfig(**{field: value})
