"""The simulator's per-cycle fast paths against the numpy formulas they replace."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from naogait.sim import Simulation
from naogait.sim.gap import (
    FsrConfig,
    ImuConfig,
    SensorErrors,
    _rint,
    harsh,
    ideal,
    quantize,
    thesis,
)
from naogait.sim.imu_board import ImuBoardFilter

SPECIALS = [0.0, -0.0, 0.5, -0.5, 1.5, -2.5, 1e-300, -1e-300, math.nan, math.inf, -math.inf]


def bits(values) -> np.ndarray:
    """The float64 bit patterns (NaN payloads and the sign of zero count)."""
    return np.asarray(values, dtype=float).view(np.uint64)


def test_rint_is_numpy_rint_bit_for_bit():
    rng = np.random.default_rng(1)
    xs = [*SPECIALS, *rng.normal(0.0, 3.0, 2000), *(rng.integers(-50, 50, 200) + 0.5),
          *rng.uniform(-0.6, 0.6, 500), 2.0**53 + 2.0, -(2.0**60)]
    np.testing.assert_array_equal(bits([_rint(x) for x in xs]), bits(np.rint(np.array(xs))))


def test_quantize_in_place_equals_quantize():
    x = np.random.default_rng(2).normal(0.0, 1.0, 26)
    ref = quantize(x, 0.0015)
    out = x.copy()
    assert quantize(out, 0.0015, out=out) is out
    np.testing.assert_array_equal(bits(out), bits(ref))


def _gaps():
    gap = thesis()
    imu_only = replace(gap, fsr=replace(gap.fsr, noise_std=0.0))
    fsr_only = replace(gap, imu=replace(gap.imu, gyro_noise_std=0.0, accel_noise_std=0.0))
    one_range = replace(gap, imu=replace(gap.imu, gyro_range=math.inf),
                        fsr=FsrConfig(range_max=math.inf))
    tiny = replace(gap, imu=ImuConfig(gyro_range=0.1, accel_range=0.5, accel_step=0.2))
    return [gap, ideal(), harsh(), imu_only, fsr_only, one_range, tiny]


def _true_readings(rng, trial: int, deadband: float):
    """Random true gyro (3), accelerometer (3) and FSR loads (8); every third trial with
    special values in random places and one FSR exactly at its dead band."""
    w = rng.normal(0.0, 3.0, 3)
    a = rng.normal([0.0, 0.0, 9.81], 15.0)
    f = rng.uniform(-1.0, 30.0, 8)
    if trial % 3 == 0:
        w[rng.integers(3)] = rng.choice(SPECIALS)
        a[rng.integers(3)] = rng.choice(SPECIALS)
        f[rng.integers(8)] = rng.choice(SPECIALS)
        f[rng.integers(8)] = deadband
    return w, a, f


@pytest.mark.parametrize("gap", _gaps())
def test_measure_equals_imu_then_fsr_bit_for_bit(gap):
    fast = SensorErrors(gap, np.random.default_rng(7))
    ref = SensorErrors(gap, np.random.default_rng(7))
    rng = np.random.default_rng(3)
    for trial in range(300):
        w, a, f = _true_readings(rng, trial, fast.fsr_deadband[0])
        g_ref, a_ref = ref.imu(w.copy(), a.copy())
        f_ref = ref.fsr(f.copy())
        g, acc, fsr = fast.measure([*w.tolist(), *a.tolist()], f.tolist())
        np.testing.assert_array_equal(bits(g), bits(g_ref), err_msg=f"gyro {trial}")
        np.testing.assert_array_equal(bits(acc), bits(a_ref), err_msg=f"accel {trial}")
        np.testing.assert_array_equal(bits(fsr), bits(f_ref), err_msg=f"fsr {trial}")


@pytest.mark.parametrize("gap", _gaps())
def test_measure_flat_equals_imu_then_fsr_bit_for_bit(gap):
    from naogait.sim.readings import measure_flat

    fast = SensorErrors(gap, np.random.default_rng(8))
    ref = SensorErrors(gap, np.random.default_rng(8))
    if fast.usual is None:  # the presets without noise or ranges keep the general path
        assert gap.imu.accel_step <= 0.0 or not gap.fsr.noise_std or not (
            gap.imu.gyro_noise_std or gap.imu.accel_noise_std) or not (
            math.isfinite(gap.imu.gyro_range) or math.isfinite(gap.imu.accel_range))
        return
    rng = np.random.default_rng(9)
    for trial in range(400):
        w, a, f = _true_readings(rng, trial, fast.fsr_deadband[0])
        if trial % 7 == 0:  # on the accelerometer's rounding ties and the ranges
            a[rng.integers(3)] = (rng.integers(-20, 20) + 0.5) * gap.imu.accel_step
            w[rng.integers(3)] = gap.imu.gyro_range * rng.choice([1.0, -1.0, 2.0])
        g_ref, a_ref = ref.imu(w.copy(), a.copy())  # the array formulas, then their noise
        f_ref = ref.fsr(f.copy())
        out = measure_flat(fast.usual, fast.rng.standard_normal(14).tolist(),
                           [*w.tolist(), *a.tolist()], f.tolist())
        np.testing.assert_array_equal(bits(out), bits([*g_ref, *a_ref, *f_ref]),
                                      err_msg=f"trial {trial}")


def test_measure_flat_is_used_by_the_noisy_presets():
    for gap in (thesis(), harsh()):
        assert SensorErrors(gap, np.random.default_rng(0)).usual is not None
    assert SensorErrors(ideal(), np.random.default_rng(0)).usual is None


def _board_reference(angles, gyro, accel, tau, dt):
    """The complementary filter of naogait.sim.imu_board's docstring, with numpy arrays."""
    acc = np.array([math.atan2(accel[1], accel[2]),
                    math.atan2(-accel[0], math.hypot(accel[1], accel[2]))])
    if angles is None:
        return acc
    roll, pitch = angles
    cp = max(math.cos(pitch), 1e-3)
    rate = np.array([gyro[0] + (math.sin(roll) * gyro[1] + math.cos(roll) * gyro[2])
                     * math.sin(pitch) / cp,
                     math.cos(roll) * gyro[1] - math.sin(roll) * gyro[2]])
    alpha = dt / (tau + dt)
    return (1 - alpha) * (angles + dt * rate) + alpha * acc


