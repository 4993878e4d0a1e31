"""``Simulation.from_urdf`` on the ros-naoqi NAO V5 URDF (meshes not shipped)."""

from __future__ import annotations

import math
import re
import xml.etree.ElementTree as ET
from pathlib import Path

import mujoco
import numpy as np
import pytest
from sim_helpers import MODEL, SineJoint

import naogait
from naogait.errors import InvalidInput
from naogait.model.joints import JOINT_NAMES
from naogait.sim import HoldPose, Simulation, ideal, walk_config_for
from naogait.sim.urdf import spec_from_urdf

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


@pytest.mark.parametrize("source", ["urdf", "nao_model"])
def test_the_hip_yaw_pitch_coupling_is_a_gear_whatever_the_source(source: str) -> None:
    """The URDF's ``<mimic>`` and the built-in equality both get the play stops' stiffness,
    and the motor's damping sits on LHipYawPitch alone."""
    from naogait.sim.builder import SceneConfig

    sim = (Simulation.from_urdf(URDF, preset="thesis", seed=0) if source == "urdf"
           else Simulation(MODEL, preset="thesis", seed=0))
    m = sim.mj_model
    left, right = m.joint("LHipYawPitch").id, m.joint("RHipYawPitch").id
    joint_eqs = [k for k in range(m.neq) if m.eq_type[k] == mujoco.mjtEq.mjEQ_JOINT]
    coupling = [k for k in joint_eqs if {m.eq_obj1id[k], m.eq_obj2id[k]} == {left, right}]
    assert len(coupling) == 1
    np.testing.assert_allclose(m.eq_solref[coupling[0]], SceneConfig().stop_solref)
    assert m.dof_damping[m.jnt_dofadr[right]] == 0.0
    assert m.dof_damping[m.jnt_dofadr[left]] > 2.0


def test_a_description_without_the_coupling_is_refused() -> None:
    from naogait.sim.builder import finish_spec, nao_frames

    spec = mujoco.MjSpec()
    for name in ("LHipYawPitch", "RHipYawPitch"):
        spec.worldbody.add_body(name=f"b_{name}").add_joint(name=name)
    with pytest.raises(InvalidInput, match="does not couple"):
        finish_spec(spec, MODEL, ideal(), nao_frames(MODEL), couple_hip_yaw_pitch=False)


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


# --- the same robot with rotated link frames -----------------------------------------------

#: Frames whose axes keep their physical orientation in the rotated description: the soles
#: define the NAO convention, the IMU reads along the torso's axes.
_KEEP_AXES = ("l_sole", "r_sole", "ImuTorsoAccelerometer_frame", "ImuTorsoGyrometer_frame")
_SITES_WITH_AXES = ("l_sole", "r_sole", "imu", "gyrometer", "torso")
_FSR = ("LFsrFL", "LFsrFR", "LFsrRL", "LFsrRR", "RFsrFL", "RFsrFR", "RFsrRL", "RFsrRR")


def _rpy_matrix(rpy) -> np.ndarray:
    """R = Rz(yaw) Ry(pitch) Rx(roll)."""
    (cr, sr), (cp, sp), (cy, sy) = ((math.cos(a), math.sin(a)) for a in rpy)
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [-sp, cp * sr, cp * cr]])


def _matrix_rpy(rot: np.ndarray) -> tuple[float, float, float]:
    """Inverse of :func:`_rpy_matrix`, accurate to round-off also at pitch = +-pi/2 (a joint
    axis made z often turns a child 90 degrees from its parent): roll is solved after the yaw
    is taken out."""
    yaw = math.atan2(rot[1, 0], rot[0, 0])
    m = _rpy_matrix((0.0, 0.0, yaw)).T @ rot  # Ry(pitch) Rx(roll)
    return math.atan2(-m[1, 2], m[1, 1]), math.atan2(-m[2, 0], m[0, 0]), yaw


