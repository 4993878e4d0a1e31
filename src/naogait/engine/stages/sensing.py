"""Stages that read the sensors: input, leg kinematics, attitude, loop mode, odometry (5.2).

- ``sensor_input``: the frame the cycle reads (``None`` with ``WalkConfig.open_loop``, where
  :class:`~naogait.engine.stage.StandIn` provides it) and whether any frame has arrived since
  the reset (once one has, ``None`` is a missing reading).
- ``torso_kinematics``: ``R_sole_torso``, the torso in the support-sole frame, by forward
  kinematics of the support leg from the encoders (NaN readings replaced by last cycle's
  planned angle): the estimate is then the sole's tilt, not the legs' flex. Also as rows of
  floats, and both legs' angles as read (the capture point's kinematics).
- ``attitude``: the support sole's tilt (:class:`~naogait.balance.AttitudeEstimator`), the
  calibration state and the calibrated gyro rate; the tilt's cosines and sines and the
  world vertical in the torso frame, which the supervisor, the vertical rate and the
  controllers read.
- ``supervisor``: the loop mode and the torso tilt of fall detection
  (:class:`~naogait.balance.supervisor.BalanceSupervisor`).
- ``calibration_hold``: the footstep command, ``None`` while walking waits for the gyro
  calibration (``walk_held``: explicit footsteps wait too); it reads last cycle's loop mode
  and calibration state.
- ``vertical_rate``: the torso's rate about the vertical (heading eq. 1), loop closed only.
- ``encoder_odometry``: the steps the encoders saw (:mod:`naogait.walk.odometry`).

Nothing here runs before a frame has arrived: the stages then provide ``None`` (or NaN).
"""

from __future__ import annotations

import math
from typing import Any

from naogait.balance.attitude import AttitudeEstimator
from naogait.balance.attitude_filters import tilt_frame
from naogait.balance.supervisor import BalanceSupervisor, LoopMode
from naogait.engine.stage import Stage
from naogait.model.joints import LEG_JOINT_INDEX, both_leg_angles
from naogait.model.kinematics import FastLegKinematics
from naogait.native import kernels as _kernels
from naogait.walk.odometry import MeasuredOdometry

__all__ = ["AttitudeStage", "CalibrationHold", "EncoderOdometry",
           "MeasuredTorsoKinematics", "SensorInput", "SupervisorStage", "VerticalRate"]

#: The legs' joints in NAOqi order (the compiled torso kinematics reads them).
_LEFT, _RIGHT = LEG_JOINT_INDEX["left"], LEG_JOINT_INDEX["right"]
#: Loop modes in which walking waits for the gyro calibration.
_WAITING = (LoopMode.OPEN_LOOP, LoopMode.CALIBRATING)

#: ``loop_mode.closed`` is ``loop_mode is _CLOSED`` (no property call).
_CLOSED = LoopMode.CLOSED_LOOP


class SensorInput(Stage):
    """The cycle's frame and the latch "a frame has arrived since the reset"."""

    name = "sensor_input"
    requires = ("frame",)
    provides = ("sensor_frame", "sensing")

    def reset(self, record: Any) -> None:
        """No frame has arrived."""
        self._sensing = False

    def update(self, record: Any) -> None:
        """``sensor_frame`` is the input frame; ``sensing`` latches at the first one."""
        frame = record.frame
        if frame is not None:
            self._sensing = True
        record.sensor_frame = frame
        record.sensing = self._sensing


