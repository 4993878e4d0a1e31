"""Walking to a pose and following footsteps on the simulated NAO, against its truth."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from click.testing import CliRunner

from naogait.cli import main
from naogait.engine import WalkEngine
from naogait.errors import InvalidInput
from naogait.model import NaoModel
from naogait.sim import Simulation, walk_config_for
from naogait.sim.walk_to import random_target, run_walk_to

#: Seeds of the robots and targets (a fixed list; the benchmark reports seeds 10-19).
SEEDS = (0, 1, 2)
#: The issue's largest arrival errors [m], [rad].
MAX_POSITION_ERROR = 0.06
MAX_HEADING_ERROR = math.radians(6.0)


def test_random_targets_lie_within_2_m_and_pi() -> None:
    targets = np.array([random_target(seed) for seed in range(200)])
    assert np.all(np.hypot(targets[:, 0], targets[:, 1]) <= 2.0)
    assert np.all(np.abs(targets[:, 2]) <= math.pi)
    assert random_target(3) == random_target(3) != random_target(4)


@pytest.fixture(scope="module")
def model() -> NaoModel:
    return NaoModel.default()


@pytest.mark.slow
@pytest.mark.parametrize("seed", SEEDS)
def test_the_ideal_robot_arrives_within_the_bounds(model, seed) -> None:
    engine = WalkEngine(model, walk_config_for("ideal"))
    sim = Simulation(model, preset="ideal", seed=seed, period=engine.period)
    target = random_target(seed)
    result = run_walk_to(sim, engine, target, duration=120.0)
    assert result.arrived and not result.fell, result
    assert result.position_error <= MAX_POSITION_ERROR
    assert abs(result.heading_error) <= MAX_HEADING_ERROR
    assert result.time_to_arrive is not None and result.time_to_arrive > result.distance / 0.2
    # the run ended a second after the arrival, standing
    assert result.time[-1] == pytest.approx(result.time_to_arrive + 1.0, abs=0.05)
    assert len(result.true_path) == len(result.measured_path) == len(result.time)


def _sole(sim: Simulation, side: str) -> tuple[float, float, float]:
    site = sim.truth.sole_sites[0 if side == "left" else 1]
    p, r = sim.mj_data.site_xpos[site], sim.mj_data.site_xmat[site]
    return float(p[0]), float(p[1]), math.atan2(r[3], r[0])


@pytest.mark.slow
def test_footsteps_are_followed_on_the_ideal_robot(model) -> None:
    steps = [("left", 0.04, 0.1, 0.1), ("right", 0.04, -0.1, 0.0), ("left", 0.03, 0.11, 0.0),
             ("right", 0.0, -0.12, -0.1), ("left", -0.03, 0.1, 0.0), ("right", 0.02, -0.1, 0.0)]
    engine = WalkEngine(model, walk_config_for("ideal"))
    sim = Simulation(model, preset="ideal", seed=0, period=engine.period)
    landed: list[tuple[str, tuple[float, float, float]]] = []
    seen = {"support": None, "plan": None}

    def start(e: WalkEngine) -> None:
        seen["plan"] = e.set_footsteps(steps)

    def on_cycle(s: Simulation, frame, command) -> None:
        support = engine.telemetry.support
        if support != seen["support"]:
            seen["support"] = support
            landed.append((support, _sole(s, support)))

    result = sim.run(engine, 8.0, start=start, on_cycle=on_cycle)
    assert not result.fell and seen["plan"].clipped == ()
    assert not engine.walking
    sides = [side for side, _ in landed]
    assert sides[1:8] == ["left", "right", "left", "right", "left", "right", "left"]
    for (_, (px, py, pyaw)), (side, (x, y, yaw)), asked in zip(landed, landed[1:], steps,
                                                              strict=False):  # fmt: skip
        c, s = math.cos(pyaw), math.sin(pyaw)
        rel = (c * (x - px) + s * (y - py), -s * (x - px) + c * (y - py), yaw - pyaw)
        assert side == asked[0]
        assert rel[:2] == pytest.approx(asked[1:3], abs=0.01), (side, rel, asked)
        assert rel[2] == pytest.approx(asked[3], abs=math.radians(3.0))
    # then the feet close (the first footstep stays on the standing support: no exchange)
    assert len(landed) == 1 + len(steps) + 1
    (_, (px, py, pyaw)), (_, (x, y, yaw)) = landed[-2], landed[-1]
    c, s = math.cos(pyaw), math.sin(pyaw)
    beside = (c * (x - px) + s * (y - py), -s * (x - px) + c * (y - py))
    assert beside == pytest.approx((0.0, engine.limits.nominal_width), abs=0.01)


def test_a_bad_target_is_refused(model) -> None:
    engine = WalkEngine(model, walk_config_for("ideal"))
    sim = Simulation(model, preset="ideal", seed=0, period=engine.period)
    with pytest.raises(InvalidInput, match="three finite numbers"):
        run_walk_to(sim, engine, (0.0, math.nan, 0.0), duration=1.0)


@pytest.mark.slow
def test_walk_to_on_the_command_line(tmp_path) -> None:
    plot = tmp_path / "path.png"
    result = CliRunner().invoke(main, ["walk", "--to", "0.3", "-0.1", "0.6", "--preset",
                                       "ideal", "--json", "--plot", str(plot)])
    assert result.exit_code == 0, result.output
    summary = json.loads(result.output.strip().splitlines()[-1])
    for key in ("arrived", "target", "final_pose", "position_error_m", "heading_error_rad",
                "time_to_arrive_s"):
        assert key in summary
    assert summary["arrived"] is True and summary["target"] == [0.3, -0.1, 0.6]
    fx, fy, ftheta = summary["final_pose"]
    assert summary["position_error_m"] == pytest.approx(math.hypot(fx - 0.3, fy + 0.1))
    assert summary["heading_error_rad"] == pytest.approx(ftheta - 0.6)
    assert summary["position_error_m"] <= MAX_POSITION_ERROR
    assert plot.stat().st_size > 10_000


@pytest.mark.parametrize(("args", "match"), [
    (["--to", "nan", "0", "0"], "X must be finite"),
    (["--to", "0", "0", "inf"], "THETA must be finite"),
    (["--to", "1", "0", "0", "--vx", "0.1"], "takes no --vx"),
])  # fmt: skip
def test_bad_walk_to_arguments_are_refused(args, match) -> None:
    result = CliRunner().invoke(main, ["walk", *args])
    assert result.exit_code != 0 and match in result.output
