"""The ``motion`` stage: what the engine was asked to do, as this cycle's walk command.

The engine's input ``request`` is the last :class:`MotionRequest` made through its API (a
new object per call):

- ``velocity`` (``WalkEngine.command``): the command, every cycle;
- ``stand`` (``WalkEngine.stand``): no command; the strides ramp down and the feet close;
- ``walk_to`` (``WalkEngine.walk_to``): the path controller's command of the cycle
  (:mod:`naogait.walk.path`), from last cycle's odometry and committed steps;
- ``footsteps`` (``WalkEngine.set_footsteps``) and ``stop`` (``WalkEngine.stop``): no
  command, and on the request's first cycle an order to the schedule
  (:class:`FootstepOrder`): drop the queued steps that have not started, then walk the
  explicit footsteps and close the feet, or close the feet at once.

A new request cancels a walk to a pose that is still under way, as a fall does. Any new
request other than footsteps clears the explicit footsteps not yet committed. Provides
``command`` (the walk command: a :class:`~naogait.walk.command.WalkCommand` or ``None``),
``footstep_order`` (``None`` on the other cycles) and ``path_progress`` (the last walk to a
pose, ``None`` before the first).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from naogait.balance.supervisor import LoopMode
from naogait.engine.stage import Stage
from naogait.walk.command import WalkCommand
from naogait.walk.footstep_requests import FootstepPlan
from naogait.walk.ground import GroundPose
from naogait.walk.path import OdometryView, PathController

__all__ = ["REQUEST_KINDS", "FootstepOrder", "MotionRequest", "MotionStage"]

_new_pose = tuple.__new__
# the loop modes read every cycle, looked up once (an enum member's lookup costs ~0.1 us)
_CLOSED, _FALLEN = LoopMode.CLOSED_LOOP, LoopMode.FALLEN

#: The kinds of :class:`MotionRequest`.
REQUEST_KINDS = ("velocity", "stand", "walk_to", "footsteps", "stop")


@dataclass(frozen=True, eq=False)
class MotionRequest:
    """One request of the engine's API (compared by identity: each call makes a new one).

    Attributes:
        kind: One of :data:`REQUEST_KINDS`.
        command: The clipped velocity (``velocity``).
        target: The pose to walk to, in the frame of the robot's pose at the request
            (``walk_to``) [m, m, rad].
        plan: The clipped footsteps (``footsteps``).
    """

    kind: str
    command: WalkCommand | None = None
    target: GroundPose | None = None
    plan: FootstepPlan | None = None


@dataclass(frozen=True)
class FootstepOrder:
    """What the schedule does with its queued steps this cycle.

    Attributes:
        kind: ``"footsteps"`` (drop the queued steps, then walk ``plan`` and close the
            feet), ``"stop"`` (drop the queued steps, close the feet after the running
            step) or ``"clear"`` (forget the explicit footsteps not committed yet).
        plan: The footsteps of ``"footsteps"``.
    """

    kind: str
    plan: FootstepPlan | None = None


class MotionStage(Stage):
    """The walk command of this cycle from the engine's request (module docstring).

    Args:
        path: The path controller.
        period: Control period [s].
    """

    name = "motion"
    requires = ("tick", "request", "sensing")
    uses = ("loop_mode", "odometry", "turn_added", "measured_odometry", "committed_plan",
            "walking")
    provides = ("command", "footstep_order", "path_progress")

    def __init__(self, path: PathController, period: float) -> None:
        self.path = path
        self._period = period

    def reset(self, record: Any) -> None:
        """No request seen, no target."""
        self.path.reset()
        self._request: MotionRequest | None = None
        self._measured: tuple[object, GroundPose | None] = (None, None)
        record.path_progress = None

    def _measured_pose(self, pose: np.ndarray) -> GroundPose:
        """The measured odometry ``(x, y, yaw)`` as a pose, kept while the array is the same.

        The encoder odometry hands out one read-only array while its pose is unchanged
        (between support exchanges); a pose is built (without the generated ``__new__``)
        for a new array. A writeable array is never kept (its values could change).
        """
        last, measured = self._measured
        if pose is last:
            return measured  # type: ignore[return-value]
        measured = _new_pose(GroundPose, pose.tolist())
        self._measured = (None, None) if pose.flags.writeable else (pose, measured)
        return measured

    def update(self, record: Any) -> None:
        """Apply a new request once; the command every cycle.

        The path controller's view of the odometry is built only on the cycles that read
        it: a new request, or a walk to a pose under way.
        """
        request = record.request
        committed = record.committed_plan
        measured = self._measured_pose(record.measured_odometry) if record.sensing else None
        closed_loop = record.loop_mode is _CLOSED  # LoopMode.closed
        path = self.path
        path.observe_poses(committed.anchor, measured, closed_loop)
        new_request = request is not self._request
        if not (new_request or path.active):
            record.command = request.command if request.kind == "velocity" else None
            record.footstep_order = None
            record.path_progress = path.progress
            return
        view = OdometryView(plan=record.odometry, plan_turn=record.turn_added,
                            committed=committed, measured=measured, closed_loop=closed_loop,
                            walking=record.walking)  # fmt: skip
        time = record.tick * self._period
        order = None
        if new_request:
            self._request = request
            path.cancel(f"a new {request.kind} request", view, time)
            if request.kind == "walk_to":
                path.start(request.target, view, time)
            if request.kind == "footsteps":
                order = FootstepOrder("footsteps", request.plan)
            elif request.kind == "stop":
                order = FootstepOrder("stop")
            else:
                order = FootstepOrder("clear")
        if record.loop_mode is _FALLEN:
            path.cancel("the robot fell", view, time)
        if request.kind == "velocity":
            command = request.command
        elif request.kind == "walk_to":
            command = path.step(view, time)
        else:
            command = None
        record.command = command
        record.footstep_order = order
        record.path_progress = path.progress
