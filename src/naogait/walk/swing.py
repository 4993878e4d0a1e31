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

Beyond the thesis, the lateral coordinate can run ahead of the step's clock: the reference
handed to the IK is

    y_ref(t) = y(min(t + tau_y, T))                                                     (L)

with the other coordinates at ``t`` (``SwingConfig.lateral_lead``). The servos follow their
reference late (the command's transport delay and the soft servos' lag, thesis 3.4), and
on the identified robot the swing foot touches down before the planned end of the step, so
the lateral motion still due at the touchdown is lost against the floor; (L) lets the
lateral motion finish ``tau_y`` sooner. At lift-off ``y_ref`` starts at ``y(tau_y)``, a few
per cent of the step's lateral distance from the start (the cubic leaves at rest).

Also beyond the thesis, the catching step. Once a step has been retargeted
(:meth:`SwingTrajectory.retarget`, the step adjustment of
:mod:`naogait.balance.step_adjustment`), the correction ``d(t) = b(t) - b_0(t)`` of the
retargeted path ``b`` against the path as first planned ``b_0`` runs ahead of the step's
clock by ``tau_a`` (``SwingConfig.adjustment_lead``):

    p_ref(t) = b(t) + d(min(t + tau_a, T)) - d(t)                                       (A)

(with (L) on the lateral coordinate of ``b(t)``). A retargeted swing follows its new path
late for the same reasons as (L), and a catching step must land where it was sent: (A) makes
the correction's horizontal part complete ``tau_a`` before the horizontal motion ends. At the
retarget ``d`` and its rate are zero, so ``p_ref`` moves by ``d(t + tau_a)``, the part of the
correction the path would make in ``tau_a`` from rest: ``h01(s) = 3 s^2 - 2 s^3`` of the move
with ``s = tau_a`` over the horizontal motion's time left (13 % with 30 ms of 0.13 s).

A step moved by more than ``catch_distance`` from its planned landing point, before its
apex, lifts to ``catch_step_height`` instead of ``step_height`` if its planned horizontal
travel is at most ``catch_max_travel``. Pushed, the support sole tips over its edge, the swing
leg's hip and knee run at their servos' speed, and the lower swing foot touched down
4-5 cm short of a backward catching step (``docs/balance-design.md`` section 18); the higher
apex keeps it in the air while it gets there. Long strides are left as they are: their
swing already asks the legs for their joint speed (section 16).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from naogait.errors import InvalidInput
from naogait.native import kernels as _kernels

