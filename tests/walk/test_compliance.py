"""Servo-compliance feed-forward of ``naogait.walk.compliance``.

References: the joint torques against the principle of virtual work evaluated by finite
differences on the general forward kinematics (``model.forward_kinematics``, numpy path);
the static support case also against finite differences of the potential energy with the
support sole fixed; the compensation's effect against the MuJoCo simulation's soft servos.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from naogait.engine import WalkConfig, WalkEngine
from naogait.errors import InvalidInput
from naogait.model import JOINT_NAMES, NaoModel
from naogait.model.ik import walking_stance
from naogait.model.joints import LEG_JOINTS
from naogait.walk.compliance import ComplianceCompensator, ComplianceConfig

G = 9.81
LHYP, RHYP = JOINT_NAMES.index("LHipYawPitch"), JOINT_NAMES.index("RHipYawPitch")
LEGS = [JOINT_NAMES.index(n) for n in LEG_JOINTS["left"] + LEG_JOINTS["right"]]
MOTORS = [i for i in LEGS if i != RHYP]  # 11 leg motors
LINKS = {"left": ("LPelvis", "LHip", "LThigh", "LTibia", "LAnklePitch", "LFoot"),
         "right": ("RPelvis", "RHip", "RThigh", "RTibia", "RAnklePitch", "RFoot")}
STEP = 1e-6  # [rad] finite-difference step


@pytest.fixture(scope="module")
def stance_q(model: NaoModel) -> np.ndarray:
    stance = walking_stance(model, 0.26)
    return np.array([stance[n] for n in JOINT_NAMES])


@pytest.fixture(scope="module")
def compensator(model: NaoModel, stance_q: np.ndarray) -> ComplianceCompensator:
    return ComplianceCompensator(model, stance_q)


def _configs(stance_q: np.ndarray, n: int, seed: int = 0) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    out = [stance_q]
    for _ in range(n):
        q = stance_q.copy()
        q[LEGS] += rng.normal(0.0, 0.12, len(LEGS))
        q[RHYP] = q[LHYP]
        out.append(q)
    return out


def _bump(q: np.ndarray, i: int, h: float) -> np.ndarray:
    out = q.copy()
    out[i] += h
    if i == LHYP:
        out[RHYP] += h  # one motor drives both
    return out


def _virtual_work(model, q, support, force_sole, point_sole, shares=None, points=None):
    """-dW/dq of gravity on each leg's links and the ground reaction, torso fixed [N m].

    ``W = sum_i m_i g . c_i + sum_feet F_f . r_f`` with every vector in the torso frame and
    ``r_f`` fixed to its foot (its sole-frame coordinates held), by central differences.
    """
    fk0 = model.forward_kinematics(q, support)
    r_ts = fk0.in_torso.sole[support][:3, :3]
    g_t = r_ts @ np.array([0.0, 0.0, -G])
    shares = shares or {support: 1.0, ("right" if support == "left" else "left"): 0.0}
    points = points or {support: point_sole}
    f_t = r_ts @ np.asarray(force_sole)

    def work(qq: np.ndarray) -> float:
        links = model.forward_kinematics(qq, support).in_torso
        w = 0.0
        for side in ("left", "right"):
            for name in LINKS[side]:
                t = links.links[name]
                w += model.links[name].mass * g_t @ (t[:3, :3] @ model.links[name].com + t[:3, 3])
            if shares.get(side, 0.0):
                sole = links.sole[side]
                w += shares[side] * f_t @ (sole[:3, :3] @ points[side] + sole[:3, 3])
        return w

    tau = np.zeros(26)
    for i in MOTORS:
        tau[i] = -(work(_bump(q, i, STEP)) - work(_bump(q, i, -STEP))) / (2.0 * STEP)
    tau[RHYP] = tau[LHYP]
    return tau


def _static_potential(model, q, support):
    """dV/dq of the whole body's potential energy with the support sole fixed [N m]."""

    def potential(qq: np.ndarray) -> float:
        return model.total_mass * G * model.forward_kinematics(qq, support).com[2]

    tau = np.zeros(26)
    for i in MOTORS:
        tau[i] = (potential(_bump(q, i, STEP)) - potential(_bump(q, i, -STEP))) / (2.0 * STEP)
    tau[RHYP] = tau[LHYP]
    return tau


@pytest.mark.parametrize("support", ["left", "right"])
def test_static_torques_equal_the_potential_energy_gradient(model, stance_q, compensator,
                                                            support):
    for q in _configs(stance_q, 3, seed=1):
        tau = compensator.joint_torques(q, support, both_feet=False)
        ref = _static_potential(model, q, support)
        np.testing.assert_allclose(tau[LEGS], ref[LEGS], atol=2e-6)
        assert np.all(tau[[i for i in range(26) if i not in LEGS]] == 0.0)
    # the loaded knee of the walking stance needs a torque of the order of 1-3 N m
    tau = compensator.joint_torques(stance_q, support, both_feet=False)
    knee = JOINT_NAMES.index(("L" if support == "left" else "R") + "KneePitch")
    assert 0.5 < abs(tau[knee]) < 5.0


