"""The NAO V6 client over LoLA: one sensor packet in, one engine tick, one actuator map out.

Every 12 ms LoLA writes one 896-byte sensor packet to its Unix socket; the client answers each
packet with one actuator map (``shared/nao/lola.md``). Per packet:

1. read and frame the packet (:class:`PacketReader`): bytes that arrive together (no pause
   longer than ``assembly_timeout``) form one read; a read of k x 896 bytes holds k packets,
   of which the newest is used and the older ones are counted as skipped; any other size is
   a malformed packet;
2. decode it (:func:`~naogait.backends.lola_protocol.decode_sensor_packet`); a malformed
   packet is counted by reason, logged and answered with the last good command;
3. let the :class:`~naogait.backends.lola_safety.SafetySupervisor` check it (fall,
   temperature, chest button);
4. hand the frame to the engine, which runs on its own thread (:class:`EngineWorker`), and
   wait for its command until ``answer_deadline`` after the packet arrived (the deadline
   watchdog: 8 ms, so that the answer is at LoLA before the next packet is due). A late
   engine is a missed frame, answered with the last good command; while the engine is still
   busy, the following frames are not given to it;
5. send the supervisor's command (ramps, engine command, or safe crouch) with the LEDs of
   the state.

Walk commands (:meth:`LolaClient.command`, :meth:`~LolaClient.stand`,
:meth:`~LolaClient.request_stop`) may come from any thread; they reach the engine on its
thread, in order, with the next frame it is given.
"""

from __future__ import annotations

import logging
import math
import socket
import sys
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Protocol

import numpy as np

from naogait.backends.lola_config import LolaConfig
from naogait.backends.lola_protocol import (
    MALFORMED_REASONS,
    SENSOR_PACKET_SIZE,
    LedFrame,
    LolaSensorPacket,
    MalformedPacket,
    decode_sensor_packet,
    encode_actuator_packet,
)
from naogait.backends.lola_safety import Phase, SafetySupervisor
from naogait.errors import InvalidCommand, InvalidInput, NaogaitError
from naogait.model import NaoModel
from naogait.signals import N_FSR, N_JOINTS, JointCommand, SensorFrame

logger = logging.getLogger("naogait.backends.lola")

#: LED states in the order of their codes in the log.
LED_STATES: tuple[str, ...] = ("standing", "walking", "fallen", "error")
#: Battery entries in the order of the log's ``battery`` columns (whatever the wire layout).
BATTERY_FIELDS: tuple[str, ...] = ("charge", "status", "current", "temperature")
#: Why a run ended.
END_REASONS: tuple[str, ...] = ("stopped", "disconnected", "silent", "no_valid_packet")
_RECV_SIZE = 16 * SENSOR_PACKET_SIZE
_LOGGED_PER_KIND = 10  # log the first occurrences of each problem, then every 100th


class LolaConnectionError(NaogaitError, ConnectionError):
    """The LoLA socket could not be reached."""


class Engine(Protocol):
    """What the client needs of a walking engine (``naogait.WalkEngine`` provides it)."""

    period: float

    def command(self, vx: float, vy: float, vtheta: float) -> object:
        """Set the walk velocity [m/s, m/s, rad/s]."""

    def stand(self) -> None:
        """Stop walking and stand."""

    def tick(self, frame: SensorFrame | None) -> JointCommand:
        """One control cycle."""


# ------------------------------------------------------------------------------------------
# The engine on its own thread


@dataclass(frozen=True)
class EngineResult:
    """One tick's outcome.

    Attributes:
        seq: Sequence number of the frame it answers.
        command: The engine's command, or None if the tick raised.
        error: The exception the tick raised, if any.
        duration: Wall time of the tick [s].
        telemetry: ``engine.telemetry`` right after the tick (None if the engine has none).
    """

    seq: int
    command: JointCommand | None
    error: BaseException | None
    duration: float
    telemetry: object = None


