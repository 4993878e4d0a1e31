"""Open-loop walk engine (thesis chapter 4): standing, walking, stopping, omnidirectional."""

from __future__ import annotations

import itertools
import math
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import naogait
from naogait.engine import WalkConfig, WalkEngine
from naogait.errors import InvalidCommand, InvalidInput
from naogait.model import JOINT_NAMES, NaoModel
from naogait.model.ik import IKStatus, walking_stance
from naogait.model.joints import LEG_JOINTS
from naogait.signals import SensorFrame

LEG_INDEX = [JOINT_NAMES.index(n) for n in LEG_JOINTS["left"] + LEG_JOINTS["right"]]

#: The engine without the servo-compliance feed-forward: its commands are the plan itself.
PLAN_CONFIG = WalkConfig(compliance=False)


@pytest.fixture(scope="module")
def model() -> NaoModel:
    return NaoModel.default()


@pytest.fixture(scope="module")
def engine(model) -> WalkEngine:
    """One shared engine; each test starts with ``engine.reset()``."""
    return WalkEngine(model, PLAN_CONFIG)


def _run(engine: WalkEngine, ticks: int, stand_at: int | None = None):
    telemetry, positions = [], []
    for i in range(ticks):
        if i == stand_at:
            engine.stand()
        out = engine.tick(None)
        assert out.is_finite()
        telemetry.append(engine.telemetry)
        positions.append(out.positions)
    return telemetry, np.array(positions)


def _support_and_swing(t):
    if t.support == "left":
        return t.left_sole, t.right_sole
    return t.right_sole, t.left_sole


def test_public_exports() -> None:
    assert naogait.WalkEngine is WalkEngine
    assert naogait.WalkConfig is WalkConfig


def test_new_engine_stands_in_the_walking_stance(model, engine) -> None:
    engine.reset()
    stance = walking_stance(model, 0.26)
    expected = np.array([stance[n] for n in JOINT_NAMES])
    telemetry, positions = _run(engine, 40)
    np.testing.assert_allclose(positions[-1], expected, atol=1e-6)
    assert all(t.state == "standing" for t in telemetry)
    out = engine.tick(None)
    assert out.state == "standing"
    # stiffness: legs 0.7, head and arms 0.3 (thesis 3.4.2)
    for i, name in enumerate(JOINT_NAMES):
        assert out.stiffness[i] == (0.7 if i in LEG_INDEX else 0.3), name
    t = engine.telemetry
    np.testing.assert_allclose(t.com, [0.0, 0.0, 0.26], atol=1e-12)
    np.testing.assert_allclose(t.odometry, 0.0, atol=1e-12)
    np.testing.assert_allclose(t.left_sole[:3, 3], [0.0, 0.05, 0.0], atol=1e-12)
    np.testing.assert_allclose(t.right_sole[:3, 3], [0.0, -0.05, 0.0], atol=1e-12)


def test_six_step_walk_tracks_the_zmp_and_ends_standing(model, engine) -> None:
    """Fig. 4.6: from standing, six steps, back to standing."""
    engine.reset()
    engine.command(0.1, 0.0, 0.0)
    telemetry, _ = _run(engine, 450, stand_at=89)
    started = sum(1 for t in telemetry if t.exchanged and t.phase == 0.0 and t.state == "walking")
    assert started == 6
    ref = np.array([t.zmp_ref for t in telemetry])
    mpc = np.array([t.zmp_mpc for t in telemetry])
    err = np.hypot(*(mpc - ref).T)
    rms, worst = float(np.sqrt(np.mean(err**2))), float(err.max())
    print(f"six-step walk ZMP tracking: RMS {rms * 1e3:.2f} mm, max {worst * 1e3:.2f} mm "
          f"(reference jumps of {2 * engine.limits.hip_half_width * 1e3:.0f} mm lateral)")
    assert rms < 0.010
    assert worst < 0.040
    # the reference is the support ankle while walking
    for t in telemetry:
        if t.state == "walking" and t.phase > 0.0:
            support, _ = _support_and_swing(t)
            np.testing.assert_allclose(t.zmp_ref, support[:2, 3], atol=1e-12)
    # ends standing: feet side by side, CoM at rest over their midpoint
    last = telemetry[-1]
    assert last.state == "standing"
    mid = 0.5 * (last.left_sole[:2, 3] + last.right_sole[:2, 3])
    np.testing.assert_allclose(last.com[:2], mid, atol=2e-4)
    assert np.abs(last.com_velocity).max() < 2e-3
    rel = np.linalg.inv(last.right_sole) @ last.left_sole
    np.testing.assert_allclose(rel[:3, 3], [0.0, 0.1, 0.0], atol=1e-12)
    assert last.odometry[0] == pytest.approx(0.02 + 3 * 0.025 + 0.005, abs=1e-9)


