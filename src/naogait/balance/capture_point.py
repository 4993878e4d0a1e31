"""The capture point measured from the encoders and the attitude, against the gait's own.

For the step adjustment (:mod:`naogait.balance.step_adjustment`, beyond the thesis). The
CoM relative to the support sole is the forward kinematics of the measured joint angles
(the NAO's encoders read the joints' outputs, behind the gear play, so the legs' flex is in
them), turned to the ground by the estimated sole tilt (thesis 5.2)::

    c = R_ground_sole (estimate) R_sole_torso (encoders) (c_torso - p_sole) (encoders)     (1)

Its velocity is the finite difference in the world (odometry) frame, through the planned
support pose, low-passed with the time constant ``velocity_filter`` and held over the cycle
of a support exchange (where the chain and the pose change). The capture point relative to
the support sole is ``xi = c + c_dot / omega`` (:mod:`naogait.balance.step_adjustment`,
eq. 1).

A disturbance is what departs from the undisturbed gait's own capture point at the same
moment of the step: the error is

    e = xi - xi_nom(side, phase)                                                           (2)

with ``xi_nom`` learnt per support foot and per tenth of the step phase (and standing), step
by step: when a bin is left, ``xi_nom <- xi_nom + nominal_rate (mean(xi) - xi_nom)`` (its
first mean is taken whole), an exponential average over about ``1 / nominal_rate`` steps
of that foot. A push lasts a step or two, so at most ``nominal_rate`` of it is learnt, and
it decays over the following steps.
It is measured against the robot itself rather than against the plan: the plan follows the
adjusted footsteps (the MPC moves its CoM toward the new support), so an error against it
would shrink as soon as the step is adjusted and the adjustment would undo itself.
The error is zero until ``warmup_steps`` steps of each foot have been learnt.

Measured on the ``thesis`` preset walking forward at 0.1 m/s (training seed 0, 2.5-5 s):
against the simulator's true CoM, (1) has a capture-point error of -3 mm mean / 4 mm std
(sagittal) and -1 / 6 mm (lateral), correlations 0.93 and 1.00; the plan turned by the sole
tilt (the step-timing controller's estimate, thesis 5.4) has 14 / 10 mm and 2 / 11 mm,
correlations 0.61 and 0.97, because it does not see the legs' flex.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from naogait.errors import InvalidInput
from naogait.model.joints import SIDES, leg_angles
from naogait.model.kinematics import FastLegKinematics
from naogait.native import kernels as _kernels

__all__ = ["CapturePointConfig", "CapturePointEstimate", "CapturePointEstimator"]

#: Builds a named tuple from a tuple of its fields without its Python-level ``__new__``
#: (the per-cycle results).
_new_tuple = tuple.__new__


@dataclass(frozen=True)
class CapturePointConfig:
    """Tunables of the measured capture point.

    Attributes:
        velocity_filter: Time constant of the CoM velocity's low-pass [s]; 30 ms, three
            cycles: the encoders' quantisation differentiated over one cycle is several
            cm/s of noise.
        nominal_rate: Learning rate of the gait's own capture point per step [-]; 0.2.
        nominal_bins: Bins of the step phase it is learnt in [-]; 10, 25 ms of a 250 ms
            step.
        warmup_steps: Steps of each foot learnt before the error is reported [-].
    """

    velocity_filter: float = 0.03
    nominal_rate: float = 0.2
    nominal_bins: int = 10
    warmup_steps: int = 4

    def __post_init__(self) -> None:
        for name in ("nominal_bins", "warmup_steps"):
            value = getattr(self, name)
            if not (isinstance(value, int) and value >= 1):
                raise InvalidInput(f"CapturePointConfig.{name} must be an int >= 1, "
                                   f"got {value!r}")  # fmt: skip
        if not 0.0 < self.nominal_rate <= 1.0:
            raise InvalidInput(f"CapturePointConfig.nominal_rate must be in (0, 1], "
                               f"got {self.nominal_rate!r}")  # fmt: skip
        if not (math.isfinite(self.velocity_filter) and self.velocity_filter > 0.0):
            raise InvalidInput(f"CapturePointConfig.velocity_filter must be positive [s], "
                               f"got {self.velocity_filter!r}")  # fmt: skip


class CapturePointEstimate(NamedTuple):
    """One cycle of :class:`CapturePointEstimator`, support-sole frame (a named tuple).

    Attributes:
        measured: Measured capture point ``(x, y)`` [m].
        nominal: The gait's own at this moment of the step [m].
        error: (2) [m]; zeros until the gait's own has been learnt.
    """

    measured: tuple[float, float]
    nominal: tuple[float, float]
    error: tuple[float, float]


class CapturePointEstimator:
    """The measured capture point (1) and its departure from the gait's own (2).

    Args:
        legs: Leg kinematics of the model at the walking upper-body posture.
        period: Control period [s].
        omega: LIPM rate ``sqrt(g / z_c)`` [1/s].
        config: Tunables.
    """

    def __init__(self, legs: FastLegKinematics, period: float, omega: float,
                 config: CapturePointConfig | None = None) -> None:
        if not (math.isfinite(period) and period > 0.0):
            raise InvalidInput(f"period must be positive [s], got {period!r}")
        self.legs = legs
        self.period = float(period)
        self.omega = float(omega)
        self.config = config or CapturePointConfig()
        self._alpha = 1.0 - math.exp(-self.period / self.config.velocity_filter)
        self._bins = self.config.nominal_bins
        # the constants of the compiled cycle (naogait._kernels.capture_point_cycle), and
        # what it needs of the legs' compiled chains (none: the Python method runs)
        self._kernel_constants = (self._alpha, self.period, self.omega, float(self._bins))
        params = legs.compiled_params
        self._kernel_chains = None if None in params.values() else (
            params["left"], params["right"], legs.upper_body_moment, float(legs.total_mass))
        self.reset()

    def reset(self) -> None:
        """No previous position, nothing learnt."""
        self.forget_motion()
        bins = self.config.nominal_bins + 1  # the phase bins, then standing
        self._nominal = {side: [(0.0, 0.0)] * bins for side in SIDES}
        self._steps = {side: 0 for side in SIDES}
        self._ready = False
        self._seen: set[tuple[str, int]] = set()
        self.last: CapturePointEstimate | None = None

    def forget_motion(self) -> None:
        """Restart the velocity and the open bin (the estimate was interrupted)."""
        self._last: tuple[float, float] | None = None
        self._velocity = (0.0, 0.0)
        self._support = ""
        self._open: tuple[str, int] | None = None
        self._sum = (0.0, 0.0, 0)

    @property
    def ready(self) -> bool:
        """The gait's own capture point has been learnt over ``warmup_steps`` of each foot."""
        return self._ready

    def measured_com(self, support: str, support_pose: tuple[float, float, float],
                     sole_in_ground: np.ndarray, joints: np.ndarray,
                     fallback: np.ndarray) -> tuple[float, float]:
        """(1): the measured CoM in the world frame ``(x, y)`` [m].

        Args:
            support: Support side.
            support_pose: Planned support-sole pose ``(x, y, yaw)``, world frame [m, rad].
            sole_in_ground: Estimated ``R_ground_sole``, 3x3.
            joints: Encoder readings (26,) [rad]; a NaN entry takes ``fallback``'s.
            fallback: Angles for missing readings (26,) [rad].
        """
        px, py, yaw = support_pose
        return self._measured_com(support, px, py, math.cos(yaw), math.sin(yaw),
                                  _top_rows(sole_in_ground), joints, fallback)  # fmt: skip

    def _measured_com(self, support: str, px: float, py: float, c: float, s: float,
                      rows: tuple[float, ...], joints: np.ndarray | list[float],
                      fallback: np.ndarray) -> tuple[float, float]:
        """(1) from the support pose's position and ``cos, sin`` of its yaw.

        ``rows`` are the first two rows of ``R_ground_sole``, six floats, row-major.
        """
        if isinstance(joints, np.ndarray):
            joints = joints.tolist()  # one conversion, not twelve numpy scalars
        return self._com_from_legs(support, px, py, c, s, rows,
                                   leg_angles("left", joints, fallback),
                                   leg_angles("right", joints, fallback))  # fmt: skip

    def _com_from_legs(self, support: str, px: float, py: float, c: float, s: float,
                       rows: tuple[float, ...], q_left: Sequence[float],
                       q_right: Sequence[float]) -> tuple[float, float]:
        """(1) from both legs' six angles hip to ankle (see :meth:`_measured_com`)."""
        com, rl, pl, rr, pr = self.legs.com_and_soles(q_left, q_right)
        r, p = (rl, pl) if support == "left" else (rr, pr)
        d0, d1, d2 = com[0] - p[0], com[1] - p[1], com[2] - p[2]
        # R_sole_torso = R_torso_sole^T (r is row-major R_torso_sole)
        sx = r[0] * d0 + r[3] * d1 + r[6] * d2
        sy = r[1] * d0 + r[4] * d1 + r[7] * d2
        sz = r[2] * d0 + r[5] * d1 + r[8] * d2
        g00, g01, g02, g10, g11, g12 = rows
        gx = g00 * sx + g01 * sy + g02 * sz
        gy = g10 * sx + g11 * sy + g12 * sz
        return px + c * gx - s * gy, py + s * gx + c * gy

    def update(self, support: str, support_pose: tuple[float, float, float],
               sole_in_ground: np.ndarray, joints: np.ndarray, fallback: np.ndarray,
               phase: float | None) -> CapturePointEstimate:
        """One cycle: (1), its velocity, the capture point and (2).

        Args:
            support: Support side.
            support_pose: Planned support-sole pose ``(x, y, yaw)``, world frame [m, rad].
            sole_in_ground: Estimated ``R_ground_sole``, 3x3.
            joints: Encoder readings (26,) [rad].
            fallback: Angles for missing readings (26,) [rad].
            phase: Step phase [-], ``None`` standing.
        """
        return self._update(support, support_pose, _top_rows(sole_in_ground), joints, fallback,
                            phase)  # fmt: skip

    def update_from_tilt(self, support: str, support_pose: tuple[float, float, float],
                         roll: float, pitch: float, joints: np.ndarray, fallback: np.ndarray,
                         phase: float | None) -> CapturePointEstimate:
        """:meth:`update` with ``R_ground_sole = Ry(pitch) Rx(roll)`` given by its angles [rad].

        The engine's per-cycle path (the attitude estimate's tilt): no 3x3 matrix is built.
        """
        cr, sr = math.cos(roll), math.sin(roll)
        cp, sp = math.cos(pitch), math.sin(pitch)
        # rows 0 and 1 of Ry(pitch) Rx(roll): (cp, sp sr, sp cr), (0, cr, -sr)
        return self._update(support, support_pose, (cp, sp * sr, sp * cr, 0.0, cr, -sr),
                            joints, fallback, phase)  # fmt: skip

    def update_from_legs(self, support: str, support_pose: tuple[float, float, float],
                         trig: tuple[float, float, float, float],
                         legs: tuple[Sequence[float], Sequence[float]],
                         phase: float | None) -> CapturePointEstimate:
        """:meth:`update` from the legs' angles and the tilt's cosines and sines.

        The engine's per-cycle path: ``trig`` is ``(cos roll, sin roll, cos pitch,
        sin pitch)`` of ``R_ground_sole = Ry(pitch) Rx(roll)`` (the attitude stage's) and
        ``legs`` the left and the right leg's six angles hip to ankle as read (the fallback's
        where a reading is missing: the torso kinematics stage's). The same numbers as
        :meth:`update_from_tilt` with those readings.
        """
        chains = self._kernel_chains
        if chains is not None and _kernels is not None:  # the same floats, compiled
            out = _kernels.capture_point_cycle(
                legs, chains, support == "left", trig, support_pose, self._last,
                self._velocity, support == self._support, phase, self._kernel_constants)
            if out is not None:
                x, y, vx, vy, mx, my, index = out
                self._last, self._velocity, self._support = (x, y), (vx, vy), support
                return self._bin(support, index, mx, my)
        cr, sr, cp, sp = trig
        px, py, yaw = support_pose
        c, s = math.cos(yaw), math.sin(yaw)
        # rows 0 and 1 of Ry(pitch) Rx(roll): (cp, sp sr, sp cr), (0, cr, -sr)
        x, y = self._com_from_legs(support, px, py, c, s, (cp, sp * sr, sp * cr, 0.0, cr, -sr),
                                   legs[0], legs[1])  # fmt: skip
        return self._track(support, px, py, c, s, x, y, phase)

    def _update(self, support: str, support_pose: tuple[float, float, float],
                rows: tuple[float, ...], joints: np.ndarray, fallback: np.ndarray,
                phase: float | None) -> CapturePointEstimate:
        """:meth:`update` with the first two rows of ``R_ground_sole`` as six floats."""
        px, py, yaw = support_pose
        c, s = math.cos(yaw), math.sin(yaw)
        x, y = self._measured_com(support, px, py, c, s, rows, joints, fallback)
        return self._track(support, px, py, c, s, x, y, phase)

    def _track(self, support: str, px: float, py: float, c: float, s: float, x: float,
               y: float, phase: float | None) -> CapturePointEstimate:
        """The velocity of the measured CoM ``(x, y)``, the capture point and (2)."""
        omega = self.omega
        last = self._last
        if last is None:
            vx, vy = 0.0, 0.0
        elif support != self._support:  # another leg's chain and pose: no difference
            vx, vy = self._velocity
        else:
            a = self._alpha
            v0, v1 = self._velocity
            rx, ry = (x - last[0]) / self.period, (y - last[1]) / self.period
            vx = v0 + a * (rx - v0)
            vy = v1 + a * (ry - v1)
        self._last, self._velocity, self._support = (x, y), (vx, vy), support
        dx, dy = x + vx / omega - px, y + vy / omega - py
        mx, my = c * dx + s * dy, -s * dx + c * dy  # in the support-sole frame
        bins = self._bins
        if phase is None:
            index = bins
        else:  # min(bins - 1, max(0, int(phase * bins)))
            index = int(phase * bins)
            index = 0 if index < 0 else (bins - 1 if index >= bins else index)
        return self._bin(support, index, mx, my)

    def _bin(self, support: str, index: int, mx: float, my: float) -> CapturePointEstimate:
        """(2) for the capture point ``(mx, my)`` (support-sole frame) in phase bin ``index``."""
        key = (support, index)
        if key != self._open:
            self._close_bin()
            self._open = key
        sx, sy, n = self._sum
        self._sum = (sx + mx, sy + my, n + 1)
        nx, ny = self._nominal[support][index]
        error = (mx - nx, my - ny) if self._ready else (0.0, 0.0)
        estimate = _new_tuple(CapturePointEstimate, ((mx, my), (nx, ny), error))
        self.last = estimate
        return estimate

    def _close_bin(self) -> None:
        """Learn the bin just left from its mean this step (2)."""
        sx, sy, n = self._sum
        if self._open is not None and n:
            side, index = self._open
            if index == 0:
                self._steps[side] += 1
                self._ready = min(self._steps.values()) >= self.config.warmup_steps
            nx, ny = self._nominal[side][index]
            rate = self.config.nominal_rate if self._open in self._seen else 1.0
            self._seen.add(self._open)
            self._nominal[side][index] = (nx + rate * (sx / n - nx), ny + rate * (sy / n - ny))
        self._sum = (0.0, 0.0, 0)



def _top_rows(rotation: np.ndarray) -> tuple[float, ...]:
    """The first two rows of a 3x3 rotation as six floats, row-major."""
    g = rotation
    return (float(g[0, 0]), float(g[0, 1]), float(g[0, 2]),
            float(g[1, 0]), float(g[1, 1]), float(g[1, 2]))  # fmt: skip
