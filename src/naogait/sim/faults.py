"""Simulated sensor faults: what a broken or overloaded sensor path hands the engine.

Each fault is a small frozen dataclass; a :class:`SensorFaults` collection of them is handed
to :meth:`naogait.sim.Simulation.run` (``faults=``), as the disturbances are. The faults act on
the frame the engine receives, never on the physics: the simulated robot moves as it would,
only its readings are wrong. Per cycle, after :meth:`~naogait.sim.plant.Plant.sensor_frame`,
the faults are applied in two layers:

1. sensor faults, in the order given, on the readings: :class:`DeadFsr` (one foot pressure
   sensor reads a constant), :class:`GyroSaturation` (the gyro clips at a lower range),
   :class:`ImuSpikes` (single-cycle outliers on one IMU axis), :class:`ImuDeath` (from a time
   on, the inertial board delivers frozen, zero or invalid (NaN) readings);
2. transport faults, on the frame as a whole: :class:`StaleFrames` (the previous frame
   delivered again, time stamp and all) and then :class:`FrameDrops` (no frame at all: the
   engine's ``tick(None)``, the path a lost LoLA packet takes).

A fault acts inside its window ``[start, end)`` of simulated time (``end`` ``None``: to the
end of the run). Every random draw comes from the fault's own generator, seeded from the
collection's seed (default: the simulation's) and the fault's position in it, so a run is
reproduced bit for bit and adding a fault does not change the draws of another. Each fault is
named in the run's events: ``"fault_start"`` when its window opens (its name and parameters)
and ``"fault_end"`` when it closes or the run ends (how many frames it changed); the run's log
gets ``frame_faults``, per cycle the bit mask of the faults that changed that cycle's frame
(bit ``i`` for the ``i``-th fault).

The engine's answer to each fault is in ``docs/reliability.md``: a missing frame or a
NaN reading is a dropout (the attitude estimator holds its estimate; repeated dropouts open
the loop, :mod:`naogait.balance.supervisor`), a frozen IMU is recognised as such
(:mod:`naogait.balance.attitude`) and treated the same way.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, ClassVar

import numpy as np

from naogait.errors import InvalidInput
from naogait.signals import N_FSR, SensorFrame

if TYPE_CHECKING:
    from naogait.sim.plant import Plant

#: NAOqi names of the eight FSRs in :class:`~naogait.signals.SensorFrame` order.
FSR_NAMES: tuple[str, ...] = ("LFsrFL", "LFsrFR", "LFsrRL", "LFsrRR",
                              "RFsrFL", "RFsrFR", "RFsrRL", "RFsrRR")  # fmt: skip

#: First spawn-key entry of the fault generators; the plant's own streams use 0, 1 and 2
#: (:class:`~naogait.sim.plant.Plant`), so a fault never draws the plant's numbers.
_FAULT_STREAM = 7

#: What a dead IMU delivers (:class:`ImuDeath`).
IMU_DEATH_MODES = ("frozen", "zero", "nan")


def _number(value: object, name: str, low: float = -math.inf, high: float = math.inf,
            low_open: bool = False) -> float:
    """``value`` as a float in ``[low, high]`` (``(low, high]`` with ``low_open``)."""
    if isinstance(value, bool):
        raise InvalidInput(f"{name} must be a number, got {value!r}")
    try:
        out = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError) as exc:
        raise InvalidInput(f"{name} must be a number, got {value!r}") from exc
    if not math.isfinite(out) or out < low or out > high or (low_open and out == low):
        lo = "(" if low_open else "["
        raise InvalidInput(f"{name} must be a finite number in {lo}{low}, {high}], "
                           f"got {value!r}")
    return out


def _window(fault: object) -> None:
    """Check ``fault.start`` (>= 0 [s]) and ``fault.end`` (``None`` or > start [s])."""
    kind = type(fault).__name__
    start = _number(fault.start, f"{kind}.start [s]", low=0.0)  # type: ignore[attr-defined]
    end = fault.end  # type: ignore[attr-defined]
    if end is not None and _number(end, f"{kind}.end [s]", low=0.0) <= start:
        raise InvalidInput(f"{kind}.end must be after start ({start} s), got {end!r}")


class _Fault:
    """What every fault has: a name, a layer, a window and a per-cycle action."""

    name: ClassVar[str]
    #: ``"sensor"`` (on the readings) or ``"transport"`` (on the frame as a whole).
    layer: ClassVar[str] = "sensor"
    start: float
    end: float | None

    def active(self, time: float) -> bool:
        """True inside the window ``[start, end)`` [s]."""
        return time >= self.start - 1e-9 and (self.end is None or time < self.end - 1e-9)

    def describe(self) -> str:
        """The parameters, for the ``"fault_start"`` event."""
        raise NotImplementedError

    def corrupt(self, frame: SensorFrame | None, state: _State,
                rng: np.random.Generator) -> SensorFrame | None:
        """This cycle's frame after the fault (``frame`` itself when it changes nothing)."""
        raise NotImplementedError


