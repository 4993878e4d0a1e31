"""Telemetry of the walk engine: a frozen record of the last control cycle."""

from __future__ import annotations

from dataclasses import dataclass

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
        ik_status: Status of this cycle's IK.
        ik_com_error: CoM residual of the IK [m].
        held: The IK result was unusable and the previous joint positions were sent.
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
