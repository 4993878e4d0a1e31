"""Supervision of the balance feedback: loop mode, sensor dropouts, falls, the safe crouch.

The walk engine runs its balance controllers (thesis chapter 5) only while the sensors can be
trusted. :class:`BalanceSupervisor` decides, once per cycle and after the attitude estimator,
in which :class:`LoopMode` the engine is:

- ``OPEN_LOOP``: no sensor frame has arrived since the last reset (or the configuration says
  open loop): the engine is the open-loop gait of chapter 4, exactly.
- ``CALIBRATING``: frames arrive, the gyro offset is not known yet (the estimator calibrates
  it from ``calibration_duration`` of still standing, thesis 5.2). Walking is held back; the
  controllers are off. After ``calibration_timeout`` a ``"calibration_timeout"`` event reports
  it; by default the engine keeps standing and waiting (``calibration_timeout_action``
  ``"wait"``), or it walks in ``SENSORS_LOST`` (open loop) with ``"open_loop"``.
- ``CLOSED_LOOP``: the controllers run. A single missing reading holds the last estimate
  (the estimator's own behaviour, thesis 5.2); the controllers keep using it.
- ``SENSORS_LOST``: the estimator reported ``sensors_lost`` (repeated dropouts): the
  controllers are off and the gait runs open loop. The loop closes again after
  ``recovery_time`` of uninterrupted good readings.
- ``FALLEN``: the estimated torso tilt stayed beyond ``fall_tilt`` for ``fall_confirm_cycles``
  cycles. Latched until the engine is reset: the engine ramps to :data:`CROUCH_POSTURE` at
  ``crouch_stiffness`` and reports ``"fallen"`` in its joint command.

Torso tilt from the estimate: ``R_ground_torso = Ry(pitch) Rx(roll) R_sole_torso`` (support-sole
tilt from the estimator, ``R_sole_torso`` from forward kinematics of the measured joints); the
tilt is the angle between its z axis and the vertical, ``acos(R_ground_torso[2, 2])``.
"""

from __future__ import annotations

import enum
import math
from collections.abc import Mapping
from dataclasses import dataclass, field

from naogait.balance.attitude import AttitudeEstimate
from naogait.errors import InvalidInput
from naogait.model.postures import CROUCH_POSTURE


class LoopMode(enum.Enum):
    """What the balance feedback is doing (see the module docstring)."""

    OPEN_LOOP = "open_loop"
    CALIBRATING = "calibrating"
    CLOSED_LOOP = "closed_loop"
    SENSORS_LOST = "sensors_lost"
    FALLEN = "fallen"

    @property
    def closed(self) -> bool:
        """True when the balance controllers run."""
        return self is _CLOSED_LOOP


# The members as module globals: a global read is cheaper than the enum class's attribute.
_OPEN_LOOP, _CALIBRATING, _CLOSED_LOOP = (LoopMode.OPEN_LOOP, LoopMode.CALIBRATING,
                                          LoopMode.CLOSED_LOOP)
_SENSORS_LOST, _FALLEN = LoopMode.SENSORS_LOST, LoopMode.FALLEN