@dataclass(frozen=True)
class FrameDrops(_Fault):
    """Lost frames: each cycle the engine gets no frame with probability ``rate``.

    The engine then ticks with ``None`` (:meth:`naogait.signals.Engine.tick`): no reading this
    cycle, as when a LoLA packet never arrives.

    Attributes:
        rate: Probability that a cycle's frame is lost, in [0, 1] [-].
        start: Start of the window [s].
        end: End of the window [s]; ``None``: to the end of the run.
    """

    name: ClassVar[str] = "frame_drops"
    layer: ClassVar[str] = "transport"
    rate: float
    start: float = 0.0
    end: float | None = None

    def __post_init__(self) -> None:
        _number(self.rate, "FrameDrops.rate", 0.0, 1.0)
        _window(self)

    def describe(self) -> str:
        """The rate."""
        return f"rate {self.rate:g}"

    def corrupt(self, frame: SensorFrame | None, state: _State,
                rng: np.random.Generator) -> SensorFrame | None:
        """``None`` with probability ``rate``."""
        return None if rng.random() < self.rate else frame


@dataclass(frozen=True)
class StaleFrames(_Fault):
    """Stale frames: with probability ``rate`` the engine gets the previous frame again.

    The repeated frame is the one the engine last received, time stamp included (a backend
    that re-sends its last packet). Several stale cycles in a row repeat the same frame.

    Attributes:
        rate: Probability that a cycle's frame is replaced by the previous one, in [0, 1].
        start: Start of the window [s].
        end: End of the window [s]; ``None``: to the end of the run.
    """

    name: ClassVar[str] = "stale_frames"
    layer: ClassVar[str] = "transport"
    rate: float
    start: float = 0.0
    end: float | None = None

    def __post_init__(self) -> None:
        _number(self.rate, "StaleFrames.rate", 0.0, 1.0)
        _window(self)

    def describe(self) -> str:
        """The rate."""
        return f"rate {self.rate:g}"

    def corrupt(self, frame: SensorFrame | None, state: _State,
                rng: np.random.Generator) -> SensorFrame | None:
        """The last delivered frame with probability ``rate`` (once there is one)."""
        if rng.random() < self.rate and state.delivered is not None:
            return state.delivered
        return frame


@dataclass(frozen=True)
class DeadFsr(_Fault):
    """One foot pressure sensor reads a constant (a broken cable reads 0 N).

    Attributes:
        sensor: The FSR: its index in the frame (0-7) or its NAOqi name (:data:`FSR_NAMES`).
        value: What it reads [N] (finite, >= 0).
        start: Start of the window [s].
        end: End of the window [s]; ``None``: to the end of the run.
    """

    name: ClassVar[str] = "dead_fsr"
    sensor: int | str
    value: float = 0.0
    start: float = 0.0
    end: float | None = None

    def __post_init__(self) -> None:
        self.index()
        _number(self.value, "DeadFsr.value [N]", low=0.0)
        _window(self)

    def index(self) -> int:
        """The FSR's index in :attr:`~naogait.signals.SensorFrame.fsr`."""
        s = self.sensor
        if isinstance(s, str):
            if s not in FSR_NAMES:
                raise InvalidInput(f"DeadFsr.sensor must be one of {list(FSR_NAMES)} or an "
                                   f"index 0-{N_FSR - 1}, got {s!r}")
            return FSR_NAMES.index(s)
        if isinstance(s, bool) or not isinstance(s, int | np.integer) or not 0 <= s < N_FSR:
            raise InvalidInput(f"DeadFsr.sensor must be an index 0-{N_FSR - 1} or one of "
                               f"{list(FSR_NAMES)}, got {s!r}")
        return int(s)

    def describe(self) -> str:
        """Which FSR and its value."""
        return f"{FSR_NAMES[self.index()]} reads {self.value:g} N"

    def corrupt(self, frame: SensorFrame | None, state: _State,
                rng: np.random.Generator) -> SensorFrame | None:
        """The frame with the FSR's reading replaced."""
        if frame is None:
            return None
        fsr = frame.fsr.copy()
        fsr[self.index()] = self.value
        return replace(frame, fsr=fsr)


