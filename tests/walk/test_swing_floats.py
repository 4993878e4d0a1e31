"""The swing trajectory in Python floats against its numpy formulation, bit for bit.

The reference below is the numpy implementation the float one replaced (thesis 4.1-4.4):
knots of the horizontal and vertical profiles from cubic Hermite segments, the Bezier
control points of each piece and the Horner form of its power basis.
"""

from __future__ import annotations

import numpy as np
import pytest

from naogait.walk.swing import BezierPath, SwingConfig, SwingTrajectory, pose_matrix

_HORIZONTAL = [0, 1, 3, 4, 5]


def _ref_hermite(t, t0, t1, p0, v0, p1, v1):
    dur = t1 - t0
    s = (t - t0) / dur
    h00, h10 = 2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s
    h01, h11 = -2 * s**3 + 3 * s**2, s**3 - s**2
    pos = h00 * p0 + h10 * dur * v0 + h01 * p1 + h11 * dur * v1
    d00, d10 = (6 * s**2 - 6 * s) / dur, 3 * s**2 - 4 * s + 1
    d01, d11 = (-6 * s**2 + 6 * s) / dur, 3 * s**2 - 2 * s
    return pos, d00 * p0 + d10 * v0 + d01 * p1 + d11 * v1


class _RefPath:
    def __init__(self, times, k, v):
        self.times = np.asarray(times, dtype=float)
        dur = np.diff(self.times)
        self.durations = dur
        ctrl = np.empty((len(dur), 4, k.shape[1]))
        ctrl[:, 0] = k[:-1]
        ctrl[:, 1] = k[:-1] + v[:-1] * dur[:, None] / 3.0
        ctrl[:, 2] = k[1:] - v[1:] * dur[:, None] / 3.0
        ctrl[:, 3] = k[1:]
        self.control_points = ctrl
        p0, p1, p2, p3 = ctrl[:, 0], ctrl[:, 1], ctrl[:, 2], ctrl[:, 3]
        self.coeffs = np.stack([p0, 3.0 * (p1 - p0), 3.0 * (p0 - 2.0 * p1 + p2),
                                p3 - p0 + 3.0 * (p1 - p2)], axis=1)

    def _piece(self, t):
        times = self.times.tolist()
        if t <= times[0]:
            return 0, 0.0
        if t >= times[-1]:
            return len(times) - 2, 1.0
        j = 0
        while t >= times[j + 1]:
            j += 1
        return j, (t - times[j]) / (times[j + 1] - times[j])

    def position(self, t):
        j, s = self._piece(t)
        if s >= 1.0:
            return self.control_points[j, 3].copy()
        c = self.coeffs[j]
        return c[0] + s * (c[1] + s * (c[2] + s * c[3]))

    def velocity(self, t):
        if t < self.times[0] or t > self.times[-1]:
            return np.zeros(self.coeffs.shape[2])
        j, s = self._piece(t)
        c = self.coeffs[j]
        return (c[1] + s * (2.0 * c[2] + 3.0 * s * c[3])) / self.durations[j]


class _RefSwing:
    def __init__(self, start, target, duration, config):
        self.config, self.duration = config, float(duration)
        self.start, self.target = np.array(start, dtype=float), np.array(target, dtype=float)
        self.t_h = config.horizontal_end_fraction * self.duration
        self.t_apex = config.apex_fraction * self.duration
        self.path = self._build(0.0, self.start, np.zeros(6))

    def _build(self, t0, p0, v0):
        t_end = self.duration
        t_h = self.t_h if t0 < self.t_h else t_end
        apex = self.start[2] + self.config.step_height if t0 < self.t_apex else None
        knots = [t0] + [t for t in sorted({self.t_apex, t_h, t_end}) if t > t0 + 1e-12]
        if len(knots) == 1:
            knots.append(t0 + 1e-6)
        pts, vel = np.empty((len(knots), 6)), np.empty((len(knots), 6))
        pts[0], vel[0] = p0, v0
        zero = np.zeros(6)
        for n, t in enumerate(knots[1:], start=1):
            if t < t_h:
                p, v = _ref_hermite(t, t0, t_h, p0, v0, self.target, zero)
            else:
                p, v = self.target, zero
            pts[n, _HORIZONTAL], vel[n, _HORIZONTAL] = p[_HORIZONTAL], v[_HORIZONTAL]
            if apex is not None and t <= self.t_apex:
                pz, vz = _ref_hermite(t, t0, self.t_apex, p0, v0, np.full(6, apex), zero)
            elif apex is not None:
                pz, vz = _ref_hermite(t, self.t_apex, t_end, np.full(6, apex), zero,
                                      self.target, zero)
            else:
                pz, vz = _ref_hermite(t, t0, t_end, p0, v0, self.target, zero)
            pts[n, 2], vel[n, 2] = pz[2], vz[2]
        return _RefPath(np.array(knots), pts, vel)

    def retarget(self, t, target):
        if t >= self.duration:
            return
        t = max(t, 0.0)
        p, v = self.path.position(t), self.path.velocity(t)
        self.target = np.array(target, dtype=float)
        self.path = self._build(t, p, v)


def _random_pose(rng: np.random.Generator) -> np.ndarray:
    pose = np.zeros(6)
    pose[[0, 1, 5]] = rng.uniform(-0.1, 0.1, 3)
    if rng.random() < 0.3:
        pose[[2, 3, 4]] = rng.uniform(-0.01, 0.01, 3)
    return pose


