"""The inertial board's roll/pitch filter against synthetic truth."""

from __future__ import annotations

import math

import numpy as np
import pytest

from naogait.physics import GRAVITY
from naogait.sim.imu_board import ImuBoardFilter


def specific_force(roll: float, pitch: float) -> np.ndarray:
    """Accelerometer reading of a torso at rest with ``roll`` and ``pitch`` [m/s^2]."""
    return GRAVITY * np.array([-math.sin(pitch), math.sin(roll) * math.cos(pitch),
                               math.cos(roll) * math.cos(pitch)])


def test_starts_at_the_accelerometer_angles_and_holds_them_at_rest() -> None:
    board = ImuBoardFilter(0.5, 0.01)
    accel = specific_force(0.1, -0.2)
    np.testing.assert_allclose(board.update(np.zeros(3), accel), [0.1, -0.2], atol=1e-12)
    for _ in range(100):
        angles = board.update(np.zeros(3), accel)
    np.testing.assert_allclose(angles, [0.1, -0.2], atol=1e-12)


def test_blends_gyro_and_accelerometer_with_the_time_constant() -> None:
    """From rest upright, with alpha = dt / (tau + dt): the accelerometer alone pulls the
    estimate to a new tilt as a first-order lag, a roll rate alone integrates, leaking with
    (1 - alpha) per step."""
    tau, dt, k = 0.5, 0.01, 50
    alpha = dt / (tau + dt)
    upright = specific_force(0.0, 0.0)
    board = ImuBoardFilter(tau, dt)
    board.update(np.zeros(3), upright)
    for _ in range(k):
        angles = board.update(np.zeros(3), specific_force(0.05, 0.0))
    assert angles[0] == pytest.approx(0.05 * (1.0 - (1.0 - alpha) ** k), rel=1e-9)
    assert angles[1] == pytest.approx(0.0, abs=1e-12)
    board.reset()
    board.update(np.zeros(3), upright)
    rate = 0.3
    for _ in range(k):
        angles = board.update(np.array([rate, 0.0, 0.0]), upright)
    leak = sum((1.0 - alpha) ** j for j in range(1, k + 1))
    assert angles[0] == pytest.approx(dt * rate * leak, rel=1e-9)