@dataclass(frozen=True)
class SafetyConfig:
    """Tunables of the supervision: calibration wait, dropouts, fall detection, crouch.

    Attributes:
        calibration_timeout: Longest wait for the gyro calibration after the first frame [s];
            5 s: the calibration needs 1 s of still standing (``AttitudeConfig``) after the
            servos have settled into the stance (about 0.5 s in simulation); a robot that is
            not still after 5 s is reported.
        calibration_timeout_action: What follows the timeout: ``"wait"`` (default: keep
            standing, walking held, until the robot is still; the event says why it does not
            walk) or ``"open_loop"`` (walk without the balance feedback). The simulated
            robot before the plant identification (today's ``worn`` preset) fell in every
            open-loop walk, and a robot that keeps rocking is not one to start walking blind,
            hence the default.
        recovery_time: Uninterrupted good readings needed to close the loop again after
            ``sensors_lost`` [s]; 1 s, the estimator's dropout window, so the dropout rate
            that opened the loop has left the window.
        fall_tilt: Estimated torso tilt from the vertical beyond which the robot has fallen
            [rad]; 45 deg. A standing NAO's CoM is 0.26 m high and its support polygon
            reaches at most 0.10 m from the ankle, so past atan(0.10 / 0.26) = 21 deg of
            whole-body tilt nothing brings it back; 45 deg leaves room for the torso's own
            play and estimation errors and still acts well before the simulator's 60 deg.
        fall_confirm_cycles: Consecutive cycles beyond ``fall_tilt`` before the fall is
            declared [-]; 3 (30 ms at 10 ms) rejects a single bad estimate, short against the
            0.3-0.5 s a fall from 45 deg to the ground takes.
        crouch_duration: Time of the ramp from the last command to the crouch [s]; 0.3 s:
            fast enough to be crouched before the ground contact of a fall from 45 deg, slow
            enough not to jerk the joints at full torque.
        crouch_stiffness_legs: Leg stiffness in the crouch [0..1]; 0.2: enough torque
            (0.2 x 5 N m) to move the light legs of a falling robot, soft enough to let the
            gears yield at the impact (NAOqi's fall manager lowers stiffness for the same
            reason).
        crouch_stiffness_upper_body: Head and arm stiffness in the crouch [0..1]; 0.1.
    """

    calibration_timeout: float = 5.0
    calibration_timeout_action: str = "wait"
    recovery_time: float = 1.0
    fall_tilt: float = math.radians(45.0)
    fall_confirm_cycles: int = 3
    crouch_duration: float = 0.3
    crouch_stiffness_legs: float = 0.2
    crouch_stiffness_upper_body: float = 0.1
    crouch_posture: Mapping[str, float] = field(default_factory=lambda: CROUCH_POSTURE)

    def __deepcopy__(self, memo: dict) -> SafetyConfig:
        """The configuration itself (immutable; its posture is a read-only mapping).

        ``copy.deepcopy`` cannot copy a read-only mapping; an immutable value needs no copy.
        """
        return self

    def __post_init__(self) -> None:
        if self.calibration_timeout_action not in ("wait", "open_loop"):
            raise InvalidInput(f"SafetyConfig.calibration_timeout_action must be 'wait' or "
                               f"'open_loop', got {self.calibration_timeout_action!r}")
        for name in ("calibration_timeout", "recovery_time", "crouch_duration"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0.0):
                raise InvalidInput(f"SafetyConfig.{name} must be a positive number [s], "
                                   f"got {value!r}")  # fmt: skip
        if not (isinstance(self.fall_tilt, (int, float))
                and 0.0 < self.fall_tilt < math.pi):  # fmt: skip
            raise InvalidInput(f"SafetyConfig.fall_tilt must be in (0, pi) [rad], "
                               f"got {self.fall_tilt!r}")  # fmt: skip
        n = self.fall_confirm_cycles
        if isinstance(n, bool) or not isinstance(n, int) or n < 1:
            raise InvalidInput(f"SafetyConfig.fall_confirm_cycles must be a positive integer, "
                               f"got {n!r}")  # fmt: skip
        for name in ("crouch_stiffness_legs", "crouch_stiffness_upper_body"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and 0.0 <= value <= 1.0):
                raise InvalidInput(f"SafetyConfig.{name} must be in [0, 1], got {value!r}")
        for joint, value in self.crouch_posture.items():
            if not (isinstance(value, (int, float)) and math.isfinite(value)):
                raise InvalidInput(f"SafetyConfig.crouch_posture[{joint!r}] must be a finite "
                                   f"angle [rad], got {value!r}")  # fmt: skip


@dataclass(frozen=True)
class SupervisorEvent:
    """A change of loop mode.

    Attributes:
        time: Engine time of the cycle [s].
        kind: ``"closed_loop"``, ``"calibrating"``, ``"calibration_timeout"``,
            ``"sensors_lost"``, ``"sensors_recovered"`` or ``"fallen"``.
        detail: Human-readable detail.
    """

    time: float
    kind: str
    detail: str = ""


def torso_tilt(roll: float, pitch: float, torso_in_support: object) -> float:
    """Angle between the torso's z axis and the vertical [rad] (module docstring).

    Args:
        roll: Support-sole roll [rad] (estimator).
        pitch: Support-sole pitch [rad].
        torso_in_support: ``R_sole_torso`` as a 3x3 nested sequence or array.
    """
    r = torso_in_support
    r = r.tolist() if hasattr(r, "tolist") else r  # an array's rows as floats
    # Row 2 of Ry(pitch) Rx(roll), dotted with column 2 of R_sole_torso.
    a0 = -math.sin(pitch)
    a1 = math.cos(pitch) * math.sin(roll)
    a2 = math.cos(pitch) * math.cos(roll)
    zz = a0 * float(r[0][2]) + a1 * float(r[1][2]) + a2 * float(r[2][2])
    return math.acos(max(-1.0, min(1.0, zz)))  # update_from_vertical's tilt, from the same zz


