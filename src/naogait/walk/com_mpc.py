"""CoM pattern generator: the preview MPC of Wieber (2006) on the cart-table model (thesis 4.5).

One :class:`CoMMpc` drives one horizontal axis of the centre of mass (the LIPM separates the
sagittal and frontal planes, thesis 4.4). The state is ``x_hat = (c, c_d, c_dd)`` [m, m/s,
m/s^2], the control is the jerk ``u = c_ddd`` [m/s^3], held constant over one period T
(thesis 4.5, 2.49-2.52):

    x_{k+1} = A x_k + B u_k,  A = [[1, T, T^2/2], [0, 1, T], [0, 0, 1]],  B = [T^3/6, T^2/2, T]
    p_k     = C x_k,          C = [1, 0, -h/g]        (cart-table ZMP, errata for 2.48)

Over a horizon of N cycles the ZMPs ``Z = [p_{k+1} .. p_{k+N}]`` are ``Z = Px x_hat + Pu X`` with
``X = [u_k .. u_{k+N-1}]`` (errata for 4.10-4.13):

    Px[i] = [1, iT, i^2 T^2 / 2 - h/g]                                    (i = 1..N)
    Pu[i, j] = (1 + 3(i-j) + 3(i-j)^2) T^3/6 - T h/g                   (j <= i, else 0)

The cost ``Q/2 |Z - Z_ref|^2 + R/2 |X|^2`` (errata for 4.6-4.8: Q on ZMP tracking, R on jerk)
is minimised by ``X* = -(Pu^T Pu + (R/Q) I)^-1 Pu^T (Px x_hat - Z_ref)`` (thesis 4.11); only its
first element is applied. Its row ``K = e (Pu^T Pu + (R/Q) I)^-1 Pu^T`` depends on T, N, h and
R/Q only, so it is computed once at construction and a cycle costs O(N):

    u_k = K Z_ref - (K Px) x_hat

The internal state is readable and writable (:attr:`CoMMpc.state`), and :meth:`CoMMpc.step`
can start from a given state: the engine steps from the state the angular-momentum
controller of chapter 5 has shifted (thesis Fig. 5.7).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from naogait.errors import InvalidInput
from naogait.model.postures import WALKING_COM_HEIGHT
from naogait.native import kernels as _kernels
from naogait.physics import GRAVITY


@dataclass(frozen=True)
class MpcConfig:
    """Tunables of the CoM MPC (thesis Table 4.1).

    Attributes:
        preview_time: Preview interval N T [s]; 1 s = N 100 at T 10 ms (thesis Table 4.1). The
            engine turns it into a horizon in cycles of its own period.
        r_over_q: Jerk weight over ZMP weight R/Q [-] (dimensionless, errata); 1e-7 (Table 4.1).
    """

    preview_time: float = 1.0
    r_over_q: float = 1e-7


def prediction_matrices(period: float, horizon: int, com_height: float,
                        gravity: float = GRAVITY) -> tuple[np.ndarray, np.ndarray]:
    """ZMP prediction matrices ``Px`` (N, 3) and ``Pu`` (N, N) (thesis 4.12-4.13, errata).

    Args:
        period: Control period T [s].
        horizon: Number of previewed cycles N.
        com_height: CoM height h above the ground [m].
        gravity: g [m/s^2].

    Returns:
        ``(Px, Pu)`` with ``Z = Px x_hat + Pu X`` for the ZMPs of cycles k+1..k+N [m].
    """
    t = period
    h_over_g = com_height / gravity
    i = np.arange(1, horizon + 1, dtype=float)
    px = np.column_stack([np.ones(horizon), i * t, i * i * t * t / 2.0 - h_over_g])
    d = i[:, None] - i[None, :]  # i - j
    pu = (1.0 + 3.0 * d + 3.0 * d * d) * t**3 / 6.0 - t * h_over_g
    pu = np.where(d >= 0.0, pu, 0.0)
    return px, pu


class CoMMpc:
    """Preview MPC of one CoM axis (Wieber 2006; thesis 4.5, 4.11).

    Args:
        period: Control period T [s] (10 ms on NAO V5, 12 ms on V6).
        horizon: Previewed cycles N (100 = 1 s at 10 ms, thesis Table 4.1).
        com_height: CoM height h of the cart-table model [m]
            (:data:`~naogait.model.postures.WALKING_COM_HEIGHT`, 260 mm, Table 4.1).
        r_over_q: R/Q, jerk weight over ZMP-tracking weight [-] (1e-7, Table 4.1).
        gravity: g [m/s^2] (:data:`naogait.physics.GRAVITY`).

    Raises:
        InvalidInput: a parameter is non-finite or out of range.
    """

    def __init__(self, period: float = 0.01, horizon: int = 100,
                 com_height: float = WALKING_COM_HEIGHT,
                 r_over_q: float = 1e-7, gravity: float = GRAVITY) -> None:
        for name, value in (("period", period), ("com_height", com_height),
                            ("r_over_q", r_over_q), ("gravity", gravity)):  # fmt: skip
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0.0):
                raise InvalidInput(f"{name} must be a positive finite number, got {value!r}")
        if isinstance(horizon, bool) or not isinstance(horizon, (int, np.integer)) or horizon < 1:
            raise InvalidInput(f"horizon must be a positive integer [cycles], got {horizon!r}")
        self.period = float(period)
        self.horizon = int(horizon)
        self.com_height = float(com_height)
        self.r_over_q = float(r_over_q)
        self.gravity = float(gravity)
        t = self.period
        self._a = np.array([[1.0, t, t * t / 2.0], [0.0, 1.0, t], [0.0, 0.0, 1.0]])
        self._b = np.array([t**3 / 6.0, t * t / 2.0, t])
        self._b_tuple = (float(self._b[0]), float(self._b[1]), float(self._b[2]))
        self._c = np.array([1.0, 0.0, -self.com_height / self.gravity])
        px, pu = prediction_matrices(t, self.horizon, self.com_height, self.gravity)
        hessian = pu.T @ pu + self.r_over_q * np.eye(self.horizon)
        # K = e H^-1 Pu^T: solve H w = e (H symmetric positive definite), then K = w^T Pu^T.
        e = np.zeros(self.horizon)
        e[0] = 1.0
        w = scipy.linalg.cho_solve(scipy.linalg.cho_factor(hessian), e)
        gain_ref = pu @ w
        gain_ref.setflags(write=False)
        self._gain_ref = gain_ref  # (N,): u_k = gain_ref . Z_ref - gain_state . x_hat
        self._gain_dot = gain_ref.dot  # the bound method, K . Z_ref per cycle
        # x_{k+1} = A x_k + B u_k as floats: T and T^2/2 (as (0.5 T) T, the order of the
        # expression it replaces), then B
        self._a_terms = (t, 0.5 * t * t)
        gain_state = gain_ref @ px
        self._gain_state = (float(gain_state[0]), float(gain_state[1]), float(gain_state[2]))
        # naogait._kernels.mpc_advance's constants: K Px, T, T^2/2, B
        self._kernel_constants = np.array([*self._gain_state, *self._a_terms,
                                           *self._b_tuple]).tobytes()  # fmt: skip
        self._state: tuple[float, float, float] = (0.0, 0.0, 0.0)
        self._jerk = 0.0

    # ------------------------------------------------------------------ state access
    @property
    def state(self) -> np.ndarray:
        """Current CoM state ``(c, c_d, c_dd)`` [m, m/s, m/s^2], a new read-only array (3,)."""
        out = np.array(self._state)
        out.setflags(write=False)
        return out

    @property
    def state_values(self) -> tuple[float, float, float]:
        """Current CoM state ``(c, c_d, c_dd)`` [m, m/s, m/s^2] as three floats (no array)."""
        return self._state

    @state.setter
    def state(self, value: np.ndarray) -> None:
        self.set_state(value)

    def set_state(self, state: np.ndarray) -> None:
        """Overwrite the internal CoM state (e.g. ``WalkEngine.com_state``).

        Raises:
            InvalidInput: ``state`` is not three finite numbers.
        """
        self._state = _values(_checked_state(state))

    @property
    def jerk(self) -> float:
        """Jerk applied by the last :meth:`step` [m/s^3]."""
        return self._jerk

    @property
    def zmp(self) -> float:
        """ZMP of the current state, ``p = c - (h/g) c_dd`` [m] (thesis 2.53)."""
        s = self._state
        return float(s[0] + self._c[2] * s[2])

    @property
    def gains(self) -> tuple[np.ndarray, np.ndarray]:
        """Precomputed ``(K, K Px)``: u = K Z_ref - (K Px) x_hat (thesis 4.11), (N,), (3,)."""
        return self._gain_ref, np.array(self._gain_state)

    def zmp_of(self, state: np.ndarray) -> float:
        """ZMP ``C x`` of a given state [m] (thesis 2.53)."""
        return float(state[0] + self._c[2] * state[2])

    def reset(self, state: np.ndarray | None = None) -> None:
        """Set the state (default: at rest at the origin) and forget the last jerk."""
        self._state = (0.0, 0.0, 0.0) if state is None else _values(_checked_state(state))
        self._jerk = 0.0

    # ------------------------------------------------------------------ one cycle
    def step(self, state: np.ndarray | None, zmp_ref: np.ndarray, *,
             check: bool = True) -> np.ndarray:
        """Advance one cycle: optimal jerk for the preview, then the next state (thesis 4.11).

        ``u_k = K Z_ref - (K Px) x_k`` and ``x_{k+1} = A x_k + B u_k`` (thesis 4.5). The result
        becomes the internal state.

        Args:
            state: ``(c, c_d, c_dd)`` at cycle k [m, m/s, m/s^2], (3,); ``None`` uses the
                internal state.
            zmp_ref: ZMP reference for cycles k+1..k+N [m], (N,).
            check: Validate shapes and finiteness (the engine's per-cycle call skips it).

        Returns:
            The state at cycle k+1, (3,).

        Raises:
            InvalidInput: (with ``check``) wrong shape or non-finite values.
        """
        if state is None:
            c, v, a = self._state
        else:
            x = _checked_state(state) if check else state
            c, v, a = x.tolist() if isinstance(x, np.ndarray) else map(float, x)
        if check:
            zmp_ref = np.asarray(zmp_ref, dtype=float)
            if zmp_ref.shape != (self.horizon,):
                raise InvalidInput(f"zmp_ref must have shape ({self.horizon},) [m], "
                                   f"got {zmp_ref.shape}")  # fmt: skip
            if not np.all(np.isfinite(zmp_ref)):
                raise InvalidInput("zmp_ref must be finite [m], got non-finite values")
        return np.array(self.advance(c, v, a, zmp_ref))

    def advance(self, c: float, v: float, a: float,
                zmp_ref: np.ndarray) -> tuple[float, float, float]:
        """:meth:`step` from the state ``(c, v, a)``, unchecked, the next state as floats.

        ``u_k = K Z_ref - (K Px) x_k``, ``x_{k+1} = A x_k + B u_k`` (thesis 4.11, 4.5); the
        result becomes the internal state. The engine's per-cycle call.

        Args:
            c: CoM position at cycle k [m].
            v: Its velocity [m/s].
            a: Its acceleration [m/s^2].
            zmp_ref: ZMP reference for cycles k+1..k+N [m], (N,) float array.

        With the compiled kernels (:mod:`naogait.native`) a finite cycle on a contiguous
        float64 reference is ``naogait._kernels.mpc_advance``, the same arithmetic with
        ``K . Z_ref`` rounded as numpy's BLAS rounds it with FMA.
        """
        if _kernels is not None:
            out = _kernels.mpc_advance(self._kernel_constants, self._gain_ref, zmp_ref, c, v, a)
            if out is not None:
                c, v, a, self._jerk = out
                self._state = nxt = (c, v, a)
                return nxt
        g0, g1, g2 = self._gain_state
        u = float(self._gain_dot(zmp_ref)) - (g0 * c + g1 * v + g2 * a)
        t, half_t2 = self._a_terms
        b0, b1, b2 = self._b_tuple
        # A x + B u, A = [[1, T, T^2/2], [0, 1, T], [0, 0, 1]], B = (b0, b1, b2)
        nxt = (c + t * v + half_t2 * a + b0 * u, v + t * a + b1 * u, a + b2 * u)
        self._state = nxt
        self._jerk = u
        return nxt


def advance_pair(mpc_x: CoMMpc, mpc_y: CoMMpc, x: tuple[float, float, float],
                 y: tuple[float, float, float],
                 zmp_rows: np.ndarray) -> tuple[tuple[float, float, float],
                                                tuple[float, float, float]]:
    """:meth:`CoMMpc.advance` of both horizontal axes; their next states.

    ``mpc_x`` advances from the state ``x`` on the first row of ``zmp_rows`` (2, N), ``mpc_y``
    from ``y`` on the second. The engine's per-cycle call (the LIPM's axes are independent,
    thesis 4.5). With the compiled kernels both axes are one
    ``naogait._kernels.mpc_advance_pair``, the same floats.
    """
    if _kernels is not None:
        out = _kernels.mpc_advance_pair(mpc_x._kernel_constants, mpc_x._gain_ref,
                                        mpc_y._kernel_constants, mpc_y._gain_ref, zmp_rows,
                                        x, y)  # fmt: skip
        if out is not None:
            sx, sy, mpc_x._jerk, mpc_y._jerk = out
            mpc_x._state, mpc_y._state = sx, sy
            return sx, sy
    return mpc_x.advance(*x, zmp_rows[0]), mpc_y.advance(*y, zmp_rows[1])


def _values(state: np.ndarray) -> tuple[float, float, float]:
    x, v, a = state.tolist()
    return x, v, a


def _checked_state(state: np.ndarray) -> np.ndarray:
    try:
        arr = np.array(state, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InvalidInput(f"state must be three numbers [m, m/s, m/s^2], got {state!r}") from exc
    if arr.shape != (3,):
        raise InvalidInput(f"state must be (position, velocity, acceleration) with shape (3,), "
                           f"got shape {arr.shape}")  # fmt: skip
    if not np.all(np.isfinite(arr)):
        raise InvalidInput(f"state must be finite [m, m/s, m/s^2], got {arr.tolist()}")
    return arr
