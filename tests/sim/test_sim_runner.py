"""The closed loop: standing, walking, bad commands, conversions, logs, input checks."""

from __future__ import annotations

import json
import math

import mujoco
import numpy as np
import pytest
from sim_helpers import MODEL

from naogait.errors import InvalidInput
from naogait.model.ik import walking_stance
from naogait.model.joints import JOINT_INDEX, JOINT_NAMES
from naogait.model.kinematics import joint_vector
from naogait.signals import Engine, JointCommand
from naogait.sim import DEFAULT_STIFFNESS, HoldPose, Push, Simulation


def engine_members() -> list[str]:
    """The members of the Engine protocol: attributes and methods."""
    return [*Engine.__annotations__, *(n for n in vars(Engine) if not n.startswith("_"))]


def test_hold_pose_and_the_walk_engine_have_every_engine_member() -> None:
    from naogait.engine import WalkEngine

    assert set(engine_members()) >= {"period", "stance", "telemetry", "holding_command",
                                     "reset", "command", "stand", "tick"}
    for engine in (HoldPose(), WalkEngine(MODEL)):
        missing = [n for n in engine_members() if not hasattr(engine, n)]
        assert not missing, f"{type(engine).__name__} lacks {missing}"
    hold = HoldPose()
    assert hold.stance is None and hold.telemetry is None and hold.holding_command is None
    assert hold.command(0.1, 0.0, 0.0).as_tuple() == (0.0, 0.0, 0.0)


@pytest.mark.parametrize("preset", ["ideal", "thesis", "harsh"])
def test_stands_ten_seconds(preset: str) -> None:
    sim = Simulation(MODEL, preset=preset, seed=0)
    result = sim.run(HoldPose(), 10.0)
    assert not result.fell
    assert result.fall_time is None
    assert result.distance < 0.05
    # upright: torso within 15 deg of vertical and at walking height (stance CoM at 0.26 m)
    assert np.max(np.abs(result.log["torso_rpy"][:, :2])) < math.radians(15.0)
    assert result.log["com"][-1, 2] == pytest.approx(0.26, abs=0.01)


def test_open_loop_walk_in_ideal_preset_moves_forward() -> None:
    from naogait.engine import WalkConfig, WalkEngine
    from naogait.sim import walk_config_for

    engine = WalkEngine(MODEL, walk_config_for("ideal", WalkConfig.from_flags(open_loop=True)))
    sim = Simulation(MODEL, preset="ideal", seed=0, period=engine.period)
    result = sim.run(engine, 4.0, command=(0.1, 0.0, 0.0))
    assert not result.fell
    assert result.forward_distance > 0.2  # 0.1 m/s after the start-up steps
    assert abs(result.displacement[1]) < 0.05
    assert result.com_error_rms < 0.03
    assert np.isfinite(result.zmp_error_rms)
    assert set(np.unique(result.log["support"])) <= {0, 1}


def test_sensor_frame_round_trips_the_true_state() -> None:
    """Ideal preset, no delay: the frame reports the simulator's own state, in NAOqi order."""
    sim = Simulation(MODEL, preset="ideal", seed=0)
    rng = np.random.default_rng(0)
    low, high = MODEL.joint_limits()
    q = joint_vector(rng.uniform(low, high))
    m, d = sim.mj_model, sim.mj_data
    d.qpos[sim.index.motor_qadr] = q
    d.qvel[:] = rng.normal(0.0, 0.3, m.nv)
    mujoco.mj_forward(m, d)
    sim.robot_relocated()
    frame = sim.sensor_frame()
    np.testing.assert_allclose(frame.joint_positions, q, atol=1e-12)
    for name in ("LKneePitch", "RElbowRoll", "HeadYaw"):
        assert frame.joint(name) == pytest.approx(q[JOINT_INDEX[name]], abs=1e-12)
    # gyro = torso angular velocity in the torso frame (free joint qvel[3:6] is body frame)
    np.testing.assert_allclose(frame.gyro, d.qvel[sim.index.root_dof + 3:sim.index.root_dof + 6],
                               atol=1e-9)
    assert frame.time == sim.time


def test_commands_reach_the_servos_in_naoqi_order() -> None:
    """A command's positions become the servo targets of the joints with the same names."""
    sim = Simulation(MODEL, preset="ideal", seed=0)
    stance = joint_vector(walking_stance(MODEL))
    target = stance.copy()
    target[JOINT_INDEX["LShoulderPitch"]] = 0.9
    target[JOINT_INDEX["RElbowYaw"]] = 0.8
    target[JOINT_INDEX["HeadPitch"]] = 0.2
    result = sim.run(HoldPose(target), 1.0)
    meas = result.log["meas_joints"][-1]
    for name in ("LShoulderPitch", "RElbowYaw", "HeadPitch"):
        assert meas[JOINT_INDEX[name]] == pytest.approx(target[JOINT_INDEX[name]], abs=0.01)
    for a in range(sim.mj_model.nu):
        name = sim.mj_model.actuator(a).name
        assert sim.servos.target[JOINT_INDEX[name]] == target[JOINT_INDEX[name]]


