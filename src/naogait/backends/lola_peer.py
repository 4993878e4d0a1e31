"""The simulated NAO behind a LoLA-compatible socket, so any LoLA client can be tested on it.

:class:`LolaPeer` plays LoLA's part (``shared/nao/lola.md``) for a simulation that offers the
low-level backend interface of :class:`naogait.sim.plant.Plant` (``reset()``,
``sensor_frame()``, ``apply(cmd)``, ``advance()``, ``time``, ``fallen``, ``fall_time``,
``period``; :class:`SimulatedRobot`). Each cycle:

1. ``sim.sensor_frame()`` (through the reality gap) becomes an 896-byte sensor packet in
   LoLA's raw conventions (accelerometer pointing like gravity, FSR in kg, ``Status`` as
   integers, LoLA joint order) and is sent to the client;
2. the client's actuator maps are read; the newest valid one becomes the command, which
   ``sim.apply`` passes through the reality gap (command delay, soft servos). Without a new
   valid map the previous command is held, as LoLA holds its last actuator values; a map that
   LoLA would refuse (unknown key, wrong length, non-finite value, stiffness outside [0, 1])
   is counted and dropped;
3. ``sim.advance()`` simulates one 12 ms period.

Two pacings. ``realtime=False`` (lockstep, the default): simulated time only; after each
packet the peer waits for one answer (up to ``answer_timeout`` of wall time), so a slow
client slows the simulation instead of missing frames and results do not depend on the
machine. ``realtime=True``: packets leave every 12 ms of wall clock and an answer is awaited
for at most ``answer_window`` after each packet, as on the robot. LoLA messages carry no
sequence number: an answer that comes after its window is applied in the next cycle unless
that cycle's own answer arrives in time.

Readings the simulation does not model are reported as documented constants
(:class:`PeerConfig`): motor temperature, current, battery, sonar, touch (all released).

The peer serves one client at a time, like LoLA. When the client leaves, the peer holds the
last command; in real time the simulation keeps running while it waits for the next client,
in lockstep it pauses.

This module imports no simulator itself; ``naogait sim-lola`` builds the simulation.
"""

from __future__ import annotations

import contextlib
import logging
import math
import os
import socket
import stat
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

import msgpack
import numpy as np

from naogait.backends.lola_config import LolaConfig
from naogait.backends.lola_protocol import (
    LedFrame,
    MalformedPacket,
    actuator_packet_from_map,
    pack_sensor_map,
    sensor_map,
)
from naogait.errors import InvalidInput
from naogait.signals import N_JOINTS, JointCommand, SensorFrame

logger = logging.getLogger("naogait.backends.lola_peer")


class SimulatedRobot(Protocol):
    """The low-level backend interface of :class:`naogait.sim.plant.Plant` the peer drives.

    :class:`naogait.sim.Simulation` is a :class:`~naogait.sim.plant.Plant`.
    """

    period: float

    @property
    def time(self) -> float:
        """Simulated time [s]."""

    @property
    def fallen(self) -> bool:
        """The robot has fallen."""

    @property
    def fall_time(self) -> float | None:
        """Time of the fall [s], ``None`` before any."""

    def reset(self) -> None:
        """Stand the robot in its start pose."""

    def sensor_frame(self) -> SensorFrame:
        """This cycle's readings through the reality gap."""

    def apply(self, command: JointCommand) -> bool:
        """Send a command through the reality gap."""

    def advance(self) -> None:
        """Simulate one period."""


