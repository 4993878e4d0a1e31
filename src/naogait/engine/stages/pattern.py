"""Stages of the open-loop pattern (thesis chapter 4): schedule, ZMP, swing, CoM MPC, IK.

- ``schedule``: the phase scheduler (:mod:`naogait.walk.schedule`) moves to this cycle:
  applies the motion stage's footstep order (explicit footsteps, a stop after the running
  step), commits footsteps 0.5 s ahead with the footstep command, exchanges the support foot
  at the end of a step, and provides this cycle's phase (support, step, planned odometry)
  and where the committed steps end.
- ``schedule_preview``: the scheduler's second point in the cycle, after the controllers that
  act on the plan: it applies this cycle's exchange delay (step timing, thesis 5.4) and turn
  correction (heading hold) to its own steps, then previews the support timeline (real
  steps, then artificial ones, thesis 4.5). Both reach the following cycles through the
  scheduler's state, as the delay of a committed step and the turn of the next ones.
- ``zmp_reference``: the support ankles over the next N cycles (thesis 4.5).
- ``swing``: the swing sole's pose in the support-sole frame (thesis 4.4).
- ``mpc_state`` and ``com_mpc``: the CoM MPC of both world axes (thesis 4.5). The first
  provides the state the cycle starts from (the angular-momentum controller shifts it,
  thesis Fig. 5.7), the second steps from the shifted state.
- ``ik``: one warm-started leg IK iteration in the support-sole frame (thesis 3.6, 4.2); an
  unusable result holds last cycle's angles.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from naogait.engine.stage import Stage
from naogait.model.ik import IKStatus, LegIK
from naogait.model.joints import other_side
from naogait.native import kernels as _kernels
from naogait.walk.com_mpc import CoMMpc, advance_pair
from naogait.walk.footsteps import FootstepPlanner
from naogait.walk.ground import GroundPose
from naogait.walk.schedule import PhaseScheduler
from naogait.walk.swing import SwingConfig, SwingTrajectory
from naogait.walk.zmp_reference import zmp_reference

__all__ = [
    "ComMpcStage",
    "IKStage",
    "MpcStateStage",
    "SchedulePreview",
    "ScheduleStage",
    "SwingStage",
    "ZmpReferenceStage",
]


def _six(pose: GroundPose) -> list[float]:
    """A sole's ground pose as a swing pose ``(x, y, z, roll, pitch, yaw)``."""
    return [pose.x, pose.y, 0.0, 0.0, 0.0, pose.yaw]


