"""Swing-foot Bezier trajectory (thesis 4.1-4.4): continuity, rest at the ends, retargeting."""

from __future__ import annotations

from math import comb

import numpy as np
import pytest

from naogait.errors import InvalidInput
from naogait.walk import SwingConfig, SwingTrajectory
from naogait.walk.swing import BezierPath

START = np.array([-0.04, 0.10, 0.0, 0.0, 0.0, -0.05])
TARGET = np.array([0.05, 0.12, 0.0, 0.0, 0.0, 0.20])
DURATION = 0.25


def _bernstein(ctrl: np.ndarray, s: float) -> np.ndarray:
    """Thesis 4.1 with the errata's (1 - t): sum_i C(3, i) s^i (1 - s)^(3 - i) P_i."""
    return sum(comb(3, i) * s**i * (1.0 - s) ** (3 - i) * ctrl[i] for i in range(4))


def _check_junctions(path: BezierPath) -> None:
    """C0 (4.2) and C1 (4.3) at every junction, from the control points and numerically."""
    ctrl, dur = path.control_points, path.durations
    assert len(set(np.round(dur, 12))) > 1, "pieces should have different durations"
    for j in range(len(dur) - 1):
        np.testing.assert_allclose(ctrl[j, 3], ctrl[j + 1, 0], atol=1e-15)  # (4.2)
        np.testing.assert_allclose((ctrl[j, 3] - ctrl[j, 2]) / dur[j],
                                   (ctrl[j + 1, 1] - ctrl[j + 1, 0]) / dur[j + 1],
                                   rtol=1e-12, atol=1e-12)  # (4.3)
        t = path.times[j + 1]
        eps = 1e-7
        before, after = path.position(t - eps), path.position(t + eps)
        speed = np.abs(path.velocity(t))
        assert np.all(np.abs(after - before) <= 2.0 * eps * speed * 1.001 + 1e-12)
        # one-sided finite differences on each side agree (C1)
        v_left = (path.position(t) - path.position(t - eps)) / eps
        v_right = (path.position(t + eps) - path.position(t)) / eps
        np.testing.assert_allclose(v_left, v_right, atol=1e-4)


def test_pieces_are_bernstein_cubics() -> None:
    swing = SwingTrajectory(START, TARGET, DURATION)
    path = swing.path
    for j, (t0, dur) in enumerate(zip(path.times[:-1], path.durations, strict=True)):
        for s in np.linspace(0.0, 1.0, 7):
            np.testing.assert_allclose(path.position(t0 + s * dur),
                                       _bernstein(path.control_points[j], s), atol=1e-14)


def test_junctions_are_c0_c1() -> None:
    _check_junctions(SwingTrajectory(START, TARGET, DURATION).path)


def test_velocity_is_the_derivative_of_position() -> None:
    swing = SwingTrajectory(START, TARGET, DURATION)
    h = 1e-6
    for t in np.linspace(0.003, DURATION - 0.003, 37):
        fd = (swing.pose(t + h) - swing.pose(t - h)) / (2 * h)
        np.testing.assert_allclose(swing.velocity(t), fd, atol=1e-6)


def test_rest_at_lift_off_and_touchdown_and_shape() -> None:
    cfg = SwingConfig(step_height=0.025)
    swing = SwingTrajectory(START, TARGET, DURATION, cfg)
    np.testing.assert_allclose(swing.pose(0.0), START, atol=1e-15)
    np.testing.assert_allclose(swing.pose(DURATION), TARGET, atol=1e-15)
    h = 1e-6
    np.testing.assert_allclose((swing.pose(h) - swing.pose(0.0)) / h, 0.0, atol=1e-4)
    np.testing.assert_allclose((swing.pose(DURATION) - swing.pose(DURATION - h)) / h, 0.0,
                               atol=1e-4)
    # first control point repeats P0 and the last repeats P3 (thesis 4.4)
    ctrl = swing.path.control_points
    np.testing.assert_allclose(ctrl[0, 1], ctrl[0, 0], atol=1e-15)
    np.testing.assert_allclose(ctrl[-1, 2], ctrl[-1, 3], atol=1e-15)
    # horizontal motion (x, y, roll, pitch, yaw) is over at 90 % of the step
    for t in np.linspace(0.9 * DURATION, DURATION, 6):
        np.testing.assert_allclose(swing.pose(t)[[0, 1, 3, 4, 5]], TARGET[[0, 1, 3, 4, 5]],
                                   atol=1e-15)
    assert np.abs(swing.velocity(0.85 * DURATION)[[0, 1, 5]]).max() > 0.0
    # apex: the configured height at the configured time, never below the ground
    times = np.linspace(0.0, DURATION, 501)
    z = np.array([swing.pose(t)[2] for t in times])
    assert z.max() == pytest.approx(0.025, abs=1e-9)
    assert times[z.argmax()] == pytest.approx(cfg.apex_fraction * DURATION, abs=1e-3)
    assert z.min() >= -1e-15


@pytest.mark.parametrize("fraction", [0.2, 0.6, 0.95])
def test_retarget_keeps_position_and_velocity(fraction) -> None:
    swing = SwingTrajectory(START, TARGET, DURATION)
    t_r = fraction * DURATION
    p_before, v_before = swing.pose(t_r), swing.velocity(t_r)
    new_target = np.array([0.03, 0.15, 0.0, 0.0, 0.0, 0.1])
    swing.retarget(t_r, new_target)
    np.testing.assert_allclose(swing.pose(t_r), p_before, atol=1e-15)
    np.testing.assert_allclose(swing.velocity(t_r), v_before, atol=1e-12)
    _check_junctions_after(swing.path)
    np.testing.assert_allclose(swing.pose(DURATION), new_target, atol=1e-15)
    np.testing.assert_array_equal(swing.velocity(DURATION), 0.0)
    h = 1e-8
    np.testing.assert_allclose((swing.pose(DURATION) - swing.pose(DURATION - h)) / h, 0.0,
                               atol=1e-4)