class EngineWorker:
    """Runs ``engine.tick`` on a daemon thread, one frame at a time.

    :meth:`submit` refuses a frame while a tick is running; :meth:`wait` waits for one frame's
    result until a deadline; :meth:`take_late` returns a result that arrived after its
    deadline (once).
    """

    def __init__(self, engine: Engine) -> None:
        """Start the thread for ``engine``."""
        self._engine = engine
        self._cv = threading.Condition()
        self._job: tuple[int, SensorFrame, list[tuple]] | None = None
        self._result: EngineResult | None = None
        self._consumed = True
        self._busy = False
        self._closed = False
        self.call_errors = 0
        self.walk_command = np.zeros(3)  # (vx, vy, vtheta) in force, as the engine clipped it
        self._thread = threading.Thread(target=self._loop, name="naogait-engine", daemon=True)
        self._thread.start()

    @property
    def busy(self) -> bool:
        """True while a tick runs."""
        with self._cv:
            return self._busy

    def submit(self, seq: int, frame: SensorFrame, calls: list[tuple]) -> bool:
        """Queue ``calls`` (``("command", vx, vy, vtheta)`` or ``("stand",)``) and a tick.

        Returns:
            False (nothing queued) while the previous tick is still running.
        """
        with self._cv:
            if self._busy or self._closed:
                return False
            self._job = (seq, frame, list(calls))
            self._busy = True
            self._cv.notify_all()
            return True

    def wait(self, seq: int, deadline: float) -> EngineResult | None:
        """The result of frame ``seq`` if it is ready by ``deadline`` (``perf_counter`` [s])."""
        with self._cv:
            while self._result is None or self._result.seq != seq:
                remaining = deadline - time.perf_counter()
                if remaining <= 0.0:
                    return None
                self._cv.wait(remaining)
            self._consumed = True
            return self._result

    def take_late(self) -> EngineResult | None:
        """A finished result nobody has taken yet (it came after its deadline), else None."""
        with self._cv:
            if self._consumed or self._result is None:
                return None
            self._consumed = True
            return self._result

    def close(self, timeout: float = 1.0) -> None:
        """Stop the thread (waits up to ``timeout`` [s] for a running tick)."""
        with self._cv:
            self._closed = True
            self._cv.notify_all()
        self._thread.join(timeout)

    def _loop(self) -> None:
        while True:
            with self._cv:
                while self._job is None and not self._closed:
                    self._cv.wait()
                if self._closed:
                    return
                seq, frame, calls = self._job
                self._job = None
            for call in calls:
                try:
                    if call[0] == "command":
                        clipped = self._engine.command(*call[1:])
                        as_tuple = getattr(clipped, "as_tuple", None)
                        values = as_tuple() if callable(as_tuple) else call[1:]
                        self.walk_command = np.array(values, dtype=float).reshape(3)
                    else:
                        self._engine.stand()
                        self.walk_command = np.zeros(3)
                except Exception:
                    self.call_errors += 1
                    logger.exception("engine call %s failed", call)
            t0 = time.perf_counter()
            command, error = None, None
            try:
                command = self._engine.tick(frame)
            except Exception as exc:
                error = exc
            result = EngineResult(seq, command, error, time.perf_counter() - t0,
                                  getattr(self._engine, "telemetry", None))
            with self._cv:
                self._result = result
                self._consumed = False
                self._busy = False
                self._cv.notify_all()


# ------------------------------------------------------------------------------------------
# Framing the byte stream


class Disconnected(NaogaitError):
    """The peer closed the socket."""


class Silent(NaogaitError):
    """No packet for ``silence_timeout``."""


@dataclass(frozen=True)
class RawRead:
    """One framed read.

    Attributes:
        data: The newest complete packet, or None if the read was not a whole number of
            packets.
        nbytes: Bytes in the read.
        skipped: Older complete packets in the same read (the client was late).
        arrival: ``perf_counter`` when the first byte arrived [s].
    """

    data: bytes | None
    nbytes: int
    skipped: int
    arrival: float


