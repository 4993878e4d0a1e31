"""The soak: a short one end to end (its JSON against the chunks' own logs), chunking, commands
over the command range, and the same events with one job or two."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from click.testing import CliRunner

from naogait.cli import main
from naogait.cli.soak import run_soak
from naogait.errors import InvalidInput
from naogait.sim.soak import SoakConfig, chunk_specs, random_command
from naogait.walk.command import CommandLimits

KEYS = {"sim_hours", "falls", "falls_per_hour", "distance_m", "crashes", "nonfinite_commands",
        "limit_violations", "tick_us", "rss_growth_mb"}


@pytest.fixture(scope="module")
def two_minutes(tmp_path_factory):
    out = tmp_path_factory.mktemp("soak")
    result = CliRunner().invoke(main, ["soak", "--hours", str(2.0 / 60.0), "--seed", "3",
                                       "--jobs", "1", "--out", str(out), "--no-progress",
                                       "--json"])  # fmt: skip
    return result, out


def test_a_two_minute_soak_reports_what_its_chunk_logs_say(two_minutes) -> None:
    result, out = two_minutes
    assert result.exit_code == 0, result.output + repr(result.exception)
    summary = json.loads(result.output.strip().splitlines()[-1])
    assert KEYS <= set(summary)
    report = json.loads((out / "soak.json").read_text())
    assert report["summary"] == summary
    chunks = report["chunks"]
    events = [e for c in chunks for e in c["events"]]
    # Counted again from the chunks' event logs and their own numbers.
    falls = sum(1 for e in events if e[1] == "fall")
    assert summary["falls"] == falls == sum(c["falls"] for c in chunks)
    assert summary["falls_per_hour"] == pytest.approx(falls / (2.0 / 60.0), rel=1e-4)
    assert summary["sim_hours"] == pytest.approx(2.0 / 60.0, abs=1e-6)
    assert summary["cycles"] == 12000
    assert summary["distance_m"] == pytest.approx(sum(c["distance_m"] for c in chunks),
                                                  abs=1e-3)
    assert summary["distance_m"] > 0.5  # it walked
    assert summary["commands"] == sum(1 for e in events if e[1] == "command") >= 12
    assert summary["crashes"] == 0 and report["crashes"] == []
    assert summary["nonfinite_commands"] == 0
    assert summary["limit_violations"] == 0
    bad = sum(1 for e in events if e[1] == "bad_command")
    assert bad == 0  # the simulator refused nothing either
    tick = summary["tick_us"]
    assert 0.0 < tick["p50"] <= tick["p99"] <= tick["max"]
    assert math.isfinite(summary["rss_growth_mb"])
    text = (out / "soak.md").read_text()
    assert f"- falls: {falls} (" in text


def test_chunks_cover_the_hours_and_bad_input_is_refused() -> None:
    cfg = SoakConfig()
    specs = chunk_specs(0.1, 7, cfg)
    assert [s.index for s in specs] == [0, 1, 2]
    assert [s.duration for s in specs] == pytest.approx([120.0, 120.0, 120.0])
    assert sum(s.duration for s in chunk_specs(1.01, 0, cfg)) == pytest.approx(3636.0)
    for hours in (0.0, -1.0, math.inf, math.nan):
        with pytest.raises(InvalidInput, match="hours must be a positive number"):
            chunk_specs(hours, 0, cfg)
    with pytest.raises(InvalidInput, match="seed must be an integer >= 0"):
        chunk_specs(1.0, -1, cfg)
    with pytest.raises(InvalidInput, match=r"SoakConfig\.push_rate"):
        SoakConfig(push_rate=-1.0)
    with pytest.raises(InvalidInput, match=r"SoakConfig\.preset"):
        SoakConfig(preset="moon")
    with pytest.raises(InvalidInput, match=r"SoakConfig\.command_interval"):
        SoakConfig(command_interval=(5.0, 2.0))


def test_commands_fill_the_whole_command_ellipsoid() -> None:
    limits = CommandLimits()
    rng = np.random.default_rng(0)
    cmds = np.array([random_command(rng, limits) for _ in range(4000)])
    x_max = np.where(cmds[:, 0] >= 0.0, limits.forward, limits.backward)
    e = (cmds[:, 0] / x_max) ** 2 + (cmds[:, 1] / limits.sideways) ** 2 + \
        (cmds[:, 2] / limits.turn) ** 2
    assert np.all(e <= 1.0)
    # Uniform over the volume: the fraction inside the half-size ellipsoid is 1/8.
    assert np.mean(e <= 0.25) == pytest.approx(0.125, abs=0.02)
    assert cmds[:, 0].max() > 0.9 * limits.forward
    assert cmds[:, 0].min() < -0.9 * limits.backward
    assert np.abs(cmds[:, 1]).max() > 0.9 * limits.sideways
    assert np.abs(cmds[:, 2]).max() > 0.9 * limits.turn


def test_one_job_or_two_give_the_same_chunks() -> None:
    cfg = SoakConfig(chunk_duration=4.0, push_rate=0.5, ball_rate=0.25)
    one = run_soak(8.0 / 3600.0, 11, jobs=1, config=cfg)
    two = run_soak(8.0 / 3600.0, 11, jobs=2, config=cfg)
    keep = ("index", "sim_seed", "sim_time", "falls", "distance_m", "events",
            "nonfinite_commands", "limit_violations")  # fmt: skip
    assert len(one.chunks) == 2
    assert [{k: c[k] for k in keep} for c in one.chunks] == \
        [{k: c[k] for k in keep} for c in two.chunks]
    assert any(e[1] == "push" for c in one.chunks for e in c["events"])
    assert one.chunks[0]["events"] != one.chunks[1]["events"]  # independent chunks
