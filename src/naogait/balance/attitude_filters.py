"""The attitude estimator's per-cycle arithmetic on Python floats (thesis 5.1-5.2).

- :class:`_PlaneFilter`: the two-state Kalman filter of one plane (angle, rate) with
  ``H = I``, as scalar arithmetic;
- :func:`filter_tilt`: one cycle of both planes' filters: predict, the ZYX Euler rate map
  at the predicted angles, the updates;
- :func:`tilt_trig` and :func:`vertical_in_torso`: the estimate's cosines and sines and the
  world vertical in the torso frame, which several stages of the cycle read; both at once,
  :func:`tilt_frame`.

The equations are those of :mod:`naogait.balance.attitude`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from naogait.native import kernels as _kernels

__all__ = ["filter_tilt", "tilt_frame", "tilt_trig", "vertical_in_torso"]

#: Pitch clip in the ZYX rate map [rad]: keeps tan(pitch) finite near gimbal lock (only a
#: robot lying on the ground gets there; it is a numerical guard, not a tunable).
MAX_EULER_PITCH = 1.4


class _PlaneFilter:
    """Two-state Kalman filter (angle, rate) with H = I, as scalar float arithmetic."""

    __slots__ = ("angle", "p00", "p01", "p11", "q00", "q01", "q11", "rate", "t")

    def __init__(self, period: float, accel_noise: float) -> None:
        self.t = t = period
        s2 = accel_noise * accel_noise
        self.q00, self.q01, self.q11 = s2 * t**4 / 4.0, s2 * t**3 / 2.0, s2 * t * t
        self.angle = self.rate = 0.0
        self.p00 = self.p01 = self.p11 = 0.0

    def init(self, angle: float, rate: float, angle_var: float, rate_var: float) -> None:
        self.angle, self.rate = angle, rate
        self.p00, self.p01, self.p11 = angle_var, 0.0, rate_var

    def predict_covariance(self) -> None:
        t = self.t
        p00, p01, p11 = self.p00, self.p01, self.p11
        self.p00 = p00 + 2.0 * t * p01 + t * t * p11 + self.q00
        self.p01 = p01 + t * p11 + self.q01
        self.p11 = p11 + self.q11

    def predict(self) -> None:
        self.angle += self.t * self.rate
        self.predict_covariance()

    def update(self, angle: float | None, angle_var: float, rate: float, rate_var: float) -> None:
        """The angle measurement (none if ``angle`` is ``None``), then the rate measurement."""
        a, r, p00, p01, p11 = self.angle, self.rate, self.p00, self.p01, self.p11
        if angle is not None:
            s = p00 + angle_var
            k0, k1 = p00 / s, p01 / s
            innov = angle - a
            a += k0 * innov
            r += k1 * innov
            p00, p01, p11 = p00 - k0 * p00, p01 - k0 * p01, p11 - k1 * p01
        s = p11 + rate_var
        k0, k1 = p01 / s, p11 / s
        innov = rate - r
        self.angle, self.rate = a + k0 * innov, r + k1 * innov
        self.p00, self.p01, self.p11 = p00 - k0 * p01, p01 - k0 * p11, p11 - k1 * p11


def filter_tilt(sag: _PlaneFilter, front: _PlaneFilter, predict: bool, wx: float, wy: float,
                wz: float, pitch: float | None, pitch_var: float, roll_meas: float | None,
                roll_var: float, rate_var: float) -> None:
    """One cycle of both planes: predict (if ``predict``), the rates, the two updates.

    The sole's angular velocity ``w`` (sole frame) gives the tilt rates by the ZYX Euler
    kinematics at the predicted angles, ``roll_d = w_x + tan(p)(sin(r) w_y + cos(r) w_z)``,
    ``pitch_d = cos(r) w_y - sin(r) w_z`` (module docstring of
    :mod:`naogait.balance.attitude`); ``pitch`` and ``roll_meas`` are the angle measurements
    (``None``: none this cycle).
    """
    if predict:
        sag.predict()
        front.predict()
    roll, pitch_angle = front.angle, sag.angle
    cr, sr = math.cos(roll), math.sin(roll)
    tp = math.tan(max(-MAX_EULER_PITCH, min(MAX_EULER_PITCH, pitch_angle)))
    sag.update(pitch, pitch_var, cr * wy - sr * wz, rate_var)
    front.update(roll_meas, roll_var, wx + tp * (sr * wy + cr * wz), rate_var)


def tilt_trig(roll: float, pitch: float) -> tuple[float, float, float, float]:
    """``(cos roll, sin roll, cos pitch, sin pitch)`` of a sole tilt [rad].

    ``R_ground_sole = Ry(pitch) Rx(roll) = [[cp, sp sr, sp cr], [0, cr, -sr],
    [-sp, cp sr, cp cr]]``: the stages that turn a vector by the estimated tilt form the
    entries they need from these four numbers.
    """
    return math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch)


def vertical_in_torso(torso_rows: Sequence[Sequence[float]],
                      trig: tuple[float, float, float, float]) -> tuple[float, float, float]:
    """The world vertical in the torso frame, ``u = R_sole_torso^T R_ground_sole^T e_z``.

    ``R_ground_sole^T e_z``, the vertical in the sole frame, is the last row of the tilt,
    ``(-sp, cp sr, cp cr)`` (:func:`tilt_trig`); ``torso_rows`` are the rows of
    ``R_sole_torso``. The torso's tilt from the vertical is ``acos(u_z)``
    (:func:`naogait.balance.supervisor.torso_tilt`) and its rate about the vertical
    ``w_gyro . u`` (eq. 1 of :mod:`naogait.balance.heading`); the products are summed as
    both of those sum them.
    """
    cr, sr, cp, sp = trig
    u0, u1, u2 = -sp, cp * sr, cp * cr
    (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = torso_rows
    return (r00 * u0 + r10 * u1 + r20 * u2, r01 * u0 + r11 * u1 + r21 * u2,
            r02 * u0 + r12 * u1 + r22 * u2)  # fmt: skip


def tilt_frame(roll: float, pitch: float, torso_rows: Sequence[Sequence[float]]) -> tuple[
        tuple[float, float, float, float], tuple[float, float, float]]:
    """:func:`tilt_trig` of a sole tilt and :func:`vertical_in_torso` from it: ``(trig, u)``.

    With the compiled kernels (:mod:`naogait.native`) finite floats and rows given as three
    tuples are ``naogait._kernels.tilt_frame``, the same floats.
    """
    if _kernels is not None:
        out = _kernels.tilt_frame(roll, pitch, torso_rows)
        if out is not None:
            return out
    trig = tilt_trig(roll, pitch)
    return trig, vertical_in_torso(torso_rows, trig)
