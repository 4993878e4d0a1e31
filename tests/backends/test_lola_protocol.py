"""LoLA wire format: byte layout against a hand-written MessagePack encoder, round trips,
documented unit and sign conversions, and refusal of every kind of malformed packet."""

from __future__ import annotations

import dataclasses
import math
import struct

import msgpack
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from naogait.backends.lola_config import LedScheme, LolaConfig
from naogait.backends.lola_protocol import (
    SENSOR_PACKET_SIZE,
    LedFrame,
    MalformedPacket,
    decode_actuator_packet,
    decode_sensor_packet,
    encode_actuator_packet,
    pack_sensor_map,
    sensor_map,
)
from naogait.errors import InvalidInput
from naogait.model.joints import JOINT_INDEX, JOINT_NAMES
from naogait.signals import JointCommand, SensorFrame

# lola.md, "Joint order": written out again here so that the test does not trust the code's
# own table.
LOLA_ORDER = (
    "HeadYaw", "HeadPitch", "LShoulderPitch", "LShoulderRoll", "LElbowYaw", "LElbowRoll",
    "LWristYaw", "LHipYawPitch", "LHipRoll", "LHipPitch", "LKneePitch", "LAnklePitch",
    "LAnkleRoll", "RHipRoll", "RHipPitch", "RKneePitch", "RAnklePitch", "RAnkleRoll",
    "RShoulderPitch", "RShoulderRoll", "RElbowYaw", "RElbowRoll", "RWristYaw", "LHand", "RHand",
)  # fmt: skip
# lola.md, "Sensor packet" and "Actuator packet" tables (key, length), in table order.
SENSOR_TABLE = (("Position", 25), ("Stiffness", 25), ("Temperature", 25), ("Current", 25),
                ("Status", 25), ("Accelerometer", 3), ("Gyroscope", 3), ("Angles", 2),
                ("FSR", 8), ("Touch", 14), ("Sonar", 2), ("Battery", 4), ("RobotConfig", 4))
ACTUATOR_TABLE = (("Position", 25), ("Stiffness", 25), ("Chest", 3), ("LEar", 10),
                  ("REar", 10), ("LEye", 24), ("REye", 24), ("LFoot", 3), ("RFoot", 3),
                  ("Skull", 12), ("Sonar", 2))


# --- an independent MessagePack encoder for the few types LoLA uses (msgpack spec) ---------
def mp_str(s: str) -> bytes:
    b = s.encode()
    assert len(b) < 32
    return bytes([0xA0 | len(b)]) + b


def mp_f32(x: float) -> bytes:
    return b"\xca" + struct.pack(">f", x)


def mp_array(items: list[bytes]) -> bytes:
    n = len(items)
    head = bytes([0x90 | n]) if n < 16 else b"\xdc" + struct.pack(">H", n)
    return head + b"".join(items)


def mp_map(pairs: list[tuple[str, bytes]]) -> bytes:
    assert len(pairs) < 16
    return bytes([0x80 | len(pairs)]) + b"".join(mp_str(k) + v for k, v in pairs)


def mp_fixint(v: int) -> bytes:
    assert 0 <= v < 128
    return bytes([v])


def mp_bool(v: bool) -> bytes:
    return b"\xc3" if v else b"\xc2"


def random_frame(rng: np.random.Generator) -> SensorFrame:
    q = rng.uniform(-1.0, 1.0, 26)
    q[JOINT_INDEX["RHipYawPitch"]] = q[JOINT_INDEX["LHipYawPitch"]]
    status = rng.integers(0, 4, 26).astype(float)
    status[JOINT_INDEX["RHipYawPitch"]] = status[JOINT_INDEX["LHipYawPitch"]]
    accel = rng.normal(size=3) + np.array([0.0, 0.0, 9.81])
    return SensorFrame(time=0.0, joint_positions=q, gyro=rng.normal(size=3),
                       accel=accel, fsr=rng.uniform(0, 25, 8),
                       torso_angles=rng.uniform(-0.2, 0.2, 2), temperature_status=status,
                       chest_button=bool(rng.integers(2)))


