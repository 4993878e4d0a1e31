"""Angular-momentum controller: shifts the MPC's CoM state with the sole tilt (thesis 5.3).

Tilting-base inverted pendulum (thesis 5.3.2). A point mass M at ``(x, z)`` in the sole frame,
the sole rocking about its edge at ``x_b`` with tilt ``theta`` (right-handed about the sole's
y axis: **positive pitch = toe down**, the sole then rocks on its toe edge). The torque about
the edge is (thesis 5.6)

    tau = M (g (z sin(theta) + (x - x_b) cos(theta)) - z x_dd),   I theta_dd = tau.

The CoM acceleration enters the torque directly, so the controller adds ``x_dd_c = P theta_d``
(5.8), a damper on the tilt rate; integrated once and discretised, the CoM moves by

    x_AM,k = P theta_k T                                                  (thesis 5.9-5.10)

each cycle: the MPC steps from the shifted state (thesis Fig. 5.7) and pulls the
CoM back to its reference, which removes the offset the shift leaves (thesis 5.3.4).

Frontal plane. Roll is right-handed about x (**positive roll lifts the sole's left edge**, the
robot tips to its right); the same derivation about x gives ``tau_x = M(g(z sin(rho) -
(y - y_b) cos(rho)) + z y_dd)``, so the damping shift has the opposite sign:
``y_AM = -P rho T``. In words: the CoM yields in the direction the sole tips (toe down ->
forward, right edge down -> right), which is the "yielding motion away from the push" of 5.3.4.

Choice of P (not given in the thesis). Linearised about rotation on an edge at distance d
from the CoM's projection, ``(d^2 + z^2) theta_dd = g(z theta - d) - z P theta_d``: the
controller is a damper of rate ``c = z P / (d^2 + z^2)`` [1/s]; for z = 0.26 m and d =
55-100 mm, ``(d^2 + z^2) / z`` is 0.27-0.30 m. Acting through the 40 ms sensorimotor lag
``tau``, a damper ``s + c e^{-s tau}`` keeps a phase margin of ``pi/2 - c tau``, which allows
up to P = 2.5 m/(s rad) (c = 9 1/s, 69 degrees) for a rigid pendulum. The walking robot is
not one: the gains were swept on the identified robot (``benchmarks/balance_design.py``,
seeds 0-9, 10 s walks on the spot, at 0.08, 0.15 and 0.2 m/s forward and 0.1 m/s sideways).
P = 2.5 in both planes fell in 10 of 10 walks at 0.2 m/s, a sagittal 5 in all of them; the
fewest falls over the five walks came with P = 0.5 sagittal (c = 1.8 1/s) and 1.0 frontal
(c = 3.6 1/s): 4 falls in 50 walks (``docs/balance-design.md``).

Phase-space bounds (thesis Fig. 5.6). The yielding motion must not carry the CoM where the
gait cannot recover it. In the support-sole frame, per axis, both the CoM position and its
LIPM capture point ``xi = c + c_d / k`` (``k = sqrt(g/z)``; a state whose capture point lies
in a region can be stopped with the ZMP in that region) must stay inside an interval:
sagittal ``[heel + margin, toe - margin]`` of the support sole; frontal from the support
sole's outer edge (minus a margin) to ``inward_limit`` toward the swing side. The controller
only ever limits its own shift: it never moves the state out of the bounds, nor deeper out
when the MPC has put it there, and it never moves it by more than ``P theta T``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from naogait.balance.lipm import pendulum_rate
from naogait.errors import InvalidInput
from naogait.model.joints import SIDES
from naogait.model.postures import WALKING_COM_HEIGHT
from naogait.native import kernels as _kernels
from naogait.physics import GRAVITY

if TYPE_CHECKING:
    from naogait.model import NaoModel

#: Builds a named tuple from a tuple of its fields without its Python-level ``__new__``
#: (the per-cycle results).
_new_tuple = tuple.__new__


@dataclass(frozen=True)
class AngularMomentumConfig:
    """Tunables of the angular-momentum controller (thesis 5.3).

    Attributes:
        gain_sagittal: P of (5.8)-(5.10) for pitch [m/(s rad)]; 0.5, chosen by the gain sweep
            on the training seeds (module docstring): a damper of about 1.8 1/s on the
            tilting-base pendulum.
        gain_frontal: P for roll [m/(s rad)]; 1.0, the same sweep (about 3.6 1/s).
        sagittal_margin: Distance kept from the toe and heel edges [m]; 0.01 m, where the
            sole still carries load when the ZMP gets there (the rubber rounds the edge).
        frontal_outer_margin: Distance kept inside the support sole's outer edge [m]; 0.01 m,
            as above.
        frontal_inward_limit: Farthest lateral CoM (and capture point) toward the swing side,
            from the support-sole origin [m]; 0.15 m: the 0.10 m stance plus the largest
            thesis side step (50 mm, 6.2), the farthest place the next support can catch it.
        tilt_deadband: Tilt magnitude ignored (soft threshold) [rad]; 0.0 as in the thesis.
            Raise it if a residual estimator bias makes the CoM creep.
    """

    gain_sagittal: float = 0.5
    gain_frontal: float = 1.0
    sagittal_margin: float = 0.01
    frontal_outer_margin: float = 0.01
    frontal_inward_limit: float = 0.15
    tilt_deadband: float = 0.0

    def __post_init__(self) -> None:
        for name in ("gain_sagittal", "gain_frontal", "sagittal_margin", "frontal_outer_margin",
                     "tilt_deadband"):  # fmt: skip
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                raise InvalidInput(f"AngularMomentumConfig.{name} must be finite and >= 0, "
                                   f"got {value!r}")  # fmt: skip
        if not (math.isfinite(self.frontal_inward_limit) and self.frontal_inward_limit > 0.0):
            raise InvalidInput(f"AngularMomentumConfig.frontal_inward_limit must be positive "
                               f"and finite, got {self.frontal_inward_limit!r}")  # fmt: skip


class AngularMomentumOutput(NamedTuple):
    """Result of one :meth:`AngularMomentumController.step` (an immutable named tuple).

    The states and shifts are kept as floats; the array properties build a new array at
    each access.

    Attributes:
        x_state: New MPC state of the x axis ``(c, c_d, c_dd)`` in the MPC frame, three floats.
        y_state: New MPC state of the y axis, three floats.
        requested: ``(P pitch T, -P roll T)`` in the support-sole frame [m].
        applied: The shift after the phase-space bounds [m].
        bounded: Per plane (sagittal, frontal), whether the bounds cut the shift.
    """

    x_state: tuple[float, float, float]
    y_state: tuple[float, float, float]
    requested: tuple[float, float]
    applied: tuple[float, float]
    bounded: tuple[bool, bool]

    @property
    def com_x(self) -> np.ndarray:
        """New MPC state of the x axis ``(c, c_d, c_dd)``, (3,) (a new array)."""
        return np.array(self.x_state)

    @property
    def com_y(self) -> np.ndarray:
        """New MPC state of the y axis, (3,) (a new array)."""
        return np.array(self.y_state)

    @property
    def shift_requested(self) -> np.ndarray:
        """``requested`` as an array (2,) [m] (a new array)."""
        return np.array(self.requested)

    @property
    def shift_applied(self) -> np.ndarray:
        """``applied`` as an array (2,) [m] (a new array)."""
        return np.array(self.applied)


def angular_momentum_shift(roll: float, pitch: float, gain_sagittal: float, gain_frontal: float,
                           period: float, deadband: float = 0.0) -> tuple[float, float]:
    """CoM shift of one cycle in the support-sole frame (thesis 5.10), ``(x_AM, y_AM)`` [m].

    ``x_AM = P_s pitch T`` and ``y_AM = -P_f roll T`` (signs: module docstring); a tilt
    within ``deadband`` [rad] gives no shift (soft threshold). Non-finite tilt gives 0.
    """
    if not (math.isfinite(roll) and math.isfinite(pitch)):
        return 0.0, 0.0
    if deadband > 0.0:
        roll = math.copysign(max(abs(roll) - deadband, 0.0), roll)
        pitch = math.copysign(max(abs(pitch) - deadband, 0.0), pitch)
    return gain_sagittal * pitch * period, -gain_frontal * roll * period


def bounded_shift(position: float, velocity: float, shift: float, lower: float, upper: float,
                  k: float) -> float:
    """Limit a position shift so the state stays in the phase-space bounds (thesis Fig. 5.6).

    Feasible positions: ``lower <= c <= upper`` and ``lower <= c + c_d / k <= upper``. A shift
    toward a side stops at that side's limit; a state already beyond it is not moved further.

    Args:
        position: Current position c along the axis [m].
        velocity: Current velocity c_d [m/s].
        shift: Requested shift [m].
        lower: Lower bound [m].
        upper: Upper bound [m].
        k: LIPM rate sqrt(g/z) [1/s].

    Returns:
        The allowed shift [m] (same sign as ``shift`` or 0, never larger in magnitude).
    """
    xi_offset = velocity / k
    if shift > 0.0:
        limit = max(min(upper, upper - xi_offset), position)
        return min(position + shift, limit) - position
    if shift < 0.0:
        limit = min(max(lower, lower - xi_offset), position)
        return max(position + shift, limit) - position
    return 0.0


class AngularMomentumController:
    """Per-cycle CoM shift of the MPC's state from the support-sole tilt (thesis 5.3).

    The gait's CoM height and gravity set the LIPM rate of the capture point; the engine
    passes its own (``WalkConfig.posture.com_height``).

    Args:
        model: NAO model (support-sole extents from ``model.foot``).
        period: Control period T [s].
        config: Tunables; defaults per :class:`AngularMomentumConfig`.
        com_height: CoM height z of the gait [m]
            (:data:`~naogait.model.postures.WALKING_COM_HEIGHT`, thesis Table 4.1).
        gravity: g [m/s^2] (:data:`naogait.physics.GRAVITY`).

    Raises:
        InvalidInput: a non-positive or non-finite period, CoM height or gravity.
    """

    def __init__(self, model: NaoModel, period: float,
                 config: AngularMomentumConfig | None = None, *,
                 com_height: float = WALKING_COM_HEIGHT, gravity: float = GRAVITY) -> None:
        for name, value, unit in (("period", period, "s"), ("com_height", com_height, "m"),
                                  ("gravity", gravity, "m/s^2")):  # fmt: skip
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0.0):
                raise InvalidInput(f"{name} must be a positive finite number [{unit}], "
                                   f"got {value!r}")  # fmt: skip
        self.config = config or AngularMomentumConfig()
        self.period = float(period)
        self.com_height = float(com_height)
        self.gravity = float(gravity)
        c = self.config
        foot = model.foot
        self._k = pendulum_rate(self.com_height, self.gravity)
        self._sagittal_bounds = (foot.heel_x + c.sagittal_margin, foot.toe_x - c.sagittal_margin)
        # Frontal bounds in the "outward" coordinate o = s y (s = +1 left, -1 right).
        self._frontal_bounds = (-c.frontal_inward_limit, foot.outer_y - c.frontal_outer_margin)
        # the constants of the compiled cycle (naogait._kernels.am_shift)
        self._kernel_constants = (float(c.gain_sagittal), float(c.gain_frontal), self.period,
                                  float(self._k), *map(float, self._sagittal_bounds),
                                  *map(float, self._frontal_bounds))  # fmt: skip
        self.last: AngularMomentumOutput | None = None

    @property
    def sagittal_bounds(self) -> tuple[float, float]:
        """``(lower, upper)`` on x and on its capture point, support-sole frame [m]."""
        return self._sagittal_bounds

    def frontal_bounds(self, support: str) -> tuple[float, float]:
        """``(lower, upper)`` on y and on its capture point, support-sole frame [m]."""
        lo, hi = self._frontal_bounds
        return (lo, hi) if support == "left" else (-hi, -lo)

    def reset(self) -> None:
        """Forget the last output (the controller has no other state)."""
        self.last = None

    def step(self, roll: float, pitch: float, com_x: np.ndarray, com_y: np.ndarray,
             support_pose: tuple[float, float, float], support: str) -> AngularMomentumOutput:
        """Shift the MPC's CoM state by ``P theta T`` per plane, within bounds (thesis 5.10).

        Args:
            roll: Estimated support-sole roll [rad] (:class:`AttitudeEstimate`).
            pitch: Estimated support-sole pitch [rad].
            com_x: MPC state of the x axis ``(c, c_d, c_dd)`` [m, m/s, m/s^2] in the MPC
                (world/odometry) frame, (3,), e.g. ``mpc_x.state``.
            com_y: MPC state of the y axis, (3,).
            support_pose: Support-sole origin and heading in the MPC frame
                ``(x [m], y [m], yaw [rad])``.
            support: ``"left"`` or ``"right"``.

        Returns:
            New states (only the positions change) and the shifts.

        Raises:
            InvalidInput: wrong shapes, unknown ``support``, or a non-finite state or pose.
                Non-finite tilt gives no shift.
        """
        if support not in SIDES:
            raise InvalidInput(f"support must be 'left' or 'right', got {support!r}")
        sx = _state(com_x, "com_x")
        sy = _state(com_y, "com_y")
        try:
            px, py, yaw = (float(v) for v in support_pose)
        except (TypeError, ValueError) as exc:
            raise InvalidInput(f"support_pose must be (x, y, yaw), got {support_pose!r}") from exc
        if not (math.isfinite(px) and math.isfinite(py) and math.isfinite(yaw)):
            raise InvalidInput(f"support_pose must be finite, got {support_pose!r}")
        x0, x1, x2 = sx.tolist()
        y0, y1, y2 = sy.tolist()
        return self.step_values(roll, pitch, (x0, x1, x2), (y0, y1, y2), (px, py, yaw), support)

    def step_values(self, roll: float, pitch: float, com_x: tuple[float, float, float],
                    com_y: tuple[float, float, float], support_pose: tuple[float, float, float],
                    support: str) -> AngularMomentumOutput:
        """:meth:`step` without the input checks: the engine's per-cycle path.

        The caller guarantees what :meth:`step` checks: finite states of three floats each
        (the MPC's own, ``CoMMpc.state_values``), a finite support pose and a side
        ``"left"``/``"right"``. Non-finite tilt gives no shift, as in :meth:`step`.
        """
        c = self.config
        if _kernels is not None and c.tilt_deadband <= 0.0 and math.isfinite(roll) \
                and math.isfinite(pitch):  # the same floats, compiled
            out = _new_tuple(AngularMomentumOutput, _kernels.am_shift(
                roll, pitch, com_x, com_y, support_pose, support == "left",
                self._kernel_constants))  # fmt: skip
            self.last = out
            return out
        if c.tilt_deadband > 0.0 or not (math.isfinite(roll) and math.isfinite(pitch)):
            req_x, req_y = angular_momentum_shift(roll, pitch, c.gain_sagittal, c.gain_frontal,
                                                  self.period, c.tilt_deadband)  # fmt: skip
        else:  # angular_momentum_shift without a deadband
            t = self.period
            req_x, req_y = c.gain_sagittal * pitch * t, -c.gain_frontal * roll * t
        px, py, yaw = support_pose
        x0, x1, x2 = com_x
        y0, y1, y2 = com_y
        cy_, sy_ = math.cos(yaw), math.sin(yaw)
        # State in the support-sole frame: R(-yaw) (c - p), R(-yaw) c_d.
        dx, dy = x0 - px, y0 - py
        pos_sx, pos_sy = cy_ * dx + sy_ * dy, -sy_ * dx + cy_ * dy
        vel_sx, vel_sy = cy_ * x1 + sy_ * y1, -sy_ * x1 + cy_ * y1
        k = self._k
        # bounded_shift per plane, written out (the per-cycle path): a shift toward a side
        # stops at its limit min/max(bound, bound - c_d / k), never beyond the position
        lo, hi = self._sagittal_bounds
        if req_x > 0.0:
            app_x = min(pos_sx + req_x, max(min(hi, hi - vel_sx / k), pos_sx)) - pos_sx
        elif req_x < 0.0:
            app_x = max(pos_sx + req_x, min(max(lo, lo - vel_sx / k), pos_sx)) - pos_sx
        else:
            app_x = 0.0
        # frontal: in the outward coordinate o = s y (s = +1 left, -1 right), shift s req_y
        lo, hi = self._frontal_bounds
        if support == "left":
            pos_o, vel_o, req_o = pos_sy, vel_sy, req_y
        else:
            pos_o, vel_o, req_o = -pos_sy, -vel_sy, -req_y
        if req_o > 0.0:
            app_o = min(pos_o + req_o, max(min(hi, hi - vel_o / k), pos_o)) - pos_o
        elif req_o < 0.0:
            app_o = max(pos_o + req_o, min(max(lo, lo - vel_o / k), pos_o)) - pos_o
        else:
            app_o = 0.0
        app_y = app_o if support == "left" else -app_o
        # The shift back in the MPC frame: R(yaw) (app_x, app_y), added to the positions.
        out = _new_tuple(AngularMomentumOutput, (
            (x0 + (cy_ * app_x - sy_ * app_y), x1, x2),
            (y0 + (sy_ * app_x + cy_ * app_y), y1, y2), (req_x, req_y), (app_x, app_y),
            (abs(app_x - req_x) > 1e-15, abs(app_y - req_y) > 1e-15)))  # fmt: skip
        self.last = out
        return out


def _state(value: np.ndarray, name: str) -> np.ndarray:
    arr = np.array(value, dtype=float)
    if arr.shape != (3,):
        raise InvalidInput(f"{name} must be (position, velocity, acceleration) with shape (3,), "
                           f"got shape {arr.shape}")  # fmt: skip
    if not np.all(np.isfinite(arr)):
        raise InvalidInput(f"{name} must be finite [m, m/s, m/s^2], got {arr.tolist()}")
    return arr
