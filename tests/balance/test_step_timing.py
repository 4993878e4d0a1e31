"""Step-timing controller (thesis 5.4) against a numerically integrated LIPM."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from naogait.balance import (
    DelayReason,
    OrbitStatus,
    StepTimingConfig,
    StepTimingController,
    nominal_target_energy,
    predict_exchange,
)
from naogait.balance.lipm import (
    apex_exchange_time,
    apex_phase,
    crossing_position,
    lipm_state,
    orbital_energy,
    pendulum_rate,
    time_to_reach,
)
from naogait.errors import InvalidInput
from naogait.model import NaoModel

G = 9.81
Z = 0.26
K = math.sqrt(G / Z)
T = 0.01
MODEL = NaoModel.default()
EDGE = MODEL.foot.outer_y  # ankle -> outer sole edge [m]
W = 0.10  # ankle-to-ankle stance [m]
TS = 0.25  # step duration [s]
S = W + 2 * EDGE  # outer edge to outer edge [m]
ET = nominal_target_energy(TS, W, EDGE, Z)


def lipm_rhs(_t, s):
    return [s[1], K * K * s[0]]


def energy_next(s):
    return 0.5 * (s[1] ** 2 - K * K * (s[0] - S) ** 2)


def simulated_exchange_time(u, ud, target=ET, horizon=2.0):
    """First upward crossing of E_sw = E_t by the integrated LIPM (base at u = 0)."""

    def event(_t, s):
        return energy_next(s) - target

    event.terminal = True
    event.direction = 1.0
    sol = solve_ivp(lipm_rhs, (0.0, horizon), [u, ud], events=event, rtol=1e-11, atol=1e-13)
    return float(sol.t_events[0][0]) if len(sol.t_events[0]) else None


# ---------------------------------------------------------------------- pendulum formulas
def test_closed_form_and_energy_match_integration():
    for u, ud in [(0.09, -0.2), (0.05, 0.1), (0.02, 0.3)]:
        sol = solve_ivp(lipm_rhs, (0.0, 0.3), [u, ud], dense_output=True, rtol=1e-11,
                        atol=1e-13)
        for t in (0.05, 0.17, 0.3):
            np.testing.assert_allclose(lipm_state(u, ud, K, t), sol.sol(t), rtol=1e-8)
            y = sol.sol(t)
            assert orbital_energy(*y, K) == pytest.approx(orbital_energy(u, ud, K), abs=1e-9)
    phase = apex_phase(0.09, -0.2, K)
    t_n, apex = phase
    # Integrating -t_n from the state reaches the apex: zero velocity at u = apex.
    np.testing.assert_allclose(lipm_state(0.09, -0.2, K, -t_n), [apex, 0.0], atol=1e-12)
    assert apex_phase(0.01, 0.5, K) is None and apex_phase(-0.01, 0.0, K) is None


def test_nominal_target_energy_is_met_by_the_periodic_gait_at_its_exchange():
    """Integrate the undisturbed orbit about the ankle (the MPC's ZMP) from its apex over
    half a step; the state there, seen from the outer sole edges, has energy E_t."""
    apex = (W / 2) / math.cosh(K * TS / 2)  # periodic orbit: exchange at the midpoint
    sol = solve_ivp(lipm_rhs, (0.0, TS / 2), [apex, 0.0], rtol=1e-11, atol=1e-13)
    ankle_u, ud = sol.y[:, -1]
    assert ankle_u == pytest.approx(W / 2, abs=1e-9)
    assert energy_next((EDGE + ankle_u, ud)) == pytest.approx(ET, abs=1e-9)
    # And the mirrored state under the next ankle starts the next identical step.
    sol2 = solve_ivp(lipm_rhs, (0.0, TS), [-W / 2, ud], rtol=1e-11, atol=1e-13)
    np.testing.assert_allclose(sol2.y[:, -1], [-W / 2, -ud], atol=1e-8)


@pytest.mark.parametrize("seed", range(4))
def test_predicted_exchange_equals_simulated_instant_on_orbit(seed):
    rng = np.random.default_rng(seed)
    checked = 0
    while checked < 25:
        u = rng.uniform(0.06, 0.12)
        ud = rng.uniform(-0.9, 0.9) * K * u
        if energy_next((u, ud)) >= ET and ud > 0:  # past the target already
            continue
        pred = predict_exchange(u, ud, S, ET, K, horizon=5.0)
        sim = simulated_exchange_time(u, ud)
        if sim is None:
            assert pred.status is OrbitStatus.TARGET_BELOW_ORBIT or pred.remaining > 1.9
            continue
        assert pred.status is OrbitStatus.ON_ORBIT
        assert pred.remaining == pytest.approx(sim, abs=1e-7)
        checked += 1


def test_predicted_exchange_equals_simulated_instant_without_apex():
    for u, ud in [(0.01, 0.2), (0.03, 0.25), (0.002, 0.1)]:
        assert ud >= K * u
        pred = predict_exchange(u, ud, S, ET, K, horizon=5.0)
        assert pred.status is OrbitStatus.NO_APEX_INWARD
        assert pred.remaining == pytest.approx(simulated_exchange_time(u, ud), abs=1e-7)


def test_apex_free_form_agrees_with_thesis_formulas():
    rng = np.random.default_rng(11)
    for _ in range(200):
        u = rng.uniform(0.03, 0.15)
        ud = rng.uniform(-0.95, 0.95) * K * u
        t_n, apex = apex_phase(u, ud, K)
        t_s = apex_exchange_time(apex, K, S, ET)
        target = crossing_position(u, ud, K, S, ET)
        t = time_to_reach(u, ud, K, target)
        if t_s is None:
            assert t is None
        else:
            assert t == pytest.approx(t_s - t_n, abs=1e-9)


# ---------------------------------------------------------------------- delay rule in a walk
#: The thesis' progress threshold (5.4, 45 %): the rule as published, on an exact LIPM walk
#: (the engine's default, 30 %, was chosen for the identified robot's gait).
THESIS_TIMING = StepTimingConfig(min_progress=0.45)


def walk(push: float = 0.0, push_time: float = 1.03, control: bool = True,
         duration: float = 2.5):
    """Walking on the spot: LIPM about the support ankle (the MPC's ZMP), ankles 0.10 m
    apart, 250 ms steps whose exchange the controller may delay. ``push`` is a lateral
    velocity impulse [m/s] (+y) at ``push_time``. Exact LIPM flow between cycles."""
    ctrl = StepTimingController(MODEL, T, THESIS_TIMING, step_duration=TS)
    ankle = {"left": W / 2, "right": -W / 2}
    support, y = "left", 0.0
    vy = (W / 2) * K * math.tanh(K * TS / 2)  # periodic exchange state, heading left
    t, exchange_at, step_start = 0.0, TS, 0.0
    steps, decisions = [], []
    while t < duration - 1e-9:
        other = "right" if support == "left" else "left"
        d = ctrl.step(y - ankle[support], vy, support, ankle[other] - ankle[support],
                      exchange_at - t)
        decisions.append((t, d))
        if control and d.delay:
            exchange_at += d.delay_time
        if exchange_at - t < T / 2:
            inward = -1.0 if support == "left" else 1.0
            u = inward * (y - ankle[support]) + EDGE
            steps.append((t - step_start, energy_next((u, inward * vy)) - ET))
            support, step_start, exchange_at = other, t, t + TS
        if abs(t - push_time) < T / 2:
            vy += push
        p = ankle[support]
        c, s = math.cosh(K * T), math.sinh(K * T)
        y, vy = p + (y - p) * c + vy / K * s, (y - p) * K * s + vy * c
        t += T
        if abs(y) > 0.3:
            break
    return steps, decisions


def test_undisturbed_walk_is_never_delayed():
    steps, decisions = walk()
    assert len(steps) >= 9
    assert not any(d.delay for _, d in decisions)
    assert all(abs(dur - TS) < 1e-9 for dur, _ in steps)
    assert all(abs(err) < 1e-6 for _, err in steps)
    # The outer-edge prediction is never later than the schedule on the nominal orbit.
    assert max(d.predicted_remaining - d.scheduled_remaining for _, d in decisions) < 1e-6


def test_pushed_pendulum_is_delayed_and_meets_target_energy_better():
    """An outward push (toward the support foot) makes the CoM late for the next support:
    the rule delays that exchange; no step gets shorter than scheduled."""
    ctl_steps, ctl_dec = walk(push=0.1)
    open_steps, _ = walk(push=0.1, control=False)
    pushed = 4  # the step containing t = 1.03 s (steps of 250 ms from t = 0)
    delays = [d for t, d in ctl_dec if d.delay]
    assert delays and all(d.reason is DelayReason.LATE_PREDICTION for d in delays[:1])
    assert all(d.delay_time == pytest.approx(T) for d in delays)
    assert all(dur >= TS - 1e-9 for dur, _ in ctl_steps)
    assert ctl_steps[pushed][0] > TS + 0.1
    # At the exchange the energy relative to the next support is much closer to E_t.
    assert abs(ctl_steps[pushed][1]) < 0.25 * abs(open_steps[pushed][1])
    assert all(math.isfinite(d.predicted_remaining) for _, d in ctl_dec)


def test_inward_push_never_shortens_the_step():
    steps, decisions = walk(push=-0.1)
    assert all(dur >= TS - 1e-9 for dur, _ in steps)
    # Right after the push the CoM is early: predicted exchange before the schedule, no delay.
    after = [d for t, d in decisions if 1.04 <= t < 1.1]
    assert all(not d.delay and d.predicted_remaining < d.scheduled_remaining for d in after)


def test_insufficient_progress_delays_a_due_exchange():
    ctrl = StepTimingController(MODEL, T, THESIS_TIMING, step_duration=TS)
    # Left support; CoM at 40 % of the edge-to-edge distance, moving inward slowly enough
    # to be predicted in time, exchange due within this cycle.
    u = 0.40 * S
    y = EDGE - u
    d = ctrl.step(y, -0.25, "left", -W, 0.004)
    assert d.progress == pytest.approx(0.40)
    assert d.delay and d.reason is DelayReason.INSUFFICIENT_PROGRESS
    # Due in the next cycle (an engine that advances its schedule first): also delayed.
    d = ctrl.step(y, -0.25, "left", -W, T)
    assert d.delay and d.reason is DelayReason.INSUFFICIENT_PROGRESS
    # The same state with the exchange not yet due is not delayed by this rule.
    d = ctrl.step(y, -0.25, "left", -W, 0.05)
    assert d.reason is not DelayReason.INSUFFICIENT_PROGRESS
    # Past 45 %: no delay.
    d = ctrl.step(EDGE - 0.47 * S, -0.25, "left", -W, 0.004)
    assert not d.delay
    # The engine's default threshold, 30 %: 40 % passes, 25 % is delayed.
    ctrl = StepTimingController(MODEL, T, step_duration=TS)
    assert ctrl.step(y, -0.25, "left", -W, 0.004).reason is not DelayReason.INSUFFICIENT_PROGRESS
    d = ctrl.step(EDGE - 0.25 * S, -0.6, "left", -W, 0.004)  # fast enough to be in time
    assert d.delay and d.reason is DelayReason.INSUFFICIENT_PROGRESS


def test_a_step_of_another_duration_meets_its_own_target_energy():
    """A longer step (a fast turn's) is judged by E_t of its duration (5.18), as a gait
    of that step would be; the gait's own duration is the nominal case."""
    rng = np.random.default_rng(3)
    mixed = StepTimingController(MODEL, T, step_duration=TS)  # its E_t memo across steps
    for _ in range(200):
        y, vy = rng.uniform(-0.02, 0.05), rng.uniform(-0.4, 0.3)
        remaining = rng.uniform(0.0, 0.3)
        for duration in (0.30, 0.40, 0.30):
            mixed.reset()  # a new step each time
            own = StepTimingController(MODEL, T, step_duration=duration)
            a = mixed.step(y, vy, "left", -W, remaining, step_duration=duration)
            b = own.step(y, vy, "left", -W, remaining)
            assert a == b
            assert a.target_energy == nominal_target_energy(duration, W, EDGE, Z)
        nominal = StepTimingController(MODEL, T, step_duration=TS)
        plain = StepTimingController(MODEL, T, step_duration=TS)
        assert (nominal.step(y, vy, "right", W, remaining, step_duration=TS)
                == plain.step(y, vy, "right", W, remaining))  # fmt: skip


def test_delay_limit_per_step_and_reset_on_new_step():
    config = StepTimingConfig(max_delay_per_step=0.05)
    ctrl = StepTimingController(MODEL, T, config, step_duration=TS)
    # CoM beyond the support's outer edge: the next support is never reached -> delay.
    outcomes = [ctrl.step(EDGE + 0.01, 0.0, "left", -W, 0.1) for _ in range(8)]
    assert [o.delay for o in outcomes] == [True] * 5 + [False] * 3
    assert outcomes[-1].reason is DelayReason.LIMIT_REACHED
    assert outcomes[4].step_delay == pytest.approx(0.05)
    assert ctrl.step(-EDGE - 0.01, 0.0, "right", W, 0.1).delay  # new step, new budget
    ctrl.reset()
    assert ctrl.last is None


# ---------------------------------------------------------------------- off-orbit decisions
@pytest.mark.parametrize(("y", "vy", "status", "delay"), [
    (EDGE + 0.01, 0.0, OrbitStatus.BEYOND_EDGE, True),           # outside the outer edge
    (EDGE - 0.02, 0.5, OrbitStatus.ESCAPING_OUTWARD, True),      # falling over the edge
    (EDGE - 0.01, -0.6, OrbitStatus.NO_APEX_INWARD, False),      # rushing to the next foot
    (-W / 2 - 0.03, -0.3, OrbitStatus.TARGET_BELOW_ORBIT, False),  # near the next support
])
def test_off_orbit_states_give_documented_decision(y, vy, status, delay):
    ctrl = StepTimingController(MODEL, T, step_duration=TS)
    d = ctrl.step(y, vy, "left", -W, 0.1)
    assert d.status is status
    assert d.delay is delay
    values = (d.predicted_remaining, d.energy, d.energy_next, d.target_energy, d.progress)
    assert all(math.isfinite(v) for v in values)
    assert abs(d.predicted_remaining) <= ctrl.config.prediction_horizon
    if status is OrbitStatus.TARGET_BELOW_ORBIT:
        assert d.predicted_remaining == 0.0


def test_mirror_symmetry_between_supports():
    ctrl = StepTimingController(MODEL, T, step_duration=TS)
    a = ctrl.step(-0.04, -0.1, "left", -W, 0.1)
    b = ctrl.step(0.04, 0.1, "right", W, 0.1)
    assert a.predicted_remaining == pytest.approx(b.predicted_remaining, abs=1e-12)
    assert a.energy_next == pytest.approx(b.energy_next, abs=1e-12)


def test_invalid_geometry_and_non_finite_input_give_no_delay():
    ctrl = StepTimingController(MODEL, T, step_duration=TS)
    d = ctrl.step(-0.02, -0.1, "left", +0.05, 0.1)  # next foot on the same side: crossed
    assert d.status is OrbitStatus.INVALID_GEOMETRY and not d.delay
    d = ctrl.step(math.nan, 0.0, "left", -W, 0.1)
    assert d.status is OrbitStatus.INVALID_GEOMETRY and not d.delay
    assert all(math.isfinite(v) for v in (d.predicted_remaining, d.scheduled_remaining,
                                          d.target_energy, d.energy))
    d = ctrl.step(-0.02, -0.1, "left", -W, 0.1, target_energy=math.inf)
    assert d.status is OrbitStatus.INVALID_GEOMETRY and d.target_energy == 0.0
    for duration in (math.nan, math.inf, 0.0, -0.3):  # a step of no duration: no E_t
        d = ctrl.step(-0.02, -0.1, "left", -W, 0.1, step_duration=duration)
        assert d.status is OrbitStatus.INVALID_GEOMETRY and not d.delay


@settings(max_examples=400, deadline=None)
@given(y=st.floats(-0.4, 0.4), vy=st.floats(-3.0, 3.0), next_y=st.floats(-0.3, 0.3),
       ttx=st.floats(-0.1, 1.0), support=st.sampled_from(["left", "right"]))
def test_any_finite_input_gives_finite_output_and_never_shortens(y, vy, next_y, ttx,
                                                                   support):
    ctrl = StepTimingController(MODEL, T, step_duration=TS)
    d = ctrl.step(y, vy, support, next_y, ttx)
    assert d.delay_time in (0.0, T)
    assert d.delay == (d.delay_time > 0.0)
    for v in (d.predicted_remaining, d.energy, d.energy_next, d.target_energy, d.progress,
              d.step_delay):
        assert math.isfinite(v)


def test_bad_inputs_raise():
    with pytest.raises(InvalidInput, match="support"):
        StepTimingController(MODEL, T, step_duration=TS).step(0.0, 0.0, "centre", -W, 0.1)
    with pytest.raises(InvalidInput, match="period"):
        StepTimingController(MODEL, 0.0, step_duration=TS)
    with pytest.raises(InvalidInput, match="step_duration must be a positive"):
        StepTimingController(MODEL, T, step_duration=0.0)
    with pytest.raises(InvalidInput, match="sensorimotor_lag"):
        StepTimingConfig(sensorimotor_lag=-0.04)
    with pytest.raises(InvalidInput, match="min_progress"):
        StepTimingConfig(min_progress=1.5)
    with pytest.raises(InvalidInput, match="max_delay_per_step"):
        StepTimingConfig(max_delay_per_step=-1.0)
    with pytest.raises(InvalidInput, match="step_duration"):
        nominal_target_energy(0.0, W, EDGE, Z)
    with pytest.raises(InvalidInput, match="ankle_distance"):
        nominal_target_energy(TS, -0.1, EDGE, Z)
    with pytest.raises(InvalidInput, match="com_height"):
        nominal_target_energy(TS, W, EDGE, math.nan)


def test_pendulum_rate_and_target_energy_values():
    assert pendulum_rate(Z) == pytest.approx(K)
    # Closed form: E_t = ((w/2)^2 k^2 tanh^2(k T/2) - k^2 (e + w/2)^2) / 2
    expected = 0.5 * ((W / 2) ** 2 * K * K * math.tanh(K * TS / 2) ** 2
                      - K * K * (EDGE + W / 2) ** 2)
    assert ET == pytest.approx(expected)
    assert StepTimingController(MODEL, T, step_duration=TS).target_energy(W) == pytest.approx(ET)


def test_the_stage_gives_the_controller_the_planned_com_turned_by_the_estimated_tilt():
    """Thesis 5.4 / 6.3.2.1: the CoM state relative to the support sole is the planned one
    turned by the estimated sole tilt. Reference: the rotation written out for a pure roll r
    of a point (0, y, z) moving at (0, v, 0) while the sole rolls at rate w:
    y' = y cos r - z sin r, v' = v cos r - w (y sin r + z cos r)."""
    from types import SimpleNamespace

    from naogait.balance.attitude_filters import tilt_trig
    from naogait.balance.supervisor import LoopMode
    from naogait.engine.stages.controllers import StepTimingStage
    from naogait.model.transforms import rot_x, rot_y
    from naogait.walk.ground import GroundPose

    seen = {}

    class Recorder:
        def step(self, com_y, com_vy, support, next_ankle_y, time_to_exchange,
                 step_duration=None):
            seen.update(com_y=com_y, com_vy=com_vy, support=support, ankle=next_ankle_y,
                        remaining=time_to_exchange, duration=step_duration)
            return "decision"

    z, roll, rate = 0.26, math.radians(5.0), 0.4
    stage = StepTimingStage(Recorder(), 0.01, z)
    support = GroundPose(0.3, -0.2, math.pi / 2)  # heading +y: the local y is the world -x
    y_local, v_local = 0.02, -0.1
    attitude = SimpleNamespace(roll=roll, pitch=0.0, roll_rate=rate, pitch_rate=0.0,
                               sole_in_ground=lambda: rot_y(0.0) @ rot_x(roll))
    record = SimpleNamespace(
        tick=10, loop_mode=LoopMode.CLOSED_LOOP, attitude=attitude, support_pose=support,
        attitude_trig=tilt_trig(roll, 0.0), support_side="left",
        step=SimpleNamespace(target=GroundPose(0.4, -0.2, math.pi / 2), duration_ticks=30),
        step_end_tick=15,
        com_state_corrected=((0.3 - y_local, -v_local, 0.0), (-0.2, 0.0, 0.0)))  # fmt: skip
    stage.update(record)
    assert record.exchange_timing == "decision"
    y_expected = y_local * math.cos(roll) - z * math.sin(roll)
    v_expected = v_local * math.cos(roll) - rate * (y_local * math.sin(roll) + z * math.cos(roll))
    assert seen["com_y"] == pytest.approx(y_expected, abs=1e-12)
    assert seen["com_vy"] == pytest.approx(v_expected, abs=1e-12)
    assert seen["ankle"] == pytest.approx(-0.1)
    assert seen["remaining"] == pytest.approx(0.05)
    assert seen["support"] == "left"
    assert seen["duration"] == pytest.approx(0.30)  # the running step's own
