"""LoLA wire format: the 896-byte sensor packet and the actuator map, encode and decode.

Both directions are one MessagePack map with string keys whose values are arrays
(``shared/nao/lola.md``). Joint arrays have 25 entries in LoLA order
(:data:`naogait.model.LOLA_JOINT_NAMES`); naogait works in NAOqi order (26 entries), so decoding
maps with :func:`~naogait.model.naoqi_from_lola` (``RHipYawPitch`` copied from
``LHipYawPitch``, one motor drives both) and encoding with
:func:`~naogait.model.lola_from_naoqi` (``RHipYawPitch`` dropped; the left value is sent).

Sensor packet size. With every float as MessagePack float32 (5 bytes), ``Status`` as positive
fixints (1 byte, as B-Human parses it), the IDs of ``RobotConfig`` 20 characters and the
versions 5, the 13 documented keys encode to exactly 896 bytes: the size every client reads.
:func:`pack_sensor_map` therefore pads only when a map comes out shorter (other string
lengths) and does so with NUL bytes after the map, which :func:`unpack_message` accepts; a
map longer than 896 bytes cannot be sent and is refused.

Unit and sign conversions happen here, each a named :class:`LolaConfig` setting:
``accelerometer_sign`` (raw vector points like gravity; naogait wants specific force),
``gyro_z_sign``, ``fsr_unit`` (kg on the wire, N inside) and ``battery_layout``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import msgpack
import numpy as np

from naogait.backends.lola_config import LolaConfig
from naogait.errors import InvalidInput, ProtocolError
from naogait.model.joints import lola_from_naoqi, naoqi_from_lola
from naogait.signals import N_FSR, N_JOINTS, JointCommand, SensorFrame

#: Size of every LoLA sensor packet [bytes] (all clients read exactly this; Nao Devils reject
#: any other size).
SENSOR_PACKET_SIZE = 896
#: Buffer B-Human reserves for the outgoing actuator packet [bytes]; ours stays below.
ACTUATOR_PACKET_MAX_SIZE = 1000
#: Entries of a LoLA joint array (no RHipYawPitch).
N_LOLA_JOINTS = 25

#: Sensor packet keys and array lengths, in the order of lola.md's table (the order naogait
#: sends them in; decoding does not depend on the order).
SENSOR_KEY_LENGTHS: dict[str, int] = {
    "Position": N_LOLA_JOINTS, "Stiffness": N_LOLA_JOINTS, "Temperature": N_LOLA_JOINTS,
    "Current": N_LOLA_JOINTS, "Status": N_LOLA_JOINTS, "Accelerometer": 3, "Gyroscope": 3,
    "Angles": 2, "FSR": N_FSR, "Touch": 14, "Sonar": 2, "Battery": 4, "RobotConfig": 4,
}  # fmt: skip
#: Keys the client cannot work without; the others are optional (NaN when absent) but must
#: have their documented length when present.
REQUIRED_SENSOR_KEYS: tuple[str, ...] = (
    "Position", "Stiffness", "Status", "Accelerometer", "Gyroscope", "Angles", "FSR", "Touch")
_NUMERIC_SENSOR_KEYS: tuple[tuple[str, int], ...] = tuple(
    (k, n) for k, n in SENSOR_KEY_LENGTHS.items() if k != "RobotConfig")
#: Actuator map keys and lengths, in lola.md's order. ``Sonar`` is optional (B-Human omits it).
ACTUATOR_KEY_LENGTHS: dict[str, int] = {
    "Position": N_LOLA_JOINTS, "Stiffness": N_LOLA_JOINTS, "Chest": 3, "LEar": 10, "REar": 10,
    "LEye": 24, "REye": 24, "LFoot": 3, "RFoot": 3, "Skull": 12, "Sonar": 2,
}  # fmt: skip

#: The 14 ``Touch`` entries (lola.md); index 0 is the chest button.
TOUCH_NAMES: tuple[str, ...] = (
    "ChestBoard/Button", "Head/Touch/Front", "Head/Touch/Middle", "Head/Touch/Rear",
    "LFoot/Bumper/Left", "LFoot/Bumper/Right", "LHand/Touch/Back", "LHand/Touch/Left",
    "LHand/Touch/Right", "RFoot/Bumper/Left", "RFoot/Bumper/Right", "RHand/Touch/Back",
    "RHand/Touch/Left", "RHand/Touch/Right",
)  # fmt: skip
CHEST_BUTTON_INDEX = 0

#: Ear LED angle [deg] of each entry of ``LEar`` and ``REar`` (lola.md).
LEAR_ANGLES_DEG: tuple[int, ...] = tuple(range(0, 360, 36))
REAR_ANGLES_DEG: tuple[int, ...] = tuple(range(324, -1, -36))
#: Eye LED angle [deg] of each entry within one colour block of ``LEye`` and ``REye``.
LEYE_ANGLES_DEG: tuple[int, ...] = (45, 0, 315, 270, 225, 180, 135, 90)
REYE_ANGLES_DEG: tuple[int, ...] = tuple(range(0, 360, 45))
#: ``Skull`` entries (B-Human / nao_lola names).
SKULL_NAMES: tuple[str, ...] = (
    "FrontLeft1", "FrontLeft0", "MiddleLeft0", "RearLeft0", "RearLeft1", "RearLeft2",
    "RearRight2", "RearRight1", "RearRight0", "MiddleRight0", "FrontRight0", "FrontRight1",
)  # fmt: skip

#: Reasons a packet is refused, as counted by the client.
MALFORMED_REASONS: tuple[str, ...] = (
    "size", "undecodable", "missing_key", "length", "type", "non_finite")

_EAR_ANGLES = tuple(range(0, 360, 36))  # angle order of LedFrame ear arrays
_EYE_ANGLES = tuple(range(0, 360, 45))  # angle order of LedFrame eye arrays
_LEAR_INDEX = np.array([_EAR_ANGLES.index(a) for a in LEAR_ANGLES_DEG])
_REAR_INDEX = np.array([_EAR_ANGLES.index(a) for a in REAR_ANGLES_DEG])
_LEYE_INDEX = np.array([_EYE_ANGLES.index(a) for a in LEYE_ANGLES_DEG])
_REYE_INDEX = np.array([_EYE_ANGLES.index(a) for a in REYE_ANGLES_DEG])


class MalformedPacket(ProtocolError):
    """A LoLA message that cannot be used; ``reason`` is one of :data:`MALFORMED_REASONS`."""

    def __init__(self, reason: str, message: str) -> None:
        super().__init__(f"{reason}: {message}")
        self.reason = reason


# ------------------------------------------------------------------------------------------
# LEDs


@dataclass(frozen=True)
class LedFrame:
    """All LEDs of the NAO V6 that LoLA drives, in angle order (converted on encoding).

    Attributes:
        chest: Chest R, G, B in 0..1, (3,).
        left_ear: Left ear intensity 0..1 at 0, 36, ..., 324 deg, (10,).
        right_ear: Right ear intensity at 0, 36, ..., 324 deg, (10,).
        left_eye: Left eye R, G, B at 0, 45, ..., 315 deg, (8, 3).
        right_eye: Right eye R, G, B at 0, 45, ..., 315 deg, (8, 3).
        left_foot: Left foot R, G, B, (3,).
        right_foot: Right foot R, G, B, (3,).
        skull: Skull intensities in :data:`SKULL_NAMES` order, (12,).
    """

    chest: np.ndarray
    left_ear: np.ndarray
    right_ear: np.ndarray
    left_eye: np.ndarray
    right_eye: np.ndarray
    left_foot: np.ndarray
    right_foot: np.ndarray
    skull: np.ndarray

    def __post_init__(self) -> None:
        shapes = {"chest": (3,), "left_ear": (10,), "right_ear": (10,), "left_eye": (8, 3),
                  "right_eye": (8, 3), "left_foot": (3,), "right_foot": (3,), "skull": (12,)}
        for name, shape in shapes.items():
            arr = np.array(getattr(self, name), dtype=float)
            if arr.shape != shape:
                raise InvalidInput(f"LedFrame.{name} must have shape {shape}, got {arr.shape}")
            arr = np.clip(np.nan_to_num(arr, nan=0.0), 0.0, 1.0)  # LEDs never carry NaN
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)

    @classmethod
    def uniform(cls, rgb: Sequence[float], ear_fraction: float = 1.0,
                ear_intensity: float = 1.0) -> LedFrame:
        """Chest, eyes and feet in one colour; ears lit over ``ear_fraction`` of the ring.

        Args:
            rgb: Colour R, G, B in 0..1.
            ear_fraction: Part of each ear ring lit, 0..1, clockwise from 0 deg.
            ear_intensity: Brightness of a lit ear segment, 0..1.
        """
        rgb = np.asarray(rgb, dtype=float)
        lit = round(float(np.clip(ear_fraction, 0.0, 1.0)) * 10)
        ear = np.where(np.arange(10) < lit, ear_intensity, 0.0)
        eye = np.tile(rgb, (8, 1))
        return cls(chest=rgb, left_ear=ear, right_ear=ear, left_eye=eye, right_eye=eye,
                   left_foot=rgb, right_foot=rgb, skull=np.zeros(12))

    def lola_arrays(self) -> dict[str, np.ndarray]:
        """The LED keys of the actuator map in LoLA's entry order (lola.md)."""

        def eye(rgb_by_angle: np.ndarray, index: np.ndarray) -> np.ndarray:
            return rgb_by_angle[index].T.reshape(24)  # 8 red, then 8 green, then 8 blue

        return {"Chest": self.chest, "LEar": self.left_ear[_LEAR_INDEX],
                "REar": self.right_ear[_REAR_INDEX], "LEye": eye(self.left_eye, _LEYE_INDEX),
                "REye": eye(self.right_eye, _REYE_INDEX), "LFoot": self.left_foot,
                "RFoot": self.right_foot, "Skull": self.skull}  # fmt: skip

    @classmethod
    def from_lola_arrays(cls, arrays: Mapping[str, np.ndarray]) -> LedFrame:
        """Inverse of :meth:`lola_arrays`."""

        def ear(values: np.ndarray, index: np.ndarray) -> np.ndarray:
            out = np.empty(10)
            out[index] = values
            return out

        def eye(values: np.ndarray, index: np.ndarray) -> np.ndarray:
            out = np.empty((8, 3))
            out[index] = np.asarray(values, dtype=float).reshape(3, 8).T
            return out

        return cls(chest=arrays["Chest"], left_ear=ear(arrays["LEar"], _LEAR_INDEX),
                   right_ear=ear(arrays["REar"], _REAR_INDEX),
                   left_eye=eye(arrays["LEye"], _LEYE_INDEX),
                   right_eye=eye(arrays["REye"], _REYE_INDEX), left_foot=arrays["LFoot"],
                   right_foot=arrays["RFoot"], skull=arrays["Skull"])  # fmt: skip


