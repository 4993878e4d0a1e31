"""The open-loop pattern stages' fast paths give what the plain computations give.

The ZMP reference's views into samples of the timeline, the CoM MPC on floats and the IK
stage's finiteness guard.
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from naogait.engine.stages.pattern import ComMpcStage, IKStage, SwingStage, ZmpReferenceStage
from naogait.model import NaoModel
from naogait.model.ik import IKResult, IKStatus, LegIK
from naogait.walk.com_mpc import CoMMpc
from naogait.walk.ground import GroundPose
from naogait.walk.swing import SwingConfig
from naogait.walk.zmp_reference import SupportSegment, zmp_reference


def _timeline(rng: np.random.Generator, start: int) -> list[SupportSegment]:
    ticks = start + np.cumsum(rng.integers(1, 40, 8))
    out = [SupportSegment(-(2**62), *rng.uniform(-0.2, 0.2, 2).tolist())]
    out += [SupportSegment(int(t), *rng.uniform(-0.2, 0.2, 2).tolist()) for t in ticks]
    return out


def test_zmp_reference_views_equal_the_sampled_reference() -> None:
    rng = np.random.default_rng(5)
    horizon = 100
    stage = ZmpReferenceStage(horizon)
    record = SimpleNamespace()
    stage.reset(record)
    timeline = _timeline(rng, 0)
    kept = []
    for tick in range(1, 400):
        if tick % 37 == 0:  # a new timeline (new steps)
            timeline = _timeline(rng, tick - 30)
        record.tick, record.support_timeline = tick, timeline
        stage.update(record)
        ref = record.zmp_reference
        np.testing.assert_array_equal(ref, zmp_reference(timeline, tick, horizon))
        assert ref.shape == (2, horizon) and not ref.flags.writeable
        with pytest.raises(ValueError):
            ref[0, 0] = 1.0
        kept.append((ref, ref.copy()))
    for ref, copy in kept:  # a view's values never change
        np.testing.assert_array_equal(ref, copy)


def test_com_mpc_stage_equals_com_mpc_step() -> None:
    rng = np.random.default_rng(2)
    stage_x, stage_y, ref_x, ref_y = CoMMpc(), CoMMpc(), CoMMpc(), CoMMpc()
    stage = ComMpcStage(stage_x, stage_y)
    record = SimpleNamespace(support_pose=GroundPose(0.1, -0.05, 0.3))
    for k in range(50):
        zmp = rng.uniform(-0.1, 0.1, (2, 100))
        start_x, start_y = rng.uniform(-0.1, 0.1, 3), rng.uniform(-0.1, 0.1, 3)
        # the angular-momentum controller hands arrays, the MPC's own state tuples
        record.com_state_corrected = ((start_x, start_y) if k % 2
                                      else (tuple(start_x.tolist()), tuple(start_y.tolist())))
        record.zmp_reference = zmp
        stage.update(record)
        sx, sy = record.com_state
        np.testing.assert_array_equal(sx, ref_x.step(start_x, zmp[0]))
        np.testing.assert_array_equal(sy, ref_y.step(start_y, zmp[1]))
        assert stage_x.jerk == ref_x.jerk and stage_y.jerk == ref_y.jerk
        assert record.com_in_support == record.support_pose.local_point(float(sx[0]),
                                                                        float(sy[0]))


class _FixedIK:
    """Returns a result with the given angles (the IK stage's guard is what is tested)."""

    def __init__(self, q: np.ndarray, status: IKStatus = IKStatus.OK) -> None:
        self.q, self.status = q, status

    def reset(self, q: np.ndarray) -> None:
        pass

    def step(self, *args: object) -> IKResult:
        return IKResult(self.q, self.status, (), "left", 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
                        1, "", (0.0,) * 15)


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf, 1e200])
def test_ik_stage_holds_the_previous_angles_on_a_non_finite_angle(bad: float) -> None:
    stance = np.linspace(-0.5, 0.5, 26)
    q = np.full(26, 0.1)
    ik = _FixedIK(q)
    stage = IKStage(ik, stance, 0.26, (0.0, 0.0))  # type: ignore[arg-type]
    record = SimpleNamespace(support_side="left", com_in_support=(0.0, -0.05),
                             swing_in_support=np.eye(4))
    stage.reset(record)
    stage.update(record)
    assert not record.ik_held and record.planned_positions is q
    ik.q = q.copy()
    ik.q[7] = bad
    stage.update(record)
    assert record.ik_held and record.planned_positions is q  # last cycle's angles
    ik.q, ik.status = np.full(26, 0.2), IKStatus.HELD_PREVIOUS
    stage.update(record)
    assert record.ik_held and record.planned_positions is q


