"""``Simulation.from_urdf`` on the ros-naoqi NAO V5 URDF (meshes not shipped)."""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
from sim_helpers import MODEL

from naogait.errors import InvalidInput
from naogait.model.joints import JOINT_NAMES
from naogait.sim import HoldPose, Simulation

URDF = Path(__file__).resolve().parents[1] / "data" / "nao_v5.urdf"


def _urdf_mass_without_fingers() -> float:
    root = ET.parse(URDF).getroot()
    fingers = {j.find("child").get("link") for j in root.findall("joint")
               if j.find("mimic") is not None and j.find("mimic").get("joint") in ("LHand",
                                                                                    "RHand")}
    total = 0.0
    for link in root.findall("link"):
        inertial = link.find("inertial")
        if inertial is not None and link.get("name") not in fingers:
            total += float(inertial.find("mass").get("value"))
    return total


def test_from_urdf_loads_and_stands() -> None:
    sim = Simulation.from_urdf(URDF, preset="thesis", seed=0)
    m = sim.mj_model
    for name in JOINT_NAMES:
        assert m.joint(name).name == name
    result = sim.run(HoldPose(), 3.0)
    assert not result.fell
    assert result.log["com"][-1, 2] == pytest.approx(0.26, abs=0.015)
    assert np.all(result.log["foot_force"][-10:] > 10.0)


def test_from_urdf_mass_and_frames_come_from_the_urdf() -> None:
    sim = Simulation.from_urdf(URDF, preset="ideal", seed=0)
    mass = sim.mj_model.body_mass[sim.index.robot_bodies].sum()
    assert mass == pytest.approx(_urdf_mass_without_fingers(), abs=1e-9)
    # URDF soles sit 0.04511 m below the ankles (NaoModel: 0.04519)
    m = sim.mj_model
    assert m.site_pos[sim.index.sole_site["left"]][2] == pytest.approx(-0.04511)
    # the built-in model and the URDF model agree on the standing CoM to a millimetre
    ref = Simulation(MODEL, preset="ideal", seed=0)
    a = HoldPose()
    com_urdf = sim.run(a, 0.5).log["com"][-1]
    com_ref = ref.run(a, 0.5).log["com"][-1]
    np.testing.assert_allclose(com_urdf, com_ref, atol=2e-3)


def test_from_urdf_missing_file() -> None:
    with pytest.raises(InvalidInput, match="does not exist"):
        Simulation.from_urdf("no/such/nao.urdf")


def test_from_urdf_rejects_incomplete_descriptions(tmp_path: Path) -> None:
    text = URDF.read_text()
    no_knee = re.sub(r'<joint name="LKneePitch".*?</joint>', "", text, flags=re.S)
    path = tmp_path / "no_knee.urdf"
    path.write_text(no_knee)
    with pytest.raises(InvalidInput, match="lacks the NAOqi joints"):
        Simulation.from_urdf(path)
    no_sole = text.replace('<link name="r_sole"/>', "")
    path.write_text(no_sole)
    with pytest.raises(InvalidInput, match="lacks the frame"):
        Simulation.from_urdf(path)
    path.write_text("<robot><link")
    with pytest.raises(InvalidInput, match="not valid XML"):
        Simulation.from_urdf(path)
    path.write_text("<mujoco/>")
    with pytest.raises(InvalidInput, match="root element must be <robot>"):
        Simulation.from_urdf(path)
