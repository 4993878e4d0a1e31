"""One LoLA run, packet by packet: read, decode, supervise, tick the engine, answer, log.

Per packet (:meth:`Session.run`):

1. read and frame the packet (:class:`~naogait.backends.lola_stream.PacketReader`): bytes
   that arrive together form one read; of k packets in one read the newest is used and the
   older ones are counted as skipped; a read of any other size is a malformed packet;
2. take the walk requests other threads made since the last packet (:class:`Requests`);
3. decode the packet (:func:`~naogait.backends.lola_protocol.decode_sensor_packet`); a
   malformed packet is counted by reason, logged and answered with the last good command;
4. let the :class:`~naogait.backends.lola_safety.SafetySupervisor` check it (fall,
   temperature, chest button);
5. hand the frame, with the walk calls pending, to the engine on its own thread
   (:class:`~naogait.backends.lola_worker.EngineWorker`) and wait for its command until
   ``answer_deadline`` after the packet arrived (the deadline watchdog: 8 ms, so that the
   answer is at LoLA before the next packet is due). A late engine is a missed frame,
   answered with the last good command; while the engine is still busy, the following
   frames are not given to it;
6. send the supervisor's command (ramps, engine command, or safe crouch) with the LEDs of
   the state, and log the frame (:class:`~naogait.backends.lola_log.LolaLog`).
"""

from __future__ import annotations

import logging
import math
import socket
import threading
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from naogait.backends.lola_config import LolaConfig
from naogait.backends.lola_log import BATTERY_FIELDS, LED_STATES, LolaLog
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
from naogait.backends.lola_stream import Disconnected, PacketReader, Silent
from naogait.backends.lola_worker import EngineResult, EngineWorker
from naogait.signals import N_FSR, N_JOINTS, SUPPORT_CODE, JointCommand

logger = logging.getLogger("naogait.backends.lola")

_LOGGED_PER_KIND = 10  # log the first occurrences of each problem, then every 100th
_NAN26 = np.full(N_JOINTS, np.nan)


class Requests:
    """Walk requests from any thread, taken by the loop once per packet.

    The walk asked for (a velocity, a pose to walk to or explicit footsteps) is an engine
    call that waits for the running phase; standing and stopping are calls made at once.
    """

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._walk: tuple | None = None
        self._walk_dirty = False
        self._calls: list[tuple] = []
        self._stop = False

    def _ask(self, walk: tuple) -> None:
        with self._lock:
            self._walk = walk
            self._walk_dirty = True

    def command(self, vx: float, vy: float, vtheta: float) -> None:
        """Walk at (vx, vy, vtheta) [m/s, m/s, rad/s] from the next running frame."""
        self._ask(("command", vx, vy, vtheta))

    def walk_to(self, x: float, y: float, theta: float) -> None:
        """Walk to the pose (x, y, theta) [m, m, rad] from the next running frame."""
        self._ask(("walk_to", x, y, theta))

    def footsteps(self, steps: tuple) -> None:
        """Walk these footsteps from the next running frame."""
        self._ask(("footsteps", steps))

    def _call(self, call: tuple) -> None:
        with self._lock:
            self._walk = None
            self._walk_dirty = False
            self._calls.append(call)

    def stand(self) -> None:
        """Stop walking and stand."""
        self._call(("stand",))

    def stop_walking(self) -> None:
        """Finish the running step, then stand with the feet side by side."""
        self._call(("stop",))

    def request_stop(self) -> None:
        """End the run."""
        with self._lock:
            self._stop = True

    def take(self) -> tuple[bool, list[tuple], tuple | None, bool]:
        """Take the requests: ``(stop, calls, walk, walk_dirty)``.

        Returns:
            The stop flag, the queued engine calls (removed from the queue), the walk asked
            for (an engine call: ``("command", vx, vy, vtheta)``, ``("walk_to", x, y,
            theta)`` or ``("footsteps", steps)``) and whether it has yet to reach the engine.
        """
        with self._lock:
            calls, self._calls = self._calls, []
            return self._stop, calls, self._walk, self._walk_dirty

    def drop_walk(self) -> None:
        """Forget the walk asked for (the robot was told to stand)."""
        with self._lock:
            self._walk, self._walk_dirty = None, False

    def walk_sent(self, walk: tuple) -> None:
        """``walk`` went to the engine: it is no longer pending, unless changed meanwhile."""
        with self._lock:
            if self._walk == walk:
                self._walk_dirty = False


@dataclass
class RunState:
    """Counters of one run."""

    frames: int = 0
    robot_packets: int = 0
    running_frames: int = 0
    ticks: int = 0
    missed: int = 0
    skipped: int = 0
    late_packets: int = 0
    repeated_packets: int = 0
    truncated_packets: int = 0
    engine_errors: int = 0
    end_reason: str = "stopped"
    malformed: dict[str, int] = field(default_factory=dict)
    reports: dict[str, int] = field(default_factory=dict)
    pending_calls: list[tuple] = field(default_factory=list)
    log: LolaLog = field(default_factory=LolaLog)


