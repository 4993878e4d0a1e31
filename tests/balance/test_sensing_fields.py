"""The sensing fields computed once per cycle against the formulas they replace.

- :func:`filter_tilt` (both planes' Kalman cycle fused) against the filters' own
  ``predict``/``update`` and the Euler rate map, bit for bit;
- :func:`vertical_in_torso` against the numpy product ``R_sole_torso^T R_tilt^T e_z``, and its
  components against :func:`torso_tilt` and :func:`vertical_rate`, bit for bit;
- :func:`tilt_frame` (compiled) against :func:`tilt_trig` and :func:`vertical_in_torso`;
- :func:`both_leg_angles` against :func:`leg_angles`;
- the estimator's ``step_rows`` against ``step``, the supervisor's ``update_from_vertical``
  against ``update``;
- the step adjustment stage's kept nominal landing pose against ``support.relative``.
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from naogait.balance.attitude import AttitudeEstimator
from naogait.balance.attitude_filters import (
    MAX_EULER_PITCH,
    _PlaneFilter,
    filter_tilt,
    tilt_frame,
    tilt_trig,
    vertical_in_torso,
)
from naogait.balance.heading import vertical_rate
from naogait.balance.step_adjustment import AdjustmentDecision
from naogait.balance.supervisor import BalanceSupervisor, LoopMode, torso_tilt
from naogait.engine.stages.controllers import StepAdjustmentStage
from naogait.model.joints import LEG_JOINT_INDEX, both_leg_angles, leg_angles
from naogait.model.transforms import rot_x, rot_y, rot_z
from naogait.native import kernels
from naogait.signals import SensorFrame
from naogait.walk.ground import GroundPose


def _rotation(rng: np.random.Generator) -> np.ndarray:
    return rot_z(rng.uniform(-3, 3)) @ rot_y(rng.uniform(-1, 1)) @ rot_x(rng.uniform(-1, 1))


def _filters(rng: np.random.Generator) -> tuple[_PlaneFilter, _PlaneFilter]:
    sag, front = _PlaneFilter(0.01, 10.0), _PlaneFilter(0.01, 10.0)
    for f in (sag, front):
        f.init(*rng.normal(0.0, 0.3, 2), *rng.uniform(1e-4, 0.1, 2))
        f.p01 = float(rng.uniform(-1e-3, 1e-3))
    return sag, front


def _state(f: _PlaneFilter) -> tuple[float, ...]:
    return f.angle, f.rate, f.p00, f.p01, f.p11


@pytest.mark.parametrize("predict", [True, False])
def test_filter_tilt_is_the_filters_methods_bit_for_bit(predict: bool) -> None:
    rng = np.random.default_rng(11)
    for k in range(3000):
        sag, front = _filters(rng)
        ref_sag, ref_front = _PlaneFilter(0.01, 10.0), _PlaneFilter(0.01, 10.0)
        for ref, f in ((ref_sag, sag), (ref_front, front)):
            ref.angle, ref.rate, ref.p00, ref.p01, ref.p11 = _state(f)
        if k % 10 == 0:
            sag.angle = ref_sag.angle = float(rng.choice([-1.6, 1.6]))  # past the pitch clip
        wx, wy, wz = rng.normal(0.0, 1.0, 3)
        pitch = None if k % 3 == 0 else float(rng.normal(0.0, 0.2))
        roll = None if k % 5 == 0 else float(rng.normal(0.0, 0.2))
        filter_tilt(sag, front, predict, wx, wy, wz, pitch, 0.0064, roll, 0.04, 0.0004)
        # reference: the methods and the ZYX Euler rate map of the estimator's docstring
        if predict:
            ref_sag.predict()
            ref_front.predict()
        r, p = ref_front.angle, ref_sag.angle
        tp = math.tan(max(-MAX_EULER_PITCH, min(MAX_EULER_PITCH, p)))
        roll_rate = wx + tp * (math.sin(r) * wy + math.cos(r) * wz)
        pitch_rate = math.cos(r) * wy - math.sin(r) * wz
        ref_sag.update(pitch, 0.0064, pitch_rate, 0.0004)
        ref_front.update(roll, 0.04, roll_rate, 0.0004)
        assert _state(sag) == _state(ref_sag) and _state(front) == _state(ref_front)


def test_vertical_in_torso_is_the_numpy_product_and_feeds_tilt_and_rate() -> None:
    rng = np.random.default_rng(12)
    for _ in range(2000):
        rot = _rotation(rng)
        roll, pitch = rng.uniform(-0.6, 0.6, 2)
        gyro = rng.normal(0.0, 1.0, 3)
        trig = tilt_trig(roll, pitch)
        assert trig == (math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch))
        up = vertical_in_torso(rot.tolist(), trig)
        ref = rot.T @ (rot_y(pitch) @ rot_x(roll)).T @ np.array([0.0, 0.0, 1.0])
        np.testing.assert_allclose(up, ref, rtol=0, atol=1e-15)
        # the same sums as the supervisor's tilt and the heading's eq. (1)
        assert math.acos(max(-1.0, min(1.0, up[2]))) == torso_tilt(roll, pitch, rot)
        g0, g1, g2 = gyro.tolist()
        assert g0 * up[0] + g1 * up[1] + g2 * up[2] == vertical_rate(gyro, rot, roll, pitch)


def _bits(values) -> tuple:
    return tuple(np.float64(v).tobytes() for v in values)


@pytest.mark.skipif(kernels is None, reason="the compiled kernels are not built")
def test_tilt_frame_is_tilt_trig_and_vertical_in_torso() -> None:
    rng = np.random.default_rng(14)
    for k in range(3000):
        rows = tuple(tuple(r) for r in _rotation(rng).tolist())
        roll, pitch = rng.uniform(-3.3, 3.3, 2).tolist()
        if k % 50 == 0:
            roll, pitch = (0.0, -0.0) if k % 100 else (-0.0, 1e-300)
        trig, up = tilt_frame(roll, pitch, rows)
        ref_trig = tilt_trig(roll, pitch)
        assert _bits(trig) == _bits(ref_trig)
        assert _bits(up) == _bits(vertical_in_torso(rows, ref_trig))
        assert kernels.tilt_frame(roll, pitch, rows) is not None
    # declined (the Python functions answer): non-finite values, rows as lists or arrays
    rows = tuple(tuple(r) for r in np.eye(3).tolist())
    for args in ((math.nan, 0.1, rows), (0.1, math.inf, rows),
                 (0.1, 0.2, (rows[0], rows[1], (0.0, math.nan, 1.0))),
                 (0.1, 0.2, [list(r) for r in rows]), (0.1, 0.2, np.eye(3))):
        assert kernels.tilt_frame(*args) is None
        trig, up = tilt_frame(*args) if math.isfinite(args[1]) else (None, None)
        if trig is not None:
            ref_trig = tilt_trig(args[0], args[1])
            assert _bits(trig) == _bits(ref_trig)
            assert _bits(up) == _bits(vertical_in_torso(args[2], ref_trig))
    with pytest.raises(ValueError):  # math.sin of an infinity, as the Python function raises
        tilt_frame(0.1, math.inf, rows)
    with pytest.raises(TypeError):
        kernels.tilt_frame(0.1, "0.2", rows)


def test_both_leg_angles_are_leg_angles() -> None:
    rng = np.random.default_rng(13)
    fallback = rng.normal(0.0, 0.5, 26)
    for k in range(500):
        measured = rng.normal(0.0, 0.5, 26)
        if k % 3 == 0:
            measured[rng.integers(0, 26, 2)] = [math.nan, math.inf][k % 2]
        got = both_leg_angles(measured, fallback)
        assert got == (tuple(leg_angles("left", measured, fallback)),
                       tuple(leg_angles("right", measured, fallback)))  # fmt: skip
        assert all(type(v) is float for q in got for v in q)
    none = both_leg_angles(None, fallback)
    assert none[0] == tuple(fallback[list(LEG_JOINT_INDEX["left"])].tolist())
    assert none[1] == tuple(fallback[list(LEG_JOINT_INDEX["right"])].tolist())


def test_step_rows_is_step() -> None:
    rng = np.random.default_rng(14)
    by_array, by_rows = AttitudeEstimator(0.01), AttitudeEstimator(0.01)
    rot = np.eye(3)
    for k in range(600):
        still = k < 150
        if not still:
            rot = rot_z(0.1 * math.sin(k / 7)) @ rot_y(0.05 * math.sin(k / 5)) \
                @ rot_x(0.04 * math.cos(k / 3))
        noise = 0.01 if still else 0.2
        fsr = np.full(8, 6.0) if still or k % 40 < 5 else np.r_[np.zeros(4), np.full(4, 12.0)]
        gyro = rng.normal(0.0, noise, 3)
        if k % 83 == 7:
            gyro[rng.integers(0, 3)] = math.nan
        frame = None if k % 97 == 13 else SensorFrame(
            time=0.01 * k, joint_positions=rng.normal(0.0, 0.1, 26), gyro=gyro,
            accel=rot.T @ np.array([0.0, 0.0, 9.81]) + rng.normal(0.0, noise, 3), fsr=fsr)
        support = "left" if still or (k // 50) % 2 == 0 else "right"
        a = by_array.step(frame, rot, support, standing=still, check=False)
        b = by_rows.step_rows(frame, tuple(map(tuple, rot.tolist())), support, still)
        assert a == b
    assert by_rows.calibrated
    for name in ("gyro_offset", "accel_offset"):
        assert getattr(by_rows.calibration, name).tobytes() == getattr(
            by_array.calibration, name).tobytes()


def _estimate(**changes: object) -> SimpleNamespace:
    base = dict(roll=0.05, pitch=-0.1, initialised=True, sensors_lost=False, held=False,
                calibrated=True, imu_frozen=False, consecutive_dropouts=0, total_dropouts=0)
    return SimpleNamespace(**{**base, **changes})


def test_update_from_vertical_is_update() -> None:
    rng = np.random.default_rng(15)
    by_rot, by_vertical = BalanceSupervisor(0.01), BalanceSupervisor(0.01)
    for k in range(800):
        rot = rot_x(rng.normal(0.0, 0.3)) @ rot_y(rng.normal(0.0, 0.3 + 0.002 * k))
        est = _estimate(roll=float(rng.normal(0.0, 0.2)), pitch=float(rng.normal(0.0, 0.2)),
                        held=k % 11 == 0, sensors_lost=60 < k % 200 < 70,
                        initialised=k > 3, calibrated=k > 20)  # fmt: skip
        up = vertical_in_torso(rot.tolist(), tilt_trig(est.roll, est.pitch))
        a = by_rot.update(0.01 * k, est, rot)
        b = by_vertical.update_from_vertical(0.01 * k, est, up[2])
        assert a is b
        assert by_rot.tilt == by_vertical.tilt or (math.isnan(by_rot.tilt)
                                                   and math.isnan(by_vertical.tilt))
        assert by_rot.events == by_vertical.events
    assert by_rot.mode is LoopMode.FALLEN and len(by_rot.events) > 3


class _Adjustment:
    """Records the step adjustment's arguments; keeps the nominal target."""

    def step(self, key, swing, nominal, yaw, error, remaining, phase):
        self.args = (key, swing, nominal, yaw)
        return AdjustmentDecision(nominal, (0.0, 0.0), error, error, 0.0, False, 1.0)

    def idle(self) -> float:
        return 1.0

    def reset(self) -> None:
        pass