class PacketReader:
    """Cuts LoLA's byte stream into packets (see the module docstring, step 1)."""

    def __init__(self, sock: socket.socket, config: LolaConfig) -> None:
        """Read from ``sock`` with ``config``'s timeouts."""
        self._sock = sock
        self._config = config
        self._started = False

    def read(self) -> RawRead:
        """Block until the next packet (or group of bytes) has arrived.

        Raises:
            Disconnected: The peer closed the socket or reset the connection.
            Silent: Nothing arrived for ``silence_timeout`` (``first_packet_timeout`` before
                the first packet).
        """
        sock = self._sock
        timeout = (self._config.silence_timeout if self._started
                   else self._config.first_packet_timeout)  # fmt: skip
        sock.settimeout(timeout)
        try:
            buf = bytearray(self._recv())
        except TimeoutError:
            raise Silent(f"no LoLA packet for {timeout} s") from None
        self._started = True
        arrival = time.perf_counter()
        sock.settimeout(self._config.assembly_timeout)
        while len(buf) % SENSOR_PACKET_SIZE:
            try:
                buf += self._recv()
            except TimeoutError:
                break
        count, rest = divmod(len(buf), SENSOR_PACKET_SIZE)
        if rest:
            return RawRead(None, len(buf), 0, arrival)
        return RawRead(bytes(buf[-SENSOR_PACKET_SIZE:]), len(buf), count - 1, arrival)

    def _recv(self) -> bytes:
        try:
            chunk = self._sock.recv(_RECV_SIZE)
        except (ConnectionResetError, BrokenPipeError) as exc:
            raise Disconnected(f"LoLA connection lost: {exc}") from None
        if not chunk:
            raise Disconnected("LoLA closed the connection")
        return chunk


# ------------------------------------------------------------------------------------------
# Run log


@dataclass
class LolaLog:
    """Per-frame record of a run (one row per packet), saved as ``.npz`` by :meth:`save`.

    Names shared with the simulator's log (:meth:`naogait.sim.Simulation.run`) mean the same:
    ``time`` [s] (packet count x period), ``walk_command`` (vx, vy, vtheta in force),
    ``cmd_positions``, ``cmd_stiffness`` (N, 26; what was sent, NaN when nothing was),
    ``meas_joints`` (N, 26), ``meas_gyro``, ``meas_accel`` (N, 3), ``meas_fsr`` (N, 8) [N],
    ``meas_torso_angles`` (N, 2) (the frame the engine received; NaN for a refused packet),
    ``com_ref``, ``zmp_ref`` (N, 3; engine telemetry of the tick that answered, NaN if none),
    ``support`` (0 left, 1 right, -1 unknown).

    LoLA's own: ``packet_ok``, ``fresh`` (engine answered in time), ``missed`` (deadline
    missed), ``malformed_reason`` (index into ``malformed_reasons``, -1 if fine), ``phase``
    (:class:`Phase` value, names in ``phases``), ``led_state`` (index into ``led_states``),
    ``meas_stiffness``, ``meas_temperature`` [deg C], ``meas_temperature_status``,
    ``meas_current`` [A] (N, 26), ``meas_battery`` (N, 4; :data:`BATTERY_FIELDS`), ``tilt``
    [rad], ``engine_tick`` (wall [s] of the tick that answered, NaN if none),
    ``answer_latency`` (wall [s] from arrival to sending), ``packet_gap`` (wall [s] since the
    previous packet), ``skipped`` (older packets dropped in the same read).
    """

    rows: dict[str, list] = field(default_factory=lambda: {k: [] for k in _LOG_FIELDS})

    def append(self, **values: object) -> None:
        """Add one frame; every field of ``_LOG_FIELDS`` must be given."""
        for key in _LOG_FIELDS:
            self.rows[key].append(values[key])

    def __len__(self) -> int:
        return len(self.rows["time"])

    def arrays(self) -> dict[str, np.ndarray]:
        """The log as numpy arrays plus the name tables."""
        out: dict[str, np.ndarray] = {}
        for key, (shape, dtype) in _LOG_FIELDS.items():
            rows = self.rows[key]
            out[key] = (np.array(rows, dtype=dtype) if rows
                        else np.zeros((0, *shape), dtype=dtype))  # fmt: skip
        out["malformed_reasons"] = np.array(MALFORMED_REASONS)
        out["led_states"] = np.array(LED_STATES)
        out["phases"] = np.array([p.name.lower() for p in Phase])
        return out

    def save(self, path: str | Path) -> Path:
        """Write the log to ``path`` (``.npz``, compressed) and return the path."""
        path = Path(path)
        np.savez_compressed(path, **self.arrays())
        return path


