"""The LoLA client over a real Unix socket, against a fake LoLA server and a stand-in engine:
one answer per packet, ramps and stop, deadline watchdog, malformed packets, disconnects."""

from __future__ import annotations

import dataclasses
import shutil
import tempfile
import threading
from pathlib import Path

import numpy as np
import pytest
from lola_fakes import FakeEngine, FakeLolaServer, RobotState, sensor_packet, tick_of

from naogait.backends.lola import (
    ACTUATOR_KEY_LENGTHS,
    LolaClient,
    LolaConfig,
    LolaConnectionError,
    Phase,
    crouch_pose,
)
from naogait.backends.lola_protocol import pack_sensor_map, sensor_map
from naogait.errors import InvalidCommand, InvalidInput
from naogait.model.joints import lola_from_naoqi
from naogait.signals import SensorFrame
from naogait.walk.footstep_requests import FootstepRequest

CFG = LolaConfig(ramp_up_duration=0.12, crouch_duration=0.06, release_duration=0.036,
                 safe_crouch_duration=0.036, stop_walk_timeout=0.12, answer_deadline=0.03,
                 silence_timeout=2.0, connect_timeout=2.0, reconnect_timeout=0.3)
RAMP = 10  # frames of CFG.ramp_up_duration


@pytest.fixture
def sock_dir():
    d = tempfile.mkdtemp(prefix="lola", dir="/tmp")  # short: Unix socket paths max 107 bytes
    yield Path(d)
    shutil.rmtree(d, ignore_errors=True)


def serve(sock_dir: Path, script=None, **kwargs) -> tuple[FakeLolaServer, LolaConfig]:
    path = str(sock_dir / "robocup")
    script = script or (lambda i, robot: sensor_packet(robot) if i < 2000 else None)
    server = FakeLolaServer(path, script, **kwargs)
    return server, dataclasses.replace(CFG, socket_path=path)


def run_client(config, engine=None, walk=(0.1, 0.0, 0.0), **run_kwargs):
    engine = engine or FakeEngine()
    client = LolaClient(engine, config)
    if walk is not None:
        client.command(*walk)
    return client, engine, client.run(**run_kwargs)


def check_answer(message: dict) -> None:
    assert set(message) == set(ACTUATOR_KEY_LENGTHS)
    for key, length in ACTUATOR_KEY_LENGTHS.items():
        assert len(message[key]) == length, key
        if key != "Sonar":
            assert np.all(np.isfinite(message[key])), key


def test_run_ramps_walks_and_stops_with_one_answer_per_packet(sock_dir):
    server, cfg = serve(sock_dir)
    _, engine, result = run_client(cfg, duration=0.24)
    server.join()
    assert result.end_reason == "stopped" and result.final_phase == "done"
    # every packet the client read got one answer (the server may have sent one more
    # packet after the client's last answer)
    assert [a.after for a in server.answers] == list(range(len(server.answers)))
    assert result.frames == len(server.answers) == len(result.log) >= server.sent - 1
    for answer in server.answers:
        check_answer(answer.message)
    phases = result.log.arrays()["phase"]
    order = [Phase(p) for p in dict.fromkeys(phases.tolist())]
    assert order == [Phase.RAMP_UP, Phase.RUNNING, Phase.STOPPING, Phase.CROUCHING,
                     Phase.RELEASING, Phase.DONE]
    # the walk command reaches the engine only once the ramp is over, then the stop's stand
    (tick_cmd, call_cmd), (tick_stand, call_stand) = engine.calls
    assert call_cmd == ("command", 0.1, 0.0, 0.0) and tick_cmd >= RAMP - 1
    assert call_stand == ("stand",) and tick_stand > tick_cmd + 15
    assert threading.get_ident() not in engine.thread_ids  # the engine has its own thread
    last = server.answers[-1].message
    assert np.all(np.array(last["Stiffness"]) == 0.0)
    np.testing.assert_allclose(
        server.robot.q, crouch_pose(), atol=1e-6)
    walking = [a.message for a, led in zip(server.answers, result.log.arrays()["led_state"],
                                           strict=True) if led == 1]
    assert walking and all(np.allclose(m["Chest"], cfg.leds.walking) for m in walking)
    assert np.allclose(server.answers[0].message["Chest"], cfg.leds.standing)
    assert result.missed_deadlines == 0 and result.malformed == {}


