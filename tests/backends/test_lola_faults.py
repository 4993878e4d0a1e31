"""LoLA faults, one test each with counts: the client and the simulated LoLA survive a fault
or stop safely (crouch, release) and report it.

A scripted LoLA (:class:`ScriptedLola`) plays a list of steps on a real Unix socket: a packet
answered in lockstep, raw bytes, a pause, a close, a restart. Lockstep keeps every count
independent of the machine's speed; waits are generous deadlines, never asserted times.
"""

from __future__ import annotations

import contextlib
import dataclasses
import os
import shutil
import socket
import tempfile
import threading
import time
from pathlib import Path

import msgpack
import numpy as np
import pytest
from lola_fakes import FakeEngine, FakeSim, RobotState, sensor_packet, stance

from naogait.backends.lola import LolaClient, LolaConfig, crouch_pose
from naogait.backends.lola_peer import LolaPeer, PeerConfig
from naogait.backends.lola_protocol import LedFrame, encode_actuator_packet
from naogait.backends.lola_safety import smoothstep
from naogait.model.joints import JOINT_INDEX, naoqi_from_lola
from naogait.signals import JointCommand

CFG = LolaConfig(ramp_up_duration=0.12, crouch_duration=0.06, release_duration=0.036,
                 safe_crouch_duration=0.036, stop_walk_timeout=0.12, answer_deadline=0.03,
                 silence_timeout=2.0, connect_timeout=5.0, reconnect_timeout=0.3)
RAMP = 10  # frames of CFG.ramp_up_duration
SAFE = 3  # frames of CFG.safe_crouch_duration
RELEASE = 3  # frames of CFG.release_duration


@pytest.fixture
def sock_path():
    d = tempfile.mkdtemp(prefix="fault", dir="/tmp")  # short: Unix socket paths max 107 bytes
    yield str(Path(d) / "robocup")
    shutil.rmtree(d, ignore_errors=True)


def packets(n: int, start: int = 0) -> list[tuple[str, bytes]]:
    """``n`` distinct packets of a standing robot (HeadPitch differs by 1e-4 rad each)."""
    out = []
    for i in range(start, start + n):
        q = stance()
        q[JOINT_INDEX["HeadPitch"]] = 1e-4 * i
        out.append(("packet", sensor_packet(RobotState(q=q, stiffness=np.full(26, 0.5)))))
    return out


class ScriptedLola(threading.Thread):
    """A LoLA that plays ``steps`` to one client (then to the next after a restart).

    Steps: ``("packet", data)`` sends and waits (up to 5 s) for one answer;
    ``("raw", data)`` sends without waiting; ``("pause", s)``; ``("close",)`` closes the
    connection and the socket; ``("restart", s)`` closes both, stays away ``s`` seconds and
    serves the next client. ``rounds`` holds the answers (maps) of each connection.
    """

    def __init__(self, path: str, steps: list[tuple]) -> None:
        super().__init__(daemon=True)
        self.path = path
        self.steps = steps
        self.rounds: list[list[dict]] = [[]]
        self.error: BaseException | None = None
        self._listener = self._bind()
        self.start()

    def _bind(self) -> socket.socket:
        listener = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        listener.bind(self.path)
        listener.listen(1)
        listener.settimeout(10.0)
        return listener

    def _close(self, conn: socket.socket | None) -> None:
        if conn is not None:
            conn.close()
        self._listener.close()
        with contextlib.suppress(FileNotFoundError):
            os.unlink(self.path)

    def run(self) -> None:
        conn: socket.socket | None = None
        try:
            conn, _ = self._listener.accept()
            unpacker = msgpack.Unpacker(raw=False)
            for step in self.steps:
                kind = step[0]
                if kind == "packet":
                    try:
                        conn.sendall(step[1])
                    except (BrokenPipeError, ConnectionResetError):
                        return  # the client has finished
                    self._answer(conn, unpacker)
                elif kind == "raw":
                    conn.sendall(step[1])
                elif kind == "pause":
                    time.sleep(step[1])
                elif kind == "close":
                    self._close(conn)
                    return
                elif kind == "restart":
                    self._close(conn)
                    time.sleep(step[1])
                    self._listener = self._bind()
                    conn, _ = self._listener.accept()
                    unpacker = msgpack.Unpacker(raw=False)
                    self.rounds.append([])
            self._drain(conn, unpacker)
        except BaseException as exc:  # reported by join()
            self.error = exc
        finally:
            self._close(conn)

    def _answer(self, conn: socket.socket, unpacker: msgpack.Unpacker) -> None:
        conn.settimeout(5.0)
        while True:
            try:
                chunk = conn.recv(65536)
            except (TimeoutError, ConnectionResetError):
                return
            if not chunk:
                return
            unpacker.feed(chunk)
            got = list(unpacker)
            self.rounds[-1].extend(got)
            if got:
                return

    def _drain(self, conn: socket.socket, unpacker: msgpack.Unpacker) -> None:
        """Wait (up to 5 s) for the client to close, keeping its last answers."""
        conn.settimeout(5.0)
        with contextlib.suppress(TimeoutError, ConnectionResetError):
            while chunk := conn.recv(65536):
                unpacker.feed(chunk)
                self.rounds[-1].extend(unpacker)

    def finish(self) -> None:
        self.join(30.0)
        if self.error is not None:
            raise self.error