def test_non_finite_command_is_held_and_recorded() -> None:
    """The command policy holds the last safe command in place of one with a NaN."""
    stance = joint_vector(walking_stance(MODEL))
    nan = stance.copy()
    nan[JOINT_INDEX["LKneePitch"]] = np.nan
    sim = Simulation(MODEL, preset="ideal", seed=0)
    good = HoldPose().tick(None)
    assert sim.apply(good)
    sim.advance()
    for _ in range(21):
        assert not sim.apply(JointCommand(nan, DEFAULT_STIFFNESS))
        sim.advance()
    events = [e for e in sim.events if e.kind == "bad_command"]
    assert len(events) == 21 == sim.bad_commands == sim.safety_counts.held_non_finite
    assert "non-finite values for LKneePitch" in events[0].detail
    np.testing.assert_array_equal(sim.servos.target, good.positions)
    assert np.all(np.isfinite(sim.truth.joint_positions(sim.mj_data)))


def test_out_of_limit_position_and_stiffness_are_clipped_not_refused() -> None:
    """One joint past its limit is clipped; the other joints keep the command (LoLA's too)."""
    stance = joint_vector(walking_stance(MODEL))
    sim = Simulation(MODEL, preset="ideal", seed=0)
    upper = sim.index.upper[JOINT_INDEX["RKneePitch"]]
    out = stance.copy()
    out[JOINT_INDEX["RKneePitch"]] = upper + 0.05
    out[JOINT_INDEX["HeadYaw"]] = 0.2  # a change that must pass
    soft = DEFAULT_STIFFNESS.copy()
    soft[JOINT_INDEX["LShoulderRoll"]] = 1.5
    sim.apply(JointCommand(stance, DEFAULT_STIFFNESS))
    sim.advance()
    for _ in range(10):  # the knee reaches its limit in steps of at most max_step
        assert not sim.apply(JointCommand(out, soft))
        sim.advance()
    target = sim.servos.target
    assert target[JOINT_INDEX["RKneePitch"]] == upper
    assert target[JOINT_INDEX["HeadYaw"]] == 0.2
    counts = sim.safety_counts
    assert (counts.limit_clips, counts.stiffness_clips, counts.altered) == (10, 10, 10)
    details = [e.detail for e in sim.events if e.kind == "bad_command"]
    assert len(details) == 10 and "clipped to joint limits: RKneePitch" in details[0]
    assert "stiffness clipped to [0, 1]: LShoulderRoll=1.5000" in details[0]


def test_a_jump_is_step_limited() -> None:
    """A target far from the last one moves by at most max_step per cycle, then exactly."""
    stance = joint_vector(walking_stance(MODEL))
    sim = Simulation(MODEL, preset="ideal", seed=0)
    j = JOINT_INDEX["LShoulderPitch"]
    step = sim.safety_limits.max_step[j]
    far = stance.copy()
    far[j] = stance[j] - 2.5 * step
    seen = []
    for _ in range(4):
        sim.apply(JointCommand(far, DEFAULT_STIFFNESS))
        seen.append(float(sim.command_safety.last_safe.positions[j]))
        sim.advance()
    np.testing.assert_allclose(np.diff([stance[j], *seen]), [-step, -step, -0.5 * step, 0.0])
    assert seen[-1] == far[j]
    assert sim.safety_counts.step_clips == 2


def test_bad_command_in_a_run_is_counted() -> None:
    class Glitch(HoldPose):
        def tick(self, frame):
            cmd = super().tick(frame)
            if abs(frame.time - 0.5) < 1e-9:
                pos = cmd.positions.copy()
                pos[0] = np.inf
                return JointCommand(pos, cmd.stiffness)
            return cmd

    result = Simulation(MODEL, preset="thesis", seed=0).run(Glitch(), 1.0)
    assert result.bad_commands == 1
    assert [e.time for e in result.events if e.kind == "bad_command"] == [0.5]
    assert not result.fell


def test_right_hip_yaw_pitch_is_not_checked() -> None:
    """RHipYawPitch is no motor (LoLA has no entry for it): its value is ignored."""
    sim = Simulation(MODEL, preset="ideal", seed=0)
    pos = joint_vector(walking_stance(MODEL))
    pos[JOINT_INDEX["RHipYawPitch"]] = 5.0
    assert sim.apply(JointCommand(pos, DEFAULT_STIFFNESS))