def _random_rotation(rng: np.random.Generator) -> np.ndarray:
    w, x, y, z = (q := rng.normal(size=4)) / np.linalg.norm(q)
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def _axis_as_z(axis: np.ndarray, spin: float) -> np.ndarray:
    """A rotation whose z column is ``axis``, turned by ``spin`` [rad] about it."""
    z = axis / np.linalg.norm(axis)
    x = np.cross(np.eye(3)[np.argmin(np.abs(z))], z)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    c, s = math.cos(spin), math.sin(spin)
    return np.column_stack([c * x + s * y, -s * x + c * y, z])


def _triple(el: ET.Element, attr: str) -> np.ndarray:
    return np.array([float(v) for v in el.get(attr, "0 0 0").split()])


def _text(values) -> str:
    return " ".join(repr(float(v)) for v in values)


def _get_origin(el: ET.Element) -> tuple[np.ndarray, np.ndarray]:
    origin = el.find("origin")
    if origin is None:
        return np.eye(3), np.zeros(3)
    return _rpy_matrix(_triple(origin, "rpy")), _triple(origin, "xyz")


def _set_origin(el: ET.Element, rot: np.ndarray, pos: np.ndarray) -> None:
    origin = el.find("origin")
    if origin is None:
        origin = ET.SubElement(el, "origin")
    origin.set("xyz", _text(pos))
    origin.set("rpy", _text(_matrix_rpy(rot)))


def _split_fixed_joint(root: ET.Element, name: str, rng: np.random.Generator) -> None:
    """Replace the fixed joint ``name`` (T) by a chain T = T1 T2 through a new massless link."""
    joint = next(j for j in root.findall("joint") if j.get("name") == name)
    rot, pos = _get_origin(joint)
    r1, p1 = _random_rotation(rng), rng.uniform(-0.05, 0.05, 3)
    mount = f"{name}_mount"
    ET.SubElement(root, "link", name=mount)
    first = ET.SubElement(root, "joint", name=f"{name}_first", type="fixed")
    ET.SubElement(first, "parent", link=joint.find("parent").get("link"))
    ET.SubElement(first, "child", link=mount)
    _set_origin(first, r1, p1)
    joint.find("parent").set("link", mount)
    _set_origin(joint, r1.T @ rot, r1.T @ (pos - p1))


def _rotate_urdf(text: str, seed: int) -> tuple[str, dict[str, np.ndarray]]:
    """The same robot with every link frame turned: link ``L``'s new axes are ``Q_L``.

    ``Q_L`` (new axes in the old link frame) makes a revolute joint's axis the child link's z
    (turned by a random angle about it), is the identity for :data:`_KEEP_AXES` and random
    for every other link. With ``x_L = Q_L x_L'``, a joint's origin becomes
    ``R' = Q_P^T R Q_C``, ``p' = Q_P^T p``, its axis ``a' = Q_C^T a``, a link's CoM
    ``c' = Q_L^T c`` and its inertia ``I' = (Q_L^T R_i) I (Q_L^T R_i)^T`` (``R_i`` the
    inertial origin's rotation, now the identity). The fixed joints of ``l_sole`` and of the
    accelerometer are then split into chains of two (:func:`_split_fixed_joint`). Visual and
    collision elements are left alone (``from_urdf`` drops them).

    Returns:
        The URDF text and ``Q_L`` by link name.
    """
    root = ET.fromstring(text)
    rng = np.random.default_rng(seed)
    parent_joint = {j.find("child").get("link"): j for j in root.findall("joint")}
    q = {}
    for link in root.findall("link"):
        name = link.get("name")
        joint = parent_joint.get(name)
        if name in _KEEP_AXES:
            q[name] = np.eye(3)
        elif joint is not None and joint.get("type") in ("revolute", "continuous"):
            q[name] = _axis_as_z(_triple(joint.find("axis"), "xyz"),
                                 rng.uniform(-math.pi, math.pi))
        else:
            q[name] = _random_rotation(rng)
    for joint in root.findall("joint"):
        qp, qc = (q[joint.find(k).get("link")] for k in ("parent", "child"))
        rot, pos = _get_origin(joint)
        _set_origin(joint, qp.T @ rot @ qc, qp.T @ pos)
        axis = joint.find("axis")
        if axis is not None and joint.get("type") != "fixed":
            axis.set("xyz", _text(qc.T @ _triple(axis, "xyz")))
    keys = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
    for link in root.findall("link"):
        inertial = link.find("inertial")
        if inertial is None:
            continue
        rot, com = _get_origin(inertial)
        el = inertial.find("inertia")
        xx, xy, xz, yy, yz, zz = (float(el.get(k)) for k in keys)
        turn = q[link.get("name")].T @ rot
        inertia = turn @ np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]]) @ turn.T
        for k, (i, j) in zip(keys, ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2)),
                             strict=True):
            el.set(k, repr(float(inertia[i, j])))
        _set_origin(inertial, np.eye(3), q[link.get("name")].T @ com)
    _split_fixed_joint(root, "LLeg_effector_fixedjoint", rng)
    _split_fixed_joint(root, "Accelerometer_sensor_fixedjoint", rng)
    return ET.tostring(root, encoding="unicode"), q