@dataclass(frozen=True)
class GyroSaturation(_Fault):
    """The gyro saturates at ``limit``: each axis reads at most ``+-limit`` [rad/s].

    The NAO's gyro saturates at 500 deg/s (:class:`~naogait.sim.gap.ImuConfig`); a lower limit
    stands for a gyro configured for the wrong range.

    Attributes:
        limit: Saturation [rad/s] (> 0).
        start: Start of the window [s].
        end: End of the window [s]; ``None``: to the end of the run.
    """

    name: ClassVar[str] = "gyro_saturation"
    limit: float
    start: float = 0.0
    end: float | None = None

    def __post_init__(self) -> None:
        _number(self.limit, "GyroSaturation.limit [rad/s]", low=0.0, low_open=True)
        _window(self)

    def describe(self) -> str:
        """The limit."""
        return f"limit {self.limit:g} rad/s"

    def corrupt(self, frame: SensorFrame | None, state: _State,
                rng: np.random.Generator) -> SensorFrame | None:
        """The frame with the gyro clipped (the frame itself when nothing is clipped)."""
        if frame is None or not np.any(np.abs(frame.gyro) > self.limit):
            return frame
        return replace(frame, gyro=np.clip(frame.gyro, -self.limit, self.limit))


@dataclass(frozen=True)
class ImuSpikes(_Fault):
    """Outliers: with probability ``rate`` a cycle's reading of one IMU axis jumps.

    The axis is drawn among the gyro's three and the accelerometer's three, the sign at random;
    the spike is added to that one reading for that one cycle.

    Attributes:
        rate: Probability of a spike per cycle, in [0, 1].
        gyro: Size of a gyro spike [rad/s] (> 0); 5 rad/s, ten times a walk's largest rate.
        accel: Size of an accelerometer spike [m/s^2] (> 0); 30 m/s^2, three g.
        start: Start of the window [s].
        end: End of the window [s]; ``None``: to the end of the run.
    """

    name: ClassVar[str] = "imu_spikes"
    rate: float
    gyro: float = 5.0
    accel: float = 30.0
    start: float = 0.0
    end: float | None = None

    def __post_init__(self) -> None:
        _number(self.rate, "ImuSpikes.rate", 0.0, 1.0)
        _number(self.gyro, "ImuSpikes.gyro [rad/s]", low=0.0, low_open=True)
        _number(self.accel, "ImuSpikes.accel [m/s^2]", low=0.0, low_open=True)
        _window(self)

    def describe(self) -> str:
        """Rate and sizes."""
        return f"rate {self.rate:g}, gyro {self.gyro:g} rad/s, accel {self.accel:g} m/s^2"

    def corrupt(self, frame: SensorFrame | None, state: _State,
                rng: np.random.Generator) -> SensorFrame | None:
        """The frame with one spiked axis, with probability ``rate``."""
        if rng.random() >= self.rate:
            return frame
        axis = int(rng.integers(6))
        sign = 1.0 if rng.random() < 0.5 else -1.0
        if frame is None:
            return None
        if axis < 3:
            gyro = frame.gyro.copy()
            gyro[axis] += sign * self.gyro
            return replace(frame, gyro=gyro)
        accel = frame.accel.copy()
        accel[axis - 3] += sign * self.accel
        return replace(frame, accel=accel)


@dataclass(frozen=True)
class ImuDeath(_Fault):
    """The inertial board dies at ``start`` and never recovers (``end`` ``None``).

    From then on the gyro, the accelerometer and the board's torso angles read, by ``mode``:
    ``"frozen"`` the last values before the death, ``"zero"`` zeros, ``"nan"`` NaN (a board
    that flags its readings invalid). The joints and the FSRs go on reading.

    Attributes:
        start: Time of death [s].
        mode: ``"frozen"``, ``"zero"`` or ``"nan"``.
        end: ``None`` (a dead board stays dead), or when it comes back [s].
    """

    name: ClassVar[str] = "imu_death"
    start: float
    mode: str = "frozen"
    end: float | None = None

    def __post_init__(self) -> None:
        if self.mode not in IMU_DEATH_MODES:
            raise InvalidInput(f"ImuDeath.mode must be one of {list(IMU_DEATH_MODES)}, "
                               f"got {self.mode!r}")
        _window(self)

    def describe(self) -> str:
        """The mode."""
        return f"reads {self.mode}"

    def corrupt(self, frame: SensorFrame | None, state: _State,
                rng: np.random.Generator) -> SensorFrame | None:
        """The frame with the dead board's readings."""
        if frame is None:
            return None
        if self.mode == "frozen":
            if state.frozen_imu is None:  # the readings of the last cycle before the death
                last = state.last_readings if state.last_readings is not None else frame
                state.frozen_imu = (last.gyro, last.accel, last.torso_angles)
            gyro, accel, angles = state.frozen_imu
        else:
            value = 0.0 if self.mode == "zero" else math.nan
            gyro, accel, angles = np.full(3, value), np.full(3, value), np.full(2, value)
        return replace(frame, gyro=gyro, accel=accel, torso_angles=angles)


