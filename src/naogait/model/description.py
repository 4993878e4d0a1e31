"""The NAO H25 description, as data: links, joints, feet, FSRs and IMU, from one data file.

The data file ``model/data/nao_h25_v5.json`` is the shared NAO parameter table (URDF V5,
Aldebaran documentation, B-Human, HULKs; every value carries its ``src`` list). It drives the
kinematics, the MPC's CoM height, the footstep limits and the MuJoCo model: one source of
truth for the robot. A malformed file fails at load with a :class:`ModelDataError` naming the
field.

:class:`NaoDescription` is the data alone; :class:`naogait.model.nao.NaoModel` adds the
kinematics (the forward and inverse kinematics modules build on this one, never the other way).
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any, Self

import numpy as np

from naogait.errors import ModelDataError
from naogait.model.joints import HAND_JOINTS, JOINT_NAMES

DEFAULT_DATA_FILE = "nao_h25_v5.json"

#: Link names of the NAO H25 in Aldebaran naming (the data file's ``links``).
LINK_NAMES: tuple[str, ...] = (
    "Torso", "Neck", "Head",
    "LShoulder", "LBicep", "LElbow", "LForeArm", "LHand",
    "RShoulder", "RBicep", "RElbow", "RForeArm", "RHand",
    "LPelvis", "LHip", "LThigh", "LTibia", "LAnklePitch", "LFoot",
    "RPelvis", "RHip", "RThigh", "RTibia", "RAnklePitch", "RFoot",
)  # fmt: skip

#: FSR names per foot in LoLA / NAOqi order (front-left, front-right, rear-left, rear-right).
FSR_NAMES: tuple[str, ...] = (
    "LFoot/FSR/FrontLeft", "LFoot/FSR/FrontRight", "LFoot/FSR/RearLeft", "LFoot/FSR/RearRight",
    "RFoot/FSR/FrontLeft", "RFoot/FSR/FrontRight", "RFoot/FSR/RearLeft", "RFoot/FSR/RearRight",
)  # fmt: skip


@dataclass(frozen=True)
class LinkSpec:
    """One rigid link.

    Attributes:
        name: Aldebaran link name (``LThigh``).
        urdf_name: ros-naoqi URDF link name (``LThigh``, ``l_ankle``, ``torso``).
        mass: Mass [kg].
        com: Centre of mass in the link frame [m], shape (3,).
        inertia: Inertia tensor about the CoM, axes parallel to the link frame [kg m^2], (3, 3).
    """

    name: str
    urdf_name: str
    mass: float
    com: np.ndarray
    inertia: np.ndarray


@dataclass(frozen=True)
class JointSpec:
    """One revolute joint. All link frames are parallel to the torso at the zero pose.

    Attributes:
        name: NAOqi joint name.
        parent_link: Link the joint is attached to.
        child_link: Link the joint moves (``None`` for the hand opening, which moves fingers).
        origin: Joint origin in the parent link frame [m], shape (3,) (pure translation).
        axis: Unit rotation axis in the parent frame, shape (3,).
        lower: Lower limit [rad] (hands: opening fraction 0..1).
        upper: Upper limit [rad].
        max_velocity: Velocity limit of the URDF [rad/s].
        effort: URDF effort value [N m] (definition undocumented; used as a torque bound).
    """

    name: str
    parent_link: str
    child_link: str | None
    origin: np.ndarray
    axis: np.ndarray
    lower: float
    upper: float
    max_velocity: float
    effort: float


@dataclass(frozen=True)
class FootSpec:
    """Sole geometry and FSRs.

    Attributes:
        foot_height: Ankle (AnkleRoll axis) to sole plane [m].
        sole_outline_left: Left-sole outline in the sole frame [m], shape (n, 2), +y outer.
            Mirror y for the right sole.
        toe_x: Sole front edge in the sole frame [m].
        heel_x: Sole back edge [m] (negative).
        inner_y: Inner edge of the left sole [m] (negative).
        outer_y: Outer edge of the left sole [m] (positive).
        fsr_positions: FSR name -> position in its foot (ankle) frame [m], shape (3,).
    """

    foot_height: float
    sole_outline_left: np.ndarray
    toe_x: float
    heel_x: float
    inner_y: float
    outer_y: float
    fsr_positions: Mapping[str, np.ndarray]

    def sole_outline(self, side: str) -> np.ndarray:
        """Sole outline of ``side`` in its own sole frame [m], shape (n, 2)."""
        if side == "left":
            return self.sole_outline_left.copy()
        return self.sole_outline_left[::-1] * np.array([1.0, -1.0])

    def sole_rectangle(self, side: str) -> tuple[float, float, float, float]:
        """Bounding box ``(x_min, x_max, y_min, y_max)`` of ``side``'s sole in its frame [m]."""
        if side == "left":
            return (self.heel_x, self.toe_x, self.inner_y, self.outer_y)
        return (self.heel_x, self.toe_x, -self.outer_y, -self.inner_y)

    def outer_edge_y(self, side: str) -> float:
        """Lateral coordinate of the outer sole edge of ``side`` in its sole frame [m]."""
        return self.outer_y if side == "left" else -self.outer_y


