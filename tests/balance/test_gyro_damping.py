"""Gyro damping (naogait.balance.gyro_damping): eq. (1) by hand, and in the simulation the
rocking of a robot that was just set down dies out sooner with it than without."""

from __future__ import annotations

import math

import numpy as np
import pytest

from naogait.balance.gyro_damping import GyroDamping, GyroDampingConfig
from naogait.errors import InvalidInput
from naogait.model.joints import JOINT_INDEX
from naogait.model.transforms import rot_x, rot_z

ANKLES = ["LAnklePitch", "LAnkleRoll", "RAnklePitch", "RAnkleRoll"]


def test_offsets_follow_the_rate_in_the_support_sole_frame():
    cfg = GyroDampingConfig(ankle_pitch=0.03, ankle_roll=0.02)
    damping = GyroDamping(cfg)
    rot = rot_z(0.3) @ rot_x(0.1)  # R_sole_torso: the leg turned in and rolled
    gyro = np.array([0.4, -0.7, 0.2])
    w_sole = rot @ gyro
    q = np.linspace(-0.5, 0.5, 26)
    out = damping.apply(q, gyro, rot, "left", both_feet=True)
    for side in "LR":
        assert out[JOINT_INDEX[f"{side}AnklePitch"]] == pytest.approx(
            q[JOINT_INDEX[f"{side}AnklePitch"]] + 0.03 * w_sole[1])
        assert out[JOINT_INDEX[f"{side}AnkleRoll"]] == pytest.approx(
            q[JOINT_INDEX[f"{side}AnkleRoll"]] + 0.02 * w_sole[0])
    others = [i for i in range(26) if i not in [JOINT_INDEX[n] for n in ANKLES]]
    np.testing.assert_array_equal(out[others], q[others])
    np.testing.assert_allclose(damping.offsets, [0.03 * w_sole[1], 0.02 * w_sole[0]])


def test_on_one_foot_only_the_support_ankle():
    gyro, rot, q = np.array([0.5, 0.5, 0.0]), np.eye(3), np.zeros(26)
    on = GyroDamping(GyroDampingConfig()).apply(q, gyro, rot, "right", both_feet=False)
    assert on[JOINT_INDEX["RAnklePitch"]] == pytest.approx(0.03 * 0.5)
    assert on[JOINT_INDEX["LAnklePitch"]] == 0.0 and on[JOINT_INDEX["LAnkleRoll"]] == 0.0


def test_offsets_are_clipped_and_bad_gyro_readings_leave_the_command():
    damping = GyroDamping(GyroDampingConfig(max_offset=0.05))
    q = np.zeros(26)
    out = damping.apply(q, np.array([-40.0, 40.0, 0.0]), np.eye(3), "left", True)
    assert out[JOINT_INDEX["LAnklePitch"]] == 0.05 and out[JOINT_INDEX["LAnkleRoll"]] == -0.05
    for bad in ([math.nan, 0.1, 0.0], [0.1, math.inf, 0.0]):
        np.testing.assert_array_equal(damping.apply(q, np.array(bad), np.eye(3), "left", True),
                                      q)
    # a missing yaw rate only drops its (small) cross term
    out = damping.apply(q, np.array([0.0, 0.2, math.nan]), np.eye(3), "left", True)
    assert out[JOINT_INDEX["LAnklePitch"]] == pytest.approx(0.03 * 0.2)


@pytest.mark.parametrize("kwargs", [{"ankle_pitch": -0.1}, {"ankle_roll": math.nan},
                                    {"max_offset": "x"}])
def test_config_rejects_bad_values(kwargs):
    with pytest.raises(InvalidInput):
        GyroDampingConfig(**kwargs)


def test_unknown_support_is_rejected():
    with pytest.raises(InvalidInput):
        GyroDamping().apply(np.zeros(26), np.zeros(3), np.eye(3), "middle", True)


def _settling_time(gain: float) -> float:
    """Seconds after a reset until the pitch rate stays below 0.05 rad/s, holding the stance."""
    pytest.importorskip("mujoco")
    from naogait.model import NaoModel
    from naogait.model.ik import walking_stance
    from naogait.model.kinematics import joint_vector
    from naogait.signals import JointCommand
    from naogait.sim import Simulation
    from naogait.sim.servos import DEFAULT_STIFFNESS

    model = NaoModel.default()
    sim = Simulation(model, preset="worn", seed=1, period=0.012)
    sim.reset()
    stance = joint_vector(walking_stance(model))
    damping = GyroDamping(GyroDampingConfig(ankle_pitch=gain, ankle_roll=gain))
    rates = []
    for _ in range(round(4.0 / 0.012)):
        frame = sim.sensor_frame()
        q = damping.apply(stance, frame.gyro, np.eye(3), "left", both_feet=True)
        sim.apply(JointCommand(q, DEFAULT_STIFFNESS))
        sim.advance()
        rates.append(abs(frame.gyro[1]))
    loud = np.flatnonzero(np.asarray(rates) > 0.05)
    assert not sim.fallen and loud[-1] < len(rates) - 20  # it did come to rest
    return (loud[-1] + 1) * 0.012


def test_the_rocking_of_a_robot_set_down_dies_out_sooner_with_damping():
    # physics as the reference: the same seeded drop, the stance held with and without (1)
    without, damped = _settling_time(0.0), _settling_time(0.03)
    assert damped < 0.75 * without, (damped, without)


def test_with_the_loop_closed_the_angular_momentum_controller_alone_settles_a_tilt():
    # the damping acts only while calibrating: on a sole edge its ankle offsets would turn the
    # foot instead of pushing the body (module docstring); the controller alone settles
    pytest.importorskip("mujoco")
    from naogait.engine import WalkConfig, WalkEngine
    from naogait.experiments.metrics import tilt_settling_time
    from naogait.model import NaoModel
    from naogait.sim import Simulation, TiltRelease

    model = NaoModel.default()
    base = WalkConfig.from_flags(no_timing=True)
    standing = WalkEngine(model, base)
    Simulation(model, preset="worn", seed=0).run(standing, 3.0)
    assert standing.attitude.calibrated
    engine = WalkEngine(model, base, calibration=standing.attitude.calibration)
    result = Simulation(model, preset="worn", seed=0).run(
        engine, 4.0, disturbances=[TiltRelease(math.radians(15.0), axis="roll", edge="left")])
    assert not result.fell
    log = result.log
    t = log["time"]
    settling = tilt_settling_time(t, log["torso_rpy"][:, 0], log["true_gyro"][:, 0], float(t[0]))
    assert settling < 2.0, settling  # thesis 6.3.1: 1.25 s
