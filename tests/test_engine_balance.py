"""The walk engine with its balance feedback (thesis chapter 5): switches, robustness, telemetry.

Synthetic sensor frames are built from the engine's own commands: the joints read what was
commanded, the accelerometer reads gravity in the torso frame given by forward kinematics and
a chosen sole tilt, the FSRs report contact on the loaded feet. One short seeded simulation
checks the estimator against the simulator's true sole tilt.
"""

from __future__ import annotations

import math
from dataclasses import replace
from types import SimpleNamespace

import numpy as np
import pytest

from naogait.balance import Calibration
from naogait.balance.supervisor import SafetyConfig, torso_tilt
from naogait.engine import WalkConfig, WalkEngine
from naogait.errors import InvalidInput
from naogait.model import JOINT_NAMES, NaoModel
from naogait.model.joints import LEG_JOINTS
from naogait.model.postures import CROUCH_POSTURE
from naogait.model.transforms import rot_x, rot_y
from naogait.signals import SensorFrame

G = 9.81
ZERO_CAL = Calibration(gyro_offset=np.zeros(3), accel_offset=np.zeros(3))
LEGS = [JOINT_NAMES.index(n) for n in LEG_JOINTS["left"] + LEG_JOINTS["right"]]

#: Engine under test: measured tilt kinematics and no servo feed-forward, so commands and
#: estimates can be checked against the plan and the encoders directly.
BASE = WalkConfig(compliance=False)


@pytest.fixture(scope="module")
def model() -> NaoModel:
    return NaoModel.default()


class SyntheticRobot:
    """Frames consistent with the commands: rigid joints, flat or tilted soles."""

    def __init__(self, model: NaoModel, engine: WalkEngine, gyro_offset=(0.0, 0.0, 0.0)):
        self.model, self.engine = model, engine
        self.q: np.ndarray | None = None
        self.gyro_offset = np.asarray(gyro_offset, dtype=float)
        self.tick = 0

    def frame(self, roll: float = 0.0, pitch: float = 0.0, rate=(0.0, 0.0, 0.0),
              joints: np.ndarray | None = None, one_foot: bool = False) -> SensorFrame:
        e = self.engine
        q = self.q if self.q is not None else np.array([e.stance[n] for n in JOINT_NAMES])
        side = e.telemetry.support if e.telemetry is not None else "right"
        sole_torso = self.model.forward_kinematics(q, side).torso[:3, :3]
        ground_torso = rot_y(pitch) @ rot_x(roll) @ sole_torso
        accel = ground_torso.T @ np.array([0.0, 0.0, G])
        walking = e.walking or one_foot
        load = {s: 10.0 if (not walking or s == side) else 0.0 for s in ("left", "right")}
        fsr = np.r_[np.full(4, load["left"]), np.full(4, load["right"])]
        return SensorFrame(time=self.tick * e.period, joint_positions=q if joints is None
                           else joints, gyro=np.asarray(rate) + self.gyro_offset, accel=accel,
                           fsr=fsr)  # fmt: skip

    def step(self, frame: SensorFrame | None):
        out = self.engine.tick(frame)
        assert out.is_finite()
        self.q = out.positions
        self.tick += 1
        return out


# ------------------------------------------------------------------ configuration
def test_flags_build_the_switches() -> None:
    cfg = WalkConfig.from_flags()
    assert (cfg.angular_momentum, cfg.step_timing, cfg.open_loop) == (True, True, False)
    cfg = WalkConfig.from_flags(no_am=True)
    assert (cfg.angular_momentum, cfg.step_timing, cfg.open_loop) == (False, True, False)
    cfg = WalkConfig.from_flags(no_timing=True)
    assert (cfg.angular_momentum, cfg.step_timing, cfg.open_loop) == (True, False, False)
    cfg = WalkConfig.from_flags(open_loop=True)
    assert (cfg.angular_momentum, cfg.step_timing, cfg.open_loop) == (False, False, True)
    assert not cfg.heading and WalkConfig.from_flags().heading
    cfg = WalkConfig.from_flags(no_heading=True)
    assert (cfg.angular_momentum, cfg.step_timing, cfg.heading) == (True, True, False)
    assert WalkConfig.from_flags().swing_levelling
    assert not WalkConfig.from_flags(no_levelling=True).swing_levelling
    assert not WalkConfig.from_flags(open_loop=True).swing_levelling
    base = replace(BASE, period=0.012)
    assert WalkConfig.from_flags(no_am=True, base=base).period == 0.012
    with pytest.raises(InvalidInput, match="no_am must be True or False"):
        WalkConfig.from_flags(no_am="yes")
    with pytest.raises(InvalidInput, match=r"WalkConfig\.open_loop must be True or False"):
        WalkConfig(open_loop=1)