class MeasuredTorsoKinematics(Stage):
    """``R_sole_torso`` of the support leg from the encoders.

    A NaN reading (or no frame) takes last cycle's planned angle of that joint. The NAO's
    joint sensors read the joint's output, behind the gear play, so the estimate is the true
    sole tilt and the legs' flex (play, servo sag) is not taken for it. The thesis assumed the
    torso as commanded relative to the sole (5.2); on the identified robot that assumption
    reads 5-8 degrees of flex as tilt (``docs/balance-design.md``).

    Provides ``torso_rows`` (``R_sole_torso`` as three 3-tuples of floats, its rows: no array
    is made, the consumers read the floats) and ``measured_leg_angles`` (the left and the
    right leg's six angles hip to ankle as read, the planned angle where a reading is
    missing), both ``None`` while not sensing. With the compiled kernels
    (:mod:`naogait.native`) and the NAO's chains the cycle is
    ``naogait._kernels.torso_in_support`` (the same floats).

    Args:
        legs: The leg kinematics of the model.
    """

    name = "torso_kinematics"
    requires = ("sensing", "sensor_frame", "support_side")
    uses = ("planned_positions",)
    provides = ("torso_rows", "measured_leg_angles")

    def __init__(self, legs: FastLegKinematics) -> None:
        self._legs = legs

    def reset(self, record: Any) -> None:
        """Nothing to restart."""

    def update(self, record: Any) -> None:
        """The rotation while sensing, else ``None``."""
        if not record.sensing:
            record.torso_rows = record.measured_leg_angles = None
            return
        frame = record.sensor_frame
        support = record.support_side
        joints = None if frame is None else frame.joint_positions
        params = self._legs.compiled_params[support]
        if params is not None and _kernels is not None:  # the same floats, compiled
            out = _kernels.torso_in_support(joints, record.planned_positions, _LEFT, _RIGHT,
                                            params, support == "left")
            if out is not None:
                q_left, q_right, record.torso_rows = out
                record.measured_leg_angles = (q_left, q_right)
                return
        legs = both_leg_angles(joints, record.planned_positions)
        _, r, _ = self._legs.leg(support, legs[0] if support == "left" else legs[1])
        # r is R_torso_sole row-major; R_sole_torso is its transpose
        record.torso_rows = ((r[0], r[3], r[6]), (r[1], r[4], r[7]), (r[2], r[5], r[8]))
        record.measured_leg_angles = legs


class AttitudeStage(Stage):
    """The support sole's tilt (thesis 5.2), while sensing; the calibrated gyro rate.

    ``calibrated`` is the estimator's state after this cycle (read by the calibration hold in
    the next one); ``gyro_rate`` the frame's gyro less the calibrated offset (the raw
    reading before the calibration), three floats, ``None`` without a frame. With the estimate come
    ``attitude_trig``, ``(cos roll, sin roll, cos pitch, sin pitch)`` of its tilt
    (:func:`~naogait.balance.attitude_filters.tilt_trig`), and ``vertical_in_torso``, the
    world vertical in the torso frame
    (:func:`~naogait.balance.attitude_filters.vertical_in_torso`), formed together by
    :func:`~naogait.balance.attitude_filters.tilt_frame`; both ``None`` while not sensing.
    """

    name = "attitude"
    requires = ("sensing", "sensor_frame", "torso_rows", "support_side", "walking")
    provides = ("attitude", "calibrated", "gyro_rate", "attitude_trig", "vertical_in_torso")

    def __init__(self, estimator: AttitudeEstimator) -> None:
        self.estimator = estimator

    def reset(self, record: Any) -> None:
        """Forget the estimate, keep the calibration (same robot, same sensors)."""
        self.estimator.reset()
        record.calibrated = self.estimator.calibrated

    def recalibrate(self, record: Any) -> None:
        """Drop the calibration; calibrate again at the next still standing."""
        self.estimator.recalibrate()
        record.calibrated = self.estimator.calibrated

    def update(self, record: Any) -> None:
        """One estimator step while sensing (the frame may be ``None``: a dropout)."""
        est = self.estimator
        frame = record.sensor_frame
        if record.sensing:
            rows = record.torso_rows
            attitude = est.step_rows(frame, rows, record.support_side, not record.walking)
            record.attitude = attitude
            record.attitude_trig, record.vertical_in_torso = tilt_frame(attitude.roll,
                                                                       attitude.pitch, rows)
        else:
            record.attitude = record.attitude_trig = record.vertical_in_torso = None
        record.calibrated = est.calibrated
        if frame is None:
            record.gyro_rate = None
        else:
            record.gyro_rate = est.gyro_rate_values(frame.gyro)