# ------------------------------------------------------------------------------------------
# Generic message handling


def unpack_message(data: bytes | bytearray | memoryview) -> dict:
    """Decode one MessagePack map with string keys; trailing NUL padding is accepted.

    Raises:
        MalformedPacket: ``undecodable`` if the bytes are not one map with string keys.
    """
    try:
        message = msgpack.unpackb(data, raw=False, strict_map_key=True)
    except msgpack.ExtraData as extra:
        if any(extra.extra):
            raise MalformedPacket("undecodable", f"{len(extra.extra)} bytes after the map "
                                  "that are not NUL padding") from None
        message = extra.unpacked
    except Exception as exc:  # any decoder failure is the same refusal
        raise MalformedPacket("undecodable", f"not MessagePack ({type(exc).__name__}: {exc})"
                              ) from None
    if not isinstance(message, dict):
        raise MalformedPacket("undecodable", f"expected a map, got {type(message).__name__}")
    for key in message:
        if not isinstance(key, str):
            raise MalformedPacket("undecodable", f"map keys must be strings, got {key!r}")
    return message


def _number_array(message: Mapping, key: str, length: int, required: bool = True,
                  ) -> np.ndarray | None:
    """``message[key]`` as a finite float array of ``length``; None if optional and absent."""
    if key not in message:
        if required:
            raise MalformedPacket("missing_key", f"key {key!r} is missing")
        return None
    value = message[key]
    if not isinstance(value, list):
        raise MalformedPacket("type", f"{key!r} must be an array, got {type(value).__name__}")
    if len(value) != length:
        raise MalformedPacket("length", f"{key!r} must have {length} entries, got {len(value)}")
    try:
        arr = np.array(value)
    except (ValueError, TypeError):
        arr = np.array([None])
    if arr.ndim != 1 or arr.dtype.kind not in "fiub":
        raise MalformedPacket("type", f"{key!r} must hold numbers, got {value!r}")
    arr = arr.astype(float)
    if not np.all(np.isfinite(arr)):
        raise MalformedPacket("non_finite", f"{key!r} holds non-finite values: {value!r}")
    return arr