class Session:
    """The packet loop of one run on a connected socket (see the module docstring).

    Args:
        sock: The connected LoLA socket.
        worker: The engine's thread.
        supervisor: The client's safety state machine (reset by the caller).
        requests: Walk requests from other threads.
        config: Client settings.
        leds: LED frame cache, shared between runs (state, ear progress in tenths) -> frame.
        state: Counters to continue (a session after a reconnection); default new ones.
    """

    def __init__(self, sock: socket.socket, worker: EngineWorker, supervisor: SafetySupervisor,
                 requests: Requests, config: LolaConfig,
                 leds: dict[tuple[str, int], LedFrame], state: RunState | None = None) -> None:
        self.sock = sock
        self.worker = worker
        self.supervisor = supervisor
        self.requests = requests
        self.config = config
        self.state = state if state is not None else RunState()
        self._led_cache = leds

    def run(self, duration: float | None, stop_event: threading.Event | None,
            on_frame: Callable[[], None] | None) -> str:
        """Serve packets until the stop sequence ends or the connection does.

        Args:
            duration: Packets x period from the end of the ramp-up to the stop [s]; None:
                until a stop request.
            stop_event: Setting it requests the stop.
            on_frame: Called after each answered frame.

        Returns:
            Why the run ended (:data:`~naogait.backends.lola_log.END_REASONS`).
        """
        cfg = self.config
        sup = self.supervisor
        state = self.state
        sock, worker = self.sock, self.worker
        reader = PacketReader(sock, cfg)
        run_frames = None if duration is None else round(duration / cfg.period)
        previous_arrival = math.nan
        seq = self.state.frames  # frame numbers stay unique after a reconnection
        recent: deque[bytes] = deque(maxlen=cfg.repeat_window)
        first_frame = state.frames
        while True:
            try:
                raw = reader.read()
            except Disconnected as exc:
                if exc.partial_bytes:
                    state.truncated_packets += 1
                    state.malformed["size"] = state.malformed.get("size", 0) + 1
                    self._report("truncated", "LoLA closed the connection after %d bytes of a "
                                 "packet", exc.partial_bytes)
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
            if raw.data is not None:
                if raw.data in recent:  # LoLA packets carry no sequence number: only a
                    state.repeated_packets += 1  # byte-for-byte repeat can be told
                    self._report("repeated", "LoLA packet repeats one of the last %d",
                                 cfg.repeat_window)
                recent.append(raw.data)

            # requests from other threads
            stop, calls, walk, walk_dirty = self.requests.take()
            stop = stop or (stop_event is not None and stop_event.is_set())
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
                self._report("malformed", "malformed LoLA packet (%s)", exc)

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
                    self.requests.drop_walk()
                    walk, walk_dirty = None, False
                    state.pending_calls.append(("stand",))
            missed = False
            if sup.wants_engine:
                if sup.phase is Phase.RUNNING and walk_dirty and walk is not None:
                    state.pending_calls.append(walk)
                    self.requests.walk_sent(walk)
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
                        self._report("engine_error", "engine tick failed: %r", result.error)
                    engine_command = result.command
                if missed:
                    state.missed += 1
                    self._report("missed", "engine missed the %.1f ms deadline",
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
                on_frame()
            if sup.done:
                return "stopped"
            if sup.phase is Phase.WAITING and (state.frames - first_frame) * cfg.period > (
                    cfg.first_packet_timeout):
                logger.error("no valid LoLA packet in %d packets", state.frames)
                return "no_valid_packet"

    def _leds(self, led_state: str, progress: float) -> LedFrame:
        key = (led_state, round(progress * 10))
        leds = self._led_cache.get(key)
        if leds is None:
            scheme = self.config.leds
            leds = LedFrame.uniform(scheme.colour(led_state), key[1] / 10, scheme.ear_intensity)
            self._led_cache[key] = leds
        return leds

    def _report(self, kind: str, message: str, *args: object) -> None:
        reports = self.state.reports
        count = reports.get(kind, 0) + 1
        reports[kind] = count
        if count <= _LOGGED_PER_KIND or count % 100 == 0:
            logger.warning(message + " [%d so far]", *args, count)

    def _row(self, now: float, packet: LolaSensorPacket | None, reason: int, fresh: bool,
             missed: bool, command: JointCommand | None, tilt: float,
             result: EngineResult | None, walk: np.ndarray, latency: float, gap: float,
             skipped: int) -> dict[str, object]:
        """One frame of the log (the fields of :class:`~naogait.backends.lola_log.LolaLog`)."""
        sup = self.supervisor
        telemetry = None if result is None else result.telemetry
        com_ref, zmp_ref = np.full(3, np.nan), np.full(3, np.nan)
        support = -1
        if telemetry is not None:
            com_ref[:] = telemetry.com
            zmp_ref[:2] = telemetry.zmp_ref
            support = SUPPORT_CODE.get(telemetry.support, -1)
        row: dict[str, object] = {
            "time": now, "walk_command": walk, "packet_ok": packet is not None,
            "fresh": fresh, "missed": missed, "malformed_reason": reason,
            "phase": sup.phase.value, "led_state": LED_STATES.index(sup.led_state),
            "tilt": tilt, "engine_tick": math.nan if result is None else result.duration,
            "answer_latency": latency, "packet_gap": gap, "skipped": skipped,
            "cmd_positions": _NAN26 if command is None else command.positions,
            "cmd_stiffness": _NAN26 if command is None else command.stiffness,
            "com_ref": com_ref, "zmp_ref": zmp_ref, "support": support,
        }  # fmt: skip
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
