"""The MuJoCo model against the NAO description it is built from."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest
from sim_helpers import MODEL

from naogait.errors import InvalidInput
from naogait.model.ik import walking_stance
from naogait.model.joints import JOINT_NAMES
from naogait.model.kinematics import com_in_torso, joint_vector, link_poses_in_torso, sole_in_torso
from naogait.sim import Simulation
from naogait.sim.builder import FSR_SITES


@pytest.fixture(scope="module")
def ideal() -> Simulation:
    return Simulation(MODEL, preset="ideal", seed=0)


def _pose_torso_at_origin(sim: Simulation, q: np.ndarray) -> None:
    m, d = sim.mj_model, sim.mj_data
    ix = sim.index
    mujoco.mj_resetData(m, d)
    d.qpos[ix.motor_qadr] = q
    d.qpos[ix.root_qadr:ix.root_qadr + 7] = (0, 0, 0, 1, 0, 0, 0)
    mujoco.mj_forward(m, d)


def test_total_mass_matches_nao_model(ideal: Simulation) -> None:
    mass = ideal.mj_model.body_mass[ideal.index.robot_bodies].sum()
    # the two hand-opening bodies carry the URDF's 2e-6 kg placeholders
    assert mass == pytest.approx(MODEL.total_mass, abs=1e-5)


@pytest.mark.parametrize("pose", ["zero", "stance", "random"])
def test_com_matches_forward_kinematics(ideal: Simulation, pose: str) -> None:
    rng = np.random.default_rng(3)
    low, high = MODEL.joint_limits()
    q = {"zero": np.zeros(26), "stance": joint_vector(walking_stance(MODEL)),
         "random": rng.uniform(low, high)}[pose]
    q = joint_vector(q)  # RHipYawPitch = LHipYawPitch
    _pose_torso_at_origin(ideal, q)
    com_mj = ideal.truth.com(ideal.mj_data)
    com_fk = com_in_torso(MODEL, link_poses_in_torso(MODEL, q))
    np.testing.assert_allclose(com_mj, com_fk, atol=2e-6)


def test_sole_and_fsr_sites_match_forward_kinematics(ideal: Simulation) -> None:
    q = joint_vector(walking_stance(MODEL))
    _pose_torso_at_origin(ideal, q)
    d = ideal.mj_data
    links = link_poses_in_torso(MODEL, q)
    for side in ("left", "right"):
        pos, rot = ideal.truth.sole_pose(d, side)
        ref = sole_in_torso(MODEL, links, side)
        np.testing.assert_allclose(pos, ref[:3, 3], atol=1e-9)
        np.testing.assert_allclose(rot, ref[:3, :3], atol=1e-9)
    for k, site in enumerate(FSR_SITES):
        foot = links["LFoot" if site.startswith("L") else "RFoot"]
        full = MODEL.foot.fsr_positions
        name = list(full)[k]
        ref = foot[:3, :3] @ full[name] + foot[:3, 3]
        np.testing.assert_allclose(d.site_xpos[ideal.index.fsr_site[k]], ref, atol=1e-9)


def test_joints_named_limited_and_actuated(ideal: Simulation) -> None:
    m = ideal.mj_model
    low, high = MODEL.joint_limits()
    for i, name in enumerate(JOINT_NAMES):
        j = m.joint(name)
        assert m.jnt_limited[j.id]
        np.testing.assert_allclose(m.jnt_range[j.id], (low[i], high[i]))
    actuators = {m.actuator(a).name for a in range(m.nu)}
    assert actuators == set(JOINT_NAMES) - {"RHipYawPitch"}
    for site in ("imu", "l_sole", "r_sole", *FSR_SITES):
        assert mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, site) >= 0


def test_hip_yaw_pitch_coupled(ideal: Simulation) -> None:
    """One motor drives both HipYawPitch joints: the right one follows through the equality."""
    sim = Simulation(MODEL, preset="ideal", seed=0)
    q = joint_vector(walking_stance(MODEL))
    q[JOINT_NAMES.index("LHipYawPitch")] = -0.2
    q[JOINT_NAMES.index("RHipYawPitch")] = -0.2
    from naogait.sim import HoldPose

    sim.run(HoldPose(q), 1.0)
    joints = sim.truth.joint_positions(sim.mj_data)
    left, right = joints[JOINT_NAMES.index("LHipYawPitch")], joints[JOINT_NAMES.index(
        "RHipYawPitch")]
    assert left == pytest.approx(-0.2, abs=0.01)
    assert right == pytest.approx(left, abs=2e-3)


def test_hip_yaw_pitch_pair_runs_at_its_one_motors_speed() -> None:
    """At full duty the coupled pair reaches the datasheet's ``(tau_s - f) / D`` (motors eq. 1).

    The motor's back-EMF damping, rotor inertia and gear friction act once on the pair: with
    them on both joints the pair ran at half the no-load speed. In zero gravity, in the air, the
    steady speed does not depend on the legs' inertia; the right joint follows as a gear does.
    """
    from naogait.sim.motors import joint_motors

    sim = Simulation(MODEL, preset="thesis", seed=0)
    m, d = sim.mj_model, sim.mj_data
    m.opt.gravity[:] = 0.0
    mujoco.mj_resetData(m, d)
    d.qpos[sim.index.root_qadr + 2] = 1.0
    left, right = m.joint("LHipYawPitch"), m.joint("RHipYawPitch")
    motor = joint_motors()["LHipYawPitch"]
    d.ctrl[m.actuator("LHipYawPitch").id] = -motor.stall_torque
    speeds, gaps = [], []
    while d.qpos[left.qposadr[0]] > -0.8:
        mujoco.mj_step(m, d)
        if d.qpos[left.qposadr[0]] < -0.2:
            speeds.append(d.qvel[left.dofadr[0]])
            gaps.append(d.qpos[right.qposadr[0]] - d.qpos[left.qposadr[0]])
    friction = m.dof_frictionloss[left.dofadr[0]]
    expected = (motor.stall_torque - friction) / motor.back_emf_damping
    assert -np.mean(speeds) == pytest.approx(expected, rel=0.03)
    assert np.max(np.abs(gaps)) < 2e-3
    assert m.dof_damping[right.dofadr[0]] == 0.0 and m.dof_frictionloss[right.dofadr[0]] == 0.0


def test_play_joints_accumulate_the_thesis_torso_play() -> None:
    """With every play joint of the left leg at its stop, the torso turns by the accumulated
    play relative to the left sole, as MuJoCo's kinematics computes it: the preset's chains
    (thesis preset: 9 deg pitch, 4.5 deg roll, identified on thesis 3.4.2)."""
    sim = Simulation(MODEL, preset="thesis", seed=0)
    m, d = sim.mj_model, sim.mj_data
    ix = sim.index
    q = joint_vector(walking_stance(MODEL))
    chains = {"pitch": ("LHipPitch", "LKneePitch", "LAnklePitch"),
              "roll": ("LHipRoll", "LAnkleRoll")}
    play = sim.gap.backlash
    expected = {"pitch": math.degrees(play.pitch_chain), "roll": math.degrees(play.roll_chain)}
    assert expected == pytest.approx({"pitch": 9.0, "roll": 4.5})
    for axis, names in chains.items():
        angles = []
        for sign in (-1.0, 1.0):
            _pose_torso_at_origin(sim, q)
            for n in names:
                j = m.joint(f"{n}_play").id
                d.qpos[m.jnt_qposadr[j]] = m.jnt_range[j][1 if sign > 0 else 0]
            mujoco.mj_kinematics(m, d)
            sole = d.site_xmat[ix.sole_site["left"]].reshape(3, 3)
            torso_in_sole = sole.T  # torso at identity
            roll = math.atan2(torso_in_sole[2, 1], torso_in_sole[2, 2])
            pitch = math.asin(-torso_in_sole[2, 0])
            angles.append(pitch if axis == "pitch" else roll)
        assert math.degrees(abs(angles[1] - angles[0])) == pytest.approx(expected[axis],
                                                                         abs=1e-6)


def test_model_error_is_seeded_and_bounded() -> None:
    a = Simulation(MODEL, preset="thesis", seed=1)
    b = Simulation(MODEL, preset="thesis", seed=1)
    c = Simulation(MODEL, preset="thesis", seed=2)
    fa = a.model_error["mass_factor"]
    np.testing.assert_array_equal(fa, b.model_error["mass_factor"])
    assert not np.allclose(fa, c.model_error["mass_factor"])
    std = a.gap.model_error.mass_std
    assert np.all(np.abs(fa - 1.0) <= 3 * std + 1e-12)
    assert np.std(fa - 1.0) == pytest.approx(std, rel=0.5)
    body_masses = a.mj_model.body_mass[a.index.robot_bodies]
    assert body_masses.sum() != pytest.approx(MODEL.total_mass, abs=1e-4)


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"preset": "perfect"}, "preset must be one of"),
    ({"seed": -1}, "seed must be an integer"),
    ({"seed": 1.5}, "seed must be an integer"),
    ({"period": 0.0}, "period must be a number in"),
    ({"period": "fast"}, "period must be a number"),
])  # fmt: skip
def test_bad_simulation_arguments(kwargs: dict, match: str) -> None:
    with pytest.raises(InvalidInput, match=match):
        Simulation(MODEL, **kwargs)


def test_bad_model_argument() -> None:
    with pytest.raises(InvalidInput, match="model must be a NaoModel"):
        Simulation("nao")  # type: ignore[arg-type]


def test_lola_period_uses_a_dividing_step() -> None:
    sim = Simulation(MODEL, preset="ideal", period=0.012)
    assert sim.timestep == pytest.approx(0.003)
    assert sim.mj_model.opt.timestep == pytest.approx(0.003)
    assert Simulation(MODEL, preset="ideal").timestep == pytest.approx(0.01 / 3)