def test_bad_safety_config_raises(model) -> None:
    with pytest.raises(InvalidInput, match="fall_tilt must be in"):
        SafetyConfig(fall_tilt=4.0)
    with pytest.raises(InvalidInput, match="fall_confirm_cycles must be a positive integer"):
        SafetyConfig(fall_confirm_cycles=0)
    with pytest.raises(InvalidInput, match="crouch_stiffness_legs must be in"):
        SafetyConfig(crouch_stiffness_legs=1.5)
    with pytest.raises(InvalidInput, match="crouch_posture"):
        SafetyConfig(crouch_posture={"LKneePitch": math.nan})
    cfg = replace(BASE, safety=SafetyConfig(crouch_posture={"LKnee": 1.0}))
    with pytest.raises(InvalidInput, match="unknown joint 'LKnee'"):
        WalkEngine(model, cfg)


def test_engine_parts_get_the_gait_geometry(model) -> None:
    cfg = BASE
    cfg = replace(cfg, posture=replace(cfg.posture, com_height=0.25),
                  footsteps=replace(cfg.footsteps, step_duration=0.3))
    engine = WalkEngine(model, cfg)
    assert engine.step_timing.step_duration == pytest.approx(0.3)
    assert engine.step_timing.com_height == 0.25
    assert engine.angular_momentum.com_height == 0.25


# ------------------------------------------------------------------ open loop is unchanged
def _walk(engine: WalkEngine, frames, ticks: int = 260):
    engine.command(0.12, 0.03, 0.2)
    return np.array([engine.tick(frames(k)).positions for k in range(ticks)])


def test_open_loop_and_no_frames_reproduce_the_chapter_4_engine(model) -> None:
    """Without frames, and with ``open_loop`` and frames, the commands are identical; the
    closed loop with a tilted sole differs (the feedback acts)."""
    plain = _walk(WalkEngine(model, BASE), lambda k: None)
    tilted = SensorFrame(time=0.0, joint_positions=np.zeros(26), gyro=[0.0, 0.3, 0.0],
                         accel=rot_y(0.2).T @ np.array([0.0, 0.0, G]), fsr=np.full(8, 10.0))
    engine = WalkEngine(model, replace(BASE, open_loop=True))
    np.testing.assert_array_equal(_walk(engine, lambda k: tilted), plain)
    assert engine.telemetry.mode == "open_loop" and not engine.telemetry.closed_loop
    assert np.all(np.isnan(engine.telemetry.sole_tilt)) and engine.events == []
    closed = WalkEngine(model, BASE, calibration=ZERO_CAL)
    assert not np.allclose(_walk(closed, lambda k: tilted), plain)


# ------------------------------------------------------------------ calibration
def test_walking_waits_for_the_gyro_calibration(model) -> None:
    engine = WalkEngine(model, BASE)
    robot = SyntheticRobot(model, engine, gyro_offset=(0.01, -0.02, 0.005))
    engine.command(0.1, 0.0, 0.0)
    first_step = None
    for k in range(300):
        robot.step(robot.frame())
        if first_step is None and engine.walking:
            first_step = k
        if k < 90:  # 1 s of calibration: standing still, open loop
            assert engine.telemetry.mode == "calibrating" and not engine.walking
    assert engine.attitude.calibrated
    np.testing.assert_allclose(engine.attitude.calibration.gyro_offset, [0.01, -0.02, 0.005],
                               atol=1e-12)
    kinds = [e.kind for e in engine.events]
    assert kinds == ["calibrating", "closed_loop"]
    assert engine.events[1].time == pytest.approx(1.0, abs=0.02)
    assert first_step is not None and first_step >= 99
    assert engine.telemetry.calibrated and engine.telemetry.mode == "closed_loop"