@dataclass(frozen=True)
class PeerConfig:
    """Settings of the simulated LoLA.

    Attributes:
        socket_path: Where to serve (LoLA's path on the robot by default).
        realtime: Pace packets to the wall clock (else lockstep in simulated time).
        answer_timeout: Lockstep: longest wall-clock wait for an answer before the cycle goes
            on with the held command [s]; long, since a slow client only slows the test.
        answer_window: Real time: answers are read until this long after a packet was sent
            [s]; the rest of the 12 ms cycle is left for the physics (about 3 ms here).
        accept_timeout: Longest wait for a client [s]; None waits forever.
        reset_on_connect: Reset the simulation (and settle again) for every new client, not
            only the first: each client finds the robot standing (for campaigns, benches).
        settle_time: Simulated time the robot stands, holding its reset pose, before the first
            packet [s]. On the robot LoLA's client connects to a NAO that has been powered
            for a while; this lets the contacts settle and the inertial board's angle filter
            converge (6 of its 0.5 s time constants in the thesis preset).
        wire: Raw conventions of the packets (accelerometer sign, FSR unit, battery layout).
            The defaults are the documented LoLA ones.
        temperature: Reported motor temperature [deg C]; not simulated (a NAO after warm-up).
        battery: Reported ``charge`` (0..1), ``status`` (bits), ``current`` [A],
            ``temperature`` [deg C]; not simulated (full battery, discharging at 1 A).
        sonar: Reported echo distances left, right [m]; not simulated (nothing in range).
        robot_config: Body ID, body version, head ID, head version (20 and 5 characters,
            like a V6, so the packet is exactly 896 bytes without padding).
        max_answer_bytes: Buffer for unread answer bytes; beyond it they are discarded as
            garbage [bytes].
    """

    socket_path: str = "/tmp/robocup"
    realtime: bool = False
    answer_timeout: float = 1.0
    answer_window: float = 0.009
    accept_timeout: float | None = None
    reset_on_connect: bool = False
    settle_time: float = 3.0
    wire: LolaConfig = field(default_factory=LolaConfig)
    temperature: float = 35.0
    battery: tuple[tuple[str, float], ...] = (("charge", 1.0), ("status", 0.0),
                                              ("current", -1.0), ("temperature", 30.0))
    sonar: tuple[float, float] = (5.0, 5.0)
    robot_config: tuple[str, str, str, str] = ("SIMULATEDNAOBODY0001", "6.0.0",
                                               "SIMULATEDNAOHEAD0001", "6.0.0")
    max_answer_bytes: int = 65536

    def __post_init__(self) -> None:
        for name in ("answer_timeout", "answer_window"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
                raise InvalidInput(f"PeerConfig.{name} must be a finite number > 0 [s], "
                                   f"got {value!r}")
        if not (math.isfinite(self.settle_time) and self.settle_time >= 0):
            raise InvalidInput(f"PeerConfig.settle_time must be a finite number >= 0 [s], "
                               f"got {self.settle_time!r}")
        if self.accept_timeout is not None and not self.accept_timeout > 0:
            raise InvalidInput("PeerConfig.accept_timeout must be > 0 [s] or None, "
                               f"got {self.accept_timeout!r}")


@dataclass
class PeerResult:
    """What happened while serving.

    Attributes:
        frames: Sensor packets sent (= simulated periods).
        answers: Actuator maps received.
        applied: Cycles that applied a new valid map.
        held: Cycles without a new valid map (the previous command held).
        bad_packets: Maps refused (or undecodable bytes discarded), truncated ones included.
        truncated: Answers cut short by the client leaving (counted in ``bad_packets`` too).
        clients: Clients served.
        disconnects: Clients that left.
        overruns: Real time: cycles that started late by more than a period.
        sim_time: Simulated time at the end [s].
        fell: The simulated robot fell.
        fall_time: When [s], or None.
        leds: The last LEDs received, or None.
        command_safety: What the simulation's command policy did
            (:class:`~naogait.command_safety.SafetyCounts`), if the simulation reports it.
    """

    frames: int = 0
    answers: int = 0
    applied: int = 0
    held: int = 0
    bad_packets: int = 0
    truncated: int = 0
    clients: int = 0
    disconnects: int = 0
    overruns: int = 0
    sim_time: float = 0.0
    fell: bool = False
    fall_time: float | None = None
    leds: LedFrame | None = None
    command_safety: dict[str, int] | None = None

    def summary(self) -> dict[str, Any]:
        """The counters as a JSON-friendly mapping."""
        return {"frames": self.frames, "answers": self.answers, "applied": self.applied,
                "held": self.held, "bad_packets": self.bad_packets,
                "truncated": self.truncated, "clients": self.clients,
                "disconnects": self.disconnects, "overruns": self.overruns,
                "sim_time": self.sim_time, "fell": self.fell, "fall_time": self.fall_time,
                "command_safety": self.command_safety}


class _Gone(Exception):
    """The client left."""


class LolaPeer:
    """Serve a simulated NAO on a LoLA socket (see the module docstring)."""

    def __init__(self, sim: SimulatedRobot, config: PeerConfig | None = None,
                 initial_stiffness: np.ndarray | None = None) -> None:
        """Create the peer (nothing is bound yet).

        Args:
            sim: The simulation (its ``period`` must be LoLA's 12 ms cycle).
            config: Peer settings.
            initial_stiffness: Stiffness reported before the first command, NAOqi order
                (26,); default what :class:`naogait.sim.Simulation` holds after ``reset()``.

        Raises:
            InvalidInput: The simulation's period differs from ``config.wire.period``.
        """
        self.config = config or PeerConfig()
        period = float(sim.period)
        if not math.isclose(period, self.config.wire.period, rel_tol=1e-9):
            raise InvalidInput(f"sim.period must be the LoLA cycle {self.config.wire.period} s, "
                               f"got {period!r}")
        self.sim = sim
        if initial_stiffness is None:
            from naogait.sim import DEFAULT_STIFFNESS

            initial_stiffness = DEFAULT_STIFFNESS
        self._initial_stiffness = np.array(initial_stiffness, dtype=float).reshape(N_JOINTS)
        self.result = PeerResult()
        self.ready = threading.Event()  # set once the socket accepts connections
        self._stop = threading.Event()

    def stop(self) -> None:
        """Ask :meth:`serve` to return at the end of the current cycle (any thread)."""
        self._stop.set()

    def serve(self, duration: float | None = None, max_clients: int | None = None,
              ) -> PeerResult:
        """Bind the socket, reset the simulation and serve until done.

        Args:
            duration: Stop after this many seconds of packets (simulated time after the
                settling) [s]; None: until :meth:`stop`.
            max_clients: Stop when this many clients have left; None: keep accepting.

        Returns:
            The counters (also in :attr:`result`).

        Raises:
            InvalidInput: ``socket_path`` exists and is not a socket.
        """
        cfg = self.config
        listener = _bind(cfg.socket_path)
        self._start_robot()
        self._sent_since_connect = 0
        n_frames = None if duration is None else round(duration / self.sim.period)
        self.ready.set()
        try:
            self._run(listener, n_frames, max_clients)
        finally:
            listener.close()
            with contextlib.suppress(FileNotFoundError):
                os.unlink(cfg.socket_path)
        res = self.result
        res.sim_time = float(self.sim.time)
        res.fell = bool(self.sim.fallen)
        res.fall_time = self.sim.fall_time
        counts = getattr(self.sim, "safety_counts", None)
        res.command_safety = None if counts is None else counts.as_dict()
        return res

    # ------------------------------------------------------------------ the loop
    def _start_robot(self) -> None:
        """Reset the simulation and let the robot stand for ``settle_time``."""
        self.sim.reset()
        for _ in range(round(self.config.settle_time / self.sim.period)):
            self.sim.sensor_frame()  # the sensor pipeline (filters, delays) runs as well
            self.sim.advance()
        self._stiffness = self._initial_stiffness.copy()

    def _run(self, listener: socket.socket, n_frames: int | None,
             max_clients: int | None) -> None:
        cfg = self.config
        res = self.result
        period = self.sim.period
        conn: socket.socket | None = None
        t_next = time.perf_counter()
        while not self._stop.is_set():
            if n_frames is not None and res.frames >= n_frames:
                break
            if max_clients is not None and res.disconnects >= max_clients:
                break
            if conn is None:
                running_alone = cfg.realtime and res.frames > 0
                conn = self._accept(listener, wait=not running_alone)
                if conn is None:
                    if running_alone:  # nobody connected, but the robot goes on
                        t_next = self._pace(t_next, period)
                        self._advance(None)
                        continue
                    if cfg.accept_timeout is not None:
                        break
                    continue
                t_next = time.perf_counter()
            if cfg.realtime:
                t_next = self._pace(t_next, period)
            try:
                command = self._exchange(conn)
            except _Gone as exc:
                res.disconnects += 1
                logger.info("client left after %d packets (%s)", self._sent_since_connect, exc)
                conn.close()
                conn = None
                if cfg.realtime:
                    self._advance(None)
                continue
            self._advance(command)
        if conn is not None:
            conn.close()

    def _exchange(self, conn: socket.socket) -> JointCommand | None:
        """Send this cycle's packet and collect the answer (see the module docstring).

        Answers already waiting (late ones, for earlier packets) are read first, so that they
        cannot pass for this packet's answer; then the peer waits for one new answer.

        Returns:
            The newest valid command: this packet's answer, else a late one, else None.

        Raises:
            _Gone: The client closed the connection, reset it or stopped reading.
        """
        cfg = self.config
        late, _ = self._read_answers(conn, deadline=None)
        packet = self._sensor_packet()
        conn.settimeout(cfg.answer_timeout)
        try:
            conn.sendall(packet)
        except TimeoutError:
            raise _Gone("the client stopped reading") from None
        except (BrokenPipeError, ConnectionResetError) as exc:
            raise _Gone(str(exc)) from None
        self.result.frames += 1
        self._sent_since_connect += 1
        window = cfg.answer_window if cfg.realtime else cfg.answer_timeout
        newest, _ = self._read_answers(conn, deadline=time.perf_counter() + window)
        return newest if newest is not None else late

    def _advance(self, command: JointCommand | None) -> None:
        res = self.result
        if command is None:
            res.held += 1
        else:
            res.applied += 1
            self.sim.apply(command)
            self._stiffness = command.stiffness.copy()
        self.sim.advance()

    def _pace(self, t_next: float, period: float) -> float:
        """Sleep until ``t_next``; return the next cycle's start (counting overruns)."""
        now = time.perf_counter()
        if now < t_next:
            time.sleep(t_next - now)
        elif now - t_next > period:
            self.result.overruns += 1
            return now + period  # start afresh rather than send a burst to catch up
        return t_next + period

    def _accept(self, listener: socket.socket, wait: bool) -> socket.socket | None:
        """A new client; None after ``accept_timeout`` (0.1 s slices if None), or at once."""
        if not wait:
            listener.settimeout(0.0)
        else:
            timeout = self.config.accept_timeout
            listener.settimeout(0.1 if timeout is None else timeout)
        try:
            conn, _ = listener.accept()
        except (TimeoutError, BlockingIOError):
            return None
        self.result.clients += 1
        if self.config.reset_on_connect and self.result.clients > 1:
            self._start_robot()
        self._new_unpacker()
        self._sent_since_connect = 0
        logger.info("client connected")
        return conn

    def _sensor_packet(self) -> bytes:
        cfg = self.config
        frame = self.sim.sensor_frame()
        angles = frame.torso_angles
        if not np.all(np.isfinite(angles)):
            # the IMU board always reports angles; without them, tilt from the accelerometer
            a = frame.accel
            angles = np.array([math.atan2(a[1], a[2]),
                               math.atan2(-a[0], math.hypot(a[1], a[2]))])
            frame = SensorFrame(time=frame.time, joint_positions=frame.joint_positions,
                                gyro=frame.gyro, accel=frame.accel, fsr=frame.fsr,
                                torso_angles=angles, temperature_status=frame.temperature_status,
                                chest_button=frame.chest_button)
        message = sensor_map(frame, cfg.wire, stiffness=self._stiffness,
                             temperature=cfg.temperature, current=0.0,
                             battery=dict(cfg.battery), sonar=cfg.sonar,
                             robot_config=cfg.robot_config)
        return pack_sensor_map(message)

    def _read_answers(self, conn: socket.socket, deadline: float | None,
                      ) -> tuple[JointCommand | None, int]:
        """Read answers until one arrives or ``deadline`` passes (None: only what is waiting).

        Returns:
            The newest valid command read (or None) and the number of messages read.

        Raises:
            _Gone: The client closed or reset the connection.
        """
        res = self.result
        newest: JointCommand | None = None
        count = 0
        while True:
            if deadline is None:
                conn.settimeout(0.0)
            else:
                remaining = deadline - time.perf_counter()
                if count or remaining <= 0.0:
                    return newest, count
                conn.settimeout(remaining)
            try:
                chunk = conn.recv(65536)
            except (TimeoutError, BlockingIOError):
                if deadline is None:
                    return newest, count
                continue
            except (ConnectionResetError, BrokenPipeError) as exc:
                self._count_truncated()
                raise _Gone(str(exc)) from None
            if not chunk:
                self._count_truncated()
                raise _Gone("closed by the client")
            try:
                self._fed += len(chunk)
                self._unpacker.feed(chunk)
                for message in self._unpacker:
                    res.answers += 1
                    count += 1
                    try:
                        if not isinstance(message, dict):
                            raise MalformedPacket("undecodable", "an answer must be a map")
                        packet = actuator_packet_from_map(message)
                    except MalformedPacket as exc:
                        res.bad_packets += 1
                        logger.warning("refused actuator packet: %s", exc)
                        continue
                    newest = packet.command
                    if packet.leds is not None:
                        res.leds = packet.leds
            except (msgpack.UnpackException, ValueError) as exc:
                res.bad_packets += 1
                count += 1
                logger.warning("undecodable bytes from the client discarded: %s", exc)
                self._new_unpacker()

    def _new_unpacker(self) -> None:
        """A fresh answer decoder (a new client, or after undecodable bytes)."""
        self._unpacker = msgpack.Unpacker(raw=False, strict_map_key=True,
                                          max_buffer_size=self.config.max_answer_bytes)
        self._fed = 0

    def _count_truncated(self) -> None:
        """The client left in the middle of an answer: count the partial map as refused."""
        if self._fed > self._unpacker.tell():
            self.result.bad_packets += 1
            self.result.truncated += 1
            logger.warning("client left after %d bytes of an answer",
                           self._fed - self._unpacker.tell())


def _bind(path: str) -> socket.socket:
    """A listening Unix socket at ``path``; a stale socket file there is replaced.

    Raises:
        InvalidInput: ``path`` exists and is not a socket.
    """
    p = Path(path)
    if p.exists() or p.is_symlink():
        if not stat.S_ISSOCK(p.lstat().st_mode):
            raise InvalidInput(f"socket_path {path!r} exists and is not a socket")
        p.unlink()
    listener = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    listener.bind(path)
    listener.listen(1)
    return listener
