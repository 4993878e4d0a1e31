"""End to end: naogait's LoLA client drives the MuJoCo NAO served by the LoLA peer through a
real Unix socket, with the default client settings.

1. The client walks the simulated NAO for 10 s without falling, on the identified ``thesis``
   robot the engine's default controller settings were chosen on.
2. The LoLA path is transparent: the same engine on the same seeded simulation, once through
   the socket and once called directly through the simulation's low-level API, moves the
   torso along the same path. This runs in the ``ideal`` preset, whose sensors are exact, so
   that the float32 rounding on the wire cannot be amplified by sensor noise.
"""

from __future__ import annotations

import shutil
import tempfile
import threading
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("mujoco")

from naogait.backends.lola import LolaClient, LolaConfig
from naogait.backends.lola_peer import LolaPeer, PeerConfig
from naogait.engine import WalkConfig, WalkEngine
from naogait.model import NaoModel
from naogait.signals import JointCommand
from naogait.sim import DEFAULT_STIFFNESS, Simulation, walk_config_for

MODEL = NaoModel.default()
PERIOD = 0.012
SETTLE = round(PeerConfig().settle_time / PERIOD)  # frames the peer stands before serving
RAMP = round(LolaConfig().ramp_up_duration / PERIOD)


class TracedSim:
    """A Simulation that records the torso position after every period (on its own thread)."""

    def __init__(self, sim: Simulation) -> None:
        self.sim = sim
        self.torso: list[np.ndarray] = []

    def __getattr__(self, name: str):
        return getattr(self.sim, name)

    def advance(self) -> None:
        self.sim.advance()
        self.torso.append(self.sim.mj_data.xpos[self.sim.index.torso_body].copy())


@pytest.fixture
def sock_path():
    d = tempfile.mkdtemp(prefix="e2e", dir="/tmp")
    yield str(Path(d) / "robocup")
    shutil.rmtree(d, ignore_errors=True)


def through_lola(preset: str, path: str, duration: float = 10.0, vx: float = 0.1,
                 answer_deadline: float | None = None):
    sim = TracedSim(Simulation(MODEL, preset=preset, seed=0, period=PERIOD))
    peer = LolaPeer(sim, PeerConfig(socket_path=path))  # lockstep in simulated time
    thread = threading.Thread(target=peer.serve, kwargs={"max_clients": 1}, daemon=True)
    thread.start()
    assert peer.ready.wait(30.0)
    config = walk_config_for(preset, WalkConfig.nao_v6())
    lola = LolaConfig(socket_path=path) if answer_deadline is None else \
        LolaConfig(socket_path=path, answer_deadline=answer_deadline)
    client = LolaClient(WalkEngine(MODEL, config), lola, MODEL)
    client.command(vx, 0.0, 0.0)
    result = client.run(duration=duration)
    thread.join(30.0)
    return sim, peer.result, result


def _assert_walked_10_s(sim, peer, result, vx: float) -> None:
    log = result.log.arrays()
    running = log["phase"] == 2
    assert not peer.fell, f"fell at {peer.fall_time} s (serving from {SETTLE * PERIOD} s)"
    assert result.safe_reason is None and result.end_reason == "stopped", result.summary()
    assert running.sum() >= round(10.0 / PERIOD) - 1
    # through the socket: every packet read was answered, nothing refused either way
    assert peer.answers == result.frames and peer.frames - result.frames in (0, 1)
    assert result.malformed == {} and peer.bad_packets == 0
    # it walked forward: vx commanded for 10 s (less the engine's gyro calibration)
    torso = np.asarray(sim.torso)
    first, last = SETTLE + np.flatnonzero(running)[[0, -1]]
    # it walks forward: on the identified robot the steps land short and the torso covers
    # 24-50 % of the commanded distance (docs/balance-design.md)
    assert torso[last, 0] - torso[first, 0] > 1.5 * vx
    assert (log["led_state"] == 1).sum() > 0.5 * running.sum()  # the LEDs showed "walking"
    assert np.all(log["cmd_stiffness"][-1] == 0.0)  # ended crouched and limp


#: The robot the engine's defaults walk on (see the module docstring).
WALKING_PRESET = "thesis"


def test_client_walks_the_simulated_nao_for_10_s_without_falling(sock_path):
    sim, peer, result = through_lola(WALKING_PRESET, sock_path, vx=0.05)
    _assert_walked_10_s(sim, peer, result, vx=0.05)


def test_client_walks_the_simulated_nao_for_10_s_at_0_1_m_s(sock_path):
    sim, peer, result = through_lola(WALKING_PRESET, sock_path, vx=0.1)
    _assert_walked_10_s(sim, peer, result, vx=0.1)


