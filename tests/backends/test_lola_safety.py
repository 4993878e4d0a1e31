"""The client's state machine frame by frame: ramps, stop, stale frames, falls, heat, button."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from lola_fakes import engine_stiffness, stance

from naogait.backends.lola_config import LolaConfig
from naogait.backends.lola_protocol import LolaSensorPacket
from naogait.backends.lola_safety import Phase, SafetySupervisor, crouch_pose, torso_tilt
from naogait.model import NaoModel
from naogait.model.joints import JOINT_INDEX
from naogait.model.postures import CROUCH_POSTURE, WALKING_UPPER_BODY
from naogait.signals import JointCommand, SensorFrame

MODEL = NaoModel.default()
LOWER, UPPER = MODEL.joint_limits()
CFG = LolaConfig(ramp_up_duration=0.12, crouch_duration=0.12, release_duration=0.06,
                 safe_crouch_duration=0.06, stop_walk_timeout=0.24)


def frames(duration: float) -> int:
    return round(duration / CFG.period)


def smooth(x: float) -> float:
    x = min(max(x, 0.0), 1.0)
    return 3 * x**2 - 2 * x**3


def sensors(q=None, stiffness=None, angles=(0.0, 0.0), accel=(0.0, 0.0, 9.81), status=None,
            chest=False) -> LolaSensorPacket:
    q = np.zeros(26) if q is None else q
    frame = SensorFrame(time=0.0, joint_positions=q, gyro=np.zeros(3), accel=accel,
                        fsr=np.full(8, 10.0), torso_angles=angles,
                        temperature_status=np.zeros(26) if status is None else status,
                        chest_button=chest)
    nan = np.full(26, np.nan)
    return LolaSensorPacket(frame=frame, stiffness=np.zeros(26) if stiffness is None else
                            stiffness, temperature=nan, current=nan, battery={},
                            sonar=np.zeros(2), touch=np.zeros(14), robot_config=())


def engine_cmd(state="standing", q=None) -> JointCommand:
    return JointCommand(positions=stance() if q is None else q, stiffness=engine_stiffness(),
                        state=state)


def running(config=CFG) -> SafetySupervisor:
    sup = SafetySupervisor(config, LOWER, UPPER)
    sup.observe(sensors())
    for _ in range(frames(config.ramp_up_duration)):
        sup.step(engine_cmd())
    assert sup.phase is Phase.RUNNING
    return sup


def test_crouch_is_the_robot_crouch():
    """One crouch for the robot: the legs of CROUCH_POSTURE (the engine's fall crouch), the
    head and arms where the engine holds them while walking."""
    q = crouch_pose()
    for name, value in (*CROUCH_POSTURE.items(), *WALKING_UPPER_BODY.items()):
        assert q[JOINT_INDEX[name]] == value, name
    assert np.all(q >= LOWER) and np.all(q <= UPPER)


def test_crouch_keeps_com_over_the_feet_and_torso_upright():
    q = crouch_pose()
    fk = MODEL.forward_kinematics(q, support="left")
    x_min, x_max, _, _ = MODEL.foot.sole_rectangle("left")
    right_y = fk.sole["right"][1, 3]
    assert x_min + 0.02 < fk.com[0] < x_max - 0.02
    assert min(0.0, right_y) < fk.com[1] < max(0.0, right_y)
    # about upright: pitched back by the summed leg pitch of the posture (0.05 rad)
    leg_pitch = sum(CROUCH_POSTURE[f"L{j}Pitch"] for j in ("Hip", "Knee", "Ankle"))
    assert fk.torso_rpy()[1] == pytest.approx(-leg_pitch, abs=1e-6)
    assert abs(fk.torso_rpy()[1]) < math.radians(5.0)
    # the crouch is lower than the stance: the CoM comes down
    assert fk.com[2] < MODEL.forward_kinematics(stance(), support="left").com[2] - 0.03
    # the hands beside, not on, the thighs: the thighs slope down from the hips, the wrists
    # are above and outside the hip joints
    for side in ("L", "R"):
        wrist, hip = fk.links[f"{side}Hand"][:3, 3], fk.links[f"{side}Thigh"][:3, 3]
        assert wrist[2] > hip[2]
        assert abs(wrist[1] - fk.torso[1, 3]) > abs(hip[1] - fk.torso[1, 3])


def test_waiting_sends_nothing_until_a_valid_packet():
    sup = SafetySupervisor(CFG, LOWER, UPPER)
    assert sup.step(engine_cmd()) is None and sup.phase is Phase.WAITING
    sup.request_stop()
    assert sup.done and sup.step(None) is None


def ramp_outputs(q_meas, kp_meas, target, holding=None):
    sup = SafetySupervisor(CFG, LOWER, UPPER, holding)
    sup.observe(sensors(q_meas, kp_meas))
    outputs = [sup.step(target) for _ in range(frames(CFG.ramp_up_duration))]
    assert sup.phase is Phase.RUNNING and sup.progress == 1.0
    return outputs


def test_ramp_up_of_a_limp_robot_starts_at_its_measured_pose():
    q_meas = stance() * 0.3
    target = engine_cmd()
    outputs = ramp_outputs(q_meas, np.zeros(26), target)
    n = len(outputs)
    for k, out in enumerate(outputs, start=1):
        s = smooth(k / n)
        np.testing.assert_allclose(out.positions, q_meas + s * (target.positions - q_meas))
        np.testing.assert_allclose(out.stiffness, s * target.stiffness)
    assert np.all(np.diff([o.stiffness[JOINT_INDEX["LKneePitch"]] for o in outputs]) > 0)
    np.testing.assert_allclose(outputs[-1].positions, target.positions)


def sag_model(sag: float):
    """A holding model: the robot stands ``sag`` below the command that holds it."""
    return lambda q: q + sag


def test_ramp_up_of_a_partly_stiff_robot_starts_part_of_the_way_to_its_holding_pose():
    q_meas = stance() + 0.02
    kp_meas = np.full(26, 0.15)
    target = engine_cmd()
    outputs = ramp_outputs(q_meas, kp_meas, target, holding=sag_model(0.04))
    n = len(outputs)
    done = kp_meas / target.stiffness  # 0.15/0.7 on the legs, 0.5 elsewhere
    start = q_meas + done * 0.04
    for k, out in enumerate(outputs, start=1):
        s = smooth(k / n)
        np.testing.assert_allclose(out.positions, start + s * (target.positions - start))
        np.testing.assert_allclose(out.stiffness, kp_meas + s * (target.stiffness - kp_meas))
    np.testing.assert_allclose(outputs[-1].positions, target.positions)


def test_ramp_up_of_a_stiff_robot_keeps_its_holding_torque():
    # held stiff by a previous program: it stands 0.05 rad below the command that holds it,
    # and 0.03 off the engine's pose; the ramp starts from the holding command (neither the
    # sagged measurement, which would relax the servos, nor a jump to the engine's pose)
    target = engine_cmd()
    q_meas = target.positions - 0.08
    outputs = ramp_outputs(q_meas, target.stiffness.copy(), target, holding=sag_model(0.05))
    hold = q_meas + 0.05
    first = hold + smooth(1 / len(outputs)) * (target.positions - hold)
    np.testing.assert_allclose(outputs[0].positions, np.clip(first, LOWER, UPPER))
    np.testing.assert_allclose(outputs[0].stiffness, target.stiffness)
    steps = np.abs(np.diff([o.positions for o in outputs], axis=0))
    assert steps.max() < 0.03  # no frame jumps by the whole 0.03 rad


def test_ramp_up_without_a_holding_model_starts_at_the_measured_pose():
    target = engine_cmd()
    q_meas = target.positions + 0.05
    outputs = ramp_outputs(q_meas, target.stiffness.copy(), target)
    n = len(outputs)
    for k, out in enumerate(outputs, start=1):
        np.testing.assert_allclose(out.positions, q_meas + smooth(k / n) * (-0.05))


@pytest.mark.parametrize("holding", [
    lambda q: np.full(26, np.nan), lambda q: np.zeros(3), lambda q: 1 / 0],
    ids=["nan", "wrong-shape", "raises"])
def test_ramp_up_falls_back_to_the_measured_pose_on_a_bad_holding_model(holding):
    target = engine_cmd()
    q_meas = target.positions + 0.05
    outputs = ramp_outputs(q_meas, target.stiffness.copy(), target, holding=holding)
    np.testing.assert_allclose(outputs[0].positions,
                               q_meas + smooth(1 / len(outputs)) * (-0.05))
    assert all(o.is_finite() for o in outputs)


def test_ramp_up_first_step_is_capped_for_a_stiff_robot_far_from_its_holding_pose():
    target = engine_cmd()
    q_meas = target.positions.copy()
    knee = JOINT_INDEX["LKneePitch"]
    offset = np.zeros(26)
    offset[knee] = 0.5
    outputs = ramp_outputs(q_meas, np.ones(26), target, holding=lambda q: q + offset)
    start = q_meas.copy()
    start[knee] += CFG.max_start_step  # the cap, below the 0.5 rad the model asks for
    first_step = outputs[0].positions - q_meas
    expected = start - q_meas + smooth(1 / len(outputs)) * (target.positions - start)
    np.testing.assert_allclose(first_step, expected, atol=1e-12)
    np.testing.assert_allclose(outputs[-1].positions, target.positions)


def test_stop_stands_then_crouches_then_releases():
    sup = running()
    walk = engine_cmd("walking")
    sup.step(walk)
    sup.request_stop()
    assert sup.phase is Phase.STOPPING and sup.wants_engine
    for _ in range(3):
        assert sup.step(walk).state == "walking"
    last = sup.step(engine_cmd("standing"))
    assert sup.phase is Phase.CROUCHING and not sup.wants_engine
    n = frames(CFG.crouch_duration)
    crouching = [sup.step(None) for _ in range(n)]
    np.testing.assert_allclose(crouching[-1].positions, crouch_pose())
    for out in crouching:  # at the engine's stiffness while moving
        np.testing.assert_allclose(out.stiffness, last.stiffness)
    assert sup.phase is Phase.RELEASING
    releasing = [sup.step(None) for _ in range(frames(CFG.release_duration))]
    knee = [o.stiffness[JOINT_INDEX["LKneePitch"]] for o in releasing]
    assert np.all(np.diff(knee) < 0) and knee[-1] == 0.0
    assert sup.done
    final = sup.step(None)
    assert np.all(final.stiffness == 0.0)
    np.testing.assert_allclose(final.positions, crouch_pose())


def test_stop_crouches_after_timeout_if_the_engine_keeps_walking():
    sup = running()
    sup.request_stop()
    steps = 0
    while sup.phase is Phase.STOPPING:
        sup.step(engine_cmd("walking"))
        steps += 1
    assert steps == frames(CFG.stop_walk_timeout) and sup.phase is Phase.CROUCHING


def test_stale_frames_hold_then_safe_crouch():
    sup = running()
    good = sup.step(engine_cmd("walking"))
    for _ in range(CFG.max_stale_frames):
        held = sup.step(None)
        np.testing.assert_array_equal(held.positions, good.positions)
        np.testing.assert_array_equal(held.stiffness, good.stiffness)
        assert sup.phase is Phase.RUNNING
    sup.step(None)
    assert sup.phase is Phase.SAFE and sup.safe_reason == "missed_frames"
    assert sup.led_state == "error"
    outs = [sup.step(engine_cmd("walking")) for _ in range(frames(CFG.safe_crouch_duration))]
    np.testing.assert_allclose(outs[-1].positions, crouch_pose())
    np.testing.assert_allclose(outs[-1].stiffness,
                               np.minimum(good.stiffness, CFG.safe_stiffness))
    # latched: the engine coming back changes nothing
    later = sup.step(engine_cmd("walking"))
    assert sup.phase is Phase.SAFE
    np.testing.assert_allclose(later.positions, outs[-1].positions)


def test_late_command_replaces_held_one_but_counts_as_stale():
    sup = running()
    sup.step(engine_cmd())
    late_q = stance() + 0.01
    out = sup.step(engine_cmd(q=late_q), fresh=False)
    np.testing.assert_allclose(out.positions, late_q)
    assert sup.stale_frames == 1
    sup.step(engine_cmd(), fresh=True)
    assert sup.stale_frames == 0


def test_non_finite_engine_command_is_never_used():
    sup = running()
    good = sup.step(engine_cmd())
    q = stance()
    q[JOINT_INDEX["LKneePitch"]] = np.nan
    out = sup.step(engine_cmd(q=q))
    assert sup.non_finite_commands == 1 and out.is_finite()
    np.testing.assert_array_equal(out.positions, good.positions)


def test_guard_clips_to_joint_limits_and_unit_stiffness():
    sup = running()
    q = stance()
    q[JOINT_INDEX["LKneePitch"]] = 5.0
    out = sup.step(JointCommand(positions=q, stiffness=np.full(26, 1.7)))
    assert out.positions[JOINT_INDEX["LKneePitch"]] == UPPER[JOINT_INDEX["LKneePitch"]]
    assert np.all(out.stiffness == 1.0)


@pytest.mark.parametrize(("angles", "accel", "tilted"), [
    ((0.8, 0.0), (0.0, 0.0, 9.81), True),
    ((0.0, -0.75), (0.0, 0.0, 9.81), True),
    ((0.55, 0.55), (0.0, 0.0, 9.81), True),  # each under 0.7, tilt acos(cos^2 0.55) = 0.76
    ((0.3, 0.3), (0.0, 0.0, 9.81), False),
    ((np.nan, np.nan), (9.81 * math.sin(0.8), 0.0, 9.81 * math.cos(0.8)), True),
    ((np.nan, np.nan), (9.81 * math.sin(0.5), 0.0, 9.81 * math.cos(0.5)), False),
])  # fmt: skip
def test_fall_is_detected_after_confirm_frames(angles, accel, tilted):
    sup = running()
    sup.observe(sensors(angles=angles, accel=accel))
    sup.step(engine_cmd())
    assert sup.phase is Phase.RUNNING  # one frame is not enough
    sup.observe(sensors(angles=angles, accel=accel))
    sup.step(engine_cmd())
    assert (sup.phase is Phase.SAFE) == tilted
    if tilted:
        assert sup.safe_reason == "fall" and sup.led_state == "fallen"


def test_torso_tilt_matches_rotated_z_axis():
    rng = np.random.default_rng(0)
    for roll, pitch in rng.uniform(-1.2, 1.2, (20, 2)):
        rx = np.array([[1, 0, 0], [0, np.cos(roll), -np.sin(roll)],
                       [0, np.sin(roll), np.cos(roll)]])
        ry = np.array([[np.cos(pitch), 0, np.sin(pitch)], [0, 1, 0],
                       [-np.sin(pitch), 0, np.cos(pitch)]])
        z_world = (rx @ ry) @ np.array([0.0, 0.0, 1.0])
        expected = math.acos(z_world[2])
        assert torso_tilt(np.array([roll, pitch]), np.zeros(3)) == pytest.approx(expected)
    assert math.isnan(torso_tilt(np.array([np.nan, 0.0]), np.zeros(3)))


def test_engine_reporting_fallen_enters_safe_crouch():
    sup = running()
    sup.step(engine_cmd("fallen"))
    assert sup.phase is Phase.SAFE and sup.safe_reason == "fall"


@pytest.mark.parametrize(("status", "safe"), [(1, False), (2, True), (3, True)])
def test_hot_joint_enters_safe_crouch(status, safe):
    sup = running()
    temps = np.zeros(26)
    temps[JOINT_INDEX["RKneePitch"]] = status
    sup.observe(sensors(status=temps))
    sup.step(engine_cmd())
    assert (sup.phase is Phase.SAFE) == safe
    if safe:
        assert sup.safe_reason == "temperature" and sup.led_state == "error"


def test_chest_button_rising_edge_requests_stand_only_while_running():
    sup = SafetySupervisor(CFG, LOWER, UPPER)
    assert not sup.observe(sensors(chest=True)).stand_requested  # ramping up
    sup.step(engine_cmd())
    sup = running()
    assert sup.observe(sensors(chest=True)).stand_requested
    assert not sup.observe(sensors(chest=True)).stand_requested  # still held
    assert not sup.observe(sensors(chest=False)).stand_requested
    assert sup.observe(sensors(chest=True)).stand_requested


def test_stop_in_safe_releases_stiffness():
    sup = running()
    sup.observe(sensors(status=np.full(26, 3.0)))
    for _ in range(frames(CFG.safe_crouch_duration)):
        sup.step(None)
    sup.request_stop()
    sup.step(None)  # the safe crouch is reached: release
    assert sup.phase is Phase.RELEASING
    while not sup.done:
        out = sup.step(None)
    assert np.all(out.stiffness == 0.0)


@pytest.mark.parametrize("fault_phase", [Phase.STOPPING, Phase.CROUCHING])
def test_fault_during_a_stop_still_ends_released(fault_phase):
    sup = running()
    sup.step(engine_cmd("walking"))
    sup.request_stop()
    while sup.phase is not fault_phase:
        sup.step(engine_cmd("standing"))
    sup.observe(sensors(angles=(0.0, 1.0)))
    sup.observe(sensors(angles=(0.0, 1.0)))
    assert sup.phase is Phase.SAFE and sup.safe_reason == "fall"
    outs = []
    while not sup.done and len(outs) < 100:
        outs.append(sup.step(None))
    assert sup.done
    n_safe = frames(CFG.safe_crouch_duration)
    np.testing.assert_allclose(outs[n_safe - 1].positions, crouch_pose())
    assert np.all(outs[-1].stiffness == 0.0)


def test_stop_during_ramp_up_crouches_without_the_engine():
    sup = SafetySupervisor(CFG, LOWER, UPPER)
    sup.observe(sensors(stance()))
    sup.step(engine_cmd())
    sup.request_stop()
    assert sup.phase is Phase.CROUCHING and not sup.wants_engine


def test_led_state_follows_engine_state_while_running():
    sup = running()
    sup.step(engine_cmd("walking"))
    assert sup.led_state == "walking"
    sup.step(engine_cmd("standing"))
    assert sup.led_state == "standing"


def test_durations_scale_with_config():
    cfg = dataclasses.replace(CFG, ramp_up_duration=0.36)
    sup = SafetySupervisor(cfg, LOWER, UPPER)
    sup.observe(sensors())
    count = 0
    while sup.phase is Phase.RAMP_UP:
        sup.step(engine_cmd())
        count += 1
    assert count == 30
