"""Odometry from the encoders (naogait.walk.odometry): eq. (1) against the full forward
kinematics, the commanded walk against the plan, and in the simulation against the true
displacement, which the plan under-reports."""

from __future__ import annotations

import math

import numpy as np
import pytest

from naogait.model import JOINT_NAMES, NaoModel
from naogait.model.ik import walking_stance
from naogait.model.kinematics import FastLegKinematics, joint_vector
from naogait.walk.ground import GroundPose
from naogait.walk.odometry import MeasuredOdometry, relative_sole_pose


@pytest.fixture(scope="module")
def model() -> NaoModel:
    return NaoModel.default()


def test_relative_sole_pose_matches_the_full_forward_kinematics(model) -> None:
    rng = np.random.default_rng(5)
    stance = joint_vector(walking_stance(model))
    legs = FastLegKinematics(model, stance)
    legs_idx = [i for i, n in enumerate(JOINT_NAMES) if "Hip" in n or "Knee" in n
                or "Ankle" in n]  # fmt: skip
    for _ in range(20):
        q = stance.copy()
        q[legs_idx] += rng.uniform(-0.1, 0.1, len(legs_idx))
        q[JOINT_NAMES.index("RHipYawPitch")] = q[JOINT_NAMES.index("LHipYawPitch")]
        fk = model.forward_kinematics(q, "right")
        left = fk.sole["left"]  # the left sole in the right sole's frame
        rel = relative_sole_pose(legs, q, "right", "left")
        assert rel.x == pytest.approx(left[0, 3], abs=1e-9)
        assert rel.y == pytest.approx(left[1, 3], abs=1e-9)
        assert rel.yaw == pytest.approx(math.atan2(left[1, 0], left[0, 0]), abs=1e-9)


def test_encoders_that_read_the_command_give_the_plan(model) -> None:
    # second method: the plan itself; with the commanded joints as readings (rigid robot)
    from dataclasses import replace

    from naogait.engine import WalkConfig, WalkEngine

    engine = WalkEngine(model, replace(WalkConfig(compliance=False), open_loop=True))
    engine.command(0.1, 0.04, 0.2)
    errors = []
    for _ in range(600):
        engine.tick(None)
        t = engine.telemetry
        if t.exchanged and t.state == "walking":
            errors.append(np.abs(t.measured_odometry - t.odometry))
    assert len(errors) > 15
    err = np.max(errors, axis=0)
    assert err[0] < 0.01 and err[1] < 0.01 and err[2] < 0.02, err


def test_the_stance_gives_the_hip_width(model) -> None:
    stance = joint_vector(walking_stance(model))
    odo = MeasuredOdometry(FastLegKinematics(model, stance), 0.05)
    odo.reset(GroundPose(1.0, 2.0, 0.5), "right")
    odo.exchange("left", np.full(26, np.nan), stance)  # no readings: the command
    width = relative_sole_pose(odo.legs, stance, "right", "left").y
    assert odo.support == "left"
    assert odo.support_pose.x == pytest.approx(1.0 - math.sin(0.5) * width, abs=1e-9)
    assert odo.support_pose.y == pytest.approx(2.0 + math.cos(0.5) * width, abs=1e-9)
    odo.exchange("left", None, stance)  # the same side: nothing happens
    assert odo.support_pose.y == pytest.approx(2.0 + math.cos(0.5) * width, abs=1e-9)


# Largest share of the plan's error left in the measured odometry, with the thesis' swing
# (``THESIS_SWING``: with the engine's own swing the robot walks closer to the plan, and the
# plan's error forward is 8 cm instead of the 20 % of the distance this test is about). On
# seeds 0-3 (12 s, thesis preset) it was 0.20-0.41 forward and 0.34-0.57 sideways (slipping
# stance feet, which the encoders cannot see, make most of the sideways error): a last-bit
# change in the engine moves seed 0 sideways from 0.50 to 0.52, so the sideways bound sits
# above that spread.
@pytest.mark.parametrize(("command", "share"), [((0.15, 0.0, 0.0), 0.5), ((0.0, 0.05, 0.0), 0.75)])
def test_in_the_simulation_it_sees_the_longer_steps_the_plan_does_not(command, share) -> None:
    # physics as the reference: the simulator's true torso displacement (thesis, seed 0)
    pytest.importorskip("mujoco")
    from naogait.engine import WalkConfig, WalkEngine
    from naogait.engine.config import THESIS_SWING
    from naogait.sim import Simulation, walk_config_for

    model = NaoModel.default()
    engine = WalkEngine(model, walk_config_for("thesis", WalkConfig(swing=THESIS_SWING)))
    result = Simulation(model, preset="thesis", seed=0).run(engine, 12.0, command=command)
    assert not result.fell
    t = engine.telemetry
    true = result.displacement
    plan_error = np.hypot(*(t.odometry[:2] - true))
    measured_error = np.hypot(*(t.measured_odometry[:2] - true))
    assert plan_error > 0.1  # the plan under-reports (about 20 % of the distance)
    assert measured_error < share * plan_error, (measured_error, plan_error)
    assert abs(t.measured_odometry[2] - result.heading_change) < 0.1


