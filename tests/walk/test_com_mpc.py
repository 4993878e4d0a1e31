"""CoM MPC (thesis 4.5, Wieber 2006) against an independent brute-force QP solve."""

from __future__ import annotations

import numpy as np
import pytest

from naogait.errors import InvalidInput
from naogait.walk import CoMMpc, prediction_matrices

G = 9.81


def _dynamics(period: float, com_height: float):
    t = period
    a = np.array([[1.0, t, t * t / 2], [0.0, 1.0, t], [0.0, 0.0, 1.0]])
    b = np.array([t**3 / 6, t * t / 2, t])
    c = np.array([1.0, 0.0, -com_height / G])
    return a, b, c


def _rollout_matrices(period: float, horizon: int, com_height: float):
    """Px, Pu by simulating the cart-table model: response of p_{k+i} to x_k and to each jerk."""
    a, b, c = _dynamics(period, com_height)
    px = np.zeros((horizon, 3))
    for col in range(3):
        x = np.eye(3)[col]
        for i in range(horizon):
            x = a @ x
            px[i, col] = c @ x
    # time-invariant system: the response to a jerk at cycle j is the response to a jerk at
    # cycle 0 delayed by j cycles
    impulse = np.zeros(horizon)
    x = np.zeros(3)
    for i in range(horizon):
        x = a @ x + b * (1.0 if i == 0 else 0.0)
        impulse[i] = c @ x
    pu = np.zeros((horizon, horizon))
    for j in range(horizon):
        pu[j:, j] = impulse[: horizon - j]
    return px, pu


def _brute_force_next(state, zmp_ref, period, horizon, com_height, r_over_q):
    """Solve the whole N-horizon QP as stacked least squares and apply its first jerk."""
    px, pu = _rollout_matrices(period, horizon, com_height)
    # min Q/2 |Px x + Pu X - Z|^2 + R/2 |X|^2  ==  min |[Pu; sqrt(R/Q) I] X - [Z - Px x; 0]|^2
    lhs = np.vstack([pu, np.sqrt(r_over_q) * np.eye(horizon)])
    rhs = np.concatenate([zmp_ref - px @ state, np.zeros(horizon)])
    jerks = np.linalg.lstsq(lhs, rhs, rcond=None)[0]
    a, b, _ = _dynamics(period, com_height)
    return a @ state + b * jerks[0]


