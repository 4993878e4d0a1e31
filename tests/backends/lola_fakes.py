"""Test doubles for the LoLA backend: a stand-in engine and a small fake LoLA server."""

from __future__ import annotations

import socket
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import msgpack
import numpy as np

from naogait.backends.lola_config import LolaConfig
from naogait.backends.lola_protocol import pack_sensor_map, sensor_map
from naogait.model.joints import JOINT_INDEX, JOINT_NAMES, naoqi_from_lola
from naogait.model.postures import WALKING_STIFFNESS
from naogait.signals import JointCommand, SensorFrame
from naogait.walk.command import WalkCommand

N = len(JOINT_NAMES)
#: The stand-in engine writes TICK_MARK * tick index into HeadYaw (LoLA index 0).
TICK_MARK = 0.001


def tick_of(message: dict) -> int:
    """Which stand-in engine tick produced an actuator map (valid while running)."""
    return round(message["Position"][0] / TICK_MARK)


def stance() -> np.ndarray:
    """A bent-knee standing pose (NAOqi order) used by the stand-in engine."""
    q = np.zeros(N)
    for s in "LR":
        q[JOINT_INDEX[f"{s}HipPitch"]] = -0.45
        q[JOINT_INDEX[f"{s}KneePitch"]] = 0.9
        q[JOINT_INDEX[f"{s}AnklePitch"]] = -0.45
        q[JOINT_INDEX[f"{s}ShoulderPitch"]] = 1.4
    q[JOINT_INDEX["LElbowRoll"]] = -0.4
    q[JOINT_INDEX["RElbowRoll"]] = 0.4
    return q


def engine_stiffness() -> np.ndarray:
    """The walking stiffness: 0.7 on the legs, 0.3 elsewhere (thesis 3.4.2)."""
    return np.array([WALKING_STIFFNESS[name] for name in JOINT_NAMES])


class FakeEngine:
    """An engine (``naogait.signals.Engine``) with behaviour scripted per tick index.

    It has no stance, telemetry or holding model.

    Attributes:
        stall: tick index -> seconds to sleep inside that tick.
        nan_ticks: tick indices that return NaN positions.
        raise_ticks: tick indices that raise RuntimeError.
        fallen_from: from this tick on, the state is ``"fallen"``.
    """

    stance = None
    telemetry = None
    holding_command = None

    def __init__(self, period: float = 0.012) -> None:
        self.period = period
        self.stall: dict[int, float] = {}
        self.nan_ticks: set[int] = set()
        self.raise_ticks: set[int] = set()
        self.fallen_from: int | None = None
        self.ticks = 0
        self.walking = False
        self.calls: list[tuple] = []  # (tick index when applied, call)
        self.frames: list[SensorFrame | None] = []
        self.thread_ids: set[int] = set()
        self.q0 = stance()
        self.kp = engine_stiffness()

    def command(self, vx: float, vy: float, vtheta: float) -> WalkCommand:
        self.calls.append((self.ticks, ("command", vx, vy, vtheta)))
        self.walking = any(v != 0.0 for v in (vx, vy, vtheta))
        return WalkCommand(vx, vy, vtheta)

    def stand(self) -> None:
        self.calls.append((self.ticks, ("stand",)))
        self.walking = False

    def walk_to(self, x: float, y: float, theta: float) -> None:
        self.calls.append((self.ticks, ("walk_to", x, y, theta)))
        self.walking = True

    def set_footsteps(self, steps) -> None:
        self.calls.append((self.ticks, ("footsteps", tuple(steps))))
        self.walking = True

    def stop(self) -> None:
        self.calls.append((self.ticks, ("stop",)))
        self.walking = False

    def tick(self, frame: SensorFrame | None) -> JointCommand:
        i = self.ticks
        self.ticks += 1
        self.thread_ids.add(threading.get_ident())
        self.frames.append(frame)
        if i in self.stall:
            time.sleep(self.stall[i])
        if i in self.raise_ticks:
            raise RuntimeError(f"scripted failure at tick {i}")
        q = self.q0.copy()
        q[JOINT_INDEX["HeadYaw"]] = TICK_MARK * i  # which tick a command came from
        if self.walking:
            q[JOINT_INDEX["LHipRoll"]] = 0.05 * np.sin(2 * np.pi * i * self.period)
        if i in self.nan_ticks:
            q[3] = np.nan
        state = "walking" if self.walking else "standing"
        if self.fallen_from is not None and i >= self.fallen_from:
            state = "fallen"
        return JointCommand(positions=q, stiffness=self.kp.copy(), state=state)

    def reset(self) -> None:
        self.ticks = 0


@dataclass
class RobotState:
    """What the fake robot reports; by default it follows its commands perfectly."""

    q: np.ndarray = field(default_factory=lambda: stance() * 0.5)
    stiffness: np.ndarray = field(default_factory=lambda: np.zeros(N))
    torso_angles: np.ndarray = field(default_factory=lambda: np.zeros(2))
    status: np.ndarray = field(default_factory=lambda: np.zeros(N))
    chest: bool = False


