"""Tunables of the footstep planner (:mod:`naogait.walk.footsteps`, thesis 4.3)."""

from __future__ import annotations

import math
from dataclasses import dataclass

from naogait.errors import InvalidInput

__all__ = ["FootstepConfig"]


@dataclass(frozen=True)
class FootstepConfig:
    """Tunables of the footstep planner (thesis 4.3).

    Attributes:
        step_duration: Duration of one step [s]; 250 ms (thesis 6.2). Rounded to whole cycles.
        max_stride_change_x: Largest change of the forward stride between steps [m]; 20 mm
            reaches the full 50 mm stride in three steps, smoothing the CoM's acceleration.
        max_stride_change_y: Largest change of the sideways stride between steps [m]; 10 mm,
            smaller than forward because the lateral ZMP range (sole width) is smaller.
        max_stride_change_yaw: Largest change of the turning stride between steps [rad]; 0.06.
        queue_time: How far ahead real footsteps are committed [s]; 0.5 s (thesis 4.5). The
            first step after standing starts this long after the command.
        reach_fraction: Reach radius over ThighLength + TibiaLength [-]; 0.35 (71 mm on the
            NAO) leaves margin for the hips, which are not above the support ankle at touchdown.
        collision_clearance: Gap kept between the soles [m]; 5 mm for tracking errors.
        first_swing: Foot that starts a walk when the command has no side to lead [-].
        max_step_yaw: Largest yaw of a footstep relative to its support foot [rad]; 0.88,
            just inside the legs' 0.886 (:func:`naogait.walk.speed_limits.step_yaw_limit`:
            clear of the support sole, reached by the IK, within the HipYawPitch's no-load
            speed at the 0.25 s step); chosen on training seeds turning on the spot
            (``docs/balance-design.md`` section 15: no fall at 0.7-0.88, the most turn).
        min_step_duration: Shortest explicit footstep [s]; 0.25, the gait's step: the swing
            trajectory and the MPC's ZMP changes were sized for it (thesis 6.2).
        max_step_duration: Longest explicit footstep [s]; 1.0, four steps of single support
            (the CoM stays over the support ankle; longer adds nothing but the risk of a
            backlashed ankle drifting). Also the longest commanded step.
        max_turn_acceleration: Largest ratio of a commanded walk's turning rate to its
            step's duration, ``|vtheta| / T`` [rad/s^2]; a faster turn gets longer steps
            (:func:`naogait.walk.command.command_step_ticks`: the torso's peak yaw
            acceleration, which the loaded sole's friction provides, grows as
            ``vtheta / T``). 5.0: the gait's 0.25 s step up to 1.25 rad/s and 0.30 s at
            1.5 rad/s; chosen on training seeds turning on the spot
            (``docs/balance-design.md`` section 16).
        max_turn_opening: Largest yaw of a commanded turning step's opening relative to
            its support foot [rad], on any step's duration (the derived turning limit,
            :func:`naogait.walk.speed_limits.turn_rate_limit`); 0.9: on the training seeds,
            1.5 rad/s walked on 0.30 s steps opening 0.90 rad without a fall, while 1.0 rad
            openings (0.33 s steps) fell in 5 of 20 walks, 1.13 rad (0.38 s) in 20 of 20,
            and 1.7 and 1.85 rad/s (1.16 and 1.37 rad) in 19 of 20, though the legs reach
            them within the HipYawPitch's speed.
    """

    step_duration: float = 0.25
    max_stride_change_x: float = 0.02
    max_stride_change_y: float = 0.01
    max_stride_change_yaw: float = 0.06
    queue_time: float = 0.5
    reach_fraction: float = 0.35
    collision_clearance: float = 0.005
    first_swing: str = "left"
    max_step_yaw: float = 0.88
    min_step_duration: float = 0.25
    max_step_duration: float = 1.0
    max_turn_acceleration: float = 5.0
    max_turn_opening: float = 0.9

    def __post_init__(self) -> None:
        for name, unit in (("max_turn_acceleration", "rad/s^2"), ("max_turn_opening", "rad")):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value > 0.0):
                raise InvalidInput(f"FootstepConfig.{name} must be a finite number > 0 "
                                   f"[{unit}], got {value!r}")

    def step_ticks(self, period: float) -> int:
        """The gait's step [cycles]: ``step_duration`` over ``period``, rounded, at least 1."""
        return max(1, round(self.step_duration / period))