def test_calibration_timeout_waits_standing_or_walks_open_loop(model) -> None:
    def run(action: str, still_after: int | None = None) -> WalkEngine:
        safety = SafetyConfig(calibration_timeout=0.5, calibration_timeout_action=action)
        engine = WalkEngine(model, replace(BASE, safety=safety))
        robot = SyntheticRobot(model, engine)
        engine.command(0.1, 0.0, 0.0)
        for k in range(240):  # a robot that does not stand still: the gyro keeps swinging
            swinging = still_after is None or k < still_after
            rate = (0.2 * math.sin(0.3 * k), 0.0, 0.0) if swinging else (0.0, 0.0, 0.0)
            robot.step(robot.frame(rate=rate))
        return engine

    walking_blind = run("open_loop")
    assert walking_blind.status == "sensors_lost" and walking_blind.walking
    assert walking_blind.events[-1].kind == "calibration_timeout"
    assert not walking_blind.telemetry.closed_loop
    waiting = run("wait")  # the default: the walk stays held, the event says why
    assert waiting.status == "calibrating" and not waiting.walking
    assert [e.kind for e in waiting.events] == ["calibrating", "calibration_timeout"]
    assert waiting.events[1].time == pytest.approx(0.5, abs=0.02)
    # once the robot comes to rest it calibrates, closes the loop and walks
    late = run("wait", still_after=100)
    assert [e.kind for e in late.events] == ["calibrating", "calibration_timeout", "closed_loop"]
    assert late.status == "closed_loop" and late.walking
    with pytest.raises(InvalidInput):
        SafetyConfig(calibration_timeout_action="walk")
    assert SafetyConfig().calibration_timeout_action == "wait"


# ------------------------------------------------------------------ angular momentum
def test_sole_tilt_drives_the_angular_momentum_shift(model) -> None:
    """Standing on one sole tilted 3 degrees toe down and 1 degree onto its right edge: the
    estimate reads it and the CoM is shifted by P theta T each cycle (thesis 5.10), forward
    and to the right, the MPC pulling it back."""
    engine = WalkEngine(model, BASE, calibration=ZERO_CAL)
    robot = SyntheticRobot(model, engine)
    pitch, roll = math.radians(3.0), math.radians(1.0)
    for _ in range(40):
        robot.step(robot.frame(roll=roll, pitch=pitch, one_foot=True))
    t = engine.telemetry
    np.testing.assert_allclose(t.sole_tilt, [roll, pitch], atol=2e-3)
    p = engine.angular_momentum.config.gain_sagittal
    pf = engine.angular_momentum.config.gain_frontal
    np.testing.assert_allclose(t.am_shift, [p * t.sole_tilt[1] * engine.period,
                                            -pf * t.sole_tilt[0] * engine.period], rtol=1e-9)
    assert t.com[0] > 0.0  # the CoM yielded forward, toward the tipping toe
    mid_y = 0.5 * (t.left_sole[1, 3] + t.right_sole[1, 3])
    assert t.com[1] < mid_y  # and to the right, toward the lowered edge
    assert t.torso_tilt == pytest.approx(math.hypot(roll, pitch), abs=2e-3)
    off = WalkEngine(model, replace(BASE, angular_momentum=False),
                     calibration=ZERO_CAL)
    robot = SyntheticRobot(model, off)
    for _ in range(40):
        robot.step(robot.frame(roll=roll, pitch=pitch, one_foot=True))
    np.testing.assert_array_equal(off.telemetry.am_shift, [0.0, 0.0])
    assert off.telemetry.com[0] == pytest.approx(0.0, abs=1e-12)


def test_torso_tilt_matches_the_rotation_angle() -> None:
    rng = np.random.default_rng(3)
    for _ in range(20):
        roll, pitch = rng.uniform(-0.6, 0.6, 2)
        sole_torso = rot_y(rng.uniform(-0.3, 0.3)) @ rot_x(rng.uniform(-0.3, 0.3))
        ground_torso = rot_y(pitch) @ rot_x(roll) @ sole_torso
        expected = math.acos(np.clip(ground_torso[2, 2], -1.0, 1.0))
        assert torso_tilt(roll, pitch, sole_torso) == pytest.approx(expected, abs=1e-12)