def sensor_packet(robot: RobotState, config: LolaConfig | None = None) -> bytes:
    """An 896-byte packet describing ``robot`` (upright: raw accel z = -9.81)."""
    config = config or LolaConfig()
    frame = SensorFrame(time=0.0, joint_positions=robot.q, gyro=np.zeros(3),
                        accel=np.array([0.0, 0.0, 9.81]), fsr=np.full(8, 12.0),
                        torso_angles=robot.torso_angles, temperature_status=robot.status,
                        chest_button=robot.chest)
    return pack_sensor_map(sensor_map(frame, config, stiffness=robot.stiffness))


@dataclass
class Answer:
    """One actuator packet the server received, after sensor packet ``after``."""

    after: int
    raw: bytes
    message: dict


class FakeLolaServer:
    """A fake LoLA serving one client on a Unix socket, on its own thread.

    Lockstep: it sends packet i, waits up to ``answer_timeout`` for one answer, then moves on
    (the real LoLA is periodic; lockstep keeps the tests independent of machine speed).

    ``script(i, robot) -> bytes | str | None`` makes packet i (None: close the connection;
    ``"silence"``: stay connected but send nothing for 1 s, then close). A packet usually
    describes ``robot``, which follows the received commands. ``gap`` [s] is a pause between an
    answer and the next packet, ``first_delay`` [s] one before the first packet.
    """

    def __init__(self, path: str, script: Callable[[int, RobotState], bytes | str | None],
                 answer_timeout: float = 0.5, follow: bool = True, gap: float = 0.0,
                 first_delay: float = 0.0) -> None:
        self.path = path
        self.gap = gap
        self.first_delay = first_delay
        self.script = script
        self.answer_timeout = answer_timeout
        self.follow = follow
        self.robot = RobotState()
        self.answers: list[Answer] = []
        self.sent = 0
        self.error: BaseException | None = None
        self._listener = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        self._listener.bind(path)
        self._listener.listen(1)
        self._thread = threading.Thread(target=self._serve, daemon=True)
        self._thread.start()

    def join(self, timeout: float = 30.0) -> None:
        self._thread.join(timeout)
        self._listener.close()
        if self.error is not None:
            raise self.error

    def _serve(self) -> None:
        try:
            self._listener.settimeout(10.0)
            conn, _ = self._listener.accept()
            with conn:
                self._lockstep(conn)
        except BaseException as exc:  # reported by join()
            self.error = exc

    def _lockstep(self, conn: socket.socket) -> None:
        unpacker = msgpack.Unpacker(raw=False)
        pending = b""
        consumed = 0
        i = 0
        while True:
            if self.gap and i:
                time.sleep(self.gap)
            if self.first_delay and not i:
                time.sleep(self.first_delay)
            data = self.script(i, self.robot)
            if data is None:
                return
            if data == "silence":
                time.sleep(1.0)
                return
            try:
                conn.sendall(data)
            except (BrokenPipeError, ConnectionResetError):
                return
            self.sent += 1
            deadline = time.monotonic() + self.answer_timeout
            got = False
            while not got:
                remaining = deadline - time.monotonic()
                if remaining <= 0:
                    break
                conn.settimeout(remaining)
                try:
                    chunk = conn.recv(65536)
                except TimeoutError:
                    break
                except ConnectionResetError:
                    return
                if not chunk:
                    return
                pending += chunk
                unpacker.feed(chunk)
                for message in unpacker:
                    end = unpacker.tell()
                    raw, pending = pending[:end - consumed], pending[end - consumed:]
                    consumed = end
                    self.answers.append(Answer(i, raw, message))
                    got = True
                    if self.follow:
                        self._follow(message)
            i += 1

    def _follow(self, message: dict) -> None:
        self.robot.q = naoqi_from_lola(np.array(message["Position"]))
        self.robot.stiffness = naoqi_from_lola(np.array(message["Stiffness"]))


class FakeSim:
    """The low-level interface of ``naogait.sim.Simulation`` with a perfect, lag-free robot."""

    def __init__(self, period: float = 0.012) -> None:
        self.period = period
        self.applied: list[JointCommand] = []
        self.reset()

    def reset(self) -> None:
        self.tick = 0
        self.q = stance()
        self.applied.clear()
        self.advances = 0

    @property
    def time(self) -> float:
        return self.tick * self.period

    @property
    def fallen(self) -> bool:
        return False

    @property
    def fall_time(self) -> float | None:
        return None

    def sensor_frame(self) -> SensorFrame:
        fsr = np.array([10.0, 11.0, 12.0, 13.0, 14.0, 15.0, 16.0, 17.0])
        return SensorFrame(time=self.time, joint_positions=self.q, gyro=[0.01, 0.02, 0.03],
                           accel=[0.1, 0.2, 9.81], fsr=fsr, torso_angles=[0.01, -0.02])

    def apply(self, command: JointCommand) -> bool:
        self.applied.append(command)
        self.q = command.positions.copy()
        return True

    def advance(self) -> None:
        self.tick += 1
        self.advances += 1
