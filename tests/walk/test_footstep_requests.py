"""Explicit footsteps: parsing, clipping to the footstep region (reported), planning."""

from __future__ import annotations

import math

import pytest

from naogait.errors import InvalidInput
from naogait.walk import FootstepConfig, FootstepPlanner, PlanState
from naogait.walk.footstep_requests import FootstepRequest, clip_footsteps
from naogait.walk.footsteps import plan_closing_step, plan_explicit_step
from naogait.walk.ground import GroundPose
from naogait.walk.reach import is_feasible

PERIOD = 0.01


@pytest.mark.parametrize("item", [
    FootstepRequest("left", 0.03, 0.1, 0.1, 0.3),
    {"side": "left", "x": 0.03, "y": 0.1, "yaw": 0.1, "duration": 0.3},
    ("left", 0.03, 0.1, 0.1, 0.3),
    ["left", 0.03, 0.1, 0.1, 0.3],
])  # fmt: skip
def test_a_footstep_parses_from_its_three_forms(item) -> None:
    assert FootstepRequest.parse(item) == FootstepRequest("left", 0.03, 0.1, 0.1, 0.3)


def test_yaw_and_duration_are_optional() -> None:
    assert FootstepRequest.parse(("right", 0.0, -0.1)) == FootstepRequest("right", 0.0, -0.1)
    assert FootstepRequest.parse({"side": "right", "x": 0, "y": -0.1}).duration is None


@pytest.mark.parametrize(("item", "match"), [
    (("middle", 0.0, 0.1), "side must be 'left' or 'right'"),
    (("left", math.nan, 0.1), r"footstep 0: x must be finite \[m\]"),
    (("left", 0.0, math.inf), r"y must be finite \[m\]"),
    (("left", 0.0, 0.1, -math.inf), r"yaw must be finite \[rad\]"),
    (("left", 0.0, 0.1, 0.0, 0.0), "duration must be positive"),
    (("left", 0.0, 0.1, 0.0, math.nan), "duration must be finite"),
    (("left", "far", 0.1), "x must be a finite number"),
    (("left", True, 0.1), "x must be a finite number"),
    ({"side": "left", "x": 0.0}, r"lacks \['y'\]"),
    ({"side": "left", "x": 0.0, "y": 0.1, "z": 0.0}, "unknown keys"),
    ("left", "must be"),
    (("left", 0.0), "must be"),
])  # fmt: skip
def test_malformed_footsteps_are_refused_by_name(item, match) -> None:
    with pytest.raises(InvalidInput, match=match):
        FootstepRequest.parse(item)


def test_the_sides_must_alternate(limits) -> None:
    with pytest.raises(InvalidInput, match="footsteps 1 and 2 both swing the right foot"):
        clip_footsteps([("left", 0.0, 0.1), ("right", 0.0, -0.1), ("right", 0.0, -0.1)],
                       limits, FootstepConfig(), PERIOD)
    with pytest.raises(InvalidInput, match="at least one footstep"):
        clip_footsteps([], limits, FootstepConfig(), PERIOD)
    with pytest.raises(InvalidInput, match="sequence of footsteps"):
        clip_footsteps("left", limits, FootstepConfig(), PERIOD)


def test_feasible_footsteps_pass_unchanged(limits) -> None:
    steps = [("left", 0.03, 0.1, 0.1), ("right", 0.02, -0.1, -0.05, 0.4)]
    plan = clip_footsteps(steps, limits, FootstepConfig(), PERIOD)
    assert plan.clipped == () and plan.report() == []
    for step, (side, x, y, yaw, *duration) in zip(plan.steps, steps, strict=True):
        assert step.planned == FootstepRequest(side, x, y, yaw, duration[0] if duration
                                               else 0.25)  # fmt: skip
    assert [s.duration_ticks for s in plan.steps] == [25, 40]


def test_clipping_is_reported_and_lands_inside_the_region(limits) -> None:
    cfg = FootstepConfig()
    plan = clip_footsteps([("left", 0.30, 0.1, 0.0),      # beyond the reach
                           ("right", 0.0, 0.0, 0.0),      # onto the other foot
                           ("left", 0.0, 0.1, 1.2),       # yaw beyond max_step_yaw
                           ("right", 0.0, -0.1, 0.0, 5.0)],  # longer than max_step_duration
                          limits, cfg, PERIOD)  # fmt: skip
    assert plan.clipped == (0, 1, 2, 3)
    first, second, third, fourth = plan.steps
    assert first.position_clipped and not first.yaw_clipped and first.planned.x < 0.1
    assert second.position_clipped
    assert second.planned.y <= -2 * limits.inner_half_width + 1e-9  # the soles apart
    assert third.yaw_clipped and third.planned.yaw == cfg.max_step_yaw
    assert fourth.duration_clipped and fourth.planned.duration == cfg.max_step_duration
    for step in plan.steps[:3]:
        sign = 1.0 if step.side == "left" else -1.0
        assert is_feasible(limits, sign, step.planned.x, step.planned.y, step.planned.yaw)
    report = plan.report()
    assert report[0].startswith("footstep 0 (left): position (0.300, 0.100) m ->")
    assert f"yaw 1.200 rad -> {cfg.max_step_yaw:.3f} rad" in report[2]
    assert "duration 5.000 s -> 1.000 s" in report[3]
    assert plan.as_dicts()[3]["clipped"] == ["duration"]


def test_explicit_steps_land_where_asked_then_the_feet_close(limits) -> None:
    cfg = FootstepConfig()
    plan = clip_footsteps([("right", 0.02, -0.1, -0.1), ("left", 0.04, 0.11, 0.05)], limits,
                          cfg, PERIOD)
    state = PlanState.standing(GroundPose(0.3, -0.2, 0.4), limits)
    for step in plan.steps:
        support = state.foot("left" if step.side == "right" else "right")
        footstep, state = plan_explicit_step(state, step, limits)
        rel = support.relative(footstep.target)
        assert (rel.x, rel.y, rel.yaw) == pytest.approx(tuple(step.pose), abs=1e-12)
        assert footstep.odometry_after == state.odometry and not footstep.final
    closing, standing = plan_closing_step(state, limits, 25)
    assert closing.final and closing.swing_side == "right" and not standing.walking
    beside = standing.left.relative(standing.right)
    assert (beside.x, beside.y, beside.yaw) == pytest.approx((0.0, -limits.nominal_width, 0.0),
                                                             abs=1e-12)  # fmt: skip
    assert plan_closing_step(standing, limits, 25)[0] is None  # already side by side


def test_the_planner_walks_the_footsteps_then_stands(limits) -> None:
    planner = FootstepPlanner(limits, FootstepConfig(), PERIOD)
    plan = clip_footsteps([("left", 0.03, 0.1), ("right", 0.03, -0.1), ("left", 0.03, 0.1)],
                          limits, FootstepConfig(), PERIOD)
    planner.set_footsteps(plan.steps)
    preview = planner.artificial(8)
    assert [s.swing_side for s in preview] == ["left", "right", "left", "right"]
    assert preview[-1].final and all(s.artificial for s in preview)
    planner.hold(True)
    assert planner.plan_real() is None  # walking waits
    planner.hold(False)
    real = [planner.plan_real() for _ in range(5)]
    assert [s.target for s in real[:4]] == [s.target for s in preview]
    assert real[4] is None and not planner.state.walking
    assert planner.state.odometry.x == pytest.approx(0.09, abs=1e-12)
