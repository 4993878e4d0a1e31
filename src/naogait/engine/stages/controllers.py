"""Feedback controllers that act on the plan: angular momentum, step timing, heading hold.

Each runs only with the loop closed (mode ``"closed_loop"``, thesis chapter 5) and hands its
result to the stage that owns what it changes:

- ``angular_momentum`` (thesis 5.3): the CoM state the MPC steps from this cycle, shifted by
  ``P theta T`` (``com_state_corrected``; ``com_mpc`` steps from it, thesis Fig. 5.7).
- ``step_timing`` (thesis 5.4): whether the support exchange waits one more cycle
  (``exchange_timing``; ``schedule_preview`` delays its step before this cycle's preview).
- ``heading_hold`` (beyond the thesis): the turn rate added to the footsteps
  (``turn_correction``; ``schedule_preview`` gives it to the planner, for the preview of
  this cycle and the steps committed from the next).

With a controller switched off, a :class:`~naogait.engine.stage.StandIn` provides its
fields (the unshifted state, no delay, no correction).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from naogait.balance.angular_momentum import AngularMomentumController
from naogait.balance.heading import HeadingHold
from naogait.balance.step_timing import StepTimingController
from naogait.engine.stage import Stage

__all__ = ["AngularMomentumStage", "HeadingStage", "StepTimingStage"]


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
        if record.loop_mode.closed and est is not None:
            com_x, com_y = record.com_state_start
            out = self.controller.step(est.roll, est.pitch, com_x, com_y, record.support_pose,
                                       record.support_side)  # fmt: skip
            record.com_state_corrected = (out.com_x, out.com_y)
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
    requires = ("tick", "loop_mode", "attitude", "support_pose", "support_side", "step",
                "step_end_tick", "com_state_corrected")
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
        if not (record.loop_mode.closed and record.attitude is not None and step is not None):
            record.exchange_timing = None
            return
        support = record.support_pose
        x, y = record.com_state_corrected
        attitude = record.attitude
        cx, cy = support.local_point(float(x[0]), float(y[0]))
        vx, vy = support.local_vector(float(x[1]), float(y[1]))
        rot = attitude.sole_in_ground()
        com = rot @ np.array([cx, cy, self._com_height])
        velocity = rot @ np.array([vx, vy, 0.0])
        # lateral component of w x (R c) with w = (roll_rate, pitch_rate, 0)
        com_vy = float(velocity[1]) - attitude.roll_rate * float(com[2])
        com_y = float(com[1])
        next_ankle_y = support.relative(step.target).y
        time_to_exchange = (record.step_end_tick - record.tick) * self._period
        record.exchange_timing = self.controller.step(com_y, com_vy, record.support_side,
                                                      next_ankle_y, time_to_exchange)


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
        if not (record.loop_mode.closed and record.attitude is not None):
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

