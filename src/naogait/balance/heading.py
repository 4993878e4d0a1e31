"""Heading hold: the gyro's yaw against the plan's, corrected in the footstep command.

Beyond the thesis, whose controllers act in the sagittal and frontal planes only. A NAO's
feet do not land exactly where the plan puts them: the soft servos and the gear play of the
legs (and the coupled HipYawPitch joint above all) turn the swing foot by a fraction of a
degree at every landing, and the stance sole slips a little about the vertical. The errors
have a sign that depends on the robot (its mass distribution, its play), so they add up step
after step: in the ``thesis`` simulation a walk commanded straight sideways at 0.05 m/s turns
by 0.7-1.2 rad in 30 s and one commanded straight forward by up to 0.9 rad. The footstep plan
(the engine's odometry) sees none of it.

The gyro does. Its rate about the world vertical, integrated, is the torso's heading::

    psi_dot = w_gyro . u,      u = R_torso_sole (R_tilt^T e_z)                          (1)

with ``w_gyro`` the calibrated rate in the torso frame and ``u`` the vertical in the torso
frame: the support sole's estimated tilt (``AttitudeEstimate``, thesis 5.2) gives the vertical
in the sole frame, ``(-sin theta, sin phi cos theta, cos phi cos theta)`` for roll ``phi``
and pitch ``theta``, and the leg kinematics ``R_torso_sole`` turn it into the torso's. The
heading error is the measured heading less the plan's (the odometry yaw at this cycle),
``e = psi - psi_plan``, wrapped to (-pi, pi]; the two are aligned whenever the robot stands,
so the robot holds the heading it had when it started to walk. At each support exchange the
error's mean over the step that just ended, ``e_step``, sets a turn rate added to the
footstep command::

    vtheta_corr = clip(-gain * e_step, -max_correction, max_correction)                 (2)

The mean, not the error at the exchange: the torso yaws back and forth by a few degrees
within each stride (the hips turn the pelvis over the support foot), so the error sampled at
alternate exchanges alternates between the two ends of that swing, and the correction would
chatter from step to step (in the ``thesis`` simulation by +-0.025 rad/s at every step).

The steps are committed half a second ahead (thesis 4.5) and the correction is refreshed once
per step, so the loop has a delay of about 0.75 s; ``gain`` 1/s keeps its phase margin near
45 degrees (``gain * delay`` = 0.75 rad of the 1.57 rad at which a delayed integrator loses
stability) and leaves a steady error of ``drift / gain``: 2-3 degrees for the drift above.
``max_correction`` 0.1 rad/s is twice the largest drift measured and a fifth of the turn
limit, so a faulty gyro cannot make the robot spin.

The error is bounded: beyond ``max_error`` the measured heading is moved back with the plan,
``psi <- psi_plan + clip(e, -max_error, max_error)``. When the robot cannot follow the turn
it is asked for (the servos cannot open the feet as fast as the plan turns them), the plan's
yaw runs away from the measured one without bound; unbounded, the error wrapped at +-pi and
the correction changed sign, taking 0.1 rad/s off the turn for as long as it had added it.
``max_error`` pi/2 keeps the wrap out of reach and leaves eq. (2) saturated while the robot
lags, and a heading lost beyond a quarter turn is not walked back.

The gyro's residual offset after the standing calibration (thesis 5.2; the noise of a 1 s
average, about 0.03 deg/s in the simulator) and its gain error (5 % in the ``thesis`` preset)
are what the heading keeps: a drift of about 1 degree per 30 s, and a turn 5 % off its
command. The plan turns by the corrections, so the engine's odometry then carries the drift
the robot no longer has; :attr:`HeadingHold.error` is the measured heading against it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from naogait.errors import InvalidInput

__all__ = ["HeadingConfig", "HeadingHold", "vertical_rate"]


@dataclass(frozen=True)
class HeadingConfig:
    """Gains of eq. (2) (module docstring).

    Attributes:
        gain: Turn rate per radian of heading error [1/s]; 1.0 (module docstring).
        max_correction: Largest turn rate the correction adds [rad/s]; 0.1.
        max_error: Largest heading error kept [rad], below pi; pi/2 (module docstring).
    """

    gain: float = 1.0
    max_correction: float = 0.1
    max_error: float = 0.5 * math.pi

    def __post_init__(self) -> None:
        for name in ("gain", "max_correction"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value >= 0.0):
                raise InvalidInput(f"HeadingConfig.{name} must be a finite number >= 0, "
                                   f"got {value!r}")  # fmt: skip
        e = self.max_error
        if not (isinstance(e, int | float) and 0.0 < e < math.pi):
            raise InvalidInput(f"HeadingConfig.max_error must be in (0, pi) [rad], got {e!r}")


def vertical_rate(gyro: np.ndarray | list[float], torso_in_support: np.ndarray, roll: float,
                  pitch: float) -> float:
    """Eq. (1): the torso's rate about the world vertical [rad/s].

    Args:
        gyro: Calibrated gyro rate in the torso frame [rad/s], (3,).
        torso_in_support: Rotation of the torso in the support-sole frame, 3x3 (an array or
            nested rows).
        roll: Estimated support-sole roll [rad].
        pitch: Estimated support-sole pitch [rad].
    """
    cp = math.cos(pitch)
    u0, u1, u2 = -math.sin(pitch), math.sin(roll) * cp, math.cos(roll) * cp  # up, sole frame
    (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = _rows(torso_in_support)
    g0, g1, g2 = gyro.tolist() if isinstance(gyro, np.ndarray) else map(float, gyro)
    # u_torso = R_sole_torso^T u_sole, then w . u_torso, summed in numpy's order (bit-equal)
    t0 = r00 * u0 + r10 * u1 + r20 * u2
    t1 = r01 * u0 + r11 * u1 + r21 * u2
    t2 = r02 * u0 + r12 * u1 + r22 * u2
    return g0 * t0 + g1 * t1 + g2 * t2


def _rows(rotation: np.ndarray | list[list[float]]) -> list[list[float]]:
    """A 3x3 rotation's rows as Python floats."""
    if isinstance(rotation, np.ndarray):
        return rotation.tolist()
    return [[float(v) for v in row] for row in rotation]


