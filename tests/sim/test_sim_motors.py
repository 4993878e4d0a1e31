"""Joint motors and the servo law derived from them; the sole outline's contact pads."""

from __future__ import annotations

import json
import math
from dataclasses import replace
from importlib import resources

import numpy as np
import pytest

from naogait.errors import InvalidInput
from naogait.model import NaoModel
from naogait.sim.gap import ServoConfig
from naogait.sim.motors import joint_motors, servo_law
from naogait.sim.soles import polygon_area, sole_pads


def _motor_table() -> tuple[dict, dict]:
    data = json.loads(resources.files("naogait.model").joinpath(
        "data", "nao_h25_v5.json").read_text())
    return data["joints"], data["motors_V6_datasheet"]


def test_back_emf_damping_from_the_motor_datasheet() -> None:
    """D = N^2 tau_m / w_m from the motor's own figures (stall torque, no-load rpm)."""
    joints, motors = _motor_table()
    for name in ("LKneePitch", "LHipRoll", "HeadYaw"):
        m = joints[name]["motor_V6_datasheet"]
        motor = motors[str(m["motor_type"])]
        tau_m = motor["stall_torque_mNm"] / 1000.0
        w_m = motor["no_load_rpm"] * 2.0 * math.pi / 60.0
        expected = m["gear_ratio"] ** 2 * tau_m / w_m
        assert joint_motors()[name].back_emf_damping == pytest.approx(expected, rel=2e-3)
    assert joint_motors()["LKneePitch"].back_emf_damping == pytest.approx(1.22, abs=0.01)
    assert joint_motors()["LHipRoll"].back_emf_damping == pytest.approx(2.89, abs=0.01)


def test_servo_law_uniform_and_from_the_boards() -> None:
    uniform = ServoConfig(kp=21.1, board_gain=None, damping=0.3, torque_limit=5.0)
    law = servo_law(uniform, "LKneePitch")
    assert (law.kp, law.damping, law.torque_limit) == (21.1, 0.3, 5.0)
    boards = replace(uniform, board_gain=10.0, damping=None, torque_limit=math.inf)
    stall = joint_motors()["LHipRoll"].stall_torque
    law = servo_law(boards, "LHipRoll")
    assert law.kp == pytest.approx(10.0 * stall)
    assert law.torque_limit == stall
    assert law.damping == joint_motors()["LHipRoll"].back_emf_damping
    with pytest.raises(InvalidInput, match="feedback"):
        ServoConfig(feedback="encoder")


def test_sole_pads_keep_the_area_and_are_minimal() -> None:
    outline = NaoModel.default().foot.sole_outline("left")
    pads = sole_pads(outline, keep=0.97)
    full = polygon_area(outline)
    assert polygon_area(pads) >= 0.97 * full
    # no further vertex can go without losing more than 3 % of the area
    for j in range(len(pads)):
        assert polygon_area(np.delete(pads, j, axis=0)) < 0.97 * full
    # the extremes of the foot stay: toe, heel, inner and outer edge
    for axis, pick in ((0, np.max), (0, np.min), (1, np.max), (1, np.min)):
        assert pick(pads[:, axis]) == pick(outline[:, axis])


def test_sole_pads_drop_collinear_points_first() -> None:
    square = np.array([[0, 0], [0.5, 0], [1, 0], [1, 1], [0, 1]], dtype=float)
    pads = sole_pads(square, keep=1.0)
    assert len(pads) == 4 and not any(np.allclose(p, [0.5, 0]) for p in pads)
    assert polygon_area(square) == pytest.approx(1.0)
    with pytest.raises(InvalidInput, match="outline"):
        sole_pads(np.zeros((2, 2)))
    with pytest.raises(InvalidInput, match="keep"):
        sole_pads(square, keep=0.0)
