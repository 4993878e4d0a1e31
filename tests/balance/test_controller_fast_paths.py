"""The balance controllers' per-cycle paths against independent references.

The per-cycle paths write out in floats what the references compute with numpy or with the
small helpers they call (:mod:`naogait.balance.lipm`, ``bounded_shift``,
``adjusted_footstep``, ``Ry(pitch) Rx(roll)``); each is compared here on random inputs with
the reference kept in the test.
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from naogait.balance.angular_momentum import (
    AngularMomentumController,
    angular_momentum_shift,
    bounded_shift,
)
from naogait.balance.attitude_filters import tilt_trig
from naogait.balance.capture_point import CapturePointEstimator
from naogait.balance.lipm import (
    apex_exchange_time,
    apex_phase,
    crossing_position,
    energy_relative_to,
    orbital_energy,
    pendulum_rate,
    time_to_reach,
)
from naogait.balance.step_adjustment import StepAdjustment, StepAdjustmentConfig
from naogait.balance.step_timing import OrbitStatus, predict_exchange
from naogait.balance.supervisor import LoopMode
from naogait.engine.stages.controllers import StepTimingStage
from naogait.model.joints import JOINT_INDEX, JOINT_NAMES, both_leg_angles
from naogait.model.kinematics import FastLegKinematics
from naogait.model.nao import NaoModel
from naogait.model.postures import WALKING_COM_HEIGHT, WALKING_UPPER_BODY
from naogait.model.transforms import rot_x, rot_y, rot_z
from naogait.walk.ground import GroundPose

PERIOD = 0.01
MODEL = NaoModel.default()
K = pendulum_rate(WALKING_COM_HEIGHT)


def reference_shift(ctrl: AngularMomentumController, roll, pitch, com_x, com_y, pose,
                    support):
    """The shift with numpy rotations and ``bounded_shift`` per plane."""
    c = ctrl.config
    req = np.array(angular_momentum_shift(roll, pitch, c.gain_sagittal, c.gain_frontal,
                                          ctrl.period, c.tilt_deadband))  # fmt: skip
    rot = rot_z(pose[2])[:2, :2]
    pos = rot.T @ (np.array([com_x[0], com_y[0]]) - np.array(pose[:2]))
    vel = rot.T @ np.array([com_x[1], com_y[1]])
    app_x = bounded_shift(pos[0], vel[0], req[0], *ctrl.sagittal_bounds, ctrl._k)
    app_y = bounded_shift(pos[1], vel[1], req[1], *ctrl.frontal_bounds(support), ctrl._k)
    new = np.array([com_x[0], com_y[0]]) + rot @ np.array([app_x, app_y])
    return new, req, np.array([app_x, app_y])


def test_angular_momentum_step_values_is_the_reference():
    rng = np.random.default_rng(3)
    ctrl = AngularMomentumController(MODEL, PERIOD)
    bounded = 0
    for _ in range(3000):
        roll, pitch = rng.normal(0.0, 0.3, 2)
        yaw = rng.uniform(-4.0, 4.0)
        pose = (rng.normal(0.0, 0.5), rng.normal(0.0, 0.5), yaw)
        local = rng.normal(0.0, 0.06, 2)  # CoM near the sole, velocities up to ~1 m/s
        world = np.array(pose[:2]) + rot_z(yaw)[:2, :2] @ local
        vel = rng.normal(0.0, 0.4, 2)
        com_x = (float(world[0]), float(vel[0]), float(rng.normal()))
        com_y = (float(world[1]), float(vel[1]), float(rng.normal()))
        support = "left" if rng.random() < 0.5 else "right"
        out = ctrl.step_values(roll, pitch, com_x, com_y, pose, support)
        new, req, app = reference_shift(ctrl, roll, pitch, com_x, com_y, pose, support)
        np.testing.assert_allclose(out.applied, app, rtol=0, atol=1e-15)
        np.testing.assert_allclose(out.requested, req, rtol=0, atol=0)
        np.testing.assert_allclose([out.x_state[0], out.y_state[0]], new, rtol=0, atol=1e-14)
        assert out.x_state[1:] == com_x[1:] and out.y_state[1:] == com_y[1:]
        bounded += any(out.bounded)
        checked = ctrl.step(roll, pitch, np.array(com_x), np.array(com_y), pose, support)
        assert checked == out  # the checked API takes the same path
        np.testing.assert_array_equal(checked.com_x, out.x_state)
    assert 300 < bounded < 2700  # both regimes were exercised


def reference_prediction(position, velocity, step_length, target_energy, k, horizon):
    """predict_exchange composed of the lipm helpers."""
    energy = orbital_energy(position, velocity, k)
    energy_next = energy_relative_to(position, velocity, k, step_length)
    phase = apex_phase(position, velocity, k)
    if phase is not None:
        t_n, apex = phase
        t_s = apex_exchange_time(apex, k, step_length, target_energy)
        if t_s is None:
            return 0.0, OrbitStatus.TARGET_BELOW_ORBIT, energy, energy_next
        return min(max(t_s - t_n, -horizon), horizon), OrbitStatus.ON_ORBIT, energy, energy_next
    if position <= 0.0:
        status = OrbitStatus.BEYOND_EDGE
    elif velocity > 0.0:
        status = OrbitStatus.NO_APEX_INWARD
    else:
        status = OrbitStatus.ESCAPING_OUTWARD
    t = time_to_reach(position, velocity, k,
                      crossing_position(position, velocity, k, step_length, target_energy))
    return horizon if t is None else min(max(t, -horizon), horizon), status, energy, energy_next


def test_predict_exchange_is_the_lipm_composition():
    rng = np.random.default_rng(4)
    statuses = set()
    for _ in range(5000):
        position = rng.normal(0.05, 0.05)
        velocity = rng.normal(0.0, 0.3)
        step_length = rng.uniform(0.1, 0.3)
        target = rng.normal(-0.05, 0.05)
        got = predict_exchange(position, velocity, step_length, target, K, 1.0)
        want = reference_prediction(position, velocity, step_length, target, K, 1.0)
        assert tuple(got) == want  # bit for bit
        statuses.add(got.status)
    assert statuses >= {OrbitStatus.ON_ORBIT, OrbitStatus.TARGET_BELOW_ORBIT,
                        OrbitStatus.BEYOND_EDGE, OrbitStatus.NO_APEX_INWARD}  # fmt: skip


class _Recorder:
    """A step-timing controller that keeps its arguments."""

    def step(self, *args, **kwargs):
        self.args, self.kwargs = args, kwargs
        return "decision"


def test_step_timing_stage_tilts_the_com_as_the_rotation_matrix():
    rng = np.random.default_rng(5)
    height = WALKING_COM_HEIGHT
    ctrl = _Recorder()
    stage = StepTimingStage(ctrl, PERIOD, height)  # type: ignore[arg-type]
    for _ in range(2000):
        roll, pitch, roll_rate, pitch_rate = rng.normal(0.0, 0.2, 4)
        support = GroundPose(*rng.normal(0.0, 0.5, 2), rng.uniform(-4.0, 4.0))
        target = GroundPose(*rng.normal(0.0, 0.5, 2), rng.uniform(-4.0, 4.0))
        x = tuple(float(v) for v in rng.normal(0.0, 0.5, 3))
        y = tuple(float(v) for v in rng.normal(0.0, 0.5, 3))
        record = SimpleNamespace(
            tick=10, step_end_tick=25, loop_mode=LoopMode.CLOSED_LOOP, support_side="left",
            attitude=SimpleNamespace(roll=roll, pitch=pitch, roll_rate=roll_rate,
                                     pitch_rate=pitch_rate),
            attitude_trig=tilt_trig(roll, pitch), support_pose=support,
            step=SimpleNamespace(target=target, duration_ticks=30),
            com_state_corrected=(x, y))  # fmt: skip
        stage.update(record)
        assert record.exchange_timing == "decision"
        com_y, com_vy, side, next_ankle_y, remaining = ctrl.args
        # reference: the sole frame by GroundPose, the tilt by the numpy rotation matrix
        rot = rot_y(pitch) @ rot_x(roll)
        com = rot @ np.array([*support.local_point(x[0], y[0]), height])
        vel = rot @ np.array([*support.local_vector(x[1], y[1]), 0.0])
        omega = np.array([roll_rate, pitch_rate, 0.0])
        assert com_y == pytest.approx(com[1], rel=0, abs=1e-15)
        assert com_vy == pytest.approx((vel + np.cross(omega, com))[1], rel=0, abs=1e-14)
        assert next_ankle_y == support.relative(target).y
        assert (side, remaining) == ("left", 15 * PERIOD)
        assert ctrl.kwargs == {"step_duration": 30 * PERIOD}  # the running step's


def _walking_stance() -> np.ndarray:
    """The joint vector of the walking upper body, the legs at zero."""
    stance = np.zeros(len(JOINT_NAMES))
    for name, value in WALKING_UPPER_BODY.items():
        stance[JOINT_INDEX[name]] = value
    return stance


def test_capture_point_from_tilt_is_the_matrix_path():
    stance = _walking_stance()
    legs = FastLegKinematics(MODEL, stance)
    fast = CapturePointEstimator(legs, PERIOD, K)
    matrix = CapturePointEstimator(legs, PERIOD, K)
    legs_path = CapturePointEstimator(legs, PERIOD, K)  # the engine's: legs and trig given
    rng = np.random.default_rng(6)
    for i in range(300):
        joints = stance + rng.normal(0.0, 0.05, len(stance))
        if i % 7 == 0:
            joints[JOINT_INDEX["LKneePitch"]] = math.nan  # a missing reading: the fallback's
        roll, pitch = rng.normal(0.0, 0.1, 2)
        support = "left" if (i // 25) % 2 == 0 else "right"
        sole = GroundPose(0.01 * i, 0.0, 0.002 * i)
        phase = None if i % 50 == 49 else (i % 25) / 25
        a = fast.update_from_tilt(support, sole, roll, pitch, joints, stance, phase)
        b = matrix.update(support, sole, rot_y(pitch) @ rot_x(roll), joints, stance, phase)
        c = legs_path.update_from_legs(support, sole, tilt_trig(roll, pitch),
                                       both_leg_angles(joints, stance), phase)  # fmt: skip
        assert a == b == c  # bit for bit: the matrix's entries are the same products
        assert all(math.isfinite(v) for v in (*a.measured, *a.error))


def test_step_adjustment_asks_the_region_again_only_for_another_question():
    calls = []

    def region(side, x, y, yaw):
        calls.append((side, x, y, yaw))
        return min(x, 0.05), y, x > 0.05

    soles = {"left": (-0.05, 0.1, -0.04, 0.05), "right": (-0.05, 0.1, -0.05, 0.04)}
    adj = StepAdjustment(region, soles, PERIOD, StepAdjustmentConfig(), com_height=0.26)
    first = adj.step((1, "right"), "right", (0.02, -0.1), 0.0, (0.0, 0.0), 0.2, 0.1)
    again = adj.step((1, "right"), "right", (0.02, -0.1), 0.0, (0.0, 0.0), 0.19, 0.2)
    assert len(calls) == 1 and first.target == again.target == (0.02, -0.1)
    far = adj.step((1, "right"), "right", (0.02, -0.1), 0.0, (0.2, 0.0), 0.18, 0.3)
    assert len(calls) == 2 and far.target[0] == 0.05 and far.shortfall > 0.0
    adj.region = lambda side, x, y, yaw: (x, y, False)  # another region: asked afresh
    moved = adj.step((1, "right"), "right", (0.02, -0.1), 0.0, (0.2, 0.0), 0.18, 0.3)
    assert len(calls) == 2 and moved.target[0] > 0.05 and moved.shortfall == 0.0


def _both_paths(monkeypatch, module, kernel_name: str, calls: list, compiled_method,
                python_method, args: tuple) -> tuple:
    """``compiled_method(*args)`` with ``module._kernels.<kernel_name>`` counted into
    ``calls`` (True where it did not decline), then ``python_method(*args)``, kernels off."""
    kernel = getattr(module._kernels, kernel_name)

    def counted(*args):
        out = kernel(*args)
        calls.append(out is not None)
        return out

    monkeypatch.setattr(module._kernels, kernel_name, counted)
    got = compiled_method(*args)
    monkeypatch.setattr(module, "_kernels", None)
    expected = python_method(*args)
    monkeypatch.undo()
    return got, expected


def _bits(decision) -> tuple:
    """A decision with its floats as bytes (the sign of a zero included)."""
    return tuple(np.float64(v).tobytes() if isinstance(v, float) else v for v in decision)


def test_the_compiled_step_timing_cycle_gives_the_python_decision_bit_for_bit(monkeypatch):
    """``naogait._kernels.timing_step`` against :meth:`StepTimingController.step`'s Python
    path: on and off the orbit, with the memo's and given target energies, delays up to the
    per-step limit, both supports; the kernel declines what it does not transcribe."""
    from naogait.balance import step_timing as module
    from naogait.balance.step_timing import StepTimingController

    if module._kernels is None:
        pytest.skip("the compiled kernels are not built")
    compiled = StepTimingController(MODEL, PERIOD, step_duration=0.25)
    python = StepTimingController(MODEL, PERIOD, step_duration=0.25)
    rng = np.random.default_rng(12)
    statuses, reasons = set(), set()
    kernel_calls: list[bool] = []
    for step in range(400):
        support = "left" if step % 2 else "right"
        side = 1.0 if support == "left" else -1.0
        next_y = -side * float(rng.uniform(0.08, 0.12))
        energy = None if step % 3 else float(rng.uniform(-0.02, 0.02))
        held = step % 4 == 0  # a due exchange the CoM never approaches: delays to the limit
        for cycle in range(int(rng.integers(1, 40))):
            com_y = side * float(rng.normal(0.0, 0.03)) + 0.5 * next_y * cycle / 25
            com_vy = float(rng.normal(0.0, 0.25))
            remaining = 0.005 if held else float(rng.uniform(-0.02, 0.25))
            args = (com_y, com_vy, support, next_y, remaining, energy)
            got, expected = _both_paths(monkeypatch, module, "timing_step", kernel_calls,
                                        compiled.step, python.step, args)
            assert type(got) is type(expected)
            assert _bits(got) == _bits(expected)
            statuses.add(got.status)
            reasons.add(got.reason)
    compiled_cycles = sum(kernel_calls)
    assert len(reasons) == 4  # no delay, both reasons to delay, and the per-step limit
    assert {OrbitStatus.ON_ORBIT, OrbitStatus.TARGET_BELOW_ORBIT} <= statuses
    assert len(statuses) >= 4  # off-orbit branches too, by the Python path
    assert 0.3 * len(kernel_calls) < compiled_cycles < len(kernel_calls)


def test_the_compiled_capture_point_cycle_gives_the_python_estimate_bit_for_bit(monkeypatch):
    """``naogait._kernels.capture_point_cycle`` against ``update_from_legs``' Python path over
    a walk of steps (support changes, standing cycles, phases past the ends, the learnt
    nominal capture point): every estimate and the learnt bins the same bits."""
    from naogait.balance import capture_point as module

    if module._kernels is None:
        pytest.skip("the compiled kernels are not built")
    stance = _walking_stance()
    legs = FastLegKinematics(MODEL, stance)
    compiled = CapturePointEstimator(legs, PERIOD, K)
    python = CapturePointEstimator(legs, PERIOD, K)
    rng = np.random.default_rng(13)
    for i in range(600):
        joints = stance + rng.normal(0.0, 0.05, len(stance))
        roll, pitch = rng.normal(0.0, 0.1, 2)
        support = "left" if (i // 25) % 2 == 0 else "right"
        sole = GroundPose(0.01 * i, -0.003 * i, 0.002 * i)
        phase = None if i % 50 == 49 else ((i % 25) - 1) / 23  # -0.04 .. 1.0
        if i % 97 == 0:
            compiled.forget_motion()
            python.forget_motion()
        args = (support, sole, tilt_trig(roll, pitch), both_leg_angles(joints, stance), phase)
        got = compiled.update_from_legs(*args)
        monkeypatch.setattr(module, "_kernels", None)
        expected = python.update_from_legs(*args)
        monkeypatch.undo()
        assert np.array(got).tobytes() == np.array(expected).tobytes()
        assert (compiled._last, compiled._velocity, compiled._support) == (
            python._last, python._velocity, python._support)
    assert compiled.ready and python.ready
    assert compiled._nominal == python._nominal and compiled._steps == python._steps


def test_the_compiled_step_adjustment_gives_the_python_decision_bit_for_bit(monkeypatch):
    """``naogait._kernels.adjust_step`` against :meth:`StepAdjustment.step`'s Python path with
    the planner's footstep region: errors inside and beyond the margins, targets clipped by
    the region, the retarget window's end, slowdowns and their recovery, non-finite input."""
    from naogait.balance import step_adjustment as module
    from naogait.model.joints import SIDES
    from naogait.walk.reach import FootstepLimits, footstep_region

    if module._kernels is None:
        pytest.skip("the compiled kernels are not built")
    region = footstep_region(FootstepLimits.from_model(MODEL, 0.35, 0.005))
    soles = {side: MODEL.foot.sole_rectangle(side) for side in SIDES}
    compiled = StepAdjustment(region, soles, PERIOD, StepAdjustmentConfig(), com_height=0.26)
    python = StepAdjustment(region, soles, PERIOD, StepAdjustmentConfig(), com_height=0.26)
    rng = np.random.default_rng(14)
    calls: list[bool] = []
    clipped = moved = slowed = 0
    for step in range(200):
        swing = ("left", "right")[step % 2]
        side = 1.0 if swing == "left" else -1.0
        nominal = (float(rng.uniform(-0.03, 0.06)), side * float(rng.uniform(0.09, 0.12)))
        yaw = float(rng.uniform(-0.2, 0.2))
        scale = float(rng.choice([0.02, 0.08]))
        for cycle in range(25):
            error = tuple(float(v) for v in rng.normal(0.0, scale, 2))
            if cycle == 7 and step % 9 == 0:
                error = (math.nan, 0.0)
            args = ((step, swing), swing, nominal, yaw, error, (24 - cycle) * PERIOD,
                    cycle / 25)  # fmt: skip
            got, expected = _both_paths(monkeypatch, module, "adjust_step", calls,
                                        compiled.step, python.step, args)
            assert type(got) is type(expected)
            assert np.array([*got.target, *got.offset, *got.capture_error, *got.predicted_error,
                             got.shortfall, got.speed_scale]).tobytes() == np.array(
                [*expected.target, *expected.offset, *expected.capture_error,
                 *expected.predicted_error, expected.shortfall, expected.speed_scale]).tobytes()
            assert got.changed == expected.changed
            clipped += got.shortfall > 0.0
            moved += got.changed
            slowed += got.speed_scale < 1.0
    assert clipped > 50 and moved > 200 and slowed > 50  # every branch taken
    assert 0.9 * len(calls) < sum(calls) < len(calls)  # the NaN cycles run in Python


