"""The run's metrics against independent references: gait stability, RMS tracking error."""

from __future__ import annotations

import math

import numpy as np
import pytest

from naogait.sim.result import gyro_stability, rms_xy


def test_gyro_stability_is_the_root_sum_of_the_x_and_y_variances_after_the_discard() -> None:
    rng = np.random.default_rng(0)
    t = np.arange(1000) * 0.01
    gyro = rng.normal([0.02, -0.01, 0.0], [0.3, 0.1, 5.0], (1000, 3))
    gyro[t < 2.0] += 10.0  # a start-up transient that the measure leaves out
    kept = gyro[t >= 2.0]
    expected = math.hypot(np.std(kept[:, 0]), np.std(kept[:, 1]))
    assert gyro_stability(t, gyro, 2.0) == pytest.approx(expected, rel=1e-12)
    # the zero offset does not count, nor does the z axis
    changed = gyro + np.array([1.0, -2.0, 30.0])
    changed[:, 2] *= 100.0
    assert gyro_stability(t, changed, 2.0) == pytest.approx(expected, rel=1e-9)


def test_gyro_stability_needs_two_samples() -> None:
    t = np.array([0.0, 0.01, 0.02])
    assert math.isnan(gyro_stability(t, np.ones((3, 3)), 0.015))
    assert gyro_stability(t, np.ones((3, 3)), 0.01) == 0.0


def test_rms_xy_skips_rows_without_a_reference() -> None:
    true = np.array([[0.0, 0.0, 1.0], [3.0, 4.0, 0.0], [1.0, 1.0, 0.0]])
    ref = np.array([[0.0, 0.0, 9.0], [0.0, 0.0, 0.0], [np.nan, np.nan, np.nan]])
    assert rms_xy(true, ref) == pytest.approx(math.sqrt((0.0 + 25.0) / 2))
    assert math.isnan(rms_xy(true[2:], ref[2:]))