@pytest.fixture(scope="module")
def rotated(tmp_path_factory) -> tuple[Path, dict[str, np.ndarray]]:
    text, q = _rotate_urdf(URDF.read_text(), seed=1)
    path = tmp_path_factory.mktemp("urdf") / "nao_v5_rotated.urdf"
    path.write_text(text)
    return path, q


def _root_quat(rot: np.ndarray) -> np.ndarray:
    quat = np.empty(4)
    mujoco.mju_mat2Quat(quat, rot.reshape(-1))
    return quat


def _set_state(sim, q: np.ndarray, pos: np.ndarray, torso_rot: np.ndarray,
               q_torso: np.ndarray) -> None:
    """Joint angles, and the torso's NAO frame at ``pos`` with world rotation ``torso_rot``:
    the torso body turns by ``torso_rot Q_torso``."""
    d, ix = sim.mj_data, sim.index
    d.qpos[:] = sim.mj_model.qpos0
    d.qvel[:] = 0.0
    d.qpos[ix.motor_qadr] = q
    d.qpos[ix.root_qadr:ix.root_qadr + 3] = pos
    d.qpos[ix.root_qadr + 3:ix.root_qadr + 7] = _root_quat(torso_rot @ q_torso)


def test_rotated_urdf_frames_and_axes_follow_the_rotation(rotated) -> None:
    path, q = rotated
    _, frames = spec_from_urdf(path, MODEL, ideal())
    for link, body in frames.link_body.items():
        np.testing.assert_allclose(frames.nao_axes[body], q[body].T, atol=1e-12, err_msg=link)
    np.testing.assert_allclose(frames.sole["left"].rotation, q["l_ankle"].T, atol=1e-12)
    assert np.abs(frames.sole["left"].rotation - np.eye(3)).max() > 0.5  # really turned
    np.testing.assert_allclose(frames.accelerometer.rotation, q["torso"].T, atol=1e-12)


def _world_frames(sim) -> dict[str, np.ndarray]:
    """Site poses, body origins and the whole-robot CoM after ``mj_kinematics``/``mj_comPos``."""
    m, d = sim.mj_model, sim.mj_data
    mujoco.mj_kinematics(m, d)
    mujoco.mj_comPos(m, d)
    out = {"com": d.subtree_com[sim.index.torso_body].copy()}
    for name in (*_SITES_WITH_AXES, *_FSR):
        out[f"{name} pos"] = d.site(name).xpos.copy()
    for name in _SITES_WITH_AXES:
        out[f"{name} rot"] = d.site(name).xmat.reshape(3, 3).copy()
    for b in sim.index.robot_bodies:
        out[f"{m.body(b).name} origin"] = d.xpos[b].copy()
    return out


def test_rotated_urdf_forward_kinematics_agrees(rotated) -> None:
    path, q = rotated
    sims = [Simulation.from_urdf(p, preset="ideal") for p in (URDF, path)]
    ix = sims[0].index
    rng = np.random.default_rng(3)
    for _ in range(10):
        angles = rng.uniform(ix.lower, ix.upper)
        pos, rot = rng.uniform(-1.0, 1.0, 3), _random_rotation(rng)
        poses = []
        for sim, q_torso in zip(sims, (np.eye(3), q["torso"]), strict=True):
            _set_state(sim, angles, pos, rot, q_torso)
            poses.append(_world_frames(sim))
        assert poses[0].keys() == poses[1].keys()
        for key in poses[0]:
            np.testing.assert_allclose(poses[1][key], poses[0][key], rtol=0, atol=1e-9,
                                       err_msg=key)