def _check_junctions_after(path: BezierPath) -> None:
    ctrl, dur = path.control_points, path.durations
    for j in range(len(dur) - 1):
        np.testing.assert_allclose(ctrl[j, 3], ctrl[j + 1, 0], atol=1e-15)
        np.testing.assert_allclose((ctrl[j, 3] - ctrl[j, 2]) / dur[j],
                                   (ctrl[j + 1, 1] - ctrl[j + 1, 0]) / dur[j + 1],
                                   rtol=1e-12, atol=1e-12)


def test_retarget_to_same_target_changes_nothing() -> None:
    swing = SwingTrajectory(START, TARGET, DURATION)
    reference = SwingTrajectory(START, TARGET, DURATION)
    swing.retarget(0.07, TARGET)
    for t in np.linspace(0.07, DURATION, 41):
        np.testing.assert_allclose(swing.pose(t), reference.pose(t), atol=1e-15)


def test_retarget_mid_swing_junctions_numerically() -> None:
    swing = SwingTrajectory(START, TARGET, DURATION)
    t_r = 0.4 * DURATION
    old = swing.path
    swing.retarget(t_r, np.array([0.06, 0.09, 0.0, 0.0, 0.0, 0.3]))
    # the trajectory actually followed: old path before t_r, new path after
    eps = 1e-7
    jump = swing.pose(t_r + eps) - old.position(t_r - eps)
    np.testing.assert_allclose(jump, 2 * eps * swing.velocity(t_r), atol=1e-11)
    v_left = (old.position(t_r) - old.position(t_r - eps)) / eps
    v_right = (swing.pose(t_r + eps) - swing.pose(t_r)) / eps
    np.testing.assert_allclose(v_left, v_right, atol=1e-4)
    if len(swing.path.durations) > 1:
        _check_junctions(swing.path)


def test_retarget_after_touchdown_is_ignored() -> None:
    swing = SwingTrajectory(START, TARGET, DURATION)
    swing.retarget(DURATION, np.zeros(6))
    np.testing.assert_allclose(swing.pose(DURATION), TARGET)


def test_pose_matrix_matches_the_model_convention() -> None:
    from naogait.model.transforms import matrix_from_rpy
    from naogait.walk.swing import pose_matrix

    m = pose_matrix(0.1, -0.2, 0.03, 0.05, -0.1, 0.7)
    np.testing.assert_allclose(m[:3, :3], matrix_from_rpy(0.05, -0.1, 0.7), atol=1e-15)
    np.testing.assert_array_equal(m[:3, 3], [0.1, -0.2, 0.03])
    np.testing.assert_array_equal(m[3], [0.0, 0.0, 0.0, 1.0])


def test_lateral_lead_runs_only_the_lateral_coordinate_ahead() -> None:
    lead = 0.02
    led = SwingTrajectory(START, TARGET, DURATION, SwingConfig(lateral_lead=lead))
    plain = SwingTrajectory(START, TARGET, DURATION)  # the same curve without the lead
    for t in np.linspace(0.0, DURATION, 51):
        ahead = min(t + lead, DURATION)
        pose, reference = led.pose(t), plain.pose(t)
        assert pose[1] == plain.pose(ahead)[1]
        np.testing.assert_array_equal(np.delete(pose, 1), np.delete(reference, 1))
        assert led.velocity(t)[1] == plain.velocity(ahead)[1]
        np.testing.assert_array_equal(led.pose_matrix(t)[:3, 3], pose[:3])
    # the lateral motion is done ``lead`` sooner; the rest of the pose is not
    t_h = SwingConfig().horizontal_end_fraction * DURATION
    assert led.pose(t_h - lead)[1] == TARGET[1]
    assert plain.pose(t_h - lead)[1] != TARGET[1]
    assert led.pose(t_h - lead)[0] != TARGET[0]
    np.testing.assert_array_equal(led.pose(DURATION), TARGET)
    # at lift-off the reference starts a little along the lateral cubic, which leaves at rest
    jump = led.pose(0.0)[1] - START[1]
    assert 0.0 < jump < 0.05 * (TARGET[1] - START[1])


def test_lateral_lead_follows_a_retarget() -> None:
    lead = 0.02
    led = SwingTrajectory(START, TARGET, DURATION, SwingConfig(lateral_lead=lead))
    plain = SwingTrajectory(START, TARGET, DURATION)
    moved = TARGET + np.array([0.01, -0.03, 0.0, 0.0, 0.0, 0.0])
    for swing in (led, plain):
        swing.retarget(0.1, moved)
    for t in np.linspace(0.1, DURATION, 16):
        assert led.pose(t)[1] == plain.pose(min(t + lead, DURATION))[1]
    np.testing.assert_array_equal(led.pose(DURATION), moved)


@pytest.mark.parametrize("lead", [-0.01, float("nan"), float("inf"), "0.02", None])
def test_lateral_lead_must_be_a_finite_time(lead: object) -> None:
    with pytest.raises(InvalidInput, match="lateral_lead"):
        SwingConfig(lateral_lead=lead)  # type: ignore[arg-type]
