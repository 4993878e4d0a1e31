"""``naogait robot`` (steering lines on stdin) and ``naogait sim-lola`` as processes."""

from __future__ import annotations

import json
import os
import shutil
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import msgpack
import numpy as np
import pytest
from click.testing import CliRunner
from lola_fakes import FakeLolaServer, sensor_packet

from naogait.backends.lola import LolaConfig
from naogait.cli import main
from naogait.cli.robot import parse_command_line
from naogait.walk.footstep_requests import FootstepRequest

NAOGAIT = [sys.executable, "-c", "from naogait.cli import main; main()"]
WALKING = LolaConfig().leds.walking


@pytest.fixture
def sock_dir():
    d = tempfile.mkdtemp(prefix="lolacli", dir="/tmp")
    yield Path(d)
    shutil.rmtree(d, ignore_errors=True)


@pytest.mark.parametrize(("line", "parsed"), [
    ('{"vx": 0.1, "vy": -0.02, "vtheta": 0.3}', ("walk", (0.1, -0.02, 0.3))),
    ('{"vx": 1}', ("walk", (1.0, 0.0, 0.0))),
    ('{"vtheta": -0.5}', ("walk", (0.0, 0.0, -0.5))),
    ('{"stand": true}', ("stand", ())),
    ('{"stop": true}', ("stop", ())),
    ('{"stop_walk": true}', ("stop_walk", ())),
    ('{"walk_to": [1, -0.5, 3.1]}', ("walk_to", (1.0, -0.5, 3.1))),
    ('{"footsteps": [{"side": "left", "x": 0.04, "y": 0.1}, ["right", 0.04, -0.1, -0.1, 0.3]]}',
     ("footsteps", (FootstepRequest("left", 0.04, 0.1),
                    FootstepRequest("right", 0.04, -0.1, -0.1, 0.3)))),
])  # fmt: skip
def test_steering_lines(line, parsed):
    assert parse_command_line(line) == parsed


@pytest.mark.parametrize(("line", "match"), [
    ("vx=0.1", "not JSON"),
    ("[0.1, 0, 0]", "expected a JSON object"),
    ("{}", "expected a JSON object"),
    ('{"vx": "fast"}', r"vx must be a finite number \[m/s\]"),
    ('{"vy": NaN}', "vy must be a finite number"),
    ('{"vtheta": true}', "vtheta must be a finite number"),
    ('{"speed": 0.1}', "unknown keys"),
    ('{"stand": 1}', "expected exactly"),
    ('{"stop": true, "vx": 0.1}', "expected exactly"),
    ('{"walk_to": [1, 0]}', r"expected exactly \{\"walk_to\": \[x, y, theta\]\}"),
    ('{"walk_to": [1, 0, NaN]}', r"theta must be a finite number \[rad\]"),
    ('{"walk_to": [1, 0, Infinity]}', "theta must be a finite number"),
    ('{"walk_to": [1, 0, 0], "vx": 1}', "expected exactly"),
    ('{"footsteps": []}', "at least one step"),
    ('{"footsteps": [["left", NaN, 0.1]]}', "footstep 0: x must be finite"),
    ('{"footsteps": [["up", 0.0, 0.1]]}', "side must be"),
    ('{"stop_walk": 1}', "expected exactly"),
])  # fmt: skip
def test_bad_steering_lines(line, match):
    with pytest.raises(ValueError, match=match):
        parse_command_line(line)


@pytest.mark.parametrize(("args", "match"), [
    (["--to", "nan", "0", "0"], "must be three finite numbers"),
    (["--to", "1", "0", "0", "--vx", "0.1"], "takes no --vx"),
])  # fmt: skip
def test_robot_refuses_a_bad_pose_before_connecting(args, match):
    result = CliRunner().invoke(main, ["robot", "--socket", "/nonexistent/robocup", *args])
    assert result.exit_code != 0 and match in result.output