def raw_map(**overrides: object) -> dict:
    """A sensor map written by hand in LoLA's raw units (upright robot, 1 kg per FSR)."""
    m = {
        "Position": [0.01 * i for i in range(25)],
        "Stiffness": [0.5] * 25, "Temperature": [40.0] * 25, "Current": [0.1] * 25,
        "Status": [0] * 25, "Accelerometer": [0.0, 0.0, -9.81], "Gyroscope": [0.1, 0.2, 0.3],
        "Angles": [0.01, -0.02], "FSR": [1.0] * 8, "Touch": [0.0] * 14, "Sonar": [0.5, 0.6],
        "Battery": [0.8, 2.0, -1.5, 35.0],
        "RobotConfig": ["P0000074A05S9470", "6.0.0", "H0000074A05S9470", "6.0.0"],
    }  # fmt: skip
    m.update(overrides)
    return m


def packet(message: dict) -> bytes:
    data = msgpack.packb(message, use_single_float=True)
    return data + bytes(SENSOR_PACKET_SIZE - len(data))


CFG = LolaConfig()


# ------------------------------------------------------------------------ byte layout
def test_sensor_packet_bytes_match_documented_layout():
    rng = np.random.default_rng(1)
    frame = random_frame(rng)
    stiffness = rng.uniform(0, 1, 26)
    m = sensor_map(frame, CFG, stiffness=stiffness, temperature=rng.uniform(30, 60, 26))
    data = pack_sensor_map(m)
    assert list(m) == [k for k, _ in SENSOR_TABLE]
    pairs = []
    for key, length in SENSOR_TABLE:
        values = m[key]
        assert len(values) == length, key
        if key == "Status":
            items = [mp_fixint(v) for v in values]
        elif key == "RobotConfig":
            items = [mp_str(v) for v in values]
        else:
            items = [mp_f32(v) for v in values]
        pairs.append((key, mp_array(items)))
    expected = mp_map(pairs)
    # 13 keys with float32 values, fixint Status and 20/5-character config strings come to
    # exactly 896 bytes: no padding is needed for the documented layout.
    assert len(expected) == SENSOR_PACKET_SIZE
    assert data == expected


def test_sensor_packet_status_is_fixint_and_values_float32_on_the_wire():
    data = pack_sensor_map(sensor_map(random_frame(np.random.default_rng(2)), CFG))
    status_at = data.index(mp_str("Status")) + len(mp_str("Status"))
    assert data[status_at:status_at + 3] == b"\xdc\x00\x19"  # array16 of 25
    assert all(b < 4 for b in data[status_at + 3:status_at + 3 + 25])  # fixints 0..3
    position_at = data.index(mp_str("Position")) + len(mp_str("Position"))
    assert data[position_at:position_at + 3] == b"\xdc\x00\x19"
    assert all(data[position_at + 3 + 5 * i] == 0xCA for i in range(25))


def test_short_sensor_map_is_padded_with_nul_to_896_and_still_decodes():
    m = raw_map(RobotConfig=["A", "6", "B", "6"])
    data = pack_sensor_map(m)
    assert len(data) == SENSOR_PACKET_SIZE
    natural = msgpack.packb(m, use_single_float=True)
    assert data[:len(natural)] == natural and not any(data[len(natural):])
    assert decode_sensor_packet(data, CFG, 0.0).robot_config == ("A", "6", "B", "6")


def test_sensor_map_longer_than_896_bytes_is_refused():
    with pytest.raises(InvalidInput, match="more than the 896"):
        pack_sensor_map(raw_map(RobotConfig=["x" * 40] * 4))