def test_lola_path_moves_the_robot_as_the_direct_loop_does(sock_path):
    # a deadline far beyond the engine's cost: in lockstep the peer waits for every answer, so
    # a loaded test machine cannot make the client answer a frame with its held command
    sim_lola, peer, result = through_lola("ideal", sock_path, duration=6.0,
                                          answer_deadline=0.5)
    assert result.malformed == {} and peer.bad_packets == 0
    assert result.missed_deadlines == 0
    # the same run without the socket: stand for the settling and the ramp, then walk
    sim = TracedSim(Simulation(MODEL, preset="ideal", seed=0, period=PERIOD))
    sim.reset()
    for _ in range(SETTLE):
        sim.sensor_frame()
        sim.advance()
    engine = WalkEngine(MODEL, walk_config_for("ideal", WalkConfig.nao_v6()))
    start_q = start_kp = None
    for k in range(RAMP + round(6.0 / PERIOD)):
        if k == RAMP:
            engine.command(0.1, 0.0, 0.0)
        frame = sim.sensor_frame()
        command = engine.tick(frame)
        if k < RAMP:  # the client's ramp-up (lola_safety), written out
            if start_q is None:
                measured, start_kp = frame.joint_positions, DEFAULT_STIFFNESS
                s0 = np.clip(start_kp / command.stiffness, 0.0, 1.0)
                step = s0 * (engine.holding_command(measured) - measured)
                cap = LolaConfig().max_start_step
                start_q = measured + np.clip(step, -cap, cap)
            x = (k + 1) / RAMP
            s = x * x * (3.0 - 2.0 * x)
            command = JointCommand(start_q + s * (command.positions - start_q),
                                   start_kp + s * (command.stiffness - start_kp))
        sim.apply(command)
        sim.advance()
    direct, lola = np.asarray(sim.torso), np.asarray(sim_lola.torso)
    falls = [t for t in (sim.fall_time, peer.fall_time) if t is not None]
    end = round(min([*falls, len(direct) * PERIOD]) / PERIOD) - round(0.5 / PERIOD)
    assert end > SETTLE + RAMP + round(1.0 / PERIOD)  # at least 1 s of walking to compare
    deviation = np.linalg.norm(direct[:end] - lola[:end], axis=1)
    assert deviation.max() < 0.002  # [m]
    walk = direct[SETTLE + RAMP:end]
    path_length = np.linalg.norm(np.diff(walk, axis=0), axis=1).sum()
    assert path_length > 0.05, path_length  # the compared path is a walk, not a stand
    if sim.fall_time is not None and peer.fall_time is not None:
        assert abs(sim.fall_time - peer.fall_time) < 0.1


def _torso_ground_pose(sim: Simulation) -> np.ndarray:
    p = sim.mj_data.xpos[sim.index.torso_body]
    return np.array([p[0], p[1], sim.torso_yaw()])


def test_client_walks_the_simulated_nao_to_a_pose(sock_path):
    """walk_to through the socket on the ideal robot: arrived, within the bounds (truth)."""
    sim = Simulation(MODEL, preset="ideal", seed=0, period=PERIOD)
    peer = LolaPeer(sim, PeerConfig(socket_path=sock_path))
    thread = threading.Thread(target=peer.serve, kwargs={"max_clients": 1}, daemon=True)
    thread.start()
    assert peer.ready.wait(30.0)
    engine = WalkEngine(MODEL, walk_config_for("ideal", WalkConfig.nao_v6()))
    client = LolaClient(engine, LolaConfig(socket_path=sock_path, answer_deadline=0.5), MODEL)
    target = (0.25, 0.05, 0.6)
    client.walk_to(*target)
    seen: dict[str, np.ndarray | float] = {}

    def on_frame(c: LolaClient) -> None:
        progress = engine.path_progress
        if progress is not None and "start" not in seen:
            seen["start"] = _torso_ground_pose(sim)  # the pose when the engine got it
        if progress is not None and progress.status != "walking" and "end" not in seen:
            seen["end"] = sim.time
        if "end" in seen and sim.time > seen["end"] + 1.0 and "final" not in seen:
            seen["final"] = _torso_ground_pose(sim)  # once: the stop then crouches the robot
            c.request_stop()

    result = client.run(duration=60.0, on_frame=on_frame)
    thread.join(30.0)
    assert not peer.result.fell and result.end_reason == "stopped"
    assert engine.path_progress.status == "arrived", engine.path_progress
    start, final = seen["start"], seen["final"]
    c, s = np.cos(start[2]), np.sin(start[2])
    d = final - start
    got = (c * d[0] + s * d[1], -s * d[0] + c * d[1], d[2])
    # The truth ends 4 mm from the target (the same walk run directly from rest,
    # naogait.sim.walk_to.run_walk_to, 6 mm). The pose is taken once, before the stop: the
    # stop crouches the robot, which moves the torso 29 mm forward over its feet (taken on
    # every frame until the run ended, it read 3.2 cm).
    assert np.hypot(got[0] - target[0], got[1] - target[1]) < 0.015
    assert abs(got[2] - target[2]) < np.radians(3.0)