def test_kinematics_uses_the_measured_joints_and_the_command_where_nan(model) -> None:
    # no levelling: the command sent is the plan (the synthetic robot's sole is flat, but the
    # levelling would learn offsets from its last-bit roll)
    engine = WalkEngine(model, replace(BASE, swing_levelling=False), calibration=ZERO_CAL)
    robot = SyntheticRobot(model, engine)
    engine.command(0.1, 0.0, 0.0)
    for _ in range(120):
        robot.step(robot.frame())
    rng = np.random.default_rng(0)
    measured = robot.q + rng.normal(0.0, 0.03, 26)
    measured[LEGS[2]] = math.nan
    frame = robot.frame(joints=measured)
    side = engine.telemetry.support
    planned = engine.planned_positions
    np.testing.assert_array_equal(planned, robot.q)  # no feed-forward: the plan is sent
    filled = measured.copy()
    filled[LEGS[2]] = planned[LEGS[2]]
    expected = model.forward_kinematics(filled, side).torso[:3, :3]
    record = SimpleNamespace(sensing=True, sensor_frame=frame, support_side=side,
                             planned_positions=planned)
    _stage(engine, "torso_kinematics").update(record)
    np.testing.assert_allclose(np.array(record.torso_rows), expected, atol=1e-12)


def _stage(engine: WalkEngine, name: str):
    """The engine's stage called ``name``."""
    return next(stage for stage in engine.stages if stage.name == name)


# ------------------------------------------------------------------ dropouts
def test_a_missing_reading_holds_the_estimate(model) -> None:
    engine = WalkEngine(model, BASE, calibration=ZERO_CAL)
    robot = SyntheticRobot(model, engine)
    pitch = math.radians(2.0)
    for _ in range(30):
        robot.step(robot.frame(pitch=pitch))
    before = engine.telemetry.sole_tilt.copy()
    bad = robot.frame(pitch=pitch)
    bad = replace(bad, gyro=np.array([math.nan, 0.0, 0.0]))
    for frame in (bad, None):
        robot.step(frame)
        t = engine.telemetry
        assert t.sensor_held and t.mode == "closed_loop"
        np.testing.assert_allclose(t.sole_tilt, before, atol=1e-12)
        assert t.am_shift[0] > 0.0  # the controller keeps using the held estimate


def test_repeated_dropouts_open_the_loop_and_recover(model) -> None:
    engine = WalkEngine(model, BASE, calibration=ZERO_CAL)
    robot = SyntheticRobot(model, engine)
    engine.command(0.0, 0.0, 0.0)
    for _ in range(80):
        robot.step(robot.frame(pitch=0.02))
    limit = engine.attitude.config.max_consecutive_dropouts
    for k in range(limit):
        robot.step(None)
        assert engine.telemetry.mode == ("sensors_lost" if k == limit - 1 else "closed_loop")
    lost_at = engine.time
    assert engine.events[-1].kind == "sensors_lost"
    recovery = round(engine.config.safety.recovery_time / engine.period)
    for _ in range(recovery + 5):
        robot.step(robot.frame(pitch=0.02))
        t = engine.telemetry
        if t.mode == "sensors_lost":
            np.testing.assert_array_equal(t.am_shift, [0.0, 0.0])
            assert not t.exchange_delayed
    assert engine.status == "closed_loop" and engine.events[-1].kind == "sensors_recovered"
    assert engine.events[-1].time - lost_at == pytest.approx(
        engine.config.safety.recovery_time, abs=2.5 * engine.period)
    assert engine.walking  # the walk went on open loop meanwhile