@pytest.mark.parametrize("support", ["left", "right"])
def test_quasi_static_torques_equal_the_virtual_work(model, stance_q, compensator, support):
    mass = model.total_mass
    for q, (zx, zy, ax, ay) in zip(_configs(stance_q, 3, seed=2),
                                   [(0.01, -0.005, 0.8, -0.4), (-0.02, 0.01, -1.5, 0.6),
                                    (0.0, 0.0, 0.0, 0.0), (0.03, 0.02, 2.0, 1.0)],
                                   strict=True):  # fmt: skip
        tau = compensator.joint_torques(q, support, False, (zx, zy), (ax, ay))
        ref = _virtual_work(model, q, support, (mass * ax, mass * ay, mass * G),
                            np.array([zx, zy, 0.0]))  # fmt: skip
        np.testing.assert_allclose(tau[LEGS], ref[LEGS], atol=2e-6)


def test_double_support_splits_the_reaction_by_the_com(model, stance_q, compensator):
    q = _configs(stance_q, 1, seed=3)[1]
    fk = model.forward_kinematics(q, "right")
    com = fk.com
    left = fk.sole["left"][:3, 3]
    # independent share: the ground point below the CoM projected on the ankle segment
    ground = np.array([com[0], com[1], 0.0])
    share = float(np.clip((ground - 0.0) @ left / (left @ left), 0.0, 1.0))
    tau = compensator.joint_torques(q, "right", both_feet=True)
    assert compensator.left_share == pytest.approx(share, abs=1e-9)
    offset = ground - share * left
    ref = _virtual_work(model, q, "right", (0.0, 0.0, model.total_mass * G), None,
                        shares={"left": share, "right": 1.0 - share},
                        points={"left": fk.sole["left"][:3, :3].T @ offset,
                                "right": offset})  # fmt: skip
    np.testing.assert_allclose(tau[LEGS], ref[LEGS], atol=2e-6)
    # the stance is symmetric: the split is even and the two knees carry the same load
    tau = compensator.joint_torques(stance_q, "left", both_feet=True)
    assert compensator.left_share == pytest.approx(0.5, abs=1e-3)
    knees = [JOINT_NAMES.index(n) for n in ("LKneePitch", "RKneePitch")]
    assert tau[knees[0]] == pytest.approx(tau[knees[1]], rel=1e-3)


def test_compensation_adds_tau_over_kp_within_its_bounds(model, stance_q):
    kp = 17.0
    comp = ComplianceCompensator(model, stance_q, ComplianceConfig(kp=kp, max_offset=0.05))
    tau = comp.joint_torques(stance_q, "left", False, (0.0, 0.0), (0.0, 0.0))
    out = comp.compensate(stance_q, "left", False, (0.0, 0.0), (0.0, 0.0))
    lower, upper = model.joint_limits()
    expected = stance_q.copy()
    expected[LEGS] = np.clip(stance_q[LEGS] + np.clip(tau[LEGS] / kp, -0.05, 0.05),
                             lower[LEGS], upper[LEGS])  # fmt: skip
    np.testing.assert_allclose(out, expected, atol=1e-12)
    assert np.any(np.abs(tau[LEGS] / kp) > 0.05)  # the bound was exercised
    assert out[LHYP] == out[RHYP]
    # the planned ZMP and acceleration move the load (quasi-static), unlike the static weight
    moving = comp.compensate(stance_q, "left", False, (0.05, 0.0), (3.0, 0.0))
    tau = comp.joint_torques(stance_q, "left", False, (0.05, 0.0), (3.0, 0.0))
    expected[LEGS] = np.clip(stance_q[LEGS] + np.clip(tau[LEGS] / kp, -0.05, 0.05),
                             lower[LEGS], upper[LEGS])  # fmt: skip
    np.testing.assert_allclose(moving, expected, atol=1e-12)
    assert not np.allclose(moving, comp.compensate(stance_q, "left", False))


def test_compensation_never_emits_nan(compensator, stance_q):
    q = stance_q.copy()
    q[JOINT_NAMES.index("LKneePitch")] = np.nan
    out = compensator.compensate(q, "left", False)
    finite = [i for i in range(26) if i != JOINT_NAMES.index("LKneePitch")]
    np.testing.assert_array_equal(out[finite][np.isfinite(out[finite])], out[finite])
    assert np.all(compensator.offsets == 0.0)


def test_bad_configs_and_inputs_raise(model, stance_q):
    with pytest.raises(InvalidInput, match=r"ComplianceConfig\.kp must be a positive"):
        ComplianceConfig(kp=0.0)
    with pytest.raises(InvalidInput, match=r"ComplianceConfig\.max_offset"):
        ComplianceConfig(max_offset=float("nan"))
    with pytest.raises(InvalidInput, match=r"upper_body_q must be a finite \(26,\) array"):
        ComplianceCompensator(model, stance_q[:10])
    for name in ("compliance", "gyro_damping", "heading"):
        with pytest.raises(InvalidInput, match=rf"WalkConfig\.{name} must be True or False"):
            WalkConfig(**{name: 1})