def test_com_plan_obeys_the_jerk_model(engine) -> None:
    """Each cycle is x_{k+1} = A x_k + B u_k with u_k the jerk implied by the accelerations."""
    engine.reset()
    engine.command(0.12, 0.04, 0.2)
    telemetry, _ = _run(engine, 200)
    dt = engine.period
    for a, b in itertools.pairwise(telemetry):
        u = (b.com_acceleration - a.com_acceleration) / dt
        pos = a.com[:2] + dt * a.com_velocity + dt**2 / 2 * a.com_acceleration + dt**3 / 6 * u
        vel = a.com_velocity + dt * a.com_acceleration + dt**2 / 2 * u
        np.testing.assert_allclose(b.com[:2], pos, atol=1e-12)
        np.testing.assert_allclose(b.com_velocity, vel, atol=1e-11)


def test_joint_targets_reach_the_plan(model, engine) -> None:
    """Forward kinematics of the emitted joints against the planned CoM and swing sole."""
    engine.reset()
    engine.command(0.1, -0.05, 0.3)
    telemetry, positions = _run(engine, 220)
    for t, q in list(zip(telemetry, positions, strict=True))[::7]:
        fk = model.forward_kinematics(q, t.support)
        support, swing = _support_and_swing(t)
        inv = np.linalg.inv(support)
        com_in_support = (inv @ np.r_[t.com, 1.0])[:3]
        assert np.linalg.norm(fk.com - com_in_support) < 1.5e-3  # one IK iteration per cycle
        other = "right" if t.support == "left" else "left"
        planned = inv @ swing
        np.testing.assert_allclose(fk.sole[other][:3, 3], planned[:3, 3], atol=1e-9)
        # yaw follows through stage 1's P-controller (thesis 3.14): a small lag while turning
        cos_angle = (np.trace(fk.sole[other][:3, :3].T @ planned[:3, :3]) - 1.0) / 2.0
        assert math.acos(min(1.0, cos_angle)) < 2e-3


_command = st.tuples(st.floats(-0.12, 0.22), st.floats(-0.12, 0.12), st.floats(-0.6, 0.6))


@settings(max_examples=10, deadline=None)
@given(st.lists(st.tuples(st.one_of(st.none(), _command), st.integers(20, 90)), min_size=1,
                max_size=4))
def test_property_ik_within_limits_every_cycle(model, engine, segments) -> None:
    engine.reset()
    lower, upper = model.joint_limits()
    for command, ticks in segments:
        if command is None:
            engine.stand()
        else:
            engine.command(*command)
        for _ in range(ticks):
            out = engine.tick(None)
            t = engine.telemetry
            assert out.is_finite()
            assert t.ik_status is IKStatus.OK, (t.ik_status, t.time)
            assert np.all(out.positions >= lower - 1e-12)
            assert np.all(out.positions <= upper + 1e-12)


def test_bad_commands_raise_and_keep_the_previous_one(engine) -> None:
    engine.reset()
    engine.command(0.1, 0.0, 0.1)
    for args, match in (((math.nan, 0.0, 0.0), "vx must be finite"),
                        ((0.0, math.inf, 0.0), "vy must be finite"),
                        ((0.0, 0.0, None), "vtheta must be a finite number")):  # fmt: skip
        with pytest.raises(InvalidCommand, match=match):
            engine.command(*args)
    engine.tick(None)
    assert engine.telemetry.command == (0.1, 0.0, 0.1)


def test_commands_are_clipped_and_reported(engine) -> None:
    engine.reset()
    limits = engine.command_limits
    clipped = engine.command(1.0, 0.0, 0.0)
    assert clipped.as_tuple() == pytest.approx((limits.forward, 0.0, 0.0))
    clipped = engine.command(-1.0, 0.0, 0.0)
    assert clipped.as_tuple() == pytest.approx((-limits.backward, 0.0, 0.0))
    clipped = engine.command(0.0, 0.0, 0.2)
    assert clipped.as_tuple() == (0.0, 0.0, 0.2)
    engine.tick(None)
    assert engine.telemetry.command == (0.0, 0.0, 0.2)


def test_zero_command_walks_on_the_spot(engine) -> None:
    engine.reset()
    engine.command(0.0, 0.0, 0.0)
    telemetry, _ = _run(engine, 200)
    assert telemetry[-1].state == "walking"
    swing_heights = [(_support_and_swing(t)[1])[2, 3] for t in telemetry]
    assert max(swing_heights) == pytest.approx(engine.config.swing.step_height, abs=1e-4)
    np.testing.assert_allclose(telemetry[-1].odometry, 0.0, atol=1e-12)