def test_walk_to_footsteps_and_stop_reach_the_engine_in_order_once_running(sock_dir):
    server, cfg = serve(sock_dir)
    engine = FakeEngine()
    client = LolaClient(engine, cfg)
    client.walk_to(1.0, 0.5, -0.2)  # asked during the ramp-up: waits for the running phase
    steps = [("left", 0.04, 0.1), {"side": "right", "x": 0.04, "y": -0.1, "duration": 0.3}]
    sent = {"footsteps": False, "stop": False}

    def on_frame(c: LolaClient) -> None:
        if engine.ticks > RAMP + 10 and not sent["footsteps"]:
            c.set_footsteps(steps)
            sent["footsteps"] = True
        elif engine.ticks > RAMP + 20 and not sent["stop"]:
            c.stop_walking()
            sent["stop"] = True

    result = client.run(duration=0.5, on_frame=on_frame)
    server.join()
    assert result.end_reason == "stopped"
    kinds = [call[0] for _, call in engine.calls]
    assert kinds == ["walk_to", "footsteps", "stop", "stand"]  # the run's stop stands last
    (tick_to, call_to), (_, call_steps) = engine.calls[:2]
    assert call_to == ("walk_to", 1.0, 0.5, -0.2) and tick_to >= RAMP - 1
    assert call_steps[1] == (FootstepRequest("left", 0.04, 0.1),
                             FootstepRequest("right", 0.04, -0.1, 0.0, 0.3))


def test_bad_walk_requests_are_refused_at_the_client(sock_dir):
    _, cfg = serve(sock_dir)
    client = LolaClient(FakeEngine(), cfg)
    with pytest.raises(InvalidCommand, match="walk_to y must be a finite number"):
        client.walk_to(0.0, float("inf"), 0.0)
    with pytest.raises(InvalidInput, match="footstep 1: yaw must be finite"):
        client.set_footsteps([("left", 0.0, 0.1), ("right", 0.0, -0.1, float("nan"))])
    with pytest.raises(InvalidInput, match="at least one footstep"):
        client.set_footsteps([])


def test_ramp_starts_from_measured_pose(sock_dir):
    start = RobotState()
    server, cfg = serve(sock_dir)
    run_client(cfg, duration=0.0)
    server.join()
    first = np.array(server.answers[0].message["Position"])
    measured = lola_from_naoqi(start.q)
    target = lola_from_naoqi(FakeEngine().q0)
    # first frame of a smoothstep over 10 frames: 2.8 % of the way
    np.testing.assert_allclose(first[1:], (measured + 0.028 * (target - measured))[1:],
                               atol=1e-6)
    assert np.all(np.array(server.answers[0].message["Stiffness"]) < 0.03)


def test_watchdog_sends_last_good_command_when_engine_is_late(sock_dir):
    server, cfg = serve(sock_dir, gap=0.03)
    engine = FakeEngine()
    stalled = RAMP + 8
    engine.stall = {stalled: 0.1}
    _, _, result = run_client(cfg, engine, walk=None, duration=0.5)
    server.join()
    ticks = [tick_of(a.message) for a in server.answers[RAMP + 1:]]
    i = ticks.index(stalled - 1)
    after = ticks[i + 1:]
    # the late tick's frame, and every frame while the engine is busy (at most 4 packets
    # 30 ms apart in 100 ms), got the last good command ...
    held = next(k for k, t in enumerate(after) if t != stalled - 1)
    assert 1 <= held <= 4
    # ... then the late tick's command or the next fresh one, and ticks resume one by one
    assert after[held] in (stalled, stalled + 1)
    assert np.all(np.diff(after[held:held + 10]) == 1)
    assert result.missed_deadlines == held
    assert result.safe_reason is None and result.end_reason == "stopped"
    assert result.log.arrays()["missed"].sum() == result.missed_deadlines


def test_too_many_missed_frames_enter_safe_crouch(sock_dir):
    server, cfg = serve(sock_dir, lambda i, r: sensor_packet(r) if i < 80 else None, gap=0.01)
    engine = FakeEngine()
    engine.stall = {RAMP + 5: 0.5}
    _, _, result = run_client(cfg, engine)
    server.join()
    assert result.safe_reason == "missed_frames" and result.end_reason == "disconnected"
    assert result.missed_deadlines > cfg.max_stale_frames
    last = server.answers[-1].message
    np.testing.assert_allclose(server.robot.q, crouch_pose(), atol=1e-6)
    assert max(last["Stiffness"]) <= cfg.safe_stiffness + 1e-6
    assert np.allclose(last["Chest"], cfg.leds.error) and max(last["LEar"]) == 0.0
    for answer in server.answers:
        check_answer(answer.message)


