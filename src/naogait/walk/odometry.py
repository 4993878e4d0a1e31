"""Odometry from the encoders: where the feet really landed, step by step.

The engine's odometry is its plan (:meth:`~naogait.walk.schedule.PhaseScheduler.odometry`).
On the NAO's soft, backlashed legs the swing foot does not land where the plan puts it: in
the ``thesis`` simulation the forward steps come out 23 % longer than planned (the stance
soles slip by only 0.5 mm a step), so the plan under-reports the distance walked by as much.

At each support exchange both soles are on the ground, and the encoders give the new
support sole's pose in the old one's frame by forward kinematics of the two measured legs
(thesis 3.5)::

    T_old_new = T_torso_old^-1 T_torso_new                                             (1)

projected onto the ground (its x, y and yaw). Chaining (1) over the steps gives the support
sole's pose in the odometry frame, and the robot's pose is that sole's moved half the hip
width to the middle, as the planner places it (thesis 4.3). Between exchanges the pose stays
at the last one. A NaN encoder reading is replaced by the engine's command for that joint,
which turns the step into the planned one.

The yaw of (1) is the weak part: the gear play of the coupled HipYawPitch joint and the
stance soles' turning slip do not show in the encoders (chained over a turning walk of 15 s
in the simulation, 4.8 rad against the true 6.3). When the engine integrates the gyro's rate
about the vertical (:func:`naogait.balance.heading.vertical_rate`, loop closed), the sole's
heading is that of the torso less the torso's yaw in the sole (encoders), and (1) gives the
translation only, turned into the odometry frame by it::

    p_new = p_old + Rz(psi_torso - yaw_old_torso) (x, y)_old_new                      (2)
"""

from __future__ import annotations

import math

import numpy as np

from naogait.model.joints import LEG_JOINT_INDEX
from naogait.model.kinematics import FastLegKinematics
from naogait.model.transforms import invert_pose, pose
from naogait.walk.ground import GroundPose

__all__ = ["MeasuredOdometry", "relative_sole_pose"]


def relative_sole_pose(legs: FastLegKinematics, q: np.ndarray, old: str,
                       new: str) -> GroundPose:
    """Eq. (1) on the ground: the ``new`` sole in the ``old`` sole's frame, (x, y, yaw).

    Args:
        legs: Leg kinematics of the model.
        q: Joint angles in NAOqi order, (26,) [rad], finite.
        old: The sole of reference.
        new: The other sole.
    """
    _, r_old, p_old = legs.leg(old, _leg(q, old))
    _, r_new, p_new = legs.leg(new, _leg(q, new))
    # numpy's 4x4 products, whose rounding (fused products) the plain sums would not keep
    rel = invert_pose(pose(np.reshape(r_old, (3, 3)), p_old)) \
        @ pose(np.reshape(r_new, (3, 3)), p_new)
    return GroundPose(float(rel[0, 3]), float(rel[1, 3]), math.atan2(rel[1, 0], rel[0, 0]))


def _leg(q: np.ndarray, side: str) -> list[float]:
    """``side``'s six leg angles of the joint vector ``q`` (26,), as Python floats."""
    v = q.tolist() if isinstance(q, np.ndarray) else q
    return [float(v[i]) for i in LEG_JOINT_INDEX[side]]


class MeasuredOdometry:
    """The support sole's pose chained over the measured steps, and the robot's pose from it.

    Args:
        legs: Leg kinematics of the model.
        hip_half_width: Half the distance between the feet in the stance [m] (the planner's).
    """

    def __init__(self, legs: FastLegKinematics, hip_half_width: float) -> None:
        self.legs = legs
        self.hip_half_width = float(hip_half_width)
        self.reset(GroundPose(0.0, 0.0, 0.0), "right")

    def reset(self, support_pose: GroundPose, support: str) -> None:
        """Start from ``support``'s sole at ``support_pose`` (odometry frame).

        The torso's heading starts as the sole's (the stance turns neither).
        """
        self.support_pose = support_pose
        self.support = support
        self.torso_yaw = float(support_pose.yaw)
        self._gyro = False
        self._pose: tuple[object, ...] = ()

    def integrate(self, yaw_rate: float | None, period: float) -> None:
        """Add one cycle of the torso's rate about the vertical [rad/s] (``None``: none)."""
        if yaw_rate is not None and math.isfinite(yaw_rate):
            self.torso_yaw += yaw_rate * period
            self._gyro = True

    def exchange(self, new_support: str, measured: np.ndarray | None,
                 commanded: np.ndarray) -> None:
        """The support passes to ``new_support``: chain eq. (1) from the encoders.

        ``measured`` (26,) may hold NaN (or be ``None``); those joints take ``commanded``.
        Nothing happens if the support side does not change.
        """
        if new_support == self.support:
            return
        q = np.array(commanded, dtype=float)
        if measured is not None:
            m = np.asarray(measured, dtype=float)
            good = np.isfinite(m)
            q[good] = m[good]
        step = relative_sole_pose(self.legs, q, self.support, new_support)
        if not self._gyro:
            self.support_pose = self.support_pose @ step
        else:  # eq. (2)
            yaw_old = self.torso_yaw - self._torso_yaw_in(self.support, q)
            old = self.support_pose
            x, y = GroundPose(old.x, old.y, yaw_old).point(step.x, step.y)
            yaw_new = self.torso_yaw - self._torso_yaw_in(new_support, q)
            self.support_pose = GroundPose(x, y, yaw_new)
        self.support = new_support

    def _torso_yaw_in(self, side: str, q: np.ndarray) -> float:
        """Yaw of the torso in ``side``'s sole frame (encoders)."""
        _, r, _ = self.legs.leg(side, _leg(q, side))
        # r is R_torso_sole row-major; the torso in the sole is its transpose
        return math.atan2(r[1], r[0])

    @property
    def pose(self) -> GroundPose:
        """The robot's pose (x, y, theta) in the odometry frame."""
        return self._current_pose()[3]

    def pose_vector(self) -> np.ndarray:
        """:attr:`pose` as a read-only (3,) array; the same array while the pose is unchanged."""
        return self._current_pose()[4]

    def _current_pose(self) -> tuple[object, ...]:
        """``(support_pose, support, hip_half_width, pose, pose array)``, kept.

        Recomputed when one of the first three changes (the pose changes at an exchange).
        """
        cached = self._pose
        if not cached or cached[0] is not self.support_pose or cached[1] != self.support \
                or cached[2] != self.hip_half_width:
            sign = 1.0 if self.support == "left" else -1.0
            pose = self.support_pose @ GroundPose(0.0, -sign * self.hip_half_width, 0.0)
            vector = np.array(pose, dtype=float)
            vector.setflags(write=False)
            cached = (self.support_pose, self.support, self.hip_half_width, pose, vector)
            self._pose = cached
        return cached