@pytest.mark.parametrize("send_sonar", [True, False])
def test_actuator_packet_bytes_match_documented_layout(send_sonar):
    rng = np.random.default_rng(3)
    cmd = JointCommand(positions=rng.uniform(-1, 1, 26), stiffness=rng.uniform(0, 1, 26))
    leds = LedFrame(chest=rng.uniform(0, 1, 3), left_ear=rng.uniform(0, 1, 10),
                    right_ear=rng.uniform(0, 1, 10), left_eye=rng.uniform(0, 1, (8, 3)),
                    right_eye=rng.uniform(0, 1, (8, 3)), left_foot=rng.uniform(0, 1, 3),
                    right_foot=rng.uniform(0, 1, 3), skull=rng.uniform(0, 1, 12))
    cfg = dataclasses.replace(CFG, send_sonar=send_sonar, sonar_enabled=(True, False))
    data = encode_actuator_packet(cmd, leds, cfg)
    lola = leds.lola_arrays()
    values = {"Position": [cmd.positions[JOINT_INDEX[n]] for n in LOLA_ORDER],
              "Stiffness": [cmd.stiffness[JOINT_INDEX[n]] for n in LOLA_ORDER], **lola}
    pairs = []
    for key, length in ACTUATOR_TABLE:
        if key == "Sonar":
            if send_sonar:
                pairs.append((key, mp_array([mp_bool(True), mp_bool(False)])))
            continue
        assert len(values[key]) == length, key
        pairs.append((key, mp_array([mp_f32(float(v)) for v in values[key]])))
    assert data == mp_map(pairs)
    assert len(data) < 1000  # B-Human's buffer for the outgoing packet


# ------------------------------------------------------------------------ LED orders
def test_led_entry_orders_follow_lola_md():
    ear = np.zeros(10)
    ear[1] = 1.0  # 36 deg
    eye = np.zeros((8, 3))
    eye[2, 0] = 1.0  # red at 90 deg
    eye[1, 2] = 0.5  # blue at 45 deg
    leds = LedFrame(chest=[0, 0, 0], left_ear=ear, right_ear=ear, left_eye=eye, right_eye=eye,
                    left_foot=[0, 0, 0], right_foot=[0, 0, 0], skull=np.zeros(12))
    lola = leds.lola_arrays()
    # LEar: 0, 36, ..., 324 deg -> 36 deg is entry 1; REar: 324, 288, ..., 36, 0 -> entry 8
    assert np.flatnonzero(lola["LEar"]).tolist() == [1]
    assert np.flatnonzero(lola["REar"]).tolist() == [8]
    # LEye blocks: 45, 0, 315, 270, 225, 180, 135, 90 -> red 90 deg at 7, blue 45 at 16 + 0
    assert np.flatnonzero(lola["LEye"]).tolist() == [7, 16]
    # REye blocks: 0, 45, ..., 315 -> red 90 deg at 2, blue 45 deg at 16 + 1
    assert np.flatnonzero(lola["REye"]).tolist() == [2, 17]
    assert lola["LEye"][16] == 0.5 and lola["REye"][17] == 0.5


def test_led_round_trip_and_uniform():
    rng = np.random.default_rng(4)
    leds = LedFrame(chest=rng.uniform(size=3), left_ear=rng.uniform(size=10),
                    right_ear=rng.uniform(size=10), left_eye=rng.uniform(size=(8, 3)),
                    right_eye=rng.uniform(size=(8, 3)), left_foot=rng.uniform(size=3),
                    right_foot=rng.uniform(size=3), skull=rng.uniform(size=12))
    back = LedFrame.from_lola_arrays(leds.lola_arrays())
    for f in dataclasses.fields(LedFrame):
        np.testing.assert_array_equal(getattr(back, f.name), getattr(leds, f.name))
    half = LedFrame.uniform((0.0, 1.0, 0.0), ear_fraction=0.5)
    assert half.left_ear.tolist() == [1.0] * 5 + [0.0] * 5
    assert np.all(half.right_eye == [0.0, 1.0, 0.0])


def test_led_frame_refuses_bad_shapes_and_clips_values():
    with pytest.raises(InvalidInput, match=r"left_eye must have shape \(8, 3\)"):
        LedFrame(chest=[0, 0, 0], left_ear=np.zeros(10), right_ear=np.zeros(10),
                 left_eye=np.zeros(24), right_eye=np.zeros((8, 3)), left_foot=[0, 0, 0],
                 right_foot=[0, 0, 0], skull=np.zeros(12))
    leds = LedFrame.uniform((2.0, np.nan, -1.0))
    assert leds.chest.tolist() == [1.0, 0.0, 0.0]
    with pytest.raises(InvalidInput, match="state must be"):
        LedScheme().colour("dancing")


