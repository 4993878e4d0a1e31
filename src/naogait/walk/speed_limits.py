"""Command limits from the legs' reach: the largest strides the footstep region and the IK allow.

The thesis' command maxima (0.20 m/s forward, 0.10 m/s sideways) are its best walks with
feedback (6.2), not what the robot's legs can do. Here each motion's largest stride per step
is the largest one for which

1. the planner's landing target lies inside the footstep region without clipping (the reach
   disk around the swing hip and outside the foot-collision wedge, thesis 4.3,
   :func:`naogait.walk.reach.is_feasible`), and
2. the leg IK reaches the touchdown pose: both soles flat on the ground, the CoM at the
   gait's height above their midpoint, the torso upright, with the CoM residual under
   ``ik_tolerance`` and every angle within its joint limits (thesis 3.6),

found by bisection. The planner's strides (:mod:`naogait.walk.footsteps`) give the targets
in the support-sole frame, ``w`` the hip half-width, for the left foot swinging:

- forward ``d``: ``(d, 2 w, 0)``; backward: ``(-d, 2 w, 0)``;
- sideways ``d`` (the leading step opens ``2 d``, the other closes): ``(0, 2 w + 2 d, 0)``;
- turning ``d`` (the leading step turns ``a = 2 d``): ``(-w sin a, w + w cos a, a)`` moved
  out of the collision wedge (:func:`clear_of_soles`), as the planner's region places it;

and the speed is the stride over the step duration: the command ``v`` plans strides
``v T_s``. The turning stride is also capped by the planner's largest footstep yaw
(``FootstepConfig.max_step_yaw``), and by

3. the HipYawPitch's speed: from the feet side by side (HipYawPitch ``q_0``) to the
   touchdown (``q_1``) the swing's yaw follows a cubic from rest to rest over the
   horizontal part of the step, ``f T_s`` (:mod:`naogait.walk.swing`), whose peak rate is
   ``1.5 |q_1 - q_0| / (f T_s)``; it must not exceed the joint's velocity limit. (The one
   motor turns both legs: the feet's relative yaw is about 1.4 times its angle.)

:func:`step_yaw_limit` is the largest yaw of a step beside the support foot, turned outward
or inward, that meets 1-3 at the planner's shortest step: the ceiling of
``FootstepConfig.max_step_yaw`` (0.886 rad; the setting is 0.88).

A command turning faster than ``FootstepConfig.max_turn_acceleration`` allows at the gait's
step walks on longer steps (:func:`naogait.walk.command.command_step_ticks`), on which
condition 3 allows a larger opening: :func:`turn_rate_limit`, the derived ellipsoid's
turning rate, checks each rate's opening at its own step's duration (1.85 rad/s on 0.37 s
steps with the engine's swing) and bounds it by the largest opening the gait walks,
``FootstepConfig.max_turn_opening``: 1.5 rad/s on 0.30 s steps.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from naogait.model.ik import LegIK
from naogait.model.joints import JOINT_INDEX
from naogait.model.nao import NaoModel
from naogait.model.postures import WALKING_UPPER_BODY
from naogait.walk.command import CommandLimits, command_step_ticks
from naogait.walk.footsteps import FootstepConfig
from naogait.walk.reach import FootstepLimits, collision_apex, is_feasible
from naogait.walk.swing import SwingConfig, pose_matrix

__all__ = ["StrideLimits", "clear_of_soles", "derived_command_limits", "step_yaw_limit",
           "stride_limits", "touchdown_target", "turn_rate_limit"]

#: The joint whose speed bounds the turning step (condition 3 of the module docstring).
_HIP_YAW = "LHipYawPitch"
#: The thesis' swing's horizontal part of the step (``SwingConfig``'s default; the engine
#: passes its own swing's).
_THESIS_END = SwingConfig().horizontal_end_fraction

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
        bounds: Per motion, ``"region"``, ``"ik"``, ``"yaw"`` or ``"joint speed"``: the first
            condition that failed just beyond the limit.
    """

    forward: float
    backward: float
    sideways: float
    turn: float
    bounds: dict[str, str]