# ------------------------------------------------------------------ falls
def test_a_fall_commands_the_safe_crouch(model) -> None:
    engine = WalkEngine(model, BASE, calibration=ZERO_CAL)
    robot = SyntheticRobot(model, engine)
    engine.command(0.1, 0.0, 0.0)
    for _ in range(100):
        robot.step(robot.frame())
    fall_tilt = engine.config.safety.fall_tilt
    outs, tilts = [], []
    # falling backwards at 3 rad/s: the fall is confirmed near cycle 30 and the crouch ramp
    # takes 30 more, so 80 cycles end with the ramp done whatever the exact detection cycle
    for k in range(1, 81):
        tilts.append(-3.0 * k * engine.period)
        outs.append(robot.step(robot.frame(pitch=tilts[-1], rate=(0.0, -3.0, 0.0))))
    states = [o.state for o in outs]
    first = states.index("fallen")
    beyond = next(k for k, a in enumerate(tilts) if -a > fall_tilt)
    confirm = engine.config.safety.fall_confirm_cycles
    assert beyond + confirm - 2 <= first <= beyond + confirm + 1  # sensor delay 0-1 cycle
    assert all(s == "fallen" for s in states[first:])
    assert engine.fallen and engine.events[-1].kind == "fallen"
    last = outs[-1]
    crouch = np.array([CROUCH_POSTURE.get(n, last.positions[i])
                       for i, n in enumerate(JOINT_NAMES)])
    np.testing.assert_allclose(last.positions, crouch, atol=1e-12)
    lower, upper = model.joint_limits()
    assert np.all(last.positions >= lower) and np.all(last.positions <= upper)
    assert np.all(last.stiffness[LEGS] == engine.config.safety.crouch_stiffness_legs)
    # the ramp is continuous: no joint jumps by more than its share of the ramp per cycle
    steps = np.abs(np.diff([o.positions for o in outs[first - 1:]], axis=0))
    ramp = max(1, round(engine.config.safety.crouch_duration / engine.period))
    assert steps.max() <= np.abs(crouch - outs[first - 1].positions).max() / ramp + 0.01
    # latched: readings back to upright, garbage or nothing change nothing until reset
    garbage = replace(robot.frame(), joint_positions=np.full(26, math.nan))
    for frame in (robot.frame(), garbage, None):
        out = robot.step(frame)
        assert out.state == "fallen" and out.is_finite()
    engine.reset()
    assert engine.status == "open_loop" and not engine.fallen
    assert engine.tick(None).state == "standing"


# ------------------------------------------------------------------ step timing
def test_step_timing_delays_a_late_exchange(model) -> None:
    """Walking on the spot with flat soles never delays; a CoM pushed toward the support's
    outer edge late in a step makes the controller hold the support (thesis 5.4)."""
    engine = WalkEngine(model, BASE, calibration=ZERO_CAL)
    robot = SyntheticRobot(model, engine)
    engine.command(0.0, 0.0, 0.0)
    for _ in range(150):
        robot.step(robot.frame())
        assert not engine.telemetry.exchange_delayed
    sched = engine.scheduler
    while sched.current_end - engine.telemetry.tick != 6:  # six cycles before an exchange
        robot.step(robot.frame())
    end_before = sched.current_end
    side = engine.telemetry.support
    outward = 1.0 if side == "left" else -1.0
    state = engine.com_state
    support = engine.support_pose()
    c, s = math.cos(support.yaw), math.sin(support.yaw)
    state[1, :] = (0.2 * outward * -s, 0.2 * outward * c)  # 0.2 m/s toward the outer edge
    engine.com_state = state
    delayed = 0
    for _ in range(6):
        robot.step(robot.frame())
        delayed += engine.telemetry.exchange_delayed
    assert delayed >= 1
    assert sched.current_end == end_before + delayed
    assert engine.telemetry.step_delay == pytest.approx(delayed * engine.period)
    off = WalkEngine(model, replace(BASE, step_timing=False), calibration=ZERO_CAL)
    assert off.config.step_timing is False