def test_engine_commands_the_plan_plus_the_compensation(model):
    assert WalkConfig().compliance is True  # on by default (see WalkConfig)
    on = WalkEngine(model, replace(WalkConfig.from_flags(open_loop=True), compliance=True))
    off = WalkEngine(model, replace(WalkConfig.from_flags(open_loop=True), compliance=False))
    for e in (on, off):
        e.command(0.1, 0.0, 0.2)
    seen_support = set()
    for _ in range(120):
        a, b = on.tick(), off.tick()
        planned = on.planned_positions  # the IK's angles: the engine's reference
        np.testing.assert_allclose(b.positions, off.planned_positions)
        np.testing.assert_allclose(planned, off.planned_positions, atol=1e-12)  # same plan
        np.testing.assert_allclose(a.positions - planned, on.compliance.offsets, atol=1e-12)
        assert np.all(np.isfinite(a.positions))
        seen_support.add(on.telemetry.support)
    assert seen_support == {"left", "right"}
    assert np.max(np.abs(on.compliance.offsets)) > np.radians(2.0)


def test_feed_forward_removes_the_sag_of_the_simulated_soft_servos(model):
    from naogait.sim import Simulation

    knees = [JOINT_NAMES.index(n) for n in ("LKneePitch", "RKneePitch")]
    sag = {}

    def planned_recorder(engine: WalkEngine, planned: list):
        return lambda sim, frame, cmd: planned.append(engine.planned_positions.copy())

    for comp in (False, True):
        cfg = replace(WalkConfig.from_flags(open_loop=True), compliance=comp)
        engine = WalkEngine(model, cfg)
        sim = Simulation(model, preset="worn", seed=0, period=engine.period)
        planned: list[np.ndarray] = []
        result = sim.run(engine, 0.6, on_cycle=planned_recorder(engine, planned))
        true = result.log["true_joints"][-20:, knees]
        sag[comp] = float(np.mean(np.abs(true - np.array(planned)[-20:, knees])))
    assert sag[False] > np.radians(3.0)  # soft servos: the loaded knees sag
    assert sag[True] < 0.3 * sag[False]


def test_the_clip_is_the_builtins_bit_for_bit() -> None:
    """``_clip`` (comparisons) against ``min(upper, max(lower, value))``, signed zeros and NaN
    included."""
    import math
    import struct

    from naogait.walk.compliance import _clip

    rng = np.random.default_rng(3)
    values = [*rng.normal(0.0, 1.0, 500), 0.0, -0.0, 0.3, -0.3, math.nan, math.inf, -math.inf]
    for lower, upper in ((-0.3, 0.3), (0.0, 1.0), (-0.0, 0.0), (-1.2, -0.2)):
        for value in values:
            fast, reference = _clip(value, lower, upper), min(upper, max(lower, value))
            assert struct.pack("d", fast) == struct.pack("d", reference), (value, lower, upper)


def _bits(values) -> bytes:
    return np.asarray(values, dtype=float).tobytes()


def test_the_compiled_compensation_is_the_python_one(model, stance_q) -> None:
    """``naogait._kernels.compliance_compensate`` against the Python method, byte for byte:
    single and double support, a ZMP or none, and the inputs it leaves to Python."""
    from naogait.native import kernels

    if kernels is None:
        pytest.skip("the compiled kernels are not built")
    compiled = ComplianceCompensator(model, stance_q)
    python = ComplianceCompensator(model, stance_q)
    python._kernel_setup = None
    rng = np.random.default_rng(21)
    for k, q in enumerate(_configs(stance_q, 400, seed=5)):
        support = "left" if k % 2 else "right"
        both = k % 3 == 0
        zmp = None if k % 4 == 0 else tuple(rng.uniform(-0.06, 0.06, 2).tolist())
        acc = tuple(rng.uniform(-3.0, 3.0, 2).tolist())
        a = compiled.compensate(q, support, both, zmp, acc)
        b = python.compensate(q, support, both, zmp, acc)
        assert a.tobytes() == b.tobytes() and a.flags.writeable
        assert _bits(compiled.torques) == _bits(python.torques)
        assert _bits(compiled.offsets) == _bits(python.offsets)
        assert compiled.left_share == python.left_share
    setup = compiled._kernel_setup
    q = stance_q.copy()
    q[10] = np.nan  # a leg angle: the Python method decides
    assert kernels.compliance_compensate(setup, q, True, False, None, (0.0, 0.0)) is None
    for other in (stance_q.astype(np.float32), stance_q[:-1]):
        assert kernels.compliance_compensate(setup, other, True, False, None, (0.0, 0.0)) is None
    assert kernels.compliance_compensate(setup, stance_q, True, False, (0.0, np.inf),
                                         (0.0, 0.0)) is None  # fmt: skip
    np.testing.assert_array_equal(compiled.compensate(q, "left", False),
                                  python.compensate(q, "left", False))
    with pytest.raises(TypeError):
        kernels.compliance_compensate(setup[:-8], stance_q, True, False, None, (0.0, 0.0))