# ------------------------------------------------------------------------ round trips
@pytest.mark.parametrize("seed", range(5))
def test_sensor_round_trip(seed):
    rng = np.random.default_rng(seed)
    frame = random_frame(rng)
    stiffness = rng.uniform(0, 1, 26)
    stiffness[JOINT_INDEX["RHipYawPitch"]] = stiffness[JOINT_INDEX["LHipYawPitch"]]
    battery = {"charge": 0.7, "status": 160.0, "current": -2.0, "temperature": 41.0}
    data = pack_sensor_map(sensor_map(frame, CFG, stiffness=stiffness, battery=battery))
    back = decode_sensor_packet(data, CFG, 1.5)
    f32 = np.float32
    assert back.frame.time == 1.5
    for name in ("joint_positions", "gyro", "accel", "torso_angles"):
        np.testing.assert_array_equal(getattr(back.frame, name),
                                      getattr(frame, name).astype(f32), err_msg=name)
    np.testing.assert_allclose(back.frame.fsr, frame.fsr, rtol=1e-6)
    np.testing.assert_array_equal(back.frame.temperature_status, frame.temperature_status)
    assert back.frame.chest_button == frame.chest_button
    np.testing.assert_array_equal(back.stiffness, stiffness.astype(f32))
    assert back.battery == pytest.approx(battery)


@pytest.mark.parametrize("seed", range(5))
def test_actuator_round_trip(seed):
    rng = np.random.default_rng(seed)
    q = rng.uniform(-1, 1, 26)
    cmd = JointCommand(positions=q, stiffness=rng.uniform(0, 1, 26))
    leds = LedFrame.uniform((0.0, 0.3, 1.0), 0.7)
    back = decode_actuator_packet(encode_actuator_packet(cmd, leds, CFG))
    expected_q = q.astype(np.float32).astype(float)
    # RHipYawPitch is not sent: LoLA drives both hip yaw-pitch joints with the left value.
    expected_q[JOINT_INDEX["RHipYawPitch"]] = expected_q[JOINT_INDEX["LHipYawPitch"]]
    np.testing.assert_array_equal(back.command.positions, expected_q)
    np.testing.assert_allclose(back.leds.chest, [0.0, 0.3, 1.0], atol=1e-7)
    assert back.sonar == (True, True)


# ------------------------------------------------------------------------ conversions
def test_joint_order_mapping_and_hip_yaw_pitch_copy():
    p = decode_sensor_packet(packet(raw_map()), CFG, 0.0)
    for i, name in enumerate(LOLA_ORDER):
        assert p.frame.joint(name) == pytest.approx(0.01 * i, abs=1e-7), name
    assert p.frame.joint("RHipYawPitch") == p.frame.joint("LHipYawPitch")
    assert len(JOINT_NAMES) == 26


def test_accelerometer_sign_setting():
    # lola.md: raw z is about -9.81 upright; negated it is the specific force (+9.81).
    upright = raw_map(Accelerometer=[0.5, -0.25, -9.81])
    p = decode_sensor_packet(packet(upright), CFG, 0.0)
    np.testing.assert_allclose(p.frame.accel, [-0.5, 0.25, 9.81], atol=1e-6)
    raw = decode_sensor_packet(packet(upright), LolaConfig(accelerometer_sign=1.0), 0.0)
    np.testing.assert_allclose(raw.frame.accel, [0.5, -0.25, -9.81], atol=1e-6)


def test_fsr_unit_setting_kg_to_newton():
    m = raw_map(FSR=[0.0, 0.5, 1.0, 2.0, 0.25, 0.125, 3.0, 4.0])
    p = decode_sensor_packet(packet(m), CFG, 0.0)
    np.testing.assert_allclose(p.frame.fsr, np.array(m["FSR"]) * 9.80665, rtol=1e-7)
    n = decode_sensor_packet(packet(m), LolaConfig(fsr_unit="N"), 0.0)
    np.testing.assert_allclose(n.frame.fsr, m["FSR"], rtol=1e-7)