#: The fault types :class:`SensorFaults` takes.
SensorFault = FrameDrops | StaleFrames | DeadFsr | GyroSaturation | ImuSpikes | ImuDeath


@dataclass
class _State:
    """Per-run state of one fault (kept by :class:`FaultInjector`)."""

    rng: np.random.Generator
    delivered: SensorFrame | None = None  # the last frame the engine received
    last_readings: SensorFrame | None = None  # last cycle's frame before this fault
    frozen_imu: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
    started: bool = False
    ended: bool = False
    changed: int = 0  # frames this fault changed


@dataclass(frozen=True)
class SensorFaults:
    """The faults of a run and the seed of their draws (see the module docstring).

    Args:
        faults: The faults, sensor faults applied in this order before the transport faults.
        seed: Seed of the faults' draws (an integer >= 0); ``None``: the simulation's seed.

    Raises:
        InvalidInput: something that is not a fault, or a bad seed.
    """

    faults: tuple[SensorFault, ...] = ()
    seed: int | None = None

    def __init__(self, faults: Iterable[SensorFault] = (), seed: int | None = None) -> None:
        faults = tuple(faults)
        for f in faults:
            if not isinstance(f, FrameDrops | StaleFrames | DeadFsr | GyroSaturation
                              | ImuSpikes | ImuDeath):
                raise InvalidInput(f"faults must be FrameDrops, StaleFrames, DeadFsr, "
                                   f"GyroSaturation, ImuSpikes or ImuDeath, got "
                                   f"{type(f).__name__}")
        if seed is not None and (isinstance(seed, bool) or not isinstance(seed, int | np.integer)
                                 or seed < 0):
            raise InvalidInput(f"SensorFaults.seed must be an integer >= 0 or None, "
                               f"got {seed!r}")
        object.__setattr__(self, "faults", faults)
        object.__setattr__(self, "seed", None if seed is None else int(seed))

    def __bool__(self) -> bool:
        return bool(self.faults)

    def injector(self, simulation_seed: int) -> FaultInjector:
        """A fresh per-run :class:`FaultInjector` (its draws from ``seed`` or the simulation's)."""
        return FaultInjector(self, simulation_seed if self.seed is None else self.seed)


class FaultInjector:
    """The faults of one run: applies them to each cycle's frame and records their events.

    Args:
        faults: The faults.
        seed: Seed of the draws; fault ``i`` draws from ``SeedSequence(seed, spawn_key=(7, i))``.
    """

    def __init__(self, faults: SensorFaults, seed: int) -> None:
        self.seed = seed
        sensor = [(i, f) for i, f in enumerate(faults.faults) if f.layer == "sensor"]
        transport = [(i, f) for i, f in enumerate(faults.faults) if f.layer == "transport"]
        stale = [(i, f) for i, f in transport if isinstance(f, StaleFrames)]
        drops = [(i, f) for i, f in transport if isinstance(f, FrameDrops)]
        self._order = sensor + stale + drops
        self._states = {i: _State(np.random.default_rng(
            np.random.SeedSequence(seed, spawn_key=(_FAULT_STREAM, i))))
            for i, _ in self._order}  # fmt: skip
        #: Bit mask of the faults that changed the last frame.
        self.mask = 0

    def apply(self, host: Plant, frame: SensorFrame) -> SensorFrame | None:
        """This cycle's frame as the engine receives it; events recorded on ``host``."""
        time = host.time
        mask = 0
        out: SensorFrame | None = frame
        for i, fault in self._order:
            state = self._states[i]
            if fault.active(time):
                if not state.started:
                    state.started = True
                    host.record_event("fault_start", f"{fault.name}: {fault.describe()}, "
                                                     f"seed {self.seed}")
                before = out
                out = fault.corrupt(out, state, state.rng)
                if out is not before:
                    state.changed += 1
                    mask |= 1 << i
            elif state.started and not state.ended:
                self._end(host, fault, state)
            state.last_readings = out if out is not None else state.last_readings
        if out is not None:
            for i, fault in self._order:
                if isinstance(fault, StaleFrames):
                    self._states[i].delivered = out
        self.mask = mask
        return out

    def _end(self, host: Plant, fault: _Fault, state: _State) -> None:
        state.ended = True
        host.record_event("fault_end", f"{fault.name}: {state.changed} frames changed")

    def finish(self, host: Plant) -> None:
        """Close the windows still open at the end of the run (``"fault_end"`` events)."""
        for i, fault in self._order:
            state = self._states[i]
            if state.started and not state.ended:
                self._end(host, fault, state)