def test_board_update_floats_equals_the_array_formula():
    rng = np.random.default_rng(4)
    board = ImuBoardFilter(0.5, 0.01)
    angles = None
    for _ in range(500):
        gyro, accel = rng.normal(0.0, 1.0, 3), rng.normal([0.0, 0.0, 9.81], 2.0)
        angles = _board_reference(angles, gyro, accel, 0.5, 0.01)
        out = board.update_floats(*gyro.tolist(), *accel.tolist())
        np.testing.assert_array_equal(bits(out), bits(angles))
    np.testing.assert_array_equal(bits(board.update(gyro, accel)),
                                  bits(_board_reference(angles, gyro, accel, 0.5, 0.01)))


@pytest.fixture(scope="module")
def walked():
    from naogait.sim.hold_pose import HoldPose

    sim = Simulation(preset="thesis", seed=0)
    sim.run(HoldPose(), 0.5)
    return sim


def test_joint_positions_and_imu_values_read_the_truth(walked):
    sim = walked
    d, ix = sim.mj_data, sim.index
    ref = d.qpos[ix.motor_qadr].copy()
    ref[ix.has_play] += d.qpos[ix.play_qadr[ix.has_play]]
    q = sim.truth.joint_positions(d)
    np.testing.assert_array_equal(q, ref)
    assert not np.shares_memory(q, d.qpos)
    assert sim.truth.imu_values(d) == [*sim.truth.gyro(d).tolist(), *sim.truth.accel(d).tolist()]