def test_the_guards_compiled_check_is_numpys(monkeypatch) -> None:
    """``_finite_angles``: the compiled sum of squares and numpy's ``q . q`` agree."""
    from naogait.engine.stages import pattern

    rng = np.random.default_rng(4)
    vectors = [rng.normal(0.0, 1.0, 26) for _ in range(50)]
    for value in (np.nan, np.inf, -np.inf, 1.4e154, 1e150, -0.0):
        for index in (0, 13, 25):
            q = rng.normal(0.0, 1.0, 26)
            q[index] = value
            vectors.append(q)
    vectors += [np.full(26, 3e153), np.zeros(0), np.arange(26.0)[::2]]
    compiled = [pattern._finite_angles(q) for q in vectors]
    monkeypatch.setattr(pattern, "_kernels", None)
    with np.errstate(over="ignore", invalid="ignore"):
        assert compiled == [pattern._finite_angles(q) for q in vectors]
    assert compiled.count(False) == 9 + 3 + 1  # NaN, inf, -inf, 1.4e154; all at 3e153


def test_ik_stage_matches_leg_ik_with_array_targets() -> None:
    model = NaoModel.default()
    fast, plain = LegIK(model), LegIK(model)
    stance = fast.q_vector
    stage = IKStage(fast, stance, 0.26, (0.01, -0.02))
    record = SimpleNamespace(support_side="left")
    stage.reset(record)
    plain.reset(stance)
    rng = np.random.default_rng(1)
    for _ in range(30):
        com = rng.uniform(-0.02, 0.02, 2) + np.array([0.0, -0.05])
        swing = np.eye(4)
        swing[:3, 3] = rng.uniform(-0.02, 0.02, 3) + np.array([0.0, -0.1, 0.01])
        record.com_in_support, record.swing_in_support = tuple(com.tolist()), swing
        stage.update(record)
        expected = plain.step("left", np.array([com[0], com[1], 0.26]), swing,
                              np.array([0.01, -0.02]))
        result = record.ik_result
        np.testing.assert_array_equal(result.q_vector, expected.q_vector)
        assert repr(result) == repr(expected)  # every field, bit for bit (repr of floats)


def test_swing_stage_standing_matrix_follows_the_feet() -> None:
    stage = SwingStage(0.01, SwingConfig())
    record = SimpleNamespace(tick=1, step=None, next_step=None, step_started=False,
                             step_start_tick=0, step_phase=0.0, footstep_adjustment=None)
    stage.reset(record)
    support, other = GroundPose(0.1, 0.05, 0.2), GroundPose(0.12, -0.05, 0.25)
    for k in range(3):
        if k == 2:
            other = GroundPose(0.13, -0.06, 0.3)
        record.support_pose, record.swing_foot = support, other
        stage.update(record)
        np.testing.assert_array_equal(record.swing_in_support,
                                      support.relative(other).matrix())
        assert not record.swing_in_support.flags.writeable


def test_the_next_swing_built_ahead_is_the_swing_built_at_the_exchange() -> None:
    """A pushed walk with step adjustments: at every step start the swing in use (built
    ahead or not) gives the poses of one built there from the step and its support."""
    from naogait.engine import WalkEngine
    from naogait.sim import Push, Simulation, walk_config_for
    from naogait.walk.swing import SwingTrajectory

    model = NaoModel.default()
    engine = WalkEngine(model, walk_config_for("thesis"))
    stage = engine._graph.stage("swing")
    update = stage.update
    used = {"ahead": 0, "built": 0}

    def checked(record) -> None:
        starting = record.step_started and record.step is not None
        ready = stage._next
        ahead = (starting and ready is not None and ready[0] is record.step
                 and ready[1] is record.support_pose)  # fmt: skip
        update(record)
        if starting:
            used["ahead" if ahead else "built"] += 1
            step, support = record.step, record.support_pose
            start, target = support.relative(step.start), support.relative(step.target)
            fresh = SwingTrajectory((start.x, start.y, 0.0, 0.0, 0.0, start.yaw),
                                    (target.x, target.y, 0.0, 0.0, 0.0, target.yaw),
                                    step.duration_ticks * engine.period, stage._config)
            adjustment = record.footstep_adjustment
            if adjustment is not None and adjustment.changed:  # retargeted in its first cycle
                moved = support.relative(adjustment.target)
                fresh.retarget(0.0, (moved.x, moved.y, 0.0, 0.0, 0.0, moved.yaw))
            for t in np.linspace(0.0, step.duration_ticks * engine.period, 7):
                assert stage._swing.pose_values(t) == fresh.pose_values(t)

    engine._updates = tuple(checked if u == update else u for u in engine._updates)
    sim = Simulation(model, preset="thesis", seed=2, period=engine.period)
    sim.run(engine, 8.0, command=(0.1, 0.0, 0.1),
            disturbances=[Push(4.0, impulse=1.2, direction="backward")])  # fmt: skip
    assert used["ahead"] > 15 and used["built"] >= 1  # the first step is built at its start


