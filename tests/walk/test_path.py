"""The path controller: its velocity law, the step efficiency, and the state machine."""

from __future__ import annotations

import math

import numpy as np
import pytest

from naogait.errors import InvalidInput
from naogait.walk.command import CommandLimits
from naogait.walk.ground import GroundPose
from naogait.walk.path import (
    OdometryView,
    PathConfig,
    PathController,
    PathStatus,
    StepEfficiency,
    approach_velocity,
)
from naogait.walk.schedule import CommittedPlan

CFG = PathConfig()
LIMITS = CFG.limits(CommandLimits())


def _inside(cmd, limits: CommandLimits) -> bool:
    x_max = limits.forward if cmd.vx >= 0 else limits.backward
    e = (cmd.vx / x_max) ** 2 + (cmd.vy / limits.sideways) ** 2 + (cmd.vtheta / limits.turn) ** 2
    return e <= 1.0 + 1e-9


def test_the_limits_stay_within_the_engines() -> None:
    engine = CommandLimits(forward=0.03, backward=0.2, sideways=0.2, turn=0.1)
    got = PathConfig().limits(engine)
    assert (got.forward, got.backward, got.sideways, got.turn) == (0.03, 0.05, 0.05, 0.1)


def test_commands_respect_the_ellipsoid_on_seeded_errors() -> None:
    rng = np.random.default_rng(7)
    for _ in range(500):
        error = GroundPose(*rng.uniform(-3, 3, 2), rng.uniform(-math.pi, math.pi))
        cmd = approach_velocity(error, CFG, LIMITS)
        assert _inside(cmd, LIMITS)
        assert all(map(math.isfinite, cmd.as_tuple()))


def test_far_it_turns_toward_the_target_before_walking() -> None:
    behind_left = approach_velocity(GroundPose(-1.5, 0.5, 0.0), CFG, LIMITS)
    assert behind_left.vtheta > 0.0 and (behind_left.vx, behind_left.vy) == (0.0, 0.0)
    ahead = approach_velocity(GroundPose(1.5, 0.0, 2.0), CFG, LIMITS)
    assert ahead.vx == pytest.approx(LIMITS.forward) and ahead.vtheta == 0.0  # facing it


def test_near_it_strafes_and_aligns_the_heading() -> None:
    cmd = approach_velocity(GroundPose(0.0, -0.1, 0.5), CFG, LIMITS)
    assert cmd.vy < 0.0 and abs(cmd.vx) < 1e-12 and cmd.vtheta > 0.0


def test_it_slows_down_near_the_target_and_stops_within_the_tolerance() -> None:
    speeds = [math.hypot(*approach_velocity(GroundPose(d, 0.0, 0.0), CFG, LIMITS).as_tuple()[:2])
              for d in (0.03, 0.02, 0.012)]  # fmt: skip
    assert speeds[0] > speeds[1] > speeds[2] >= CFG.min_speed - 1e-12
    tiny = approach_velocity(GroundPose(0.002, 0.001, 0.005), CFG, LIMITS)
    assert tiny.as_tuple() == (0.0, 0.0, 0.0)


def test_bad_configurations_are_refused() -> None:
    with pytest.raises(InvalidInput, match="forward_speed must be a positive number"):
        PathConfig(forward_speed=math.nan)
    with pytest.raises(InvalidInput, match="strafe_distance < face_distance"):
        PathConfig(strafe_distance=0.6, face_distance=0.5)


def test_step_efficiency_estimates_the_fraction_of_each_step() -> None:
    eff = StepEfficiency()
    assert eff.ratios == (1.0, 1.0)
    for _ in range(30):
        eff.update(GroundPose(0.02, 0.01, 0.0), GroundPose(0.012, 0.004, 0.0))
    assert eff.ratios == pytest.approx((0.6, 0.4), abs=0.01)
    for _ in range(30):
        eff.update(GroundPose(0.02, 0.0, 0.0), GroundPose(-0.02, 0.0, 0.0))
    assert eff.ratios[0] == eff.low  # bounded


