"""Command limits from the legs' reach: the largest strides the footstep region and the IK allow.

The thesis' command maxima (0.20 m/s forward, 0.10 m/s sideways) are its best walks with
feedback (6.2), not what the robot's legs can do. Here each motion's largest stride per step
is the largest one for which

1. the planner's landing target lies inside the footstep region without clipping (the reach
   disk around the swing hip and outside the foot-collision wedge, thesis 4.3,
   :func:`naogait.walk.reach.is_feasible`), and
2. the leg IK reaches the touchdown pose: both soles flat on the ground, the CoM at the
   gait's height above their midpoint, the torso upright, with the CoM residual under
   ``ik_tolerance`` and every angle within its joint limits (thesis 3.6).

found by bisection. The planner's strides (:mod:`naogait.walk.footsteps`) give the targets
in the support-sole frame, ``w`` the hip half-width, for the left foot swinging:

- forward ``d``: ``(d, 2 w, 0)``; backward: ``(-d, 2 w, 0)``;
- sideways ``d`` (the leading step opens ``2 d``, the other closes): ``(0, 2 w + 2 d, 0)``;
- turning ``d`` (the leading step turns ``a = 2 d``): ``(-w sin a, w + w cos a, a)``;

and the speed is the stride over the step duration: the command ``v`` plans strides
``v T_s``. The turning stride is also capped by the planner's largest footstep yaw
(``FootstepConfig.max_step_yaw``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from naogait.model.ik import LegIK
from naogait.model.nao import NaoModel
from naogait.model.postures import WALKING_UPPER_BODY
from naogait.walk.command import CommandLimits
from naogait.walk.footsteps import FootstepConfig
from naogait.walk.reach import FootstepLimits, is_feasible
from naogait.walk.swing import pose_matrix

__all__ = ["StrideLimits", "derived_command_limits", "stride_limits", "touchdown_target"]

#: Motions, in the order of :class:`StrideLimits`.
MOTIONS = ("forward", "backward", "sideways", "turn")


@dataclass(frozen=True)
class StrideLimits:
    """Largest stride per step of each motion [m, m, m, rad] and what bounded it.

    Attributes:
        forward: Forward stride [m].
        backward: Backward stride [m].
        sideways: Sideways stride [m] (half the leading step's opening).
        turn: Turning stride [rad] (half the leading step's yaw).
        bounds: Per motion, ``"region"``, ``"ik"`` or ``"yaw"``: the first condition that
            failed just beyond the limit.
    """

    forward: float
    backward: float
    sideways: float
    turn: float
    bounds: dict[str, str]


def touchdown_target(motion: str, stride: float, hip_half_width: float
                     ) -> tuple[float, float, float]:  # fmt: skip
    """The left foot's landing ``(x, y, yaw)`` in the right support sole's frame."""
    w = hip_half_width
    if motion == "forward":
        return stride, 2.0 * w, 0.0
    if motion == "backward":
        return -stride, 2.0 * w, 0.0
    if motion == "sideways":
        return 0.0, 2.0 * w + 2.0 * stride, 0.0
    if motion == "turn":
        a = 2.0 * stride
        return -w * math.sin(a), w + w * math.cos(a), a
    raise ValueError(f"unknown motion {motion!r}")


def _ik_reaches(ik: LegIK, lower: np.ndarray, upper: np.ndarray, target: tuple[float, float,
                float], com_height: float, tolerance: float) -> bool:  # fmt: skip
    x, y, yaw = target
    ik.reset()
    result = ik.solve("right", np.array([0.5 * x, 0.5 * y, com_height]),
                      pose_matrix(x, y, 0.0, 0.0, 0.0, yaw))  # fmt: skip
    q = result.q_vector
    return bool(np.isfinite(q).all() and result.com_error < tolerance
                and result.swing_position_error < tolerance
                and np.all(q >= lower - 1e-9) and np.all(q <= upper + 1e-9))  # fmt: skip


def stride_limits(model: NaoModel, footsteps: FootstepConfig, com_height: float, *,
                  ik_tolerance: float = 1e-4, resolution: float = 1e-4) -> StrideLimits:
    """The largest stride of each motion (module docstring), by bisection to ``resolution``.

    Args:
        model: The NAO description.
        footsteps: The planner's settings (reach fraction, collision clearance, largest
            footstep yaw).
        com_height: The gait's CoM height above the soles [m].
        ik_tolerance: Largest CoM and swing-sole residual of a reached pose [m].
        resolution: Bisection resolution [m or rad].
    """
    limits = FootstepLimits.from_model(model, footsteps.reach_fraction,
                                       footsteps.collision_clearance)  # fmt: skip
    ik = LegIK(model, upper_body=WALKING_UPPER_BODY)
    lower, upper = model.joint_limits()
    w = limits.hip_half_width
    found: dict[str, float] = {}
    bounds: dict[str, str] = {}

    def failure(motion: str, stride: float) -> str | None:
        target = touchdown_target(motion, stride, w)
        if motion == "turn" and target[2] > footsteps.max_step_yaw + 1e-12:
            return "yaw"
        if not is_feasible(limits, 1.0, *target):
            return "region"
        if not _ik_reaches(ik, lower, upper, target, com_height, ik_tolerance):
            return "ik"
        return None

    for motion in MOTIONS:
        lo, hi = 0.0, 0.5 if motion == "turn" else 0.3
        why = failure(motion, hi)
        if why is None:
            found[motion], bounds[motion] = hi, "search range"
            continue
        while hi - lo > resolution:
            mid = 0.5 * (lo + hi)
            reason = failure(motion, mid)
            if reason is None:
                lo = mid
            else:
                hi, why = mid, reason
        found[motion], bounds[motion] = lo, why
    return StrideLimits(found["forward"], found["backward"], found["sideways"], found["turn"],
                        bounds)


def derived_command_limits(model: NaoModel, footsteps: FootstepConfig, com_height: float,
                           period: float) -> CommandLimits:
    """:class:`CommandLimits` of the largest strides at the planner's step duration.

    The step duration is the planner's, rounded to whole cycles of ``period``
    (:class:`naogait.walk.footsteps.FootstepPlanner`).
    """
    step_time = max(1, round(footsteps.step_duration / period)) * period
    s = stride_limits(model, footsteps, com_height)
    return CommandLimits(forward=s.forward / step_time, backward=s.backward / step_time,
                         sideways=s.sideways / step_time, turn=s.turn / step_time)
