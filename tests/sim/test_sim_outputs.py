"""Video, plots and the ``naogait walk`` command line."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner
from sim_helpers import MODEL

from naogait.cli import main
from naogait.errors import InvalidInput
from naogait.sim import HoldPose, Simulation
from naogait.sim.plots import plot_run


def test_video_is_written_and_shows_the_robot(tmp_path: Path) -> None:
    import imageio.v3 as iio

    path = tmp_path / "stand.mp4"
    sim = Simulation(MODEL, preset="ideal", seed=0)
    sim.run(HoldPose(), 0.5, video=path)
    frames = iio.imread(path)
    assert frames.shape[0] == pytest.approx(16, abs=1)  # 30 fps, first frame at t = 0
    assert frames.shape[1:] == (480, 640, 3)
    # the white robot is in the middle of the picture: bright pixels there, green floor around
    frame = frames[-1].astype(float)
    centre = frame[140:400, 260:400]
    assert np.mean(centre.min(axis=2) > 180) > 0.05
    corner = frame[400:, :80]
    assert np.mean(corner[..., 1] > corner[..., 0] + 20) > 0.8


def test_plot_is_written(tmp_path: Path) -> None:
    result = Simulation(MODEL, preset="thesis", seed=0).run(HoldPose(), 0.5)
    out = plot_run(result, tmp_path / "run.png", title="stand")
    assert out.stat().st_size > 10_000
    with pytest.raises(InvalidInput, match="log lacks the signals"):
        plot_run({"time": np.zeros(3)}, tmp_path / "bad.png")


def test_walk_cli_json(tmp_path: Path) -> None:
    runner = CliRunner()
    plot = tmp_path / "walk.png"
    log = tmp_path / "walk.npz"
    res = runner.invoke(main, ["walk", "--vx", "0.05", "--duration", "0.6", "--preset",
                               "ideal", "--seed", "2", "--json", "--plot", str(plot),
                               "--log", str(log), "--open-loop"])
    assert res.exit_code == 0, res.output
    metrics = json.loads(res.output.strip().splitlines()[-1])
    for key in ("fell", "fall_time", "distance", "mean_velocity", "gyro_std", "duration",
                "preset", "seed"):
        assert key in metrics
    assert metrics["preset"] == "ideal" and metrics["seed"] == 2
    assert metrics["open_loop"] is True
    assert metrics["duration"] == pytest.approx(0.6)
    assert plot.exists() and log.exists()


@pytest.mark.parametrize(("args", "message"), [
    (["--duration", "0"], "--duration"),
    (["--vx", "nan"], "--vx"),
    (["--preset", "perfect"], "--preset"),
    (["--seed", "-1"], "--seed"),
])  # fmt: skip
def test_walk_cli_bad_arguments(args: list[str], message: str) -> None:
    res = CliRunner().invoke(main, ["walk", *args])
    assert res.exit_code != 0
    assert message in res.output