@pytest.mark.parametrize("seed", range(20))
def test_swing_floats_equal_the_numpy_formulation(seed: int) -> None:
    rng = np.random.default_rng(seed)
    duration = float(rng.choice([0.25, 0.3, 0.5]))
    config = SwingConfig(step_height=float(rng.uniform(0.01, 0.03)))
    start, target = _random_pose(rng), _random_pose(rng)
    fast = SwingTrajectory(start, target, duration, config)
    ref = _RefSwing(start, target, duration, config)
    times = np.arange(0.0, duration + 0.02, 0.01).tolist()
    retargets = set(rng.choice(len(times), size=4, replace=False).tolist())
    for i, t in enumerate(times):
        if i in retargets:
            new = _random_pose(rng)
            fast.retarget(t, new)
            ref.retarget(t, new)
        np.testing.assert_array_equal(fast.pose(t), ref.path.position(t))
        np.testing.assert_array_equal(fast.velocity(t), ref.path.velocity(t))
        x, y, z, roll, pitch, yaw = ref.path.position(t).tolist()
        np.testing.assert_array_equal(fast.pose_matrix(t), pose_matrix(x, y, z, roll, pitch, yaw))
        into = fast.pose_matrix_into(t, np.full((4, 4), np.nan))
        assert into.tobytes() == fast.pose_matrix(t).tobytes()
    np.testing.assert_array_equal(fast.path.control_points, ref.path.control_points)
    np.testing.assert_array_equal(fast.path.durations, ref.path.durations)
    np.testing.assert_array_equal(fast.target, ref.target)


def test_pose_matrix_equals_the_rotation_product() -> None:
    rng = np.random.default_rng(3)
    for _ in range(50):
        x, y, z, roll, pitch, yaw = rng.uniform(-1.0, 1.0, 6).tolist()
        cr, sr, cp, sp = np.cos(roll), np.sin(roll), np.cos(pitch), np.sin(pitch)
        cy, sy = np.cos(yaw), np.sin(yaw)
        rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
        ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
        rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
        m = pose_matrix(x, y, z, roll, pitch, yaw)
        np.testing.assert_allclose(m[:3, :3], rz @ ry @ rx, atol=1e-15)
        np.testing.assert_array_equal(m[:3, 3], [x, y, z])
        np.testing.assert_array_equal(m[3], [0.0, 0.0, 0.0, 1.0])


def test_bezier_path_arrays_are_read_only_and_lists_are_accepted() -> None:
    path = BezierPath([0.0, 0.1, 0.3], [[0.0, 1.0], [0.5, 1.0], [1.0, 0.0]],
                      [[0.0, 0.0], [2.0, -1.0], [0.0, 0.0]])
    for arr in (path.times, path.durations, path.control_points):
        assert not arr.flags.writeable
    assert path.control_points.shape == (2, 4, 2)
    np.testing.assert_array_equal(path.position(0.3), [1.0, 0.0])
    np.testing.assert_array_equal(path.velocity(0.5), [0.0, 0.0])


def test_swing_pose_needs_six_components() -> None:
    with pytest.raises(ValueError, match="6 components"):
        SwingTrajectory([0.0] * 5, [0.0] * 6, 0.25)


def test_the_compiled_curve_and_pose_are_the_python_floats_bit_for_bit(monkeypatch) -> None:
    """``naogait._kernels.horner`` and ``.pose_matrix_into`` against the Python code they
    transcribe, zeros of either sign and a NaN included; bad input raises as Python does."""
    from naogait.walk import swing as module

    kernels = module._kernels
    if kernels is None:
        pytest.skip("the compiled kernels are not built")
    rng = np.random.default_rng(4)
    specials = [0.0, -0.0, 1e-300, -1e-300, np.nan, 1.0, -1.0]
    for k in range(500):
        piece = [tuple(rng.normal(0.0, 0.1, 4).tolist()) for _ in range(6)]
        s = specials[k % 7] if k < 21 else float(rng.uniform(0.0, 1.0))
        python = [c0 + s * (c1 + s * (c2 + s * c3)) for c0, c1, c2, c3 in piece]
        assert np.array(kernels.horner(piece, s)).tobytes() == np.array(python).tobytes()
        values = rng.uniform(-1.0, 1.0, 6).tolist()
        if k < 63:
            values[3 + k % 3] = specials[(k // 3) % 7]
        out = np.full((4, 4), np.nan)
        assert kernels.pose_matrix_into(out, *values) is None
        assert out.tobytes() == pose_matrix(*values).tobytes()
    with pytest.raises(TypeError):
        kernels.pose_matrix_into(np.zeros((4, 4), dtype=np.float32), 0, 0, 0, 0, 0, 0)
    with pytest.raises(TypeError):
        kernels.pose_matrix_into(np.zeros((4, 4))[:, ::2], 0, 0, 0, 0, 0, 0)
    with pytest.raises(ValueError):
        kernels.pose_matrix_into(np.zeros((4, 4)), 0.0, 0.0, 0.0, 0.0, np.inf, 0.0)
    with pytest.raises(ValueError):
        pose_matrix(0.0, 0.0, 0.0, 0.0, np.inf, 0.0)
    with pytest.raises(TypeError):
        kernels.horner([(1.0, 2.0, 3.0)], 0.5)
    # the trajectory without the kernels writes the same matrix
    trajectory = SwingTrajectory(np.zeros(6), [0.05, 0.1, 0.0, 0.0, 0.0, 0.2], 0.25)
    compiled = trajectory.pose_matrix_into(0.1, np.empty((4, 4))).copy()
    monkeypatch.setattr(module, "_kernels", None)
    assert trajectory.pose_matrix_into(0.1, np.empty((4, 4))).tobytes() == compiled.tobytes()