def _schedule_stage(footsteps=None):
    """A ScheduleStage walking the command 0.2 m/s forward (or ``footsteps``)."""
    from naogait.engine.stages.pattern import ScheduleStage
    from naogait.walk import FootstepConfig, FootstepLimits, FootstepPlanner, PhaseScheduler
    from naogait.walk.command import WalkCommand

    config = FootstepConfig()
    limits = FootstepLimits.from_model(NaoModel.default(), config.reach_fraction,
                                       config.collision_clearance)  # fmt: skip
    planner = FootstepPlanner(limits, config, 0.01)
    scheduler = PhaseScheduler(planner, 50)
    stage = ScheduleStage(planner, scheduler)
    record = SimpleNamespace(tick=0, footstep_command=WalkCommand(0.2, 0.0, 0.0),
                             footstep_order=None, walk_held=False, speed_scale=1.0)
    stage.reset(record)
    if footsteps is not None:
        from naogait.walk.footstep_requests import clip_footsteps

        planner.set_footsteps(clip_footsteps(footsteps, limits, config, 0.01).steps)
    return stage, record, planner, scheduler


def _run(stage, record, ticks, scale) -> None:
    for _ in range(ticks):
        record.speed_scale = scale
        stage.update(record)
        record.tick += 1


def test_a_slowdown_plans_the_queued_steps_again_at_the_slowed_command() -> None:
    # The step adjustment's slowdown (speed_scale) reaches the steps queued at full speed:
    # they are planned again from the running step, as a planner restarted there with the
    # slowed command plans them; the running step is not touched.
    from naogait.walk import FootstepPlanner
    from naogait.walk.command import WalkCommand
    from naogait.walk.footsteps import PlanState

    stage, record, planner, scheduler = _schedule_stage()
    _run(stage, record, 310, 1.0)  # mid-step (the steps are 25 cycles)
    full = list(scheduler.pending)
    running = scheduler.current
    assert running is not None and len(full) >= 1
    feet = dict(scheduler.feet)
    _run(stage, record, 1, 0.3)
    assert scheduler.current is running
    slowed = list(scheduler.pending)
    reference = FootstepPlanner(planner.limits, planner.config, 0.01)
    reference.restart_from(PlanState.after(running, feet["left"], feet["right"]))
    reference.set_command(WalkCommand(0.06, 0.0, 0.0))
    want = [reference.plan_real() for _ in slowed]
    assert [s.target for s in slowed] == [s.target for s in want]
    for before, after in zip(full, slowed, strict=False):
        assert after.stride[0] < before.stride[0]
    # the scale recovering (or staying) plans nothing again
    kept = list(scheduler.pending)
    _run(stage, record, 1, 0.31)
    assert list(scheduler.pending)[: len(kept)] == kept


def test_a_slowdown_keeps_explicit_footsteps() -> None:
    # Explicit footsteps and the closing step are an order: a slowdown does not plan them
    # again (the planner has consumed them), every one is walked.
    steps = [("left", 0.04, 0.1), ("right", 0.04, -0.1), ("left", 0.04, 0.1),
             ("right", 0.04, -0.1)]
    stage, record, _, scheduler = _schedule_stage(steps)
    record.footstep_command = None  # stand after them
    walked = []
    for tick in range(400):
        scale = 0.3 if tick % 40 == 0 and tick > 0 else 1.0
        current = scheduler.current
        _run(stage, record, 1, scale)
        if scheduler.current is not current and scheduler.current is not None:
            walked.append(scheduler.current)
    assert [s.swing_side for s in walked] == ["left", "right", "left", "right", "left"]
    assert walked[-1].final and not any(s.final for s in walked[:-1])
