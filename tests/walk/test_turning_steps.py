"""Fast turning steps: the soles stay apart, the limits hold, the yaw limit is the legs' reach.

The planner's turning opening (twice the stride's yaw) lands beside the support foot and is
moved out of the collision wedge by the footstep region. Checked here against geometry and
kinematics written independently of :mod:`naogait.walk.reach` and
:mod:`naogait.walk.speed_limits`: the soles' rectangles never overlap (a brute force:
every pair of edges tested for a crossing and every corner for containment, not the
separating-axis test of ``walk_geometry``), and the derived largest footstep yaw is where
the IK's angles, checked by the model's full forward kinematics, stop meeting the
HipYawPitch's velocity limit over the swing's yaw cubic.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from naogait.engine.config import ENGINE_SWING
from naogait.errors import InvalidInput
from naogait.model.ik import LegIK
from naogait.model.joints import JOINT_INDEX, JOINT_NAMES
from naogait.model.nao import NaoModel
from naogait.model.postures import WALKING_COM_HEIGHT, WALKING_UPPER_BODY
from naogait.walk import FootstepConfig, FootstepPlanner
from naogait.walk.command import WalkCommand, command_step_ticks
from naogait.walk.reach import FootstepLimits
from naogait.walk.speed_limits import (
    step_yaw_limit,
    stride_limits,
    touchdown_target,
    turn_rate_limit,
)
from naogait.walk.swing import pose_matrix

PERIOD = 0.01


@pytest.fixture(scope="module")
def model() -> NaoModel:
    return NaoModel.default()


@pytest.fixture(scope="module")
def limits(model) -> FootstepLimits:
    cfg = FootstepConfig()
    return FootstepLimits.from_model(model, cfg.reach_fraction, cfg.collision_clearance)


def _sole(model: NaoModel, side: str, pose) -> list[tuple[float, float]]:
    """The sole rectangle of ``side`` at ``pose = (x, y, yaw)``, corners in order."""
    x0, x1, y0, y1 = model.foot.sole_rectangle(side)
    c, s = math.cos(pose[2]), math.sin(pose[2])
    return [(pose[0] + c * u - s * v, pose[1] + s * u + c * v)
            for u, v in ((x0, y0), (x1, y0), (x1, y1), (x0, y1))]


def _cross(o, a, b) -> float:
    """Twice the signed area of ``(o, a, b)`` [m^2]; 0 within rounding (collinear points)."""
    value = (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
    return 0.0 if abs(value) < 1e-12 else value


def _inside(p, poly) -> bool:
    signs = [_cross(poly[i], poly[(i + 1) % 4], p) for i in range(4)]
    return all(v > 0.0 for v in signs) or all(v < 0.0 for v in signs)


def _overlap(a, b) -> bool:
    """Two rectangles share area: two edges cross or a corner lies inside the other."""
    for i, j in itertools.product(range(4), range(4)):
        p, q, r, s = a[i], a[(i + 1) % 4], b[j], b[(j + 1) % 4]
        if (_cross(p, q, r) * _cross(p, q, s) < 0.0 and _cross(r, s, p) * _cross(r, s, q) < 0.0):
            return True
    return any(_inside(p, b) for p in a) or any(_inside(p, a) for p in b)


def test_the_brute_force_sees_overlaps() -> None:
    square = [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)]
    assert _overlap(square, [(0.5, 0.5), (1.5, 0.5), (1.5, 1.5), (0.5, 1.5)])
    assert _overlap(square, [(0.2, 0.2), (0.4, 0.2), (0.4, 0.4), (0.2, 0.4)])  # inside
    assert _overlap(square, [(0.5, -1.0), (0.6, -1.0), (0.6, 2.0), (0.5, 2.0)])  # a cross
    assert not _overlap(square, [(1.1, 0.0), (2.0, 0.0), (2.0, 1.0), (1.1, 1.0)])
    assert not _overlap(square, [(1.5, 0.0), (2.0, 0.0), (2.0, 1.0), (1.5, 1.0)])  # in line


def _walk(model, limits, command, steps=40):
    planner = FootstepPlanner(limits, FootstepConfig(), PERIOD)
    planner.set_command(WalkCommand(*command))
    out = []
    for _ in range(steps):
        step = planner.plan_real()
        assert step is not None
        out.append(step)
    return out


@pytest.mark.parametrize("command", [(0.0, 0.0, 1.76), (0.0, 0.0, -1.76), (0.0, 0.0, 1.5),
                                     (0.0, 0.0, 1.2), (0.0, 0.0, -1.2), (0.0, 0.0, 1.0),
                                     (0.15, 0.05, 0.3), (0.1, -0.08, -0.3),
                                     (0.1, 0.05, 1.5), (-0.1, -0.05, -1.5), (0.2, 0.0, 0.0)])
def test_planned_turning_steps_keep_the_soles_apart(model, limits, command) -> None:
    turned = 0.0
    duration = _step_time(command[2])
    for step in _walk(model, limits, command):
        assert step.duration_ticks * PERIOD == pytest.approx(duration)
        support = _sole(model, step.support_side, step.support)
        landing = _sole(model, step.swing_side, step.target)
        assert not _overlap(support, landing), (command, step.target, step.support)
        rel = math.remainder(step.target.yaw - step.support.yaw, math.tau)
        turned = max(turned, abs(rel))
        assert abs(rel) <= 2 * abs(command[2]) * duration + 1e-9  # the opening, at most
    if abs(command[2]) >= 1.5:  # the opening reached twice the stride's yaw, clear of the sole
        assert turned == pytest.approx(2 * abs(command[2]) * duration, abs=1e-9)
    if abs(command[2]) <= 1.2:  # within the derived turning limit: within the footstep yaw
        assert turned <= FootstepConfig().max_step_yaw + 1e-9


def _step_time(rate: float) -> float:
    """The step of a turn at ``rate`` [s], written out: 0.25 s, or ``|rate| / 5`` beyond."""
    return max(0.25, round(abs(rate) / 5.0 / PERIOD) * PERIOD)


def test_a_fast_turn_takes_longer_steps_at_its_rate() -> None:
    cfg = FootstepConfig()
    assert cfg.max_turn_acceleration == 5.0  # the rule _step_time writes out
    for rate in (0.0, 0.5, -1.0, 1.25, 1.3, -1.5, 1.76, 2.0, 10.0):
        ticks = command_step_ticks(rate, 25, PERIOD, cfg.max_turn_acceleration,
                                   cfg.max_step_duration)  # fmt: skip
        want = min(_step_time(rate), cfg.max_step_duration)
        assert ticks * PERIOD == pytest.approx(want), rate
    assert command_step_ticks(1.5, 25, PERIOD, 5.0, 1.0) == 30


def test_the_slowdown_keeps_the_step_of_the_command(limits) -> None:
    planner = FootstepPlanner(limits, FootstepConfig(), PERIOD)
    fast = WalkCommand(0.0, 0.0, 1.5)
    planner.set_command(fast, speed_scale=0.3)
    strides = []
    for _ in range(30):
        step = planner.plan_real()
        assert step.duration_ticks == 30  # the unscaled command's step
        strides.append(step.stride[2])
    # the stride ramps (0.06 rad a step) to the scaled rate over that step
    assert strides[-1] == pytest.approx(0.3 * 1.5 * 0.30)
    planner.set_command(fast, speed_scale=1.0)  # the same command, the slowdown over
    assert planner.command == fast and planner.step_ticks == 30
    planner.set_command(fast, speed_scale=0.5)
    assert planner.command == WalkCommand(0.0, 0.0, 0.75) and planner.step_ticks == 30
    planner.set_command(WalkCommand(0.0, 0.0, 0.45))
    assert planner.plan_real().duration_ticks == 25  # the same speed, asked for: the gait's


def test_a_bad_speed_scale_is_refused(limits) -> None:
    planner = FootstepPlanner(limits, FootstepConfig(), PERIOD)
    for bad in (math.nan, math.inf, -0.1, 1.5, "1"):
        with pytest.raises(InvalidInput, match="speed_scale"):
            planner.set_command(WalkCommand(0.1, 0.0, 0.0), speed_scale=bad)
    assert planner.command is None  # nothing taken from a refused call


def test_the_derived_turning_rate_opens_the_largest_walked_opening(model, limits) -> None:
    cfg = FootstepConfig()
    fraction = ENGINE_SWING.horizontal_end_fraction
    rate, why = turn_rate_limit(model, cfg, WALKING_COM_HEIGHT, PERIOD, fraction)
    assert why == "opening"
    # 2 w T(w) = max_turn_opening: 0.9 rad on the 0.30 s step of 1.5 rad/s
    assert 2 * rate * _step_time(rate) == pytest.approx(cfg.max_turn_opening, abs=1e-3)
    assert rate == pytest.approx(1.5, abs=1e-3) and _step_time(rate) == pytest.approx(0.30)
    assert 2 * (rate + 2e-3) * _step_time(rate + 2e-3) > cfg.max_turn_opening
    assert _follows(model, limits, 2 * rate * _step_time(rate), _step_time(rate))  # reached


def test_without_the_opening_bound_the_legs_bound_the_turn(model, limits) -> None:
    cfg = FootstepConfig(max_turn_opening=3.0)
    fraction = ENGINE_SWING.horizontal_end_fraction
    rate, why = turn_rate_limit(model, cfg, WALKING_COM_HEIGHT, PERIOD, fraction)
    assert why == "joint speed"
    assert rate > cfg.max_step_yaw / 2 / 0.25  # beyond what the gait's own step allows
    inside, beyond = rate - 2e-3, rate + 2e-3
    assert _step_time(inside) > 0.25  # a longer step than the gait's
    # the opening step turns outward (the closing one only back to parallel)
    assert _follows(model, limits, 2 * inside * _step_time(inside), _step_time(inside))
    assert not _follows(model, limits, 2 * beyond * _step_time(beyond), _step_time(beyond))


def test_a_non_positive_turn_acceleration_or_opening_is_refused() -> None:
    for name in ("max_turn_acceleration", "max_turn_opening"):
        for bad in (0.0, -1.0, math.nan, math.inf):
            with pytest.raises(InvalidInput, match=name):
                FootstepConfig(**{name: bad})


def _hip_yaw_by_fk(model, target) -> float | None:
    """The IK's HipYawPitch for the touchdown pose, if the full FK confirms the pose."""
    x, y, yaw = target
    ik = LegIK(model, upper_body=WALKING_UPPER_BODY)
    com = np.array([0.5 * x, 0.5 * y, WALKING_COM_HEIGHT])
    q = ik.solve("right", com, pose_matrix(x, y, 0.0, 0.0, 0.0, yaw)).q_vector
    lower, upper = model.joint_limits()
    if not (np.all(q >= lower - 1e-9) and np.all(q <= upper + 1e-9)):
        return None
    fk = model.forward_kinematics(dict(zip(JOINT_NAMES, q, strict=True)), support="right")
    sole = fk.sole["left"]
    if not (np.linalg.norm(fk.com - com) < 1e-4 and np.linalg.norm(sole[:2, 3] - [x, y]) < 1e-4
            and abs(math.remainder(math.atan2(sole[1, 0], sole[0, 0]) - yaw, math.tau)) < 1e-4
            and abs(sole[2, 2] - 1.0) < 1e-8):  # fmt: skip
        return None
    return float(q[JOINT_INDEX["LHipYawPitch"]])


