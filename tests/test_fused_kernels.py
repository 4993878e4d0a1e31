"""The compiled kernels that stand in for numpy's small matrix products, against exact arithmetic.

Three kernels of :mod:`naogait._kernels` replace numpy's 3x3 and 4x4 products: the swing
sole's tilt (``swing_sole_tilt``, :class:`naogait.engine.stages.joints.SwingLevellingStage`,
after the swing leg's chain),
the attitude's carry-over at a support exchange (``carry_over_tilt``,
:meth:`naogait.balance.attitude.AttitudeEstimator._carry_over`) and the measured step of the
encoder odometry (``relative_sole``, :func:`naogait.walk.odometry._relative`). Each rounds a
product's entry as OpenBLAS's dgemm kernels do on x86-64 with FMA: from +0.0, one fused
multiply-add per term, in the order of the sum.

The reference here is independent of any BLAS and of the C library's fma: each term is added
exactly (rationals) and rounded once. The kernels must give those floats bit for bit. Against
numpy (the Python paths), they must give the same floats where numpy's products are rounded
that way (checked on this host by a probe of the same reference), and stay within a few units
in the last place elsewhere.
"""

from __future__ import annotations

import math
from fractions import Fraction
from types import SimpleNamespace

import numpy as np
import pytest

from naogait.balance import attitude as attitude_module
from naogait.balance.attitude import AttitudeEstimator
from naogait.balance.supervisor import LoopMode
from naogait.balance.swing_levelling import SwingLevelling
from naogait.engine.stages import joints as joint_stages
from naogait.model import NaoModel
from naogait.model.joints import LEG_JOINT_INDEX
from naogait.model.kinematics import FastLegKinematics
from naogait.model.transforms import matrix_from_rpy, roll_pitch, rot_x, rot_y
from naogait.native import kernels
from naogait.walk import odometry as odometry_module

pytestmark = pytest.mark.skipif(kernels is None, reason="the compiled kernels are not built")


def _fma(a: float, b: float, c: float) -> float:
    """``a b + c`` rounded once: the exact rational, correctly rounded to a float."""
    return float(Fraction(a) * Fraction(b) + Fraction(c))


