"""One cycle's sensor errors with every element written out: the usual case of the gap.

:meth:`naogait.sim.gap.SensorErrors.measure` loops over the six IMU axes and the eight FSRs,
zipping five or six lists per element. With noise on the IMU and the FSRs, finite IMU
ranges and a quantised accelerometer (the ``thesis``, ``harsh`` and ``worn`` presets),
:func:`measure_flat` does the same operations on the same floats in the same order, each
element on its own line: no loop, no zip, no call per element (about half the time in
the closed loop, where the code runs cold after each physics step). The noise is the same
one draw of 14 normals.
"""

from __future__ import annotations

import math

#: The constants :func:`measure_flat` takes, as :func:`usual_constants` lays them out.
UsualConstants = tuple[tuple[float, ...], tuple[float, ...], tuple[float, ...]]


def usual_constants(gain: list[float], offset: list[float], noise_std: list[float],
                    ranges: list[float], accel_step: float, fsr_gain: list[float],
                    fsr_deadband: list[float], fsr_std: float,
                    fsr_top: float) -> UsualConstants:
    """The per-element constants of :func:`measure_flat`.

    Args:
        gain: Per IMU axis (gyro x, y, z, accel x, y, z) the gain [-].
        offset: Per IMU axis the offset [rad/s, m/s^2].
        noise_std: Per IMU axis the noise std [rad/s, m/s^2].
        ranges: Per IMU axis the saturation [rad/s, m/s^2].
        accel_step: The accelerometer's quantisation step [m/s^2] (> 0).
        fsr_gain: Per FSR (8) the gain [-].
        fsr_deadband: Per FSR the dead band [N].
        fsr_std: The FSRs' noise std [N] (> 0).
        fsr_top: The FSRs' upper range [N] (may be infinite).
    """
    imu: list[float] = []
    for k, o, s, r in zip(gain, offset, noise_std, ranges, strict=True):
        imu += (k, o, s, r, -r)
    fsr: list[float] = []
    for k, b in zip(fsr_gain, fsr_deadband, strict=True):
        fsr += (k, b)
    return tuple(imu), (accel_step, fsr_std, fsr_top), tuple(fsr)


def measure_flat(constants: UsualConstants, normals: list[float],
                 imu_true: list[float], fsr_true: list[float]) -> list[float]:
    """The measured gyro (3), accelerometer (3) and FSR loads (8) as one list of 14 floats.

    ``normals`` are the cycle's 14 standard normal draws (``rng.standard_normal(14)``, as
    :meth:`~naogait.sim.gap.SensorErrors.measure` draws them): the six IMU axes', then the
    eight FSRs'.

    Per IMU axis ``clip(k x + o + s n, -r, r)`` (``np.minimum`` then ``np.maximum``: a NaN
    stays NaN), the accelerometer's then ``step rint(v / step)``; per FSR
    ``min(max(k max(x - b, 0) + std n, 0), top)``: what the general path of
    :meth:`~naogait.sim.gap.SensorErrors.measure` computes, element by element.
    """
    (k0, o0, s0, r0, q0, k1, o1, s1, r1, q1, k2, o2, s2, r2, q2,
     k3, o3, s3, r3, q3, k4, o4, s4, r4, q4, k5, o5, s5, r5, q5), \
        (step, std, top), fsr = constants  # fmt: skip
    n0, n1, n2, n3, n4, n5, m0, m1, m2, m3, m4, m5, m6, m7 = normals
    x0, x1, x2, x3, x4, x5 = imu_true
    v = k0 * x0 + o0 + s0 * n0
    v = r0 if r0 <= v else v
    g0 = q0 if q0 >= v else v
    v = k1 * x1 + o1 + s1 * n1
    v = r1 if r1 <= v else v
    g1 = q1 if q1 >= v else v
    v = k2 * x2 + o2 + s2 * n2
    v = r2 if r2 <= v else v
    g2 = q2 if q2 >= v else v
    isfinite, copysign = math.isfinite, math.copysign
    # the accelerometer: clip, then step * _rint(v / step) (gap._rint: np.rint of a float)
    v = k3 * x3 + o3 + s3 * n3
    v = r3 if r3 <= v else v
    v = (q3 if q3 >= v else v) / step
    a0 = step * (copysign(round(v), v) if isfinite(v) else v)
    v = k4 * x4 + o4 + s4 * n4
    v = r4 if r4 <= v else v
    v = (q4 if q4 >= v else v) / step
    a1 = step * (copysign(round(v), v) if isfinite(v) else v)
    v = k5 * x5 + o5 + s5 * n5
    v = r5 if r5 <= v else v
    v = (q5 if q5 >= v else v) / step
    a2 = step * (copysign(round(v), v) if isfinite(v) else v)
    # the FSRs: v = x - b; v = k max(v, 0) + std n; min(max(v, 0), top)
    c0, b0, c1, b1, c2, b2, c3, b3, c4, b4, c5, b5, c6, b6, c7, b7 = fsr
    y0, y1, y2, y3, y4, y5, y6, y7 = fsr_true
    v = y0 - b0
    v = c0 * (0.0 if v <= 0.0 else v) + std * m0
    v = 0.0 if v <= 0.0 else v
    f0 = top if top <= v else v
    v = y1 - b1
    v = c1 * (0.0 if v <= 0.0 else v) + std * m1
    v = 0.0 if v <= 0.0 else v
    f1 = top if top <= v else v
    v = y2 - b2
    v = c2 * (0.0 if v <= 0.0 else v) + std * m2
    v = 0.0 if v <= 0.0 else v
    f2 = top if top <= v else v
    v = y3 - b3
    v = c3 * (0.0 if v <= 0.0 else v) + std * m3
    v = 0.0 if v <= 0.0 else v
    f3 = top if top <= v else v
    v = y4 - b4
    v = c4 * (0.0 if v <= 0.0 else v) + std * m4
    v = 0.0 if v <= 0.0 else v
    f4 = top if top <= v else v
    v = y5 - b5
    v = c5 * (0.0 if v <= 0.0 else v) + std * m5
    v = 0.0 if v <= 0.0 else v
    f5 = top if top <= v else v
    v = y6 - b6
    v = c6 * (0.0 if v <= 0.0 else v) + std * m6
    v = 0.0 if v <= 0.0 else v
    f6 = top if top <= v else v
    v = y7 - b7
    v = c7 * (0.0 if v <= 0.0 else v) + std * m7
    v = 0.0 if v <= 0.0 else v
    f7 = top if top <= v else v
    return [g0, g1, g2, a0, a1, a2, f0, f1, f2, f3, f4, f5, f6, f7]