class _Robot:
    """A robot whose measured pose follows a fraction of each planned step (or none)."""

    def __init__(self, fraction: float) -> None:
        self.fraction = fraction
        self.plan = GroundPose()
        self.measured = GroundPose()

    def view(self, command, walking: bool = True) -> OdometryView:
        committed = CommittedPlan(anchor=self.plan, end=self.plan, stop=self.plan)
        return OdometryView(plan=self.plan, plan_turn=0.0, committed=committed,
                            measured=self.measured, closed_loop=True, walking=walking)

    def step(self, command, dt: float) -> None:
        move = GroundPose(*(v * dt for v in command.as_tuple()))
        self.plan = self.plan @ move
        part = GroundPose(move.x * self.fraction, move.y * self.fraction, move.yaw)
        self.measured = self.measured @ part


def _drive(robot: _Robot, controller: PathController, seconds: float) -> float:
    t, dt = 0.0, 0.25  # one step per call
    walking = False
    while t < seconds and controller.active:
        t += dt
        cmd = controller.step(robot.view(None, walking), t)
        walking = cmd is not None  # standing stops at once
        if walking:
            robot.step(cmd, dt)
        controller.observe(robot.view(None, walking))
    return t


def test_a_robot_whose_steps_land_short_still_arrives_by_its_odometry() -> None:
    robot = _Robot(fraction=0.6)
    controller = PathController(CFG, CommandLimits(), 0.25)
    controller.start(GroundPose(0.5, 0.2, 0.3), robot.view(None), 0.0)
    _drive(robot, controller, 120.0)
    progress = controller.progress
    assert progress.status is PathStatus.ARRIVED, progress
    assert progress.remaining_distance <= CFG.position_tolerance
    error = robot.measured.relative(GroundPose(0.5, 0.2, 0.3))
    assert math.hypot(error.x, error.y) <= CFG.position_tolerance


def test_a_robot_that_does_not_move_is_given_up() -> None:
    robot = _Robot(fraction=0.0)
    controller = PathController(CFG, CommandLimits(), 0.25)
    controller.start(GroundPose(0.5, 0.0, 0.0), robot.view(None), 0.0)
    t = _drive(robot, controller, 120.0)
    progress = controller.progress
    assert progress.status is PathStatus.UNREACHABLE and "no progress" in progress.reason
    assert CFG.stall_time <= t <= CFG.stall_time + 2.0  # then it stood and settled


@pytest.mark.parametrize("fraction", [0.04, 0.05, 0.06])
def test_slow_last_corrections_that_close_in_are_not_given_up(fraction: float) -> None:
    # a robot whose steps cover only a few per cent of the plan needs longer than stall_time
    # to close the last centimetres, with its time to go under stall_progress all along (the
    # error shrinks with the time constant position_time / fraction, 12-19 s: halving it
    # takes 9-13 s, closing 4.5 cm to the tolerance over 27 s):
    # with stall_fraction 1 (the time to go must shrink by a second, impossible under one
    # second) it is given up; halving the time to go counts as progress, and it arrives
    target = GroundPose(0.045, 0.0, 0.0)  # 0.9 s to go at the largest speed
    outcome = {}
    for config in (CFG, PathConfig(stall_fraction=1.0)):
        robot = _Robot(fraction=fraction)
        controller = PathController(config, CommandLimits(), 0.25)
        controller.start(target, robot.view(None), 0.0)
        t = _drive(robot, controller, 200.0)
        outcome[config.stall_fraction] = (controller.progress, t)
    arrived, t_arrived = outcome[CFG.stall_fraction]
    assert arrived.status is PathStatus.ARRIVED, arrived
    assert t_arrived > CFG.stall_time  # it took longer than the stall time
    given_up, _ = outcome[1.0]
    assert given_up.status is PathStatus.UNREACHABLE and "no progress" in given_up.reason


def test_a_stall_fraction_outside_0_1_is_refused() -> None:
    for bad in (0.0, -0.5, 1.5, math.nan):
        with pytest.raises(InvalidInput, match="stall_fraction"):
            PathConfig(stall_fraction=bad)


def test_a_non_finite_target_is_refused() -> None:
    robot = _Robot(1.0)
    controller = PathController(CFG, CommandLimits(), 0.01)
    with pytest.raises(InvalidInput, match="target must be finite"):
        controller.start(GroundPose(math.nan, 0.0, 0.0), robot.view(None), 0.0)
    assert not controller.active and controller.progress is None