class SupervisorStage(Stage):
    """Loop mode and fall detection (:class:`~naogait.balance.supervisor.BalanceSupervisor`).

    Args:
        supervisor: The supervisor.
        period: Control period [s].
    """

    name = "supervisor"
    requires = ("tick", "sensing", "attitude", "vertical_in_torso")
    provides = ("loop_mode", "torso_tilt")

    def __init__(self, supervisor: BalanceSupervisor, period: float) -> None:
        self.supervisor = supervisor
        self._period = period

    def reset(self, record: Any) -> None:
        """Open loop until the next frame; no events."""
        self.supervisor.reset()
        record.loop_mode = self.supervisor.mode

    def update(self, record: Any) -> None:
        """The mode of this cycle; the torso tilt while sensing (NaN otherwise)."""
        sup = self.supervisor
        if record.sensing:
            sup.update_from_vertical(record.tick * self._period, record.attitude,
                                     record.vertical_in_torso[2])  # fmt: skip
            record.torso_tilt = sup.tilt
        else:
            record.torso_tilt = math.nan
        record.loop_mode = sup.mode


class CalibrationHold(Stage):
    """The command the footsteps follow: none while walking waits for the gyro calibration.

    Walking is held while frames arrive, the gyro is not calibrated and the loop has not
    closed (last cycle's mode ``"open_loop"`` or ``"calibrating"``), so that the calibration
    sees a still, standing robot (thesis 5.2).
    """

    name = "calibration_hold"
    requires = ("command", "sensing")
    uses = ("calibrated", "loop_mode")
    provides = ("footstep_command", "walk_held")

    def reset(self, record: Any) -> None:
        """Nothing to restart."""

    def update(self, record: Any) -> None:
        """``footstep_command`` is the command in force, or ``None`` while held."""
        held = record.sensing and not record.calibrated and record.loop_mode in _WAITING
        record.walk_held = bool(held)
        record.footstep_command = None if held else record.command


class VerticalRate(Stage):
    """The torso's calibrated rate about the vertical (heading eq. 1), loop closed only.

    ``None`` unless the loop is closed with a calibrated, fresh estimate and a finite gyro.
    Eq. (1) is ``w_gyro . u`` with ``u`` the vertical in the torso frame
    (``vertical_in_torso``, the attitude stage's).
    """

    name = "vertical_rate"
    requires = ("loop_mode", "attitude", "sensor_frame", "vertical_in_torso", "gyro_rate")
    provides = ("yaw_rate",)

    def reset(self, record: Any) -> None:
        """Nothing to restart."""

    def update(self, record: Any) -> None:
        """Eq. (1) of :mod:`naogait.balance.heading`, or ``None``."""
        est, up = record.attitude, record.vertical_in_torso
        rate = None
        if (record.loop_mode is _CLOSED and est is not None and est.calibrated and not est.held
                and record.sensor_frame is not None and up is not None):  # fmt: skip
            g0, g1, g2 = record.gyro_rate
            isfinite = math.isfinite
            if isfinite(g0) and isfinite(g1) and isfinite(g2):
                t0, t1, t2 = up
                rate = g0 * t0 + g1 * t1 + g2 * t2  # heading.vertical_rate, summed alike
        record.yaw_rate = rate


class EncoderOdometry(Stage):
    """The robot's pose from the steps the encoders saw (:mod:`naogait.walk.odometry`).

    At a support exchange the new sole is located from the readings (last cycle's planned
    angles where one is missing); the torso's yaw rate turns the steps once the loop closes.

    Args:
        odometry: The measured odometry.
        period: Control period [s].
    """

    name = "encoder_odometry"
    requires = ("exchanged", "support_side", "support_pose", "measured_leg_angles",
                "yaw_rate")
    uses = ("planned_positions",)
    provides = ("measured_odometry",)

    def __init__(self, odometry: MeasuredOdometry, period: float) -> None:
        self.odometry = odometry
        self._period = period

    def reset(self, record: Any) -> None:
        """Start from the support sole the schedule starts with."""
        self.odometry.reset(record.support_pose, record.support_side)
        record.measured_odometry = self.odometry.pose_vector()

    def update(self, record: Any) -> None:
        """Chain the exchange, add the cycle's yaw rate; ``measured_odometry`` (x, y, theta)."""
        odo = self.odometry
        if record.exchanged:
            legs = record.measured_leg_angles  # the readings, the planned angle for a missing one
            if legs is not None:
                odo.exchange_angles(record.support_side, legs)
            else:  # not sensing: no frame has come, the planned angles throughout
                odo.exchange(record.support_side, None, record.planned_positions)
        odo.integrate(record.yaw_rate, self._period)
        record.measured_odometry = odo.pose_vector()  # read-only, shared while unchanged
