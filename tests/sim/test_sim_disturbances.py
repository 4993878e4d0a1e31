"""Disturbances against physics: impulse-momentum, pendulum energy, tilt geometry."""

from __future__ import annotations

import math

import numpy as np
import pytest
from sim_helpers import MODEL

from naogait.errors import InvalidInput
from naogait.sim import HoldPose, PendulumBall, Push, Simulation, TiltRelease


def _floating(sim: Simulation) -> None:
    """No gravity and the robot lifted off the floor: its momentum changes only by pushes."""
    sim.mj_model.opt.gravity[:] = 0.0


@pytest.mark.parametrize(("direction", "unit"), [
    ("left", (0.0, 1.0)), (math.pi, (-1.0, 0.0)), ((1.0, 1.0), (0.7071, 0.7071)),
])  # fmt: skip
def test_push_delivers_its_impulse(direction: object, unit: tuple[float, float]) -> None:
    """Impulse-momentum: a free-floating robot pushed with J gains M dv = J."""
    sim = Simulation(MODEL, preset="ideal", seed=0)
    _floating(sim)
    mass = sim.mj_model.body_mass[sim.index.robot_bodies].sum()
    com = []

    def record(s: Simulation, frame, cmd) -> None:
        com.append(s.truth.com(s.mj_data))

    push = Push(0.2, 0.8, direction, height=0.3, duration=0.1)
    # lift the robot a metre before the run starts
    orig_reset = sim.reset

    def reset(pose=None) -> None:
        orig_reset(pose)
        sim.mj_data.qpos[sim.index.root_qadr + 2] += 1.0

    sim.reset = reset  # type: ignore[method-assign]
    sim.run(HoldPose(), 0.6, disturbances=[push], on_cycle=record)
    com = np.array(com)
    velocity = (com[-1] - com[-11]) / (10 * sim.period)
    np.testing.assert_allclose(mass * velocity[:2], 0.8 * np.array(unit), atol=0.01)
    # no vertical impulse, up to the O(dt) momentum error of semi-implicit Euler on a
    # spinning free body (about 3 % of J at a 3.3 ms step)
    assert abs(mass * velocity[2]) < 0.04


def test_push_bad_arguments() -> None:
    with pytest.raises(InvalidInput, match="impulse"):
        Push(0.0, -1.0)
    with pytest.raises(InvalidInput, match="duration"):
        Push(0.0, 1.0, duration=0.0)
    with pytest.raises(InvalidInput, match="direction must be one of"):
        Push(0.0, 1.0, "up")
    with pytest.raises(InvalidInput, match="horizontal"):
        Push(0.0, 1.0, (0.0, 0.0, 1.0))
    with pytest.raises(InvalidInput, match="must not be zero"):
        Push(0.0, 1.0, (0.0, 0.0))
    with pytest.raises(InvalidInput, match="height"):
        Push(0.0, 1.0, height=-0.1)
    with pytest.raises(InvalidInput, match="time must be a finite"):
        Push(math.nan, 1.0)


def test_pendulum_ball_energy_and_impact() -> None:
    """The 450 g ball released from 430 mm reaches the robot at sqrt(2 g h) = 2.9 m/s about a
    quarter period (pi/2 sqrt(L/g) ~ 1.0 s) later, at the impact height."""
    sim = Simulation(MODEL, preset="ideal", seed=0)
    ball = PendulumBall(time=0.2)
    mass, _, length = sim.ball_parameters()
    h = ball.drop_height(mass)
    assert h == pytest.approx(0.428, abs=0.002)
    samples = []

    def track(s: Simulation, frame, cmd) -> None:
        d = s.mj_data
        samples.append((s.time, abs(d.qvel[s.index.ball_dof]) * length,
                        d.xpos[s.index.ball_body][2]))

    result = sim.run(HoldPose(), 1.6, disturbances=[ball], on_cycle=track)
    impacts = [e.time for e in result.events if e.kind == "ball_impact"]
    assert len(impacts) == 1
    assert impacts[0] - 0.2 == pytest.approx(math.pi / 2 * math.sqrt(length / 9.81), abs=0.05)
    t = np.array([s[0] for s in samples])
    k = int(np.searchsorted(t, impacts[0])) - 2  # the cycle before contact
    speed, z = samples[k][1], samples[k][2]
    assert speed == pytest.approx(math.sqrt(2 * 9.81 * h), rel=0.02)
    assert 0.5 * mass * speed**2 == pytest.approx(1.89, rel=0.04)
    assert z == pytest.approx(0.29, abs=0.005)