class ScheduleStage(Stage):
    """The phase scheduler moves to this cycle (thesis 4.2, 4.5).

    The walk command is scaled by last cycle's ``speed_scale`` (the step adjustment slows
    the walk after a large adjustment; 1 otherwise). When the scale falls (a slowdown
    begins), the queued steps that have not started are planned again at the slowed command
    (``PhaseScheduler.drop_pending``; beyond the thesis, which commits the steps 0.5 s
    ahead, 4.5): otherwise the two steps after the adjusted one would keep the full speed's
    stride, and a robot pushed while walking at 0.25 m/s would step on at it (training seeds
    0-9, 1.5 N s pushes in 8 directions at 0.25 m/s: 53 of 80 survive with the queue planned
    again, 41 without; ``docs/balance-design.md`` section 20). Explicit footsteps and a
    closing step are never planned again: they are the order, not the command's.

    First the footstep order of the cycle, if any: new explicit footsteps or a stop drop the
    queued steps that have not started (``PhaseScheduler.drop_pending``); explicit steps
    wait while walking is held for the calibration.

    Provides the support exchange (``exchanged``, ``step_started``), the support foot and
    its world pose, the other foot's pose, the running step (``None`` standing) and the
    queued one after it (``next_step``, ``None`` if none) with the running step's start and
    (delays so far included) end tick, whether a step runs or is queued, the
    step's phase, the planned odometry at this tick (with the heading correction's share
    of its yaw, ``turn_added``) and the committed steps' summary (``committed_plan``).

    Args:
        planner: The footstep planner (its command is the footstep command).
        scheduler: The phase scheduler.
    """

    name = "schedule"
    requires = ("tick", "footstep_command", "footstep_order", "walk_held")
    uses = ("speed_scale",)
    provides = ("exchanged", "step_started", "support_side", "support_pose", "swing_foot",
                "step", "next_step", "step_start_tick", "step_end_tick", "walking",
                "step_phase", "odometry", "turn_added", "committed_plan")

    def __init__(self, planner: FootstepPlanner, scheduler: PhaseScheduler) -> None:
        self.planner = planner
        self.scheduler = scheduler
        self._last_scale = 1.0  # last cycle's speed_scale: a fall begins a slowdown

    def reset(self, record: Any) -> None:
        """Standing at the planner's state (the planner is reset by the engine)."""
        sched = self.scheduler
        sched.reset()
        self._last_scale = 1.0
        record.support_side = sched.support_side
        record.support_pose = sched.feet[sched.support_side]
        record.odometry = sched.standing_odometry
        record.turn_added = sched.standing_turn_added
        record.walking = False
        record.committed_plan = sched.committed()

    def update(self, record: Any) -> None:
        """Apply the footstep order; advance to ``tick`` with the footstep command."""
        tick = record.tick
        sched = self.scheduler
        planner = self.planner
        order = record.footstep_order
        if order is not None:
            if order.kind == "clear":
                planner.clear_footsteps()
            else:
                sched.drop_pending()
                if order.kind == "footsteps":
                    planner.set_footsteps(order.plan.steps)
                else:
                    planner.close()
        planner.hold(record.walk_held)
        scale = record.speed_scale
        if (scale < self._last_scale and order is None and not planner.explicit
                and not any(step.final for step in sched.pending)):  # fmt: skip
            sched.drop_pending()  # a slowdown begins: the command's queued steps again
        self._last_scale = scale
        planner.set_command(record.footstep_command, scale)
        event = sched.advance(tick)
        side = sched.support_side
        record.exchanged = event.exchanged
        record.step_started = event.started
        record.support_side = side
        record.support_pose = sched.feet[side]
        record.swing_foot = sched.feet[other_side(side)]
        record.step = sched.current
        pending = sched.pending
        record.next_step = pending[0] if pending else None
        record.step_start_tick = sched.current_start
        record.step_end_tick = sched.current_end
        record.walking = sched.walking
        record.step_phase, record.odometry, record.turn_added = sched.progress(tick)
        record.committed_plan = sched.committed()


class SchedulePreview(Stage):
    """The scheduler applies this cycle's step delay and turn correction, then previews.

    The step adjustment moves the running ``step``'s landing point (and the plan after it);
    the delay extends it. Provides ``support_timeline``: real steps
    (running and queued), then artificial ones repeating the command in force, covering the
    MPC's horizon.

    Args:
        planner: The footstep planner.
        scheduler: The phase scheduler.
        horizon: The MPC's preview [cycles].
    """

    name = "schedule_preview"
    requires = ("step", "exchange_timing", "footstep_adjustment", "turn_correction")
    provides = ("support_timeline",)

    def __init__(self, planner: FootstepPlanner, scheduler: PhaseScheduler,
                 horizon: int) -> None:
        self.planner = planner
        self.scheduler = scheduler
        self._horizon = horizon

    def reset(self, record: Any) -> None:
        """Nothing to restart (the planner and the scheduler are reset with the schedule)."""

    def update(self, record: Any) -> None:
        """Move the running step, delay its exchange one cycle (thesis 5.4), if asked.

        Then set the turn correction.
        """
        adjustment = record.footstep_adjustment
        if adjustment is not None and adjustment.changed:
            self.scheduler.adjust_current(adjustment.target)
        timing = record.exchange_timing
        if timing is not None and timing.delay:
            self.scheduler.delay_exchange()
        if record.turn_correction != self.planner.turn_correction:
            self.planner.set_turn_correction(record.turn_correction)
        record.support_timeline = self.scheduler.timeline(self._horizon)


class ZmpReferenceStage(Stage):
    """The ZMP reference of cycles ``tick .. tick + N - 1``, (2, N) world frame [m].

    The timeline is sampled once for ``2 N`` cycles when it changes (the scheduler hands out
    the same timeline object until its steps, their timing or the command change); the
    following cycles are read-only views into those samples, ``tick`` cycles further on.
    A view's values never change (a new timeline gets a new buffer).

    Args:
        horizon: N [cycles].
    """

    name = "zmp_reference"
    requires = ("tick", "support_timeline")
    provides = ("zmp_reference",)

    def __init__(self, horizon: int) -> None:
        self._horizon = horizon
        self._span = 2 * horizon  # cycles sampled per buffer

    def reset(self, record: Any) -> None:
        """No samples."""
        self._timeline: object = None
        self._first_tick = 0
        self._samples = np.empty((2, 0))

    def update(self, record: Any) -> None:
        """Sample the support timeline at the ankles (thesis 4.5)."""
        tick, timeline = record.tick, record.support_timeline
        offset = tick - self._first_tick
        if (timeline is not self._timeline or offset < 0
                or offset + self._horizon > self._span):  # fmt: skip
            self._samples = zmp_reference(timeline, tick, self._span)
            self._samples.setflags(write=False)
            self._timeline, self._first_tick, offset = timeline, tick, 0
        record.zmp_reference = self._samples[:, offset:offset + self._horizon]


