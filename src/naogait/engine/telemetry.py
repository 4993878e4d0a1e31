"""Telemetry of the walk engine: a frozen record of each control cycle, and its stage.

The ``telemetry`` stage runs last and gathers the cycle's fields into a
:class:`WalkTelemetry` (``WalkEngine.telemetry``). The sole poses of the support and of the
landing target are world matrices computed once per step, shared (read-only) by the records
of the step's cycles.

A record of the stage keeps its vectors (the CoM, the ZMPs, the odometries, the balance
vectors) as one tuple of floats and the swing sole as the support matrix and the swing pose
(a read-only matrix as it is, the standing one; a copy of any other, the running step's
matrix the swing stage writes again each cycle); each such field is built on its first read
(read-only views of one array made from the tuple: a :class:`_VectorField` on the class for
the vectors, :meth:`WalkTelemetry.__getattr__` for the soles) and kept. The floats are taken
at the cycle: a record stays as it was after later cycles.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from naogait.balance.supervisor import LoopMode
from naogait.engine.stage import Stage
from naogait.model.ik import IKStatus
from naogait.physics import GRAVITY
from naogait.walk.path import PathProgress

__all__ = ["TelemetryStage", "WalkTelemetry"]


def _readonly(arr: np.ndarray) -> np.ndarray:
    arr.setflags(write=False)
    return arr


def _constant(*values: float) -> np.ndarray:
    return _readonly(np.array(values, dtype=float))


#: The vector fields a record of the stage builds on first read: name -> slice of its floats.
_VECTOR_FIELDS: dict[str, slice] = {
    "com": slice(0, 3), "com_velocity": slice(3, 5), "com_acceleration": slice(5, 7),
    "zmp_mpc": slice(7, 9), "zmp_ref": slice(9, 11), "odometry": slice(11, 14),
    "measured_odometry": slice(14, 17), "sole_tilt": slice(17, 19),
    "sole_tilt_rate": slice(19, 21), "am_shift": slice(21, 23), "step_offset": slice(23, 25),
    "capture_error": slice(25, 27),
}  # fmt: skip
#: Where :meth:`WalkTelemetry.references` reads the CoM and ZMP references.
_COM, _ZMP_REF = _VECTOR_FIELDS["com"], _VECTOR_FIELDS["zmp_ref"]
#: ``mode`` and ``closed_loop`` of a record by the loop mode's value (a string: an enum
#: member's own hash is a Python call, 0.5 us a cycle).
_MODES: dict[str, tuple[str, bool]] = {mode.value: (mode.value, mode.closed)
                                       for mode in LoopMode}  # fmt: skip

#: The fields of a record without sensing that keep their defaults (shared, read-only).
_OPEN_LOOP_DEFAULTS: dict[str, Any] = {
    "mode": "open_loop", "closed_loop": False, "calibrated": False,
    "sole_tilt": _constant(math.nan, math.nan), "sole_tilt_rate": _constant(math.nan, math.nan),
    "torso_tilt": math.nan, "sensor_held": False, "am_shift": _constant(0.0, 0.0),
    "am_bounded": (False, False), "exchange_delayed": False, "step_delay": 0.0,
    "predicted_exchange": math.nan, "step_offset": _constant(0.0, 0.0),
    "capture_error": _constant(math.nan, math.nan), "step_shortfall": 0.0,
    "heading_error": 0.0, "heading_correction": 0.0,
}  # fmt: skip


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
        step_offset: The step adjustment's displacement of the landing point, support-sole
            frame ``(x, y)`` [m], (2,); zeros when it did not run.
        capture_error: Estimated less planned capture point ``(x, y)`` [m], support-sole
            frame, (2,); NaN when the step adjustment did not run.
        step_shortfall: How far the capture point is beyond what the running step reaches
            [m] (:class:`~naogait.balance.step_adjustment.AdjustmentDecision`); 0 when the
            step adjustment did not run.
        heading_error: Gyro heading less the plan's [rad] (:mod:`naogait.balance.heading`);
            0 while standing or with the heading hold off.
        heading_correction: Turn rate the heading hold adds to the footstep command [rad/s].
        path: The last walk to a pose (:meth:`WalkEngine.walk_to`): status and distance to
            go; ``None`` before the first.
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
    step_offset: np.ndarray = field(default_factory=lambda: np.zeros(2))
    capture_error: np.ndarray = field(default_factory=lambda: np.full(2, np.nan))
    step_shortfall: float = 0.0
    measured_odometry: np.ndarray = field(default_factory=lambda: np.full(3, np.nan))
    heading_error: float = 0.0
    heading_correction: float = 0.0
    path: PathProgress | None = None

    def references(self) -> tuple[float, float, float, float, float]:
        """The CoM reference (x, y, z) and the ZMP reference (x, y) [m] as five floats.

        The values of ``com`` and ``zmp_ref``, read from the stage's floats where the record
        has them, so that a backend logging them each cycle does not build the vectors.
        """
        floats = self.__dict__.get("_floats")
        if floats is None:
            return (*self.com.tolist(), *self.zmp_ref.tolist())  # type: ignore[return-value]
        x, y, z = floats[_COM]
        zx, zy = floats[_ZMP_REF]
        return float(x), float(y), float(z), float(zx), float(zy)

    def support_sole_pose(self) -> tuple[float, float, float]:
        """The planned support sole's pose on the ground ``(x, y, yaw)`` [m, m, rad].

        From the support sole's 4x4 (``left_sole`` or ``right_sole`` by ``support``): its
        position's x and y and the heading of its x axis.
        """
        soles = self.__dict__.get("_soles")
        if soles is not None and soles[2] == self.support:
            m = soles[0]
        else:
            m = self.left_sole if self.support == "left" else self.right_sole
        return float(m[0, 3]), float(m[1, 3]), math.atan2(float(m[1, 0]), float(m[0, 0]))

    def __getattr__(self, name: str) -> Any:
        """A sole field of a record of :class:`TelemetryStage`, on its first read.

        Called only for a name the instance does not hold (the vectors: :class:`_VectorField`).
        The stage leaves out the soles (kept as ``_soles``: the support matrix, the swing pose
        in the support frame, a copy unless it is read-only, and the support side): the swing
        sole becomes ``support @ swing_in_support``; both are kept once built.
        """
        state = self.__dict__
        if name in ("left_sole", "right_sole") and "_soles" in state:
            support, swing_in_support, side = state["_soles"]
            swing = _readonly(support @ swing_in_support)
            state["left_sole"], state["right_sole"] = ((support, swing) if side == "left"
                                                       else (swing, support))  # fmt: skip
            return state[name]
        raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")


class _VectorField:
    """A vector field of :class:`WalkTelemetry` as a record of the stage builds it on first read.

    The stage leaves out the fields of :data:`_VECTOR_FIELDS` (kept as the floats
    ``_floats``): on its first read a vector becomes a read-only view of one array of the
    floats, stored in the instance (whose value then shadows this non-data descriptor, as
    it does for a record built by ``__init__``). A descriptor on the class, not
    ``__getattr__``: a field read every cycle (the backends' logs read ``com`` and
    ``zmp_ref``) skips the failed lookup and its ``AttributeError``.
    """

    __slots__ = ("_name", "_part")

    def __init__(self, name: str) -> None:
        self._name = name
        self._part = _VECTOR_FIELDS[name]

    def __get__(self, record: WalkTelemetry | None, owner: type | None = None) -> Any:
        if record is None:
            return self
        state = record.__dict__
        vector = state.get("_vector")
        if vector is None:
            floats = state.get("_floats")
            if floats is None:
                raise AttributeError(f"{type(record).__name__!r} object has no attribute "
                                     f"{self._name!r}")  # fmt: skip
            vector = state["_vector"] = _readonly(np.array(floats, dtype=float))
        value = state[self._name] = vector[self._part]
        return value


# after the dataclass is made (its fields and __init__ are unchanged): none of these fields
# has a class attribute (no default, or a default factory)
for _name in _VECTOR_FIELDS:
    assert not hasattr(WalkTelemetry, _name), _name
    setattr(WalkTelemetry, _name, _VectorField(_name))


class TelemetryStage(Stage):
    """Gathers the cycle into a :class:`WalkTelemetry` (``telemetry``).

    Without sensing (every frame ``None`` so far, or ``open_loop``) the balance fields keep
    their defaults.

    The record is built from plain floats: its vectors and the swing sole are built when
    they are first read (module docstring), and the frozen record gets its dict at once
    (:func:`_telemetry`) instead of the generated ``__init__``'s one ``object.__setattr__``
    per field.

    Args:
        period: Control period [s].
        com_height: CoM height of the gait [m].
    """

    name = "telemetry"
    requires = ("tick", "walk_state", "support_side", "support_pose", "step_phase",
                "exchanged", "command_in_force", "com_state", "zmp_reference",
                "swing_in_support", "step", "odometry", "measured_odometry", "ik_result",
                "ik_held", "loop_mode", "attitude", "calibrated", "torso_tilt", "com_shift",
                "exchange_timing", "footstep_adjustment", "heading_error", "turn_correction",
                "path_progress")
    provides = ("telemetry",)

    def __init__(self, period: float, com_height: float) -> None:
        self._period = period
        self._height = com_height
        self._h_over_g = com_height / GRAVITY

    def reset(self, record: Any) -> None:
        """The support pose is taken again at the first cycle."""
        self._support_matrix: np.ndarray | None = None
        self._target_matrix: np.ndarray | None = None
        self._measured: tuple[Any, list[float]] = (None, [])  # the odometry and its floats

    def update(self, record: Any) -> None:
        """This cycle's record."""
        tick = record.tick
        step = record.step
        adjust = record.footstep_adjustment
        if record.exchanged or self._support_matrix is None:
            # shared by the records of the step's cycles: read-only
            self._support_matrix = _readonly(record.support_pose.matrix())
            self._target_matrix = None if step is None else _readonly(step.target.matrix())
        elif adjust is not None and adjust.changed:
            self._target_matrix = _readonly(adjust.target.matrix())
        side = record.support_side
        com_x, com_y = record.com_state
        (x0, x1, x2), (y0, y1, y2) = com_x, com_y  # the MPC's floats
        h_over_g = self._h_over_g
        ref = record.zmp_reference
        odo = record.odometry
        measured = record.measured_odometry  # one read-only array while it is unchanged
        if measured is not self._measured[0]:
            self._measured = (measured, measured.tolist())
        mo0, mo1, mo2 = self._measured[1]
        cmd = record.command_in_force
        result = record.ik_result
        est, mode = record.attitude, record.loop_mode
        am, timing = record.com_shift, record.exchange_timing
        if est is None:
            tilt: tuple[float, ...] = (math.nan, math.nan, math.nan, math.nan)
        else:
            tilt = (est.roll, est.pitch, est.roll_rate, est.pitch_rate)
        shift = (0.0, 0.0) if am is None else am.applied
        if adjust is None:
            offset, error, shortfall = (0.0, 0.0), (math.nan, math.nan), 0.0
        else:
            decision = adjust.decision
            offset, error, shortfall = decision.offset, decision.capture_error, decision.shortfall
        mode_value, closed_loop = _MODES[mode._value_]
        swing = record.swing_in_support  # kept as it is if read-only, else copied
        values = {
            "time": tick * self._period, "tick": tick, "state": record.walk_state,
            "support": side, "phase": record.step_phase, "exchanged": record.exchanged,
            "command": None if cmd is None else cmd.as_tuple(),
            "swing_target": None if step is None else self._target_matrix,
            "ik_status": result.status, "ik_com_error": result.com_error,
            "held": record.ik_held, "mode": mode_value, "closed_loop": closed_loop,
            "calibrated": record.calibrated, "torso_tilt": record.torso_tilt,
            "sensor_held": bool(est is not None and est.held),
            "am_bounded": (False, False) if am is None else am.bounded,
            "exchange_delayed": bool(timing is not None and timing.delay),
            "step_delay": 0.0 if timing is None else timing.step_delay,
            "predicted_exchange": math.nan if timing is None else timing.predicted_remaining,
            "step_shortfall": shortfall, "heading_error": record.heading_error,
            "heading_correction": record.turn_correction, "path": record.path_progress,
            # the floats of _VECTOR_FIELDS, in their order (Python or numpy floats: read
            # only as np.array(_floats, dtype=float), the same values either way)
            "_floats": (x0, y0, self._height, x1, y1, x2, y2, x0 - h_over_g * x2,
                        y0 - h_over_g * y2, ref[0, 0], ref[1, 0], odo.x, odo.y, odo.yaw,
                        mo0, mo1, mo2, *tilt, *shift, *offset, *error),
            "_soles": (self._support_matrix, swing if not swing.flags.writeable
                       else swing.copy(), side),
        }  # fmt: skip
        if est is None and mode is LoopMode.OPEN_LOOP:
            values.update(_OPEN_LOOP_DEFAULTS)
        record.telemetry = _telemetry(values)


_new, _set = object.__new__, object.__setattr__


def _telemetry(values: dict[str, Any]) -> WalkTelemetry:
    """The frozen record with these values: the fields, or their floats and soles.

    The same record as ``WalkTelemetry(**fields)`` (tested), without its generated
    ``__init__``: frozen, that one sets each of the 38 fields through ``object.__setattr__``.
    """
    telemetry = _new(WalkTelemetry)
    _set(telemetry, "__dict__", values)
    return telemetry
