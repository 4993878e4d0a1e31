"""The NAO data file loader: the shipped table loads, malformed tables name the bad field."""

from __future__ import annotations

import copy
import json
import math
import re
from importlib import resources
from pathlib import Path

import numpy as np
import pytest

from naogait.errors import ModelDataError
from naogait.model import JOINT_NAMES, NaoModel
from naogait.model.nao import LINK_NAMES


@pytest.fixture(scope="module")
def raw() -> dict:
    text = resources.files("naogait.model").joinpath("data", "nao_h25_v5.json").read_text()
    return json.loads(text)


def test_default_loads_the_documented_robot(model: NaoModel, raw: dict) -> None:
    assert set(model.links) == set(LINK_NAMES)
    assert set(model.joints) == set(JOINT_NAMES)
    # Independent sums from the raw table, not from the loader.
    assert model.total_mass == pytest.approx(sum(v["mass"] for v in raw["links"].values()))
    assert model.lengths["FootHeight"] == raw["kinematics"]["FootHeight"]["value"]
    assert model.leg_length == pytest.approx(0.1 + 0.1029 + 0.04519)
    assert model.sources, "the data file keeps its sources"
    lower, upper = model.joint_limits()
    assert np.all(lower < upper)
    for joint in model.joints.values():
        assert np.linalg.norm(joint.axis) == pytest.approx(1.0)


def _mutated(raw: dict, path: tuple, value: object = None, delete: bool = False) -> dict:
    data = copy.deepcopy(raw)
    node = data
    for key in path[:-1]:
        node = node[key]
    if delete:
        del node[path[-1]]
    else:
        node[path[-1]] = value
    return data


@pytest.mark.parametrize(
    ("path", "field"),
    [
        (("links", "LThigh", "mass"), "links.LThigh.mass"),
        (("links", "RTibia", "com"), "links.RTibia.com"),
        (("links", "Head", "inertia_about_com", "izz"), "links.Head.inertia_about_com.izz"),
        (("joints", "LKneePitch", "axis"), "joints.LKneePitch.axis"),
        (("joints", "RAnkleRoll", "lower"), "joints.RAnkleRoll.lower"),
        (("kinematics", "FootHeight"), "kinematics.FootHeight"),
        (("imu", "gyrometer_xyz"), "imu.gyrometer_xyz"),
        (("fsr", "positions", "LFoot/FSR/RearLeft"), "fsr.positions.LFoot/FSR/RearLeft"),
        (("links", "LHand"), "links.LHand"),
    ],
)
def test_missing_key_names_the_field(raw: dict, path: tuple, field: str) -> None:
    with pytest.raises(ModelDataError, match=re.escape(f"missing field '{field}'")):
        NaoModel.from_dict(_mutated(raw, path, delete=True))


@pytest.mark.parametrize(
    ("path", "value", "field"),
    [
        (("links", "LThigh", "com"), [0.0, 0.0], "links.LThigh.com"),
        (("joints", "HeadYaw", "origin_xyz_in_parent"), [[0.0, 0.0, 0.1]],
         "joints.HeadYaw.origin_xyz_in_parent"),
        (("imu", "accelerometer_xyz"), [0.0, 0.0, 0.0, 0.0], "imu.accelerometer_xyz"),
        (("foot", "left_sole_outline_HULKs"), [[0.0, 0.0, 0.0]], "foot.left_sole_outline_HULKs"),
    ],
)
def test_wrong_shape_names_the_field(raw: dict, path: tuple, value: object, field: str) -> None:
    with pytest.raises(ModelDataError, match=re.escape(f"'{field}' must have shape")):
        NaoModel.from_dict(_mutated(raw, path, value))


@pytest.mark.parametrize(
    ("path", "value", "field"),
    [
        (("links", "LFoot", "mass"), math.nan, "links.LFoot.mass"),
        (("links", "LFoot", "com"), [0.0, math.inf, 0.0], "links.LFoot.com"),
        (("links", "Torso", "inertia_about_com", "ixy"), -math.inf,
         "links.Torso.inertia_about_com.ixy"),
        (("joints", "LHipPitch", "upper"), math.nan, "joints.LHipPitch.upper"),
        (("foot", "left_sole_extents_primary", "toe_x"), math.inf,
         "foot.left_sole_extents_primary.toe_x"),
    ],
)
def test_non_finite_names_the_field(raw: dict, path: tuple, value: object, field: str) -> None:
    with pytest.raises(ModelDataError, match=re.escape(f"'{field}' must be finite")):
        NaoModel.from_dict(_mutated(raw, path, value))


def test_non_number_and_inconsistent_values_are_refused(raw: dict) -> None:
    with pytest.raises(ModelDataError, match=re.escape("'links.LTibia.mass' must be a number")):
        NaoModel.from_dict(_mutated(raw, ("links", "LTibia", "mass"), "heavy"))
    with pytest.raises(ModelDataError, match=re.escape("'links.LTibia.mass' must be positive")):
        NaoModel.from_dict(_mutated(raw, ("links", "LTibia", "mass"), 0.0))
    unit = re.escape("'joints.LKneePitch.axis' must be a unit vector")
    with pytest.raises(ModelDataError, match=unit):
        NaoModel.from_dict(_mutated(raw, ("joints", "LKneePitch", "axis"), [0.0, 2.0, 0.0]))
    with pytest.raises(ModelDataError, match=r"lower .* must be below upper"):
        NaoModel.from_dict(_mutated(raw, ("joints", "LKneePitch", "lower"), 3.0))
    with pytest.raises(ModelDataError, match="unknown link 'Tail'"):
        NaoModel.from_dict(_mutated(raw, ("joints", "LKneePitch", "parent_link"), "Tail"))
    with pytest.raises(ModelDataError, match="top level must be a JSON object"):
        NaoModel.from_dict([1, 2, 3])  # type: ignore[arg-type]


def test_from_file_refuses_invalid_json(tmp_path: Path) -> None:
    bad = tmp_path / "nao.json"
    bad.write_text("{not json")
    with pytest.raises(ModelDataError, match="not valid JSON"):
        NaoModel.from_file(bad)


def test_from_file_round_trip(tmp_path: Path, raw: dict) -> None:
    path = tmp_path / "nao.json"
    path.write_text(json.dumps(raw))
    loaded = NaoModel.from_file(path)
    default = NaoModel.default()
    assert loaded.total_mass == default.total_mass
    np.testing.assert_array_equal(loaded.links["LFoot"].com, default.links["LFoot"].com)