class SwingStage(Stage):
    """The swing sole's pose in the support-sole frame, 4x4 (thesis 4.4).

    A step's trajectory is built when it starts (lift-off to landing pose, in the support
    frame) and retargets, from its current position and velocity, when the step adjustment
    moves the landing point; standing, the other sole is where the schedule
    has it (one read-only matrix while the feet stay).

    The next step's trajectory is built ahead, in the running step's first cycle at phase
    :data:`PREPARE_PHASE` or later: its support sole is the running step's landing pose, and
    the schedule's queued step gives its start, target and duration. At the exchange it is
    used if the step that starts and its support pose are the very objects it was built
    from (immutable: the same floats, so the same trajectory), and built again otherwise (a
    queue replanned, a landing point moved later). The exchange's cycle, the dearest of the
    gait, so no longer builds the curve.

    Args:
        period: Control period [s].
        config: The swing trajectory's tunables.
    """

    name = "swing"
    requires = ("tick", "step", "next_step", "step_started", "step_start_tick", "step_phase",
                "support_pose", "swing_foot", "footstep_adjustment")
    provides = ("swing_in_support",)

    #: Phase of the running step from which the next step's trajectory is built [-]: after
    #: the step adjustment's window (it moves the landing point, the next step's support,
    #: until 60 % of the step) and well before the exchange.
    PREPARE_PHASE = 0.75

    def __init__(self, period: float, config: SwingConfig) -> None:
        self._period = period
        self._config = config

    def reset(self, record: Any) -> None:
        """No trajectory."""
        self._swing: SwingTrajectory | None = None
        self._next: tuple[Any, GroundPose, SwingTrajectory] | None = None
        self._standing_feet: tuple[GroundPose, GroundPose] | None = None
        self._standing = np.eye(4)
        self._pose = np.empty((4, 4))  # the running step's swing pose, written each cycle

    def _trajectory(self, step: Any, support: GroundPose) -> SwingTrajectory:
        """The trajectory of ``step`` from lift-off, in the frame of ``support``."""
        return SwingTrajectory(_six(support.relative(step.start)),
                               _six(support.relative(step.target)),
                               step.duration_ticks * self._period, self._config)

    def update(self, record: Any) -> None:
        """The trajectory's pose at the time since lift-off, or the standing foot's."""
        step, support = record.step, record.support_pose
        if record.step_started and step is not None:
            ready = self._next
            if ready is not None and ready[0] is step and ready[1] is support:
                self._swing = ready[2]
            else:
                self._swing = self._trajectory(step, support)
            self._next = None
        if step is not None and self._swing is not None:
            t = (record.tick - record.step_start_tick) * self._period
            adjustment = record.footstep_adjustment
            if adjustment is not None and adjustment.changed:
                self._swing.retarget(t, _six(support.relative(adjustment.target)))
            # written into the stage's matrix (read in this cycle; the telemetry copies it)
            record.swing_in_support = self._swing.pose_matrix_into(t, self._pose)
            following = record.next_step
            if (following is not None and record.step_phase >= self.PREPARE_PHASE
                    and (self._next is None or self._next[0] is not following
                         or self._next[1] is not step.target)):  # fmt: skip
                self._next = (following, step.target, self._trajectory(following, step.target))
        else:
            swing_foot, last = record.swing_foot, self._standing_feet
            # the standing matrix, until the schedule has a foot elsewhere (new pose objects)
            if last is None or last[0] is not support or last[1] is not swing_foot:
                standing = support.relative(swing_foot).matrix()
                standing.setflags(write=False)
                self._standing_feet, self._standing = (support, swing_foot), standing
            record.swing_in_support = self._standing


