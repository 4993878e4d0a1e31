"""Settings of the NAO V6 LoLA backend: transport, unit conversions, watchdog, safety, LEDs.

Every number the client uses lives in :class:`LolaConfig` with its unit and its reason.
Facts about LoLA are from ``shared/nao/lola.md`` (socket, 12 ms cycle, 896-byte packets, key
names, sign and unit notes); servo facts from ``shared/nao/servos.md``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from naogait.errors import InvalidInput
from naogait.model.postures import UPPER_BODY_STIFFNESS
from naogait.physics import STANDARD_GRAVITY

#: FSR reading unit -> factor to newtons. LoLA's FSR values are kilograms in B-Human's code
#: and in NAOqi's ALMemory keys (the better-supported reading); nao_lola's comment says N.
FSR_UNIT_TO_NEWTON: dict[str, float] = {"kg": STANDARD_GRAVITY, "N": 1.0}

#: The two battery layouts teams use (lola.md): B-Human, HULKs and Nao Devils read
#: ``[charge, status, current, temperature]``; nao_lola and nidhogg read
#: ``[charge, current, status, temperature]``.
BATTERY_LAYOUTS: dict[str, tuple[str, str, str, str]] = {
    "charge_status_current_temperature": ("charge", "status", "current", "temperature"),
    "charge_current_status_temperature": ("charge", "current", "status", "temperature"),
}

RGB = tuple[float, float, float]


@dataclass(frozen=True)
class LedScheme:
    """Colours that show the client's state on the chest, eyes and feet (R, G, B in 0..1).

    The ears show progress: the fraction of the ring lit follows a ramp (start, stop) and the
    whole ring is lit while the engine runs; they are dark in a fault.
    """

    standing: RGB = (0.0, 1.0, 0.0)  # green: powered and standing (also while ramping)
    walking: RGB = (0.0, 0.3, 1.0)  # blue: the engine is stepping
    fallen: RGB = (1.0, 0.4, 0.0)  # orange: a fall was detected; safe crouch
    error: RGB = (1.0, 0.0, 0.0)  # red: missed frames, bad packets or hot joints; safe crouch
    ear_intensity: float = 1.0  # [-] brightness of a lit ear segment

    def colour(self, state: str) -> RGB:
        """RGB of one of ``"standing"``, ``"walking"``, ``"fallen"``, ``"error"``."""
        if state not in ("standing", "walking", "fallen", "error"):
            raise InvalidInput(
                f"state must be standing, walking, fallen or error, got {state!r}")
        return getattr(self, state)


@dataclass(frozen=True)
class LolaConfig:
    """Every setting of the LoLA client, with its unit and reason.

    Override with ``dataclasses.replace(LolaConfig(), ...)``. Construction validates values
    and raises :class:`~naogait.errors.InvalidInput` naming the field.
    """

    # --- transport --------------------------------------------------------------------
    socket_path: str = "/tmp/robocup"  # LoLA's Unix stream socket on the NAO V6 (lola.md)
    period: float = 0.012  # [s] LoLA sends one sensor packet about every 12 ms (lola.md)
    connect_timeout: float = 5.0  # [s] keep retrying connect(): sim-lola may still start
    first_packet_timeout: float = 10.0  # [s] wait for LoLA's first (valid) packet; sim-lola
    #                                     lets its robot settle before it sends one
    silence_timeout: float = 1.0  # [s] no packet for 83 cycles: LoLA is gone, the run ends
    assembly_timeout: float = 0.002  # [s] longest pause inside one packet; packets are 12 ms
    #                                  apart, so a longer pause ends a (short) packet
    late_packet_factor: float = 1.1  # [-] a gap over 1.1 x period is a late packet (Nao Devils)
    reconnect_timeout: float = 2.0  # [s] after LoLA left (closed, reset or silent): how long
    #                                 to retry connecting and wait for a packet; a LoLA back
    #                                 within it gets the robot crouched from its measured pose
    #                                 and released (lola_client); 0: do not reconnect
    repeat_window: int = 8  # [packets] a packet equal, byte for byte, to one of the last 8 is
    #                         counted as a repeat (noisy IMU and FSR never repeat 896 bytes)

    # --- unit and sign conversions (one named setting each; lola.md "Sign and unit notes") --
    accelerometer_sign: float = -1.0  # [-] LoLA's raw vector points like gravity (-9.81 z
    #                                   upright); B-Human and HULKs negate it to specific force
    gyro_z_sign: float = 1.0  # [-] V6 convention; code ported from V5 flips z (nao_lola)
    fsr_unit: str = "kg"  # unit of LoLA's FSR values, converted to N (B-Human, ALMemory)
    battery_layout: str = "charge_status_current_temperature"  # B-Human, HULKs, Nao Devils

    # --- deadline watchdog --------------------------------------------------------------
    answer_deadline: float = 0.008  # [s] after a packet arrives: the 12 ms cycle minus the
    #                                 4 ms Nao Devils keep before the next packet is due
    max_stale_frames: int = 5  # [frames] consecutive frames without a fresh engine command
    #                            (late, malformed packet, engine error) before the safe
    #                            crouch: 60 ms, beyond the 40 ms sensorimotor lag (thesis 3.4.1)
    gil_switch_interval: float = 0.0005  # [s] Python thread switch interval during the loop,
    #                                      so the watchdog wakes on time while the engine runs

    # --- start, stop and the safe crouch ------------------------------------------------
    ramp_up_duration: float = 1.0  # [s] stiffness from the measured value and the pose from
    #                                the one that holds the robot where it stands to the
    #                                engine's (servos.md: ramp gently; lola_safety)
    max_start_step: float = 0.1  # [rad] largest first target step of a joint that is already
    #                              stiff at the start (see lola_safety): a few degrees, what
    #                              the servo's sag under the NAO's weight amounts to
    stop_walk_timeout: float = 3.0  # [s] longest wait for the engine to stand before crouching
    crouch_duration: float = 1.5  # [s] stand pose to crouch at the engine's stiffness on stop
    release_duration: float = 0.5  # [s] stiffness ramp to 0 in the crouch at the end of a stop
    safe_crouch_duration: float = 0.5  # [s] last command to crouch in a fault (fast, not a jump)
    safe_stiffness: float = UPPER_BODY_STIFFNESS  # [-] low stiffness of the safe crouch:
    #                                               compliant, but enough to fold into the
    #                                               crouch (the thesis' arm stiffness, 3.4.2)
    fall_tilt: float = 0.7  # [rad] torso tilt (40 deg) taken as a fall: four times the ~10 deg
    #                         play of a standing NAO (thesis 3.4.2), far beyond walking sway
    fall_confirm_frames: int = 2  # [frames] consecutive tilted frames before a fall is declared
    temperature_status_limit: int = 2  # [-] status >= 2 "very hot, stiffness reduced" (lola.md)
    chest_button_threshold: float = 0.5  # [-] LoLA's touch values are 0/1 floats

    # --- actuator packet ----------------------------------------------------------------
    send_sonar: bool = True  # send the optional ``Sonar`` key (HULKs, nao_lola, nidhogg do)
    sonar_enabled: tuple[bool, bool] = (True, True)  # left, right (HULKs' default)
    leds: LedScheme = field(default_factory=LedScheme)

    def __post_init__(self) -> None:
        positive = ("period", "connect_timeout", "first_packet_timeout", "silence_timeout",
                    "assembly_timeout", "answer_deadline", "gil_switch_interval",
                    "ramp_up_duration", "max_start_step",
                    "stop_walk_timeout", "crouch_duration", "release_duration",
                    "safe_crouch_duration", "fall_tilt")  # fmt: skip
        for name in positive:
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
                raise InvalidInput(f"LolaConfig.{name} must be a finite number > 0, got {value!r}")
        for name in ("accelerometer_sign", "gyro_z_sign"):
            if getattr(self, name) not in (1.0, -1.0):
                raise InvalidInput(
                    f"LolaConfig.{name} must be +1.0 or -1.0, got {getattr(self, name)!r}")
        if self.fsr_unit not in FSR_UNIT_TO_NEWTON:
            raise InvalidInput(
                f"LolaConfig.fsr_unit must be one of {sorted(FSR_UNIT_TO_NEWTON)}, "
                f"got {self.fsr_unit!r}")
        if self.battery_layout not in BATTERY_LAYOUTS:
            raise InvalidInput(
                f"LolaConfig.battery_layout must be one of {sorted(BATTERY_LAYOUTS)}, "
                f"got {self.battery_layout!r}")
        if not (math.isfinite(self.reconnect_timeout) and self.reconnect_timeout >= 0.0):
            raise InvalidInput("LolaConfig.reconnect_timeout must be a finite number >= 0, "
                               f"got {self.reconnect_timeout!r}")
        for name in ("max_stale_frames", "fall_confirm_frames", "temperature_status_limit",
                     "repeat_window"):
            value = getattr(self, name)
            if not (isinstance(value, int) and value >= 1):
                raise InvalidInput(f"LolaConfig.{name} must be an integer >= 1, got {value!r}")
        if not 0.0 <= self.safe_stiffness <= 1.0:
            raise InvalidInput(
                f"LolaConfig.safe_stiffness must be in [0, 1], got {self.safe_stiffness!r}")
        if not self.late_packet_factor >= 1.0:
            raise InvalidInput("LolaConfig.late_packet_factor must be >= 1, "
                               f"got {self.late_packet_factor!r}")

    @property
    def fsr_to_newton(self) -> float:
        """Factor from LoLA's FSR reading to newtons [N per unit]."""
        return FSR_UNIT_TO_NEWTON[self.fsr_unit]

    @property
    def battery_fields(self) -> tuple[str, str, str, str]:
        """Names of the four ``Battery`` entries in the configured layout."""
        return BATTERY_LAYOUTS[self.battery_layout]
