"""Telemetry of the walk engine: a frozen record of the last control cycle."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from naogait.model.ik import IKStatus


@dataclass(frozen=True)
class WalkTelemetry:
    """The last cycle, in the world (odometry) frame unless a name says otherwise.

    Attributes:
        time: Time of the cycle [s] (tick x period).
        tick: Cycle counter [-].
        state: ``"standing"`` or ``"walking"``.
        support: Support foot, ``"left"`` or ``"right"``.
        phase: Fraction of the current step elapsed [-] (0 when standing).
        exchanged: A step started or ended at this cycle (support exchange).
        command: Clipped command in force ``(vx, vy, vtheta)`` [m/s, m/s, rad/s], or ``None``
            after :meth:`WalkEngine.stand`.
        com: CoM reference (MPC state) [m], (3,); z is the gait's CoM height.
        com_velocity: CoM velocity ``(x, y)`` [m/s], (2,).
        com_acceleration: CoM acceleration ``(x, y)`` [m/s^2], (2,).
        zmp_mpc: ZMP of the MPC state ``c - (h/g) c_dd`` [m], (2,).
        zmp_ref: ZMP reference for this cycle [m], (2,).
        left_sole: Planned left-sole pose, 4x4.
        right_sole: Planned right-sole pose, 4x4.
        swing_target: Landing pose of the current step, 4x4 (``None`` when standing).
        odometry: Planned robot pose on the ground ``(x, y, theta)`` [m, m, rad], (3,).
        measured_odometry: Robot pose from the measured steps (:mod:`naogait.walk.odometry`:
            the encoders at each support exchange), same frame and units, (3,).
        ik_status: Status of this cycle's IK.
        ik_com_error: CoM residual of the IK [m].
        held: The IK result was unusable and the previous joint positions were sent.
        mode: Balance loop mode (:class:`naogait.balance.supervisor.LoopMode` value):
            ``"open_loop"``, ``"calibrating"``, ``"closed_loop"``, ``"sensors_lost"`` or
            ``"fallen"``.
        closed_loop: The balance controllers could run this cycle (mode ``"closed_loop"``).
        calibrated: The attitude estimator's gyro offset is known.
        sole_tilt: Estimated support-sole tilt ``(roll, pitch)`` relative to the ground
            [rad], (2,) (thesis 5.2; positive roll lifts the left edge, positive pitch is toe
            down); NaN when the estimator has not run.
        sole_tilt_rate: Estimated tilt rates ``(roll_d, pitch_d)`` [rad/s], (2,); NaN as
            above.
        torso_tilt: Estimated angle of the torso's z axis to the vertical [rad] (fall
            detection); NaN when not estimated.
        sensor_held: This cycle's readings were missing; the estimate is the last good one.
        am_shift: CoM shift applied by the angular-momentum controller this cycle, in the
            support-sole frame ``(x, y)`` [m], (2,) (thesis 5.10); zeros when it did not run.
        am_bounded: The phase-space bounds cut the requested shift (sagittal, frontal).
        exchange_delayed: The step-timing controller delayed the support exchange by one
            cycle this cycle (thesis 5.4).
        step_delay: Total delay added to the current step so far [s].
        predicted_exchange: Predicted time to the support exchange from the orbital energy
            [s] (thesis 5.19); NaN when the controller did not run.
        heading_error: Gyro heading less the plan's [rad] (:mod:`naogait.balance.heading`);
            0 while standing or with the heading hold off.
        heading_correction: Turn rate the heading hold adds to the footstep command [rad/s].
    """

    time: float
    tick: int
    state: str
    support: str
    phase: float
    exchanged: bool
    command: tuple[float, float, float] | None
    com: np.ndarray
    com_velocity: np.ndarray
    com_acceleration: np.ndarray
    zmp_mpc: np.ndarray
    zmp_ref: np.ndarray
    left_sole: np.ndarray
    right_sole: np.ndarray
    swing_target: np.ndarray | None
    odometry: np.ndarray
    ik_status: IKStatus
    ik_com_error: float
    held: bool
    mode: str = "open_loop"
    closed_loop: bool = False
    calibrated: bool = False
    sole_tilt: np.ndarray = field(default_factory=lambda: np.full(2, np.nan))
    sole_tilt_rate: np.ndarray = field(default_factory=lambda: np.full(2, np.nan))
    torso_tilt: float = math.nan
    sensor_held: bool = False
    am_shift: np.ndarray = field(default_factory=lambda: np.zeros(2))
    am_bounded: tuple[bool, bool] = (False, False)
    exchange_delayed: bool = False
    step_delay: float = 0.0
    predicted_exchange: float = math.nan
    measured_odometry: np.ndarray = field(default_factory=lambda: np.full(3, np.nan))
    heading_error: float = 0.0
    heading_correction: float = 0.0
