"""The scalar fast paths of the joint-command end of the cycle against their numpy formulas.

The swing sole's roll (eq. (1) of :mod:`naogait.balance.swing_levelling`) with the support
sole's rotation written out, the clip of the joint command, and the telemetry record built from one
array per cycle: each against the numpy expression it replaces, on random inputs or on a
closed-loop walk.
"""

from __future__ import annotations

import copy
import math
from types import SimpleNamespace

import numpy as np
import pytest

from naogait.balance.supervisor import LoopMode
from naogait.balance.swing_levelling import SwingLevelling
from naogait.engine import WalkEngine
from naogait.engine.stages import joints as joint_stages
from naogait.engine.stages.joints import SwingLevellingStage, _clipped, sole_in_ground
from naogait.engine.telemetry import WalkTelemetry
from naogait.model import NaoModel
from naogait.model.joints import LEG_JOINT_INDEX
from naogait.model.kinematics import FastLegKinematics
from naogait.model.transforms import matrix_from_rpy, roll_pitch, rot_x, rot_y
from naogait.sim import Simulation, walk_config_for


def _rotation(rng: np.random.Generator) -> np.ndarray:
    return matrix_from_rpy(*rng.uniform(-math.pi, math.pi, 3))[:3, :3]


def test_sole_in_ground_is_the_matrix_product_bit_for_bit() -> None:
    rng = np.random.default_rng(0)
    for roll, pitch in rng.uniform(-0.6, 0.6, (500, 2)):
        fast = sole_in_ground(roll, pitch)
        assert fast.tobytes() == (rot_y(pitch) @ rot_x(roll)).tobytes()
    for roll, pitch in [(0.0, -0.0), (-0.0, 0.0), (-0.0, -0.0), (1e-300, -1e-300)]:
        # the signs of zero entries: those of the entries as written before (the matrix
        # product adds +0.0 terms)
        cr, sr, cp, sp = math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch)
        before = np.array(((cp, sp * sr, sp * cr), (0.0, cr, -sr), (-sp, cp * sr, cp * cr)))
        assert sole_in_ground(roll, pitch).tobytes() == before.tobytes()


def test_the_swing_tilt_is_the_roll_and_pitch_of_eq_1_bit_for_bit(monkeypatch) -> None:
    """The stage's roll and pitch against ``roll_pitch(sole_in_ground() @ R_support_torso @
    R_torso_swing)``, the formula it replaces, with the leg kinematics as reference (the
    Python path; the compiled one in ``tests/test_fused_kernels.py``)."""
    monkeypatch.setattr(joint_stages, "_kernels", None)
    model = NaoModel.default()
    legs = FastLegKinematics(model, np.zeros(26))
    stage = SwingLevellingStage(SwingLevelling(), legs)
    rng = np.random.default_rng(2)
    specials = [(0.0, 0.0), (-0.0, -0.0), (0.0, -0.0), (-0.0, 0.3), (0.3, 0.0),
                (math.pi / 2, 0.0), (0.0, math.pi / 2), (-1e-300, 1e-300)]
    for k in range(300):
        roll, pitch = specials[k] if k < len(specials) else rng.uniform(-0.3, 0.3, 2)
        attitude = SimpleNamespace(roll=roll, pitch=pitch, valid=True)
        joints = rng.uniform(-0.5, 0.5, 26)
        support_torso = _rotation(rng)
        swing = "left" if k % 2 else "right"
        record = SimpleNamespace(loop_mode=LoopMode.CLOSED_LOOP, attitude=attitude,
                                 sensor_frame=SimpleNamespace(joint_positions=joints),
                                 torso_rows=tuple(map(tuple, support_torso.tolist())))
        _, r, _ = legs.leg(swing, [float(joints[i]) for i in LEG_JOINT_INDEX[swing]])
        expected = roll_pitch(rot_y(pitch) @ rot_x(roll) @ support_torso
                              @ np.array(r).reshape(3, 3))  # fmt: skip
        assert stage._swing_tilt(record, swing) == expected
    twin = copy.deepcopy(stage)  # a copy's buffers are its own, its flat views view them
    for factors in (twin._factors, stage._factors):
        for matrix, entries in zip(factors[::2], factors[1::2], strict=True):
            assert np.shares_memory(matrix, entries)
    assert not np.shares_memory(twin._factors[0], stage._factors[0])
    assert twin._swing_tilt(record, swing) == stage._swing_tilt(record, swing) == expected
    joints[LEG_JOINT_INDEX["left"][3]] = math.nan
    assert stage._swing_tilt(record, "left") is None


