"""End to end: naogait's LoLA client walks the MuJoCo NAO served by the LoLA peer, through a
real Unix socket, with the default reality gap and the default client settings."""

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
from naogait.sim import Simulation


@pytest.fixture
def sock_path():
    d = tempfile.mkdtemp(prefix="e2e", dir="/tmp")
    yield str(Path(d) / "robocup")
    shutil.rmtree(d, ignore_errors=True)


def test_client_walks_the_simulated_nao_for_10_s_without_falling(sock_path):
    model = NaoModel.default()
    sim = Simulation(model, preset="thesis", seed=0, period=0.012)
    peer = LolaPeer(sim, PeerConfig(socket_path=sock_path))  # lockstep in simulated time
    thread = threading.Thread(target=peer.serve, kwargs={"max_clients": 1}, daemon=True)
    thread.start()
    assert peer.ready.wait(30.0)
    client = LolaClient(WalkEngine(model, WalkConfig.nao_v6()),
                        LolaConfig(socket_path=sock_path), model)
    client.command(0.1, 0.0, 0.0)
    torso = []
    fell_while_running = []

    def on_frame(c: LolaClient) -> None:
        torso.append(sim.mj_data.xpos[sim.index.torso_body].copy())
        if c.supervisor.phase.name == "RUNNING" and sim.fallen:
            fell_while_running.append(sim.time)

    result = client.run(duration=10.0, on_frame=on_frame)
    thread.join(30.0)
    log = result.log.arrays()
    running = log["phase"] == 2
    assert not fell_while_running and not peer.result.fell, peer.result.summary()
    assert result.safe_reason is None and result.end_reason == "stopped", result.summary()
    assert running.sum() >= round(10.0 / 0.012) - 1
    # through the socket: every packet answered, nothing refused either way
    assert peer.result.answers == result.frames == peer.result.frames
    assert result.malformed == {} and peer.result.bad_packets == 0
    # it walked forward (0.1 m/s commanded for 10 s, after the engine's calibration)
    walked = np.asarray(torso)[np.flatnonzero(running)[[0, -1]]]
    assert walked[1, 0] - walked[0, 0] > 0.3
    assert (log["led_state"] == 1).sum() > 0.5 * running.sum()  # LEDs showed "walking"
    # the run ended crouched and limp
    assert np.all(log["cmd_stiffness"][-1] == 0.0)