def _bad_packets(robot: RobotState) -> dict[int, bytes]:
    good = sensor_packet(robot)
    frame = SensorFrame(time=0.0, joint_positions=robot.q, gyro=np.zeros(3),
                        accel=np.array([0.0, np.nan, 9.81]), fsr=np.zeros(8))
    nan_map = pack_sensor_map(sensor_map(frame, CFG))
    m = sensor_map(frame, CFG)
    m["Accelerometer"] = [0.0, 0.0, -9.81]
    del m["Gyroscope"]
    missing = pack_sensor_map(m)
    return {RAMP + 4: good[:500], RAMP + 6: nan_map, RAMP + 8: missing,
            RAMP + 10: good + good[:104], RAMP + 12: b"\xc1" * 896}


def test_malformed_packets_are_counted_and_answered_with_last_good_command(sock_dir):
    def script(i, robot):
        if i >= RAMP + 20:
            return None
        return _bad_packets(robot).get(i, sensor_packet(robot))

    server, cfg = serve(sock_dir, script)
    engine = FakeEngine()
    _, _, result = run_client(cfg, engine, walk=None)
    server.join()
    assert [a.after for a in server.answers] == list(range(server.sent))
    assert result.malformed == {"size": 2, "non_finite": 1, "missing_key": 1, "undecodable": 1}
    for bad in _bad_packets(RobotState()):
        before, answer = server.answers[bad - 1].message, server.answers[bad].message
        assert answer["Position"] == before["Position"]
        assert answer["Stiffness"] == before["Stiffness"]
    assert engine.ticks == server.sent - 5  # refused packets never reach the engine
    assert result.safe_reason is None
    reasons = result.log.arrays()["malformed_reason"]
    assert (reasons >= 0).sum() == 5


def test_no_answer_before_the_first_valid_packet(sock_dir):
    def script(i, robot):
        if i < 2:
            return b"\xc1" * 896
        return sensor_packet(robot) if i < 6 else None

    server, cfg = serve(sock_dir, script, answer_timeout=0.2)
    _, engine, result = run_client(cfg, walk=None)
    server.join()
    assert [a.after for a in server.answers] == [2, 3, 4, 5]
    assert result.malformed == {"undecodable": 2} and engine.ticks == 4


def test_run_ends_when_no_packet_is_ever_valid(sock_dir):
    server, cfg = serve(sock_dir, lambda i, r: b"\xc1" * 896 if i < 100 else None,
                        answer_timeout=0.01)
    _, engine, result = run_client(dataclasses.replace(cfg, first_packet_timeout=0.12))
    server.join()
    assert result.end_reason == "no_valid_packet" and result.frames == 11
    assert server.answers == [] and engine.ticks == 0


def test_queued_packets_use_the_newest(sock_dir):
    def script(i, robot):
        if i == RAMP + 3:
            old = dataclasses.replace(robot, torso_angles=np.array([0.01, 0.0]))
            new = dataclasses.replace(robot, torso_angles=np.array([0.02, 0.0]))
            return sensor_packet(old) + sensor_packet(new)
        return sensor_packet(robot) if i < RAMP + 6 else None

    server, cfg = serve(sock_dir, script)
    _, engine, result = run_client(cfg, walk=None)
    server.join()
    assert result.skipped_packets == 1 and result.malformed == {}
    tilted = [f for f in engine.frames if f.torso_angles[0] != 0.0]
    assert len(tilted) == 1 and tilted[0].torso_angles[0] == pytest.approx(0.02)
    assert len(server.answers) == server.sent  # still one answer per write