def _sensor_arrays(message: Mapping) -> dict[str, np.ndarray | None]:
    """All numeric sensor arrays, checked in one numpy conversion (the per-frame path).

    Structure (type, length) is checked key by key; the values of all keys go through one
    ``np.array`` and one finiteness test. Only when that finds a problem is each key checked
    on its own, for a message that names the key.
    """
    present: list[tuple[str, int]] = []
    flat: list = []
    out: dict[str, np.ndarray | None] = {}
    for key, length in _NUMERIC_SENSOR_KEYS:
        value = message.get(key)
        if value is None and key not in message and key not in REQUIRED_SENSOR_KEYS:
            out[key] = None
            continue
        if type(value) is not list or len(value) != length:
            _number_array(message, key, length)  # raises with the exact reason
        present.append((key, length))
        flat.extend(value)
    try:
        values = np.array(flat)
    except (ValueError, TypeError):
        values = np.array([None])
    ok = values.ndim == 1 and values.dtype.kind in "fiub" and values.size == len(flat)
    if ok:
        values = values.astype(float)
        ok = bool(np.isfinite(values).all())
    if not ok:
        for key, length in present:
            _number_array(message, key, length)  # raises for the first bad key
        raise MalformedPacket("type", "sensor arrays must hold numbers")  # not reached
    start = 0
    for key, length in present:
        out[key] = values[start:start + length]
        start += length
    return out


