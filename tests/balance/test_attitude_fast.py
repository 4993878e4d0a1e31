"""The sensing path's float arithmetic against the numpy formulas it replaces.

- :func:`tilt_matrix` (``AttitudeEstimate.sole_in_ground``) against ``rot_y @ rot_x``, bit for
  bit, zeros of either sign included; the matrix is computed once and read-only;
- the estimate made without its ``__init__`` (:mod:`naogait.records`) against the dataclass
  constructor;
- the unchecked per-cycle step against the checked one;
- the compiled cycle (``naogait._kernels.attitude_update``) against the Python one;
- :func:`vertical_rate` and :func:`torso_tilt` against their numpy formulas.
"""

from __future__ import annotations

import dataclasses
import math
from types import SimpleNamespace

import numpy as np
import pytest

from naogait.balance import attitude
from naogait.balance.attitude import AttitudeEstimate, AttitudeEstimator, Calibration
from naogait.balance.heading import vertical_rate
from naogait.balance.supervisor import torso_tilt
from naogait.model.transforms import rot_x, rot_y, rot_z, skew_of_product, tilt_matrix
from naogait.signals import SensorFrame


def _angles(seed: int, n: int) -> list[tuple[float, float]]:
    rng = np.random.default_rng(seed)
    out = [tuple(v) for v in rng.uniform(-3.2, 3.2, (n, 2)).tolist()]
    out += [(a, b) for a in (0.0, -0.0, 0.3, -1e-170) for b in (0.0, -0.0, -0.2, 1e-170)]
    return out


def test_tilt_matrix_is_the_numpy_product_bit_for_bit() -> None:
    for roll, pitch in _angles(1, 3000):
        fast = tilt_matrix(roll, pitch)
        ref = rot_y(pitch) @ rot_x(roll)
        assert fast.tobytes() == ref.tobytes(), (roll, pitch)


def test_skew_of_product_is_the_numpy_formula() -> None:
    rng = np.random.default_rng(2)
    for _ in range(2000):
        r = rot_z(rng.uniform(-3, 3)) @ rot_y(rng.uniform(-1, 1)) @ rot_x(rng.uniform(-1, 1))
        p = r @ rot_x(rng.normal(0, 0.01)) @ rot_y(rng.normal(0, 0.01))
        d = r @ p.T
        ref = (d[2, 1] - d[1, 2], d[0, 2] - d[2, 0], d[1, 0] - d[0, 1])
        # numpy's product may fuse multiply-adds: equal to the last bits
        np.testing.assert_allclose(skew_of_product(r.tolist(), p.tolist()), ref, rtol=0,
                                   atol=1e-15)


def _estimate() -> AttitudeEstimate:
    """An estimate as the estimator builds it (its ``_emit``)."""
    est = AttitudeEstimator(0.01)
    frame, rot = _frames(1, 3)[0]
    return est.step(frame, rot, "left")


def test_the_cheap_estimate_is_the_dataclass() -> None:
    est = _estimate()
    names = [f.name for f in dataclasses.fields(AttitudeEstimate)]
    ref = AttitudeEstimate(**{name: getattr(est, name) for name in names})
    assert type(est) is AttitudeEstimate and est == ref and not hasattr(est, "__dict__")
    assert all(getattr(est, n) is getattr(ref, n) for n in names)
    with pytest.raises(dataclasses.FrozenInstanceError):
        est.roll = 1.0  # type: ignore[misc]


def test_sole_in_ground_is_computed_once_and_read_only() -> None:
    est = _estimate()
    rot = est.sole_in_ground()
    assert est.sole_in_ground() is rot
    np.testing.assert_array_equal(rot, rot_y(est.pitch) @ rot_x(est.roll))
    with pytest.raises(ValueError):
        rot[0, 0] = 2.0
    # kept, but not a field
    assert est == _estimate() and not hasattr(_estimate(), "_sole_in_ground")


def test_the_gyro_rate_is_the_reading_less_the_offset() -> None:
    est = AttitudeEstimator(0.01)
    gyro = np.array([0.1, -0.2, np.nan])
    assert est.gyro_rate(gyro) is gyro  # not calibrated: the reading
    est.reset(Calibration(np.array([0.01, 0.02, -0.03]), np.zeros(3)))
    rate = est.gyro_rate(gyro)
    ref = gyro - est.calibration.gyro_offset
    assert rate.tobytes() == ref.tobytes()
    assert np.array(est.gyro_rate_values(gyro)).tobytes() == ref.tobytes()
    est.recalibrate()
    assert np.array(est.gyro_rate_values(gyro)).tobytes() == gyro.tobytes()


