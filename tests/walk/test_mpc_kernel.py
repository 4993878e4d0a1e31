"""The compiled MPC cycle (``naogait._kernels.mpc_advance``) against exact arithmetic and numpy.

:meth:`naogait.walk.com_mpc.CoMMpc.advance` forms ``K . Z_ref`` with numpy's dot, which hands
it to OpenBLAS's ddot. The kernel rounds that dot as the ddot kernel of x86-64 with FMA
does: each complete block of 16 entries in 16 lanes of fused multiply-adds from +0.0, the
lanes summed pairwise in a fixed order, the rest added entry by entry.

The references here are independent of the C library's fma and of any BLAS: the same order
with each fused multiply-add rounded once from exact rationals, and the exact dot product,
against which any order of summation errs by at most ``n u sum |x_i y_i|``. Against numpy
(the Python path) the kernel must give the same floats where numpy's dot rounds that way
(checked on this host by a probe of the same reference) and stay within the bound elsewhere.
"""

from __future__ import annotations

from fractions import Fraction

import numpy as np
import pytest

from naogait.native import kernels
from naogait.walk import com_mpc
from naogait.walk.com_mpc import CoMMpc

pytestmark = pytest.mark.skipif(kernels is None, reason="the compiled kernels are not built")

_UNIT_ROUNDOFF = 2.0**-53


def _fma(a: float, b: float, c: float) -> float:
    """``a b + c`` rounded once: the exact rational, correctly rounded to a float."""
    return float(Fraction(a) * Fraction(b) + Fraction(c))


def _blocked_dot(x: list[float], y: list[float]) -> float:
    """The ddot order: 16 lanes of fused multiply-adds, summed pairwise, then the rest."""
    n = len(x)
    blocked = n - n % 16
    dot = 0.0
    if blocked:
        lane = [[0.0] * 4 for _ in range(4)]
        for j in range(0, blocked, 16):
            for k in range(4):
                for m in range(4):
                    i = j + 4 * k + m
                    lane[k][m] = _fma(x[i], y[i], lane[k][m])
        half = [(lane[k][0] + lane[k][2], lane[k][1] + lane[k][3]) for k in range(4)]
        low = (half[0][0] + half[1][0], half[0][1] + half[1][1])
        high = (half[2][0] + half[3][0], half[2][1] + half[3][1])
        dot = (low[0] + high[0]) + (low[1] + high[1])
    for i in range(blocked, n):
        dot += y[i] * x[i]
    return 0.0 + dot


def _compiled_dot(x: np.ndarray, y: np.ndarray) -> float:
    """The kernel's dot: ``u`` of a cycle from the zero state (``u = K . Z_ref - 0``)."""
    constants = np.zeros(8).tobytes()
    out = kernels.mpc_advance(constants, x, y, 0.0, 0.0, 0.0)
    assert out is not None
    return out[3]


def _numpy_dot_is_blocked() -> bool:
    """Whether numpy's dot on this host rounds as :func:`_blocked_dot`."""
    rng = np.random.default_rng(5)
    for n in (16, 37, 100):
        for _ in range(50):
            x, y = rng.standard_normal(n), rng.standard_normal(n)
            if float(x.dot(y)) != _blocked_dot(x.tolist(), y.tolist()):
                return False
    return True


NUMPY_DOT_IS_BLOCKED = _numpy_dot_is_blocked()


@pytest.mark.parametrize("n", [1, 7, 15, 16, 17, 32, 49, 100, 163])
def test_the_dot_is_the_blocked_order_rounded_once_per_term(n: int) -> None:
    rng = np.random.default_rng(n)
    for _ in range(40):
        x = rng.standard_normal(n) * 10.0 ** rng.uniform(-4, 4)
        y = rng.standard_normal(n) * 10.0 ** rng.uniform(-4, 4)
        dot = _compiled_dot(x, y)
        assert dot == _blocked_dot(x.tolist(), y.tolist())
        exact = sum(Fraction(a) * Fraction(b) for a, b in zip(x.tolist(), y.tolist(), strict=True))
        bound = n * _UNIT_ROUNDOFF * float(np.abs(x * y).sum()) * (1.0 + 1e-9)
        assert abs(Fraction(dot) - exact) <= Fraction(bound)


def _advance_both_ways(monkeypatch, mpc_state, z: np.ndarray) -> tuple[tuple, tuple]:
    compiled, python = CoMMpc(), CoMMpc()
    a = compiled.advance(*mpc_state, z)
    monkeypatch.setattr(com_mpc, "_kernels", None)
    b = python.advance(*mpc_state, z)
    monkeypatch.undo()
    assert compiled.jerk == pytest.approx(python.jerk, rel=0.0, abs=1e-9)
    return (*a, compiled.jerk), (*b, python.jerk)


