"""Command limits from the legs' reach (:mod:`naogait.walk.speed_limits`).

Each limit is checked against its definition: just inside it the touchdown target is in the
footstep region and the full forward kinematics of the IK's angles (an independent
implementation, every link) puts the CoM and the swing sole where asked, within the joint
limits; just beyond it one of the conditions fails. The engine uses the derived ellipsoid
when the configuration's is ``None``.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from naogait.engine import WalkConfig, WalkEngine
from naogait.model.ik import LegIK
from naogait.model.joints import JOINT_NAMES
from naogait.model.nao import NaoModel
from naogait.model.postures import WALKING_COM_HEIGHT, WALKING_UPPER_BODY
from naogait.walk.command import CommandLimits
from naogait.walk.footsteps import FootstepConfig
from naogait.walk.reach import FootstepLimits, is_feasible
from naogait.walk.speed_limits import (
    MOTIONS,
    derived_command_limits,
    stride_limits,
    touchdown_target,
    turn_rate_limit,
)
from naogait.walk.swing import pose_matrix


@pytest.fixture(scope="module")
def model() -> NaoModel:
    return NaoModel.default()


def reached_by_fk(model, target) -> bool:
    """IK, then the model's full FK: CoM and swing sole within 0.1 mm, angles in limits."""
    x, y, yaw = target
    ik = LegIK(model, upper_body=WALKING_UPPER_BODY)
    com = np.array([0.5 * x, 0.5 * y, WALKING_COM_HEIGHT])
    result = ik.solve("right", com, pose_matrix(x, y, 0.0, 0.0, 0.0, yaw))
    q = result.q_vector
    lower, upper = model.joint_limits()
    if not (np.all(q >= lower - 1e-9) and np.all(q <= upper + 1e-9)):
        return False
    fk = model.forward_kinematics(dict(zip(JOINT_NAMES, q, strict=True)), support="right")
    return bool(np.linalg.norm(fk.com - com) < 1e-4
                and np.linalg.norm(fk.sole["left"][:2, 3] - [x, y]) < 1e-4)  # fmt: skip


@pytest.mark.parametrize("reach_fraction", [0.35, 1.0])
def test_each_limit_is_the_edge_of_its_conditions(model, reach_fraction):
    footsteps = dataclasses.replace(FootstepConfig(), reach_fraction=reach_fraction,
                                    max_step_yaw=1.0)  # fmt: skip
    limits = FootstepLimits.from_model(model, reach_fraction, footsteps.collision_clearance)
    strides = stride_limits(model, footsteps, WALKING_COM_HEIGHT)
    w = limits.hip_half_width
    for motion in MOTIONS:
        edge = getattr(strides, motion)
        assert edge > 0.0
        inside = touchdown_target(motion, edge - 1e-3, w, limits)
        assert is_feasible(limits, 1.0, *inside) and reached_by_fk(model, inside), motion
        if motion == "turn":  # the HipYawPitch's speed binds (tests/walk/test_turning_steps)
            assert strides.bounds[motion] == "joint speed"
            continue
        beyond = touchdown_target(motion, edge + 1e-3, w, limits)
        assert not (is_feasible(limits, 1.0, *beyond) and reached_by_fk(model, beyond)), motion
    # with the full leg length as reach, the IK bounds the straight strides, not the region
    if reach_fraction == 1.0:
        assert strides.bounds["forward"] == "ik"


def test_derived_limits_and_the_engine(model):
    cfg = WalkConfig()
    strides = stride_limits(model, cfg.footsteps, cfg.posture.com_height)
    fraction = cfg.swing.horizontal_end_fraction  # the engine's swing, as the engine passes
    derived = derived_command_limits(model, cfg.footsteps, cfg.posture.com_height, cfg.period,
                                     fraction)  # fmt: skip
    step_time = 0.25
    assert derived.forward == pytest.approx(strides.forward / step_time)
    assert derived.sideways == pytest.approx(strides.sideways / step_time)
    # the turn is the fast turn's, on its longer steps (tests/walk/test_turning_steps.py)
    assert derived.turn == turn_rate_limit(model, cfg.footsteps, cfg.posture.com_height,
                                           cfg.period, fraction)[0]  # fmt: skip
    assert derived.turn == pytest.approx(cfg.footsteps.max_turn_opening / 2 / 0.30, abs=1e-3)
    engine = WalkEngine(model, dataclasses.replace(cfg, command=None))
    assert engine.command_limits == derived
    assert engine.command(9.0, 0.0, 0.0).vx == pytest.approx(derived.forward)
    given = CommandLimits(forward=0.1, backward=0.05, sideways=0.05, turn=0.3)
    engine = WalkEngine(model, dataclasses.replace(cfg, command=given))
    assert engine.command_limits == given
    assert WalkEngine(model, cfg).command_limits == CommandLimits()  # the default
