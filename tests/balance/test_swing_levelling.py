"""Swing-foot levelling (:mod:`naogait.balance.swing_levelling`).

The learning law against a synthetic plant whose swing sole hangs by a known tilt plus the
offset commanded (the fixed point is known in closed form); the offset profile over the
steps; the bad-input paths; and, with physics as the reference, the loaded sole's tilt in
the simulator with the levelling on and off.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from naogait.balance.swing_levelling import SwingLevelling, SwingLevellingConfig
from naogait.errors import InvalidInput
from naogait.model.joints import JOINT_INDEX
from naogait.model.transforms import roll_pitch, rot_x, rot_y

STEP_CYCLES = 25
HANG = {"left": math.radians(-3.5), "right": math.radians(3.2)}


def ankle_roll(side: str) -> int:
    return JOINT_INDEX[("L" if side == "left" else "R") + "AnkleRoll"]


def walk(levelling: SwingLevelling, steps: int, hang=HANG, noise: float = 0.0, seed: int = 0):
    """Steps alternating from a right swing; the swing sole's roll is its hang plus the
    ankle-roll offset commanded (the sole turns with its ankle). Returns the commands and the
    swing roll at each cycle."""
    rng = np.random.default_rng(seed)
    zero = np.zeros(26)
    commands, tilts = [], []
    for k in range(steps):
        swing = "right" if k % 2 == 0 else "left"
        for i in range(STEP_CYCLES):
            phase = i / STEP_CYCLES
            last = commands[-1] if commands else zero
            tilt = hang[swing] + last[ankle_roll(swing)] + rng.normal(0.0, noise)
            commands.append(levelling.step(zero, swing, phase, tilt))
            tilts.append(tilt)
    return np.array(commands), np.array(tilts)


def test_the_offsets_converge_to_the_hang_at_the_learning_rate():
    levelling = SwingLevelling()
    alpha = levelling.config.learning_rate
    walk(levelling, 2 * 12)
    # a swing is learnt from when the next one starts: 12 right swings, 11 left ones so far
    for side, n in (("right", 12), ("left", 11)):
        # fixed point d = -e0; after n learning steps the error left is (1 - alpha)^n e0
        expected = -HANG[side] * (1.0 - (1.0 - alpha) ** n)
        assert levelling.offsets[side] == pytest.approx(expected, abs=1e-9)


def test_the_learnt_offset_lands_the_sole_flat():
    levelling = SwingLevelling()
    _, tilts = walk(levelling, 2 * 15)
    landing = [k * STEP_CYCLES + round(0.69 * STEP_CYCLES) for k in range(26, 30)]
    assert np.max(np.abs(tilts[landing])) < math.radians(0.01)
    # the first swing had no offset: it hung by the full amount
    assert abs(tilts[round(0.5 * STEP_CYCLES)] - HANG["right"]) < 1e-12


def test_noise_moves_the_offset_by_less_than_the_noise():
    levelling = SwingLevelling()
    walk(levelling, 2 * 40, noise=math.radians(1.0), seed=3)
    for side in ("left", "right"):
        assert abs(levelling.offsets[side] + HANG[side]) < math.radians(0.5)


def test_the_offset_profile_over_a_swing_and_the_support_after_it():
    levelling = SwingLevelling()
    c = levelling.config
    commands, _ = walk(levelling, 2 * 12)
    d = levelling.offsets["right"]
    # the right leg's ankle roll in the last right swing (step 22) and the support after it
    swing = commands[22 * STEP_CYCLES:23 * STEP_CYCLES, ankle_roll("right")]
    support = commands[23 * STEP_CYCLES:24 * STEP_CYCLES, ankle_roll("right")]
    phase = np.arange(STEP_CYCLES) / STEP_CYCLES
    w_swing = np.minimum(1.0, phase / c.ramp_in)
    w_support = np.maximum(0.0, 1.0 - phase / c.support_fade)
    # the offset learnt after step 22 applies from the support of step 23 on
    d_before = d + c.learning_rate * (HANG["right"] + d) / (1.0 - c.learning_rate)
    np.testing.assert_allclose(swing, w_swing * d_before, atol=1e-9)
    np.testing.assert_allclose(support, w_support * d, atol=1e-9)
    assert swing[0] == 0.0 and support[-1] == 0.0


def test_no_measurement_no_learning_and_the_offsets_stay_applied():
    levelling = SwingLevelling()
    walk(levelling, 2 * 6)
    zero = np.zeros(26)
    levelling.step(zero, "right", 0.0, None)  # the last swing (left) is learnt
    learnt = levelling.offsets
    for k in range(4):
        swing = "right" if k % 2 == 0 else "left"
        for i in range(STEP_CYCLES):
            out = levelling.step(zero, swing, i / STEP_CYCLES, None)
            assert np.all(np.isfinite(out))
        levelling.step(zero, swing, 0.5, math.nan)  # a NaN is not learnt
    assert levelling.offsets == learnt
    # standing: the command passes through untouched
    assert levelling.step(zero, None, 0.0, 0.1) is zero
    levelling.reset()
    assert levelling.offsets == {"left": 0.0, "right": 0.0}


def test_the_offset_is_clipped():
    levelling = SwingLevelling(SwingLevellingConfig(max_offset=math.radians(2.0)))
    walk(levelling, 2 * 12)
    assert abs(levelling.offsets["right"]) == pytest.approx(math.radians(2.0))
    # only the ankle roll is offset
    commands, _ = walk(levelling, 4)
    moved = np.flatnonzero(np.any(commands != 0.0, axis=0))
    assert set(moved) == {ankle_roll("left"), ankle_roll("right")}


def test_roll_pitch_inverts_the_estimators_rotation():
    for roll, pitch in ((0.03, -0.05), (-0.2, 0.1), (0.0, 0.0)):
        assert roll_pitch(rot_y(pitch) @ rot_x(roll)) == pytest.approx((roll, pitch))


@pytest.mark.parametrize("bad", [{"learning_rate": 0.0}, {"learning_rate": 1.5},
                                 {"ramp_in": 0.5}, {"landing_phase": 0.3},
                                 {"landing_phase": 1.0}, {"support_fade": 0.0},
                                 {"max_offset": math.nan}])  # fmt: skip
def test_bad_settings_are_refused(bad):
    with pytest.raises(InvalidInput, match="SwingLevellingConfig"):
        SwingLevellingConfig(**bad)


SIM_SEEDS = (3, 4)  # fixed before any run


@pytest.mark.parametrize("seed", SIM_SEEDS)
def test_the_loaded_sole_stays_flat_with_the_levelling(seed):
    """Physics: the simulator's true support-sole tilt, walking on the spot (thesis preset,
    AM alone), with and without the levelling."""
    pytest.importorskip("mujoco")
    from dataclasses import replace

    from naogait.engine import WalkEngine
    from naogait.experiments import rig
    from naogait.model import NaoModel
    from naogait.sim import Simulation

    model = NaoModel.default()
    p95 = {}
    for on in (False, True):
        config = replace(rig.controller_config("am")[0], swing_levelling=on)
        engine = WalkEngine(model, config)
        sim = Simulation(model, preset="thesis", seed=seed)
        tilt: list[float] = []

        def on_cycle(s, frame, cmd, engine=engine, tilt=tilt) -> None:
            t = engine.telemetry
            if t is not None and t.state == "walking" and s.time > 8.5:
                _, rot = s.truth.sole_pose(s.mj_data, t.support)
                tilt.append(math.hypot(*roll_pitch(rot)))

        result = sim.run(engine, 12.0, on_cycle=on_cycle,
                         command=[(0.0, None), (6.5, (0.0, 0.0, 0.0))])  # fmt: skip
        assert not result.fell
        p95[on] = math.degrees(float(np.percentile(tilt, 95)))
    assert p95[False] > 3.0  # the foot lands on its outer edge
    assert p95[True] < 2.0 and p95[True] < 0.6 * p95[False]


def test_the_stage_learns_nothing_from_a_nan_encoder_or_an_invalid_estimate():
    """Bad input at the stage: a NaN swing-leg reading or an estimate that is not valid is
    not measured (no roll learnt), and the command stays finite."""
    from types import SimpleNamespace

    from naogait.balance.supervisor import LoopMode
    from naogait.engine.stages.joints import SwingLevellingStage
    from naogait.model import NaoModel
    from naogait.model.kinematics import FastLegKinematics

    model = NaoModel.default()
    stance = np.zeros(26)
    stance[ankle_roll("right")] = 0.05  # the swing sole rolled: something to learn
    stage = SwingLevellingStage(SwingLevelling(), FastLegKinematics(model, stance))
    good = SimpleNamespace(roll=0.0, pitch=0.0, valid=True,
                           sole_in_ground=lambda: np.eye(3))  # fmt: skip
    invalid = SimpleNamespace(roll=0.0, pitch=0.0, valid=False,
                              sole_in_ground=lambda: np.eye(3))  # fmt: skip
    nan_leg = stance.copy()
    nan_leg[ankle_roll("right") - 2] = math.nan  # the right knee's reading

    def record(phase, attitude, joints, swing_side="left"):
        return SimpleNamespace(loop_mode=LoopMode.CLOSED_LOOP, attitude=attitude,
                               sensor_frame=SimpleNamespace(joint_positions=joints),
                               torso_rows=((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0)),
                               support_side=swing_side,
                               step=object(), step_phase=phase, damped_positions=stance)

    for attitude, joints in ((good, nan_leg), (invalid, stance)):
        stage.reset(None)
        for i in range(25):  # one right swing (left support), then the next step
            r = record(i / 25, attitude, joints)
            stage.update(r)
            assert np.all(np.isfinite(r.levelled_positions))
        stage.update(record(0.0, attitude, joints, swing_side="right"))
        assert stage.levelling.offsets == {"left": 0.0, "right": 0.0}
    # the same swing with good readings is measured and learnt
    stage.reset(None)
    for i in range(25):
        stage.update(record(i / 25, good, stance))
    stage.update(record(0.0, good, stance, swing_side="right"))
    assert stage.levelling.offsets["right"] == pytest.approx(-0.5 * 0.05, abs=1e-9)


# ---------------------------------------------------------------------------- the pitch, eq. (3)


def ankle_pitch(side: str) -> int:
    return JOINT_INDEX[("L" if side == "left" else "R") + "AnklePitch"]


def test_the_pitch_feedback_law():
    c = SwingLevellingConfig()
    levelling = SwingLevelling(c)
    deg = math.radians
    for pitch in (deg(5.0), deg(-7.5), deg(3.01), deg(13.0)):
        expected = -c.pitch_gain * math.copysign(abs(pitch) - c.pitch_deadband, pitch)
        assert levelling.pitch_offset(pitch) == pytest.approx(expected, abs=1e-15)
    for far in (deg(14.0), deg(-40.0), deg(90.0)):  # bounded: a falling robot's estimate
        assert levelling.pitch_offset(far) == -math.copysign(c.max_pitch_offset, far)
    for quiet in (0.0, deg(2.99), -c.pitch_deadband, None, math.nan, math.inf):
        assert levelling.pitch_offset(quiet) == 0.0
    off = SwingLevelling(SwingLevellingConfig(pitch_gain=0.0))
    assert not off.holds_pitch and off.pitch_offset(deg(20.0)) == 0.0
    assert levelling.holds_pitch


def test_the_pitch_offset_goes_to_the_swing_ankle_pitch_in_every_phase():
    levelling = SwingLevelling()
    zero = np.zeros(26)
    pitch = math.radians(6.0)
    for swing in ("left", "right"):
        for phase in (0.0, 0.35, 0.99):
            out = levelling.step(zero, swing, phase, None, pitch)
            moved = np.flatnonzero(out)
            assert list(moved) == [ankle_pitch(swing)]
            assert out[ankle_pitch(swing)] == levelling.pitch_offset(pitch)
    assert levelling.step(zero, "left", 0.5, None, math.radians(1.0)) is zero  # in the band
    assert levelling.step(zero, None, 0.5, None, pitch) is zero  # no step: nothing


def test_the_command_written_into_a_buffer_is_the_new_arrays():
    """``out=``: the same command as a new array, in the buffer; the input left as it was."""
    rng = np.random.default_rng(0)
    with_buffer, without = SwingLevelling(), SwingLevelling()
    buffer = np.full(26, math.nan)
    for step in range(6):  # learn some roll, then apply it through swings
        swing = ("left", "right")[step % 2]
        for phase in np.linspace(0.0, 0.99, 25):
            positions = rng.normal(0.0, 0.3, 26)
            before = positions.copy()
            roll = float(rng.normal(0.03, 0.01))
            pitch = float(rng.normal(0.0, 0.1))
            expected = without.step(positions, swing, phase, roll, pitch)
            got = with_buffer.step(positions, swing, phase, roll, pitch, out=buffer)
            np.testing.assert_array_equal(positions, before)
            if expected is positions:
                assert got is positions
            else:
                assert got is buffer
                assert got.tobytes() == expected.tobytes()
    assert with_buffer.offsets == without.offsets != {"left": 0.0, "right": 0.0}
    # a buffer the compiled copy declines (another dtype) is written by numpy
    single = np.zeros(26, dtype=np.float32)
    got = with_buffer.step(positions, swing, 0.5, None, 0.2, out=single)
    assert got is single
    np.testing.assert_allclose(got, without.step(positions, swing, 0.5, None, 0.2), atol=1e-6)


def test_the_stage_levels_the_pitched_swing_sole_by_the_models_own_kinematics():
    """The stage's pitch, measured through its fast leg chain, and the offset it commands,
    checked with the model's generic forward kinematics: the commanded offset turns the
    swing sole back toward the ground by k (|p| - p_0)."""
    from types import SimpleNamespace

    from naogait.balance.supervisor import LoopMode
    from naogait.engine.stages.joints import SwingLevellingStage
    from naogait.model import NaoModel
    from naogait.model.ik import walking_stance
    from naogait.model.kinematics import FastLegKinematics, joint_vector

    model = NaoModel.default()
    stance = joint_vector(walking_stance(model))
    c = SwingLevellingConfig()
    for tip in (math.radians(7.0), math.radians(-6.0)):
        q = stance.copy()
        q[ankle_pitch("right")] += tip  # the right (swing) sole pitched
        fk = model.forward_kinematics(q, support="left")
        before = roll_pitch(fk.sole["right"][:3, :3])[1]
        assert abs(before) > c.pitch_deadband + math.radians(2.0)
        stage = SwingLevellingStage(SwingLevelling(c), FastLegKinematics(model, stance))
        record = SimpleNamespace(
            loop_mode=LoopMode.CLOSED_LOOP,
            attitude=SimpleNamespace(roll=0.0, pitch=0.0, valid=True),  # the support sole flat
            sensor_frame=SimpleNamespace(joint_positions=q),
            torso_rows=tuple(map(tuple, fk.torso[:3, :3].tolist())), support_side="left",
            step=object(),
            step_phase=0.2, damped_positions=q)  # fmt: skip
        stage.update(record)
        command = record.levelled_positions
        offset = command[ankle_pitch("right")] - q[ankle_pitch("right")]
        assert np.flatnonzero(command != q).tolist() == [ankle_pitch("right")]
        after = roll_pitch(model.forward_kinematics(command, support="left")
                           .sole["right"][:3, :3])[1]  # fmt: skip
        expected = before - c.pitch_gain * math.copysign(abs(before) - c.pitch_deadband,
                                                         before)  # fmt: skip
        assert after == pytest.approx(expected, abs=1e-6)
        assert abs(after) < abs(before) and offset * before < 0.0


@pytest.mark.parametrize("bad", [{"pitch_gain": -0.1}, {"pitch_gain": math.nan},
                                 {"pitch_gain": True}, {"pitch_deadband": -0.01},
                                 {"pitch_deadband": math.inf}, {"max_pitch_offset": -0.1},
                                 {"max_pitch_offset": math.nan}])  # fmt: skip
def test_bad_pitch_settings_are_refused(bad):
    with pytest.raises(InvalidInput, match="SwingLevellingConfig"):
        SwingLevellingConfig(**bad)


PUSH_SEEDS = (0, 1, 2, 3)  # fixed before any run (training seeds)


def test_a_forward_push_that_fells_the_walk_is_survived_with_the_pitch_fed_back():
    """Physics: on the spot, the engine's defaults for the thesis robot, pushed forward by
    1.5 N s (the swing toe stubs without eq. (3)); the same robots with the pitch feedback
    on and off."""
    pytest.importorskip("mujoco")
    from dataclasses import replace

    from naogait.engine import WalkEngine
    from naogait.model import NaoModel
    from naogait.sim import Push, Simulation, walk_config_for

    model = NaoModel.default()
    fell = {}
    for gain in (0.0, SwingLevellingConfig().pitch_gain):
        base = walk_config_for("thesis")
        config = replace(base, swing_levelling_control=replace(base.swing_levelling_control,
                                                               pitch_gain=gain))
        fell[gain] = []
        for seed in PUSH_SEEDS:
            sim = Simulation(model, preset="thesis", seed=seed)
            result = sim.run(WalkEngine(model, config), 8.5,
                             command=[(0.0, None), (1.5, (0.0, 0.0, 0.0))],
                             disturbances=[Push(5.0, 1.5, 0.0)], stop_after_fall=0.0)
            assert not (result.fell and result.fall_time < 5.0)  # fell to the push
            fell[gain].append(result.fell)
    without, with_ = fell[0.0], fell[SwingLevellingConfig().pitch_gain]
    assert sum(with_) < sum(without)
    assert any(a and not b for a, b in zip(without, with_, strict=True))  # a walk rescued