def test_the_cycle_is_the_python_method(monkeypatch) -> None:
    rng = np.random.default_rng(11)
    horizon = CoMMpc().horizon
    for k in range(300):
        # a piecewise-constant reference of footsteps, now and then with noise on it
        steps = rng.uniform(-0.1, 0.1, 4)
        z = np.repeat(steps, -(-horizon // 4))[:horizon].copy()
        if k % 3 == 0:
            z += rng.normal(0.0, 1e-3, horizon)
        state = tuple(rng.normal(0.0, [0.05, 0.2, 1.0]).tolist())
        compiled, python = _advance_both_ways(monkeypatch, state, z)
        if NUMPY_DOT_IS_BLOCKED:
            assert compiled == python
        else:  # another BLAS sums the dot its own way: the last bits may differ
            np.testing.assert_allclose(compiled, python, rtol=1e-12, atol=1e-15)


def test_the_cycle_declines_what_the_python_method_handles(monkeypatch) -> None:
    mpc = CoMMpc()
    constants, gain = mpc._kernel_constants, mpc._gain_ref
    z = np.full(mpc.horizon, 0.02)
    assert kernels.mpc_advance(constants, gain, z, 0.0, 0.0, 0.0) is not None
    declined = [
        (z.astype(np.float32), 0.0),  # another dtype
        (np.repeat(z, 2)[::2], 0.0),  # not contiguous
        (z[:-1], 0.0),  # another length
        (np.where(np.arange(z.size) == 3, np.nan, z), 0.0),  # a NaN in the reference
        (z, np.nan),  # a NaN in the state
        (z * 1e308, 0.0),  # the jerk overflows
        (list(z), 0.0),  # not a buffer
    ]
    for ref, c in declined:
        assert kernels.mpc_advance(constants, gain, ref, c, 0.0, 0.0) is None
        if isinstance(ref, np.ndarray) and ref.shape == z.shape:
            # the method then gives the Python path's answer (numpy's dot), NaN and inf too
            with np.errstate(over="ignore", invalid="ignore"):
                compiled = CoMMpc().advance(c, 0.0, 0.0, ref)
                monkeypatch.setattr(com_mpc, "_kernels", None)
                python = CoMMpc().advance(c, 0.0, 0.0, ref)
                monkeypatch.undo()
            np.testing.assert_array_equal(compiled, python)
    with pytest.raises(TypeError):
        kernels.mpc_advance(constants[:-8], gain, z, 0.0, 0.0, 0.0)
    with pytest.raises(TypeError):
        kernels.mpc_advance(constants, gain, z, "0", 0.0, 0.0)
    with pytest.raises(TypeError):
        kernels.mpc_advance(constants, gain, z, 0.0, 0.0)


def test_both_axes_at_once_are_each_axis_alone(monkeypatch) -> None:
    """``advance_pair`` (one compiled call) against two :meth:`CoMMpc.advance` calls."""
    rng = np.random.default_rng(12)
    horizon = CoMMpc().horizon
    pair_x, pair_y, alone_x, alone_y = CoMMpc(), CoMMpc(), CoMMpc(), CoMMpc()
    window = np.repeat(rng.uniform(-0.1, 0.1, (2, 8)), -(-2 * horizon // 8), axis=1)
    window.setflags(write=False)
    for k in range(200):
        rows = window[:, k % horizon:k % horizon + horizon]  # a view, as the engine's
        x = tuple(rng.normal(0.0, [0.05, 0.2, 1.0]).tolist())
        y = tuple(rng.normal(0.0, [0.05, 0.2, 1.0]).tolist())
        sx, sy = com_mpc.advance_pair(pair_x, pair_y, x, y, rows)
        assert (sx, sy) == (alone_x.advance(*x, rows[0]), alone_y.advance(*y, rows[1]))
        assert (pair_x.jerk, pair_y.jerk) == (alone_x.jerk, alone_y.jerk)
        assert (pair_x.state_values, pair_y.state_values) == (sx, sy)
    # declined: a NaN in either row, rows of another kind; the method answers for both
    rows = np.array(window[:, :horizon])
    constants, gain = pair_x._kernel_constants, pair_x._gain_ref
    for bad in (np.where(np.arange(horizon) == 5, np.nan, rows), rows[:, ::-1],
                rows.astype(np.float32), rows[:, :-1], rows[:1]):
        assert kernels.mpc_advance_pair(constants, gain, constants, gain, bad,
                                        (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)) is None
    bad = rows.copy()
    bad[1, 3] = np.nan
    with np.errstate(invalid="ignore"):
        sx, sy = com_mpc.advance_pair(pair_x, pair_y, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), bad)
    assert sx == alone_x.advance(0.0, 0.0, 0.0, bad[0])
    assert np.isnan(sy[0])
    with pytest.raises(TypeError):
        kernels.mpc_advance_pair(constants, gain, constants, gain, rows, (0.0, 0.0), (0.0,) * 3)