_LOG_FIELDS: dict[str, tuple[tuple[int, ...], type]] = {
    "time": ((), float), "walk_command": ((3,), float),
    "cmd_positions": ((N_JOINTS,), float), "cmd_stiffness": ((N_JOINTS,), float),
    "meas_joints": ((N_JOINTS,), float), "meas_gyro": ((3,), float),
    "meas_accel": ((3,), float), "meas_fsr": ((N_FSR,), float),
    "meas_torso_angles": ((2,), float), "com_ref": ((3,), float), "zmp_ref": ((3,), float),
    "support": ((), np.int8),
    "packet_ok": ((), bool), "fresh": ((), bool), "missed": ((), bool),
    "malformed_reason": ((), int), "phase": ((), int), "led_state": ((), int),
    "meas_stiffness": ((N_JOINTS,), float), "meas_temperature": ((N_JOINTS,), float),
    "meas_temperature_status": ((N_JOINTS,), float), "meas_current": ((N_JOINTS,), float),
    "meas_battery": ((4,), float), "tilt": ((), float), "engine_tick": ((), float),
    "answer_latency": ((), float), "packet_gap": ((), float), "skipped": ((), int),
}  # fmt: skip
_NAN26 = np.full(N_JOINTS, np.nan)


# ------------------------------------------------------------------------------------------
# The client


@dataclass(frozen=True)
class LolaRunResult:
    """Summary of :meth:`LolaClient.run`.

    Attributes:
        end_reason: ``"stopped"`` (stop sequence finished), ``"disconnected"``, ``"silent"``
            or ``"no_valid_packet"`` (none within ``first_packet_timeout`` of packets).
        frames: Packets answered or refused (reads).
        ticks: Engine ticks whose command arrived in time.
        missed_deadlines: Frames the engine did not answer by the deadline.
        malformed: Refused packets by reason (:data:`MALFORMED_REASONS`).
        skipped_packets: Older packets dropped because several were queued.
        late_packets: Gaps between packets over ``late_packet_factor`` x period.
        engine_errors: Ticks that raised.
        non_finite_commands: Engine commands refused for NaN or inf.
        safe_reason: Why the safe crouch was entered, or None.
        final_phase: Phase at the end, lower-case.
        log: The per-frame log.
    """

    end_reason: str
    frames: int
    ticks: int
    missed_deadlines: int
    malformed: dict[str, int]
    skipped_packets: int
    late_packets: int
    engine_errors: int
    non_finite_commands: int
    safe_reason: str | None
    final_phase: str
    log: LolaLog

    def summary(self) -> dict[str, object]:
        """The scalar fields as a JSON-friendly mapping."""
        return {"end_reason": self.end_reason, "frames": self.frames, "ticks": self.ticks,
                "missed_deadlines": self.missed_deadlines, "malformed": dict(self.malformed),
                "skipped_packets": self.skipped_packets, "late_packets": self.late_packets,
                "engine_errors": self.engine_errors,
                "non_finite_commands": self.non_finite_commands,
                "safe_reason": self.safe_reason, "final_phase": self.final_phase}