class HeadingHold:
    """The heading of eq. (1) against the plan's, and the correction of eq. (2).

    Args:
        period: Control cycle [s].
        config: Gains.
    """

    def __init__(self, period: float, config: HeadingConfig | None = None) -> None:
        if not (math.isfinite(period) and period > 0.0):
            raise InvalidInput(f"period must be a positive number [s], got {period!r}")
        self.period = float(period)
        self.config = config if config is not None else HeadingConfig()
        self.reset()

    def reset(self) -> None:
        """Forget the heading: the next :meth:`update` aligns it with the plan."""
        self._heading: float | None = None
        self.error = 0.0
        self.correction = 0.0
        self._error_sum = 0.0
        self._error_count = 0

    def update(self, rate: float | None, planned_yaw: float, walking: bool) -> None:
        """One cycle: integrate ``rate`` [rad/s] (``None``: no reading, hold the heading).

        While standing (``walking`` false) the heading is aligned with ``planned_yaw`` [rad]
        and the correction is 0.
        """
        if not walking or self._heading is None:
            self._heading = float(planned_yaw)
            self.error = 0.0
            self.correction = 0.0
            self._error_sum = 0.0
            self._error_count = 0
            return
        if rate is not None and math.isfinite(rate):
            self._heading += rate * self.period
        error = math.remainder(self._heading - planned_yaw, math.tau)
        bound = self.config.max_error
        if not -bound <= error <= bound:  # the robot lags the plan: move the heading with it
            error = bound if error > 0.0 else -bound
            self._heading = planned_yaw + error
        self.error = error
        self._error_sum += self.error
        self._error_count += 1

    def refresh(self) -> float:
        """Eq. (2) from the mean error since the last refresh (call it once per step).

        Returns:
            The correction [rad/s].
        """
        c = self.config
        n = self._error_count
        mean = self._error_sum / n if n else self.error
        self._error_sum = 0.0
        self._error_count = 0
        self.correction = max(-c.max_correction, min(c.max_correction, -c.gain * mean))
        return self.correction

    @property
    def heading(self) -> float | None:
        """Measured heading [rad] in the odometry frame; ``None`` before the first update."""
        return self._heading