# ------------------------------------------------------------------ in simulation
def test_calibration_and_estimate_against_the_simulated_truth(model) -> None:
    """Thesis preset, seed 0. Standing, the engine calibrates the gyro offset that the
    simulator drew for this robot; walking on the spot from that calibration, the estimated
    support-sole tilt follows the simulator's true tilt (thesis 5.2)."""
    pytest.importorskip("mujoco")
    from naogait.model.transforms import roll_pitch
    from naogait.sim import Simulation

    sim = Simulation(model, preset="thesis", seed=0)
    standing = WalkEngine(model, BASE)
    sim.run(standing, 3.5)
    cal = standing.attitude.calibration
    assert cal is not None and standing.status == "closed_loop"
    true_offset = sim.sensor_path.errors.gyro_offset  # the simulated robot's gyro zero offset
    assert np.abs(true_offset).max() > 0.005  # there is something to calibrate
    # within 6 mrad/s (0.3 deg/s): the settling stance still creeps during the still window
    np.testing.assert_allclose(cal.gyro_offset, true_offset, atol=0.006)
    engine = WalkEngine(model, BASE, calibration=cal)
    errors = []

    def probe(sim, frame, cmd):
        t = engine.telemetry
        if t.closed_loop and t.state == "walking" and sim.time < 1.3:
            _, rot = sim.truth.sole_pose(sim.mj_data, t.support)
            errors.append(np.asarray(roll_pitch(rot)) - t.sole_tilt)

    sim.run(engine, 1.3, command=(0.0, 0.0, 0.0), on_cycle=probe)
    errors = np.array(errors)
    rms = np.degrees(np.sqrt(np.mean(errors**2, axis=0)))
    print(f"estimator RMS error, first 0.8 s of walking: roll {rms[0]:.2f} deg, "
          f"pitch {rms[1]:.2f} deg over {len(errors)} cycles")
    assert len(errors) > 60
    # measured 0.95 deg roll, 1.23 deg pitch (the 1 deg target is met in roll only): a bound
    # that catches a broken estimator (a sign error or a lost calibration gives several deg)
    assert np.all(rms < 1.5)
    assert np.abs(errors.mean(axis=0)).max() < math.radians(1.5)


# ------------------------------------------------------------------ gyro damping, start-up
def test_gyro_damping_offsets_the_ankles_while_calibrating_only(model) -> None:
    rate = (0.3, -0.4, 0.0)
    commands = {}
    for on in (True, False):
        engine = WalkEngine(model, replace(BASE, gyro_damping=on))
        robot = SyntheticRobot(model, engine)
        commands[on] = robot.step(robot.frame(rate=rate)).positions  # calibrating, standing
    diff = commands[True] - commands[False]
    gains = BASE.gyro_damping_control
    rot = model.forward_kinematics(
        np.array([engine.stance[n] for n in JOINT_NAMES]), "right").torso[:3, :3]
    w_sole = rot @ np.asarray(rate)
    for side in "LR":
        assert diff[JOINT_NAMES.index(f"{side}AnklePitch")] == pytest.approx(
            gains.ankle_pitch * w_sole[1], rel=1e-6)
        assert diff[JOINT_NAMES.index(f"{side}AnkleRoll")] == pytest.approx(
            gains.ankle_roll * w_sole[0], rel=1e-6)
    assert np.count_nonzero(diff) == 4
    # open loop reads no gyro at all; with the loop closed the AM controller acts instead
    for engine in (WalkEngine(model, replace(BASE, open_loop=True)),
                   WalkEngine(model, BASE, calibration=ZERO_CAL)):
        robot = SyntheticRobot(model, engine)
        np.testing.assert_array_equal(robot.step(robot.frame(rate=rate)).positions,
                                      commands[False])