class LolaClient:
    """Drives a walking engine on a NAO V6 through LoLA (see the module docstring).

    Example::

        engine = naogait.WalkEngine(model, naogait.WalkConfig.nao_v6())  # 12 ms cycle
        client = LolaClient(engine)
        client.command(0.1, 0.0, 0.0)                    # walks once the ramp-up is over
        result = client.run(duration=20.0)               # then stands, crouches, releases
    """

    def __init__(self, engine: Engine, config: LolaConfig | None = None,
                 model: NaoModel | None = None) -> None:
        """Create a client (nothing is connected yet).

        Args:
            engine: The walking engine; its ``period`` must equal ``config.period``.
            config: Client settings (default :class:`LolaConfig`).
            model: NAO model for the joint limits (default ``NaoModel.default()``).

        Raises:
            InvalidInput: The engine's period differs from LoLA's cycle.
        """
        self.config = config or LolaConfig()
        period = getattr(engine, "period", None)
        if not (isinstance(period, int | float) and math.isclose(period, self.config.period,
                                                                 rel_tol=1e-6)):
            raise InvalidInput(f"engine.period must equal the LoLA cycle {self.config.period} s,"
                               f" got {period!r}")
        self.engine = engine
        model = model or NaoModel.default()
        lower, upper = model.joint_limits()
        holding = getattr(engine, "holding_command", None)
        self.supervisor = SafetySupervisor(self.config, lower, upper,
                                           holding if callable(holding) else None)
        self._lock = threading.Lock()
        self._walk: tuple[float, float, float] | None = None
        self._walk_dirty = False
        self._calls: list[tuple] = []
        self._stop = False
        self._led_cache: dict[tuple[str, int], LedFrame] = {}

    # ----------------------------------------------------------------- thread-safe control
    def command(self, vx: float, vy: float, vtheta: float) -> None:
        """Walk with (vx [m/s], vy [m/s], vtheta [rad/s]) once running (any thread).

        Raises:
            InvalidCommand: A value is not a finite number.
        """
        values = (vx, vy, vtheta)
        for name, value in zip(("vx", "vy", "vtheta"), values, strict=True):
            if not (isinstance(value, int | float) and not isinstance(value, bool)
                    and math.isfinite(value)):
                raise InvalidCommand(f"{name} must be a finite number, got {value!r}")
        with self._lock:
            self._walk = (float(vx), float(vy), float(vtheta))
            self._walk_dirty = True

    def stand(self) -> None:
        """Stop walking and stand (any thread)."""
        with self._lock:
            self._walk = None
            self._walk_dirty = False
            self._calls.append(("stand",))

    def request_stop(self) -> None:
        """End the run: stand, crouch, release stiffness (any thread)."""
        with self._lock:
            self._stop = True

    # ----------------------------------------------------------------- the loop
    def connect(self) -> socket.socket:
        """Connect to ``config.socket_path``, retrying for ``connect_timeout``.

        Raises:
            LolaConnectionError: Still unreachable after ``connect_timeout``.
        """
        deadline = time.monotonic() + self.config.connect_timeout
        while True:
            sock = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
            try:
                sock.connect(self.config.socket_path)
                return sock
            except (FileNotFoundError, ConnectionRefusedError) as exc:
                sock.close()
                if time.monotonic() > deadline:
                    raise LolaConnectionError(
                        f"cannot connect to LoLA at {self.config.socket_path!r} within "
                        f"{self.config.connect_timeout} s: {exc}") from None
                time.sleep(0.05)

    def run(self, duration: float | None = None, stop_event: threading.Event | None = None,
            on_frame: Callable[[LolaClient], None] | None = None) -> LolaRunResult:
        """Connect, ramp up, run the engine, and stop after ``duration`` or on request.

        Args:
            duration: Time from the end of the ramp-up to the stop [s] (packets x period,
                whatever the phase, the safe crouch included); then the stop sequence runs.
                None: until :meth:`request_stop` or ``stop_event``.
            stop_event: Setting it requests the stop (like :meth:`request_stop`).
            on_frame: Called after each answered frame on the loop thread (for tests and
                tools; keep it short).

        Returns:
            Counters and the per-frame log.

        Raises:
            LolaConnectionError: LoLA is unreachable.
            InvalidInput: ``duration`` is negative or not finite.
        """
        if duration is not None and not (math.isfinite(duration) and duration >= 0.0):
            raise InvalidInput(f"duration must be a finite number >= 0 [s], got {duration!r}")
        cfg = self.config
        sock = self.connect()
        worker = EngineWorker(self.engine)
        old_switch = sys.getswitchinterval()
        sys.setswitchinterval(cfg.gil_switch_interval)
        self.supervisor.reset()
        state = _RunState()
        try:
            state.end_reason = self._loop(sock, worker, state, duration, stop_event, on_frame)
        finally:
            sys.setswitchinterval(old_switch)
            worker.close()
            sock.close()
        return LolaRunResult(
            end_reason=state.end_reason, frames=state.frames, ticks=state.ticks,
            missed_deadlines=state.missed, malformed=dict(state.malformed),
            skipped_packets=state.skipped, late_packets=state.late_packets,
            engine_errors=state.engine_errors,
            non_finite_commands=self.supervisor.non_finite_commands,
            safe_reason=self.supervisor.safe_reason,
            final_phase=self.supervisor.phase.name.lower(), log=state.log)

    def _loop(self, sock: socket.socket, worker: EngineWorker, state: _RunState,
              duration: float | None, stop_event: threading.Event | None,
              on_frame: Callable[[LolaClient], None] | None) -> str:
        cfg = self.config
        sup = self.supervisor
        reader = PacketReader(sock, cfg)
        run_frames = None if duration is None else round(duration / cfg.period)
        previous_arrival = math.nan
        seq = 0
        while True:
            try:
                raw = reader.read()
            except Disconnected as exc:
                logger.warning("%s", exc)
                return "disconnected"
            except Silent as exc:
                logger.warning("%s", exc)
                return "silent"
            state.frames += 1
            state.skipped += raw.skipped
            state.robot_packets += 1 + raw.skipped
            now = (state.robot_packets - 1) * cfg.period
            gap = raw.arrival - previous_arrival
            previous_arrival = raw.arrival
            if gap > cfg.late_packet_factor * cfg.period and raw.skipped == 0:
                state.late_packets += 1

            # requests from other threads
            with self._lock:
                stop = self._stop or (stop_event is not None and stop_event.is_set())
                calls, self._calls = self._calls, []
                walk, walk_dirty = self._walk, self._walk_dirty
            if sup.phase not in (Phase.WAITING, Phase.RAMP_UP):  # also in the safe crouch
                state.running_frames += 1
                if run_frames is not None and state.running_frames > run_frames:
                    stop = True
            if stop and not sup.stop_requested:
                sup.request_stop()
                calls.append(("stand",))
            state.pending_calls.extend(calls)

            # decode
            packet: LolaSensorPacket | None = None
            reason = -1
            try:
                if raw.data is None:
                    raise MalformedPacket("size", f"a read of {raw.nbytes} bytes is not a "
                                          f"whole number of {SENSOR_PACKET_SIZE}-byte packets")
                packet = decode_sensor_packet(raw.data, cfg, now)
            except MalformedPacket as exc:
                reason = MALFORMED_REASONS.index(exc.reason)
                state.malformed[exc.reason] = state.malformed.get(exc.reason, 0) + 1
                self._report(state, "malformed", "malformed LoLA packet (%s)", exc)

            # engine
            engine_command: JointCommand | None = None
            fresh = False
            result: EngineResult | None = None
            tilt = math.nan
            if packet is not None:
                observation = sup.observe(packet)
                tilt = observation.tilt
                if observation.stand_requested:
                    logger.info("chest button: stop walking")
                    with self._lock:
                        self._walk, self._walk_dirty = None, False
                    walk, walk_dirty = None, False
                    state.pending_calls.append(("stand",))
            missed = False
            if sup.wants_engine:
                if sup.phase is Phase.RUNNING and walk_dirty and walk is not None:
                    state.pending_calls.append(("command", *walk))
                    with self._lock:
                        if self._walk == walk:
                            self._walk_dirty = False
                result = None
                if packet is not None:
                    seq += 1
                    if worker.submit(seq, packet.frame, state.pending_calls):
                        state.pending_calls = []
                        result = worker.wait(seq, raw.arrival + cfg.answer_deadline)
                if result is None:
                    result = worker.take_late()
                    missed = packet is not None
                else:
                    fresh = True
                if result is not None:
                    if result.error is not None:
                        state.engine_errors += 1
                        fresh = False
                        self._report(state, "engine_error", "engine tick failed: %r",
                                     result.error)
                    engine_command = result.command
                if missed:
                    state.missed += 1
                    self._report(state, "missed", "engine missed the %.1f ms deadline",
                                 cfg.answer_deadline * 1e3)
                if fresh:
                    state.ticks += 1
            command = sup.step(engine_command, fresh)

            # answer
            if command is not None:
                leds = self._leds(sup.led_state, sup.progress)
                try:
                    sock.settimeout(cfg.silence_timeout)
                    sock.sendall(encode_actuator_packet(command, leds, cfg))
                except OSError as exc:  # reset, broken pipe, or LoLA stopped reading
                    logger.warning("LoLA connection lost while sending: %s", exc)
                    return "disconnected"
            state.log.append(**self._row(now, packet, reason, fresh, missed, command, tilt,
                                         result, worker.walk_command,
                                         time.perf_counter() - raw.arrival, gap,
                                         raw.skipped))  # fmt: skip
            if on_frame is not None:
                on_frame(self)
            if sup.done:
                return "stopped"
            if sup.phase is Phase.WAITING and state.frames * cfg.period > (
                    cfg.first_packet_timeout):
                logger.error("no valid LoLA packet in %d packets", state.frames)
                return "no_valid_packet"

    # ----------------------------------------------------------------- helpers
    def _leds(self, led_state: str, progress: float) -> LedFrame:
        key = (led_state, round(progress * 10))
        leds = self._led_cache.get(key)
        if leds is None:
            scheme = self.config.leds
            leds = LedFrame.uniform(scheme.colour(led_state), key[1] / 10, scheme.ear_intensity)
            self._led_cache[key] = leds
        return leds

    def _report(self, state: _RunState, kind: str, message: str, *args: object) -> None:
        count = state.reports.get(kind, 0) + 1
        state.reports[kind] = count
        if count <= _LOGGED_PER_KIND or count % 100 == 0:
            logger.warning(message + " [%d so far]", *args, count)

    def _row(self, now: float, packet: LolaSensorPacket | None, reason: int, fresh: bool,
             missed: bool, command: JointCommand | None, tilt: float,
             result: EngineResult | None, walk: np.ndarray, latency: float, gap: float,
             skipped: int) -> dict[str, object]:
        sup = self.supervisor
        telemetry = None if result is None else result.telemetry
        row: dict[str, object] = {
            "time": now, "walk_command": walk, "packet_ok": packet is not None,
            "fresh": fresh, "missed": missed, "malformed_reason": reason,
            "phase": sup.phase.value, "led_state": LED_STATES.index(sup.led_state),
            "tilt": tilt, "engine_tick": math.nan if result is None else result.duration,
            "answer_latency": latency, "packet_gap": gap, "skipped": skipped,
            "cmd_positions": _NAN26 if command is None else command.positions,
            "cmd_stiffness": _NAN26 if command is None else command.stiffness,
            "com_ref": _telemetry_vector(telemetry, "com"),
            "zmp_ref": _telemetry_vector(telemetry, "zmp_ref"),
            "support": {"left": 0, "right": 1}.get(str(getattr(telemetry, "support", "")), -1),
        }
        if packet is None:
            nan = np.full(N_FSR, np.nan)
            row.update(meas_joints=_NAN26, meas_stiffness=_NAN26, meas_temperature=_NAN26,
                       meas_temperature_status=_NAN26, meas_current=_NAN26,
                       meas_gyro=nan[:3], meas_accel=nan[:3], meas_fsr=nan,
                       meas_torso_angles=nan[:2], meas_battery=nan[:4])
        else:
            frame = packet.frame
            row.update(meas_joints=frame.joint_positions, meas_stiffness=packet.stiffness,
                       meas_temperature=packet.temperature,
                       meas_temperature_status=frame.temperature_status,
                       meas_current=packet.current, meas_gyro=frame.gyro,
                       meas_accel=frame.accel, meas_fsr=frame.fsr,
                       meas_torso_angles=frame.torso_angles,
                       meas_battery=np.array([packet.battery[k] for k in BATTERY_FIELDS]))
        return row


def _telemetry_vector(telemetry: object, name: str) -> np.ndarray:
    """``telemetry.name`` as a (3,) vector padded with NaN (NaN if absent)."""
    out = np.full(3, np.nan)
    value = getattr(telemetry, name, None)
    if value is not None:
        try:
            arr = np.asarray(value, dtype=float).reshape(-1)[:3]
        except (TypeError, ValueError):
            return out
        out[:arr.size] = arr
    return out


@dataclass
class _RunState:
    """Counters of one run."""

    frames: int = 0
    robot_packets: int = 0
    running_frames: int = 0
    ticks: int = 0
    missed: int = 0
    skipped: int = 0
    late_packets: int = 0
    engine_errors: int = 0
    end_reason: str = "stopped"
    malformed: dict[str, int] = field(default_factory=dict)
    reports: dict[str, int] = field(default_factory=dict)
    pending_calls: list[tuple] = field(default_factory=list)
    log: LolaLog = field(default_factory=LolaLog)