def test_the_compiled_torso_kinematics_gives_the_python_rows_bit_for_bit(monkeypatch):
    """``naogait._kernels.torso_in_support`` against the stage's Python path: readings with
    NaN and infinite entries (the planned angle replaces them), no frame at all."""
    from naogait.engine.stages import sensing
    from naogait.engine.stages.sensing import MeasuredTorsoKinematics

    if sensing._kernels is None:
        pytest.skip("the compiled kernels are not built")
    legs = FastLegKinematics(MODEL, np.zeros(len(JOINT_NAMES)))
    stage = MeasuredTorsoKinematics(legs)
    rng = np.random.default_rng(15)
    for k in range(300):
        joints = rng.normal(0.0, 0.4, 26)
        planned = rng.normal(0.0, 0.4, 26)
        if k % 3 == 0:
            joints[rng.integers(8, 20, 2)] = (math.nan, math.inf)[k % 2]
        frame = None if k % 17 == 0 else SimpleNamespace(joint_positions=joints)
        support = ("left", "right")[k % 2]
        records = []
        for compiled in (True, False):
            record = SimpleNamespace(sensing=True, sensor_frame=frame, support_side=support,
                                     planned_positions=planned)
            if not compiled:
                monkeypatch.setattr(sensing, "_kernels", None)
            stage.update(record)
            monkeypatch.undo()
            records.append(record)
        a, b = records
        assert np.array(a.torso_rows).tobytes() == np.array(b.torso_rows).tobytes()
        assert np.array(a.measured_leg_angles).tobytes() == np.array(
            b.measured_leg_angles).tobytes()
        assert all(type(row) is tuple for row in a.torso_rows)