# ------------------------------------------------------------------------------------------
# Sensor packet (LoLA -> client)


@dataclass(frozen=True)
class LolaSensorPacket:
    """One decoded sensor packet, in naogait's units and NAOqi joint order.

    Attributes:
        frame: What the engine consumes (joint angles, IMU, FSR in N, temperature status,
            chest button).
        stiffness: Current joint stiffness 0..1, (26,).
        temperature: Motor temperature [deg C], (26,); NaN when the key is absent.
        current: Motor current [A], (26,); NaN when absent.
        battery: ``charge`` (0..1), ``status`` (bit field), ``current`` [A],
            ``temperature`` [deg C], read in ``LolaConfig.battery_layout``; NaN when absent.
        sonar: Left, right echo distance [m], (2,); NaN when absent.
        touch: The 14 touch sensors 0/1 in :data:`TOUCH_NAMES` order, (14,).
        robot_config: Body ID, body version, head ID, head version ("" when absent).
    """

    frame: SensorFrame
    stiffness: np.ndarray
    temperature: np.ndarray
    current: np.ndarray
    battery: Mapping[str, float]
    sonar: np.ndarray
    touch: np.ndarray
    robot_config: tuple[str, ...]


def sensor_packet_from_map(message: Mapping, config: LolaConfig, time: float,
                           ) -> LolaSensorPacket:
    """Convert a decoded sensor map to naogait's units and NAOqi order.

    Conversions (lola.md): accel = ``accelerometer_sign`` * raw [m/s^2] (specific force,
    +9.81 z upright); gyro z *= ``gyro_z_sign``; fsr [N] = raw * ``fsr_to_newton``
    (9.80665 N/kg for kg readings); joint arrays via ``naoqi_from_lola``.

    Args:
        message: The map from :func:`unpack_message`.
        config: Conversion settings.
        time: Time stamp for the frame [s] (the client counts packets times the period).

    Raises:
        MalformedPacket: A required key is missing, an array has the wrong length or type, or
            a value is not finite.
    """
    arrays = _sensor_arrays(message)
    robot_config: tuple[str, ...] = ("", "", "", "")
    if "RobotConfig" in message:
        value = message["RobotConfig"]
        if not isinstance(value, list) or len(value) != 4:
            raise MalformedPacket("length", f"'RobotConfig' must be 4 strings, got {value!r}")
        if not all(isinstance(v, str) for v in value):
            raise MalformedPacket("type", f"'RobotConfig' must be 4 strings, got {value!r}")
        robot_config = tuple(value)

    def joints(key: str) -> np.ndarray:
        values = arrays[key]
        return np.full(N_JOINTS, np.nan) if values is None else naoqi_from_lola(values)

    gyro = arrays["Gyroscope"].copy()
    gyro[2] *= config.gyro_z_sign
    touch = arrays["Touch"]
    frame = SensorFrame(
        time=time,
        joint_positions=joints("Position"),
        gyro=gyro,
        accel=config.accelerometer_sign * arrays["Accelerometer"],
        fsr=config.fsr_to_newton * arrays["FSR"],
        torso_angles=arrays["Angles"],
        temperature_status=joints("Status"),
        chest_button=bool(touch[CHEST_BUTTON_INDEX] > config.chest_button_threshold),
    )
    battery_raw = arrays["Battery"]
    battery_raw = np.full(4, np.nan) if battery_raw is None else battery_raw
    sonar = arrays["Sonar"]
    return LolaSensorPacket(
        frame=frame,
        stiffness=joints("Stiffness"),
        temperature=joints("Temperature"),
        current=joints("Current"),
        battery=dict(zip(config.battery_fields, battery_raw.tolist(), strict=True)),
        sonar=np.full(2, np.nan) if sonar is None else sonar,
        touch=touch,
        robot_config=robot_config,
    )