@pytest.mark.parametrize("command", [(0.1, 0.0, 0.0), (-0.08, 0.0, 0.0), (0.0, 0.06, 0.0),
                                     (0.0, -0.06, 0.0), (0.0, 0.0, 0.4), (0.08, 0.04, -0.25)])
def test_omnidirectional_speed_matches_the_command(engine, command) -> None:
    """In steady state the odometry moves at the commanded velocity (robot frame)."""
    engine.reset()
    engine.command(*command)
    telemetry, _ = _run(engine, 400)
    # four full stride pairs in steady state, sampled at step starts
    starts = [t for t in telemetry if t.exchanged and t.phase == 0.0]
    a, b = starts[-9], starts[-1]
    dt = b.time - a.time
    dyaw = b.odometry[2] - a.odometry[2]
    c, s = math.cos(a.odometry[2]), math.sin(a.odometry[2])
    dx, dy = b.odometry[0] - a.odometry[0], b.odometry[1] - a.odometry[1]
    local = (c * dx + s * dy, -s * dx + c * dy)
    assert dyaw / dt == pytest.approx(command[2], abs=1e-9)
    speed = math.hypot(command[0], command[1])
    if command[2] == 0.0:
        assert local[0] / dt == pytest.approx(command[0], abs=1e-9)
        assert local[1] / dt == pytest.approx(command[1], abs=1e-9)
    elif speed == 0.0:  # turning in place
        assert math.hypot(*local) < 1e-9
    else:  # the chord of the circle of radius |v| / |omega| travelled in dt; the leading
        # foot's offset (2 d_y sideways) turns with the heading, hence the wider tolerance
        chord = 2 * speed / abs(command[2]) * math.sin(abs(command[2]) * dt / 2)
        offset = 2 * abs(command[1]) * engine.planner.step_time
        assert math.hypot(*local) == pytest.approx(chord, abs=abs(dyaw) * offset + 1e-3)


def test_arc_closes_a_circle_of_radius_v_over_omega(engine) -> None:
    """Fig. 4.8: constant (vx, vtheta) goes round a circle of radius vx / vtheta."""
    engine.reset()
    vx, vtheta = 0.1, 0.3
    engine.command(vx, 0.0, vtheta)
    turn_ticks = round(2 * math.pi / vtheta / engine.period)
    telemetry, _ = _run(engine, 200 + turn_ticks + 60)
    steady = telemetry[200:]
    odo = np.array([t.odometry for t in steady])
    com = np.array([t.com[:2] for t in steady])

    def fit(points):  # algebraic circle fit: x^2 + y^2 + D x + E y + F = 0
        a = np.column_stack([points[:, 0], points[:, 1], np.ones(len(points))])
        d, e, f = np.linalg.lstsq(a, -(points**2).sum(axis=1), rcond=None)[0]
        centre = np.array([-d / 2, -e / 2])
        return centre, math.sqrt(centre @ centre - f)

    expected = vx / vtheta
    centre, radius = fit(odo[:, :2])
    _, com_radius = fit(com)
    print(f"arc: odometry radius {radius:.4f} m, CoM radius {com_radius:.4f} m, "
          f"expected {expected:.4f} m")
    assert radius == pytest.approx(expected, rel=0.01)
    assert com_radius == pytest.approx(expected, rel=0.03)
    # the path goes once round the circle (it closes): the polar angle about the centre
    # covers 2 pi and follows the heading (tangent to the circle)
    polar = np.unwrap(np.arctan2(odo[:, 1] - centre[1], odo[:, 0] - centre[0]))
    assert polar[-1] - polar[0] >= 2 * math.pi
    lag = polar - odo[:, 2]
    assert np.abs(lag - lag.mean()).max() < 0.08
    assert lag.mean() % (2 * math.pi) == pytest.approx(1.5 * math.pi, abs=0.08)
    assert np.abs(np.hypot(*(odo[:, :2] - centre).T) - radius).max() < 0.003


def test_delay_exchange_holds_the_support_one_more_cycle(engine) -> None:
    engine.reset()
    engine.command(0.1, 0.0, 0.0)
    _run(engine, 90)
    assert engine.telemetry.phase > 0.0
    remaining = engine.scheduler.current_end - engine.scheduler.current_start
    assert engine.delay_exchange()
    ref_before = engine.telemetry.zmp_ref.copy()
    ticks_left = engine.scheduler.current_end - (engine.telemetry.tick)
    assert remaining + 1 == engine.scheduler.current_end - engine.scheduler.current_start
    more, _ = _run(engine, ticks_left)
    # the delayed cycle: the swing foot is down on its target, the support has not changed
    last_in_step = more[-2]
    _, swing = _support_and_swing(last_in_step)
    np.testing.assert_allclose(swing, last_in_step.swing_target, atol=1e-15)
    np.testing.assert_allclose(last_in_step.zmp_ref, ref_before)
    assert more[-1].exchanged and more[-1].support != last_in_step.support


