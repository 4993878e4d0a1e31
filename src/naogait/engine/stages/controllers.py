"""Feedback controllers that act on the plan: angular momentum, step timing and adjustment.

The heading hold too.

Each runs only with the loop closed (mode ``"closed_loop"``, thesis chapter 5) and hands its
result to the stage that owns what it changes:

- ``angular_momentum`` (thesis 5.3): the CoM state the MPC steps from this cycle, shifted by
  ``P theta T`` (``com_state_corrected``; ``com_mpc`` steps from it, thesis Fig. 5.7).
- ``step_timing`` (thesis 5.4): whether the support exchange waits one more cycle
  (``exchange_timing``; ``schedule_preview`` delays its step before this cycle's preview).
- ``capture_point`` (beyond the thesis): the capture point measured from the encoders and
  the attitude, against the undisturbed gait's own.
- ``step_adjustment`` (beyond the thesis): the running step's landing point from the
  capture point (``footstep_adjustment``; ``schedule_preview`` moves its step, ``swing``
  retargets), and the walk command's scale after a large adjustment (``speed_scale``;
  ``schedule`` applies it next cycle).
- ``heading_hold`` (beyond the thesis): the turn rate added to the footsteps
  (``turn_correction``; ``schedule_preview`` gives it to the planner, for the preview of
  this cycle and the steps committed from the next).

With a controller switched off, a :class:`~naogait.engine.stage.StandIn` provides its
fields (the unshifted state, no delay, no correction).
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

from naogait.balance.angular_momentum import AngularMomentumController
from naogait.balance.capture_point import CapturePointEstimator
from naogait.balance.heading import HeadingHold
from naogait.balance.step_adjustment import AdjustmentDecision, StepAdjustment
from naogait.balance.step_timing import StepTimingController
from naogait.balance.supervisor import LoopMode
from naogait.engine.stage import Stage
from naogait.walk.ground import GroundPose, wrap_angle

#: Builds a named tuple from a tuple of its fields without its Python-level ``__new__``
#: (the per-cycle results).
_new_tuple = tuple.__new__

#: ``loop_mode.closed`` is ``loop_mode is _CLOSED`` (no property call per stage).
_CLOSED = LoopMode.CLOSED_LOOP

__all__ = [
    "AngularMomentumStage",
    "CapturePointStage",
    "FootstepAdjustment",
    "HeadingStage",
    "StepAdjustmentStage",
    "StepTimingStage",
]


class AngularMomentumStage(Stage):
    """The CoM state shifted with the sole tilt (thesis 5.10), loop closed only.

    Provides ``com_state_corrected`` (x and y states, the start state where the controller
    does not run) and ``com_shift`` (the controller's output, ``None`` where it does not run).

    Args:
        controller: The angular-momentum controller.
    """

    name = "angular_momentum"
    requires = ("loop_mode", "attitude", "support_pose", "support_side", "com_state_start")
    provides = ("com_state_corrected", "com_shift")

    def __init__(self, controller: AngularMomentumController) -> None:
        self.controller = controller

    def reset(self, record: Any) -> None:
        """Forget the last output."""
        self.controller.reset()

    def update(self, record: Any) -> None:
        """Shift the start state by ``P theta T`` per plane, within the phase-space bounds."""
        est = record.attitude
        if record.loop_mode is _CLOSED and est is not None:
            com_x, com_y = record.com_state_start  # the MPC's own floats: finite
            out = self.controller.step_values(est.roll, est.pitch, com_x, com_y,
                                              record.support_pose, record.support_side)
            record.com_state_corrected = (out.x_state, out.y_state)
            record.com_shift = out
        else:
            record.com_state_corrected = record.com_state_start
            record.com_shift = None


class StepTimingStage(Stage):
    """Whether the support exchange waits one more cycle (thesis 5.4), while a step runs.

    The controller takes the estimated CoM state relative to the support sole (thesis 5.4,
    after 5.17): the planned CoM (after the angular-momentum shift) in the support-sole frame,
    ``c = (x, y, z_c)`` with the gait's CoM height, turned by the estimated sole tilt
    ``R = Ry(pitch) Rx(roll)`` (thesis 6.3.2.1: the CoM "after rotating the reference frame
    with the sole angle estimated")::

        c_est = R c,        c_est_dot = R c_dot + w x (R c),   w = (roll_rate, pitch_rate, 0)

    of which the lateral components go to the controller, with the landing ankle in the same
    frame; the time to the exchange counts the delays granted so far. Provides
    ``exchange_timing``, the decision (``None`` where the controller does not run).

    Args:
        controller: The step-timing controller.
        period: Control period [s].
        com_height: The gait's CoM height above the sole [m].
    """

    name = "step_timing"
    requires = ("tick", "loop_mode", "attitude", "attitude_trig", "support_pose",
                "support_side", "step", "step_end_tick", "com_state_corrected")
    provides = ("exchange_timing",)

    def __init__(self, controller: StepTimingController, period: float,
                 com_height: float) -> None:
        self.controller = controller
        self._period = period
        self._com_height = com_height

    def reset(self, record: Any) -> None:
        """Forget the current step and the last decision."""
        self.controller.reset()

    def update(self, record: Any) -> None:
        """One cycle of the timing rule, or ``None``."""
        step = record.step
        attitude = record.attitude
        if not (record.loop_mode is _CLOSED and attitude is not None and step is not None):
            record.exchange_timing = None
            return
        (x0, x1, _), (y0, y1, _) = record.com_state_corrected  # floats (the MPC's, shifted)
        px, py, yaw = record.support_pose
        c, s = math.cos(yaw), math.sin(yaw)
        # planned CoM and its velocity in the support-sole frame: R(-yaw) (c - p), R(-yaw) v
        dx, dy = x0 - px, y0 - py
        cx, cy = c * dx + s * dy, -s * dx + c * dy
        vy = -s * x1 + c * y1
        cr, sr, cp, sp = record.attitude_trig
        # rows 1 and 2 of R c, R = Ry(pitch) Rx(roll) = [[cp, sp sr, sp cr], [0, cr, -sr],
        # [-sp, cp sr, cp cr]]; row 1 of R c_dot is cr vy (its z is 0)
        h = self._com_height
        com_y = cr * cy - sr * h
        com_z = -sp * cx + cp * sr * cy + cp * cr * h
        # lateral component of w x (R c) with w = (roll_rate, pitch_rate, 0)
        com_vy = cr * vy - attitude.roll_rate * com_z
        target = step.target
        next_ankle_y = -s * (target.x - px) + c * (target.y - py)  # support.relative(target).y
        record.exchange_timing = self.controller.step(
            com_y, com_vy, record.support_side, next_ankle_y,
            (record.step_end_tick - record.tick) * self._period,
            step_duration=step.duration_ticks * self._period)  # fmt: skip


class CapturePointStage(Stage):
    """The measured capture point against the gait's own (:mod:`naogait.balance.capture_point`).

    Loop closed, with a fresh attitude estimate and a frame: provides ``capture_point``
    (:class:`~naogait.balance.capture_point.CapturePointEstimate`) from the legs' angles as
    read (``measured_leg_angles``) and the tilt's cosines and sines (``attitude_trig``);
    otherwise ``None``, and the estimator restarts its velocity and its open phase bin.

    Args:
        estimator: The capture-point estimator.
    """

    name = "capture_point"
    requires = ("loop_mode", "attitude", "attitude_trig", "sensor_frame", "measured_leg_angles",
                "support_side", "support_pose", "step", "step_phase")
    provides = ("capture_point",)

    def __init__(self, estimator: CapturePointEstimator) -> None:
        self.estimator = estimator

    def reset(self, record: Any) -> None:
        """Forget everything."""
        self.estimator.reset()

    def update(self, record: Any) -> None:
        """(1)-(2) of :mod:`naogait.balance.capture_point`, or ``None``."""
        est = record.attitude
        if not (record.loop_mode is _CLOSED and est is not None and not est.held
                and record.sensor_frame is not None):  # fmt: skip
            self.estimator.forget_motion()
            record.capture_point = None
            return
        record.capture_point = self.estimator.update_from_legs(
            record.support_side, record.support_pose, record.attitude_trig,
            record.measured_leg_angles, None if record.step is None else record.step_phase)


class StepAdjustmentStage(Stage):
    """The running step's landing point from the capture point (beyond the thesis).

    :mod:`naogait.balance.step_adjustment`: while a step runs with the loop closed, the
    capture-point error (``capture_point``) gives the landing point in the support-sole
    frame. Provides ``footstep_adjustment`` (:class:`FootstepAdjustment`, ``None`` where the
    controller does not run) and ``speed_scale``, the scale of the walk command (the
    schedule applies it next cycle).

    Args:
        controller: The step adjustment.
        period: Control period [s].
    """

    name = "step_adjustment"
    requires = ("tick", "capture_point", "support_pose", "step", "step_start_tick",
                "step_end_tick", "step_phase")
    provides = ("footstep_adjustment", "speed_scale")

    def __init__(self, controller: StepAdjustment, period: float) -> None:
        self.controller = controller
        self._period = period
        self._nominal: tuple = (None, None, None)  # (step, support pose, what _nominal_of gives)

    def reset(self, record: Any) -> None:
        """Full speed, no step."""
        self.controller.reset()
        record.speed_scale = 1.0
        self._nominal = (None, None, None)

    def _nominal_of(self, step: Any, support: GroundPose) -> tuple:
        """The support's ``cos, sin`` of yaw and the nominal landing pose, ``(c, s, (x, y), yaw)``.

        The landing pose is ``support.relative(step.target)``, in the support-sole frame; kept
        while the step and the support pose are the same objects (both are immutable).
        """
        step0, support0, nominal = self._nominal
        if step is step0 and support is support0:
            return nominal
        px, py, pyaw = support
        c, s = math.cos(pyaw), math.sin(pyaw)
        target = step.target
        tx, ty = target.x - px, target.y - py
        nominal = (c, s, (c * tx + s * ty, -s * tx + c * ty), wrap_angle(target.yaw - pyaw))
        self._nominal = (step, support, nominal)
        return nominal

    def update(self, record: Any) -> None:
        """Adjust the running step, or let the speed recover."""
        cp, step = record.capture_point, record.step
        record.footstep_adjustment = None
        if cp is None or step is None or step.final:
            record.speed_scale = self.controller.idle()
            return
        support = record.support_pose
        c, s, nominal, nominal_yaw = self._nominal_of(step, support)
        swing = step.swing_side
        decision = self.controller.step(
            (record.step_start_tick, swing), swing, nominal, nominal_yaw, cp.error,
            (record.step_end_tick - record.tick) * self._period, record.step_phase)
        record.speed_scale = decision.speed_scale
        x, y = decision.target
        px, py, pyaw = support
        # back in the world frame: support @ GroundPose(x, y, nominal_yaw)
        record.footstep_adjustment = _new_tuple(FootstepAdjustment, (
            decision.changed, _new_tuple(GroundPose, (px + c * x - s * y, py + s * x + c * y,
                                                      pyaw + nominal_yaw)), decision))  # fmt: skip


class FootstepAdjustment(NamedTuple):
    """What the step adjustment changes in the running step this cycle (a named tuple).

    Attributes:
        changed: The landing point changed this cycle (the schedule moves the step, the
            swing retargets).
        target: The landing pose of the swing sole, world frame.
        decision: The controller's decision (diagnostics).
    """

    changed: bool
    target: GroundPose
    decision: AdjustmentDecision


class HeadingStage(Stage):
    """The turn correction that holds the heading (:mod:`naogait.balance.heading`).

    Loop closed only: the gyro's heading is integrated every cycle against the plan's (the
    odometry yaw less what the correction added) and the correction is refreshed at each
    support exchange while walking; otherwise the hold is reset and the correction is 0.
    Provides ``turn_correction`` [rad/s] and ``heading_error`` [rad].

    Args:
        hold: The heading hold.
    """

    name = "heading_hold"
    requires = ("loop_mode", "attitude", "yaw_rate", "odometry", "turn_added", "walking",
                "exchanged")
    provides = ("turn_correction", "heading_error")

    def __init__(self, hold: HeadingHold) -> None:
        self.hold = hold

    def reset(self, record: Any) -> None:
        """No heading, no correction."""
        self.hold.reset()
        self._correction = 0.0

    def update(self, record: Any) -> None:
        """Eq. (1)-(2) of :mod:`naogait.balance.heading`."""
        hold = self.hold
        correction = self._correction
        if not (record.loop_mode is _CLOSED and record.attitude is not None):
            hold.reset()
            correction = 0.0
        else:
            walking = record.walking
            hold.update(record.yaw_rate, record.odometry.yaw - record.turn_added, walking)
            if not walking:
                correction = 0.0
            elif record.exchanged:
                correction = hold.refresh()
        if correction != self._correction:  # (a refreshed -0.0 leaves a 0.0 in force)
            self._correction = correction
        record.turn_correction = self._correction
        record.heading_error = hold.error

