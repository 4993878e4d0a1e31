"""Rigid transforms and roll-pitch-yaw angles.

Convention (thesis 3.5): roll, pitch and yaw are rotations about x, y and z, composed as
``R = Rz(yaw) @ Ry(pitch) @ Rx(roll)`` (thesis 3.8-3.10, with the (2,2) entry of RotZ read as
1; see errata). Poses are 4x4 homogeneous matrices ``[[R, p], [0, 1]]``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np


def rot_x(angle: float) -> np.ndarray:
    """Rotation about x by ``angle`` [rad] (thesis 3.8)."""
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rot_y(angle: float) -> np.ndarray:
    """Rotation about y by ``angle`` [rad] (thesis 3.9)."""
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rot_z(angle: float) -> np.ndarray:
    """Rotation about z by ``angle`` [rad] (thesis 3.10, errata: entry (2,2) is 1)."""
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def rot_axis(axis: np.ndarray, angle: float) -> np.ndarray:
    """Rotation about the unit vector ``axis`` by ``angle`` [rad] (Rodrigues' formula)."""
    x, y, z = float(axis[0]), float(axis[1]), float(axis[2])
    c, s = math.cos(angle), math.sin(angle)
    v = 1.0 - c
    return np.array(
        [
            [c + x * x * v, x * y * v - z * s, x * z * v + y * s],
            [y * x * v + z * s, c + y * y * v, y * z * v - x * s],
            [z * x * v - y * s, z * y * v + x * s, c + z * z * v],
        ]
    )


def matrix_from_rpy(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """Rotation matrix ``Rz(yaw) Ry(pitch) Rx(roll)`` from angles [rad]."""
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def tilt_matrix(roll: float, pitch: float) -> np.ndarray:
    """``Ry(pitch) Rx(roll)`` [rad], 3x3, unrolled: bit for bit ``rot_y(p) @ rot_x(r)``.

    Each entry is one product (or a sine, a cosine); numpy's matrix product adds exact zeros
    to it, which only decides the sign of an entry that is zero: ``+ 0.0`` gives it the same
    (a zero product has a ``+0`` term beside it, since ``sin(a) = 0`` means ``cos(a) = 1``).
    """
    cp, sp = math.cos(pitch), math.sin(pitch)
    cr, sr = math.cos(roll), math.sin(roll)
    return np.array(((cp, sp * sr + 0.0, sp * cr + 0.0), (0.0, cr, 0.0 - sr),
                     (0.0 - sp, cp * sr + 0.0, cp * cr)))


def skew_of_product(r: Sequence[Sequence[float]],
                    p: Sequence[Sequence[float]]) -> tuple[float, float, float]:
    """``vee(D - D^T)`` of ``D = R P^T``, from the rows of two rotations, as plain floats.

    For nearby rotations ``D ~ I + [phi]x`` and this is ``2 phi``, the rotation from ``P`` to
    ``R`` in the outer frame. Entries of ``D`` are row dot products ``D_ij = r_i . p_j``.
    """
    r0, r1, r2 = r
    p0, p1, p2 = p
    return ((r2[0] * p1[0] + r2[1] * p1[1] + r2[2] * p1[2])
            - (r1[0] * p2[0] + r1[1] * p2[1] + r1[2] * p2[2]),  # D21 - D12
            (r0[0] * p2[0] + r0[1] * p2[1] + r0[2] * p2[2])
            - (r2[0] * p0[0] + r2[1] * p0[1] + r2[2] * p0[2]),  # D02 - D20
            (r1[0] * p0[0] + r1[1] * p0[1] + r1[2] * p0[2])
            - (r0[0] * p1[0] + r0[1] * p1[1] + r0[2] * p1[2]))  # D10 - D01


def roll_pitch(rotation: np.ndarray) -> tuple[float, float]:
    """Roll and pitch [rad] of a rotation ``Rz Ry Rx`` (yaw discarded; also of ``Ry Rx``).

    The attitude estimator's convention (thesis 5.2) for a sole: roll positive with the left
    edge up, pitch positive with the toe down.
    """
    pitch = math.asin(max(-1.0, min(1.0, -float(rotation[2, 0]))))
    roll = math.atan2(float(rotation[2, 1]), float(rotation[2, 2]))
    return roll, pitch


def rpy_from_matrix(rotation: np.ndarray) -> np.ndarray:
    """Roll, pitch, yaw [rad] of a rotation matrix, inverse of :func:`matrix_from_rpy`.

    Pitch lies in [-pi/2, pi/2]; at pitch = +-pi/2 (gimbal lock) roll is set to 0.
    """
    r = rotation
    sp = -float(r[2, 0])
    sp = 1.0 if sp > 1.0 else (-1.0 if sp < -1.0 else sp)
    pitch = math.asin(sp)
    if abs(sp) > 1.0 - 1e-12:
        return np.array([0.0, pitch, math.atan2(-float(r[0, 1]), float(r[1, 1]))])
    roll = math.atan2(float(r[2, 1]), float(r[2, 2]))
    yaw = math.atan2(float(r[1, 0]), float(r[0, 0]))
    return np.array([roll, pitch, yaw])


def pose(rotation: np.ndarray | None = None, position: np.ndarray | None = None) -> np.ndarray:
    """Homogeneous 4x4 pose from a 3x3 rotation and a 3-vector position [m]."""
    out = np.eye(4)
    if rotation is not None:
        out[:3, :3] = rotation
    if position is not None:
        out[:3, 3] = position
    return out


def pose_from_xyz_rpy(xyz: np.ndarray, rpy: np.ndarray) -> np.ndarray:
    """Pose from a position [m] and roll-pitch-yaw angles [rad]."""
    return pose(matrix_from_rpy(*(float(a) for a in rpy)), np.asarray(xyz, dtype=float))


def invert_pose(transform: np.ndarray) -> np.ndarray:
    """Inverse of a rigid 4x4 pose: ``[[R^T, -R^T p], [0, 1]]``."""
    out = np.eye(4)
    rt = transform[:3, :3].T
    out[:3, :3] = rt
    out[:3, 3] = -rt @ transform[:3, 3]
    return out


def rotation_angle(rotation: np.ndarray) -> float:
    """Angle [rad] of a rotation matrix (geodesic distance to the identity)."""
    c = (float(np.trace(rotation)) - 1.0) / 2.0
    return math.acos(1.0 if c > 1.0 else (-1.0 if c < -1.0 else c))