def test_nao_v6_cycle(model) -> None:
    engine = WalkEngine(model, replace(WalkConfig.nao_v6(), compliance=False))
    assert engine.period == 0.012 and engine.horizon == 83
    assert engine.mpc_x.period == 0.012
    assert engine.planner.duration_ticks == 21
    engine.command(0.1, 0.0, 0.0)
    telemetry, _ = _run(engine, 200)
    assert all(t.ik_status is IKStatus.OK for t in telemetry)
    assert telemetry[-1].time == pytest.approx(200 * 0.012)


def test_config_overrides_reach_the_stages(model) -> None:
    cfg = PLAN_CONFIG
    cfg = replace(cfg, swing=replace(cfg.swing, step_height=0.012),
                  stiffness=replace(cfg.stiffness, legs=0.9))
    engine = WalkEngine(model, cfg)
    engine.command(0.0, 0.0, 0.0)
    telemetry, _ = _run(engine, 120)
    heights = [_support_and_swing(t)[1][2, 3] for t in telemetry]
    assert max(heights) == pytest.approx(0.012, abs=1e-4)
    assert engine.tick(None).stiffness[LEG_INDEX[0]] == 0.9


def test_com_state_is_writable_and_ik_trouble_is_recorded(engine) -> None:
    engine.reset()
    _run(engine, 5)
    state = engine.com_state
    assert state.shape == (3, 2)
    shifted = state.copy()
    shifted[0, 0] += 0.01
    engine.com_state = shifted
    np.testing.assert_allclose(engine.mpc_x.state[0], state[0, 0] + 0.01)
    # a CoM far out of reach: finite output, the IK's status in telemetry
    far = state.copy()
    far[0, :] = (0.5, 0.5)
    engine.com_state = far
    out = engine.tick(None)
    assert out.is_finite()
    assert engine.telemetry.ik_status is not IKStatus.OK
    with pytest.raises(InvalidInput, match=r"com_state must be a finite \(3, 2\) array"):
        engine.com_state = np.zeros(3)


def test_com_shift_in_the_support_frame(engine) -> None:
    engine.reset((0.0, 0.0, 0.7))
    engine.command(0.0, 0.0, 0.0)
    _run(engine, 80)  # walking on the spot: a support foot rotated by 0.7 rad in the world
    support = engine.support_pose()
    before = engine.com_state
    engine.shift_com_in_support(0.01, -0.002)
    after = engine.com_state
    delta_world = after[0] - before[0]
    c, s = math.cos(support.yaw), math.sin(support.yaw)
    delta_support = (c * delta_world[0] + s * delta_world[1],
                     -s * delta_world[0] + c * delta_world[1])
    assert delta_support == pytest.approx((0.01, -0.002), abs=1e-15)
    np.testing.assert_array_equal(after[1:], before[1:])  # velocity, acceleration unchanged
    with pytest.raises(InvalidInput, match="shift must be finite"):
        engine.shift_com_in_support(math.nan, 0.0)


def test_reset_returns_to_standing(model, engine) -> None:
    engine.command(0.1, 0.0, 0.0)
    _run(engine, 150)
    engine.reset((1.0, 2.0, 0.5))
    t, positions = _run(engine, 30)
    assert t[-1].state == "standing" and t[-1].command is None
    np.testing.assert_allclose(t[-1].odometry, [1.0, 2.0, 0.5], atol=1e-12)
    np.testing.assert_allclose(t[-1].com[:2], [1.0, 2.0], atol=1e-12)
    stance = walking_stance(model, 0.26)
    np.testing.assert_allclose(positions[-1], [stance[n] for n in JOINT_NAMES], atol=1e-6)
    with pytest.raises(InvalidInput, match="odometry must be finite"):
        engine.reset((0.0, math.nan, 0.0))
    with pytest.raises(InvalidInput, match=r"odometry must be \(x, y, theta\)"):
        engine.reset((0.0, 0.0))


def test_frame_argument(engine) -> None:
    engine.reset()
    frame = SensorFrame(time=0.0, joint_positions=np.zeros(26), gyro=np.zeros(3),
                        accel=np.array([0.0, 0.0, 9.81]), fsr=np.zeros(8))
    assert engine.tick(frame).is_finite()
    with pytest.raises(InvalidInput, match="frame must be a SensorFrame or None"):
        engine.tick({"gyro": [0, 0, 0]})


def test_bad_config_raises(model) -> None:
    with pytest.raises(InvalidInput, match="period must be a positive number"):
        WalkEngine(model, WalkConfig(period=0.0))
    cfg = PLAN_CONFIG
    with pytest.raises(InvalidInput, match="not reachable"):
        WalkEngine(model, replace(cfg, posture=replace(cfg.posture, com_height=0.40)))