def test_gyro_z_sign_setting():
    p = decode_sensor_packet(packet(raw_map()), LolaConfig(gyro_z_sign=-1.0), 0.0)
    np.testing.assert_allclose(p.frame.gyro, [0.1, 0.2, -0.3], rtol=1e-6)
    q = decode_sensor_packet(packet(raw_map()), CFG, 0.0)
    np.testing.assert_allclose(q.frame.gyro, [0.1, 0.2, 0.3], rtol=1e-6)


def test_battery_layout_setting():
    m = raw_map(Battery=[0.8, 2.0, -1.5, 35.0])
    a = decode_sensor_packet(packet(m), CFG, 0.0).battery
    assert a == pytest.approx({"charge": 0.8, "status": 2.0, "current": -1.5,
                               "temperature": 35.0})
    b = decode_sensor_packet(
        packet(m), LolaConfig(battery_layout="charge_current_status_temperature"), 0.0).battery
    assert b["status"] == pytest.approx(-1.5) and b["current"] == pytest.approx(2.0)


def test_touch_status_and_optional_keys():
    touch = [0.0] * 14
    touch[0] = 1.0
    status = [0] * 25
    status[LOLA_ORDER.index("LHipYawPitch")] = 3
    status[LOLA_ORDER.index("RKneePitch")] = 2.0  # nao_lola reads Status as float
    m = raw_map(Touch=touch, Status=status)
    for key in ("Temperature", "Current", "Sonar", "Battery", "RobotConfig"):
        del m[key]
    p = decode_sensor_packet(packet(m), CFG, 0.0)
    assert p.frame.chest_button
    assert p.frame.temperature_status[JOINT_INDEX["RHipYawPitch"]] == 3
    assert p.frame.temperature_status[JOINT_INDEX["RKneePitch"]] == 2
    assert np.all(np.isnan(p.temperature)) and np.all(np.isnan(p.current))
    assert math.isnan(p.battery["charge"]) and p.robot_config == ("", "", "", "")


# ------------------------------------------------------------------------ malformed packets
def _padded(data: bytes, fill: bytes = b"\x00") -> bytes:
    return data + fill * (SENSOR_PACKET_SIZE - len(data))


SHORT_MAP = msgpack.packb(raw_map(RobotConfig=["A", "6", "B", "6"]), use_single_float=True)


@pytest.mark.parametrize(("data", "reason", "match"), [
    (b"\x80" * 895, "size", "896 bytes, got 895"),
    (packet(raw_map()) + b"\x00", "size", "got 897"),
    (b"\xc1" * 896, "undecodable", "not MessagePack"),
    (_padded(msgpack.packb([1, 2, 3])), "undecodable", "expected a map"),
    (_padded(SHORT_MAP, b"\x01"), "undecodable", "not NUL padding"),
    (_padded(msgpack.packb({1: [0.0]})), "undecodable", "not MessagePack"),
])  # fmt: skip
def test_refused_bytes(data, reason, match):
    with pytest.raises(MalformedPacket, match=match) as info:
        decode_sensor_packet(data, CFG, 0.0)
    assert info.value.reason == reason


def _without(key: str) -> dict:
    m = raw_map()
    del m[key]
    return m


@pytest.mark.parametrize(("message", "reason", "match"), [
    (_without("Position"), "missing_key", "'Position' is missing"),
    (_without("Touch"), "missing_key", "'Touch' is missing"),
    (raw_map(Position=[0.0] * 24), "length", "'Position' must have 25 entries, got 24"),
    (raw_map(FSR=[0.0] * 7), "length", "'FSR' must have 8 entries, got 7"),
    (raw_map(RobotConfig=["a", "b"]), "length", "RobotConfig"),
    (raw_map(Gyroscope={"x": 1.0}), "type", "'Gyroscope' must be an array"),
    (raw_map(Angles=["0.1", 0.2]), "type", "'Angles' must hold numbers"),
    (raw_map(Angles=[[0.1], 0.2]), "type", "'Angles' must hold numbers"),
    (raw_map(RobotConfig=[1, 2, 3, 4]), "type", "4 strings"),
    (raw_map(Accelerometer=[0.0, float("nan"), -9.81]), "non_finite", "'Accelerometer'"),
    (raw_map(FSR=[float("inf")] + [0.0] * 7), "non_finite", "'FSR'"),
    (raw_map(Position=[float("nan")] * 25), "non_finite", "'Position'"),
])  # fmt: skip
def test_refused_maps(message, reason, match):
    with pytest.raises(MalformedPacket, match=match) as info:
        decode_sensor_packet(packet(message), CFG, 0.0)
    assert info.value.reason == reason