def test_disconnect_and_silence_end_the_run(sock_dir):
    server, cfg = serve(sock_dir, lambda i, r: sensor_packet(r) if i < RAMP + 5 else None)
    _, _, result = run_client(cfg)
    server.join()
    assert result.end_reason == "disconnected" and result.frames == RAMP + 5

    (sock_dir / "robocup").unlink()
    server, cfg = serve(sock_dir, lambda i, r: sensor_packet(r) if i < 5 else "silence")
    _, _, result = run_client(dataclasses.replace(cfg, silence_timeout=0.3))
    server.join()
    assert result.end_reason == "silent" and result.frames == 5

    # before its first packet LoLA gets first_packet_timeout, not silence_timeout
    (sock_dir / "robocup").unlink()
    server, cfg = serve(sock_dir, lambda i, r: sensor_packet(r) if i < 5 else None,
                        first_delay=0.3)
    _, _, result = run_client(dataclasses.replace(cfg, silence_timeout=0.05,
                                                  first_packet_timeout=5.0))
    server.join()
    assert result.end_reason == "disconnected" and result.frames == 5


def test_chest_button_stops_walking(sock_dir):
    def script(i, robot):
        robot.chest = RAMP + 20 <= i < RAMP + 23
        return sensor_packet(robot)

    server, cfg = serve(sock_dir, script)
    _, engine, result = run_client(cfg, duration=0.6)
    server.join()
    stands = [tick for tick, call in engine.calls if call == ("stand",)]
    assert len(stands) == 2  # one from the button, one from the stop at the end
    assert RAMP + 20 <= stands[0] <= RAMP + 22
    leds = result.log.arrays()["led_state"]
    assert leds[RAMP + 15] == 1 and leds[RAMP + 30] == 0  # walking, then standing


def test_engine_exception_is_counted_and_held(sock_dir):
    server, cfg = serve(sock_dir, lambda i, r: sensor_packet(r) if i < RAMP + 10 else None)
    engine = FakeEngine()
    engine.raise_ticks = {RAMP + 3}
    engine.nan_ticks = {RAMP + 5}
    _, _, result = run_client(cfg, engine, walk=None)
    server.join()
    ticks = [tick_of(a.message) for a in server.answers]
    assert ticks[RAMP + 3] == RAMP + 2 and ticks[RAMP + 5] == RAMP + 4
    assert result.engine_errors == 1 and result.non_finite_commands == 1
    for answer in server.answers:
        check_answer(answer.message)


def test_fall_on_the_wire_shows_fallen_leds(sock_dir):
    def script(i, robot):
        if i >= RAMP + 5:
            robot.torso_angles = np.array([0.0, 1.2])
        return sensor_packet(robot) if i < RAMP + 15 else None

    server, cfg = serve(sock_dir, script)
    _, _, result = run_client(cfg)
    server.join()
    assert result.safe_reason == "fall"
    assert np.allclose(server.answers[-1].message["Chest"], cfg.leds.fallen)


def test_log_is_saved_as_npz(sock_dir):
    server, cfg = serve(sock_dir, lambda i, r: sensor_packet(r) if i < 20 else None)
    _, _, result = run_client(cfg)
    server.join()
    path = result.log.save(sock_dir / "run.npz")
    data = np.load(path)
    assert data["cmd_positions"].shape == (20, 26) and data["meas_fsr"].shape == (20, 8)
    np.testing.assert_allclose(data["time"], np.arange(20) * cfg.period)
    assert [str(data["phases"][p]) for p in data["phase"][[0, -1]]] == ["ramp_up", "running"]
    np.testing.assert_allclose(data["meas_fsr"][0], 12.0, rtol=1e-6)
    np.testing.assert_allclose(data["walk_command"][-1], [0.1, 0.0, 0.0])
    assert result.summary()["frames"] == 20


def test_bad_arguments_are_refused(sock_dir):
    with pytest.raises(InvalidInput, match=r"engine\.period must equal the LoLA cycle 0\.012"):
        LolaClient(FakeEngine(period=0.01), CFG)
    client = LolaClient(FakeEngine(), CFG)
    with pytest.raises(InvalidCommand, match="vy must be a finite number"):
        client.command(0.1, float("nan"), 0.0)
    with pytest.raises(InvalidInput, match="duration must be a finite number"):
        client.run(duration=-1.0)
    missing = dataclasses.replace(CFG, socket_path=str(sock_dir / "none"), connect_timeout=0.1)
    with pytest.raises(LolaConnectionError, match="cannot connect to LoLA"):
        LolaClient(FakeEngine(), missing).run()


def test_request_stop_from_another_thread(sock_dir):
    server, cfg = serve(sock_dir)
    client = LolaClient(FakeEngine(), cfg)
    timer = threading.Timer(0.3, client.request_stop)
    timer.start()
    result = client.run()
    timer.join()
    server.join()
    assert result.end_reason == "stopped"