def test_contacts_fields_are_fresh_arrays_of_the_right_shape(walked):
    sim = walked
    a = sim.truth.contacts(sim.mj_data)
    b = sim.truth.contacts(sim.mj_data)
    assert a.force.shape == (2,) and a.cop_world.shape == (2, 3)
    assert a.cop_in_sole.shape == (2, 2) and a.fsr.shape == (8,) and a.zmp_world.shape == (3,)
    assert not np.shares_memory(a.fsr, b.fsr)
    assert isinstance(a.other_contact, bool) and isinstance(a.ball_contact, bool)
    assert a.force.sum() == pytest.approx(a.fsr.sum())


def test_servo_law_equals_np_clip_of_the_gain_times_the_error(walked):
    sim = walked
    sv, d = sim.servos, sim.mj_data
    ctrl = np.empty(sim.mj_model.nu)
    sv.control(10**9, d.qpos, ctrl)
    q_fb = sv._output_selector @ d.qpos
    ref = np.clip(sv._kp_act * (sv._target_act - q_fb), -sv._limit_act, sv._limit_act)
    np.testing.assert_array_equal(bits(ctrl), bits(ref))


def test_run_log_arrays_keep_their_shapes_and_nan_for_a_dropped_frame():
    from naogait.sim.faults import FrameDrops
    from naogait.sim.hold_pose import HoldPose

    sim = Simulation(preset="thesis", seed=1)
    res = sim.run(HoldPose(), 0.3, faults=[FrameDrops(rate=1.0, start=0.1, end=0.2)])
    log = res.log
    n = len(log["time"])
    assert log["sole_pos"].shape == (n, 2, 3) and log["meas_joints"].shape == (n, 26)
    dropped = (log["time"] >= 0.1 - 1e-9) & (log["time"] < 0.2 - 1e-9)
    assert dropped.any() and np.isnan(log["meas_gyro"][dropped]).all()
    assert np.isfinite(log["meas_gyro"][~dropped]).all()
    assert np.isnan(log["com_ref"]).all() or np.isfinite(log["com_ref"]).all()
    np.testing.assert_array_equal(log["time"], np.arange(n) * sim.period)


def test_joint_positions_into_a_buffer_equal_the_new_array(walked):
    sim = walked
    d = sim.mj_data
    out = np.full(26, np.nan)
    q = sim.truth.joint_positions(d, out=out)
    assert q is out
    np.testing.assert_array_equal(bits(out), bits(sim.truth.joint_positions(d)))


def test_contacts_arrays_are_read_only(walked):
    a = walked.truth.contacts(walked.mj_data)
    for arr in (a.force, a.cop_world, a.cop_in_sole, a.fsr, a.zmp_world):
        with pytest.raises(ValueError):
            arr.setflags(write=True)


def test_sensor_path_frame_is_the_checked_frame_and_never_changes():
    from naogait.signals import SensorFrame
    from naogait.sim.hold_pose import HoldPose

    sim = Simulation(preset="thesis", seed=2)
    frames = []
    sim.run(HoldPose(), 0.2, on_cycle=lambda s, frame, cmd: frames.append(frame))
    kept = [{f: getattr(fr, f).copy() for f in ("joint_positions", "gyro", "accel", "fsr",
                                                  "torso_angles")} for fr in frames]
    sim.run(HoldPose(), 0.2)  # the same buffers would be written again by a later run
    for frame, values in zip(frames, kept, strict=True):
        checked = SensorFrame(time=frame.time, **values)
        for name, value in values.items():
            arr = getattr(frame, name)
            assert arr.dtype == np.float64 and arr.shape == getattr(checked, name).shape
            np.testing.assert_array_equal(bits(arr), bits(value))
            with pytest.raises(ValueError):
                arr.setflags(write=True)  # a view of a read-only array: stays read-only
        np.testing.assert_array_equal(frame.temperature_status, checked.temperature_status)
        assert frame.chest_button is checked.chest_button
    # the delay line repeats its first frame until it fills; afterwards each frame is new
    assert not np.shares_memory(frames[-2].gyro, frames[-1].gyro)