def test_step_adjustment_stage_keeps_the_nominal_landing_pose_per_step_and_support() -> None:
    rng = np.random.default_rng(16)
    ctrl = _Adjustment()
    stage = StepAdjustmentStage(ctrl, 0.01)  # type: ignore[arg-type]
    record = SimpleNamespace(capture_point=SimpleNamespace(error=(0.0, 0.0)), tick=3,
                             step_start_tick=1, step_end_tick=26, step_phase=0.1)
    stage.reset(record)
    step = support = None
    for k in range(400):
        if k % 7 == 0:  # a new step (or the same one retargeted: a new object)
            step = SimpleNamespace(target=GroundPose(*rng.normal(0.0, 0.3, 2),
                                                     rng.uniform(-4, 4)),
                                   swing_side="left", final=False)  # fmt: skip
        if k % 5 == 0:
            support = GroundPose(*rng.normal(0.0, 0.3, 2), rng.uniform(-4, 4))
        record.step, record.support_pose = step, support
        stage.update(record)
        nominal = support.relative(step.target)
        _, swing, (x, y), yaw = ctrl.args
        assert (x, y) == pytest.approx((nominal.x, nominal.y), rel=0, abs=1e-15)
        assert yaw == nominal.yaw and swing == "left"
        landed = support @ GroundPose(x, y, yaw)
        assert record.footstep_adjustment.target == pytest.approx(landed, rel=0, abs=1e-15)
        assert type(record.footstep_adjustment.target) is GroundPose
