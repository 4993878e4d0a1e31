"""Angular-momentum controller (thesis 5.3) on a simulated tilting-base inverted pendulum."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from naogait.balance import (
    AngularMomentumConfig,
    AngularMomentumController,
    angular_momentum_shift,
    bounded_shift,
)
from naogait.errors import InvalidInput
from naogait.model import NaoModel

G = 9.81
Z = 0.26
T = 0.01
MODEL = NaoModel.default()
FOOT = MODEL.foot


def axis_rotation(axis: np.ndarray, angle: float) -> np.ndarray:
    x, y, z = axis
    c, s = math.cos(angle), math.sin(angle)
    v = 1.0 - c
    return np.array([[c + x * x * v, x * y * v - z * s, x * z * v + y * s],
                     [y * x * v + z * s, c + y * y * v, y * z * v - x * s],
                     [z * x * v - y * s, z * y * v + x * s, c + z * z * v]])


class TiltingBasePendulum:
    """Rigid sole rocking on one of two parallel edges with a point mass on it (thesis 5.3.2).

    The sole rotates by ``phi`` about the unit axis ``n`` (e_y: pitch, e_x: roll) through the
    edge that stays on the ground; the mass sits at ``r(t)`` in the sole frame and moves at a
    prescribed velocity (the controller's CoM shift). Lagrange's equation for ``phi`` with
    ``rho = r - edge`` (point mass, unit mass):

        |n x rho|^2 phi_dd = -g e_z . R(phi) (n x rho) - 2 (n x rho).(n x rho_d) phi_d
                             - (n x rho) . rho_dd

    integrated with fixed-step RK4 (0.2 ms). When ``phi`` crosses 0 the other edge takes over
    with ``phi_d`` unchanged (the lossless rigid idealisation of the thesis: "these
    oscillations will repeat perpetually").
    """

    DT = 2e-4

    def __init__(self, axis: np.ndarray, edges: dict[int, np.ndarray], com: np.ndarray):
        self.n = np.asarray(axis, dtype=float)
        self.edges = edges  # sign of phi -> a point on the edge, sole frame
        self.com = np.asarray(com, dtype=float)
        self.com_velocity = np.zeros(3)
        self.n_tuple = tuple(float(v) for v in self.n)
        self.v_tuple = (0.0, 0.0, 0.0)
        self.phi = 0.0
        self.phi_d = 0.0

    def _side(self) -> int:
        if self.phi != 0.0:
            return 1 if self.phi > 0.0 else -1
        return 1 if self.phi_d >= 0.0 else -1

    def _accel(self, phi: float, phi_d: float, rho: tuple[float, float, float]) -> float:
        nx, ny, nz = self.n_tuple
        rx, ry, rz = rho
        vx, vy, vz = self.v_tuple
        # n x rho, n x v
        ax, ay, az = ny * rz - nz * ry, nz * rx - nx * rz, nx * ry - ny * rx
        bx, by, bz = ny * vz - nz * vy, nz * vx - nx * vz, nx * vy - ny * vx
        c, s = math.cos(phi), math.sin(phi)
        w = 1.0 - c
        # Third row of the rotation about n by phi (Rodrigues).
        r0, r1, r2 = nz * nx * w - ny * s, nz * ny * w + nx * s, c + nz * nz * w
        grav = -G * (r0 * ax + r1 * ay + r2 * az)
        cor = -2.0 * (ax * bx + ay * by + az * bz) * phi_d
        return (grav + cor) / (ax * ax + ay * ay + az * az)

    def _rk4(self, phi: float, phi_d: float, rho: np.ndarray, h: float) -> tuple[float, float]:
        vx, vy, vz = self.v_tuple
        r = (float(rho[0]), float(rho[1]), float(rho[2]))
        mid = (r[0] + 0.5 * h * vx, r[1] + 0.5 * h * vy, r[2] + 0.5 * h * vz)
        end = (r[0] + h * vx, r[1] + h * vy, r[2] + h * vz)
        a1 = self._accel(phi, phi_d, r)
        a2 = self._accel(phi + 0.5 * h * phi_d, phi_d + 0.5 * h * a1, mid)
        a3 = self._accel(phi + 0.5 * h * (phi_d + 0.5 * h * a1), phi_d + 0.5 * h * a2, mid)
        a4 = self._accel(phi + h * (phi_d + 0.5 * h * a2), phi_d + h * a3, end)
        phi_new = phi + h * phi_d + h * h / 6.0 * (a1 + a2 + a3)
        phi_d_new = phi_d + h / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
        return phi_new, phi_d_new

    def set_com_velocity(self, v: np.ndarray) -> None:
        """Change the mass' velocity in the sole frame at an instant: momentum-conserving jump
        of phi_d (the generalised momentum |n x rho|^2 phi_d + (n x rho).r_d is continuous)."""
        v = np.asarray(v, dtype=float)
        rho = self.com - self.edges[self._side()]
        nr = np.cross(self.n, rho)
        if self.phi != 0.0 or self.phi_d != 0.0:
            self.phi_d -= float(nr @ (v - self.com_velocity)) / float(nr @ nr)
        self.com_velocity = v
        self.v_tuple = (float(v[0]), float(v[1]), float(v[2]))

    def advance(self, duration: float) -> None:
        steps = round(duration / self.DT)
        for _ in range(steps):
            self._substep(self.DT)

    def _substep(self, h: float) -> None:
        if self.phi == 0.0 and abs(self.phi_d) < 1e-9:
            self.phi_d = 0.0  # flat and at rest: stays flat (CoM over the sole)
            self.com = self.com + self.com_velocity * h
            return
        side = self._side()
        rho = self.com - self.edges[side]
        phi, phi_d = self._rk4(self.phi, self.phi_d, rho, h)
        if phi * side < 0.0:  # crossed flat: land on 0 (secant), go on about the other edge
            h0 = h * self.phi / (self.phi - phi)
            _, phi_d = self._rk4(self.phi, self.phi_d, rho, h0)
            self.phi, self.phi_d = 0.0, phi_d
            self.com = self.com + self.com_velocity * h0
            if h - h0 > 0.0:
                self._substep(h - h0)
            return
        self.phi, self.phi_d = phi, phi_d
        self.com = self.com + self.com_velocity * h


def simulate(plane: str, gain: float, rate_step: float = 1.0, duration: float = 3.0,
             lag_cycles: int = 0):
    """Step in tilt rate at t = 0 on a still robot whose CoM is over the ankle (Fig. 5.5);
    the controller runs every 10 ms on the true tilt (optionally ``lag_cycles`` old) and its
    CoM shift is executed as a ramp over the next cycle. No MPC pulls the CoM back."""
    config = AngularMomentumConfig(gain_sagittal=gain, gain_frontal=gain)
    ctrl = AngularMomentumController(MODEL, T, config)
    if plane == "sagittal":
        axis = np.array([0.0, 1.0, 0.0])  # positive pitch: toe down, rocks on the toe
        edges = {1: np.array([FOOT.toe_x, 0.0, 0.0]), -1: np.array([FOOT.heel_x, 0.0, 0.0])}
    else:
        axis = np.array([1.0, 0.0, 0.0])  # positive roll lifts the left edge (left sole)
        edges = {1: np.array([0.0, FOOT.inner_y, 0.0]), -1: np.array([0.0, FOOT.outer_y, 0.0])}
    tbip = TiltingBasePendulum(axis, edges, np.array([0.0, 0.0, Z]))
    tbip.phi_d = rate_step
    com_x, com_y = np.zeros(3), np.zeros(3)  # the MPC state, in the sole frame (pose 0)
    tilts = [0.0] * (lag_cycles + 1)
    log = []
    for k in range(round(duration / T)):
        tilts.append(tbip.phi)
        phi = tilts[-1 - lag_cycles]
        roll, pitch = (0.0, phi) if plane == "sagittal" else (phi, 0.0)
        out = ctrl.step(roll, pitch, com_x, com_y, (0.0, 0.0, 0.0), "left")
        shift = np.r_[out.shift_applied, 0.0]
        com_x, com_y = out.com_x, out.com_y
        tbip.set_com_velocity(shift / T)
        tbip.advance(T)
        log.append(((k + 1) * T, tbip.phi, tbip.com.copy()))
    return log


def metrics(log):
    t = np.array([e[0] for e in log])
    phi = np.array([e[1] for e in log])
    first_peak = float(np.max(np.abs(phi[t < 0.5])))
    late = float(np.max(np.abs(phi[t > 2.0])))
    above = np.nonzero(np.abs(phi) > 0.1 * first_peak)[0]
    settling = float(t[above[-1]]) if len(above) else 0.0
    return first_peak, late, settling


# Rate steps: 1 rad/s sagittal; 0.5 rad/s frontal, where 1 rad/s would carry the rigid sole
# over its narrow (39 mm) inner edge, g (sqrt(d^2 + z^2) - z) < (d^2 + z^2) w^2 / 2.
@pytest.mark.parametrize(("plane", "rate_step"), [("sagittal", 1.0), ("frontal", 0.5)])
def test_tilting_base_pendulum_oscillates_open_loop_and_settles_with_controller(plane,
                                                                                rate_step):
    open_peak, open_late, open_settle = metrics(simulate(plane, 0.0, rate_step))
    ctrl_peak, ctrl_late, ctrl_settle = metrics(simulate(plane, 2.5, rate_step))
    # Open loop: the rigid TBIP rocks on perpetually with the same amplitude.
    assert open_late > 0.95 * open_peak
    assert open_settle > 2.9
    # Controlled: a smaller first swing, settled (10 % band) within 1 s, under 2 % of the
    # open-loop amplitude after 2 s.
    assert ctrl_peak < 0.8 * open_peak
    assert ctrl_settle < 1.0
    assert ctrl_late < 0.02 * open_late


def test_the_damping_sign_matters():
    """The opposite sign (P < 0 in 5.8) pumps energy in: the sole tips over (or swings wider)."""
    open_peak = max(abs(e[1]) for e in simulate("sagittal", gain=0.0, duration=1.0))
    log = simulate_with_sign_flip()
    assert max(abs(e[1]) for e in log) > 1.5 * open_peak


def simulate_with_sign_flip():
    # A negative gain is refused by the config, so flip the tilt sign fed to the controller.
    ctrl = AngularMomentumController(MODEL, T)
    tbip = TiltingBasePendulum(np.array([0.0, 1.0, 0.0]),
                               {1: np.array([FOOT.toe_x, 0.0, 0.0]),
                                -1: np.array([FOOT.heel_x, 0.0, 0.0])},
                               np.array([0.0, 0.0, Z]))
    tbip.phi_d = 1.0
    com_x = com_y = np.zeros(3)
    log = []
    for k in range(100):
        out = ctrl.step(0.0, -tbip.phi, com_x, com_y, (0.0, 0.0, 0.0), "left")
        com_x, com_y = out.com_x, out.com_y
        tbip.set_com_velocity(np.r_[out.shift_applied, 0.0] / T)
        tbip.advance(T)
        log.append(((k + 1) * T, tbip.phi))
        if abs(tbip.phi) > 0.5:
            break
    return log


def test_with_sensorimotor_lag_the_controller_still_cuts_the_oscillation():
    """With the 40 ms lag the rigid model keeps a small limit cycle (its rocking frequency
    grows without bound as the amplitude shrinks), but well below the open-loop one."""
    _, open_late, _ = metrics(simulate("sagittal", gain=0.0))
    _, lag_late, _ = metrics(simulate("sagittal", gain=2.5, lag_cycles=4))
    assert lag_late < 0.4 * open_late


# ---------------------------------------------------------------------- the shift itself
def test_shift_is_p_theta_t_with_documented_signs():
    x, y = angular_momentum_shift(roll=0.1, pitch=0.2, gain_sagittal=2.0, gain_frontal=3.0,
                                  period=0.01)
    assert x == pytest.approx(2.0 * 0.2 * 0.01)  # toe down -> CoM forward
    assert y == pytest.approx(-3.0 * 0.1 * 0.01)  # left edge up (tips right) -> CoM right
    assert angular_momentum_shift(0.01, -0.02, 2.0, 2.0, 0.01, deadband=0.015) == (
        pytest.approx(-2.0 * 0.005 * 0.01), 0.0)
    assert angular_momentum_shift(math.nan, 0.1, 2.0, 2.0, 0.01) == (0.0, 0.0)


def test_controller_rotates_shift_into_the_mpc_frame_and_keeps_velocity():
    ctrl = AngularMomentumController(MODEL, T)
    com_x = np.array([1.0, 0.05, 0.3])
    com_y = np.array([2.0, -0.02, 0.1])
    # Support sole at (1.0, 2.0) heading +90 deg: sole x is world +y.
    out = ctrl.step(0.0, 0.1, com_x, com_y, (1.0, 2.0, math.pi / 2), "left")
    p = ctrl.config.gain_sagittal
    np.testing.assert_allclose(out.shift_applied, [p * 0.1 * T, 0.0])
    np.testing.assert_allclose(out.com_x, [1.0, 0.05, 0.3], atol=1e-15)
    np.testing.assert_allclose(out.com_y, [2.0 + p * 0.1 * T, -0.02, 0.1], atol=1e-15)
    assert out.bounded == (False, False)
    assert ctrl.last is out


def test_bounds_stop_the_yield_at_the_sole_edge():
    ctrl = AngularMomentumController(MODEL, T)
    lo, hi = ctrl.sagittal_bounds
    assert lo == pytest.approx(FOOT.heel_x + 0.01) and hi == pytest.approx(FOOT.toe_x - 0.01)
    com_x = np.array([hi - 0.001, 0.0, 0.0])
    out = ctrl.step(0.0, 1.0, com_x, np.zeros(3), (0.0, 0.0, 0.0), "left")
    assert out.com_x[0] == pytest.approx(hi)
    assert out.bounded == (True, False)
    # Right support: outward is -y; the outer bound is at -(outer_y - margin).
    lo_r, hi_r = ctrl.frontal_bounds("right")
    assert lo_r == pytest.approx(-(FOOT.outer_y - 0.01))
    assert hi_r == pytest.approx(ctrl.config.frontal_inward_limit)
    com_y = np.array([lo_r + 0.0005, 0.0, 0.0])
    out = ctrl.step(1.0, 0.0, np.zeros(3), com_y, (0.0, 0.0, 0.0), "right")  # tips right
    assert out.com_y[0] == pytest.approx(lo_r)


@settings(max_examples=300, deadline=None)
@given(position=st.floats(-0.2, 0.2), velocity=st.floats(-1.0, 1.0),
       shift=st.floats(-0.02, 0.02))
def test_bounded_shift_matches_brute_force(position, velocity, shift):
    lo, hi, k = -0.045, 0.09, math.sqrt(G / Z)
    got = bounded_shift(position, velocity, shift, lo, hi, k)

    def inside(c):
        xi = c + velocity / k
        return lo - 1e-12 <= c <= hi + 1e-12 and lo - 1e-12 <= xi <= hi + 1e-12

    def depth(c):  # how far out of the feasible set (0 inside), per side
        xi = c + velocity / k
        return max(c - hi, xi - hi, 0.0), max(lo - c, lo - xi, 0.0)

    assert abs(got) <= abs(shift) + 1e-15 and got * shift >= 0.0
    # Brute force: the largest fraction of the shift that leaves the state inside, or not
    # deeper outside on the side the shift moves toward.
    side = 0 if shift > 0 else 1
    ok = [f for f in np.linspace(0.0, 1.0, 2001)
          if inside(position + f * shift)
          or depth(position + f * shift)[side] <= depth(position)[side] + 1e-12]
    best = max(ok) * shift if ok else 0.0
    assert got == pytest.approx(best, abs=abs(shift) / 2000 + 1e-12)


def test_bad_inputs_raise():
    ctrl = AngularMomentumController(MODEL, T)
    with pytest.raises(InvalidInput, match="support"):
        ctrl.step(0.0, 0.0, np.zeros(3), np.zeros(3), (0.0, 0.0, 0.0), "both")
    with pytest.raises(InvalidInput, match="com_x"):
        ctrl.step(0.0, 0.0, np.zeros(2), np.zeros(3), (0.0, 0.0, 0.0), "left")
    with pytest.raises(InvalidInput, match="com_y must be finite"):
        ctrl.step(0.0, 0.0, np.zeros(3), [np.nan, 0, 0], (0.0, 0.0, 0.0), "left")
    with pytest.raises(InvalidInput, match="support_pose"):
        ctrl.step(0.0, 0.0, np.zeros(3), np.zeros(3), (0.0, 0.0), "left")
    with pytest.raises(InvalidInput, match="support_pose must be finite"):
        ctrl.step(0.0, 0.0, np.zeros(3), np.zeros(3), (0.0, math.inf, 0.0), "left")
    with pytest.raises(InvalidInput, match="gain_sagittal"):
        AngularMomentumConfig(gain_sagittal=-1.0)
    with pytest.raises(InvalidInput, match="com_height"):
        AngularMomentumController(MODEL, T, com_height=0.0)
    with pytest.raises(InvalidInput, match="period"):
        AngularMomentumController(MODEL, -0.01)
    # Non-finite tilt is no error: no shift.
    out = ctrl.step(math.nan, math.inf, np.ones(3), np.ones(3), (0.0, 0.0, 0.0), "left")
    np.testing.assert_array_equal(out.com_x, np.ones(3))
    np.testing.assert_array_equal(out.shift_applied, [0.0, 0.0])


def _outputs_bits(out) -> tuple:
    """Every float of an output as its bytes (the sign of a zero included), and the flags."""
    floats = [*out.x_state, *out.y_state, *out.requested, *out.applied]
    return tuple(np.array(floats).tobytes()), tuple(out.bounded)


def test_the_compiled_cycle_gives_the_python_floats_bit_for_bit(monkeypatch):
    """``naogait._kernels.am_shift`` against :meth:`step_values`' Python path, on states
    inside, at and beyond the bounds, with zero, tiny and large tilts of either sign."""
    from naogait.balance import angular_momentum as module

    if module._kernels is None:
        pytest.skip("the compiled kernels are not built")
    compiled = AngularMomentumController(NaoModel.default(), 0.01)
    python = AngularMomentumController(NaoModel.default(), 0.01)
    rng = np.random.default_rng(11)
    tilts = [0.0, -0.0, 1e-300, -1e-300, 0.02, -0.02, 0.4, -0.4]
    bounded = 0
    for k in range(3000):
        roll = tilts[k % 8] if k < 64 else float(rng.normal(0.0, 0.05))
        pitch = tilts[(k // 8) % 8] if k < 64 else float(rng.normal(0.0, 0.05))
        pose = (float(rng.uniform(-1, 1)), float(rng.uniform(-1, 1)),
                float(rng.uniform(-math.pi, math.pi)))
        c, s = math.cos(pose[2]), math.sin(pose[2])
        # the CoM within a few centimetres of the support sole, bounds active or not
        lx, ly = rng.normal(0.0, 0.05, 2)
        com_x = (pose[0] + c * lx - s * ly, float(rng.normal(0, 0.3)), float(rng.normal(0, 1)))
        com_y = (pose[1] + s * lx + c * ly, float(rng.normal(0, 0.3)), float(rng.normal(0, 1)))
        support = "left" if k % 2 else "right"
        out = compiled.step_values(roll, pitch, com_x, com_y, pose, support)
        monkeypatch.setattr(module, "_kernels", None)
        reference = python.step_values(roll, pitch, com_x, com_y, pose, support)
        monkeypatch.undo()
        assert type(out) is type(reference)
        assert _outputs_bits(out) == _outputs_bits(reference)
        assert compiled.last is out
        bounded += any(out.bounded)
    assert 300 < bounded < 2700  # both branches of the bounds were taken
    # a non-finite tilt takes the Python path (no shift) with the kernel built
    out = compiled.step_values(math.nan, 0.1, com_x, com_y, pose, "left")
    assert out.applied == (0.0, 0.0) and out.x_state == com_x
