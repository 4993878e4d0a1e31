"""The pose figure and the ``naogait pose`` command."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from naogait.cli import main
from naogait.errors import InvalidInput
from naogait.model import NaoModel
from naogait.model.ik import inverse_kinematics, walking_stance
from naogait.model.kinematics import forward_kinematics
from naogait.model.transforms import pose_from_xyz_rpy
from naogait.plotting.pose import plot_pose, soles_on_ground, support_polygon

pytest.importorskip("matplotlib")

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def test_support_polygon_of_the_stance_spans_both_soles(model: NaoModel) -> None:
    fk = forward_kinematics(model, walking_stance(model), "left")
    assert soles_on_ground(fk) == ["left", "right"]
    poly = support_polygon(model, fk)
    toe, heel = model.foot.toe_x, model.foot.heel_x
    outer = model.foot.outer_y
    # Independent bounds: the hull spans heel to toe and outer edge to outer edge.
    assert poly[:, 0].max() == pytest.approx(toe, abs=2e-3)
    assert poly[:, 0].min() == pytest.approx(heel, abs=2e-3)
    assert poly[:, 1].max() == pytest.approx(outer, abs=1e-6)
    assert poly[:, 1].min() == pytest.approx(-0.1 - outer, abs=1e-6)
    # Counter-clockwise (positive area, shoelace formula).
    x, y = poly[:, 0], poly[:, 1]
    assert 0.5 * np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y) > 0.0


def test_lifted_foot_is_not_in_the_support_polygon(model: NaoModel) -> None:
    sole = pose_from_xyz_rpy([0.05, 0.1, 0.03], [0.0, 0.0, 0.2])
    result = inverse_kinematics(model, "right", [0.0, 0.03, 0.25], sole)
    fk = forward_kinematics(model, result.q, "right")
    assert soles_on_ground(fk) == ["right"]
    poly = support_polygon(model, fk)
    assert poly[:, 1].max() == pytest.approx(-model.foot.inner_y, abs=1e-6)


def test_plot_pose_writes_a_png(model: NaoModel, tmp_path: Path) -> None:
    out = plot_pose(model, walking_stance(model), tmp_path / "sub" / "pose.png")
    assert out == tmp_path / "sub" / "pose.png"
    data = out.read_bytes()
    assert data[:8] == PNG_MAGIC and len(data) > 20_000
    swing = plot_pose(model, {"RKneePitch": 0.5}, tmp_path / "zero.png", support="right")
    assert swing.read_bytes()[:8] == PNG_MAGIC


def test_plot_pose_refuses_bad_input(model: NaoModel, tmp_path: Path) -> None:
    with pytest.raises(InvalidInput, match=r"path must end in \.png"):
        plot_pose(model, None, tmp_path / "pose.jpg")
    with pytest.raises(InvalidInput, match="support must be 'left' or 'right'"):
        plot_pose(model, None, tmp_path / "pose.png", support="up")
    with pytest.raises(InvalidInput, match="unknown joint name"):
        plot_pose(model, {"Tail": 1.0}, tmp_path / "pose.png")


def test_cli_pose_default_is_the_walking_stance(tmp_path: Path) -> None:
    out = tmp_path / "pose.png"
    result = CliRunner().invoke(main, ["pose", "--plot", str(out), "--json"])
    assert result.exit_code == 0, result.output
    summary = json.loads(result.output.strip().splitlines()[-1])
    np.testing.assert_allclose(summary["com"], [0.0, -0.05, 0.26], atol=1e-6)
    np.testing.assert_allclose(summary["swing_sole_position"], [0.0, -0.1, 0.0], atol=1e-9)
    assert out.read_bytes()[:8] == PNG_MAGIC
    assert summary["plot"] == str(out)


def test_cli_pose_with_joint_angles(tmp_path: Path) -> None:
    model = NaoModel.default()
    angles = {"LKneePitch": 1.2, "LHipPitch": -0.6, "RHipYawPitch": -0.2}
    path = tmp_path / "q.json"
    path.write_text(json.dumps(angles))
    for arg in (json.dumps(angles), str(path)):
        result = CliRunner().invoke(main, ["pose", "--q", arg, "--support", "right",
                                           "--com-height", "0.24", "--json"])
        assert result.exit_code == 0, result.output
        summary = json.loads(result.output.strip().splitlines()[-1])
        q = walking_stance(model, com_height=0.24)
        q.update(angles, LHipYawPitch=-0.2)
        fk = forward_kinematics(model, q, "right")
        np.testing.assert_allclose(summary["com"], fk.com, atol=1e-12)
        assert summary["q"]["LHipYawPitch"] == -0.2


@pytest.mark.parametrize(("args", "message"), [
    (["--q", "{not json"], "not a JSON object"),
    (["--q", "[1, 2]"], "must be a JSON object"),
    (["--q", '{"LKneePitch": "bent"}'], "must be a finite number"),
    (["--q", '{"Tail": 0.1}'], "unknown joint names"),
    (["--com-height", "0.4"], "is not reachable"),
    (["--com-height", "nan"], "com_height must be a finite number"),
    (["--support", "up"], "Invalid value for '--support'"),
])
def test_cli_pose_bad_arguments(args: list[str], message: str) -> None:
    result = CliRunner().invoke(main, ["pose", *args])
    assert result.exit_code == 2
    assert message in result.output
