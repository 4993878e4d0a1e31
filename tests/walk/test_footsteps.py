"""Footstep planner (thesis 4.3): alternation, strides, leading foot, start/stop, region."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from walk_geometry import rectangles_overlap, sole_corners

from naogait.errors import InvalidCommand, InvalidInput
from naogait.walk import (
    CommandLimits,
    Footstep,
    FootstepPlanner,
    GroundPose,
    WalkCommand,
    clip_command,
)
from naogait.walk.reach import swing_hip

PERIOD = 0.01


def _run(planner: FootstepPlanner, segments, walks: list | None = None) -> list[Footstep]:
    """Plan steps: ``segments`` is a list of (command or None, number of steps).

    ``walks``, if given, receives the steps split into walks (standing in between).
    """
    steps: list[Footstep] = []
    current: list[Footstep] = []
    for command, count in segments:
        planner.set_command(command)
        for _ in range(count):
            step = planner.plan_real()
            if step is None:
                if current and walks is not None:
                    walks.append(current)
                current = []
                break
            steps.append(step)
            current.append(step)
            if step.final:
                if walks is not None:
                    walks.append(current)
                current = []
    if current and walks is not None:
        walks.append(current)
    return steps


def _check_step(model, limits, step: Footstep) -> None:
    """Independent checks of one footstep: reach and no sole overlap."""
    rel = step.support.relative(step.target)
    sign = 1.0 if step.swing_side == "left" else -1.0
    hx, hy = swing_hip(limits, sign, rel.yaw)
    assert math.hypot(rel.x - hx, rel.y - hy) <= limits.reach_radius + 1e-9
    support = sole_corners(model, step.support_side, 0.0, 0.0, 0.0)
    swing = sole_corners(model, step.swing_side, rel.x, rel.y, rel.yaw)
    assert not rectangles_overlap(support, swing), (step.swing_side, rel)
    # the support foot of every step is the foot that did not swing
    assert step.support_side != step.swing_side


def test_forward_walk_alternates_and_strides(limits, footstep_config) -> None:
    planner = FootstepPlanner(limits, footstep_config, PERIOD)
    steps = _run(planner, [(WalkCommand(0.1, 0.0, 0.0), 10)])
    sides = [s.swing_side for s in steps]
    assert sides == ["left", "right"] * 5
    stride = 0.1 * planner.step_time
    dx = [s.stride[0] for s in steps]
    # ramps up by at most max_stride_change_x, then holds v * T
    assert dx[0] == pytest.approx(min(stride, footstep_config.max_stride_change_x))
    assert dx[-1] == pytest.approx(stride)
    # in steady state the swing foot lands one stride ahead of the support foot
    rel = steps[-1].support.relative(steps[-1].target)
    assert rel.x == pytest.approx(stride)
    assert abs(rel.y) == pytest.approx(limits.nominal_width)
    # odometry advances one stride per step
    assert (steps[-1].odometry_after.x - steps[-2].odometry_after.x) == pytest.approx(stride)


@pytest.mark.parametrize("vy", [0.08, -0.08])
def test_sideways_is_led_by_the_foot_on_that_side(limits, footstep_config, vy) -> None:
    planner = FootstepPlanner(limits, footstep_config, PERIOD)
    steps = _run(planner, [(WalkCommand(0.0, vy, 0.0), 12)])
    lead = "left" if vy > 0 else "right"
    assert steps[0].swing_side == lead
    stride = vy * planner.step_time
    last_two = steps[-2:]
    for step in last_two:
        rel = step.support.relative(step.target)
        if step.swing_side == lead:  # opens the stance by two strides
            assert abs(rel.y) == pytest.approx(limits.nominal_width + 2 * abs(stride))
        else:  # closes it back to the nominal width
            assert abs(rel.y) == pytest.approx(limits.nominal_width)
    # average speed: the odometry moves one stride per step
    avg = (steps[-1].odometry_after.y - steps[-3].odometry_after.y) / 2
    assert avg == pytest.approx(stride)


def test_turning_in_place(limits, footstep_config) -> None:
    planner = FootstepPlanner(limits, footstep_config, PERIOD)
    steps = _run(planner, [(WalkCommand(0.0, 0.0, 0.4), 20)])
    assert steps[0].swing_side == "left"  # counter-clockwise: the left foot leads
    odo = [s.odometry_after for s in steps]
    assert all(math.hypot(o.x, o.y) < 1e-9 for o in odo)  # rotates about the start point
    turn = 0.4 * planner.step_time
    assert (odo[-1].yaw - odo[-3].yaw) / 2 == pytest.approx(turn)
    for step in steps:  # the leading foot turns out, the other one closes parallel
        rel = step.support.relative(step.target)
        expected = 2 * step.stride[2] if step.swing_side == "left" else 0.0
        assert rel.yaw == pytest.approx(expected)


def test_start_from_and_stop_to_standing(limits, footstep_config) -> None:
    planner = FootstepPlanner(limits, footstep_config, PERIOD)
    assert planner.plan_real() is None  # no command: keeps standing
    steps = _run(planner, [(WalkCommand(0.15, 0.05, 0.2), 12), (None, 20)])
    assert steps[-1].final and not any(s.final for s in steps[:-1])
    assert steps[-1].stride == (0.0, 0.0, 0.0)
    assert planner.plan_real() is None
    state = planner.state
    rel = state.right.relative(state.left)  # feet side by side at the nominal width
    assert (rel.x, rel.y, rel.yaw) == pytest.approx((0.0, limits.nominal_width, 0.0), abs=1e-12)
    mid = GroundPose(0.5 * (state.left.x + state.right.x), 0.5 * (state.left.y + state.right.y),
                     state.left.yaw)
    odo = state.odometry
    assert (odo.x, odo.y) == pytest.approx((mid.x, mid.y), abs=1e-12)


def test_zero_command_walks_on_the_spot(limits, footstep_config) -> None:
    planner = FootstepPlanner(limits, footstep_config, PERIOD)
    steps = _run(planner, [(WalkCommand(0.0, 0.0, 0.0), 6)])
    assert len(steps) == 6 and not any(s.final for s in steps)
    for step in steps:
        assert step.target == step.start  # lifts and puts the foot back in place


def test_artificial_steps_repeat_the_command(limits, footstep_config) -> None:
    planner = FootstepPlanner(limits, footstep_config, PERIOD)
    planner.set_command(WalkCommand(0.1, 0.0, 0.2))
    planner.plan_real()
    planner.plan_real()
    artificial = planner.artificial(4)
    real = _run(planner, [(WalkCommand(0.1, 0.0, 0.2), 4)])
    assert all(a.artificial for a in artificial)
    for a, r in zip(artificial, real, strict=True):
        assert a.target == r.target and a.stride == r.stride
    # a stop command makes the preview end with the feet together
    planner.set_command(None)
    preview = planner.artificial(10)
    assert preview[-1].final and len(preview) < 10


def test_command_clipping_ellipsoid() -> None:
    limits = CommandLimits(forward=0.2, backward=0.1, sideways=0.1, turn=0.5)
    cmd, clipped = clip_command(0.1, 0.02, 0.1, limits)
    assert not clipped and cmd.as_tuple() == (0.1, 0.02, 0.1)
    cmd, clipped = clip_command(1.0, 0.0, 0.0, limits)
    assert clipped and cmd.as_tuple() == pytest.approx((0.2, 0.0, 0.0))
    cmd, clipped = clip_command(-1.0, 1.0, 1.0, limits)
    e = (cmd.vx / 0.1) ** 2 + (cmd.vy / 0.1) ** 2 + (cmd.vtheta / 0.5) ** 2
    assert clipped and e == pytest.approx(1.0)
    # direction kept
    assert np.cross([-1.0, 1.0, 1.0], cmd.as_tuple()) == pytest.approx(np.zeros(3), abs=1e-12)


@pytest.mark.parametrize(("args", "match"), [
    ((float("nan"), 0.0, 0.0), "vx must be finite"),
    ((0.0, float("inf"), 0.0), "vy must be finite"),
    ((0.0, 0.0, "fast"), "vtheta must be a finite number"),
])  # fmt: skip
def test_bad_command_raises(args, match) -> None:
    with pytest.raises(InvalidCommand, match=match):
        clip_command(*args, CommandLimits())


_command = st.tuples(st.floats(-0.12, 0.22), st.floats(-0.12, 0.12), st.floats(-0.6, 0.6))
_segment = st.tuples(st.one_of(st.none(), _command), st.integers(1, 8))


@settings(max_examples=60, deadline=None)
@given(st.lists(_segment, min_size=1, max_size=6))
def test_property_footsteps_feasible_and_rate_limited(model, limits, footstep_config,
                                                      segments) -> None:
    cmd_limits = CommandLimits()
    planner = FootstepPlanner(limits, footstep_config, PERIOD)
    plan = []
    for command, count in segments:
        plan.append((None if command is None else clip_command(*command, cmd_limits)[0], count))
    walks: list[list[Footstep]] = []
    steps = _run(planner, plan, walks)
    max_change = (footstep_config.max_stride_change_x, footstep_config.max_stride_change_y,
                  footstep_config.max_stride_change_yaw)
    previous = (0.0, 0.0, 0.0)
    for step in steps:
        _check_step(model, limits, step)
        for a, b, m in zip(step.stride, previous, max_change, strict=True):
            assert abs(a - b) <= m + 1e-12
        previous = step.stride
    for walk in walks:  # feet alternate within a walk; only its last step may be final
        for a, b in itertools.pairwise(walk):
            assert a.swing_side != b.swing_side
        assert not any(s.final for s in walk[:-1])
    for step in planner.artificial(6):
        _check_step(model, limits, step)


def test_targets_outside_reach_are_clipped_keeping_yaw(model, footstep_config) -> None:
    from dataclasses import replace

    from naogait.walk import FootstepLimits

    cfg = replace(footstep_config, reach_fraction=0.12, max_stride_change_x=0.05)
    small = FootstepLimits.from_model(model, cfg.reach_fraction, cfg.collision_clearance)
    planner = FootstepPlanner(small, cfg, PERIOD)
    steps = _run(planner, [(WalkCommand(0.2, 0.0, 0.3), 8)])
    clipped = [s for s in steps if s.clipped]
    assert clipped
    for step in steps:
        _check_step(model, small, step)
    for step in clipped:  # yaw as planned, position moved; odometry follows the placed foot
        rel = step.support.relative(step.target)
        expected_yaw = 2 * step.stride[2] if step.swing_side == "left" else 0.0
        assert rel.yaw == pytest.approx(expected_yaw)
        sign = 1.0 if step.swing_side == "left" else -1.0
        back = step.odometry_after @ GroundPose(0.0, sign * small.hip_half_width, 0.0)
        assert (back.x, back.y) == pytest.approx((step.target.x, step.target.y), abs=1e-12)


@pytest.mark.parametrize("command", [WalkCommand(0.1, 0.0, 0.0), WalkCommand(0.0, 0.04, 0.0),
                                     WalkCommand(0.0, 0.0, 0.3), WalkCommand(0.0, 0.0, -0.2)])
@pytest.mark.parametrize("rate", [0.08, -0.08])
def test_turn_correction_is_tracked_apart_from_the_command(model, limits, footstep_config,
                                                           command, rate) -> None:
    # second method: the same command planned with the correction folded into the turn rate
    # gives the same feet; the yaw it adds is what the planner accounts for in turn_added
    corrected = FootstepPlanner(limits, footstep_config, PERIOD)
    corrected.set_turn_correction(rate)
    steps = _run(corrected, [(command, 20), (None, 6)])
    assert steps[-1].final
    plain = _run(FootstepPlanner(limits, footstep_config, PERIOD), [(command, 20), (None, 6)])
    for step, ref in zip(steps, plain, strict=False):
        _check_step(model, limits, step)
        # without the correction the plan's yaw is the corrected plan's less what it added
        assert step.odometry_after.yaw - step.turn_after == pytest.approx(
            ref.odometry_after.yaw, abs=1e-9)
        assert step.turn_after - step.turn_before == pytest.approx(
            step.odometry_after.yaw - step.odometry_before.yaw
            - (ref.odometry_after.yaw - ref.odometry_before.yaw), abs=1e-9)
    # over whole strides it turns at the requested rate (every other step opens the turn)
    strides = 20 // 2
    turn = steps[2 * strides - 1].turn_after
    assert turn == pytest.approx(rate * 2 * strides * corrected.step_time, rel=0.3, abs=0.02)


def test_turn_correction_rejects_nan(limits, footstep_config) -> None:
    planner = FootstepPlanner(limits, footstep_config, PERIOD)
    with pytest.raises(InvalidInput, match="turn correction"):
        planner.set_turn_correction(float("nan"))
    assert planner.turn_correction == 0.0