def test_the_compiled_clip_is_numpys_bit_for_bit(monkeypatch) -> None:
    """``naogait._kernels.clip_joints`` against ``np.minimum(np.maximum(...))``: random
    positions, ones at their limits (a zero limit of either sign), NaN and infinities."""
    if joint_stages._kernels is None:
        pytest.skip("the compiled kernels are not built")
    rng = np.random.default_rng(5)
    for k in range(300):
        lower, upper = -rng.uniform(0.0, 2.0, 26), rng.uniform(0.0, 2.0, 26)
        lower[k % 26], upper[(k + 1) % 26] = (-0.0, 0.0) if k % 2 else (0.0, -0.0)
        positions = rng.normal(0.0, 1.5, 26)
        positions[(k + 2) % 26] = lower[(k + 2) % 26]
        positions[k % 26] = (0.0, -0.0, math.nan, math.inf, -math.inf)[k % 5]
        positions[(k + 1) % 26] = (-0.0, 0.0)[k % 2]
        expected = np.minimum(np.maximum(positions, lower), upper)
        got = _clipped(positions, lower, upper)
        assert got.tobytes() == expected.tobytes() and not got.flags.writeable
    assert joint_stages._kernels.clip_joints(positions.astype(np.float32), lower, upper) is None
    assert joint_stages._kernels.clip_joints(positions[:25], lower, upper) is None
    monkeypatch.setattr(joint_stages, "_kernels", None)
    assert _clipped(positions, lower, upper).tobytes() == expected.tobytes()


def test_the_clip_equals_np_clip_and_keeps_the_positions_within_limits() -> None:
    rng = np.random.default_rng(1)
    lower, upper = -rng.uniform(0.1, 2.0, 26), rng.uniform(0.1, 2.0, 26)
    for scale in (0.05, 3.0):
        positions = rng.normal(0.0, scale, 26)
        before = positions.copy()
        out = _clipped(positions, lower, upper)
        np.testing.assert_array_equal(out, np.clip(positions, lower, upper))
        inside = (positions >= lower) & (positions <= upper)
        assert out[inside].tobytes() == positions[inside].tobytes()
        np.testing.assert_array_equal(positions, before)  # not modified
        assert out is not positions
    positions[3] = math.nan
    assert math.isnan(_clipped(positions, lower, upper)[3])


FIELDS = tuple(WalkTelemetry.__dataclass_fields__)


def _fields(tel: WalkTelemetry) -> dict[str, object]:
    return {name: getattr(tel, name) for name in FIELDS}


@pytest.fixture(scope="module")
def walk() -> tuple[list[WalkTelemetry], list[dict[str, object]]]:
    """A closed-loop walk: every cycle's telemetry, unread, and its fields read at the cycle
    (from a shallow copy, the record itself is read only later)."""
    model = NaoModel.default()
    engine = WalkEngine(model, walk_config_for("thesis"))
    sim = Simulation(model, preset="thesis", seed=0, period=engine.period)
    kept, at_cycle = [], []

    def keep(*_) -> None:
        tel = engine.telemetry
        kept.append(tel)
        at_cycle.append({name: (np.array(value) if isinstance(value, np.ndarray) else value)
                         for name, value in _fields(copy.copy(tel)).items()})

    sim.run(engine, 3.0, command=(0.1, 0.0, 0.0), on_cycle=keep)
    return kept, at_cycle


def test_telemetry_read_later_is_what_it_was_at_its_cycle(walk) -> None:
    kept, at_cycle = walk
    assert len(kept) > 100 and {t.mode for t in kept} >= {"calibrating", "closed_loop"}
    for tel, then in zip(kept, at_cycle, strict=True):
        for name, value in _fields(tel).items():
            if isinstance(value, np.ndarray):
                assert value.tobytes() == then[name].tobytes(), name
                assert not value.flags.writeable, name
            else:
                assert value is then[name] or value == then[name], name


def test_the_fast_record_is_the_dataclass_record(walk) -> None:
    kept, _ = walk
    for tel in kept[::37]:
        values = _fields(tel)
        built = WalkTelemetry(**values)
        assert repr(built) == repr(tel)
        assert set(FIELDS) <= set(vars(tel))  # every field is kept once read
        with pytest.raises(AttributeError):
            tel.tick = 0  # frozen
        with pytest.raises(AttributeError):
            _ = tel.no_such_field


