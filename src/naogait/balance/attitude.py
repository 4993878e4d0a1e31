"""Attitude estimator: Kalman filter on the support sole's tilt to the ground (thesis 5.2).

Frames and signs. The ground frame has z up (against gravity) and the heading of the support
sole. The support sole's tilt is ``R_ground_sole = Ry(pitch) Rx(roll)`` (yaw is not
observable from gravity and is left out), right-handed about the sole's axes (x forward,
y left): **positive pitch tilts the sole toe-down**, **positive roll lifts its left edge** (the
sole tips to the right). The IMU gives the torso; the caller's forward kinematics gives the
torso in the support-sole frame ``R_sole_torso``; the sole tilt follows from both (the thesis
assumes ``R_sole_torso = I``, a torso kept parallel to the sole).

Measurements per plane (thesis 5.2, errata: the measurement matrix is the identity):

- tilt rate: the gyro minus its offset (calibrated while standing), rotated into the sole,
  minus the torso's rate relative to the sole, ``w = R_k w_gyro - w_rel`` with
  ``[w_rel]x = (R_k R_(k-1)^T - R_(k-1) R_k^T) / (2 T)`` from successive ``R_sole_torso``
  (beyond the thesis, which assumes the torso parallel to the sole), then turned into
  roll/pitch rates with the ZYX Euler kinematics
  ``roll_d = w_x + tan(p)(sin(r) w_y + cos(r) w_z)``, ``pitch_d = cos(r) w_y - sin(r) w_z``.
- tilt: the gravity direction from the accelerometer (its specific force, +g z when
  upright, is assumed to be gravity; thesis 3.1-3.2, 5.2) expressed in the sole,
  ``up = R_sole_torso f / |f|``: ``pitch = atan2(-up_x, hypot(up_y, up_z))``,
  ``roll = atan2(up_y, up_z)``. In the frontal plane it is replaced by 0 with a smaller noise
  whenever both feet's FSRs detect contact (thesis 5.2: each foot's four FSRs sum above
  ``contact_force_threshold``). Accelerometer readings whose norm is far from g (impacts,
  free fall) are not used for the angle.

Model per plane (thesis 5.1): constant rate, ``x = (theta, theta_d)``,
``x_{k+1} = [[1, T], [0, 1]] x_k + w_k``; ``w`` is white angular acceleration of standard
deviation ``sigma_a``: ``Q = sigma_a^2 [[T^4/4, T^3/2], [T^3/2, T^2]]``. Textbook predict and
update (thesis 2.68-2.72) with ``H = I`` and a diagonal ``R``, done as two scalar updates
(equivalent, and cheap enough for every cycle).

Calibration: over ``calibration_duration`` of still, standing cycles the gyro offset is the
mean gyro reading and the accelerometer's x/y offset the mean reading less gravity as the
kinematics sees it, ``f_offset = mean(f) - g mean(R_sole_torso^T e_z)``, assuming flat soles
(the double-contact reset's assumption; thesis 3.3.2 shows a positive x offset).

Start: the filters are initialised from the first reading that gives the tilt (an
accelerometer norm close to g, or double contact for roll); until then the estimate is not
:attr:`~AttitudeEstimate.initialised`.

Robustness: a cycle whose gyro (x, y), accelerometer or kinematics is missing (NaN, or no
frame at all) holds the last estimate, grows its covariance by ``Q`` and counts a dropout.
:attr:`AttitudeEstimate.sensors_lost` is raised after ``max_consecutive_dropouts`` dropouts in
a row or ``max_dropouts_in_window`` within the last ``dropout_window`` cycles; the engine then
runs open loop. A missing gyro z reads as 0 (it only enters through small cross terms); a
missing FSR reading means no double contact.

A dead inertial board need not deliver NaN: it may repeat its last readings or read zeros.
A live IMU's noise never repeats its six readings (gyro and accelerometer) bit for bit while
the robot moves, so readings that do, for ``max_frozen_cycles`` cycles in a row while the
joint readings change, are taken as a frozen IMU (:attr:`AttitudeEstimate.imu_frozen`): from
then on they count as missing, like NaN, until they change again. A robot standing still
with a frozen IMU is not told from a quiet one (its joints do not change either); the first
steps then show it.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from naogait.balance.attitude_filters import MAX_EULER_PITCH, _PlaneFilter, filter_tilt
from naogait.errors import InvalidInput
from naogait.model.joints import SIDES
from naogait.model.transforms import roll_pitch, rot_x, rot_y, tilt_matrix
from naogait.native import kernels as _kernels
from naogait.physics import GRAVITY
from naogait.records import record_maker

if TYPE_CHECKING:
    from naogait.signals import SensorFrame


@dataclass(frozen=True)
class AttitudeConfig:
    """Tunables of the attitude estimator (thesis 5.2); noise values are standard deviations.

    Attributes:
        gyro_rate_noise: Tilt-rate measurement noise [rad/s]; 0.02: sensor noise of a few
            mrad/s plus the 5 % gain error (thesis 3.3.3) at the 0.2-0.4 rad/s tilt rates of
            walking and recoveries.
        tilt_acceleration_noise: Process noise, white tilt acceleration [rad/s^2]; 10: the
            restoring acceleration of a NAO rocking on a sole edge is g d / (d^2 + z^2)
            = 8-14 rad/s^2 (d = 55-100 mm, z = 0.26 m, thesis 5.3.2), so the rate follows the
            gyro within a cycle.
        accel_angle_noise_sagittal: Sagittal angle-from-accelerometer noise [rad]; 0.08.
            Quantisation alone gives (0.175 m/s^2 / sqrt(12)) / g = 0.005 rad (thesis 3.3.2),
            but the walk's own CoM accelerations (about 0.75 m/s^2, ZMP-CoM offsets of 2 cm
            times g/z) enter as 0.08 rad at step frequency; this value filters them out
            (thesis 5.2) with an accelerometer time constant of about 4 s.
        accel_angle_noise_frontal: Frontal angle-from-accelerometer noise [rad]; 0.2: the
            lateral CoM sway of walking accelerates the torso by up to about 2 m/s^2
            (k^2 times 50 mm), i.e. 0.2 rad (thesis 5.2: the accelerometer cannot stabilise
            the frontal plane on its own).
        double_contact_angle_noise: Noise of the "roll = 0" measurement on double FSR contact
            [rad]; 0.003: with both soles flat on the ground the sole roll is zero up to
            uneven compression of the sole rubber (a few tenths of a mm over the 90 mm sole
            width). Small enough that the few double-contact cycles of each support exchange
            remove the drift that a residual gyro offset builds up during the step.
        contact_force_threshold: Per-foot contact threshold on the sum of its four FSRs [N];
            5 N: about 10 % of the NAO's 52 N weight, thirteen times one FSR's 0.39 N
            (0.04 kg) sensitivity and well inside its 0-25 N range (nao_h25_v5.json), a
            low threshold as in thesis 3.3.1.
        accel_magnitude_gate: Largest ``| |f| - g |`` for which the accelerometer angle is used
            [m/s^2]; 2.0: walking adds at most about 0.2 m/s^2 to |f| (horizontal
            accelerations add in quadrature), impacts and falls far more.
        gravity: g [m/s^2].
        calibration_duration: Still, standing time needed for the gyro offset [s]; 1.0 s:
            averages 100 samples (at 10 ms), cutting the gyro noise by 10 in the offset.
        still_gyro_tolerance: Largest deviation of a gyro sample from the calibration window's
            running mean for the robot to count as still [rad/s]; 0.05 (about 3 deg/s), five
            times the gyro noise; a swaying or walking robot exceeds it.
        still_accel_tolerance: Same for each accelerometer axis [m/s^2]; 0.7: four
            quantisation steps (0.175 m/s^2), below walking accelerations.
        max_consecutive_dropouts: Consecutive missing cycles that raise ``sensors_lost``; 5:
            beyond 50 ms (more than the 40 ms sensorimotor lag) a held tilt is older than
            anything the controllers were designed for.
        dropout_window: Length of the sliding window for intermittent dropouts [cycles]; 100
            (1 s at 10 ms).
        max_dropouts_in_window: Dropouts within the window that raise ``sensors_lost``; 20
            (20 % of the cycles).
        initial_rate_std: Rate standard deviation of the first estimate [rad/s]; 0.1.
        max_frozen_cycles: Cycles in a row of IMU readings bit-identical to the previous
            ones while the joint readings change, after which the IMU is taken as frozen
            (module docstring) [-]; 3 (30 ms): the gyro's noise (0.005 rad/s, several
            quanta) makes an exact repeat of all six readings of a live IMU practically
            impossible even once, and 30 ms of a frozen rate tilt the estimate by at most
            0.01 rad at a walk's rates.
    """

    gyro_rate_noise: float = 0.02
    tilt_acceleration_noise: float = 10.0
    accel_angle_noise_sagittal: float = 0.08
    accel_angle_noise_frontal: float = 0.2
    double_contact_angle_noise: float = 0.003
    contact_force_threshold: float = 5.0
    accel_magnitude_gate: float = 2.0
    gravity: float = GRAVITY
    calibration_duration: float = 1.0
    still_gyro_tolerance: float = 0.05
    still_accel_tolerance: float = 0.7
    max_consecutive_dropouts: int = 5
    dropout_window: int = 100
    max_dropouts_in_window: int = 20
    initial_rate_std: float = 0.1
    max_frozen_cycles: int = 3

    def __post_init__(self) -> None:
        for name in ("gyro_rate_noise", "tilt_acceleration_noise", "accel_angle_noise_sagittal",
                     "accel_angle_noise_frontal", "double_contact_angle_noise",
                     "contact_force_threshold", "accel_magnitude_gate", "gravity",
                     "calibration_duration", "still_gyro_tolerance", "still_accel_tolerance",
                     "initial_rate_std"):  # fmt: skip
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0.0):
                raise InvalidInput(f"AttitudeConfig.{name} must be positive and finite, "
                                   f"got {value!r}")  # fmt: skip
        for name in ("max_consecutive_dropouts", "dropout_window", "max_dropouts_in_window",
                     "max_frozen_cycles"):  # fmt: skip
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise InvalidInput(f"AttitudeConfig.{name} must be a positive integer, "
                                   f"got {value!r}")  # fmt: skip


@dataclass(frozen=True)
class Calibration:
    """Sensor offsets removed from every reading.

    Attributes:
        gyro_offset: Gyro zero offset in the torso frame [rad/s], (3,).
        accel_offset: Accelerometer offset in the torso frame [m/s^2], (3,) (z stays 0).
    """

    gyro_offset: np.ndarray
    accel_offset: np.ndarray

    def __post_init__(self) -> None:
        for name in ("gyro_offset", "accel_offset"):
            arr = np.array(getattr(self, name), dtype=float)
            if arr.shape != (3,) or not np.all(np.isfinite(arr)):
                raise InvalidInput(f"Calibration.{name} must be 3 finite numbers, "
                                   f"got {getattr(self, name)!r}")  # fmt: skip
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)


class _SoleInGround:  # the slot of AttitudeEstimate.sole_in_ground's matrix, set on first use
    __slots__ = ("_sole_in_ground",)


@dataclass(frozen=True, slots=True)
class AttitudeEstimate(_SoleInGround):
    """Support-sole tilt relative to the ground, one cycle (thesis 5.2).

    Attributes:
        roll: Sole roll [rad] (positive: left edge up).
        pitch: Sole pitch [rad] (positive: toe down).
        roll_rate: [rad/s].
        pitch_rate: [rad/s].
        roll_std: Standard deviation of the roll estimate [rad].
        pitch_std: Standard deviation of the pitch estimate [rad].
        support: Support side the tilt refers to.
        double_contact: Both feet's FSRs detected contact this cycle.
        held: This cycle's readings were missing; the values are the last good ones.
        consecutive_dropouts: Missing cycles in a row.
        total_dropouts: Missing cycles since the last reset.
        sensors_lost: Dropouts exceeded the configured limits: run open loop.
        calibrated: The gyro offset has been calibrated (or set).
        initialised: At least one good reading has been filtered.
        imu_frozen: The IMU's readings are frozen (module docstring); they count as missing.
    """

    roll: float
    pitch: float
    roll_rate: float
    pitch_rate: float
    roll_std: float
    pitch_std: float
    support: str
    double_contact: bool
    held: bool
    consecutive_dropouts: int
    total_dropouts: int
    sensors_lost: bool
    calibrated: bool
    initialised: bool
    imu_frozen: bool = False

    @property
    def valid(self) -> bool:
        """True when the controllers may use the tilt (initialised and sensors not lost)."""
        return self.initialised and not self.sensors_lost

    def sole_in_ground(self) -> np.ndarray:
        """Rotation of the support sole in the ground frame ``Ry(pitch) Rx(roll)``, 3x3.

        Computed once per estimate (several controllers read it each cycle) and read-only.
        """
        try:
            return self._sole_in_ground
        except AttributeError:
            rot = tilt_matrix(self.roll, self.pitch)
            rot.setflags(write=False)
            object.__setattr__(self, "_sole_in_ground", rot)
            return rot


_make_estimate = record_maker(AttitudeEstimate)


class AttitudeEstimator:
    """Per-plane Kalman filters on the support sole's tilt (thesis 5.1-5.2).

    Call :meth:`step` once per control cycle. The gyro offset is calibrated automatically
    from the first ``calibration_duration`` seconds of cycles flagged ``standing`` in which
    the robot is still (see :class:`AttitudeConfig`); until then the offset is zero and
    :attr:`AttitudeEstimate.calibrated` is false.

    Args:
        period: Control period T [s] (10 ms on V5, 12 ms on V6).
        config: Tunables; defaults per :class:`AttitudeConfig`.
        calibration: Known offsets (e.g. from an earlier run); skips the calibration phase.

    Raises:
        InvalidInput: non-positive or non-finite period.
    """

    def __init__(self, period: float, config: AttitudeConfig | None = None,
                 calibration: Calibration | None = None) -> None:
        if not (isinstance(period, (int, float)) and math.isfinite(period) and period > 0.0):
            raise InvalidInput(f"period must be a positive finite number [s], got {period!r}")
        self.config = config or AttitudeConfig()
        self.period = float(period)
        c = self.config
        self._calibration_samples = max(1, round(c.calibration_duration / self.period))
        self._var_sag = c.accel_angle_noise_sagittal**2
        self._var_front = c.accel_angle_noise_frontal**2
        self._var_double = c.double_contact_angle_noise**2
        self._var_rate = c.gyro_rate_noise**2
        self._half_rate = 0.5 / self.period  # 1 / (2 T) of w_rel
        # the constants of the compiled cycle (naogait._kernels.attitude_update)
        self._kernel_constants = (self._half_rate, c.gravity, c.accel_magnitude_gate,
                                  c.contact_force_threshold, self._var_sag, self._var_front,
                                  self._var_double, self._var_rate, MAX_EULER_PITCH)
        self._calibration = calibration
        self._offsets: tuple = (None,)  # (calibration, its six offsets as floats)
        self.reset()

    # ------------------------------------------------------------------ state
    def reset(self, calibration: Calibration | None = None) -> None:
        """Forget the estimate and the dropout counters; keep or set the calibration.

        Args:
            calibration: Offsets to use; ``None`` keeps the current (or constructor) ones.
        """
        c = self.config
        if calibration is not None:
            self._calibration = calibration
        self._sag = _PlaneFilter(self.period, c.tilt_acceleration_noise)
        self._front = _PlaneFilter(self.period, c.tilt_acceleration_noise)
        self._initialised = False
        self._prev_rotation: list[list[float]] | None = None  # last R_sole_torso, rows
        self._prev_support: str | None = None
        self._consecutive = 0
        self._total = 0
        self._window: deque[bool] = deque(maxlen=c.dropout_window)
        self._window_count = 0
        self._prev_imu: tuple[float, ...] | None = None
        self._prev_joints: np.ndarray | None = None
        self._frozen_count = 0
        self._restart_calibration_window()
        self.last: AttitudeEstimate | None = None

    def recalibrate(self) -> None:
        """Drop the current offsets and calibrate again from the next still, standing cycles."""
        self._calibration = None
        self._restart_calibration_window()

    @property
    def calibration(self) -> Calibration | None:
        """Current offsets, or ``None`` before the calibration has completed."""
        return self._calibration

    @property
    def calibrated(self) -> bool:
        """True once offsets are known."""
        return self._calibration is not None

    def _restart_calibration_window(self) -> None:
        self._cal_n = 0
        self._cal_gyro = np.zeros(3)
        self._cal_accel = np.zeros(3)
        self._cal_up = np.zeros(3)

    def gyro_rate(self, gyro: np.ndarray) -> np.ndarray:
        """``gyro`` (3,) [rad/s] less the calibrated offset (``gyro`` before the calibration)."""
        cal = self._calibration
        return gyro if cal is None else gyro - cal.gyro_offset  # a new array

    def gyro_rate_values(self, gyro: np.ndarray) -> tuple[float, float, float]:
        """:meth:`gyro_rate` as three floats (the same values; no array is made)."""
        g0, g1, g2 = gyro.tolist()
        cal = self._calibration
        if cal is None:
            return g0, g1, g2
        _, o0, o1, o2, _, _, _ = self._offset_floats(cal)
        return g0 - o0, g1 - o1, g2 - o2

    def _offset_floats(self, cal: Calibration) -> tuple:
        """``(cal, gyro offset, accel offset)``, the offsets as six floats converted once."""
        if self._offsets[0] is not cal:
            self._offsets = (cal, *cal.gyro_offset.tolist(), *cal.accel_offset.tolist())
        return self._offsets

    # ------------------------------------------------------------------ one cycle
    def step(self, frame: SensorFrame | None, torso_in_support: np.ndarray, support: str, *,
             standing: bool = False, check: bool = True) -> AttitudeEstimate:
        """Filter one cycle of IMU and FSR readings (thesis 5.2).

        Args:
            frame: The cycle's :class:`naogait.signals.SensorFrame`, or ``None`` when the
                backend delivered nothing (counts as a dropout).
            torso_in_support: Torso orientation in the support-sole frame from the caller's
                forward kinematics, 3x3 (or a 4x4 pose, whose rotation is used). NaN counts as
                a dropout.
            support: ``"left"`` or ``"right"``, the foot whose sole tilt is estimated.
            standing: True while the engine commands the static stand posture; only such
                cycles feed the gyro-offset calibration.
            check: Validate ``support`` and ``torso_in_support``. Unchecked, ``support`` must
                be a known side and ``torso_in_support`` a (3, 3) float array.

        Returns:
            The estimate (also kept in :attr:`last`).

        Raises:
            InvalidInput: unknown ``support`` or a ``torso_in_support`` of the wrong shape.
        """
        if check:
            if support not in SIDES:
                raise InvalidInput(f"support must be 'left' or 'right', got {support!r}")
            rot = np.asarray(torso_in_support, dtype=float)
            if rot.shape == (4, 4):
                rot = rot[:3, :3]
            elif rot.shape != (3, 3):
                raise InvalidInput(f"torso_in_support must be a 3x3 rotation or a 4x4 pose, "
                                   f"got shape {rot.shape}")  # fmt: skip
        else:
            rot = torso_in_support
        if frame is None:
            return self._dropout(support)
        return self.step_rows(frame, rot.tolist(), support, standing)

    def step_rows(self, frame: SensorFrame | None, rows: Sequence[Sequence[float]],
                  support: str, standing: bool = False) -> AttitudeEstimate:
        """:meth:`step` unchecked, ``R_sole_torso`` given by its three rows of floats.

        The engine's per-cycle path: ``support`` is a known side and ``rows`` three sequences
        of three floats (NaN counts as a dropout). The rows are kept until the next cycle
        (for the torso's rate relative to the sole): pass tuples or lists not changed later.
        """
        if frame is None:
            return self._dropout(support)
        gx, gy, gz = frame.gyro.tolist()
        ax, ay, az = frame.accel.tolist()
        r0, r1, r2 = rows
        r00, r01, r02 = r0
        r10, r11, r12 = r1
        r20, r21, r22 = r2
        isfinite = math.isfinite
        if not isfinite(gx + gy + ax + ay + az + r00 + r01 + r02 + r10 + r11 + r12 + r20 + r21
                        + r22) and not all(map(isfinite, (
                            gx, gy, ax, ay, az, r00, r01, r02, r10, r11, r12, r20, r21, r22))):
            return self._dropout(support)  # (the sum may overflow: then each one is checked)
        c = self.config
        # A frozen IMU (module docstring): the six readings repeat while the joints change.
        imu = (gx, gy, gz, ax, ay, az)
        joints = frame.joint_positions
        if imu == self._prev_imu and not np.array_equal(joints, self._prev_joints,
                                                        equal_nan=True):  # fmt: skip
            self._frozen_count += 1
        else:  # the IMU changed, or the robot is still and a repeat tells nothing
            self._frozen_count = 0
        self._prev_imu = imu
        self._prev_joints = joints
        if self._frozen_count >= c.max_frozen_cycles:
            return self._dropout(support)
        if not isfinite(gz):
            gz = 0.0
        window = self._window  # _record(False)
        if len(window) == c.dropout_window and window[0]:
            self._window_count -= 1
        window.append(False)
        self._consecutive = 0
        if standing and self._calibration is None:
            self._calibrate_sample(np.array([gx, gy, gz]), frame.accel, np.array(rows))
        cal = self._calibration
        if cal is not None:
            offsets = self._offsets
            if offsets[0] is not cal:
                offsets = self._offset_floats(cal)
            _, go0, go1, go2, ao0, ao1, ao2 = offsets
            gx, gy, gz = gx - go0, gy - go1, gz - go2
            fx, fy, fz = ax - ao0, ay - ao1, az - ao2
        else:
            fx, fy, fz = ax, ay, az
        prev = self._prev_rotation
        prev_support = self._prev_support
        if prev is not None and prev_support is not None and prev_support != support \
                and self._initialised:
            self._carry_over(prev, rows)
        if _kernels is not None and self._initialised:  # the same floats, compiled
            double = _kernels.attitude_update(
                rows, prev if prev_support == support else None, (gx, gy, gz), (fx, fy, fz),
                frame.fsr, self._sag, self._front, self._kernel_constants)
            if double is not None:
                self._prev_rotation = rows
                self._prev_support = support
                return self._emit(support, double, held=False)
        # Sole angular velocity in the sole frame: R w_gyro - w_rel (torso vs sole).
        wx = r00 * gx + r01 * gy + r02 * gz
        wy = r10 * gx + r11 * gy + r12 * gz
        wz = r20 * gx + r21 * gy + r22 * gz
        if prev is not None and prev_support == support:
            # skew_of_product(rows, prev) written out: vee(D - D^T) of D = R P^T, P last
            # cycle's rows (R P^T ~ I + [w_rel]x T), D_ij = r_i . p_j
            (p00, p01, p02), (p10, p11, p12), (p20, p21, p22) = prev
            inv_t = self._half_rate
            wx -= ((r20 * p10 + r21 * p11 + r22 * p12)
                   - (r10 * p20 + r11 * p21 + r12 * p22)) * inv_t  # fmt: skip
            wy -= ((r00 * p20 + r01 * p21 + r02 * p22)
                   - (r20 * p00 + r21 * p01 + r22 * p02)) * inv_t  # fmt: skip
            wz -= ((r10 * p00 + r11 * p01 + r12 * p02)
                   - (r00 * p10 + r01 * p11 + r02 * p12)) * inv_t  # fmt: skip
        self._prev_rotation = rows
        self._prev_support = support
        # Gravity direction in the sole frame.
        ux = r00 * fx + r01 * fy + r02 * fz
        uy = r10 * fx + r11 * fy + r12 * fz
        uz = r20 * fx + r21 * fy + r22 * fz
        norm = math.sqrt(ux * ux + uy * uy + uz * uz)
        accel_ok = abs(norm - c.gravity) <= c.accel_magnitude_gate
        pitch_acc = math.atan2(-ux, math.hypot(uy, uz)) if accel_ok else None
        # Each foot's four FSRs summed in order (as numpy sums four numbers).
        f0, f1, f2, f3, f4, f5, f6, f7 = frame.fsr.tolist()
        threshold = c.contact_force_threshold
        double = (f0 + f1 + f2 + f3 > threshold) and (f4 + f5 + f6 + f7 > threshold)
        sag, front = self._sag, self._front
        if not self._initialised:
            if not (accel_ok or double):
                # No usable angle measurement yet (impact, free fall): starting from 0 would
                # be a guess; wait for the first reading that gives the tilt.
                return self._emit(support, double, held=False)
            rate_var = c.initial_rate_std**2
            roll0 = 0.0 if double else math.atan2(uy, uz)
            front.init(roll0, 0.0, self._var_double if double else self._var_front, rate_var)
            sag.init(pitch_acc if accel_ok else 0.0, 0.0, self._var_sag, rate_var)
            self._initialised, predict = True, False
        else:
            predict = True
        if double:
            roll_acc, roll_var = 0.0, self._var_double
        else:
            roll_acc, roll_var = (math.atan2(uy, uz) if accel_ok else None), self._var_front
        filter_tilt(sag, front, predict, wx, wy, wz, pitch_acc, self._var_sag, roll_acc,
                    roll_var, self._var_rate)  # fmt: skip
        return self._emit(support, double, held=False)

    # ------------------------------------------------------------------ helpers
    def _calibrate_sample(self, gyro: np.ndarray, accel: np.ndarray, rot: np.ndarray) -> None:
        c = self.config
        n = self._cal_n
        if n > 0:
            mean_g, mean_a = self._cal_gyro / n, self._cal_accel / n
            if (np.max(np.abs(gyro - mean_g)) > c.still_gyro_tolerance
                    or np.max(np.abs(accel - mean_a)) > c.still_accel_tolerance):  # fmt: skip
                self._restart_calibration_window()
                n = 0
        self._cal_gyro += gyro
        self._cal_accel += accel
        self._cal_up += rot[2, :]  # gravity direction in the torso: R_sole_torso^T e_z
        self._cal_n = n + 1
        if self._cal_n >= self._calibration_samples:
            n = self._cal_n
            gyro_offset = self._cal_gyro / n
            accel_offset = np.zeros(3)
            expected = self._cal_up / n * c.gravity
            accel_offset[:2] = self._cal_accel[:2] / n - expected[:2]
            self._calibration = Calibration(gyro_offset=gyro_offset, accel_offset=accel_offset)
            # Restart the filters from the window's mean gravity direction, at rest: the
            # estimate integrated with a zero offset during the window is discarded.
            up = rot @ (self._cal_accel / n - accel_offset)
            pitch = math.atan2(-up[0], math.hypot(up[1], up[2]))
            roll = math.atan2(up[1], up[2])
            rate_var = c.initial_rate_std**2 / n
            self._sag.init(pitch, 0.0, self._var_sag / n, rate_var)
            self._front.init(roll, 0.0, self._var_front / n, rate_var)
            self._initialised = True
            self._restart_calibration_window()

    def _carry_over(self, old_rows: Sequence[Sequence[float]],
                    new_rows: Sequence[Sequence[float]]) -> None:
        """Re-express the tilt in the new support sole at a support exchange.

        The torso's attitude is continuous across the exchange: ``R_ground_torso =
        R_ground_old R_old_torso = R_ground_new R_new_torso``, so ``R_ground_new =
        Ry(p) Rx(r) R_old_torso R_new_torso^T`` (the heading part is dropped: the ground frame
        follows the support sole's heading). Without this, the old sole's tilt at push-off
        would be taken for the new sole's and only the slow accelerometer correction would
        remove the difference.

        Args:
            old_rows: ``R_old_torso``'s rows (last cycle's ``R_sole_torso``).
            new_rows: ``R_new_torso``'s rows (this cycle's).
        """
        sag, front = self._sag, self._front
        if _kernels is not None:  # the same floats where numpy's BLAS rounds with FMA
            tilt = _kernels.carry_over_tilt(front.angle, sag.angle, old_rows, new_rows)
            if tilt is not None:
                front.angle, sag.angle = tilt
                return
        g = rot_y(sag.angle) @ rot_x(front.angle) @ np.array(old_rows) @ np.array(new_rows).T
        front.angle, sag.angle = roll_pitch(g)

    def _record(self, dropped: bool) -> None:
        window = self._window
        if len(window) == window.maxlen and window[0]:
            self._window_count -= 1
        window.append(dropped)
        if dropped:
            self._window_count += 1

    def _dropout(self, support: str) -> AttitudeEstimate:
        self._record(True)
        self._consecutive += 1
        self._total += 1
        self._prev_rotation = None
        if self._initialised:
            self._sag.predict_covariance()
            self._front.predict_covariance()
        return self._emit(support, False, held=True)

    def _emit(self, support: str, double: bool, held: bool) -> AttitudeEstimate:
        c = self.config
        lost = (self._consecutive >= c.max_consecutive_dropouts
                or self._window_count >= c.max_dropouts_in_window)  # fmt: skip
        f, s = self._front, self._sag  # AttitudeEstimate(...) without its __init__ (tested)
        self.last = est = _make_estimate(
            f.angle, s.angle, f.rate, s.rate, math.sqrt(0.0 if f.p00 < 0.0 else f.p00),
            math.sqrt(0.0 if s.p00 < 0.0 else s.p00), support, double, held, self._consecutive,
            self._total, lost, self._calibration is not None, self._initialised,
            self._frozen_count >= c.max_frozen_cycles)  # fmt: skip
        return est