def clear_of_soles(limits: FootstepLimits, x: float, y: float,
                   yaw: float) -> tuple[float, float]:
    """``(x, y)`` of a left foot at ``yaw`` moved out of the collision wedge, if it is in it.

    The wedge is the intersection of two open half-planes ``n_i . (A - A*) > 0``
    (:func:`naogait.walk.reach.collision_apex`); the nearest point outside it is the
    projection onto the nearer boundary, ``A - d_i n_i`` with ``d_i = n_i . (A - A*)`` the
    smaller of the two: the foot moves outward along the support's or its own lateral axis
    until the inner corners clear. It is where the planner's region
    (:func:`naogait.walk.reach.nearest_feasible`) puts the target inside the reach disk.
    """
    ax, ay, n1x, n1y, n2x, n2y = collision_apex(limits, 1.0, yaw)
    d1 = n1x * (x - ax) + n1y * (y - ay)
    d2 = n2x * (x - ax) + n2y * (y - ay)
    if not (d1 > 0.0 and d2 > 0.0):
        return x, y
    if d1 <= d2:
        return x - d1 * n1x, y - d1 * n1y
    return x - d2 * n2x, y - d2 * n2y


def touchdown_target(motion: str, stride: float, hip_half_width: float,
                     limits: FootstepLimits | None = None) -> tuple[float, float, float]:
    """The left foot's landing ``(x, y, yaw)`` in the right support sole's frame.

    ``limits``: the footstep region whose collision wedge a turning target is moved out of
    (:func:`clear_of_soles`); ``None`` leaves it where the stride puts it.
    """
    w = hip_half_width
    if motion == "forward":
        return stride, 2.0 * w, 0.0
    if motion == "backward":
        return -stride, 2.0 * w, 0.0
    if motion == "sideways":
        return 0.0, 2.0 * w + 2.0 * stride, 0.0
    if motion == "turn":
        a = 2.0 * stride
        x, y = -w * math.sin(a), w + w * math.cos(a)
        if limits is not None:
            x, y = clear_of_soles(limits, x, y, a)
        return x, y, a
    raise ValueError(f"unknown motion {motion!r}")


def _ik_solve(ik: LegIK, lower: np.ndarray, upper: np.ndarray, target: tuple[float, float,
              float], com_height: float, tolerance: float) -> np.ndarray | None:  # fmt: skip
    """The touchdown pose's angles (module docstring, 2), or ``None`` if it is not reached."""
    x, y, yaw = target
    ik.reset()
    result = ik.solve("right", np.array([0.5 * x, 0.5 * y, com_height]),
                      pose_matrix(x, y, 0.0, 0.0, 0.0, yaw))  # fmt: skip
    q = result.q_vector
    if (np.isfinite(q).all() and result.com_error < tolerance
            and result.swing_position_error < tolerance
            and np.all(q >= lower - 1e-9) and np.all(q <= upper + 1e-9)):  # fmt: skip
        return q
    return None


def _ik_reaches(ik: LegIK, lower: np.ndarray, upper: np.ndarray, target: tuple[float, float,
                float], com_height: float, tolerance: float) -> bool:  # fmt: skip
    return _ik_solve(ik, lower, upper, target, com_height, tolerance) is not None