#: Components of a swing pose, in order.
POSE_AXES: tuple[str, ...] = ("x", "y", "z", "roll", "pitch", "yaw")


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
        lateral_lead: How far the lateral coordinate of the reference runs ahead of the
            step's clock, ``tau_y`` of (L) [s]; 0, the thesis' swing.
        adjustment_lead: How far a retargeted step's correction runs ahead of the step's
            clock, ``tau_a`` of (A) [s]; 0, the thesis' swing.
        catch_step_height: Apex height of a catching step [m] (see the module's text);
            ``None``: no catching step, every step lifts ``step_height``.
        catch_distance: How far a retarget must move the landing point from the planned one
            for the step to be a catching step [m].
        catch_max_travel: The longest planned horizontal travel of the swing foot over the
            step for which a catching step lifts higher [m]; ``inf``: any step.
    """

    step_height: float = 0.02
    horizontal_end_fraction: float = 0.9
    apex_fraction: float = 0.45
    lateral_lead: float = 0.0
    adjustment_lead: float = 0.0
    catch_step_height: float | None = None
    catch_distance: float = 0.02
    catch_max_travel: float = math.inf

    def __post_init__(self) -> None:
        for name in ("lateral_lead", "adjustment_lead", "catch_distance"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value >= 0.0):
                raise InvalidInput(f"SwingConfig.{name} must be a finite number >= 0, "
                                   f"got {value!r}")
        height = self.catch_step_height
        if height is not None and not (isinstance(height, int | float)
                                       and math.isfinite(height) and height > 0.0):
            raise InvalidInput(f"SwingConfig.catch_step_height must be None or a finite height "
                               f"> 0 [m], got {height!r}")
        travel = self.catch_max_travel
        if not (isinstance(travel, int | float) and not math.isnan(travel) and travel > 0.0):
            raise InvalidInput(f"SwingConfig.catch_max_travel must be a distance > 0 [m] "
                               f"(inf allowed), got {travel!r}")


_DEFAULT_CONFIG = SwingConfig()


class BezierPath:
    """A C1 chain of cubic Bezier pieces in R^d, built from knots (thesis 4.1-4.3).

    The pieces are kept as Python floats (a swing is evaluated once per control cycle and
    rebuilt when its target moves: numpy's per-call overhead would dominate at d = 6);
    :attr:`times`, :attr:`durations` and :attr:`control_points` are read-only numpy arrays
    built from them on first access.

    Args:
        times: Knot times [s], strictly increasing, (n+1,).
        points: Knot positions, (n+1, d).
        velocities: Knot velocities [unit/s], (n+1, d).
    """

    def __init__(self, times: Sequence[float] | np.ndarray,
                 points: Sequence[Sequence[float]] | np.ndarray,
                 velocities: Sequence[Sequence[float]] | np.ndarray) -> None:
        self._set(np.asarray(times, dtype=float).tolist(),
                  np.asarray(points, dtype=float).tolist(),
                  np.asarray(velocities, dtype=float).tolist())

    @classmethod
    def from_lists(cls, times: list[float], points: list[list[float]],
                   velocities: list[list[float]]) -> BezierPath:
        """The path of knots given as lists of floats (kept, not copied)."""
        path = cls.__new__(cls)
        path._set(times, points, velocities)
        return path

    def _set(self, times: list[float], knots: list[list[float]],
             rates: list[list[float]]) -> None:
        self._times_list = times
        self._knots, self._rates = knots, rates
        durations = [times[j + 1] - times[j] for j in range(len(times) - 1)]
        self._durations_list = durations
        # power-basis coefficients of each piece, computed on first use (_coefficients)
        self._coeffs: list[list[tuple[float, float, float, float]] | None] = \
            [None] * len(durations)
        self._dim = len(knots[0])
        self._last_piece = 0  # where position_values found t last (t mostly grows)
        self._arrays: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None

    def _coefficients(self, j: int) -> list[tuple[float, float, float, float]]:
        """Per axis, the power basis of piece ``j``: ``b(s) = c0 + c1 s + c2 s^2 + c3 s^3``.

        From the Bezier form of the cubic Hermite piece: ``P0 = K_a``,
        ``P1 = K_a + V_a T / 3``, ``P2 = K_b - V_b T / 3``, ``P3 = K_b``.
        """
        piece = self._coeffs[j]
        if piece is None:
            dur, knots, rates = self._durations_list[j], self._knots, self._rates
            piece = []
            for a, u, d, w in zip(knots[j], rates[j], knots[j + 1], rates[j + 1], strict=True):
                b = a + u * dur / 3.0
                c = d - w * dur / 3.0
                piece.append((a, 3.0 * (b - a), 3.0 * (a - 2.0 * b + c), d - a + 3.0 * (b - c)))
            self._coeffs[j] = piece
        return piece

    def _numpy(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        if self._arrays is None:
            k, v = np.array(self._knots), np.array(self._rates)
            durations = np.array(self._durations_list)
            ctrl = np.empty((len(durations), 4, self._dim))
            ctrl[:, 0] = k[:-1]
            ctrl[:, 1] = k[:-1] + v[:-1] * durations[:, None] / 3.0
            ctrl[:, 2] = k[1:] - v[1:] * durations[:, None] / 3.0
            ctrl[:, 3] = k[1:]
            arrays = (np.array(self._times_list), durations, ctrl)
            for arr in arrays:
                arr.setflags(write=False)
            self._arrays = arrays
        return self._arrays

    @property
    def times(self) -> np.ndarray:
        """Knot times [s], (n+1,), read-only."""
        return self._numpy()[0]

    @property
    def durations(self) -> np.ndarray:
        """Piece durations [s], (n,), read-only."""
        return self._numpy()[1]

    @property
    def control_points(self) -> np.ndarray:
        """Control points ``P0 .. P3`` of each piece, (n, 4, d), read-only."""
        return self._numpy()[2]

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

    def position_values(self, t: float) -> list[float]:
        """:meth:`position` as a new list of floats."""
        times = self._times_list
        # _piece, the last piece's search started where the last call found it
        if t <= times[0]:
            j, s = 0, 0.0
        elif t >= times[-1]:
            return list(self._knots[-1])  # exact end points (touchdown lands on the target)
        else:
            j = self._last_piece
            if t < times[j]:
                j = 0
            while t >= times[j + 1]:
                j += 1
            self._last_piece = j
            s = (t - times[j]) / (times[j + 1] - times[j])
            if s >= 1.0:  # (rounding) the piece's exact end point, as _piece has it
                return list(self._knots[j + 1])
        piece = self._coeffs[j]
        if piece is None:
            piece = self._coefficients(j)
        if _kernels is not None:  # the same floats, compiled
            return _kernels.horner(piece, s)
        # Horner: c0 + s (c1 + s (c2 + s c3))
        return [c0 + s * (c1 + s * (c2 + s * c3)) for c0, c1, c2, c3 in piece]

    def velocity_values(self, t: float) -> list[float]:
        """:meth:`velocity` as a new list of floats."""
        if t < self._times_list[0] or t > self._times_list[-1]:
            return [0.0] * self._dim
        j, s = self._piece(t)
        dur = self._durations_list[j]
        # d/dt of the Horner form: (c1 + s (2 c2 + 3 s c3)) / T
        return [(c1 + s * (2.0 * c2 + 3.0 * s * c3)) / dur
                for _, c1, c2, c3 in self._coefficients(j)]

    def position(self, t: float) -> np.ndarray:
        """Position at time ``t`` [s] (clamped to the path's time span), (d,)."""
        return np.array(self.position_values(t))

    def velocity(self, t: float) -> np.ndarray:
        """Time derivative at ``t`` [unit/s], (d,); zero outside the path's time span."""
        return np.array(self.velocity_values(t))

    def piece_end_derivatives(self, j: int) -> tuple[np.ndarray, np.ndarray]:
        """Velocity at the start and at the end of piece ``j`` from its control points (4.3)."""
        ctrl, dur = self.control_points[j], self.durations[j]
        return 3.0 * (ctrl[1] - ctrl[0]) / dur, 3.0 * (ctrl[3] - ctrl[2]) / dur


def _hermite_basis(t: float, t0: float, t1: float) -> tuple[float, ...]:
    """The cubic Hermite basis of the segment ``t0 -> t1`` at ``t`` and its derivative.

    Returns ``(T, h00, h10, h01, h11, d00, d10, d01, d11)`` with ``T = t1 - t0``: the
    position is ``h00 p0 + h10 T v0 + h01 p1 + h11 T v1``, the velocity
    ``d00 p0 + d10 v0 + d01 p1 + d11 v1`` (:func:`_hermite`).
    """
    dur = t1 - t0
    s = (t - t0) / dur
    s2, s3 = s**2, s**3
    return (dur, 2 * s3 - 3 * s2 + 1, s3 - 2 * s2 + s, -2 * s3 + 3 * s2, s3 - s2,
            (6 * s2 - 6 * s) / dur, 3 * s2 - 4 * s + 1, (-6 * s2 + 6 * s) / dur,
            3 * s2 - 2 * s)  # fmt: skip


def _hermite(t: float, t0: float, t1: float, p0: float, v0: float, p1: float,
             v1: float) -> tuple[float, float]:
    """Position and velocity at ``t`` of the cubic Hermite segment (t0, p0, v0) -> (t1, p1, v1)."""
    dur, h00, h10, h01, h11, d00, d10, d01, d11 = _hermite_basis(t, t0, t1)
    return (h00 * p0 + h10 * dur * v0 + h01 * p1 + h11 * dur * v1,
            d00 * p0 + d10 * v0 + d01 * p1 + d11 * v1)


class SwingTrajectory:
    """Swing-sole pose in the support-sole frame during one step (thesis 4.4, Fig. 4.4).

    Args:
        start: Pose at lift-off ``(x, y, z, roll, pitch, yaw)`` [m, rad], (6,).
        target: Landing pose, same layout, (6,); its z, roll and pitch are normally 0.
        duration: Step duration [s] (lift-off at t = 0, touchdown at t = duration).
        config: Shape parameters.
    """

    def __init__(self, start: Sequence[float] | np.ndarray, target: Sequence[float] | np.ndarray,
                 duration: float, config: SwingConfig = _DEFAULT_CONFIG) -> None:
        self.config = config
        self.duration = float(duration)
        self._start = _six_floats(start)
        self._target = _six_floats(target)
        self._planned_target = self._target  # the landing pose before any retarget
        # whether a retarget may make this step a catching step: its planned travel is fixed
        travel = math.hypot(self._target[0] - self._start[0], self._target[1] - self._start[1])
        self._may_catch = (config.catch_step_height is not None
                           and travel <= config.catch_max_travel)  # fmt: skip
        self._t_horizontal = config.horizontal_end_fraction * self.duration
        self._t_apex = config.apex_fraction * self.duration
        self._lead = float(config.lateral_lead)
        self._adjustment_lead = float(config.adjustment_lead)
        self._height = config.step_height  # the apex above the start (raised: catching step)
        self.path = self._build(0.0, self._start, [0.0] * 6)
        self._planned: BezierPath | None = None  # b_0 of (A), kept at the first retarget

    @property
    def start(self) -> np.ndarray:
        """Pose at lift-off, (6,) (a new array)."""
        return np.array(self._start)

    @property
    def target(self) -> np.ndarray:
        """Landing pose in force, (6,) (a new array)."""
        return np.array(self._target)

    def _build(self, t0: float, p0: list[float], v0: list[float]) -> BezierPath:
        """Knots after ``t0`` for the horizontal and vertical profiles, joined into one path."""
        t_end = self.duration
        t_h = self._t_horizontal if t0 < self._t_horizontal else t_end
        t_apex = self._t_apex
        apex = self._start[2] + self._height if t0 < t_apex else None
        knot_times = [t0] + [t for t in sorted({t_apex, t_h, t_end}) if t > t0 + 1e-12]
        if len(knot_times) == 1:  # retarget at or after touchdown: stand still at the target
            knot_times.append(t0 + 1e-6)
        target = self._target
        pts, vel = [list(p0)], [list(v0)]
        for t in knot_times[1:]:
            # horizontal: one cubic from (t0, p0, v0) to (t_h, target, 0), then at rest
            if t < t_h:
                dur, h00, h10, h01, h11, d00, d10, d01, d11 = _hermite_basis(t, t0, t_h)
                p = [h00 * a + h10 * dur * u + h01 * b + h11 * dur * 0.0
                     for a, u, b in zip(p0, v0, target, strict=True)]  # fmt: skip
                v = [d00 * a + d10 * u + d01 * b + d11 * 0.0
                     for a, u, b in zip(p0, v0, target, strict=True)]  # fmt: skip
            else:
                p, v = list(target), [0.0] * 6
            # vertical: up to the apex (if still ahead), then down to the target height at t_end
            if apex is not None and t <= t_apex:
                p[2], v[2] = _hermite(t, t0, t_apex, p0[2], v0[2], apex, 0.0)
            elif apex is not None:
                p[2], v[2] = _hermite(t, t_apex, t_end, apex, 0.0, target[2], 0.0)
            else:
                p[2], v[2] = _hermite(t, t0, t_end, p0[2], v0[2], target[2], 0.0)
            pts.append(p)
            vel.append(v)
        return BezierPath.from_lists(knot_times, pts, vel)

    def retarget(self, t: float, target: Sequence[float] | np.ndarray) -> None:
        """Change the landing pose at time ``t`` [s] without a jump in position or velocity.

        The remaining knots are rebuilt from the current position and velocity (thesis 4.4:
        online modification of the landing position). After 90 % of the step the horizontal
        correction is finished at touchdown instead; at or after touchdown nothing changes.
        The correction runs ahead by ``adjustment_lead`` (A), and a step moved far enough
        before its apex becomes a catching step (its apex ``catch_step_height``; it stays one
        for the rest of the step).

        Args:
            t: Time since lift-off [s].
            target: New landing pose ``(x, y, z, roll, pitch, yaw)`` [m, rad], (6,).
        """
        if t >= self.duration:
            return
        t = max(t, 0.0)
        p, v = self.path.position_values(t), self.path.velocity_values(t)
        if self._planned is None:
            self._planned = self.path
        self._target = _six_floats(target)
        config = self.config
        if self._may_catch and t < self._t_apex:
            planned = self._planned_target
            moved = math.hypot(self._target[0] - planned[0], self._target[1] - planned[1])
            if moved > config.catch_distance:
                self._height = config.catch_step_height
        self.path = self._build(t, p, v)

    def pose(self, t: float) -> np.ndarray:
        """Reference pose ``(x, y, z, roll, pitch, yaw)`` at ``t`` [s] after lift-off, (6,).

        The path's pose with the leads (L) and (A) applied (:attr:`path` itself is not led).
        """
        return np.array(self.pose_values(t))

    def pose_values(self, t: float) -> list[float]:
        """:meth:`pose` as a new list of floats: (L) and, once retargeted, (A)."""
        path = self.path
        values = path.position_values(t)
        planned = self._planned
        if planned is not None and self._adjustment_lead:
            ahead = min(t + self._adjustment_lead, self.duration)
            shift = [a - b - (c - d) for a, b, c, d in zip(
                path.position_values(ahead), planned.position_values(ahead),
                values, planned.position_values(t), strict=True)]
        else:
            shift = None
        if self._lead:
            values[1] = path.position_values(min(t + self._lead, self.duration))[1]
        if shift is not None:
            values = [v + d for v, d in zip(values, shift, strict=True)]
        return values

    def velocity(self, t: float) -> np.ndarray:
        """Rate of the reference pose at ``t`` [m/s, rad/s], (6,) (the leads (L), (A) applied)."""
        path = self.path
        rates = path.velocity_values(t)  # the path's own, before the lead (L)
        values = list(rates)
        if self._lead:
            values[1] = path.velocity_values(min(t + self._lead, self.duration))[1]
        planned = self._planned
        if planned is not None and self._adjustment_lead:
            ahead = min(t + self._adjustment_lead, self.duration)
            values = [v + a - b - (c - d) for v, a, b, c, d in zip(
                values, path.velocity_values(ahead), planned.velocity_values(ahead),
                rates, planned.velocity_values(t), strict=True)]
        return np.array(values)

    def pose_matrix(self, t: float) -> np.ndarray:
        """:meth:`pose` at ``t`` as a 4x4 homogeneous matrix in the support-sole frame."""
        x, y, z, roll, pitch, yaw = self.pose_values(t)
        return pose_matrix(x, y, z, roll, pitch, yaw)

    def pose_matrix_into(self, t: float, out: np.ndarray) -> np.ndarray:
        """:meth:`pose_matrix` written into ``out``, a writable (4, 4) float array; returns it.

        The engine's per-cycle path: no array is made (the same floats).
        """
        x, y, z, roll, pitch, yaw = self.pose_values(t)
        if _kernels is not None:
            _kernels.pose_matrix_into(out, x, y, z, roll, pitch, yaw)
        else:
            out[...] = pose_matrix(x, y, z, roll, pitch, yaw)
        return out


def _six_floats(pose: Sequence[float] | np.ndarray) -> list[float]:
    """A pose ``(x, y, z, roll, pitch, yaw)`` as six floats."""
    values = [float(v) for v in pose]
    if len(values) != 6:
        raise ValueError(f"a swing pose has 6 components (x, y, z, roll, pitch, yaw), "
                         f"got {values!r}")
    return values


def pose_matrix(x: float, y: float, z: float, roll: float, pitch: float,
                yaw: float) -> np.ndarray:
    """4x4 pose ``[[Rz(yaw) Ry(pitch) Rx(roll), p], [0, 1]]`` [m, rad] (thesis 3.8-3.10)."""
    # cos(+-0) = 1 and sin(+-0) = +-0 exactly: the soles are kept parallel (roll = pitch = 0)
    # for the whole swing, so their four calls are mostly skipped (the same values)
    cr, sr = (1.0, roll) if roll == 0.0 else (math.cos(roll), math.sin(roll))
    cp, sp = (1.0, pitch) if pitch == 0.0 else (math.cos(pitch), math.sin(pitch))
    cy, sy = math.cos(yaw), math.sin(yaw)
    # the 16 entries row-major (a flat list and a reshape cost less than nested rows)
    return np.array([
        cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr, x,
        sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr, y,
        -sp, cp * sr, cp * cr, z,
        0.0, 0.0, 0.0, 1.0,
    ]).reshape(4, 4)  # fmt: skip