def test_pendulum_ball_pushes_the_robot_forward() -> None:
    """A hit in the back moves the torso forward (thesis preset, robot held in its stance)."""
    sim = Simulation(MODEL, preset="thesis", seed=0)
    result = sim.run(HoldPose(), 1.8, disturbances=[PendulumBall(time=0.1, side="back")])
    impact = next(e.time for e in result.events if e.kind == "ball_impact")
    t = result.log["time"]
    before = result.log["torso_pos"][t < impact][-1, 0]
    after = result.log["torso_pos"][(t > impact) & (t < impact + 0.15), 0].max()
    assert after > before + 0.002


def test_pendulum_ball_bad_arguments() -> None:
    with pytest.raises(InvalidInput, match="side must be one of"):
        PendulumBall(side="top")
    with pytest.raises(InvalidInput, match="energy"):
        PendulumBall(energy=0.0)
    sim = Simulation(MODEL, preset="ideal", seed=0)
    with pytest.raises(InvalidInput, match="above its"):
        sim.run(HoldPose(), 0.1, disturbances=[PendulumBall(energy=100.0)])


def test_tilt_release_starts_on_the_outer_edge() -> None:
    sim = Simulation(MODEL, preset="ideal", seed=0)
    sim.reset()
    TiltRelease(math.radians(15.0), "roll", "left").start(sim)
    d = sim.mj_data
    from naogait.model.transforms import roll_pitch

    roll, _ = roll_pitch(sim.truth.torso_rotation(d))
    assert math.degrees(roll) == pytest.approx(-15.0, abs=1e-6)  # leaning to the left
    assert sim.truth.sole_bottom(d, "left") == pytest.approx(0.0, abs=1e-9)
    assert sim.truth.sole_bottom(d, "right") > 0.02  # the right foot is lifted


def test_tilt_release_recovers_below_the_tipping_angle_and_falls_beyond() -> None:
    """Static tipping about the outer edge happens where the CoM passes over it:
    atan(edge offset / CoM height) = atan(0.102 / 0.26) = 21 deg."""
    edge = 0.05 + MODEL.foot.outer_y
    tipping = math.degrees(math.atan2(edge, 0.26))
    assert 19.0 < tipping < 23.0
    small = Simulation(MODEL, preset="ideal", seed=0).run(
        HoldPose(), 2.0, disturbances=[TiltRelease(math.radians(8.0))])
    assert not small.fell
    assert np.all(small.log["foot_force"][-20:] > 5.0)  # back on both feet
    large = Simulation(MODEL, preset="ideal", seed=0).run(
        HoldPose(), 2.0, disturbances=[TiltRelease(math.radians(35.0))])
    assert large.fell


def test_tilt_release_bad_arguments() -> None:
    with pytest.raises(InvalidInput, match="at most 80 deg"):
        TiltRelease(math.radians(85.0))
    with pytest.raises(InvalidInput, match="axis must be"):
        TiltRelease(0.2, axis="yaw")
    with pytest.raises(InvalidInput, match="edge for axis 'roll'"):
        TiltRelease(0.2, edge="front")
    with pytest.raises(InvalidInput, match="angle"):
        TiltRelease(-0.2)


def test_a_disturbance_does_not_read_the_state_left_under_its_id_by_another() -> None:
    # The soak drops finished disturbances; Python may give a new one the id of a dropped
    # one whose state is still in the run's table (a push once read a ball's state there).
    from naogait.sim.disturbances import _BallState

    sim = Simulation(MODEL, preset="ideal", seed=0)
    hold = HoldPose(period=sim.period)
    push = Push(0.0, 1.0, "left", duration=0.1)
    ball = PendulumBall(5.0, side="back", energy=1.0)
    gone = object()
    sim.disturbance_state[id(push)] = (gone, _BallState())
    sim.disturbance_state[id(ball)] = (gone, _BallState(impact=0.0))
    for _ in range(3):
        for dist in (push, ball):
            dist.before_cycle(sim)
        sim.apply(hold.tick(sim.sensor_frame()))
        sim.advance()
        for dist in (push, ball):
            dist.after_cycle(sim)
    owner, angle = sim.disturbance_state[id(push)]
    assert owner is push and math.isfinite(angle)  # the push's own world direction
    assert sim.disturbance_state[id(ball)][0] is gone  # not released: the stale entry unread
    assert not any(e.kind == "ball_caught" for e in sim.events)