def test_the_pose_vector_is_kept_between_exchanges_and_read_only(model) -> None:
    stance = joint_vector(walking_stance(model))
    odo = MeasuredOdometry(FastLegKinematics(model, stance), 0.05)
    odo.reset(GroundPose(1.0, 2.0, 0.5), "right")
    first = odo.pose_vector()
    odo.integrate(0.1, 0.01)  # the torso turns; the pose changes only at an exchange
    assert odo.pose_vector() is first
    np.testing.assert_array_equal(first, np.array(odo.pose))
    with pytest.raises(ValueError):
        first[0] = 0.0
    odo.exchange("left", None, stance)
    after = odo.pose_vector()
    assert after is not first
    np.testing.assert_array_equal(after, np.array(odo.support_pose @ GroundPose(0.0, -0.05)))
    odo.support_pose = GroundPose(0.0, 0.0, 0.0)  # set from outside: the pose follows
    np.testing.assert_array_equal(odo.pose_vector(), [0.0, -0.05, 0.0])
    odo.hip_half_width = 0.06
    np.testing.assert_array_equal(odo.pose_vector(), [0.0, -0.06, 0.0])


def test_relative_sole_pose_is_the_numpy_pose_product_bit_for_bit(model, monkeypatch) -> None:
    """The Python path (the compiled one, whose product rounds as numpy's BLAS with FMA, is
    checked in ``tests/test_fused_kernels.py``)."""
    from naogait.model.transforms import invert_pose, pose
    from naogait.walk import odometry

    monkeypatch.setattr(odometry, "_kernels", None)

    rng = np.random.default_rng(9)
    legs = FastLegKinematics(model, np.zeros(26))
    for _ in range(300):
        q = rng.uniform(-0.6, 0.6, 26)
        _, r_old, p_old = legs.leg("right", [q[i] for i in (8, 15, 16, 17, 18, 19)])
        _, r_new, p_new = legs.leg("left", [q[i] for i in (8, 9, 10, 11, 12, 13)])
        rel = invert_pose(pose(np.reshape(r_old, (3, 3)), p_old)) \
            @ pose(np.reshape(r_new, (3, 3)), p_new)
        ref = (float(rel[0, 3]), float(rel[1, 3]), math.atan2(rel[1, 0], rel[0, 0]))
        assert tuple(relative_sole_pose(legs, q, "right", "left")) == ref


def test_the_exchange_from_the_formed_angles_is_the_exchange_from_the_readings(model) -> None:
    """``exchange_angles`` with ``both_leg_angles``' legs against ``exchange`` with the
    readings (NaN ones take the commanded angle), with and without the gyro's heading."""
    from naogait.model.joints import both_leg_angles

    rng = np.random.default_rng(10)
    legs = FastLegKinematics(model, np.zeros(26))
    readings, angles = MeasuredOdometry(legs, 0.05), MeasuredOdometry(legs, 0.05)
    for k in range(60):
        measured = rng.uniform(-0.4, 0.4, 26)
        commanded = rng.uniform(-0.4, 0.4, 26)
        if k % 4 == 0:
            measured[rng.integers(8, 20)] = math.nan
        if k > 30:
            for odo in (readings, angles):
                odo.integrate(0.1, 0.01)
        new = "left" if k % 2 else "right"
        readings.exchange(new, measured, commanded)
        angles.exchange_angles(new, both_leg_angles(measured, commanded))
        assert tuple(angles.support_pose) == tuple(readings.support_pose)
        assert angles.support == readings.support == new