def test_contacts_fsr_shares_equal_the_pseudo_inverse_formula(walked):
    sim = walked
    a = sim.truth.contacts(sim.mj_data)
    pinv = sim.truth._fsr_pinv
    for k in range(2):
        fz = a.force[k]
        if fz <= 0.0:
            continue
        lx, ly = a.cop_in_sole[k]
        shares = np.maximum(0.0, fz * (np.array(pinv[k]) @ [1.0, lx, ly]))
        ref = shares * (fz / shares.sum())
        np.testing.assert_allclose(a.fsr[4 * k: 4 * k + 4], ref, rtol=1e-12, atol=1e-12)
        assert a.fsr[4 * k: 4 * k + 4].sum() == pytest.approx(fz)


def test_slice_runs_add_equals_fancy_indexing():
    from naogait.sim.sensors import _slice_runs

    rng = np.random.default_rng(5)
    for _ in range(300):
        n = int(rng.integers(0, 12))
        rows = np.sort(rng.choice(26, n, replace=False))
        cols = np.sort(rng.choice(44, n, replace=False))
        a, b = rng.normal(size=26), rng.normal(size=44)
        ref = a.copy()
        ref[rows] += b[cols]  # the numpy formula the runs replace
        runs = _slice_runs(rows.tolist(), cols.tolist())
        if runs is None:
            continue
        for r, c in runs:
            a[r] += b[c]
        np.testing.assert_array_equal(bits(a), bits(ref))
    runs = _slice_runs([9, 10, 11, 15, 16], [17, 19, 21, 28, 30])
    assert runs == [(slice(9, 12), slice(17, 22, 2)), (slice(15, 17), slice(28, 31, 2))]


def test_run_log_row_from_whole_arrays_equals_the_row_from_the_fields(walked):
    from naogait.signals import JointCommand, SensorFrame
    from naogait.sim.result import RunLog
    from naogait.sim.sensors import FootContact

    sim = walked
    frame = sim.sensor_frame()
    assert sim.sensor_path.readings_of(frame) is not None
    fields = ("joint_positions", "gyro", "accel", "fsr", "torso_angles")
    copied = SensorFrame(time=frame.time, **{f: getattr(frame, f) for f in fields})
    assert sim.sensor_path.readings_of(copied) is None
    c = sim.contacts()
    names = ("force", "cop_world", "cop_in_sole", "fsr", "zmp_world", "other_contact",
             "ball_contact")
    kept = FootContact(**{f: np.copy(getattr(c, f)) if isinstance(getattr(c, f), np.ndarray)
                          else getattr(c, f) for f in names})
    cmd = JointCommand(positions=np.zeros(26), stiffness=np.ones(26))
    fast, slow = RunLog(1, sim), RunLog(1, sim)
    fast.record(0, frame, cmd, np.zeros(3), None)
    sim._contacts = (sim._tick, kept)  # the fields one by one: not views of one array
    try:
        slow.record(0, copied, cmd, np.zeros(3), None)
    finally:
        sim._contacts = (sim._tick, c)
    a, b = fast.arrays(), slow.arrays()
    assert a.keys() == b.keys() and "cop_in_sole" not in a
    for key in a:
        np.testing.assert_array_equal(bits(a[key]), bits(b[key]))


