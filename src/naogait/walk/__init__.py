"""Open-loop walking pattern generation (thesis chapter 4).

- :mod:`~naogait.walk.command`: the velocity command and its clipping ellipsoid.
- :mod:`~naogait.walk.footsteps`: footstep planner (4.3); :mod:`~naogait.walk.reach` its
  reachable region and foot-collision wedge (Fig. 4.2).
- :mod:`~naogait.walk.schedule`: phase scheduler (steps over cycles, support exchange).
- :mod:`~naogait.walk.swing`: swing-foot piecewise cubic Bezier trajectory (4.4).
- :mod:`~naogait.walk.zmp_reference`: ZMP reference at the support ankles (4.5).
- :mod:`~naogait.walk.com_mpc`: CoM preview MPC after Wieber 2006 (4.5).
- :mod:`~naogait.walk.ground`: planar poses.
- :mod:`~naogait.walk.compliance`: the servo-compliance feed-forward (soft position servos).
- :mod:`~naogait.walk.odometry`: the steps the encoders saw.

Nothing here reads a sensor of the balance feedback or imports :mod:`naogait.balance`. The
engine that runs these stages once per cycle is :class:`naogait.engine.WalkEngine`.
"""

from naogait.walk.com_mpc import CoMMpc, MpcConfig, prediction_matrices
from naogait.walk.command import CommandLimits, WalkCommand, clip_command
from naogait.walk.footsteps import Footstep, FootstepConfig, FootstepPlanner, PlanState, plan_step
from naogait.walk.ground import GroundPose
from naogait.walk.reach import FootstepLimits, is_feasible, nearest_feasible
from naogait.walk.schedule import PhaseEvent, PhaseScheduler
from naogait.walk.swing import BezierPath, SwingConfig, SwingTrajectory
from naogait.walk.zmp_reference import SupportSegment, segments_from_steps, zmp_reference

__all__ = [
    "BezierPath",
    "CoMMpc",
    "CommandLimits",
    "Footstep",
    "FootstepConfig",
    "FootstepLimits",
    "FootstepPlanner",
    "GroundPose",
    "MpcConfig",
    "PhaseEvent",
    "PhaseScheduler",
    "PlanState",
    "SupportSegment",
    "SwingConfig",
    "SwingTrajectory",
    "WalkCommand",
    "clip_command",
    "is_feasible",
    "nearest_feasible",
    "plan_step",
    "prediction_matrices",
    "segments_from_steps",
    "zmp_reference",
]
