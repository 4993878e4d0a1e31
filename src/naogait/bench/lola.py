"""Cost of the NAO V6 LoLA backend per 12 ms frame, and its deadline misses in real time.

- ``lola.decode``: one 896-byte sensor packet to a :class:`~naogait.signals.SensorFrame`.
- ``lola.encode``: one actuator map (positions, stiffness, LEDs) to bytes.
- ``lola.frame``: decode + ``engine.tick`` + encode, the client's work per frame, with the
  real :class:`~naogait.WalkEngine` (12 ms cycle) walking at 0.1 m/s.
- ``lola.deadline_miss_rate``: the client (engine on its own thread, 8 ms deadline) against
  ``naogait sim-lola --realtime`` in a second process: the fraction of frames the engine did
  not answer in time, over 10,000 frames (1,000 in quick mode). The simulation runs on the
  other core; a fall ends a session and a new one starts on a fresh robot. From the same
  run: ``lola.answer_latency`` (packet arrival to answer sent [us]) and
  ``lola.late_packet_rate`` (packets more than 1.1 x 12 ms after the previous one: the
  peer's own pacing jitter).
"""

from __future__ import annotations

import logging
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from naogait.backends.lola import (
    LedFrame,
    LolaClient,
    LolaConfig,
    decode_sensor_packet,
    encode_actuator_packet,
    pack_sensor_map,
    sensor_map,
)
from naogait.bench import stage, time_call_us
from naogait.model import NaoModel
from naogait.model.joints import JOINT_NAMES
from naogait.signals import SensorFrame

_CONFIG = LolaConfig()
_RUN: dict[bool, dict[str, float]] = {}  # one real-time run per mode, for three stages


def _engine():
    from naogait.engine import WalkConfig, WalkEngine

    return WalkEngine(NaoModel.default(), WalkConfig.nao_v6())


def _standing_frame(engine, time_s: float = 0.0) -> SensorFrame:
    q = np.array([engine.stance[n] for n in JOINT_NAMES])
    return SensorFrame(time=time_s, joint_positions=q, gyro=np.zeros(3),
                       accel=np.array([0.0, 0.0, 9.81]), fsr=np.full(8, 13.0),
                       torso_angles=np.zeros(2))


@stage("lola.decode")
def decode(quick: bool) -> dict[str, float]:
    """:func:`decode_sensor_packet` of a standing robot's packet."""
    engine = _engine()
    data = pack_sensor_map(sensor_map(_standing_frame(engine), _CONFIG))
    return time_call_us(lambda: decode_sensor_packet(data, _CONFIG, 0.0),
                        500 if quick else 5000)


@stage("lola.encode")
def encode(quick: bool) -> dict[str, float]:
    """:func:`encode_actuator_packet` of a walking command with LEDs."""
    engine = _engine()
    command = engine.tick(None)
    leds = LedFrame.uniform(_CONFIG.leds.walking)
    return time_call_us(lambda: encode_actuator_packet(command, leds, _CONFIG),
                        500 if quick else 5000)


@stage("lola.frame")
def frame(quick: bool) -> dict[str, float]:
    """Decode + tick + encode with the walking engine (frames of a standing robot)."""
    engine = _engine()
    data = pack_sensor_map(sensor_map(_standing_frame(engine), _CONFIG))
    leds = LedFrame.uniform(_CONFIG.leds.walking)
    ticks = [0]

    def one() -> None:
        packet = decode_sensor_packet(data, _CONFIG, ticks[0] * _CONFIG.period)
        command = engine.tick(packet.frame)
        encode_actuator_packet(command, leds, _CONFIG)
        ticks[0] += 1

    for _ in range(300):  # stand (gyro calibration), then walk
        one()
    engine.command(0.1, 0.0, 0.0)
    return time_call_us(one, 300 if quick else 3000, warmup=100)


def _realtime_run(quick: bool) -> dict[str, float]:
    """Client against ``sim-lola --realtime`` (subprocess) until enough engine frames."""
    if quick in _RUN:
        return _RUN[quick]
    target = 1000 if quick else 10000
    folder = Path(tempfile.mkdtemp(prefix="lolabench", dir="/tmp"))
    path = str(folder / "robocup")
    cmd = [sys.executable, "-c", "from naogait.cli import main; main()", "sim-lola",
           "--socket", path, "--realtime", "--preset", "thesis", "--reset-on-connect"]
    env = dict(os.environ, MUJOCO_GL=os.environ.get("MUJOCO_GL", "egl"))
    peer = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env)
    asked = missed = late = 0
    latency: list[np.ndarray] = []
    client_logger = logging.getLogger("naogait.backends.lola")
    level = client_logger.level
    client_logger.setLevel(logging.ERROR)  # misses are counted here, not printed
    give_up = time.monotonic() + 60.0 + 3.0 * target * _CONFIG.period  # a stuck peer
    try:
        while asked < target and time.monotonic() < give_up:
            if peer.poll() is not None:
                raise RuntimeError(f"sim-lola exited with status {peer.returncode}")
            client = LolaClient(_engine(), LolaConfig(socket_path=path, connect_timeout=60.0))
            client.command(0.1, 0.0, 0.0)

            def stop_on_fault(c: LolaClient) -> None:
                if c.supervisor.safe_reason is not None:
                    c.request_stop()

            remaining = (target - asked) * _CONFIG.period
            result = client.run(duration=min(remaining + 1.0, 60.0), on_frame=stop_on_fault)
            log = result.log.arrays()
            engine_frames = (log["phase"] >= 1) & (log["phase"] <= 3) & log["packet_ok"]
            asked += int(np.count_nonzero(engine_frames))
            missed += int(np.count_nonzero(log["missed"] & engine_frames))
            late += result.late_packets
            latency.append(log["answer_latency"][engine_frames])
    finally:
        client_logger.setLevel(level)
        peer.send_signal(signal.SIGINT)
        try:
            peer.wait(timeout=10.0)
        except subprocess.TimeoutExpired:
            peer.kill()
            peer.wait()
        shutil.rmtree(folder, ignore_errors=True)
    lat = np.concatenate(latency) if latency else np.zeros(1)
    _RUN[quick] = {
        "miss_rate": missed / max(asked, 1),
        "engine_frames": float(asked),
        "late_packet_rate": late / max(asked, 1),
        "latency_median": float(np.median(lat) * 1e6),
        "latency_p99": float(np.percentile(lat, 99) * 1e6),
    }
    return _RUN[quick]


@stage("lola.deadline_miss_rate")
def deadline_miss_rate(quick: bool) -> float:
    """Fraction of engine frames not answered by the 8 ms deadline, in real time."""
    return _realtime_run(quick)["miss_rate"]


@stage("lola.answer_latency")
def answer_latency(quick: bool) -> dict[str, float]:
    """Packet arrival to answer sent [us], in real time against the simulated peer."""
    run = _realtime_run(quick)
    return {"median": run["latency_median"], "p99": run["latency_p99"]}


@stage("lola.late_packet_rate")
def late_packet_rate(quick: bool) -> float:
    """Fraction of packets from the real-time peer more than 1.1 x 12 ms after the last."""
    return _realtime_run(quick)["late_packet_rate"]
