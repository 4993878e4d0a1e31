"""Poses on the ground plane: ``(x, y, yaw)`` [m, m, rad] under the flat-floor assumption (4.2).

A :class:`GroundPose` is the planar part of a sole frame or of the robot's odometry frame. The
composition ``a @ b`` expresses ``b`` (given in frame ``a``) in ``a``'s parent frame:

    (a @ b).xy  = a.xy + R(a.yaw) b.xy,       (a @ b).yaw = a.yaw + b.yaw

and the other way, a point or a vector of the parent frame in ``a``'s frame
(:meth:`GroundPose.local_point`, :meth:`GroundPose.local_vector`):

    p_a = R(-a.yaw) (p - a.xy),               v_a = R(-a.yaw) v
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np


def wrap_angle(angle: float) -> float:
    """Angle wrapped to [-pi, pi) [rad]."""
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


class GroundPose(NamedTuple):
    """Planar pose: position ``(x, y)`` [m] and heading ``yaw`` [rad] about the vertical."""

    x: float = 0.0
    y: float = 0.0
    yaw: float = 0.0

    def __matmul__(self, other: GroundPose) -> GroundPose:  # type: ignore[override]
        """Compose: ``other`` given in this frame, returned in this frame's parent."""
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        return GroundPose(self.x + c * other.x - s * other.y, self.y + s * other.x + c * other.y,
                          self.yaw + other.yaw)  # fmt: skip

    def inverse(self) -> GroundPose:
        """Inverse transform: ``p.inverse() @ p`` is the identity."""
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        return GroundPose(-c * self.x - s * self.y, s * self.x - c * self.y, -self.yaw)

    def relative(self, other: GroundPose) -> GroundPose:
        """``other`` (in the parent frame) expressed in this frame: ``inv(self) @ other``."""
        x, y = self.local_point(other.x, other.y)
        return GroundPose(x, y, wrap_angle(other.yaw - self.yaw))

    def local_point(self, x: float, y: float) -> tuple[float, float]:
        """A point given in the parent frame, in this frame [m]: ``R(-yaw) (p - xy)``.

        :meth:`local_vector` of ``p - xy``, written out (one call less).
        """
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        x, y = x - self.x, y - self.y
        return c * x + s * y, -s * x + c * y

    def local_vector(self, x: float, y: float) -> tuple[float, float]:
        """A vector given in the parent frame (a velocity, an acceleration), in this frame.

        ``R(-yaw) v = (c v_x + s v_y, -s v_x + c v_y)`` with ``c, s = cos, sin(yaw)``.
        """
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        return c * x + s * y, -s * x + c * y

    def point(self, x: float, y: float) -> tuple[float, float]:
        """A point given in this frame, in the parent frame [m]."""
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        return self.x + c * x - s * y, self.y + s * x + c * y

    def interpolate(self, other: GroundPose, fraction: float) -> GroundPose:
        """Linear blend of position and (shortest-way) heading, ``fraction`` in [0, 1]."""
        dyaw = wrap_angle(other.yaw - self.yaw)
        return GroundPose(self.x + fraction * (other.x - self.x),
                          self.y + fraction * (other.y - self.y), self.yaw + fraction * dyaw)

    def matrix(self, z: float = 0.0) -> np.ndarray:
        """The 4x4 homogeneous pose of this frame at height ``z`` [m]."""
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        return np.array([[c, -s, 0.0, self.x], [s, c, 0.0, self.y], [0.0, 0.0, 1.0, z],
                         [0.0, 0.0, 0.0, 1.0]])  # fmt: skip


#: The identity pose.
ORIGIN = GroundPose()