def test_prediction_matrices_equal_rollout() -> None:
    px, pu = prediction_matrices(0.01, 40, 0.26, G)
    px_ref, pu_ref = _rollout_matrices(0.01, 40, 0.26)
    np.testing.assert_allclose(px, px_ref, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(pu, pu_ref, rtol=1e-12, atol=1e-15)


@pytest.mark.parametrize(("period", "horizon", "com_height", "r_over_q"), [
    (0.01, 100, 0.26, 1e-7),   # thesis Table 4.1
    (0.012, 83, 0.26, 1e-7),   # NAO V6 cycle, 1 s preview
    (0.01, 30, 0.22, 1e-5),
])  # fmt: skip
def test_next_state_equals_brute_force_qp(period, horizon, com_height, r_over_q) -> None:
    rng = np.random.default_rng(7)
    mpc = CoMMpc(period=period, horizon=horizon, com_height=com_height, r_over_q=r_over_q)
    for _ in range(5):
        state = rng.normal(size=3) * (0.05, 0.2, 1.0)
        zmp_ref = np.repeat(rng.uniform(-0.08, 0.08, size=-(-horizon // 25)), 25)[:horizon]
        zmp_ref = zmp_ref + rng.normal(scale=0.002, size=horizon)
        expected = _brute_force_next(state, zmp_ref, period, horizon, com_height, r_over_q)
        got = mpc.step(state, zmp_ref)
        # each component to 1e-9 relative
        np.testing.assert_allclose(got, expected, rtol=1e-9, atol=0.0)


def test_internal_state_is_used_and_writable() -> None:
    mpc = CoMMpc(horizon=50)
    zmp_ref = np.full(50, 0.03)
    mpc.set_state(np.array([0.01, 0.02, 0.0]))
    via_state = CoMMpc(horizon=50).step(np.array([0.01, 0.02, 0.0]), zmp_ref)
    via_internal = mpc.step(None, zmp_ref)
    np.testing.assert_allclose(via_internal, via_state, rtol=0, atol=0)
    np.testing.assert_array_equal(mpc.state, via_internal)
    # the property is a read-only copy: writing through it is refused, the setter works
    with pytest.raises(ValueError, match="read-only"):
        mpc.state[0] = 1.0
    mpc.state = np.array([0.5, 0.0, 0.0])
    assert mpc.state[0] == 0.5
    # the returned next state does not alias the internal one
    nxt = mpc.step(None, zmp_ref)
    nxt[0] = 99.0
    assert mpc.state[0] != 99.0


def test_zmp_is_cart_table_output() -> None:
    mpc = CoMMpc(com_height=0.26)
    mpc.reset(np.array([0.1, 0.3, -2.0]))
    assert mpc.zmp == pytest.approx(0.1 - 0.26 / G * -2.0, rel=1e-15)


def test_constant_reference_is_tracked_and_cart_table_holds() -> None:
    """A step in the reference is reached; every cycle obeys x_{k+1} = A x_k + B u_k."""
    mpc = CoMMpc()
    a, b, c = _dynamics(0.01, 0.26)
    ref = np.full(100, 0.05)
    state = mpc.state
    for _ in range(400):
        nxt = mpc.step(None, ref)
        np.testing.assert_allclose(nxt, a @ state + b * mpc.jerk, rtol=0, atol=1e-15)
        state = nxt
    assert c @ state == pytest.approx(0.05, abs=1e-6)
    assert state[0] == pytest.approx(0.05, abs=1e-6)
    assert abs(state[1]) < 1e-6


def test_step_cost_is_precomputed_gain() -> None:
    """u = K Z_ref - (K Px) x with K the first row of (Pu^T Pu + R/Q I)^-1 Pu^T (thesis 4.11)."""
    mpc = CoMMpc(horizon=60)
    px, pu = prediction_matrices(0.01, 60, 0.26, G)
    k = np.linalg.solve(pu.T @ pu + 1e-7 * np.eye(60), pu.T)[0]
    gain_ref, gain_state = mpc.gains
    np.testing.assert_allclose(gain_ref, k, rtol=1e-8)
    np.testing.assert_allclose(gain_state, k @ px, rtol=1e-8)


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"period": 0.0}, "period must be a positive"),
    ({"period": float("nan")}, "period must be a positive"),
    ({"horizon": 0}, "horizon must be a positive integer"),
    ({"horizon": 2.5}, "horizon must be a positive integer"),
    ({"com_height": -0.1}, "com_height must be a positive"),
    ({"r_over_q": 0.0}, "r_over_q must be a positive"),
])  # fmt: skip
def test_bad_construction_raises(kwargs, match) -> None:
    with pytest.raises(InvalidInput, match=match):
        CoMMpc(**kwargs)


def test_bad_step_inputs_raise() -> None:
    mpc = CoMMpc(horizon=10)
    with pytest.raises(InvalidInput, match=r"zmp_ref must have shape \(10,\)"):
        mpc.step(None, np.zeros(9))
    with pytest.raises(InvalidInput, match="zmp_ref must be finite"):
        mpc.step(None, np.full(10, np.nan))
    with pytest.raises(InvalidInput, match=r"state must be .* shape \(3,\)"):
        mpc.step(np.zeros(2), np.zeros(10))
    with pytest.raises(InvalidInput, match="state must be finite"):
        mpc.set_state([0.0, np.inf, 0.0])
    with pytest.raises(InvalidInput, match="state must be three numbers"):
        mpc.set_state(["a", 0.0, 0.0])
    # the refused inputs left the state alone
    np.testing.assert_array_equal(mpc.state, np.zeros(3))