def decode_sensor_packet(data: bytes | bytearray | memoryview, config: LolaConfig,
                         time: float) -> LolaSensorPacket:
    """Decode one 896-byte LoLA sensor packet.

    Args:
        data: The packet as read from the socket.
        config: Conversion settings.
        time: Time stamp for the frame [s].

    Returns:
        The packet in naogait's units and NAOqi order.

    Raises:
        MalformedPacket: Wrong size, not one MessagePack map, missing key, wrong length or
            type, or a non-finite value (the ``reason`` attribute says which).
    """
    if len(data) != SENSOR_PACKET_SIZE:
        raise MalformedPacket("size", f"a sensor packet has {SENSOR_PACKET_SIZE} bytes, "
                              f"got {len(data)}")
    return sensor_packet_from_map(unpack_message(data), config, time)


def sensor_map(frame: SensorFrame, config: LolaConfig, *,
               stiffness: np.ndarray | None = None,
               temperature: np.ndarray | float = 35.0,
               current: np.ndarray | float = 0.0,
               battery: Mapping[str, float] | None = None,
               sonar: Sequence[float] = (5.0, 5.0),
               touch: Sequence[float] | None = None,
               robot_config: Sequence[str] = ("SIMULATEDNAOBODY0001", "6.0.0",
                                              "SIMULATEDNAOHEAD0001", "6.0.0"),
               ) -> dict:
    """Build the LoLA sensor map (raw units, LoLA order) that describes ``frame``.

    The inverse of :func:`sensor_packet_from_map`: raw accel = ``accelerometer_sign`` *
    specific force, raw FSR = N / ``fsr_to_newton``, ``Status`` as integers.

    Args:
        frame: Readings in naogait's units and NAOqi order.
        config: Conversion settings.
        stiffness: Current stiffness per joint in NAOqi order, (26,) (default all 0).
        temperature: Motor temperatures [deg C], scalar or (26,).
        current: Motor currents [A], scalar or (26,).
        battery: ``charge``, ``status``, ``current``, ``temperature`` (default: full, not
            charging, -1 A, 30 deg C).
        sonar: Left, right echo distance [m].
        touch: The 14 touch values (default: all 0 but the chest button from ``frame``).
        robot_config: Body ID, body version, head ID, head version.

    Returns:
        A map for :func:`pack_sensor_map`.
    """

    def joints(values: np.ndarray | float) -> list[float]:
        full = np.broadcast_to(np.asarray(values, dtype=float), (N_JOINTS,))
        return lola_from_naoqi(full).tolist()

    battery = battery or {"charge": 1.0, "status": 0.0, "current": -1.0, "temperature": 30.0}
    if touch is None:
        touch = np.zeros(14)
        touch[CHEST_BUTTON_INDEX] = 1.0 if frame.chest_button else 0.0
    gyro = frame.gyro.copy()
    gyro[2] *= config.gyro_z_sign
    status = lola_from_naoqi(np.nan_to_num(frame.temperature_status))
    return {
        "Position": joints(frame.joint_positions),
        "Stiffness": joints(np.zeros(N_JOINTS) if stiffness is None else stiffness),
        "Temperature": joints(temperature),
        "Current": joints(current),
        "Status": status.round().astype(int).tolist(),
        "Accelerometer": (config.accelerometer_sign * frame.accel).tolist(),
        "Gyroscope": gyro.tolist(),
        "Angles": frame.torso_angles.tolist(),
        "FSR": (frame.fsr / config.fsr_to_newton).tolist(),
        "Touch": [float(t) for t in touch],
        "Sonar": [float(s) for s in sonar],
        "Battery": [float(battery[name]) for name in config.battery_fields],
        "RobotConfig": [str(s) for s in robot_config],
    }