def _fused(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a @ b``, each entry accumulated from 0 by correctly rounded multiply-adds in order."""
    out = np.empty((a.shape[0], b.shape[1]))
    for i in range(a.shape[0]):
        for j in range(b.shape[1]):
            s = 0.0
            for k in range(a.shape[1]):
                s = _fma(float(a[i, k]), float(b[k, j]), s)
            out[i, j] = s
    return out


def _blas_rounds_with_fma() -> bool:
    """Whether numpy's 3x3 and 4x4 products on this host are :func:`_fused`'s."""
    rng = np.random.default_rng(7)
    for n in (3, 4):
        for _ in range(100):
            a, b = rng.standard_normal((n, n)), rng.standard_normal((n, n))
            if not np.array_equal(a @ b, _fused(a, b)):
                return False
    return True


BLAS_IS_FUSED = _blas_rounds_with_fma()


def _same_as_python(compiled: tuple[float, ...], python: tuple[float, ...]) -> None:
    if BLAS_IS_FUSED:
        assert compiled == python
    else:  # another BLAS rounds each entry its own way: the last bits may differ
        np.testing.assert_allclose(compiled, python, rtol=0.0, atol=1e-14)


def _rotation(rng: np.random.Generator) -> np.ndarray:
    return matrix_from_rpy(*rng.uniform(-math.pi, math.pi, 3))[:3, :3]


def _rows(rotation: np.ndarray) -> tuple[tuple[float, ...], ...]:
    return tuple(map(tuple, rotation.tolist()))


def _tilt_of(rotation_row: np.ndarray) -> tuple[float, float]:
    """roll_pitch of a rotation's last row (the kernels' conclusion)."""
    return (math.atan2(rotation_row[1], rotation_row[2]),
            math.asin(max(-1.0, min(1.0, -rotation_row[0]))))


def _tilts(rng: np.random.Generator, count: int) -> list[tuple[float, float]]:
    specials = [(0.0, 0.0), (-0.0, -0.0), (0.0, -0.0), (0.3, 0.0), (math.pi / 2, 0.0),
                (0.0, math.pi / 2), (-1e-300, 1e-300)]
    return specials + [tuple(map(float, rng.uniform(-0.4, 0.4, 2))) for _ in range(count)]


def test_the_swing_sole_tilt_is_eq_1_with_each_entry_rounded_once_per_term(monkeypatch) -> None:
    """The kernel (the swing leg's chain, then eq. (1)) against the leg kinematics' rotation
    and the products rounded once per term; the stage with and without it."""
    model = NaoModel.default()
    legs = FastLegKinematics(model, np.zeros(26))
    stage = joint_stages.SwingLevellingStage(SwingLevelling(), legs)
    rng = np.random.default_rng(3)
    for k, (roll, pitch) in enumerate(_tilts(rng, 300)):
        swing = ("left", "right")[k % 2]
        joints = rng.uniform(-0.5, 0.5, 26)
        support_torso = _rotation(rng)
        _, r, _ = legs.leg(swing, [float(joints[i]) for i in LEG_JOINT_INDEX[swing]])
        torso_swing = np.array(r).reshape(3, 3)
        ground = joint_stages.sole_in_ground(roll, pitch)
        row = _fused(_fused(ground, support_torso), torso_swing)[2]
        got = kernels.swing_sole_tilt(joints, LEG_JOINT_INDEX[swing], legs.compiled_params[swing],
                                      roll, pitch, _rows(support_torso))  # fmt: skip
        assert got == _tilt_of(row)
        _same_as_python(got, roll_pitch(ground @ support_torso @ torso_swing))
        record = SimpleNamespace(loop_mode=LoopMode.CLOSED_LOOP, sensor_frame=SimpleNamespace(
            joint_positions=joints), attitude=SimpleNamespace(roll=roll, pitch=pitch, valid=True),
            torso_rows=_rows(support_torso))  # fmt: skip
        assert stage._swing_tilt(record, swing) == got
        monkeypatch.setattr(joint_stages, "_kernels", None)
        _same_as_python(got, stage._swing_tilt(record, swing))
        monkeypatch.undo()
    joints[LEG_JOINT_INDEX["left"][4]] = math.nan  # a reading missing: not measured
    assert kernels.swing_sole_tilt(joints, LEG_JOINT_INDEX["left"], legs.compiled_params["left"],
                                   0.0, 0.0, _rows(support_torso)) is False  # fmt: skip
    assert stage._swing_tilt(record, "left") is None


def test_the_carry_over_is_the_tilt_in_the_new_sole_rounded_once_per_term(monkeypatch) -> None:
    rng = np.random.default_rng(4)
    estimator = AttitudeEstimator(0.01)
    for roll, pitch in _tilts(rng, 300):
        old, new = _rotation(rng), _rotation(rng)
        row = _fused(_fused(_fused(rot_y(pitch), rot_x(roll)), old), new.T)[2]
        got = kernels.carry_over_tilt(roll, pitch, _rows(old), _rows(new))
        assert got == _tilt_of(row)
        # the estimator with and without the kernel
        results = []
        for compiled in (kernels, None):
            monkeypatch.setattr(attitude_module, "_kernels", compiled)
            estimator._front.angle, estimator._sag.angle = roll, pitch
            estimator._carry_over(_rows(old), _rows(new))
            results.append((estimator._front.angle, estimator._sag.angle))
        assert results[0] == got
        _same_as_python(*results)


def _leg(rng: np.random.Generator) -> tuple[tuple[float, ...], tuple[float, ...],
                                            tuple[float, ...]]:  # fmt: skip
    rotation = _rotation(rng)
    return ((0.0, 0.0, 0.0), tuple(rotation.ravel().tolist()),
            (*tuple(rng.uniform(-0.1, 0.1, 2).tolist()), float(rng.uniform(-0.35, -0.25))))


def _homogeneous(leg) -> np.ndarray:
    t = np.eye(4)
    t[:3, :3] = np.array(leg[1]).reshape(3, 3)
    t[:3, 3] = leg[2]
    return t


def test_the_measured_step_is_the_relative_sole_pose_rounded_once_per_term(monkeypatch) -> None:
    rng = np.random.default_rng(5)
    for _ in range(300):
        old, new = _leg(rng), _leg(rng)
        r, p = np.array(old[1]).reshape(3, 3), np.array(old[2])
        inverse = np.eye(4)
        inverse[:3, :3] = r.T
        # -R^T p as invert_pose writes it: the terms -r_ki p_k added in order
        inverse[:3, 3] = [-r[0, i] * p[0] + -r[1, i] * p[1] + -r[2, i] * p[2] for i in range(3)]
        a = _fused(inverse, _homogeneous(new))
        got = kernels.relative_sole(old, new)
        assert got == (a[0, 3], a[1, 3], math.atan2(a[1, 0], a[0, 0]))
        monkeypatch.setattr(odometry_module, "_kernels", None)
        python = tuple(odometry_module._relative(old, new))
        monkeypatch.setattr(odometry_module, "_kernels", kernels)
        assert tuple(odometry_module._relative(old, new)) == got
        _same_as_python(got, python)


def test_the_kernels_decline_what_their_python_paths_handle() -> None:
    """Non-finite inputs and other shapes return ``None``: the Python path then runs (and
    gives its NaN, which the engine's guards see)."""
    rows = _rows(np.eye(3))
    leg = ((0.0, 0.0, 0.0), tuple(np.eye(3).ravel().tolist()), (0.0, 0.05, -0.3))
    legs = FastLegKinematics(NaoModel.default(), np.zeros(26))
    swing = (np.zeros(26), LEG_JOINT_INDEX["left"], legs.compiled_params["left"])
    for bad in (math.nan, math.inf, -math.inf):
        assert kernels.swing_sole_tilt(*swing, bad, 0.0, rows) is None
        assert kernels.swing_sole_tilt(*swing, 0.0, 0.0, ((bad, 0.0, 0.0), *rows[1:])) is None
        assert kernels.carry_over_tilt(0.0, bad, rows, rows) is None
        assert kernels.carry_over_tilt(0.0, 0.0, rows, ((bad, 0.0, 0.0), *rows[1:])) is None
        assert kernels.relative_sole(leg, (leg[0], leg[1], (bad, 0.0, 0.0))) is None
    assert kernels.swing_sole_tilt(*swing, 0.0, 0.0, rows[:2]) is None
    assert kernels.swing_sole_tilt(np.zeros(26, np.float32), *swing[1:], 0.0, 0.0, rows) is None
    assert kernels.swing_sole_tilt(np.zeros(12), *swing[1:], 0.0, 0.0, rows) is None
    assert kernels.carry_over_tilt(0.0, 0.0, [list(r) for r in rows], rows) is None
    assert kernels.relative_sole(leg, leg[:2]) is None
    nan_leg = (leg[0], leg[1], (math.nan, 0.0, 0.0))
    assert math.isnan(odometry_module._relative(leg, nan_leg).x)
    with pytest.raises(TypeError):
        kernels.swing_sole_tilt(swing[0], swing[1], swing[2][:8], 0.0, 0.0, rows)
    with pytest.raises(TypeError):
        kernels.carry_over_tilt(0.0, 0.0, ((0.0, "a", 0.0), *rows[1:]), rows)
