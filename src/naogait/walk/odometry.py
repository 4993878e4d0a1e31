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
from collections.abc import Sequence

import numpy as np

from naogait.model.joints import leg_angles
from naogait.model.kinematics import FastLegKinematics
from naogait.native import kernels as _kernels
from naogait.walk.ground import GroundPose

__all__ = ["MeasuredOdometry", "relative_sole_pose"]

#: One leg's ``(mass moment, R_torso_sole (row-major 9-tuple), p_torso_sole)``.
_Leg = tuple[tuple[float, ...], tuple[float, ...], tuple[float, ...]]


def relative_sole_pose(legs: FastLegKinematics, q: np.ndarray, old: str,
                       new: str) -> GroundPose:
    """Eq. (1) on the ground: the ``new`` sole in the ``old`` sole's frame, (x, y, yaw).

    Args:
        legs: Leg kinematics of the model.
        q: Joint angles in NAOqi order, (26,) [rad], finite.
        old: The sole of reference.
        new: The other sole.
    """
    return _relative(legs.leg(old, leg_angles(old, None, q)),
                     legs.leg(new, leg_angles(new, None, q)))


def _relative(old: _Leg, new: _Leg) -> GroundPose:
    """Eq. (1) from two legs' ``(moment, R_torso_sole, p_torso_sole)`` (row-major rotations).

    ``inv(T_torso_old)`` is built from floats as :func:`~naogait.model.transforms.invert_pose`
    computes it (``[[R^T, -R^T p], [0, 1]]``, bit for bit; tested); the 4x4 product stays
    numpy's, whose rounding (fused multiply-adds) plain sums would not keep. With the compiled
    kernels (:mod:`naogait.native`) it is ``naogait._kernels.relative_sole``, which rounds the
    product as numpy's BLAS does with FMA (the same floats there).
    """
    if _kernels is not None:
        pose = _kernels.relative_sole(old, new)
        if pose is not None:
            return GroundPose(*pose)
    _, (r0, r1, r2, r3, r4, r5, r6, r7, r8), (px, py, pz) = old
    _, (n0, n1, n2, n3, n4, n5, n6, n7, n8), (qx, qy, qz) = new
    old_inv = np.array(((r0, r3, r6, -r0 * px + -r3 * py + -r6 * pz),
                        (r1, r4, r7, -r1 * px + -r4 * py + -r7 * pz),
                        (r2, r5, r8, -r2 * px + -r5 * py + -r8 * pz), (0.0, 0.0, 0.0, 1.0)))
    t_new = np.array(((n0, n1, n2, qx), (n3, n4, n5, qy), (n6, n7, n8, qz), (0.0, 0.0, 0.0, 1.0)))
    (a00, _, _, a03), (a10, _, _, a13), _, _ = (old_inv @ t_new).tolist()
    return GroundPose(a03, a13, math.atan2(a10, a00))


def _torso_yaw(leg: _Leg) -> float:
    """Yaw of the torso in a leg's sole frame: ``R_torso_sole`` (row-major) transposed."""
    r = leg[1]
    return math.atan2(r[1], r[0])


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
        self._chain(new_support, leg_angles(self.support, measured, commanded),
                    leg_angles(new_support, measured, commanded))

    def exchange_angles(self, new_support: str, legs: tuple[Sequence[float], Sequence[float]]
                        ) -> None:  # fmt: skip
        """:meth:`exchange` from both legs' six angles, left then right.

        The angles as read, the commanded angle where a reading is missing: the torso
        kinematics' ``measured_leg_angles``, which the engine has already formed.
        """
        if new_support == self.support:
            return
        old, new = (legs[0], legs[1]) if new_support == "right" else (legs[1], legs[0])
        self._chain(new_support, old, new)

    def _chain(self, new_support: str, q_old: Sequence[float], q_new: Sequence[float]) -> None:
        """Eq. (1)-(2) from the old support leg's and the new one's angles."""
        old_leg = self.legs.leg(self.support, q_old)
        new_leg = self.legs.leg(new_support, q_new)
        step = _relative(old_leg, new_leg)
        if not self._gyro:
            self.support_pose = self.support_pose @ step
        else:  # eq. (2)
            yaw_old = self.torso_yaw - _torso_yaw(old_leg)
            old = self.support_pose
            x, y = GroundPose(old.x, old.y, yaw_old).point(step.x, step.y)
            yaw_new = self.torso_yaw - _torso_yaw(new_leg)
            self.support_pose = GroundPose(x, y, yaw_new)
        self.support = new_support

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
