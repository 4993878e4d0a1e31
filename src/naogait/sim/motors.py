"""The joint motors of the NAO and what the servo model takes from them.

The data file gives for every joint its motor type and gear ratio ``N`` and, from the motor's
datasheet, the joint's stall torque ``tau_s = N tau_m`` and no-load speed ``w_0 = w_m / N``
(NAO V6 datasheet, ``shared/nao/nao_h25_v5.json``, ``motor_V6_datasheet``). A brushed DC motor
driven by a voltage (the motor board's PWM duty ``u`` in [-1, 1]) has the torque-speed line

    tau = tau_s (u - w / w_0)                                                           (1)

at the joint. Two facts of the servo model follow:

- the back-EMF acts on the joint as a viscous damping ``D = tau_s / w_0 = N^2 tau_m / w_m``
  [N m s/rad], whatever the duty: 1.22 N m s/rad for the pitch joints of the legs
  (22NT Z20 motor, N = 130.85), 2.89 for HipRoll, AnkleRoll and HipYawPitch (22NT82213P,
  N = 201.3), 0.29 for HeadYaw;
- a duty proportional to the position error, ``u = c (q_cmd - q)`` (the motor board's
  proportional loop, gain ``c`` [1/rad] the same on every board), is a joint stiffness
  ``kp = c tau_s`` [N m/rad] that saturates at ``s tau_s`` (NAOqi's stiffness ``s`` caps the
  duty: a torque limit).

:func:`servo_law` gives the per-joint gain, damping and torque limit of a
:class:`~naogait.sim.gap.ServoConfig`.
"""

from __future__ import annotations

import functools
import json
import math
from collections.abc import Mapping
from dataclasses import dataclass
from importlib import resources
from types import MappingProxyType

from naogait.errors import ModelDataError
from naogait.sim.gap import ServoConfig

__all__ = ["JointMotor", "ServoLaw", "joint_motors", "servo_law"]


@dataclass(frozen=True)
class JointMotor:
    """The motor of one joint, seen at the joint (after the gear).

    Attributes:
        stall_torque: ``tau_s`` [N m].
        no_load_speed: ``w_0`` [rad/s].
        gear_ratio: ``N`` [-].
    """

    stall_torque: float
    no_load_speed: float
    gear_ratio: float

    @property
    def back_emf_damping(self) -> float:
        """``D = tau_s / w_0`` [N m s/rad] (eq. 1)."""
        return self.stall_torque / self.no_load_speed


@functools.lru_cache(maxsize=1)
def joint_motors() -> Mapping[str, JointMotor]:
    """The joint motors of the shipped NAO data file, by NAOqi joint name.

    Raises:
        ModelDataError: the data file lacks a joint's motor figures.
    """
    text = resources.files("naogait.model").joinpath("data", "nao_h25_v5.json").read_text()
    out = {}
    for name, joint in json.loads(text)["joints"].items():
        motor = joint.get("motor_V6_datasheet")
        try:
            out[name] = JointMotor(float(motor["joint_stall_torque_derived"]),
                                   float(motor["joint_no_load_speed_derived"]),
                                   float(motor["gear_ratio"]))  # fmt: skip
        except (TypeError, KeyError, ValueError) as exc:
            raise ModelDataError(f"joint {name!r}: motor_V6_datasheet needs "
                                 f"joint_stall_torque_derived, joint_no_load_speed_derived "
                                 f"and gear_ratio, got {motor!r}") from exc  # fmt: skip
    return MappingProxyType(out)


@dataclass(frozen=True)
class ServoLaw:
    """One joint's servo: ``tau = clip(kp e, +-s torque_limit) - damping w`` (eq. 1).

    Attributes:
        kp: Stiffness [N m/rad].
        damping: Viscous damping on the motor side [N m s/rad].
        torque_limit: Torque at stiffness 1 [N m].
    """

    kp: float
    damping: float
    torque_limit: float


def servo_law(config: ServoConfig, joint: str) -> ServoLaw:
    """The servo of ``joint`` under ``config``.

    ``kp`` is ``config.board_gain * tau_s`` when a board gain is given, else ``config.kp``;
    the damping is ``config.damping``, or the motor's back-EMF ``tau_s / w_0`` when that is
    ``None``; the torque limit is ``config.torque_limit``, capped at ``tau_s`` with
    ``config.cap_at_stall_torque``.
    """
    motor = joint_motors()[joint]
    kp = config.kp if config.board_gain is None else config.board_gain * motor.stall_torque
    damping = motor.back_emf_damping if config.damping is None else config.damping
    limit = config.torque_limit
    if config.cap_at_stall_torque:
        limit = min(limit, motor.stall_torque)
    if not (math.isfinite(limit) and limit > 0.0):
        raise ModelDataError(f"joint {joint!r}: servo torque limit must be finite and > 0 "
                             f"[N m], got {limit!r}")  # fmt: skip
    return ServoLaw(kp=kp, damping=damping, torque_limit=limit)