VALID = packet(raw_map())


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(st.tuples(st.integers(0, SENSOR_PACKET_SIZE - 1), st.integers(0, 255)),
                min_size=1, max_size=8))
def test_mutated_packets_decode_cleanly_or_are_refused(flips):
    data = bytearray(VALID)
    for index, value in flips:
        data[index] = value
    try:
        p = decode_sensor_packet(bytes(data), CFG, 0.0)
    except MalformedPacket as exc:
        assert exc.reason in ("undecodable", "missing_key", "length", "type", "non_finite")
        return
    for name in ("joint_positions", "gyro", "accel", "fsr", "torso_angles"):
        assert np.all(np.isfinite(getattr(p.frame, name)))


@settings(max_examples=200, deadline=None)
@given(st.binary(min_size=SENSOR_PACKET_SIZE, max_size=SENSOR_PACKET_SIZE))
def test_random_bytes_are_refused_or_valid(data):
    try:
        decode_sensor_packet(data, CFG, 0.0)
    except MalformedPacket:
        pass


# ------------------------------------------------------------------------ actuator decoding
def _actuator(**overrides: object) -> bytes:
    cmd = JointCommand(positions=np.zeros(26), stiffness=np.full(26, 0.5))
    m = msgpack.unpackb(encode_actuator_packet(cmd, LedFrame.uniform((1, 0, 0)), CFG))
    m.update(overrides)
    return msgpack.packb({k: v for k, v in m.items() if v is not None}, use_single_float=True)


@pytest.mark.parametrize(("data", "match"), [
    (_actuator(Extra=[1.0]), "unknown actuator keys"),
    (_actuator(Stiffness=None), "'Stiffness' is missing"),
    (_actuator(Stiffness=[1.5] * 25), r"must be in \[0, 1\]"),
    (_actuator(Position=[float("nan")] * 25), "non-finite"),
    (_actuator(LEye=None), "'LEye' is missing"),
    (_actuator(Sonar=[True]), "'Sonar' must be 2"),
    (b"\xc1", "not MessagePack"),
])  # fmt: skip
def test_refused_actuator_packets(data, match):
    with pytest.raises(MalformedPacket, match=match):
        decode_actuator_packet(data)


def test_actuator_without_leds_and_sonar_is_accepted():
    back = decode_actuator_packet(msgpack.packb(
        {"Position": [0.1] * 25, "Stiffness": [0.2] * 25}, use_single_float=True))
    assert back.leds is None and back.sonar is None
    assert back.command.positions[JOINT_INDEX["RHipYawPitch"]] == pytest.approx(0.1)


def test_encoder_never_sends_nan():
    q = np.zeros(26)
    q[5] = np.nan
    with pytest.raises(InvalidInput, match="actuator command must be finite"):
        encode_actuator_packet(JointCommand(q, np.zeros(26)), LedFrame.uniform((0, 0, 0)), CFG)


# ------------------------------------------------------------------------ config
@pytest.mark.parametrize(("kwargs", "match"), [
    ({"period": 0.0}, "period must be a finite number > 0"),
    ({"answer_deadline": float("nan")}, "answer_deadline"),
    ({"accelerometer_sign": 0.5}, "accelerometer_sign must be"),
    ({"gyro_z_sign": 2.0}, "gyro_z_sign must be"),
    ({"fsr_unit": "lb"}, "fsr_unit must be one of"),
    ({"battery_layout": "x"}, "battery_layout must be one of"),
    ({"max_stale_frames": 0}, "max_stale_frames must be an integer >= 1"),
    ({"safe_stiffness": 1.5}, "safe_stiffness"),
    ({"late_packet_factor": 0.5}, "late_packet_factor"),
])  # fmt: skip
def test_config_validation(kwargs, match):
    with pytest.raises(InvalidInput, match=match):
        LolaConfig(**kwargs)