def pack_sensor_map(message: Mapping) -> bytes:
    """Encode a sensor map as one 896-byte packet (floats as float32, NUL padding).

    Raises:
        InvalidInput: The map does not fit in 896 bytes.
    """
    data = msgpack.packb(dict(message), use_single_float=True)
    if len(data) > SENSOR_PACKET_SIZE:
        raise InvalidInput(f"sensor map encodes to {len(data)} bytes, more than the "
                           f"{SENSOR_PACKET_SIZE} of a LoLA packet")
    return data + bytes(SENSOR_PACKET_SIZE - len(data))


# ------------------------------------------------------------------------------------------
# Actuator packet (client -> LoLA)


def actuator_map(command: JointCommand, leds: LedFrame, config: LolaConfig) -> dict:
    """The LoLA actuator map for ``command`` and ``leds`` (lola.md's key order).

    ``Position`` and ``Stiffness`` are ``lola_from_naoqi`` of the command (RHipYawPitch
    dropped). The caller guarantees finite values (the client's last guard does).
    """
    message = {"Position": lola_from_naoqi(command.positions).tolist(),
               "Stiffness": lola_from_naoqi(command.stiffness).tolist()}
    message.update({key: values.tolist() for key, values in leds.lola_arrays().items()})
    if config.send_sonar:
        message["Sonar"] = [bool(v) for v in config.sonar_enabled]
    return message


def encode_actuator_packet(command: JointCommand, leds: LedFrame, config: LolaConfig) -> bytes:
    """Encode one actuator packet (floats as float32; at most 1000 bytes).

    Raises:
        InvalidInput: The command holds a non-finite value (nothing is ever sent then).
    """
    if not command.is_finite():
        raise InvalidInput("actuator command must be finite, got positions "
                           f"{command.positions!r}, stiffness {command.stiffness!r}")
    return msgpack.packb(actuator_map(command, leds, config), use_single_float=True)


@dataclass(frozen=True)
class LolaActuatorPacket:
    """A decoded actuator map (what LoLA, or the simulated peer, receives).

    Attributes:
        command: Targets and stiffness in NAOqi order (RHipYawPitch copied from the left).
        leds: The LEDs, or None when the map carries no LED keys.
        sonar: Left, right sonar enable, or None when absent.
    """

    command: JointCommand
    leds: LedFrame | None
    sonar: tuple[bool, bool] | None


def actuator_packet_from_map(message: Mapping) -> LolaActuatorPacket:
    """Validate and convert an actuator map (as LoLA would read it).

    ``Position`` and ``Stiffness`` are required; the LED keys come all together or not at
    all; ``Sonar`` is optional; no other key is allowed. Stiffness must lie in [0, 1].

    Raises:
        MalformedPacket: Unknown or missing key, wrong length or type, a non-finite value or
            a stiffness outside [0, 1].
    """
    unknown = sorted(set(message) - set(ACTUATOR_KEY_LENGTHS))
    if unknown:
        raise MalformedPacket("missing_key", f"unknown actuator keys {unknown}")
    positions = _number_array(message, "Position", N_LOLA_JOINTS)
    stiffness = _number_array(message, "Stiffness", N_LOLA_JOINTS)
    if np.any(stiffness < 0.0) or np.any(stiffness > 1.0):
        raise MalformedPacket("type", f"'Stiffness' must be in [0, 1], got {stiffness!r}")
    led_keys = [k for k in ACTUATOR_KEY_LENGTHS if k not in ("Position", "Stiffness", "Sonar")]
    present = [k for k in led_keys if k in message]
    leds = None
    if present:
        arrays = {k: _number_array(message, k, ACTUATOR_KEY_LENGTHS[k]) for k in led_keys}
        leds = LedFrame.from_lola_arrays(arrays)
    sonar = None
    if "Sonar" in message:
        value = message["Sonar"]
        if not isinstance(value, list) or len(value) != 2:
            raise MalformedPacket("length", f"'Sonar' must be 2 booleans, got {value!r}")
        sonar = (bool(value[0]), bool(value[1]))
    command = JointCommand(positions=naoqi_from_lola(positions),
                           stiffness=naoqi_from_lola(stiffness))
    return LolaActuatorPacket(command=command, leds=leds, sonar=sonar)


def decode_actuator_packet(data: bytes | bytearray | memoryview) -> LolaActuatorPacket:
    """Decode one actuator packet (see :func:`actuator_packet_from_map`).

    Raises:
        MalformedPacket: Not one map, or a map that LoLA would refuse.
    """
    return actuator_packet_from_map(unpack_message(data))