def test_references_are_the_com_and_zmp_reference_vectors(walk) -> None:
    kept, at_cycle = walk
    for tel, then in zip(kept, at_cycle, strict=True):
        fresh = copy.copy(tel)  # unread vectors (a shallow copy keeps only what was read)
        for key in ("_vector", "com", "zmp_ref"):
            vars(fresh).pop(key, None)
        refs = fresh.references()
        assert "_vector" not in vars(fresh)  # read without building the vectors
        ref = [*then["com"].tolist(), *then["zmp_ref"].tolist()]
        assert np.array(refs).tobytes() == np.array(ref).tobytes()
        assert all(type(v) is float for v in refs)
    built = WalkTelemetry(**_fields(kept[-1]))  # a record of __init__: from its vectors
    assert built.references() == tuple([*built.com.tolist(), *built.zmp_ref.tolist()])


def test_the_vectors_hold_the_cycles_values() -> None:
    """The numpy formulas of the stage before, against the record's fields."""
    model = NaoModel.default()
    engine = WalkEngine(model, walk_config_for("thesis"))
    engine.command(0.1, 0.0, 0.0)
    for _ in range(60):
        engine.tick()
    record = engine._record
    tel = record.telemetry
    sx, sy = record.com_state
    h_over_g = engine._graph.stage("telemetry")._h_over_g
    np.testing.assert_array_equal(tel.com, [sx[0], sy[0], engine.config.posture.com_height])
    np.testing.assert_array_equal(tel.com_velocity, [sx[1], sy[1]])
    np.testing.assert_array_equal(tel.com_acceleration, [sx[2], sy[2]])
    np.testing.assert_array_equal(tel.zmp_mpc, [sx[0] - h_over_g * sx[2],
                                                sy[0] - h_over_g * sy[2]])
    np.testing.assert_array_equal(tel.zmp_ref, record.zmp_reference[:, 0])
    np.testing.assert_array_equal(tel.odometry, list(record.odometry))
    np.testing.assert_array_equal(tel.measured_odometry, record.measured_odometry)
    support = record.support_pose.matrix()
    swing = support @ record.swing_in_support
    left, right = (support, swing) if record.support_side == "left" else (swing, support)
    np.testing.assert_array_equal(tel.left_sole, left)
    np.testing.assert_array_equal(tel.right_sole, right)
    assert tel.mode == "open_loop" and np.isnan(tel.sole_tilt).all()
    np.testing.assert_array_equal(tel.am_shift, [0.0, 0.0])


def test_the_commands_are_trusted_and_stay_as_sent() -> None:
    model = NaoModel.default()
    engine = WalkEngine(model, walk_config_for("thesis"))
    sim = Simulation(model, preset="thesis", seed=0, period=engine.period)
    sent = []
    sim.run(engine, 0.6, command=(0.1, 0.0, 0.0),
            on_cycle=lambda s, frame, cmd: sent.append((cmd, cmd.positions.copy())))
    first = sent[0][0]
    for cmd, positions in sent:
        assert cmd.positions.tobytes() == positions.tobytes()  # never written after the cycle
        assert not cmd.positions.flags.writeable and not cmd.stiffness.flags.writeable
        assert cmd.positions.dtype == np.float64 and cmd.positions.shape == (26,)
        assert cmd.stiffness is first.stiffness  # one read-only stiffness array, shared
    assert not np.shares_memory(sent[0][0].positions, sent[1][0].positions)


def _levelling_reference(lev: SwingLevelling, offsets: dict, positions: np.ndarray, swing: str,
                         phase: float) -> np.ndarray:
    """The offsets of SwingLevelling.step as its loop over both legs with weights() wrote it."""
    support = "right" if swing == "left" else "left"
    w_swing, w_support = lev.weights(phase)
    out = positions
    for side, w in ((swing, w_swing), (support, w_support)):
        offset = offsets[side]
        if w > 0.0 and offset != 0.0:
            if out is positions:
                out = positions.copy()
            out[lev._roll_index[side]] += w * offset
    return out


@pytest.mark.parametrize("seed", range(3))
def test_the_levelling_step_equals_its_loop_over_the_legs(seed: int) -> None:
    rng = np.random.default_rng(seed)
    lev = SwingLevelling()
    for _ in range(300):
        swing = ("left", "right")[rng.integers(2)]
        phase = float(rng.choice([0.0, 1.0, rng.uniform(0, 1), rng.uniform(-0.1, 1.1)]))
        for side in ("left", "right"):
            lev._offset[side] = float(rng.choice([0.0, rng.normal(0, 0.02)]))
        lev._swing = swing
        positions = rng.normal(size=26)
        offsets = dict(lev._offset)
        out = lev.step(positions, swing, phase, None)
        ref = _levelling_reference(lev, offsets, positions, swing, phase)
        assert (out is positions) == (ref is positions)
        assert out.tobytes() == ref.tobytes()