class BalanceSupervisor:
    """The loop-mode state machine of the module docstring.

    The caller updates it in the cycles in which it reads sensors (from the first frame on,
    never with ``WalkConfig.open_loop``); until then the mode stays ``OPEN_LOOP``.

    Args:
        period: Control period [s].
        config: Tunables.

    Raises:
        InvalidInput: non-positive period.
    """

    def __init__(self, period: float, config: SafetyConfig | None = None) -> None:
        if not (isinstance(period, (int, float)) and math.isfinite(period) and period > 0.0):
            raise InvalidInput(f"period must be a positive finite number [s], got {period!r}")
        self.period = float(period)
        self.config = config or SafetyConfig()
        self._recovery_cycles = max(1, round(self.config.recovery_time / self.period))
        self._timeout_cycles = max(1, round(self.config.calibration_timeout / self.period))
        self.reset()

    def reset(self) -> None:
        """Back to ``OPEN_LOOP`` until the next frame; forget the events."""
        self.mode = LoopMode.OPEN_LOOP
        self.events: list[SupervisorEvent] = []
        self.tilt = math.nan
        self._waited = 0
        self._good = 0
        self._beyond = 0
        self._timed_out = False

    def _switch(self, mode: LoopMode, time: float, kind: str, detail: str = "") -> None:
        if mode is not self.mode:
            self.mode = mode
            self.events.append(SupervisorEvent(time, kind, detail))

    def update(self, time: float, est: AttitudeEstimate, torso_in_support: object) -> LoopMode:
        """One cycle: the new mode from the estimate.

        Args:
            time: Engine time [s].
            est: This cycle's :class:`~naogait.balance.attitude.AttitudeEstimate`.
            torso_in_support: ``R_sole_torso`` from FK of the measured joints, 3x3 (rows).

        Returns:
            The mode for this cycle.
        """
        if self.mode is _FALLEN:
            return self.mode
        tilt = math.nan
        if est.initialised and not est.sensors_lost:
            tilt = torso_tilt(est.roll, est.pitch, torso_in_support)
        return self._update(time, est, tilt)

    def update_from_vertical(self, time: float, est: AttitudeEstimate,
                             vertical_z: float) -> LoopMode:
        """:meth:`update` given the z component of the vertical in the torso frame.

        ``vertical_z`` is ``R_ground_torso[2, 2]``, the torso tilt's cosine (module
        docstring; :func:`~naogait.balance.attitude_filters.vertical_in_torso`, which the
        engine's attitude stage computes once per cycle).
        """
        mode = self.mode
        if mode is _FALLEN:
            return mode
        tilt = math.acos(max(-1.0, min(1.0, vertical_z)))
        if mode is not _CLOSED_LOOP or est.sensors_lost or not est.initialised:
            return self._update(time, est, tilt)
        # The usual cycle, _update's closed-loop path: the fall check, the good readings.
        self.tilt = tilt
        c = self.config
        self._beyond = self._beyond + 1 if tilt > c.fall_tilt else 0
        if self._beyond >= c.fall_confirm_cycles:
            self._switch(_FALLEN, time, "fallen",
                         f"estimated torso tilt {math.degrees(tilt):.0f} deg")
            return self.mode
        self._good = 0 if est.held else self._good + 1
        return mode

    def _update(self, time: float, est: AttitudeEstimate, tilt: float) -> LoopMode:
        """:meth:`update` with the torso tilt [rad] of this cycle's estimate, not fallen."""
        c = self.config
        if est.initialised and not est.sensors_lost:
            self.tilt = tilt
            self._beyond = self._beyond + 1 if self.tilt > c.fall_tilt else 0
            if self._beyond >= c.fall_confirm_cycles:
                self._switch(_FALLEN, time, "fallen",
                             f"estimated torso tilt {math.degrees(self.tilt):.0f} deg")
                return self.mode
        good = not est.held and not est.sensors_lost
        self._good = self._good + 1 if good else 0
        if self.mode is _OPEN_LOOP:
            if est.calibrated:
                self._switch(_CLOSED_LOOP, time, "closed_loop", "calibration known")
            else:
                self._switch(_CALIBRATING, time, "calibrating", "first sensor frame")
        if self.mode is _CALIBRATING:
            self._waited += 1
            if est.calibrated:
                self._switch(_CLOSED_LOOP, time, "closed_loop", "gyro calibrated")
            elif self._waited >= self._timeout_cycles and not self._timed_out:
                self._timed_out = True
                if c.calibration_timeout_action == "open_loop":
                    self._switch(_SENSORS_LOST, time, "calibration_timeout",
                                 f"no still standing for {c.calibration_timeout:.1f} s: "
                                 f"open loop")  # fmt: skip
                    return self.mode
                self.events.append(SupervisorEvent(
                    time, "calibration_timeout",
                    f"no still standing for {c.calibration_timeout:.1f} s: standing until the "
                    f"robot is still"))  # fmt: skip
        if self.mode is _CLOSED_LOOP and est.sensors_lost:
            frozen = " (IMU frozen)" if est.imu_frozen else ""
            self._switch(_SENSORS_LOST, time, "sensors_lost",
                         f"{est.consecutive_dropouts} consecutive dropouts{frozen}, "
                         f"{est.total_dropouts} in total: open loop")
        elif self.mode is _SENSORS_LOST and est.calibrated \
                and self._good >= self._recovery_cycles:
            self._switch(_CLOSED_LOOP, time, "sensors_recovered",
                         f"{c.recovery_time:.1f} s of good readings")
        return self.mode