class _TurnCheck:
    """Conditions 1-3 of the module docstring for a step beside the support foot at a yaw."""

    def __init__(self, model: NaoModel, limits: FootstepLimits, com_height: float,
                 tolerance: float, horizontal_time: float) -> None:
        self.limits, self.com_height, self.tolerance = limits, com_height, tolerance
        self.ik = LegIK(model, upper_body=WALKING_UPPER_BODY)
        self.lower, self.upper = model.joint_limits()
        self.index = JOINT_INDEX[_HIP_YAW]
        self.max_rate = model.joints[_HIP_YAW].max_velocity
        self.horizontal_time = horizontal_time
        beside = (0.0, limits.nominal_width, 0.0)
        q0 = _ik_solve(self.ik, self.lower, self.upper, beside, com_height, tolerance)
        if q0 is None:  # pragma: no cover - the stance itself
            raise ValueError("the IK does not reach the feet side by side")
        self.q0 = float(q0[self.index])

    def failure(self, target: tuple[float, float, float],
                horizontal_time: float | None = None) -> str | None:
        """``"region"``, ``"ik"``, ``"joint speed"`` or ``None`` (every condition holds).

        ``horizontal_time``: the swing's horizontal part [s]; ``None`` is the constructor's.
        """
        if horizontal_time is None:
            horizontal_time = self.horizontal_time
        if not is_feasible(self.limits, 1.0, *target):
            return "region"
        q = _ik_solve(self.ik, self.lower, self.upper, target, self.com_height,
                      self.tolerance)  # fmt: skip
        if q is None:
            return "ik"
        if 1.5 * abs(float(q[self.index]) - self.q0) / horizontal_time > self.max_rate:
            return "joint speed"
        return None


def _bisect(failure, lo: float, hi: float, resolution: float) -> tuple[float, str]:
    """The largest value in ``[lo, hi]`` with no failure, and what failed just beyond it."""
    why = failure(hi)
    if why is None:
        return hi, "search range"
    while hi - lo > resolution:
        mid = 0.5 * (lo + hi)
        reason = failure(mid)
        if reason is None:
            lo = mid
        else:
            hi, why = mid, reason
    return lo, why


def stride_limits(model: NaoModel, footsteps: FootstepConfig, com_height: float, *,
                  horizontal_end_fraction: float = _THESIS_END,
                  ik_tolerance: float = 1e-4, resolution: float = 1e-4) -> StrideLimits:
    """The largest stride of each motion (module docstring), by bisection to ``resolution``.

    Args:
        model: The NAO description.
        footsteps: The planner's settings (reach fraction, collision clearance, largest
            footstep yaw, step duration).
        com_height: The gait's CoM height above the soles [m].
        horizontal_end_fraction: The swing's horizontal part of the step, ``f`` [-]
            (``SwingConfig.horizontal_end_fraction``).
        ik_tolerance: Largest CoM and swing-sole residual of a reached pose [m].
        resolution: Bisection resolution [m or rad].
    """
    limits = FootstepLimits.from_model(model, footsteps.reach_fraction,
                                       footsteps.collision_clearance)  # fmt: skip
    ik = LegIK(model, upper_body=WALKING_UPPER_BODY)
    lower, upper = model.joint_limits()
    w = limits.hip_half_width
    turn = _TurnCheck(model, limits, com_height, ik_tolerance,
                      horizontal_end_fraction * footsteps.step_duration)  # fmt: skip
    found: dict[str, float] = {}
    bounds: dict[str, str] = {}

    def failure(motion: str, stride: float) -> str | None:
        target = touchdown_target(motion, stride, w, limits)
        if motion == "turn":
            return "yaw" if target[2] > footsteps.max_step_yaw + 1e-12 else turn.failure(target)
        if not is_feasible(limits, 1.0, *target):
            return "region"
        if not _ik_reaches(ik, lower, upper, target, com_height, ik_tolerance):
            return "ik"
        return None

    for motion in MOTIONS:
        found[motion], bounds[motion] = _bisect(lambda v, m=motion: failure(m, v), 0.0,
                                                0.5 if motion == "turn" else 0.3, resolution)
    return StrideLimits(found["forward"], found["backward"], found["sideways"], found["turn"],
                        bounds)