def run(path: str, steps: list[tuple], engine: FakeEngine | None = None, **config):
    lola = ScriptedLola(path, steps)
    client = LolaClient(engine or FakeEngine(), dataclasses.replace(CFG, socket_path=path,
                                                                    **config))
    client.command(0.1, 0.0, 0.0)
    result = client.run()
    lola.finish()
    return result, lola


def test_server_restart_after_200_frames_crouches_from_the_measured_pose_and_reports(
        sock_path):
    """LoLA goes away for 0.2 s after 200 frames and comes back: one reconnection, the
    robot crouched from where it stands and released, the run reported as a restart."""
    steps = [*packets(200), ("restart", 0.2), *packets(40, start=200)]
    result, lola = run(sock_path, steps, reconnect_timeout=5.0)
    assert result.reconnects == 1 and result.end_reason == "server_restart"
    assert result.safe_reason == "server_restart" and result.final_phase == "done"
    before, after = lola.rounds
    assert len(before) == 200  # every frame before the restart answered
    # after it: the safe crouch, then the release; the engine is not resumed
    assert len(after) == SAFE + RELEASE
    first = naoqi_from_lola(np.array(after[0]["Position"]))
    measured = stance()
    measured[JOINT_INDEX["HeadPitch"]] = 1e-4 * 200  # the first packet after the restart
    s = smoothstep(1 / SAFE)  # the first safe-crouch frame, from the measured pose
    np.testing.assert_allclose(first, measured + s * (crouch_pose() - measured), atol=1e-5)
    assert max(after[0]["Stiffness"]) <= 0.5 + 1e-6  # never above the measured stiffness
    np.testing.assert_allclose(naoqi_from_lola(np.array(after[-1]["Position"])),
                               crouch_pose(), atol=1e-6)
    assert max(after[-1]["Stiffness"]) == 0.0
    assert result.frames == 200 + len(after) and result.summary()["reconnects"] == 1


def test_server_that_does_not_come_back_ends_the_run_disconnected(sock_path):
    result, lola = run(sock_path, [*packets(50), ("close",)])
    assert result.end_reason == "disconnected" and result.reconnects == 0
    assert len(lola.rounds[0]) == 50 and result.frames == 50


def test_socket_closed_mid_frame_counts_a_truncated_packet(sock_path):
    half = packets(1, start=999)[0][1][:448]
    result, lola = run(sock_path, [*packets(30), ("raw", half), ("close",)])
    assert result.truncated_packets == 1 and result.malformed == {"size": 1}
    assert result.end_reason == "disconnected" and len(lola.rounds[0]) == 30


def test_truncated_garbage_and_oversized_packets_are_answered_with_the_last_command(
        sock_path):
    good = packets(30)
    oversized = msgpack.packb({"Position": [0.0] * 400})  # a map beyond 896 bytes
    assert len(oversized) > 896
    bad = [("packet", good[0][1][:500]), ("packet", os.urandom(896)),
           ("packet", oversized), ("packet", b"\xc1" * 1792)]
    result, lola = run(sock_path, [*good, *bad, *packets(20, start=30), ("close",)])
    assert result.malformed == {"size": 2, "undecodable": 2}
    assert result.skipped_packets == 1  # 1792 bytes: two packets, the older one dropped
    answers = lola.rounds[0]
    assert len(answers) == 30 + len(bad) + 20  # every read answered
    for k in range(30, 30 + len(bad)):  # with the command before the bad ones
        assert answers[k]["Position"] == answers[29]["Position"]
    assert result.safe_reason is None  # 4 stale frames < max_stale_frames + 1