def _follows(model, limits, yaw, duration) -> bool:
    """The turned step is reached and the HipYawPitch's cubic peak is within its limit."""
    w = limits.hip_half_width
    q1 = _hip_yaw_by_fk(model, touchdown_target("turn", 0.5 * yaw, w, limits))
    q0 = _hip_yaw_by_fk(model, (0.0, 2.0 * w, 0.0))
    if q1 is None or q0 is None:
        return False
    peak = 1.5 * abs(q1 - q0) / (ENGINE_SWING.horizontal_end_fraction * duration)
    return peak <= model.joints["LHipYawPitch"].max_velocity


def test_the_largest_step_yaw_is_what_the_legs_follow(model, limits) -> None:
    cfg = FootstepConfig()
    edge, why = step_yaw_limit(model, cfg, WALKING_COM_HEIGHT,
                               horizontal_end_fraction=ENGINE_SWING.horizontal_end_fraction)
    assert why == "joint speed"
    # the default lies within what the legs allow (it is the servo's, below it)
    assert cfg.max_step_yaw <= edge
    for sign in (1.0, -1.0):
        assert _follows(model, limits, sign * (edge - 1e-3), cfg.min_step_duration)
    assert not (_follows(model, limits, edge + 1e-3, cfg.min_step_duration)
                and _follows(model, limits, -(edge + 1e-3), cfg.min_step_duration))


def test_the_turning_limit_is_the_largest_step_yaw(model) -> None:
    cfg = FootstepConfig()
    strides = stride_limits(model, cfg, WALKING_COM_HEIGHT,
                            horizontal_end_fraction=ENGINE_SWING.horizontal_end_fraction)
    assert strides.turn == pytest.approx(cfg.max_step_yaw / 2, abs=1e-4)
    assert strides.bounds["turn"] == "yaw"
    # the turning opening at that yaw was moved out of the wedge, off the planner's circle
    limits = FootstepLimits.from_model(model, cfg.reach_fraction, cfg.collision_clearance)
    w = limits.hip_half_width
    x, y, a = touchdown_target("turn", strides.turn, w, limits)
    assert math.hypot(x + w * math.sin(a), y - w - w * math.cos(a)) > 0.01
    assert not _overlap(_sole(model, "right", (0.0, 0.0, 0.0)), _sole(model, "left", (x, y, a)))