class MpcStateStage(Stage):
    """The CoM MPC's state at the start of the cycle, per world axis.

    Args:
        mpc_x: The MPC of the x axis.
        mpc_y: The MPC of the y axis.
    """

    name = "mpc_state"
    provides = ("com_state_start",)

    def __init__(self, mpc_x: CoMMpc, mpc_y: CoMMpc) -> None:
        self._mpc = (mpc_x, mpc_y)

    def reset(self, record: Any) -> None:
        """Nothing to restart (the engine sets the MPC's state)."""

    def update(self, record: Any) -> None:
        """``com_state_start = (x state, y state)``, three floats each [m, m/s, m/s^2]."""
        mpc_x, mpc_y = self._mpc
        record.com_state_start = (mpc_x.state_values, mpc_y.state_values)


class ComMpcStage(Stage):
    """One MPC cycle per world axis from the corrected state (thesis 4.5, 4.11).

    The LIPM separates the horizontal axes in any fixed frame, so the MPC runs in the world
    (odometry) frame, where its state stays continuous across support exchanges. Provides
    this cycle's state ``com_state`` (x and y, three floats each: position, velocity,
    acceleration) and the CoM in the support-sole frame ``com_in_support`` (x, y) [m].

    Args:
        mpc_x: The MPC of the x axis.
        mpc_y: The MPC of the y axis.
    """

    name = "com_mpc"
    requires = ("zmp_reference", "com_state_corrected", "support_pose")
    provides = ("com_state", "com_in_support")

    def __init__(self, mpc_x: CoMMpc, mpc_y: CoMMpc) -> None:
        self._mpc = (mpc_x, mpc_y)

    def reset(self, record: Any) -> None:
        """Nothing to restart (the engine sets the MPC's state)."""

    def update(self, record: Any) -> None:
        """State at ``tick`` from the (shifted) state at ``tick - 1``."""
        start_x, start_y = record.com_state_corrected
        # floats, also when the angular-momentum controller hands (3,) arrays
        x = tuple(start_x.tolist()) if type(start_x) is np.ndarray else tuple(start_x)
        y = tuple(start_y.tolist()) if type(start_y) is np.ndarray else tuple(start_y)
        sx, sy = advance_pair(*self._mpc, x, y, record.zmp_reference)
        record.com_state = (sx, sy)
        record.com_in_support = record.support_pose.local_point(sx[0], sy[0])


def _finite_angles(q: np.ndarray) -> bool:
    """Whether ``q . q`` is finite.

    It is finite only if every angle is (NaN and inf propagate; a finite angle too large to
    square is no angle either): one numpy call instead of two, or one compiled call
    (``naogait._kernels.finite_square_sum``) for a float64 vector.
    """
    if _kernels is not None:
        finite = _kernels.finite_square_sum(q)
        if finite is not None:
            return finite
    return math.isfinite(q.dot(q))


class IKStage(Stage):
    """One leg IK iteration: the CoM target and the swing sole in the support-sole frame.

    Provides the IK's result, whether it was unusable (``ik_held``: held status or a
    non-finite angle) and the planned angles (26,) [rad]: the result's, or last cycle's when
    held. They are the engine's reference (warm start, kinematics fallback, crouch ramp).

    Args:
        ik: The leg IK.
        stance: The walking stance (26,) [rad]: the angles before the first cycle.
        com_height: CoM height above the support sole [m].
        torso_roll_pitch: Torso roll and pitch in the support-sole frame [rad].
    """

    name = "ik"
    requires = ("support_side", "com_in_support", "swing_in_support")
    provides = ("ik_result", "ik_held", "planned_positions")
    #: The held status, read once (an enum member's lookup costs ~0.4 us in Python 3.11).
    _HELD = IKStatus.HELD_PREVIOUS

    def __init__(self, ik: LegIK, stance: np.ndarray, com_height: float,
                 torso_roll_pitch: tuple[float, float]) -> None:
        self.ik = ik
        self._stance = stance
        self._height = float(com_height)
        self._torso = (float(torso_roll_pitch[0]), float(torso_roll_pitch[1]))

    def reset(self, record: Any) -> None:
        """Start from the walking stance."""
        self.ik.reset(self._stance)
        self._positions = self._stance
        record.planned_positions = self._positions

    def update(self, record: Any) -> None:
        """Solve; hold the previous angles when the result is unusable."""
        com_x, com_y = record.com_in_support
        result = self.ik.step(record.support_side, (com_x, com_y, self._height),
                              record.swing_in_support, self._torso)  # fmt: skip
        q = result.q_vector
        held = result.status is self._HELD or not _finite_angles(q)
        if not held:
            self._positions = q
        record.ik_result = result
        record.ik_held = held
        record.planned_positions = self._positions