def _frames(n: int, seed: int, still_cycles: int = 150) -> list[tuple[SensorFrame, np.ndarray]]:
    rng = np.random.default_rng(seed)
    out = []
    for k in range(n):
        still = k < still_cycles  # standing still: the gyro calibrates
        s = 0.0 if still else 1.0
        rot = rot_z(0.1 * s * math.sin(k / 7)) @ rot_y(0.05 * s * math.sin(k / 5)) \
            @ rot_x(0.04 * s * math.cos(k / 3))
        fsr = np.full(8, 6.0) if still or k % 40 < 5 else np.r_[np.zeros(4), np.full(4, 12.0)]
        noise = 0.01 if still else 0.2
        frame = SensorFrame(time=0.01 * k, joint_positions=rng.normal(0.0, 0.1, 26),
                            gyro=rng.normal(0.0, noise, 3),
                            accel=rot.T @ np.array([0.0, 0.0, 9.81]) + rng.normal(0.0, noise, 3),
                            fsr=fsr)  # fmt: skip
        out.append((frame, rot))
    return out


def test_the_unchecked_step_equals_the_checked_one() -> None:
    checked, unchecked = AttitudeEstimator(0.01), AttitudeEstimator(0.01)
    for k, (frame, rot) in enumerate(_frames(400, 4)):
        support = "left" if k < 150 or (k // 50) % 2 == 0 else "right"
        standing = k < 150
        if k % 97 == 13 and k > 150:
            frame = None
        a = checked.step(frame, rot, support, standing=standing)
        b = unchecked.step(frame, rot, support, standing=standing, check=False)
        assert a == b
    assert checked.calibrated and unchecked.calibrated


def test_vertical_rate_is_the_numpy_formula_bit_for_bit() -> None:
    rng = np.random.default_rng(6)
    for _ in range(2000):
        rot = rot_z(rng.uniform(-3, 3)) @ rot_y(rng.uniform(-1, 1)) @ rot_x(rng.uniform(-1, 1))
        gyro = rng.normal(0.0, 1.0, 3)
        roll, pitch = rng.uniform(-0.5, 0.5, 2)
        cp = math.cos(pitch)
        up_sole = np.array([-math.sin(pitch), math.sin(roll) * cp, math.cos(roll) * cp])
        ref = float(gyro @ (rot.T @ up_sole))
        assert vertical_rate(gyro, rot, roll, pitch) == ref
        assert vertical_rate(gyro.tolist(), rot.tolist(), roll, pitch) == ref


def test_torso_tilt_reads_arrays_and_rows_alike() -> None:
    rng = np.random.default_rng(8)
    for _ in range(200):
        rot = rot_z(rng.uniform(-3, 3)) @ rot_y(rng.uniform(-1, 1)) @ rot_x(rng.uniform(-1, 1))
        roll, pitch = rng.uniform(-0.5, 0.5, 2)
        ref = math.acos(min(1.0, (rot_y(pitch) @ rot_x(roll) @ rot)[2, 2]))
        assert torso_tilt(roll, pitch, rot) == pytest.approx(ref, abs=1e-12)
        assert torso_tilt(roll, pitch, rot) == torso_tilt(roll, pitch, rot.tolist())


def _estimate_bits(est: AttitudeEstimate) -> tuple:
    """The estimate's fields, floats as their IEEE bytes (a zero's sign counts)."""
    return tuple(np.float64(v).tobytes() if isinstance(v, float) else v
                 for v in (getattr(est, f.name) for f in dataclasses.fields(est)))


@pytest.mark.skipif(attitude._kernels is None, reason="naogait._kernels is not built")
@pytest.mark.parametrize("seed", [5, 6])
def test_the_compiled_cycle_equals_the_python_cycle(seed, monkeypatch) -> None:
    """Two estimators, one compiled (naogait._kernels.attitude_update) and one Python, fed
    the same walk-like frames: standing and calibrating, support exchanges, dropouts, the
    accelerometer beyond its gate, a non-finite yaw rate and rows given as lists."""
    compiled, python = AttitudeEstimator(0.01), AttitudeEstimator(0.01)
    rng = np.random.default_rng(seed)
    for k, (frame, rot) in enumerate(_frames(600, seed)):
        support = "left" if k < 150 or (k // 50) % 2 == 0 else "right"
        if frame is not None and k > 150 and k % 11 == 0:  # impacts, a non-finite yaw rate
            accel = frame.accel * rng.choice([0.2, 3.0, 1.0])
            gyro = frame.gyro.copy()
            if k % 33 == 0:
                gyro[2] = rng.choice([math.nan, math.inf])
            frame = dataclasses.replace(frame, accel=accel, gyro=gyro)
        if k % 97 == 13 and k > 150:
            frame = None
        rows = rot.tolist() if k % 5 == 0 else tuple(map(tuple, rot.tolist()))
        a = compiled.step_rows(frame, rows, support, k < 150)
        with monkeypatch.context() as m:
            # the Python cycle; the carry-over's products compiled in both (their rounding is
            # numpy's BLAS's on FMA hosts only: tests/test_fused_kernels.py)
            m.setattr(attitude, "_kernels", SimpleNamespace(
                attitude_update=lambda *args: None,
                carry_over_tilt=attitude._kernels.carry_over_tilt))
            b = python.step_rows(frame, rows, support, k < 150)
        assert _estimate_bits(a) == _estimate_bits(b), k
    assert compiled.calibrated


@pytest.mark.skipif(attitude._kernels is None, reason="naogait._kernels is not built")
def test_the_compiled_cycle_raises_as_python_does() -> None:
    """A zero innovation variance divides by zero in both paths; nothing is written first."""
    from naogait.balance.attitude_filters import _PlaneFilter

    def filters():
        sag, front = _PlaneFilter(0.01, 0.0), _PlaneFilter(0.01, 0.0)
        sag.init(0.01, 0.0, 0.0, 0.0)
        front.init(0.02, 0.0, 0.0, 0.0)
        return sag, front

    rows = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
    constants = (50.0, 9.81, 3.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.4)
    fsr = np.zeros(8)
    sag, front = filters()
    with pytest.raises(ZeroDivisionError):
        attitude._kernels.attitude_update(rows, None, (0.0, 0.0, 0.0), (0.0, 0.0, 9.81), fsr,
                                          sag, front, constants)  # fmt: skip
    assert (sag.angle, front.angle) == (0.01, 0.02)
    from naogait.balance.attitude_filters import filter_tilt
    with pytest.raises(ZeroDivisionError):
        filter_tilt(*filters(), True, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    assert attitude._kernels.attitude_update([[1.0]], None, (0.0, 0.0, 0.0), (0.0, 0.0, 9.81),
                                             fsr, sag, front, constants) is None
    assert attitude._kernels.attitude_update(rows, None, (0.0, 0.0, 0.0), (0.0, 0.0, 9.81),
                                             np.zeros(8, np.float32), sag, front,
                                             constants) is None  # fmt: skip


@pytest.mark.skipif(attitude._kernels is None, reason="naogait._kernels is not built")
def test_the_compiled_cycle_reads_filters_of_any_kind_alike() -> None:
    """The kernel reads the plane filters' slots directly; a filter of another class, one
    holding an int, and one with an unset slot take the attribute path: the same floats."""
    from naogait.balance.attitude_filters import _PlaneFilter

    def filters():
        sag, front = _PlaneFilter(0.01, 0.5), _PlaneFilter(0.01, 0.5)
        sag.init(0.01, 0.1, 0.02, 0.3)
        front.init(-0.02, 0.0, 0.01, 0.3)
        return sag, front

    def state(f):
        return tuple(np.float64(getattr(f, n)).tobytes() for n in _PlaneFilter.__slots__)

    rows = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
    constants = (50.0, 9.81, 3.0, 1.0, 0.01, 0.02, 0.03, 0.04, 1.4)
    args = ((0.1, -0.2, 0.05), (0.3, -0.1, 9.7), np.full(8, 5.0))
    reference = filters()
    attitude._kernels.attitude_update(rows, None, *args, *reference, constants)
    expected = [state(f) for f in reference]
    foreign = [SimpleNamespace(**{n: getattr(f, n) for n in _PlaneFilter.__slots__})
               for f in filters()]
    holding_an_int = filters()
    holding_an_int[0].rate = 0  # an int where a float was
    held_rate = filters()
    held_rate[0].rate = 0.0
    for sag, front in (foreign, holding_an_int):
        attitude._kernels.attitude_update(rows, None, *args, sag, front, constants)
    assert [state(f) for f in foreign] == expected
    attitude._kernels.attitude_update(rows, None, *args, *held_rate, constants)
    assert [state(f) for f in holding_an_int] == [state(f) for f in held_rate]
    unset = filters()
    del unset[1].t
    with pytest.raises(AttributeError):
        attitude._kernels.attitude_update(rows, None, *args, *unset, constants)