def test_rotated_urdf_sensors_read_in_the_torso_frame(rotated) -> None:
    """Gyro, accelerometer and joint accelerations in random states in the air (no contact)."""
    path, q = rotated
    sims = [Simulation.from_urdf(p, preset="ideal") for p in (URDF, path)]
    ix = sims[0].index
    rng = np.random.default_rng(4)
    for _ in range(5):
        angles = rng.uniform(ix.lower, ix.upper)
        rot, omega = _random_rotation(rng), rng.normal(0.0, 2.0, 3)  # omega: NAO torso axes
        rates, linear = rng.normal(0.0, 2.0, 26), rng.normal(0.0, 1.0, 3)
        torques = rng.uniform(-1.0, 1.0, len(ix.actuator_id))
        readings = []
        for sim, q_torso in zip(sims, (np.eye(3), q["torso"]), strict=True):
            _set_state(sim, angles, np.array([0.0, 0.0, 1.5]), rot, q_torso)
            d = sim.mj_data
            d.qvel[sim.index.motor_dof] = rates
            d.qvel[sim.index.root_dof:sim.index.root_dof + 3] = linear
            d.qvel[sim.index.root_dof + 3:sim.index.root_dof + 6] = q_torso.T @ omega
            d.ctrl[:] = 0.0
            d.ctrl[sim.index.actuator_id] = torques
            mujoco.mj_forward(sim.mj_model, d)
            assert d.ncon == 0
            readings.append((sim.truth.gyro(d), sim.truth.accel(d),
                             d.qacc[sim.index.motor_dof].copy()))
        for name, a, b in zip(("gyro", "accel", "qacc"), *readings, strict=True):
            np.testing.assert_allclose(b, a, rtol=1e-9, atol=1e-9, err_msg=name)
        np.testing.assert_allclose(readings[0][0], omega, atol=1e-12)


def _pressed_run(sim, engine, duration: float,
                 command: tuple[float, float, float] | None = None) -> dict[str, np.ndarray]:
    """Run ``engine`` through the backend interface, the robot first pressed 1 um into the
    floor: ``reset`` leaves one sole touching at round-off level (1e-17 m), and which one
    touches first differs between descriptions. Returns the frames the engine received and the
    true CoM, by cycle."""
    sim.reset(engine.stance)
    engine.reset()
    if command is not None:
        engine.command(*command)
    sim.mj_data.qpos[sim.index.root_qadr + 2] -= 1e-6
    mujoco.mj_forward(sim.mj_model, sim.mj_data)
    sim.robot_relocated()
    out = {k: [] for k in ("gyro", "accel", "fsr", "torso_angles", "joint_positions", "com")}
    for _ in range(round(duration / sim.period)):
        frame = sim.sensor_frame()
        for k in out:
            out[k].append(sim.truth.com(sim.mj_data) if k == "com" else getattr(frame, k))
        sim.apply(engine.tick(frame))
        sim.advance()
    assert not sim.fallen
    return {k: np.array(v) for k, v in out.items()}


def test_rotated_urdf_open_loop_run_reads_the_same(rotated) -> None:
    """An identical open-loop run (a hip rocking) reads the same on both descriptions."""
    path, _ = rotated
    runs = [_pressed_run(Simulation.from_urdf(p, preset="ideal"),
                         SineJoint("LHipRoll", amplitude=0.05, frequency=2.0), 1.0)
            for p in (URDF, path)]  # fmt: skip
    assert np.ptp(runs[0]["gyro"][:, 0]) > 0.05  # the torso rocks
    for key in runs[0]:
        np.testing.assert_allclose(runs[1][key], runs[0][key], rtol=0, atol=1e-9, err_msg=key)


