"""The NAO model: description, forward kinematics (thesis 3.5), inverse kinematics (3.6)."""

from naogait.model.joints import (
    JOINT_INDEX,
    JOINT_NAMES,
    LEG_JOINT_NAMES,
    LEG_JOINTS,
    LOLA_JOINT_NAMES,
    LOLA_TO_NAOQI,
    lola_from_naoqi,
    naoqi_from_lola,
)
from naogait.model.kinematics import ForwardKinematics, KinematicFrame, forward_kinematics
from naogait.model.nao import FootSpec, ImuSpec, JointSpec, LinkSpec, NaoModel
from naogait.model.transforms import matrix_from_rpy, pose_from_xyz_rpy, rpy_from_matrix

__all__ = [
    "JOINT_INDEX",
    "JOINT_NAMES",
    "LEG_JOINTS",
    "LEG_JOINT_NAMES",
    "LOLA_JOINT_NAMES",
    "LOLA_TO_NAOQI",
    "FootSpec",
    "ForwardKinematics",
    "ImuSpec",
    "JointSpec",
    "KinematicFrame",
    "LinkSpec",
    "NaoModel",
    "forward_kinematics",
    "lola_from_naoqi",
    "matrix_from_rpy",
    "naoqi_from_lola",
    "pose_from_xyz_rpy",
    "rpy_from_matrix",
]
