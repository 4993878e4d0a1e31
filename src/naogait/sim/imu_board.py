"""The inertial board's own roll and pitch output, as a complementary filter of gyro and accel.

The NAO's inertial board reports torso roll and pitch from its own fusion
(:attr:`~naogait.signals.SensorFrame.torso_angles`). Its algorithm is not documented; it
stands in here as a complementary filter with time constant ``tau``
(:attr:`~naogait.sim.gap.ImuConfig.angle_time_constant`) of the measured gyro ``w`` [rad/s]
and accelerometer ``a`` [m/s^2], once per control period ``dt``:

    roll_a  = atan2(a_y, a_z),   pitch_a = atan2(-a_x, sqrt(a_y^2 + a_z^2)),
    roll_d  = w_x + (sin(roll) w_y + cos(roll) w_z) tan(pitch),
    pitch_d = cos(roll) w_y - sin(roll) w_z,
    alpha   = dt / (tau + dt),
    angle  <- (1 - alpha) (angle + dt angle_d) + alpha angle_a,

(Euler angle rates from body rates, ``cos(pitch)`` bounded below by 1e-3), started at the
accelerometer angles.
"""

from __future__ import annotations

import math

import numpy as np


class ImuBoardFilter:
    """Roll and pitch as the inertial board reports them (see the module docstring).

    Args:
        time_constant: Filter time constant ``tau`` [s] (> 0).
        period: Update period ``dt`` [s].
    """

    def __init__(self, time_constant: float, period: float) -> None:
        self.time_constant = time_constant
        self.period = period
        #: The last (roll, pitch) [rad], None before the first update.
        self.angles: tuple[float, float] | None = None

    def reset(self) -> None:
        """Forget the estimate: the next update starts at the accelerometer angles."""
        self.angles = None

    def update(self, gyro: np.ndarray, accel: np.ndarray) -> np.ndarray:
        """One period: the new (roll, pitch) [rad], (2,), from gyro [rad/s] and accel [m/s^2]."""
        gx, gy, gz = (float(v) for v in gyro)
        ax, ay, az = (float(v) for v in accel)
        return np.array(self.update_floats(gx, gy, gz, ax, ay, az))

    def update_floats(self, gx: float, gy: float, gz: float, ax: float, ay: float,
                      az: float) -> tuple[float, float]:
        """:meth:`update` on Python floats: gyro ``(gx, gy, gz)``, accel ``(ax, ay, az)``.

        Returns:
            The new (roll, pitch) [rad].
        """
        acc_roll = math.atan2(ay, az)
        acc_pitch = math.atan2(-ax, math.hypot(ay, az))
        if self.angles is None:
            self.angles = (acc_roll, acc_pitch)
            return self.angles
        roll, pitch = self.angles
        dt = self.period
        cp = max(math.cos(pitch), 1e-3)
        roll_rate = gx + (math.sin(roll) * gy + math.cos(roll) * gz) * math.sin(pitch) / cp
        pitch_rate = math.cos(roll) * gy - math.sin(roll) * gz
        alpha = dt / (self.time_constant + dt)
        roll = (1 - alpha) * (roll + dt * roll_rate) + alpha * acc_roll
        pitch = (1 - alpha) * (pitch + dt * pitch_rate) + alpha * acc_pitch
        self.angles = (roll, pitch)
        return self.angles