@dataclass(frozen=True)
class ImuSpec:
    """IMU placement in the torso frame; sensor axes are aligned with the torso.

    Attributes:
        accelerometer: Accelerometer position [m], shape (3,).
        gyrometer: Gyrometer position [m], shape (3,).
    """

    accelerometer: np.ndarray
    gyrometer: np.ndarray


@dataclass(frozen=True)
class NaoDescription:
    """The NAO H25 description: links, joints, feet and IMU from the data file.

    Build with :meth:`default` (the shipped V5 table) or :meth:`from_file` (both return the
    class they are called on, so ``NaoModel.default()`` is a :class:`NaoModel`).
    """

    links: Mapping[str, LinkSpec]
    joints: Mapping[str, JointSpec]
    foot: FootSpec
    imu: ImuSpec
    lengths: Mapping[str, float]
    sources: tuple[dict, ...] = ()
    title: str = ""
    _cache: dict = field(default_factory=dict, repr=False, compare=False)

    # ------------------------------------------------------------------ construction
    @classmethod
    def default(cls) -> Self:
        """The NAO H25 V5 model from the data file shipped inside the package."""
        text = resources.files("naogait.model").joinpath("data", DEFAULT_DATA_FILE).read_text()
        return cls.from_dict(json.loads(text))

    @classmethod
    def from_file(cls, path: str | Path) -> Self:
        """Load a model from a JSON data file with the schema of the shipped table.

        Raises:
            ModelDataError: the file is not JSON, or a field is missing, mis-shaped or
                non-finite (the message names the field).
        """
        try:
            data = json.loads(Path(path).read_text())
        except json.JSONDecodeError as exc:
            raise ModelDataError(f"{path}: not valid JSON ({exc})") from exc
        return cls.from_dict(data)

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> Self:
        """Build a model from the parsed data table (see :meth:`from_file`)."""
        if not isinstance(data, Mapping):
            raise ModelDataError("data file: top level must be a JSON object")
        links = {name: _parse_link(data, name) for name in LINK_NAMES}
        joints = {name: _parse_joint(data, name, links) for name in JOINT_NAMES}
        kin = _get(data, "kinematics")
        length_names = ("HipOffsetZ", "HipOffsetY", "ThighLength", "TibiaLength", "FootHeight",
                        "NeckOffsetZ", "ShoulderOffsetY", "ShoulderOffsetZ")  # fmt: skip
        lengths = {n: _finite_scalar(_get(kin, n, "kinematics"), f"kinematics.{n}.value",
                                     key="value") for n in length_names}  # fmt: skip
        foot = _parse_foot(data, lengths["FootHeight"])
        imu_d = _get(data, "imu")
        imu = ImuSpec(
            accelerometer=_vector(_get(imu_d, "accelerometer_xyz", "imu"), 3,
                                  "imu.accelerometer_xyz"),
            gyrometer=_vector(_get(imu_d, "gyrometer_xyz", "imu"), 3, "imu.gyrometer_xyz"),
        )  # fmt: skip
        sources = tuple(data.get("sources", ()))
        return cls(links=links, joints=joints, foot=foot, imu=imu, lengths=lengths,
                   sources=sources, title=str(data.get("title", "")))  # fmt: skip

    # ------------------------------------------------------------------ derived facts
    @property
    def total_mass(self) -> float:
        """Sum of link masses [kg].

        Added left to right from 0.0, as ``sum()`` did up to Python 3.11 (3.12's compensates
        the rounding of floats), so that the mass and every CoM are the same on every Python.
        """
        total = 0.0
        for link in self.links.values():
            total = total + float(link.mass)
        return total

    @property
    def leg_length(self) -> float:
        """Hip joint to sole with straight legs [m] (ThighLength + TibiaLength + FootHeight)."""
        return self.lengths["ThighLength"] + self.lengths["TibiaLength"] + self.foot.foot_height

    def joint_limits(self) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper limits in NAOqi order, shape (26,) each [rad]."""
        lower = np.array([self.joints[n].lower for n in JOINT_NAMES])
        upper = np.array([self.joints[n].upper for n in JOINT_NAMES])
        return lower, upper


# ---------------------------------------------------------------------- parsing helpers
def _get(mapping: Any, key: str, where: str = "") -> Any:
    path = f"{where}.{key}" if where else key
    if not isinstance(mapping, Mapping):
        raise ModelDataError(f"data file: {where or 'top level'} must be an object")
    if key not in mapping:
        raise ModelDataError(f"data file: missing field '{path}'")
    return mapping[key]


def _finite_scalar(value: Any, path: str, key: str | None = None) -> float:
    if key is not None:
        value = _get(value, key, path.rsplit(".", 1)[0])
    try:
        out = float(value)
    except (TypeError, ValueError) as exc:
        raise ModelDataError(f"data file: field '{path}' must be a number, got {value!r}") from exc
    if not math.isfinite(out):
        raise ModelDataError(f"data file: field '{path}' must be finite, got {out!r}")
    return out


def _vector(value: Any, length: int, path: str) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ModelDataError(f"data file: field '{path}' must be numbers, got {value!r}") from exc
    if arr.shape != (length,):
        raise ModelDataError(
            f"data file: field '{path}' must have shape ({length},), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ModelDataError(f"data file: field '{path}' must be finite, got {arr.tolist()}")
    arr.setflags(write=False)
    return arr


def _parse_link(data: Mapping, name: str) -> LinkSpec:
    where = f"links.{name}"
    link = _get(_get(data, "links"), name, "links")
    mass = _finite_scalar(_get(link, "mass", where), f"{where}.mass")
    if mass <= 0.0:
        raise ModelDataError(f"data file: field '{where}.mass' must be positive, got {mass}")
    com = _vector(_get(link, "com", where), 3, f"{where}.com")
    inertia_d = _get(link, "inertia_about_com", where)
    comps = {k: _finite_scalar(_get(inertia_d, k, f"{where}.inertia_about_com"),
                               f"{where}.inertia_about_com.{k}")
             for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")}  # fmt: skip
    inertia = np.array([[comps["ixx"], comps["ixy"], comps["ixz"]],
                        [comps["ixy"], comps["iyy"], comps["iyz"]],
                        [comps["ixz"], comps["iyz"], comps["izz"]]])  # fmt: skip
    inertia.setflags(write=False)
    return LinkSpec(name=name, urdf_name=str(link.get("urdf_link", name)), mass=mass, com=com,
                    inertia=inertia)  # fmt: skip


def _parse_joint(data: Mapping, name: str, links: Mapping[str, LinkSpec]) -> JointSpec:
    where = f"joints.{name}"
    joint = _get(_get(data, "joints"), name, "joints")
    parent = str(_get(joint, "parent_link", where))
    child = str(_get(joint, "child_link", where))
    if parent not in links:
        raise ModelDataError(
            f"data file: field '{where}.parent_link' names unknown link {parent!r}")
    if name in HAND_JOINTS:
        child_link = None  # the hand opening drives the fingers, not a listed link
    elif child in links:
        child_link = child
    else:
        raise ModelDataError(f"data file: field '{where}.child_link' names unknown link {child!r}")
    axis = _vector(_get(joint, "axis", where), 3, f"{where}.axis")
    norm = float(np.linalg.norm(axis))
    if abs(norm - 1.0) > 1e-3:
        raise ModelDataError(f"data file: field '{where}.axis' must be a unit vector, |a|={norm}")
    axis = axis / norm
    axis.setflags(write=False)
    lower = _finite_scalar(_get(joint, "lower", where), f"{where}.lower")
    upper = _finite_scalar(_get(joint, "upper", where), f"{where}.upper")
    if lower >= upper:
        raise ModelDataError(f"data file: '{where}': lower {lower} must be below upper {upper}")
    return JointSpec(
        name=name, parent_link=parent, child_link=child_link,
        origin=_vector(_get(joint, "origin_xyz_in_parent", where), 3,
                       f"{where}.origin_xyz_in_parent"),
        axis=axis, lower=lower, upper=upper,
        max_velocity=_finite_scalar(_get(joint, "max_velocity", where), f"{where}.max_velocity"),
        effort=_finite_scalar(_get(joint, "effort_urdf", where), f"{where}.effort_urdf"),
    )  # fmt: skip


def _parse_foot(data: Mapping, foot_height: float) -> FootSpec:
    foot = _get(data, "foot")
    outline = np.asarray(_get(foot, "left_sole_outline_HULKs", "foot"), dtype=float)
    if outline.ndim != 2 or outline.shape[1] != 2 or len(outline) < 3:
        raise ModelDataError(
            f"data file: field 'foot.left_sole_outline_HULKs' must have shape (n>=3, 2), "
            f"got {outline.shape}")
    if not np.all(np.isfinite(outline)):
        raise ModelDataError("data file: field 'foot.left_sole_outline_HULKs' must be finite")
    outline.setflags(write=False)
    ext = _get(foot, "left_sole_extents_primary", "foot")
    w = "foot.left_sole_extents_primary"
    fsr_d = _get(_get(data, "fsr"), "positions", "fsr")
    fsr = {n: _vector(_get(_get(fsr_d, n, "fsr.positions"), "xyz", f"fsr.positions.{n}"), 3,
                      f"fsr.positions.{n}.xyz") for n in FSR_NAMES}  # fmt: skip
    return FootSpec(
        foot_height=foot_height,
        sole_outline_left=outline,
        toe_x=_finite_scalar(_get(ext, "toe_x", w), f"{w}.toe_x"),
        heel_x=_finite_scalar(_get(ext, "heel_x", w), f"{w}.heel_x"),
        inner_y=_finite_scalar(_get(ext, "inner_y", w), f"{w}.inner_y"),
        outer_y=_finite_scalar(_get(ext, "outer_y", w), f"{w}.outer_y"),
        fsr_positions=fsr,
    )
