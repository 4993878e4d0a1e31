"""Trial kinds' helpers on synthetic logs (no physics), and the trial dispatcher's checks."""

from __future__ import annotations

import math

import numpy as np
import pytest

from naogait.errors import InvalidInput
from naogait.experiments.rig import Probe
from naogait.experiments.spec import TrialSpec
from naogait.experiments.trials import _progress, run


def straight_log(heading, distance, yaw_change=0.0, n=201, duration=10.0):
    t = np.linspace(0.0, duration, n)
    s = np.linspace(0.0, 1.0, n)
    pos = np.zeros((n, 3))
    pos[:, 0] = 0.3 + distance * s * math.cos(heading)
    pos[:, 1] = -0.2 + distance * s * math.sin(heading)
    rpy = np.zeros((n, 3))
    rpy[:, 2] = heading + yaw_change * s
    return t, {"torso_pos": pos, "torso_rpy": rpy}


def probe_with(odometry):
    probe = Probe(engine=None)
    probe.odometry = list(odometry)
    return probe


def test_progress_against_the_planned_odometry():
    # The torso covers 1.0 m along a 30 degree heading; the plan said 1.25 m: 80 %.
    heading = math.radians(30.0)
    t, log = straight_log(heading, 1.0)
    s = np.linspace(0.0, 1.0, t.size)[:, None]
    odo = np.column_stack([1.25 * np.cos(heading) * s[:, 0], 1.25 * np.sin(heading) * s[:, 0],
                           np.full(t.size, heading)])  # fmt: skip
    out = _progress(t, log, probe_with(odo), 0.0, (0.125, 0.0, 0.0))
    assert out["progress"] == pytest.approx(0.8, abs=1e-9)
    np.testing.assert_allclose(out["achieved"], [1.0, 0.0, 0.0], atol=1e-9)


def test_progress_without_telemetry_uses_the_command_and_sideways_axis():
    # No odometry: the command times the elapsed time (from the lead-in) is the plan.
    heading = math.radians(-45.0)
    t, log = straight_log(heading + math.pi / 2.0, 0.45)  # moves to the robot's left
    log["torso_rpy"][:, 2] = heading
    nan_odo = np.full((t.size, 3), np.nan)
    out = _progress(t, log, probe_with(nan_odo), 1.0, (0.0, 0.05, 0.0))
    # 0.45 m covered over the whole log, 0.05 m/s x 9 s = 0.45 m asked after the lead-in;
    # the displacement is measured from the lead-in (90 % of it remains).
    assert out["progress"] == pytest.approx(0.9, abs=0.01)


def test_progress_of_a_turn_and_of_a_zero_command():
    t, log = straight_log(0.0, 0.0, yaw_change=math.pi)
    out = _progress(t, log, probe_with(np.full((t.size, 3), np.nan)), 0.0,
                    (0.0, 0.0, math.pi / 10.0))  # fmt: skip
    assert out["progress"] == pytest.approx(1.0, abs=1e-6)
    out = _progress(t, log, probe_with(np.full((t.size, 3), np.nan)), 0.0, (0.0, 0.0, 0.0))
    assert out["progress"] == 1.0  # nothing asked: nothing to fall short of


def test_run_rejects_unknown_kinds_and_missing_parameters():
    with pytest.raises(InvalidInput, match="trial kind must be one of"):
        run(TrialSpec.make("6.2", "jump", 0, "am"))
    with pytest.raises(InvalidInput, match="missing parameter 'vx'"):
        run(TrialSpec.make("6.2", "walk", 0, "am", duration=1.0))
    with pytest.raises(InvalidInput, match="mode must be standing, on_spot, forward or "):
        run(TrialSpec.make("map", "push", 0, "am", mode="running", impulse=1.0,
                           direction=0.0, push_time=1.0, duration=2.0))  # fmt: skip


def push_spec(impulse: float, direction: float, controller: str = "am_timing_step",
              **extra) -> TrialSpec:  # fmt: skip
    return TrialSpec.make("map", "push", 0, controller, mode="forward", vx=0.1,
                          impulse=impulse, direction=direction, push_time=2.5, duration=4.0,
                          **extra)  # fmt: skip


def push_from_the_start(spec: TrialSpec) -> dict:
    """The push trial run from t = 0, without a lead-in (the reference)."""
    from naogait.experiments.rig import DEFAULT_TRIAL, base_result, setup, simulate
    from naogait.sim import Push

    impulse = spec.param("impulse")
    pushes = [Push(2.5, impulse, spec.param("direction"))] if impulse > 0 else []
    sim, engine, applied = setup(spec, DEFAULT_TRIAL)
    command = [(0.0, None), (DEFAULT_TRIAL.lead_in, (0.1, 0.0, 0.0))]
    result, probe, video, verr = simulate(sim, engine, spec, DEFAULT_TRIAL, 4.0, command, pushes)
    return base_result(result, applied, probe, video, verr)


def test_push_trials_share_their_lead_in_and_match_runs_from_the_start() -> None:
    from naogait.experiments import rig

    rig._lead_ins.clear()
    specs = [push_spec(0.0, 0.0), push_spec(0.5, math.pi / 2), push_spec(5.0, 0.0)]
    results = [run(s) for s in specs]
    assert len(rig._lead_ins) == 1  # one lead-in served the three
    for spec, result in zip(specs, results, strict=True):
        reference = push_from_the_start(spec)
        for key, value in reference.items():
            assert result[key] == value, (spec.label, key)
    assert [r["fell"] for r in results] == [False, False, True]  # both outcomes compared
    # another configuration is another lead-in; the first is still there
    run(push_spec(1.0, 0.0, controller="am"))
    assert len(rig._lead_ins) == 2