def test_rotated_urdf_walk_is_the_same_closed_loop(rotated) -> None:
    """15 s of walking from the same start: the same readings, the same CoM path."""
    path, _ = rotated
    runs = []
    for p in (URDF, path):
        sim = Simulation.from_urdf(p, preset="ideal")
        engine = naogait.WalkEngine(sim.model, walk_config_for("ideal"))
        runs.append(_pressed_run(sim, engine, 15.0, command=(0.1, 0.0, 0.0)))
    assert runs[1]["com"][-1, 0] - runs[1]["com"][0, 0] > 0.8 * 1.5
    for key in runs[0]:
        np.testing.assert_allclose(runs[1][key], runs[0][key], rtol=0, atol=1e-9, err_msg=key)


#: How far the 15 s distance of ``run`` may move with round-off [m]: a 1e-6 rad change of one
#: joint of the start pose moves it by up to 3 cm (ideal) and 7 cm (worn) on the original.
_WALK_SPREAD = {"ideal": 0.05, "thesis": 0.1}
#: How far the 15 s heading change may move with round-off [rad]: on the identified robot
#: (``thesis``), 1e-6 rad changes of one leg joint of the start pose (10 joints, both signs)
#: spread it over 0.065 rad (-0.048 to +0.016, standard deviation 0.019).
_HEADING_SPREAD = 0.08


#: ``ideal`` and the identified robot the engine's default controllers were chosen on.
@pytest.mark.parametrize("preset", ["ideal", "thesis"])
def test_rotated_urdf_walks_as_the_original(rotated, preset: str) -> None:
    path, _ = rotated
    results = []
    for p in (URDF, path):
        sim = Simulation.from_urdf(p, preset=preset)
        engine = naogait.WalkEngine(sim.model, walk_config_for(preset))
        results.append(sim.run(engine, 15.0, command=(0.1, 0.0, 0.0)))
    original, turned = results
    assert not original.fell and not turned.fell
    # it walks: the identified robot covers about half the commanded 1.5 m (its steps land
    # short, docs/balance-design.md), the ideal one about all of it
    assert turned.forward_distance > 0.3 * 1.5
    assert turned.forward_distance == pytest.approx(original.forward_distance,
                                                    abs=_WALK_SPREAD[preset])
    assert turned.heading_change == pytest.approx(original.heading_change,
                                                  abs=_HEADING_SPREAD)


def test_from_urdf_rejects_malformed_frames(tmp_path: Path) -> None:
    text = URDF.read_text()
    path = tmp_path / "bad.urdf"
    sole = '<origin rpy="0 0 0" xyz="0 0 -0.04511"/>'
    assert text.count(sole) == 2
    path.write_text(text.replace(sole, '<origin rpy="0 zero 0" xyz="0 0 -0.04511"/>', 1))
    with pytest.raises(InvalidInput, match=r"'LLeg_effector_fixedjoint' <origin rpy> must be "
                                           r"3 finite numbers \[rad\], got '0 zero 0'"):
        Simulation.from_urdf(path)
    knee = '<origin rpy="0 0 0" xyz="0 0 -0.1"/>'
    path.write_text(text.replace(knee, '<origin rpy="0 0" xyz="0 0 -0.1"/>', 1))
    with pytest.raises(InvalidInput, match="'LKneePitch' <origin rpy> must be 3 finite"):
        Simulation.from_urdf(path)
    path.write_text(text.replace(sole, '<origin rpy="0 0 0.1" xyz="0 0 -0.04511"/>', 1))
    with pytest.raises(InvalidInput, match="'l_sole' and 'r_sole' must be parallel"):
        Simulation.from_urdf(path)
    fsr = re.search(r'<joint name="LFoot/FSR/FrontLeft_sensor_fixedjoint".*?</joint>', text,
                    flags=re.S).group(0)
    path.write_text(text.replace(fsr, fsr.replace('"l_ankle"', '"LTibia"')))
    with pytest.raises(InvalidInput, match="'LFsrFL_frame' must hang on fixed joints from "
                                           "'l_ankle'"):
        Simulation.from_urdf(path)