def test_late_packets_are_counted_and_survived(sock_path):
    steps = packets(30)
    for k in (15, 20, 25):
        steps.insert(k, ("pause", 0.05))  # 50 ms instead of lockstep: over 1.1 x 12 ms
    result, lola = run(sock_path, [*steps, ("close",)])
    assert result.late_packets >= 3  # a loaded machine may add more, never fewer
    assert len(lola.rounds[0]) == 30 and result.safe_reason is None


def test_repeated_and_out_of_order_packets(sock_path):
    """A byte-for-byte repeat of one of the last 8 packets is counted; a swap of two new
    packets carries nothing to tell it by (LoLA packets have no sequence number)."""
    good = packets(40)
    steps = [*good[:30], good[27], good[29], good[31], good[30], *good[32:], ("close",)]
    result, lola = run(sock_path, steps)
    assert result.repeated_packets == 2
    assert len(lola.rounds[0]) == len(steps) - 1 and result.safe_reason is None


def test_slow_engine_misses_deadlines_and_crouches_safely(sock_path):
    """Every tick from RAMP + 5 on takes 80 ms (the deadline is 30 ms): after
    max_stale_frames + 1 missed frames the safe crouch, reported as missed_frames."""
    engine = FakeEngine()
    engine.stall = {i: 0.08 for i in range(RAMP + 5, 400)}
    result, lola = run(sock_path, [*packets(60), ("close",)], engine=engine)
    assert result.safe_reason == "missed_frames"
    assert result.missed_deadlines == CFG.max_stale_frames + 1
    assert result.ticks == RAMP + 5
    last = naoqi_from_lola(np.array(lola.rounds[0][-1]["Position"]))
    np.testing.assert_allclose(last, crouch_pose(), atol=1e-6)
    assert max(lola.rounds[0][-1]["Stiffness"]) <= CFG.safe_stiffness + 1e-6


def _read_packet(s: socket.socket) -> bytes:
    data = b""
    while len(data) < 896:
        chunk = s.recv(896 - len(data))
        assert chunk, "peer closed"
        data += chunk
    return data


def _answer() -> bytes:
    cmd = JointCommand(positions=stance(), stiffness=np.full(26, 0.6))
    return encode_actuator_packet(cmd, LedFrame.uniform((0.0, 1.0, 0.0)), LolaConfig())


def test_simulated_lola_survives_garbage_oversized_and_truncated_answers(sock_path):
    """sim-lola's peer counts each bad answer, holds the last command and serves the next
    client after one that left in the middle of an answer."""
    sim = FakeSim()
    peer = LolaPeer(sim, PeerConfig(socket_path=sock_path, settle_time=0.0,
                                    answer_timeout=0.3, max_answer_bytes=4096))
    thread = threading.Thread(target=peer.serve, kwargs={"max_clients": 2}, daemon=True)
    thread.start()
    assert peer.ready.wait(5.0)
    good = _answer()
    s = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    s.connect(sock_path)
    s.settimeout(5.0)
    _read_packet(s)
    s.sendall(good)
    _read_packet(s)
    s.sendall(b"\xc1" * 64)  # garbage: 0xc1 is no MessagePack type
    _read_packet(s)
    s.sendall(msgpack.packb({"Position": [0.0] * 2000}))  # beyond max_answer_bytes
    _read_packet(s)
    s.sendall(good)
    _read_packet(s)
    s.sendall(good[:len(good) // 2])  # the client dies in the middle of an answer
    s.close()
    s = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    s.connect(sock_path)
    s.settimeout(5.0)
    _read_packet(s)
    s.sendall(good)
    _read_packet(s)
    s.close()
    thread.join(10.0)
    res = peer.result
    assert res.clients == 2 and res.disconnects == 2
    assert res.applied == 3 and len(sim.applied) == 3
    assert res.truncated == 1
    assert res.bad_packets == 3  # garbage, oversized, truncated
    assert res.summary()["truncated"] == 1
