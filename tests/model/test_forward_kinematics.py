"""Forward kinematics (thesis 3.5) against the ros-naoqi V5 URDF compiled by MuJoCo.

The URDF (``tests/data/nao_v5.urdf``, byte copy of ``shared/nao/urdf/nao_v5.urdf``) is an
independent description of the same robot: MuJoCo builds its own kinematic tree from it, so
agreement checks our data table, our chain products and our CoM sum at once.

Known, documented difference (``shared/nao/README.md``, "Known caveats"): the URDF's
``l_sole``/``r_sole`` frames sit 0.04511 m below the ankle, our FootHeight is 0.04519 m (the
Aldebaran documentation, B-Human, HULKs). The tests therefore compare the ankle frames
(``l_ankle``/``r_ankle``, our LFoot/RFoot) directly, check that the raw sole frames differ by
exactly that 0.08 mm along the foot's z axis, and compare the soles after moving the URDF
sole down by the documented 0.08 mm.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

from naogait.model import JOINT_INDEX, JOINT_NAMES, NaoModel
from naogait.model.kinematics import FastLegKinematics, forward_kinematics
from naogait.model.transforms import (
    invert_pose,
    matrix_from_rpy,
    pose_from_xyz_rpy,
    rotation_angle,
    rpy_from_matrix,
)

mujoco = pytest.importorskip("mujoco")

URDF = Path(__file__).resolve().parents[1] / "data" / "nao_v5.urdf"
#: Sole depth below the ankle in the V5 URDF [m] (its l_sole/r_sole joints).
URDF_FOOT_HEIGHT = 0.04511
#: Mimic multiplier of the finger joints on the hand joint in the URDF [-].
FINGER_MIMIC = 0.999899

POSITION_TOL = 1e-4             # 0.1 mm
ANGLE_TOL = math.radians(0.01)  # 0.01 deg
COM_TOL = 5e-4                  # 0.5 mm
N_CONFIGS = 150


def _urdf_without_meshes() -> str:
    """The URDF with mesh geometry removed and MuJoCo told to keep the fixed frames."""
    root = ET.parse(URDF).getroot()
    for link in root.iter("link"):
        for tag in ("visual", "collision"):
            for element in list(link.findall(tag)):
                if element.find("geometry/mesh") is not None:
                    link.remove(element)
    extension = ET.SubElement(root, "mujoco")
    ET.SubElement(extension, "compiler", fusestatic="false", discardvisual="false")
    return ET.tostring(root, encoding="unicode")


class UrdfReference:
    """MuJoCo forward kinematics of the URDF, body poses in the torso frame."""

    def __init__(self) -> None:
        self.m = mujoco.MjSpec.from_string(_urdf_without_meshes()).compile()
        self.d = mujoco.MjData(self.m)
        self.qadr = {}
        for j in range(self.m.njnt):
            self.qadr[mujoco.mj_id2name(self.m, mujoco.mjtObj.mjOBJ_JOINT, j)] = \
                self.m.jnt_qposadr[j]
        self.torso = self.body("torso")

    def body(self, name: str) -> int:
        i = mujoco.mj_name2id(self.m, mujoco.mjtObj.mjOBJ_BODY, name)
        assert i >= 0, f"URDF body {name!r} not found"
        return i

    def run(self, q: np.ndarray) -> None:
        self.d.qpos[:] = 0.0
        for name in JOINT_NAMES:
            self.d.qpos[self.qadr[name]] = q[JOINT_INDEX[name]]
        for name, adr in self.qadr.items():  # fingers follow their hand (URDF <mimic>)
            if "Finger" in name or "Thumb" in name:
                self.d.qpos[adr] = FINGER_MIMIC * q[JOINT_INDEX[name[0] + "Hand"]]
        mujoco.mj_kinematics(self.m, self.d)
        mujoco.mj_comPos(self.m, self.d)

    def world_pose(self, body: int) -> np.ndarray:
        t = np.eye(4)
        t[:3, :3] = self.d.xmat[body].reshape(3, 3)
        t[:3, 3] = self.d.xpos[body]
        return t

    def in_torso(self, name: str) -> np.ndarray:
        return invert_pose(self.world_pose(self.torso)) @ self.world_pose(self.body(name))

    def com_in_torso(self) -> np.ndarray:
        t = invert_pose(self.world_pose(self.torso))
        return t[:3, :3] @ self.d.subtree_com[0] + t[:3, 3]


@pytest.fixture(scope="module")
def urdf() -> UrdfReference:
    return UrdfReference()


def _random_configurations(model: NaoModel, n: int, seed: int) -> np.ndarray:
    """Joint vectors uniform within the joint limits (legs, arms, head, hands)."""
    rng = np.random.default_rng(seed)
    lower, upper = model.joint_limits()
    q = rng.uniform(lower, upper, size=(n, len(JOINT_NAMES)))
    q[:, JOINT_INDEX["RHipYawPitch"]] = q[:, JOINT_INDEX["LHipYawPitch"]]
    return q


def _sole_from_urdf_sole(urdf_sole: np.ndarray, model: NaoModel) -> np.ndarray:
    """The URDF sole moved down its z axis by FootHeight - 0.04511 (documented 0.08 mm)."""
    out = urdf_sole.copy()
    out[:3, 3] -= out[:3, 2] * (model.foot.foot_height - URDF_FOOT_HEIGHT)
    return out


def _assert_pose_close(ours: np.ndarray, ref: np.ndarray, what: str) -> None:
    pos = float(np.linalg.norm(ours[:3, 3] - ref[:3, 3]))
    ang = rotation_angle(ours[:3, :3].T @ ref[:3, :3])
    assert pos < POSITION_TOL, f"{what}: position differs by {pos * 1e3:.4f} mm"
    assert ang < ANGLE_TOL, f"{what}: orientation differs by {math.degrees(ang):.5f} deg"


def test_zero_pose_com_matches_documented_value(model: NaoModel, urdf: UrdfReference) -> None:
    fk = forward_kinematics(model, None)
    np.testing.assert_allclose(fk.in_torso.com, [0.02118, 0.0, -0.03555], atol=2e-5)
    urdf.run(np.zeros(len(JOINT_NAMES)))
    np.testing.assert_allclose(fk.in_torso.com, urdf.com_in_torso(), atol=COM_TOL)


def test_links_ankles_soles_and_com_match_urdf(model: NaoModel, urdf: UrdfReference) -> None:
    worst = {"link": 0.0, "sole-sole": 0.0, "com": 0.0}
    for q in _random_configurations(model, N_CONFIGS, seed=11):
        fk = forward_kinematics(model, q, support="left")
        urdf.run(q)
        for name, link in model.links.items():
            _assert_pose_close(fk.in_torso.links[name], urdf.in_torso(link.urdf_name), name)
        for side, prefix in (("left", "l"), ("right", "r")):
            urdf_sole = urdf.in_torso(f"{prefix}_sole")
            # The raw URDF sole is 0.08 mm higher along the foot's z axis, nothing else.
            gap = fk.in_torso.sole[side][:3, 3] - urdf_sole[:3, 3]
            np.testing.assert_allclose(
                gap, -(model.foot.foot_height - URDF_FOOT_HEIGHT) * urdf_sole[:3, 2],
                atol=1e-9)
            _assert_pose_close(fk.in_torso.sole[side], _sole_from_urdf_sole(urdf_sole, model),
                               f"torso-to-{side}-sole")
        # Sole to sole (3.12): right sole in the left-sole frame.
        ref_l = _sole_from_urdf_sole(urdf.in_torso("l_sole"), model)
        ref_r = _sole_from_urdf_sole(urdf.in_torso("r_sole"), model)
        ref_rl = invert_pose(ref_l) @ ref_r
        _assert_pose_close(fk.sole["right"], ref_rl, "left-sole-to-right-sole")
        worst["sole-sole"] = max(worst["sole-sole"],
                                 float(np.linalg.norm(fk.sole["right"][:3, 3] - ref_rl[:3, 3])))
        # Whole-body CoM (3.5), in the torso and in the support-sole frame.
        com_ref = urdf.com_in_torso()
        err = float(np.linalg.norm(fk.in_torso.com - com_ref))
        assert err < COM_TOL, f"CoM differs by {err * 1e3:.3f} mm"
        com_ref_sole = invert_pose(ref_l)[:3, :3] @ com_ref + invert_pose(ref_l)[:3, 3]
        np.testing.assert_allclose(fk.com, com_ref_sole, atol=COM_TOL)
        worst["com"] = max(worst["com"], err)
    print(f"\nFK vs URDF over {N_CONFIGS} configurations: sole-to-sole "
          f"{worst['sole-sole'] * 1e6:.3f} um, CoM {worst['com'] * 1e6:.2f} um (max)")


def test_support_frames_are_consistent(model: NaoModel) -> None:
    for q in _random_configurations(model, 20, seed=3):
        left = forward_kinematics(model, q, support="left")
        right = forward_kinematics(model, q, support="right")
        np.testing.assert_allclose(left.sole["left"], np.eye(4), atol=1e-12)
        np.testing.assert_allclose(right.sole["right"], np.eye(4), atol=1e-12)
        # The same body pose seen from the other sole: T_L = T_LR T_R.
        np.testing.assert_allclose(left.torso, left.sole["right"] @ right.torso, atol=1e-12)
        np.testing.assert_allclose(left.com, left.sole["right"][:3, :3] @ right.com
                                   + left.sole["right"][:3, 3], atol=1e-12)  # fmt: skip
        assert left.swing == "right" and right.swing == "left"


def test_fast_leg_path_equals_full_fk(model: NaoModel) -> None:
    for q in _random_configurations(model, 50, seed=5):
        fast = FastLegKinematics(model, q)
        com, soles = fast.com_and_soles_numpy(q)
        fk = forward_kinematics(model, q)
        np.testing.assert_allclose(com, fk.in_torso.com, atol=1e-14)
        for side in ("left", "right"):
            np.testing.assert_allclose(soles[side], fk.in_torso.sole[side], atol=1e-14)


def test_fk_input_validation(model: NaoModel) -> None:
    from naogait.errors import InvalidInput

    with pytest.raises(InvalidInput, match="support must be 'left' or 'right'"):
        forward_kinematics(model, None, support="both")
    with pytest.raises(InvalidInput, match="unknown joint name 'LToe'"):
        forward_kinematics(model, {"LToe": 0.1})
    with pytest.raises(InvalidInput, match="must be finite"):
        forward_kinematics(model, {"LKneePitch": math.nan})
    with pytest.raises(InvalidInput, match=r"shape \(26,\)"):
        forward_kinematics(model, np.zeros(25))
    with pytest.raises(InvalidInput, match=r"RHipYawPitch .* must equal LHipYawPitch"):
        forward_kinematics(model, {"LHipYawPitch": 0.1, "RHipYawPitch": -0.1})
    # RHipYawPitch alone drives both hips (one motor).
    fk = forward_kinematics(model, {"RHipYawPitch": -0.3})
    ref = forward_kinematics(model, {"LHipYawPitch": -0.3})
    np.testing.assert_array_equal(fk.in_torso.sole["left"], ref.in_torso.sole["left"])


def test_rpy_round_trip() -> None:
    rng = np.random.default_rng(2)
    for roll, pitch, yaw in rng.uniform([-math.pi, -math.pi / 2 + 1e-3, -math.pi],
                                        [math.pi, math.pi / 2 - 1e-3, math.pi], size=(500, 3)):
        r = matrix_from_rpy(roll, pitch, yaw)
        np.testing.assert_allclose(r.T @ r, np.eye(3), atol=1e-12)
        assert np.linalg.det(r) == pytest.approx(1.0)
        # Independent composition Rz Ry Rx from elementary rotations.
        cz, sz, cy, sy, cx, sx = (math.cos(yaw), math.sin(yaw), math.cos(pitch),
                                  math.sin(pitch), math.cos(roll), math.sin(roll))
        rz = np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]])
        ry = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
        rx = np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])
        np.testing.assert_allclose(r, rz @ ry @ rx, atol=1e-12)
        np.testing.assert_allclose(rpy_from_matrix(r), [roll, pitch, yaw], atol=1e-9)
    # Gimbal lock: pitch = +-90 deg keeps the rotation, roll is folded into yaw.
    for pitch in (math.pi / 2, -math.pi / 2):
        r = matrix_from_rpy(0.3, pitch, -0.2)
        np.testing.assert_allclose(matrix_from_rpy(*rpy_from_matrix(r)), r, atol=1e-9)
    pose = pose_from_xyz_rpy([0.1, -0.2, 0.3], [0.1, 0.2, 0.3])
    np.testing.assert_allclose(invert_pose(pose) @ pose, np.eye(4), atol=1e-12)