def step_yaw_limit(model: NaoModel, footsteps: FootstepConfig, com_height: float, *,
                   horizontal_end_fraction: float = _THESIS_END,
                   ik_tolerance: float = 1e-4, resolution: float = 1e-4) -> tuple[float, str]:
    """The largest footstep yaw either way, and what bounds it (module docstring).

    A left foot beside the right support, ``(-w sin a, w + w cos a, a)`` moved out of the
    collision wedge, turned outward (``a > 0``, the planner's opening step) and inward
    (``a < 0``), at the planner's shortest step (``min_step_duration``) must meet
    conditions 1-3; the yaw is found by bisection on ``|a|`` up to 1.5 rad.
    """
    limits = FootstepLimits.from_model(model, footsteps.reach_fraction,
                                       footsteps.collision_clearance)  # fmt: skip
    turn = _TurnCheck(model, limits, com_height, ik_tolerance,
                      horizontal_end_fraction * footsteps.min_step_duration)  # fmt: skip
    w = limits.hip_half_width

    def failure(a: float) -> str | None:
        for yaw in (a, -a):
            why = turn.failure(touchdown_target("turn", 0.5 * yaw, w, limits))
            if why is not None:
                return why
        return None

    return _bisect(failure, 0.0, 1.5, resolution)


def turn_rate_limit(model: NaoModel, footsteps: FootstepConfig, com_height: float,
                    period: float, horizontal_end_fraction: float = _THESIS_END, *,
                    ik_tolerance: float = 1e-4, resolution: float = 1e-4) -> tuple[float, str]:
    """The largest commanded turning rate [rad/s], and what bounds it.

    A command turning at ``w`` plans steps of ``T(w)`` (:func:`command_step_ticks`: the gait's
    step, longer beyond ``FootstepConfig.max_turn_acceleration``) and strides ``w T(w)``;
    the leading step's yaw ``2 w T(w)`` must meet conditions 1-3 of the module docstring at
    that step's duration, at the gait's own step also ``FootstepConfig.max_step_yaw``, and
    at any step ``FootstepConfig.max_turn_opening`` (``"opening"``: the largest opening the
    gait walks, below what the legs reach on the longer steps). Found by bisection on ``w``
    up to 4 rad/s (``"search range"`` if it is reached).
    """
    limits = FootstepLimits.from_model(model, footsteps.reach_fraction,
                                       footsteps.collision_clearance)  # fmt: skip
    base = footsteps.step_ticks(period)
    turn = _TurnCheck(model, limits, com_height, ik_tolerance,
                      horizontal_end_fraction * base * period)  # fmt: skip
    w = limits.hip_half_width

    def failure(rate: float) -> str | None:
        ticks = command_step_ticks(rate, base, period, footsteps.max_turn_acceleration,
                                   footsteps.max_step_duration)  # fmt: skip
        stride = rate * ticks * period
        target = touchdown_target("turn", stride, w, limits)
        if ticks == base and target[2] > footsteps.max_step_yaw + 1e-12:
            return "yaw"
        if target[2] > footsteps.max_turn_opening + 1e-12:
            return "opening"
        return turn.failure(target, horizontal_end_fraction * ticks * period)

    return _bisect(failure, 0.0, 4.0, resolution)


def derived_command_limits(model: NaoModel, footsteps: FootstepConfig, com_height: float,
                           period: float, horizontal_end_fraction: float = _THESIS_END
                           ) -> CommandLimits:  # fmt: skip
    """:class:`CommandLimits` of the largest strides at the planner's step duration.

    The step duration is the planner's, rounded to whole cycles of ``period``
    (:class:`naogait.walk.footsteps.FootstepPlanner`); ``horizontal_end_fraction`` is the
    swing's (:func:`stride_limits`). The turning rate is :func:`turn_rate_limit`'s, whose
    fast turns take longer steps.
    """
    step_time = footsteps.step_ticks(period) * period
    s = stride_limits(model, footsteps, com_height,
                      horizontal_end_fraction=horizontal_end_fraction)
    turn, _ = turn_rate_limit(model, footsteps, com_height, period, horizontal_end_fraction)
    return CommandLimits(forward=s.forward / step_time, backward=s.backward / step_time,
                         sideways=s.sideways / step_time, turn=turn)
