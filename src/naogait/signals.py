"""The engine-backend boundary: the two messages and the engine a backend drives.

:class:`SensorFrame` and :class:`JointCommand` are frozen dataclasses of numpy arrays in NAOqi
joint order (``naogait.model.JOINT_NAMES``, 26 entries, ``RHipYawPitch == LHipYawPitch``) and
SI units. A backend (the MuJoCo simulation or the NAO V6 LoLA client) only converts between
its own world and these two types, and drives an :class:`Engine`.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Protocol

import numpy as np

from naogait.errors import InvalidInput
from naogait.model.joints import JOINT_INDEX, JOINT_NAMES

N_JOINTS = len(JOINT_NAMES)
N_FSR = 8


def _array(value, shape: tuple[int, ...], name: str) -> np.ndarray:
    arr = np.array(value, dtype=float)
    if arr.shape != shape:
        raise InvalidInput(f"{name} must have shape {shape}, got {arr.shape}")
    arr.setflags(write=False)
    return arr


#: The defaults of :meth:`SensorFrame.trusted`: no IMU fusion, all temperatures normal
#: (read-only, shared by the frames that take them).
_NO_ANGLES = np.full(2, np.nan)
_NO_ANGLES.setflags(write=False)
NORMAL_TEMPERATURES = np.zeros(N_JOINTS)
NORMAL_TEMPERATURES.setflags(write=False)


@dataclass(frozen=True)
class SensorFrame:
    """One cycle of sensor readings, as a backend delivers them.

    Missing or invalid readings are NaN; consumers hold their last good estimate (see
    :mod:`naogait.balance`). Construction checks shapes, not values.

    Attributes:
        time: Backend time stamp [s].
        joint_positions: Measured joint angles in NAOqi order [rad] (hands 0..1), (26,).
        gyro: Angular rate about torso x, y, z [rad/s], (3,).
        accel: Specific force along torso x, y, z [m/s^2], (3,); about (0, 0, +9.81) upright.
        fsr: Foot pressure sensors [N], (8,): left FL, FR, RL, RR, then right FL, FR, RL, RR.
        torso_angles: Torso roll and pitch from the IMU board's own fusion [rad], (2,);
            NaN where the backend has none.
        temperature_status: Per-joint temperature status (0 normal .. 3 critical), (26,).
        chest_button: Chest button pressed.
    """

    time: float
    joint_positions: np.ndarray
    gyro: np.ndarray
    accel: np.ndarray
    fsr: np.ndarray
    torso_angles: np.ndarray = field(default_factory=lambda: np.full(2, np.nan))
    temperature_status: np.ndarray = field(default_factory=lambda: np.zeros(N_JOINTS))
    chest_button: bool = False

    def __post_init__(self) -> None:
        object.__setattr__(self, "joint_positions",
                           _array(self.joint_positions, (N_JOINTS,), "joint_positions"))
        object.__setattr__(self, "gyro", _array(self.gyro, (3,), "gyro"))
        object.__setattr__(self, "accel", _array(self.accel, (3,), "accel"))
        object.__setattr__(self, "fsr", _array(self.fsr, (N_FSR,), "fsr"))
        object.__setattr__(self, "torso_angles", _array(self.torso_angles, (2,), "torso_angles"))
        object.__setattr__(self, "temperature_status",
                           _array(self.temperature_status, (N_JOINTS,), "temperature_status"))

    @classmethod
    def trusted(cls, time: float, joint_positions: np.ndarray, gyro: np.ndarray,
                accel: np.ndarray, fsr: np.ndarray, torso_angles: np.ndarray | None = None,
                temperature_status: np.ndarray | None = None,
                chest_button: bool = False) -> SensorFrame:
        """A frame from arrays the caller hands over: no copies, no checks (a backend's cycle).

        The checked constructor copies each array and checks its shape; this one takes
        float64 arrays of the shapes documented above as they are and makes them read-only,
        so the caller must own them (not views of a buffer it writes again). Omitted
        ``torso_angles`` / ``temperature_status`` share one read-only NaN / zero array.
        """
        for arr in (joint_positions, gyro, accel, fsr, torso_angles, temperature_status):
            if arr is not None:
                arr.setflags(write=False)
        frame = object.__new__(cls)  # the dataclass's fields as __dict__, as __init__ sets them
        object.__setattr__(frame, "__dict__", {
            "time": time, "joint_positions": joint_positions, "gyro": gyro, "accel": accel,
            "fsr": fsr, "torso_angles": _NO_ANGLES if torso_angles is None else torso_angles,
            "temperature_status": (NORMAL_TEMPERATURES if temperature_status is None
                                   else temperature_status),
            "chest_button": chest_button})  # fmt: skip
        return frame

    def joint(self, name: str) -> float:
        """Measured angle of one joint by NAOqi name [rad]."""
        return float(self.joint_positions[JOINT_INDEX[name]])

    @property
    def fsr_left(self) -> np.ndarray:
        """Left-foot FSRs [N], (4,)."""
        return self.fsr[:4]

    @property
    def fsr_right(self) -> np.ndarray:
        """Right-foot FSRs [N], (4,)."""
        return self.fsr[4:]


@dataclass(frozen=True)
class JointCommand:
    """Joint position targets and stiffness for all joints, in NAOqi order.

    Attributes:
        positions: Target angles [rad] (hands: opening 0..1), (26,).
        stiffness: Per-joint stiffness 0..1 (NAOqi: fraction of the maximum torque), (26,).
        state: What the engine is doing, for LEDs and logs: ``"standing"``, ``"walking"``,
            ``"fallen"``, ``"error"``.
    """

    positions: np.ndarray
    stiffness: np.ndarray
    state: str = "standing"

    def __post_init__(self) -> None:
        pos = _array(self.positions, (N_JOINTS,), "positions")
        object.__setattr__(self, "positions", pos)
        object.__setattr__(self, "stiffness", _array(self.stiffness, (N_JOINTS,), "stiffness"))

    @classmethod
    def trusted(cls, positions: np.ndarray, stiffness: np.ndarray,
                state: str = "standing") -> JointCommand:
        """A command from arrays the caller hands over: no copies, no checks (an engine's cycle).

        The checked constructor copies both arrays and checks their shapes; this one takes
        float64 arrays of shape (26,) as they are and makes them read-only, so the caller
        must own them and never write them again (a fresh positions array per cycle, a
        stiffness array kept read-only). Values are not checked either way: a backend's
        command policy (:mod:`naogait.command_safety`) holds a non-finite command.
        """
        if positions.flags.writeable:  # the engine's are read-only already
            positions.setflags(write=False)
        if stiffness.flags.writeable:
            stiffness.setflags(write=False)
        command = object.__new__(cls)  # the dataclass's fields as __dict__, as __init__ sets them
        object.__setattr__(command, "__dict__", {"positions": positions, "stiffness": stiffness,
                                                 "state": state})  # fmt: skip
        return command

    def is_finite(self) -> bool:
        """True when every position and stiffness is finite (safe to send to motors)."""
        return bool(np.all(np.isfinite(self.positions)) and np.all(np.isfinite(self.stiffness)))

    def as_dict(self) -> dict[str, float]:
        """Positions as a NAOqi-name mapping [rad]."""
        return {n: float(v) for n, v in zip(JOINT_NAMES, self.positions, strict=True)}


#: Log code of the support foot (``support`` in the simulator's and the LoLA client's logs);
#: -1 where it is unknown (no telemetry).
SUPPORT_CODE: Mapping[str, int] = MappingProxyType({"left": 0, "right": 1})


class Velocity(Protocol):
    """A walk velocity as an engine reports it (:class:`naogait.walk.command.WalkCommand`)."""

    def as_tuple(self) -> tuple[float, float, float]:
        """``(vx, vy, vtheta)`` [m/s, m/s, rad/s]."""
        ...


class Telemetry(Protocol):
    """What a backend logs of an engine's last cycle.

    :class:`naogait.engine.telemetry.WalkTelemetry` is the engine's record; a backend reads
    only these fields of it, and where the record has them the optional
    ``support_sole_pose()`` (the planned support sole's ``(x, y, yaw)``, for the simulator
    log's ``support_ref``; NaN without it) and ``references()`` (the CoM and ZMP references
    as five floats, read instead of the vectors).
    """

    @property
    def com(self) -> np.ndarray:
        """CoM reference [m], (3,)."""
        ...

    @property
    def zmp_ref(self) -> np.ndarray:
        """ZMP reference [m], (2,)."""
        ...

    @property
    def support(self) -> str:
        """Support foot, ``"left"`` or ``"right"``."""
        ...


class Engine(Protocol):
    """A walking engine as a backend drives it: one :meth:`tick` per control period.

    :class:`naogait.engine.WalkEngine` and :class:`naogait.sim.HoldPose` implement it;
    :meth:`naogait.sim.Simulation.run` and :class:`naogait.backends.lola.LolaClient` drive
    it. A capability an engine may lack is a member that is ``None``, never a missing
    attribute.

    Attributes:
        period: Control period [s]; it must equal the backend's.
        stance: Pose the engine stands in after :meth:`reset`, NAOqi joint names -> [rad]; a
            backend that places the robot (the simulation) starts it there. ``None``: no
            preference (the simulation starts in the walking stance).
        telemetry: The record of the last cycle, ``None`` before the first cycle or for an
            engine without one (the logs then hold NaN).
        holding_command: Measured pose (26,) [rad] -> the command that holds it under the
            robot's weight (:meth:`naogait.engine.WalkEngine.holding_command`, used by the
            LoLA client's ramp-up); ``None``: the measured pose is held as it is.
    """

    period: float
    stance: Mapping[str, float] | None
    telemetry: Telemetry | None
    holding_command: Callable[[np.ndarray], np.ndarray] | None

    def reset(self) -> None:
        """Stand still in :attr:`stance`, forgetting every state of a previous run."""
        ...

    def command(self, vx: float, vy: float, vtheta: float) -> Velocity:
        """Walk at (vx [m/s], vy [m/s], vtheta [rad/s]); returns the velocity in force."""
        ...

    def stand(self) -> None:
        """Stop walking and stand."""
        ...

    def tick(self, frame: SensorFrame | None) -> JointCommand:
        """One control cycle: this cycle's readings (``None``: none) -> the joint command."""
        ...
