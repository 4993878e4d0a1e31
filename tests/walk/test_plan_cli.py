"""``naogait plan``: numbers, JSON and the figure."""

from __future__ import annotations

import json

from click.testing import CliRunner

from naogait.cli import main


def test_plan_writes_json_and_png(tmp_path) -> None:
    png = tmp_path / "plan.png"
    result = CliRunner().invoke(main, ["plan", "--vx", "0.1", "--vtheta", "0.3", "--duration",
                                       "1.5", "--plot", str(png), "--json"])
    assert result.exit_code == 0, result.output
    summary = json.loads(result.output.strip().splitlines()[-1])
    assert summary["final_state"] == "standing"
    assert summary["steps"] >= 4 and summary["ik_not_ok_cycles"] == 0
    assert summary["zmp_rms_error_m"] < 0.02
    assert not summary["clipped"]
    assert png.stat().st_size > 10_000 and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_plan_clips_and_reports() -> None:
    result = CliRunner().invoke(main, ["plan", "--vx", "1.0", "--duration", "0.5", "--json"])
    assert result.exit_code == 0, result.output
    summary = json.loads(result.output.strip().splitlines()[-1])
    assert summary["clipped"] and summary["command"][0] < 1.0


def test_plan_refuses_non_finite_command() -> None:
    result = CliRunner().invoke(main, ["plan", "--vx", "nan"])
    assert result.exit_code == 2
    assert "vx must be finite" in result.output