def test_apply_rejects_other_types() -> None:
    sim = Simulation(MODEL, preset="ideal", seed=0)
    with pytest.raises(InvalidInput, match="command must be a JointCommand"):
        sim.apply(np.zeros(26))  # type: ignore[arg-type]


def test_fall_is_detected_and_run_stops_after_it() -> None:
    sim = Simulation(MODEL, preset="thesis", seed=0)
    result = sim.run(HoldPose(), 6.0, disturbances=[Push(0.5, 4.0, "backward", height=0.35)],
                     stop_after_fall=0.5)
    assert result.fell
    assert 0.5 < result.fall_time < 3.0
    assert result.duration == pytest.approx(result.fall_time + 0.5, abs=0.011)
    assert result.log["fallen"][-1]
    assert [e.kind for e in result.events].count("fall") == 1
    assert sim.fallen
    # at the fall the torso is past the threshold or low
    k = int(np.argmax(result.log["fallen"])) - 1
    rpy = result.log["torso_rpy"][k + 1]
    assert math.degrees(max(abs(rpy[0]), abs(rpy[1]))) > 50.0 or \
        result.log["torso_pos"][k + 1, 2] < 0.2


def test_command_schedule_and_log_file(tmp_path) -> None:
    from naogait.engine import WalkEngine

    engine = WalkEngine(MODEL)
    sim = Simulation(MODEL, preset="ideal", seed=0)
    path = tmp_path / "run.npz"
    result = sim.run(engine, 1.5, command=[(0.0, None), (0.5, (0.05, 0.0, 0.0))], log=path)
    walk = result.log["walk_command"]
    assert np.all(walk[:50] == 0.0)
    assert walk[60, 0] == pytest.approx(0.05)
    saved = np.load(path)
    for key in ("time", "cmd_positions", "meas_joints", "true_joints", "com", "zmp", "com_ref",
                "zmp_ref", "sole_tilt", "meas_fsr"):
        np.testing.assert_array_equal(saved[key], result.log[key])
    metrics = json.loads(str(saved["metrics_json"]))
    assert metrics["fell"] is False and metrics["preset"] == "ideal"


def test_runs_are_reproducible_per_seed() -> None:
    a = Simulation(MODEL, preset="thesis", seed=3).run(HoldPose(), 0.5)
    b = Simulation(MODEL, preset="thesis", seed=3).run(HoldPose(), 0.5)
    c = Simulation(MODEL, preset="thesis", seed=4).run(HoldPose(), 0.5)
    np.testing.assert_array_equal(a.log["meas_gyro"], b.log["meas_gyro"])
    assert not np.array_equal(a.log["meas_gyro"], c.log["meas_gyro"])


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"duration": 0.0}, "duration must be a finite positive number"),
    ({"duration": "long"}, "duration must be a number"),
    ({"duration": 1.0, "command": (0.1, 0.0)}, "command must be"),
    ({"duration": 1.0, "command": (0.1, np.nan, 0.0)}, "3 finite numbers"),
    ({"duration": 1.0, "command": [(-1.0, (0.1, 0.0, 0.0))]}, "command time must be"),
    ({"duration": 1.0, "command": [(0.0, 0.1, 0.0)]}, r"entries must be \(time"),
    ({"duration": 1.0, "command": 5}, "command must be"),
    ({"duration": 1.0, "disturbances": ["push"]}, "disturbances must be"),
])  # fmt: skip
def test_run_rejects_bad_arguments(kwargs: dict, match: str) -> None:
    sim = Simulation(MODEL, preset="ideal", seed=0)
    with pytest.raises(InvalidInput, match=match):
        sim.run(HoldPose(), **kwargs)


def test_run_rejects_an_engine_with_another_period() -> None:
    sim = Simulation(MODEL, preset="ideal", seed=0)
    with pytest.raises(InvalidInput, match=r"engine\.period 0\.012 s differs"):
        sim.run(HoldPose(period=0.012), 1.0)


def test_reset_rejects_a_bad_pose() -> None:
    sim = Simulation(MODEL, preset="ideal", seed=0)
    with pytest.raises(InvalidInput, match="unknown joint name"):
        sim.reset({"LKnee": 0.5})


def test_metrics_json_keys() -> None:
    result = Simulation(MODEL, preset="ideal", seed=0).run(HoldPose(), 0.3)
    metrics = result.metrics()
    for key in ("fell", "fall_time", "distance", "mean_velocity", "gyro_std", "duration",
                "preset", "seed"):
        assert key in metrics
    json.dumps(metrics)
    assert metrics["duration"] == pytest.approx(0.3)
    assert len(JOINT_NAMES) == result.log["cmd_positions"].shape[1]
