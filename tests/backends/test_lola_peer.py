"""The simulator as a LoLA peer, on a fake simulation: the packets it sends, how it treats
answers that are late, missing, malformed or from a client that left, and real-time pacing."""

from __future__ import annotations

import dataclasses
import shutil
import socket
import struct
import tempfile
import threading
import time
from pathlib import Path

import msgpack
import numpy as np
import pytest
from lola_fakes import FakeEngine, FakeSim, engine_stiffness

from naogait.backends.lola import LolaClient, LolaConfig
from naogait.backends.lola_peer import LolaPeer, PeerConfig
from naogait.backends.lola_protocol import LedFrame, encode_actuator_packet
from naogait.errors import InvalidInput
from naogait.model.joints import JOINT_INDEX, LOLA_JOINT_NAMES
from naogait.signals import JointCommand

SENSOR_KEYS = ("Position", "Stiffness", "Temperature", "Current", "Status", "Accelerometer",
               "Gyroscope", "Angles", "FSR", "Touch", "Sonar", "Battery", "RobotConfig")
LENGTHS = (25, 25, 25, 25, 25, 3, 3, 2, 8, 14, 2, 4, 4)
RAMP_FRAMES = 10


@pytest.fixture
def sock_path():
    d = tempfile.mkdtemp(prefix="peer", dir="/tmp")
    yield str(Path(d) / "robocup")
    shutil.rmtree(d, ignore_errors=True)


def start_peer(sim, path, **kwargs):
    serve_kwargs = {k: kwargs.pop(k) for k in ("duration", "max_clients") if k in kwargs}
    serve_kwargs.setdefault("max_clients", 1)
    cfg = PeerConfig(socket_path=path, settle_time=0.0, **kwargs)
    peer = LolaPeer(sim, cfg, initial_stiffness=np.full(26, 0.25))
    thread = threading.Thread(target=peer.serve, kwargs=serve_kwargs, daemon=True)
    thread.start()
    assert peer.ready.wait(5.0)
    return peer, thread


def connect(path):
    s = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    s.connect(path)
    s.settimeout(5.0)
    return s


def read_packet(s):
    data = b""
    while len(data) < 896:
        chunk = s.recv(896 - len(data))
        assert chunk, "peer closed"
        data += chunk
    return data


def answer(q=None, stiffness=None) -> bytes:
    cmd = JointCommand(positions=np.zeros(26) if q is None else q,
                       stiffness=np.full(26, 0.6) if stiffness is None else stiffness)
    return encode_actuator_packet(cmd, LedFrame.uniform((0.0, 1.0, 0.0)), LolaConfig())


def test_sensor_packets_follow_the_documented_layout_and_raw_conventions(sock_path):
    sim = FakeSim()
    peer, thread = start_peer(sim, sock_path)
    s = connect(sock_path)
    data = read_packet(s)
    message = msgpack.unpackb(data, raw=False)  # strict: exactly one map, no trailing bytes
    assert tuple(message) == SENSOR_KEYS
    assert tuple(len(message[k]) for k in SENSOR_KEYS) == LENGTHS
    frame = sim.sensor_frame()
    # raw accelerometer points like gravity; FSR in kg; LoLA joint order; stiffness as held
    np.testing.assert_allclose(message["Accelerometer"], [-0.1, -0.2, -9.81], rtol=1e-6)
    np.testing.assert_allclose(message["FSR"], frame.fsr / 9.80665, rtol=1e-6)
    np.testing.assert_allclose(message["Position"],
                               [frame.joint(n) for n in LOLA_JOINT_NAMES], atol=1e-7)
    np.testing.assert_allclose(message["Stiffness"], 0.25)
    np.testing.assert_allclose(message["Angles"], [0.01, -0.02], atol=1e-7)
    # types on the wire: float32 for values, positive fixints for Status
    at = data.index(b"\xa6Status") + 7
    assert data[at:at + 3] == b"\xdc\x00\x19" and set(data[at + 3:at + 28]) == {0}
    at = data.index(b"\xa8Position") + 9
    assert [data[at + 3 + 5 * i] for i in range(25)] == [0xCA] * 25
    assert struct.unpack(">f", data[at + 4:at + 8])[0] == pytest.approx(frame.joint("HeadYaw"))
    # an answer is applied through the simulation's apply(), RHipYawPitch from the left
    q = np.zeros(26)
    q[JOINT_INDEX["LHipYawPitch"]] = -0.3
    q[JOINT_INDEX["LKneePitch"]] = 0.8
    s.sendall(answer(q))
    second = msgpack.unpackb(read_packet(s), raw=False)
    applied = sim.applied[0]
    assert applied.positions[JOINT_INDEX["RHipYawPitch"]] == pytest.approx(-0.3)
    assert applied.positions[JOINT_INDEX["LKneePitch"]] == pytest.approx(0.8)
    np.testing.assert_allclose(second["Stiffness"], 0.6)  # what LoLA reports: the command's
    s.close()
    thread.join(5.0)
    assert peer.result.frames == 2 and peer.result.applied == 1
    assert np.allclose(peer.result.leds.chest, [0.0, 1.0, 0.0])