def test_run_log_row_with_the_engines_references_equals_the_row_from_the_vectors():
    from naogait.engine import WalkEngine
    from naogait.model import NaoModel
    from naogait.sim import walk_config_for
    from naogait.sim.result import RunLog

    class Vectors:  # a telemetry with only the protocol's fields (no references())
        def __init__(self, tel):
            self.com, self.zmp_ref, self.support = tel.com, tel.zmp_ref, tel.support

    model = NaoModel.default()
    engine = WalkEngine(model, walk_config_for("thesis"))
    sim = Simulation(model, preset="thesis", seed=0, period=engine.period)
    loop = sim.start_run(engine, 1.0, command=(0.1, 0.0, 0.0))
    loop.run_until(0.8)
    frame = sim.sensor_frame()
    cmd = engine.tick(frame)
    fast, slow = RunLog(1, sim), RunLog(1, sim)
    fast.record(0, frame, cmd, np.zeros(3), engine.telemetry)
    slow.record(0, frame, cmd, np.zeros(3), Vectors(engine.telemetry))
    a, b = fast.arrays(), slow.arrays()
    assert np.isfinite(a["com_ref"]).all() and np.isnan(a["zmp_ref"][:, 2]).all()
    for key in a.keys() - {"support_ref"}:
        np.testing.assert_array_equal(bits(a[key]), bits(b[key]))
    # the planned support sole comes only from a telemetry that gives it
    pose = engine.support_pose()
    np.testing.assert_allclose(a["support_ref"][0], (pose.x, pose.y, pose.yaw), atol=1e-15)
    assert np.isnan(b["support_ref"]).all()


def _joints_by_fancy_indexing(qpos, motor, play):
    """The joint output angles as :meth:`TrueSensors.joint_positions` formed them before."""
    motor, play = np.asarray(motor), np.asarray(play)
    q = qpos[motor]
    q[play >= 0] += qpos[play[play >= 0]]
    return q


def test_joint_groups_reduceat_equals_motor_plus_play_bit_for_bit(walked):
    from naogait.sim.sensors import _joint_groups

    ix = walked.index
    motor, play = ix.motor_qadr.tolist(), ix.play_qadr.tolist()
    span, starts = _joint_groups(motor, play)  # the builder's layout has its groups
    rng = np.random.default_rng(11)
    nq = walked.mj_model.nq
    for trial in range(300):
        qpos = rng.normal(0.0, 1.0, nq)
        if trial % 3 == 0:  # special values in random places
            at = rng.choice(nq, 12, replace=False)
            qpos[at] = rng.choice(SPECIALS, 12)
        with np.errstate(invalid="ignore"):  # inf - inf among the special values
            ref = _joints_by_fancy_indexing(qpos, motor, play)
            out = np.full(26, np.nan)
            got = np.add.reduceat(qpos[span], starts, out=out)
        assert got is out
        np.testing.assert_array_equal(bits(out), bits(ref))
    # and through the reader, new array and buffer alike
    d = walked.mj_data
    ref = _joints_by_fancy_indexing(d.qpos, motor, play)
    np.testing.assert_array_equal(bits(walked.truth.joint_positions(d)), bits(ref))


def test_joint_groups_only_for_motor_then_play_runs():
    from naogait.sim.sensors import _joint_groups

    span, starts = _joint_groups([3, 4, 6, 7], [-1, 5, -1, 8])
    assert span == slice(3, 9) and starts.tolist() == [0, 1, 3, 4]
    assert _joint_groups([3, 5], [-1, -1]) is None  # a gap
    assert _joint_groups([3, 4], [5, -1]) is None  # play not right after its motor
    assert _joint_groups([4, 3], [-1, -1]) is None  # not in order
    assert _joint_groups([], []) is None
    rng = np.random.default_rng(12)
    for _ in range(200):  # random layouts: groups where they exist, the same angles
        n = int(rng.integers(1, 8))
        has = rng.random(n) < 0.5
        motor, play, pos = [], [], int(rng.integers(0, 4))
        for h in has:
            motor.append(pos)
            pos += 1
            play.append(pos if h else -1)
            pos += bool(h)
        if rng.random() < 0.3:  # swap two entries: usually no longer a run
            i, j = rng.choice(n, 2)
            motor[i], motor[j] = motor[j], motor[i]
        qpos = rng.normal(size=pos + 3)
        groups = _joint_groups(motor, play)
        if groups is None:
            continue
        got = np.add.reduceat(qpos[groups[0]], groups[1])
        ref = _joints_by_fancy_indexing(qpos, motor, play)
        np.testing.assert_array_equal(bits(got), bits(ref))