def test_holding_command_recovers_the_command_a_sagged_robot_stands_under(model) -> None:
    """The worn soft-servo robot: the stance held for 2 s by soft servos sags; the holding
    command for the measured pose, with the servo model set to the gain that robot's servos
    have (21.1 N m/rad), is the stance that was commanded, not the measured pose."""
    pytest.importorskip("mujoco")
    from naogait.model.ik import walking_stance
    from naogait.model.kinematics import joint_vector
    from naogait.sim import HoldPose, Simulation

    sim = Simulation(model, preset="worn", seed=2)
    sim.run(HoldPose(model=model), 2.0)
    measured = sim.sensor_frame().joint_positions
    stance = joint_vector(walking_stance(model))
    from naogait.walk.compliance import ComplianceConfig

    engine = WalkEngine(model, WalkConfig(compliance_model=ComplianceConfig(kp=21.1)))
    hold = engine.holding_command(measured)
    sag = np.abs(measured - stance)[LEGS].max()
    assert sag > 0.04  # there is a sag to recover
    assert np.abs(hold - stance)[LEGS].max() < 0.3 * sag
    with pytest.raises(InvalidInput):
        engine.holding_command(np.zeros(3))
    # stiff servos: the measured pose itself (NaN readings: the stance)
    stiff = WalkEngine(model, WalkConfig().stiff_servos())
    partial = measured.copy()
    knee = JOINT_NAMES.index("LKneePitch")
    partial[knee] = math.nan
    out = stiff.holding_command(partial)
    assert out[knee] == stance[knee]
    others = [i for i in range(26) if i not in (knee, JOINT_NAMES.index("RHipYawPitch"))]
    np.testing.assert_array_equal(out[others], measured[others])
    # one HipYawPitch motor: the right reading follows the left one
    assert out[JOINT_NAMES.index("RHipYawPitch")] == measured[JOINT_NAMES.index("LHipYawPitch")]


def _walk_with_yaw_drift(model, config: WalkConfig, drift: float, seconds: float,
                         nan_gyro_z_every: int = 0) -> tuple[WalkEngine, float]:
    """Walk forward on a synthetic robot that turns as the plan does plus ``drift`` [rad/s].

    Returns the engine and the robot's true heading change [rad].
    """
    engine = WalkEngine(model, config, calibration=ZERO_CAL)
    robot = SyntheticRobot(model, engine)
    engine.command(0.1, 0.0, 0.0)
    heading, planned = 0.0, 0.0
    for k in range(round(seconds / engine.period)):
        t = engine.telemetry
        now = 0.0 if t is None else float(t.odometry[2])
        rate = (now - planned) / engine.period + (drift if engine.walking else 0.0)
        planned = now
        heading += rate * engine.period
        frame = robot.frame(rate=(0.0, 0.0, rate))
        if nan_gyro_z_every and k % nan_gyro_z_every == 0:
            frame = replace(frame, gyro=np.array([frame.gyro[0], frame.gyro[1], math.nan]))
        robot.step(frame)
    return engine, heading


def test_heading_hold_turns_the_plan_against_a_yaw_drift(model) -> None:
    """A robot that turns left at 0.05 rad/s more than its plan: the hold turns the plan right
    and the robot's heading stays within the steady error (drift / gain = 0.05 rad) plus the
    loop's overshoot; without it the robot turns by the whole drift."""
    engine, heading = _walk_with_yaw_drift(model, BASE, 0.05, 12.0)
    t = engine.telemetry
    assert t.heading_correction < 0.0
    # the measured heading is the robot's, and the reference (the plan without the
    # corrections) walks straight
    assert engine.heading.heading == pytest.approx(heading, abs=0.01)
    assert t.odometry[2] - engine.scheduler.turn_added(t.tick) == pytest.approx(0.0, abs=1e-9)
    assert abs(heading) < 0.12 and t.odometry[2] < -0.3
    off, drifted = _walk_with_yaw_drift(model, replace(BASE, heading=False), 0.05, 12.0)
    assert drifted > 0.4 and off.telemetry.odometry[2] == pytest.approx(0.0, abs=1e-9)
    assert off.telemetry.heading_correction == 0.0
    blind, _ = _walk_with_yaw_drift(model, WalkConfig.from_flags(open_loop=True, base=BASE),
                                    0.05, 6.0)
    assert blind.telemetry.odometry[2] == pytest.approx(0.0, abs=1e-9)


def test_heading_hold_skips_readings_without_gyro_z(model) -> None:
    """Every 7th frame without a yaw rate: the commands stay finite and the heading is held
    over the gap (it misses that cycle's rotation only)."""
    engine, heading = _walk_with_yaw_drift(model, BASE, 0.05, 8.0, nan_gyro_z_every=7)
    assert math.isfinite(engine.telemetry.heading_error)
    assert abs(engine.heading.heading - heading) < 0.05 * abs(heading) + 0.02
