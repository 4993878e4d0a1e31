"""Reproducible runs: the same seed gives a bit-identical log, in one process and in another.

The run has every source of randomness of the simulator: the thesis preset's model error,
calibration and noise, a push, and seeded sensor faults (lost frames, IMU spikes).
"""

from __future__ import annotations

import hashlib
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np

SCRIPT = """
import hashlib, json
import numpy as np
from naogait.engine import WalkConfig, WalkEngine
from naogait.model import NaoModel
from naogait.sim import Push, Simulation, walk_config_for
from naogait.sim.faults import FrameDrops, ImuSpikes, SensorFaults

def digest(seed):
    model = NaoModel.default()
    engine = WalkEngine(model, walk_config_for("thesis", WalkConfig()))
    sim = Simulation(model, preset="thesis", seed=seed, period=engine.period)
    res = sim.run(engine, 4.0, command=[(0.0, (0.1, 0.0, 0.1)), (3.0, (0.0, 0.05, 0.0))],
                  disturbances=[Push(2.5, 1.0, "left")],
                  faults=SensorFaults([FrameDrops(0.05), ImuSpikes(0.01)]))
    out = {k: hashlib.sha256(np.ascontiguousarray(v).tobytes()).hexdigest()
           for k, v in sorted(res.log.items())}
    out["events"] = hashlib.sha256(json.dumps([e.__dict__ for e in res.events]).encode()
                                   ).hexdigest()
    out["metrics"] = json.dumps(res.metrics(), sort_keys=True)
    return out
"""


def _digest(seed: int) -> dict[str, str]:
    namespace: dict = {}
    exec(SCRIPT, namespace)  # the same code as the other process runs
    return namespace["digest"](seed)


def test_the_same_seed_gives_a_bit_identical_log_twice_in_one_process() -> None:
    first, second = _digest(5), _digest(5)
    assert first == second
    assert "frame_faults" in first and "meas_gyro" in first
    assert _digest(6)["meas_gyro"] != first["meas_gyro"]  # the seed matters


def test_the_same_seed_gives_a_bit_identical_log_in_another_process() -> None:
    src = Path(__file__).resolve().parents[2] / "src"
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(
        [str(src), *filter(None, [os.environ.get("PYTHONPATH")])]))
    # Another hash seed too: nothing may depend on the order of a set or a dict of strings.
    env["PYTHONHASHSEED"] = "12345"
    code = SCRIPT + "\nprint(json.dumps(digest(5)))\n"
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                         text=True, check=True, timeout=300)
    other = json.loads(out.stdout.strip().splitlines()[-1])
    mine = _digest(5)
    assert other == mine, sorted(k for k in mine if other.get(k) != mine[k])
    assert np.all([len(v) > 0 for v in mine.values()])
    assert hashlib.sha256(b"").hexdigest() not in mine.values()  # no empty array