def test_robot_is_steered_by_stdin_and_writes_a_log(sock_dir):
    path = str(sock_dir / "robocup")
    # packets enough for a loaded machine (the client answers each; "stop" ends it sooner)
    server = FakeLolaServer(path, lambda i, r: sensor_packet(r) if i < 15000 else None,
                            gap=0.002)
    log = sock_dir / "run.npz"
    proc = subprocess.Popen([*NAOGAIT, "robot", "--socket", path, "--log", str(log),
                             "--json"], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    proc.stdin.write('{"vx": 0.05}\nhello\n{"vx": "fast"}\n')
    proc.stdin.flush()
    deadline = time.monotonic() + 60.0
    while time.monotonic() < deadline:  # until the robot shows it walks
        if any(np.allclose(a.message["Chest"], WALKING) for a in server.answers[-5:]):
            break
        time.sleep(0.05)
    out, err = proc.communicate('{"stop": true}\n', timeout=60)
    server.join()
    assert proc.returncode == 0, err
    assert "stdin line 2 ignored: not JSON" in err
    assert "stdin line 3 ignored: vx must be a finite number" in err
    summary = json.loads(out.strip().splitlines()[-1])
    assert summary["end_reason"] == "stopped" and summary["safe_reason"] is None
    data = np.load(log)
    assert len(data["time"]) == summary["frames"] == len(server.answers)
    assert data["led_state"].max() == 1  # walked
    assert np.all(np.array(server.answers[-1].message["Stiffness"]) == 0.0)


def test_robot_runs_for_a_duration_and_reports_a_missing_socket(sock_dir):
    path = str(sock_dir / "robocup")
    server = FakeLolaServer(path, lambda i, r: sensor_packet(r) if i < 5000 else None)
    result = CliRunner().invoke(main, ["robot", "--socket", path, "--duration", "0.2",
                                       "--vx", "0.05", "--no-stdin", "--json"])
    server.join()
    assert result.exit_code == 0, result.output
    summary = json.loads(result.output.strip().splitlines()[-1])
    assert summary["end_reason"] == "stopped"
    result = CliRunner().invoke(main, ["robot", "--socket", str(sock_dir / "none"),
                                       "--connect-timeout", "0.2", "--no-stdin"])
    assert result.exit_code != 0 and "cannot connect to LoLA" in result.output
    result = CliRunner().invoke(main, ["robot", "--vx", "nan", "--no-stdin"])
    assert result.exit_code != 0 and "must be finite" in result.output


def test_sim_lola_serves_896_byte_packets_and_applies_answers(sock_dir):
    path = str(sock_dir / "robocup")
    env = dict(os.environ, MUJOCO_GL="egl")
    proc = subprocess.Popen([*NAOGAIT, "sim-lola", "--socket", path, "--preset", "ideal",
                             "--duration", "0.12", "--settle", "0.0", "--json"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    deadline = time.monotonic() + 60.0
    while not Path(path).exists():
        assert time.monotonic() < deadline and proc.poll() is None, proc.stderr.read()
        time.sleep(0.05)
    s = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    s.connect(path)
    s.settimeout(10.0)
    sizes = []
    for _ in range(10):
        data = b""
        while len(data) < 896:
            data += s.recv(896 - len(data))
        sizes.append(len(data))
        packet = msgpack.unpackb(data, raw=False)
        answer = {"Position": packet["Position"], "Stiffness": [0.7] * 25}
        s.sendall(msgpack.packb(answer, use_single_float=True))
    out, err = proc.communicate(timeout=60)
    s.close()
    assert proc.returncode == 0, err
    summary = json.loads(out.strip().splitlines()[-1])
    assert summary["frames"] == 10 and summary["applied"] == 10 and not summary["fell"]
    assert sizes == [896] * 10
    assert packet["Accelerometer"][2] < -9.0  # raw: points like gravity, robot upright