def test_stalled_client_makes_the_peer_hold_the_last_command(sock_path):
    sim = FakeSim()
    peer, thread = start_peer(sim, sock_path, answer_timeout=0.05)
    s = connect(sock_path)
    read_packet(s)
    s.sendall(answer(stiffness=np.full(26, 0.5)))
    for _ in range(3):  # the client stalls: no answers
        read_packet(s)
    s.close()
    thread.join(5.0)
    res = peer.result
    assert res.applied == 1 and res.held >= 2 and len(sim.applied) == 1
    assert sim.advances == res.frames - 1  # lockstep pauses once the client is gone


def test_malformed_answers_are_counted_and_the_command_held(sock_path):
    sim = FakeSim()
    peer, thread = start_peer(sim, sock_path, answer_timeout=0.5)
    s = connect(sock_path)
    good = answer(stiffness=np.full(26, 0.4))
    bad_maps = [
        msgpack.packb({"Position": [0.0] * 25, "Stiffness": [1.5] * 25}),
        msgpack.packb({"Position": [0.0] * 24, "Stiffness": [0.5] * 25}),
        msgpack.packb({"Position": [0.0] * 25, "Stiffness": [0.5] * 25, "Typo": [1]}),
        msgpack.packb({"Position": [float("nan")] * 25, "Stiffness": [0.5] * 25}),
        msgpack.packb([1, 2, 3]),
    ]
    read_packet(s)
    s.sendall(good)
    for bad in bad_maps:
        read_packet(s)
        s.sendall(bad)
    read_packet(s)
    s.sendall(b"\xc1\xc1\xc1")  # not MessagePack
    read_packet(s)
    s.sendall(good)
    read_packet(s)
    s.close()
    thread.join(5.0)
    res = peer.result
    assert res.bad_packets == len(bad_maps) + 1
    assert res.applied == 2 and len(sim.applied) == 2
    assert res.held == len(bad_maps) + 1


def test_peer_serves_the_next_client_after_a_disconnect(sock_path):
    sim = FakeSim()
    peer, thread = start_peer(sim, sock_path, max_clients=2)
    for _ in range(2):
        s = connect(sock_path)
        read_packet(s)
        s.sendall(answer())
        read_packet(s)
        s.close()
        time.sleep(0.05)
    thread.join(5.0)
    assert peer.result.clients == 2 and peer.result.disconnects == 2
    assert peer.result.applied == 2


def test_realtime_pacing_sends_packets_without_waiting_for_answers(sock_path):
    sim = FakeSim()
    peer, thread = start_peer(sim, sock_path, realtime=True, duration=0.24, max_clients=None)
    s = connect(sock_path)
    count = 0
    try:
        while True:
            read_packet(s)  # never answered
            count += 1
    except AssertionError:
        pass  # the peer closed after its duration
    thread.join(5.0)
    res = peer.result
    assert res.frames == count == 20 and res.held == 20 and res.applied == 0
    assert sim.advances == 20


def test_our_client_against_the_peer(sock_path):
    sim = FakeSim()
    peer, thread = start_peer(sim, sock_path)
    cfg = LolaConfig(socket_path=sock_path, ramp_up_duration=0.12, crouch_duration=0.06,
                     release_duration=0.036, answer_deadline=0.05)
    client = LolaClient(FakeEngine(), cfg)
    client.command(0.1, 0.0, 0.0)
    result = client.run(duration=0.24)
    thread.join(5.0)
    res = peer.result
    assert result.end_reason == "stopped" and result.malformed == {}
    assert res.answers == result.frames and res.bad_packets == 0
    assert res.applied == result.frames and res.held == 0
    # the simulated robot followed the client's commands to the final crouch, limp
    assert np.all(sim.applied[-1].stiffness == 0.0)
    assert np.allclose(sim.applied[RAMP_FRAMES + 5].stiffness, engine_stiffness())


def test_bad_configuration_is_refused(sock_path):
    with pytest.raises(InvalidInput, match="answer_timeout must be a finite number > 0"):
        PeerConfig(answer_timeout=0.0)
    with pytest.raises(InvalidInput, match="settle_time must be"):
        PeerConfig(settle_time=-1.0)
    with pytest.raises(InvalidInput, match=r"sim\.period must be the LoLA cycle 0\.012"):
        LolaPeer(FakeSim(period=0.01), PeerConfig())
    Path(sock_path).write_text("not a socket")
    peer = LolaPeer(FakeSim(), dataclasses.replace(PeerConfig(), socket_path=sock_path))
    with pytest.raises(InvalidInput, match="exists and is not a socket"):
        peer.serve(max_clients=1)
