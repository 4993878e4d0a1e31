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


def test_walk_cli_says_when_the_command_is_clipped() -> None:
    def run(vtheta: str, *more: str) -> str:
        res = CliRunner().invoke(main, ["walk", "--vx", "0", "--vtheta", vtheta, "--duration",
                                        "0.3", "--preset", "ideal", "--open-loop", *more])
        assert res.exit_code == 0, res.output
        return res.output

    out = run("1.5")
    assert "clipped to vx=0.000 vy=0.000 vtheta=0.500" in out  # the thesis' 0.5 rad/s
    assert "--reach-limits" in out
    assert "clipped" not in run("1.5", "--reach-limits")  # the legs' reach allows 1.5 rad/s
    out = run("2.0", "--reach-limits")
    assert "vtheta=1.500 by the limits" in out and "turn 1.50 rad/s" in out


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


def test_references_carried_by_the_support_foot_against_pose_composition() -> None:
    """carried_by_support against GroundPose compositions, S_true (+) (S_plan^-1 (+) r)."""
    from naogait.sim.result import carried_by_support
    from naogait.walk.ground import GroundPose

    rng = np.random.default_rng(4)
    n = 200
    support = rng.integers(-1, 2, n)
    plan = np.column_stack([rng.normal(0, 1, n), rng.normal(0, 1, n), rng.uniform(-3, 3, n)])
    sole_pos = rng.normal(0, 1, (n, 2, 3))
    heading = rng.uniform(-3, 3, (n, 2))
    ref = rng.normal(0, 1, (n, 3))
    log = {"support_ref": plan, "support": support, "sole_pos": sole_pos,
           "sole_heading": heading}
    out = carried_by_support(log, ref)
    for k in range(n):
        if support[k] < 0:
            assert np.isnan(out[k, :2]).all()
            continue
        s_true = GroundPose(*sole_pos[k, support[k], :2], heading[k, support[k]])
        point = s_true @ (GroundPose(*plan[k]).inverse() @ GroundPose(ref[k, 0], ref[k, 1]))
        np.testing.assert_allclose(out[k, :2], (point.x, point.y), atol=1e-12)
    np.testing.assert_array_equal(out[:, 2], ref[:, 2])


def test_the_log_keeps_the_planned_and_the_true_support_poses() -> None:
    """support_ref is the engine's support sole, sole_heading the soles' true headings."""
    from naogait.engine import WalkEngine
    from naogait.sim import walk_config_for

    engine = WalkEngine(MODEL, walk_config_for("thesis"))
    sim = Simulation(MODEL, preset="thesis", seed=1, period=engine.period)
    planned, headings = [], []

    def keep(s, _frame, _command) -> None:
        pose = engine.support_pose()
        planned.append((pose.x, pose.y, pose.yaw))
        xmat = s.mj_data.site_xmat
        headings.append([np.arctan2(xmat[site, 3], xmat[site, 0])
                         for site in s.truth.sole_sites])

    result = sim.run(engine, 4.0, command=(0.1, 0.05, 0.1), on_cycle=keep)
    np.testing.assert_allclose(result.log["support_ref"], planned, atol=1e-12)
    np.testing.assert_allclose(result.log["sole_heading"], headings, atol=1e-12)
    assert np.ptp(result.log["support_ref"][:, 2]) > 0.05  # the plan turned


def test_a_log_without_the_support_poses_is_plotted_in_the_engines_frame(tmp_path) -> None:
    result = Simulation(MODEL, preset="thesis", seed=0).run(HoldPose(), 0.3)
    log = {k: v for k, v in result.log.items() if k not in ("support_ref", "sole_heading")}
    assert plot_run(log, tmp_path / "old.png").stat().st_size > 10_000
