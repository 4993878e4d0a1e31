"""WalkEngine.walk_to, set_footsteps and stop on the engine alone (the plan's odometry)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from naogait.engine import WalkConfig, WalkEngine
from naogait.errors import InvalidCommand, InvalidInput
from naogait.model import NaoModel
from naogait.walk.ground import GroundPose, wrap_angle

#: Seeds of the random targets (a fixed list).
SEEDS = (0, 1, 2, 3)


@pytest.fixture(scope="module")
def engine() -> WalkEngine:
    """One shared engine without the compliance feed-forward; each test resets it."""
    return WalkEngine(NaoModel.default(), WalkConfig(compliance=False))


def random_target(seed: int) -> tuple[float, float, float]:
    """A target within 2 m and +-pi, uniform over the disk (the benchmark's draw,
    ``naogait.sim.walk_to.random_target``, which needs the simulator installed)."""
    rng = np.random.default_rng(1000 + seed)
    r = 2.0 * math.sqrt(rng.uniform())
    a = rng.uniform(-math.pi, math.pi)
    return r * math.cos(a), r * math.sin(a), rng.uniform(-math.pi, math.pi)


def torso_pose(engine: WalkEngine) -> GroundPose:
    """The plan's torso ground pose (the odometry moved by the stance's torso offset)."""
    return GroundPose(*engine.telemetry.odometry) @ engine.path.torso_offset


def run(engine: WalkEngine, seconds: float, stop_when_done: bool = True) -> None:
    for _ in range(round(seconds / engine.period)):
        engine.tick(None)
        progress = engine.path_progress
        if stop_when_done and progress is not None and progress.status != "walking":
            return


@pytest.mark.parametrize("seed", SEEDS)
def test_the_plans_odometry_reaches_the_target(engine, seed) -> None:
    engine.reset()
    target = random_target(seed)
    engine.walk_to(*target)
    run(engine, 150.0)
    progress = engine.path_progress
    assert progress.status == "arrived", progress
    assert progress.odometry == "plan" and progress.target == pytest.approx(target)
    start = GroundPose() @ engine.path.torso_offset
    got = start.relative(torso_pose(engine))
    cfg = engine.config.path
    assert math.hypot(got.x - target[0], got.y - target[1]) <= cfg.position_tolerance
    assert abs(wrap_angle(got.yaw - target[2])) <= cfg.heading_tolerance
    assert progress.remaining_distance <= cfg.position_tolerance
    assert engine.telemetry.state == "standing" and not engine.walking
    assert engine.telemetry.path == progress
    left, right = engine.telemetry.left_sole, engine.telemetry.right_sole
    beside = GroundPose(left[0, 3], left[1, 3], math.atan2(left[1, 0], left[0, 0])).relative(
        GroundPose(right[0, 3], right[1, 3], math.atan2(right[1, 0], right[0, 0])))
    assert (beside.x, beside.y, beside.yaw) == pytest.approx(
        (0.0, -engine.limits.nominal_width, 0.0), abs=1e-9)  # the feet side by side


def test_the_target_is_in_the_frame_of_the_robot_when_asked(engine) -> None:
    engine.reset()
    engine.command(0.05, 0.0, 0.1)
    run(engine, 3.0, stop_when_done=False)
    engine.stand()
    run(engine, 3.0, stop_when_done=False)
    start = torso_pose(engine)
    engine.walk_to(0.3, 0.1, -0.5)
    run(engine, 60.0)
    assert engine.path_progress.status == "arrived"
    got = start.relative(torso_pose(engine))
    assert (got.x, got.y, got.yaw) == pytest.approx((0.3, 0.1, -0.5), abs=0.02)


@pytest.mark.parametrize(("cancel", "reason"), [
    (lambda e: e.command(0.05, 0.0, 0.0), "velocity"),
    (lambda e: e.stand(), "stand"),
    (lambda e: e.stop(), "stop"),
    (lambda e: e.walk_to(0.0, 0.5, 0.0), "walk_to"),
    (lambda e: e.set_footsteps([("left", 0.0, 0.1)]), "footsteps"),
])  # fmt: skip
def test_a_new_request_cancels_the_walk(engine, cancel, reason) -> None:
    engine.reset()
    engine.walk_to(1.0, 0.0, 0.0)
    run(engine, 2.0, stop_when_done=False)
    assert engine.path_progress.status == "walking" and engine.walking
    cancel(engine)
    engine.tick(None)
    progress = engine.path_progress
    if reason == "walk_to":  # the new walk is under way
        assert progress.status == "walking" and progress.target == (0.0, 0.5, 0.0)
    else:
        assert progress.status == "cancelled" and reason in progress.reason
        assert progress.target == (1.0, 0.0, 0.0)


@pytest.mark.parametrize("bad", [(math.nan, 0.0, 0.0), (0.0, math.inf, 0.0),
                                 (0.0, 0.0, -math.inf), (0.0, "1", 0.0), (True, 0.0, 0.0)])
def test_a_non_finite_target_is_refused_and_changes_nothing(bad) -> None:
    model = NaoModel.default()
    plain, tried = (WalkEngine(model, WalkConfig(compliance=False)) for _ in range(2))
    out = {}
    for name, engine in (("plain", plain), ("tried", tried)):
        engine.walk_to(0.5, 0.0, 0.0)
        commands = [engine.tick(None).positions.copy() for _ in range(150)]
        if engine is tried:
            with pytest.raises(InvalidCommand, match=r"walk_to .* must be (a )?finite"):
                engine.walk_to(*bad)
        commands += [engine.tick(None).positions.copy() for _ in range(300)]
        out[name] = (np.array(commands), engine.path_progress, engine.request)
    np.testing.assert_array_equal(out["plain"][0], out["tried"][0])  # bit for bit
    assert out["tried"][1] == out["plain"][1] and out["tried"][1].status == "walking"
    assert out["tried"][2] == "walk_to"


def test_footsteps_are_walked_as_asked_then_the_feet_close(engine) -> None:
    engine.reset()
    steps = [("left", 0.03, 0.1, 0.1), ("right", 0.04, -0.1, -0.05, 0.4),
             ("left", 0.5, 0.1, 0.0)]  # the last one beyond the reach
    plan = engine.set_footsteps(steps)
    assert plan.clipped == (2,) and plan.steps[2].position_clipped
    walked = []
    for _ in range(500):
        engine.tick(None)
        step = engine.scheduler.current
        if step is not None and (not walked or walked[-1] is not step):
            walked.append(step)
    assert [s.swing_side for s in walked] == ["left", "right", "left", "right"]
    for step, asked in zip(walked, plan.steps, strict=False):
        rel = step.support.relative(step.target)
        assert (rel.x, rel.y, rel.yaw) == pytest.approx(tuple(asked.pose), abs=1e-12)
        assert step.duration_ticks == asked.duration_ticks
    assert walked[1].duration_ticks == 40 and walked[-1].final
    assert not engine.walking and engine.telemetry.state == "standing"


def test_while_walking_the_first_footstep_must_swing_the_free_foot(engine) -> None:
    engine.reset()
    engine.command(0.05, 0.0, 0.0)
    run(engine, 1.5, stop_when_done=False)
    current = engine.scheduler.current
    assert current is not None
    wrong = current.swing_side
    with pytest.raises(InvalidInput, match=f"must swing the {current.support_side} foot"):
        engine.set_footsteps([(wrong, 0.03, 0.1 if wrong == "left" else -0.1)])
    assert engine.request == "velocity"


def test_stop_finishes_the_step_and_closes_the_feet(engine) -> None:
    engine.reset()
    engine.command(0.15, 0.0, 0.0)
    run(engine, 3.0, stop_when_done=False)
    running = engine.scheduler.current
    assert running is not None and engine.scheduler.pending  # steps queued behind it
    engine.stop()
    after = []
    for _ in range(100):
        engine.tick(None)
        step = engine.scheduler.current
        if step is not None and step is not running and (not after or after[-1] is not step):
            after.append(step)
    assert len(after) == 1 and after[0].final  # the closing step, nothing queued before
    assert after[0].support.relative(after[0].target) == pytest.approx(
        (0.0, (1 if after[0].swing_side == "left" else -1) * engine.limits.nominal_width,
         0.0), abs=1e-9)
    assert not engine.walking
