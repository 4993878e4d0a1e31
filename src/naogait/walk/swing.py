"""Swing-foot trajectory: piecewise cubic Bezier curves in six dimensions (thesis 4.4).

The swing sole's pose ``(x, y, z, roll, pitch, yaw)`` [m, rad] in the support-sole frame follows
a chain of cubic Bezier pieces (thesis 4.1, errata: ``(1 - t)`` in the Bernstein basis)

    b_j(s) = sum_{i=0..3} C(3, i) s^i (1 - s)^(3-i) P_i^j,   s = (t - t_j) / T^j in [0, 1]

with durations T^j that differ from piece to piece. Adjacent pieces are joined C0 and C1 by
(thesis 4.2, 4.3)

    P_3^j = P_0^{j+1},        (P_3^j - P_2^j) / T^j = (P_1^{j+1} - P_0^{j+1}) / T^{j+1}.

Both hold by construction here: every junction ("knot") carries a position K and a velocity V,
and a piece from knot a to knot b of duration T has ``P0 = K_a``, ``P1 = K_a + V_a T/3``,
``P2 = K_b - V_b T/3``, ``P3 = K_b`` (the Bezier form of a cubic Hermite segment).

The swing shape (thesis Fig. 4.4): the foot is at rest at lift-off and touchdown (P_1^0 = P_0^0,
P_2^n = P_3^n); the horizontal motion (x, y, yaw; soles kept parallel, roll = pitch = 0) ends at
90 % of the step; the height rises to the step height at the apex and comes back to the ground
at the end of the step. A new landing target can be set during the swing (:meth:`retarget`):
the remaining pieces restart from the current position and velocity, so neither jumps.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

#: Components of a swing pose, in order.
POSE_AXES: tuple[str, ...] = ("x", "y", "z", "roll", "pitch", "yaw")
_HORIZONTAL = (0, 1, 3, 4, 5)  # components that move during the horizontal phase
_VERTICAL = (2,)


@dataclass(frozen=True)
class SwingConfig:
    """Tunables of the swing-foot trajectory.

    Attributes:
        step_height: Apex height of the sole above the ground [m]; 20 mm clears the NAO's
            sole edge and small floor unevenness without large vertical accelerations (4.4).
        horizontal_end_fraction: Fraction of the step by which the horizontal motion is
            complete [-]; 0.9 (thesis 4.4: "only 90 % of the stride duration").
        apex_fraction: Fraction of the step at which the foot is highest [-]; 0.45, half of
            the horizontal motion, where the swing foot passes the support foot.
    """

    step_height: float = 0.02
    horizontal_end_fraction: float = 0.9
    apex_fraction: float = 0.45


_DEFAULT_CONFIG = SwingConfig()


class BezierPath:
    """A C1 chain of cubic Bezier pieces in R^d, built from knots (thesis 4.1-4.3).

    Args:
        times: Knot times [s], strictly increasing, (n+1,).
        points: Knot positions, (n+1, d).
        velocities: Knot velocities [unit/s], (n+1, d).
    """

    def __init__(self, times: np.ndarray, points: np.ndarray, velocities: np.ndarray) -> None:
        self.times = np.asarray(times, dtype=float)
        k = np.asarray(points, dtype=float)
        v = np.asarray(velocities, dtype=float)
        durations = np.diff(self.times)
        self.durations = durations
        # control points (n, 4, d): the Bezier form of each cubic Hermite piece
        ctrl = np.empty((len(durations), 4, k.shape[1]))
        ctrl[:, 0] = k[:-1]
        ctrl[:, 1] = k[:-1] + v[:-1] * durations[:, None] / 3.0
        ctrl[:, 2] = k[1:] - v[1:] * durations[:, None] / 3.0
        ctrl[:, 3] = k[1:]
        self.control_points = ctrl
        # power-basis coefficients in s for fast evaluation: b(s) = c0 + c1 s + c2 s^2 + c3 s^3
        p0, p1, p2, p3 = ctrl[:, 0], ctrl[:, 1], ctrl[:, 2], ctrl[:, 3]
        self._coeffs = np.stack([p0, 3.0 * (p1 - p0), 3.0 * (p0 - 2.0 * p1 + p2),
                                 p3 - p0 + 3.0 * (p1 - p2)], axis=1)  # fmt: skip
        self._times_list = self.times.tolist()

    @property
    def start_time(self) -> float:
        """Time of the first knot [s]."""
        return self._times_list[0]

    @property
    def end_time(self) -> float:
        """Time of the last knot [s]."""
        return self._times_list[-1]

    def _piece(self, t: float) -> tuple[int, float]:
        times = self._times_list
        if t <= times[0]:
            return 0, 0.0
        if t >= times[-1]:
            return len(times) - 2, 1.0
        j = 0
        while t >= times[j + 1]:
            j += 1
        return j, (t - times[j]) / (times[j + 1] - times[j])

    def position(self, t: float) -> np.ndarray:
        """Position at time ``t`` [s] (clamped to the path's time span), (d,)."""
        j, s = self._piece(t)
        if s >= 1.0:  # exact end points (touchdown lands exactly on the target)
            return self.control_points[j, 3].copy()
        c = self._coeffs[j]
        return c[0] + s * (c[1] + s * (c[2] + s * c[3]))

    def velocity(self, t: float) -> np.ndarray:
        """Time derivative at ``t`` [unit/s], (d,); zero outside the path's time span."""
        if t < self._times_list[0] or t > self._times_list[-1]:
            return np.zeros(self._coeffs.shape[2])
        j, s = self._piece(t)
        c = self._coeffs[j]
        return (c[1] + s * (2.0 * c[2] + 3.0 * s * c[3])) / self.durations[j]

    def piece_end_derivatives(self, j: int) -> tuple[np.ndarray, np.ndarray]:
        """Velocity at the start and at the end of piece ``j`` from its control points (4.3)."""
        ctrl, dur = self.control_points[j], self.durations[j]
        return 3.0 * (ctrl[1] - ctrl[0]) / dur, 3.0 * (ctrl[3] - ctrl[2]) / dur


def _hermite(t: float, t0: float, t1: float, p0: np.ndarray, v0: np.ndarray, p1: np.ndarray,
             v1: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Position and velocity at ``t`` of the cubic Hermite segment (t0, p0, v0) -> (t1, p1, v1)."""
    dur = t1 - t0
    s = (t - t0) / dur
    h00 = 2 * s**3 - 3 * s**2 + 1
    h10 = s**3 - 2 * s**2 + s
    h01 = -2 * s**3 + 3 * s**2
    h11 = s**3 - s**2
    pos = h00 * p0 + h10 * dur * v0 + h01 * p1 + h11 * dur * v1
    d00 = (6 * s**2 - 6 * s) / dur
    d10 = 3 * s**2 - 4 * s + 1
    d01 = (-6 * s**2 + 6 * s) / dur
    d11 = 3 * s**2 - 2 * s
    vel = d00 * p0 + d10 * v0 + d01 * p1 + d11 * v1
    return pos, vel


class SwingTrajectory:
    """Swing-sole pose in the support-sole frame during one step (thesis 4.4, Fig. 4.4).

    Args:
        start: Pose at lift-off ``(x, y, z, roll, pitch, yaw)`` [m, rad], (6,).
        target: Landing pose, same layout, (6,); its z, roll and pitch are normally 0.
        duration: Step duration [s] (lift-off at t = 0, touchdown at t = duration).
        config: Shape parameters.
    """

    def __init__(self, start: np.ndarray, target: np.ndarray, duration: float,
                 config: SwingConfig = _DEFAULT_CONFIG) -> None:
        self.config = config
        self.duration = float(duration)
        self.start = np.asarray(start, dtype=float).copy()
        self.target = np.asarray(target, dtype=float).copy()
        self._t_horizontal = config.horizontal_end_fraction * self.duration
        self._t_apex = config.apex_fraction * self.duration
        zero = np.zeros(6)
        self.path = self._build(0.0, self.start, zero)

    def _build(self, t0: float, p0: np.ndarray, v0: np.ndarray) -> BezierPath:
        """Knots after ``t0`` for the horizontal and vertical profiles, joined into one path."""
        t_end = self.duration
        t_h = self._t_horizontal if t0 < self._t_horizontal else t_end
        apex = self.start[2] + self.config.step_height if t0 < self._t_apex else None
        knot_times = [t0] + [t for t in sorted({self._t_apex, t_h, t_end}) if t > t0 + 1e-12]
        if len(knot_times) == 1:  # retarget at or after touchdown: stand still at the target
            knot_times.append(t0 + 1e-6)
        pts = np.empty((len(knot_times), 6))
        vel = np.empty((len(knot_times), 6))
        pts[0], vel[0] = p0, v0
        hz = list(_HORIZONTAL)
        zero6 = np.zeros(6)
        for n, t in enumerate(knot_times[1:], start=1):
            # horizontal: one cubic from (t0, p0, v0) to (t_h, target, 0), then at rest
            if t < t_h:
                p, v = _hermite(t, t0, t_h, p0, v0, self.target, zero6)
            else:
                p, v = self.target, zero6
            pts[n, hz], vel[n, hz] = p[hz], v[hz]
            # vertical: up to the apex (if still ahead), then down to the target height at t_end
            if apex is not None and t <= self._t_apex:
                pz, vz = _hermite(t, t0, self._t_apex, p0, v0,
                                  np.full(6, apex), zero6)  # fmt: skip
            elif apex is not None:
                pz, vz = _hermite(t, self._t_apex, t_end, np.full(6, apex), zero6,
                                  self.target, zero6)  # fmt: skip
            else:
                pz, vz = _hermite(t, t0, t_end, p0, v0, self.target, zero6)
            pts[n, 2], vel[n, 2] = pz[2], vz[2]
        return BezierPath(np.array(knot_times), pts, vel)

    def retarget(self, t: float, target: np.ndarray) -> None:
        """Change the landing pose at time ``t`` [s] without a jump in position or velocity.

        The remaining knots are rebuilt from the current position and velocity (thesis 4.4:
        online modification of the landing position). After 90 % of the step the horizontal
        correction is finished at touchdown instead; at or after touchdown nothing changes.

        Args:
            t: Time since lift-off [s].
            target: New landing pose ``(x, y, z, roll, pitch, yaw)`` [m, rad], (6,).
        """
        if t >= self.duration:
            return
        t = max(t, 0.0)
        p, v = self.path.position(t), self.path.velocity(t)
        self.target = np.asarray(target, dtype=float).copy()
        self.path = self._build(t, p, v)

    def pose(self, t: float) -> np.ndarray:
        """Pose ``(x, y, z, roll, pitch, yaw)`` at time ``t`` [s] after lift-off, (6,)."""
        return self.path.position(t)

    def velocity(self, t: float) -> np.ndarray:
        """Pose rate at time ``t`` [m/s, rad/s], (6,)."""
        return self.path.velocity(t)

    def pose_matrix(self, t: float) -> np.ndarray:
        """Pose at ``t`` as a 4x4 homogeneous matrix in the support-sole frame."""
        x, y, z, roll, pitch, yaw = self.pose(t).tolist()
        return pose_matrix(x, y, z, roll, pitch, yaw)


def pose_matrix(x: float, y: float, z: float, roll: float, pitch: float,
                yaw: float) -> np.ndarray:
    """4x4 pose ``[[Rz(yaw) Ry(pitch) Rx(roll), p], [0, 1]]`` [m, rad] (thesis 3.8-3.10)."""
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    return np.array([
        [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr, x],
        [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr, y],
        [-sp, cp * sr, cp * cr, z],
        [0.0, 0.0, 0.0, 1.0],
    ])  # fmt: skip
