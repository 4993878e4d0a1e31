"""Where a planned step lands: the footstep planner's geometry on floats (thesis 4.3).

:func:`landing` is the part of :func:`naogait.walk.footsteps.plan_step` that places the
swing foot, the :class:`~naogait.walk.ground.GroundPose` compositions written out:

    target         = O (+) move (+) (0, s w, 0)
    rel            = support^-1 (+) target          moved into the footstep region
    target         = support (+) (rel.x, rel.y, rel.yaw)   (only if it was moved)
    odometry_after = target (+) (0, -s w, 0)

with ``(a (+) b).xy = a.xy + R(a.yaw) b.xy``, ``(a (+) b).yaw = a.yaw + b.yaw`` (each
product and sum in the order :mod:`naogait.walk.ground` takes them, so the poses are the
same bit for bit: the planner runs it for every real and artificial step, six of them again
after a step adjustment).
"""

from __future__ import annotations

import math

from naogait.native import kernels as _kernels
from naogait.walk.ground import GroundPose, wrap_angle
from naogait.walk.reach import FootstepLimits, nearest_feasible

_new_pose = tuple.__new__
_cos, _sin = math.cos, math.sin


def landing(odometry: GroundPose, support: GroundPose, move_x: float, move_y: float,
            move_yaw: float, sign: float, limits: FootstepLimits
            ) -> tuple[GroundPose, GroundPose, bool]:
    """The swing foot's landing pose and the robot's pose after the step (module docstring).

    Args:
        odometry: The planned robot pose ``O`` before the step.
        support: The support sole's pose.
        move_x: Motion of ``O`` in its own frame, forward [m].
        move_y: The same, sideways [m].
        move_yaw: The same, turn [rad].
        sign: The swing foot's side s (+1 left, -1 right).
        limits: The footstep region (its hip half-width w).

    Returns:
        ``(target, odometry_after, clipped)``: the landing pose, ``O`` after the step and
        whether the target was moved into the footstep region.

    With the compiled kernels (:mod:`naogait.native`) the arithmetic is
    ``naogait._kernels.landing``, its transcription (the same floats bit for bit).
    """
    if _kernels is not None:
        tx, ty, tyaw, ax, ay, ayaw, clipped = _kernels.landing(
            odometry, support, move_x, move_y, move_yaw, sign, limits.floats)
        return (_new_pose(GroundPose, (tx, ty, tyaw)), _new_pose(GroundPose, (ax, ay, ayaw)),
                clipped)  # fmt: skip
    w = limits.hip_half_width
    side_y = sign * w
    # m = O (+) move
    c, s = _cos(odometry.yaw), _sin(odometry.yaw)
    mx = odometry.x + c * move_x - s * move_y
    my = odometry.y + s * move_x + c * move_y
    myaw = odometry.yaw + move_yaw
    # target = m (+) (0, s w, 0)
    c, s = _cos(myaw), _sin(myaw)
    tx, ty, tyaw = mx + c * 0.0 - s * side_y, my + s * 0.0 + c * side_y, myaw + 0.0
    # rel = support^-1 (+) target: R(-yaw) (p - xy), the yaw wrapped
    sx, sy, syaw = support
    c, s = _cos(syaw), _sin(syaw)
    px, py = tx - sx, ty - sy
    rel_yaw = wrap_angle(tyaw - syaw)
    x, y, clipped = nearest_feasible(limits, sign, c * px + s * py, -s * px + c * py, rel_yaw)
    if clipped:  # target = support (+) (x, y, rel.yaw)
        tx, ty, tyaw = sx + c * x - s * y, sy + s * x + c * y, syaw + rel_yaw
    # odometry_after = target (+) (0, -s w, 0)
    back_y = -sign * w
    c, s = _cos(tyaw), _sin(tyaw)
    after = _new_pose(GroundPose, (tx + c * 0.0 - s * back_y, ty + s * 0.0 + c * back_y,
                                   tyaw + 0.0))
    return _new_pose(GroundPose, (tx, ty, tyaw)), after, clipped
