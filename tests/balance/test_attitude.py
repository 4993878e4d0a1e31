"""Attitude estimator (thesis 5.2) against synthetic IMU/FSR signals with known truth."""

from __future__ import annotations

import math

import numpy as np
import pytest

from naogait.balance import (
    AttitudeConfig,
    AttitudeEstimator,
    Calibration,
    estimated_poses_in_ground,
    ground_from_support,
)
from naogait.balance.attitude import _PlaneFilter
from naogait.errors import InvalidInput
from naogait.model import NaoModel
from naogait.model.transforms import rot_x, rot_y, rot_z
from naogait.signals import SensorFrame

T = 0.01
G = 9.81
QUANT = 0.175  # accelerometer quantisation step [m/s^2] (thesis 3.3.2)
GYRO_OFFSET = np.array([0.02, -0.015, 0.01])
ACCEL_OFFSET = np.array([0.1, -0.08, 0.15])
ACCEL_GAIN = np.array([1.01, 0.99, 1.02])
GYRO_GAIN = 1.05  # 5 % gain error (thesis 3.3.3)
SINGLE = np.r_[np.zeros(4), np.full(4, 12.0)]  # only the right foot loaded
DOUBLE = np.full(8, 6.0)  # 24 N per foot


def sole_tilt(t: float) -> tuple[float, float]:
    """True (roll, pitch) of the support sole [rad]."""
    pitch = math.radians(3.0) * math.sin(2 * math.pi * 0.7 * t) + math.radians(1.5) * math.sin(
        2 * math.pi * 2.1 * t + 1.0)
    roll = math.radians(2.0) * math.sin(2 * math.pi * 0.5 * t) + math.radians(1.0) * math.sin(
        2 * math.pi * 1.9 * t)
    return roll, pitch


def torso_in_sole(t: float) -> np.ndarray:
    """Torso orientation in the sole frame as leg kinematics would give it while walking."""
    return (rot_z(math.radians(5.0) * math.sin(math.pi * t))
            @ rot_y(math.radians(2.0) * math.sin(4 * math.pi * t))
            @ rot_x(math.radians(1.5) * math.sin(4 * math.pi * t + 0.5)))


def torso_in_ground(t: float, tilt=sole_tilt, torso=torso_in_sole) -> np.ndarray:
    roll, pitch = tilt(t)
    return rot_y(pitch) @ rot_x(roll) @ torso(t)


def body_rate(t: float, tilt=sole_tilt, torso=torso_in_sole, h: float = 1e-5) -> np.ndarray:
    """Torso angular velocity in the torso frame, from R^T dR/dt (central difference)."""
    r = torso_in_ground(t, tilt, torso)
    rd = (torso_in_ground(t + h, tilt, torso) - torso_in_ground(t - h, tilt, torso)) / (2 * h)
    w = r.T @ rd
    return np.array([w[2, 1], w[0, 2], w[1, 0]])


class Imu:
    """Gyro with offset, noise and gain error; accelerometer with offset, gain, quantisation."""

    def __init__(self, seed: int, gyro_offset=GYRO_OFFSET, accel_offset=ACCEL_OFFSET):
        self.rng = np.random.default_rng(seed)
        self.gyro_offset = np.asarray(gyro_offset)
        self.accel_offset = np.asarray(accel_offset)

    def frame(self, time: float, rotation: np.ndarray, rate: np.ndarray,
              accel_world: np.ndarray, fsr: np.ndarray = SINGLE) -> SensorFrame:
        specific = rotation.T @ (accel_world + np.array([0.0, 0.0, G]))
        accel = ACCEL_GAIN * specific + self.accel_offset + self.rng.normal(0.0, 0.02, 3)
        accel = np.round(accel / QUANT) * QUANT
        gyro = GYRO_GAIN * rate + self.gyro_offset + self.rng.normal(0.0, 0.005, 3)
        return SensorFrame(time=time, joint_positions=np.zeros(26), gyro=gyro, accel=accel,
                           fsr=fsr)


def walking_accel(t: float) -> np.ndarray:
    """Inertial acceleration of the torso while walking: 0.75 m/s^2 at 4 Hz forward (steps),
    2 m/s^2 at 2 Hz sideways (lateral sway of a 250 ms step)."""
    return np.array([0.75 * math.sin(8 * math.pi * t), 2.0 * math.sin(4 * math.pi * t), 0.0])


def stand(est: AttitudeEstimator, imu: Imu, seconds: float, rotation=None) -> None:
    rot = torso_in_sole(0.0) if rotation is None else rotation
    for i in range(round(seconds / T)):
        est.step(imu.frame(i * T, rot, np.zeros(3), np.zeros(3), DOUBLE), rot, "left",
                 standing=True)


def raw_accel_tilt(frame: SensorFrame, torso: np.ndarray) -> tuple[float, float]:
    up = torso @ frame.accel
    return math.atan2(up[1], up[2]), math.atan2(-up[0], math.hypot(up[1], up[2]))


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_tracks_known_tilt_under_one_degree_and_beats_accelerometer(seed):
    imu = Imu(seed)
    est = AttitudeEstimator(T)
    stand(est, imu, 1.2)
    assert est.calibrated
    err, raw = [], []
    for i in range(2000):  # 20 s of walking-like motion
        t = i * T
        rot = torso_in_ground(t)
        frame = imu.frame(t, rot, body_rate(t), walking_accel(t))
        e = est.step(frame, torso_in_sole(t), "left")
        roll, pitch = sole_tilt(t)
        err.append((e.roll - roll, e.pitch - pitch))
        r_raw, p_raw = raw_accel_tilt(frame, torso_in_sole(t))
        raw.append((r_raw - roll, p_raw - pitch))
    rms = np.degrees(np.sqrt(np.mean(np.square(err), axis=0)))
    rms_raw = np.degrees(np.sqrt(np.mean(np.square(raw), axis=0)))
    assert np.all(rms < 1.0), rms
    assert np.all(rms < 0.3 * rms_raw), (rms, rms_raw)


def test_the_torso_moving_on_a_flat_sole_is_not_taken_for_tilt():
    """The torso rocks 2 degrees in pitch on a flat sole: with its rate relative to the sole
    removed from the gyro's, the estimate stays flat; the thesis' "torso parallel to the
    sole" would read the rocking (1.4 degrees RMS) as tilt."""
    imu = Imu(3)
    est = AttitudeEstimator(T)
    stand(est, imu, 1.2)

    def flat(t: float) -> tuple[float, float]:
        return 0.0, 0.0

    pitch = []
    for i in range(1000):
        t = i * T
        frame = imu.frame(t, torso_in_ground(t, flat), body_rate(t, flat), walking_accel(t))
        pitch.append(est.step(frame, torso_in_sole(t), "left").pitch)
    rms = math.degrees(float(np.sqrt(np.mean(np.square(pitch)))))
    assert rms < 0.5, rms


def test_gyro_offset_calibration_recovers_offset_and_waits_for_stillness():
    imu = Imu(4)
    est = AttitudeEstimator(T)
    rot = torso_in_sole(0.0)
    # 0.8 s of swaying while "standing": never still long enough.
    for i in range(80):
        rate = np.array([0.3 * math.sin(0.3 * i), 0.2, 0.0])
        est.step(imu.frame(i * T, rot, rate, np.zeros(3), DOUBLE), rot, "left", standing=True)
    assert not est.calibrated
    # Still for 0.99 s: not yet; one more cycle completes the 1 s window.
    for i in range(99):
        est.step(imu.frame(i * T, rot, np.zeros(3), np.zeros(3), DOUBLE), rot, "left",
                 standing=True)
    assert not est.calibrated
    e = est.step(imu.frame(1.0, rot, np.zeros(3), np.zeros(3), DOUBLE), rot, "left",
                 standing=True)
    assert e.calibrated
    # 100 samples of 0.005 rad/s noise: the mean is good to 4 sigma = 0.002 rad/s.
    np.testing.assert_allclose(est.calibration.gyro_offset, GYRO_OFFSET, atol=0.002)
    # x/y accelerometer offset: within one quantisation step (the dither is small).
    np.testing.assert_allclose(est.calibration.accel_offset[:2], ACCEL_OFFSET[:2], atol=QUANT)
    # Cycles not flagged as standing never recalibrate.
    before = est.calibration
    est.step(imu.frame(1.1, rot, np.zeros(3), np.zeros(3), DOUBLE), rot, "left")
    assert est.calibration is before


def test_double_contact_resets_frontal_drift():
    """Flat walking with an uncorrected gyro offset: the frontal estimate drifts unless
    double contact (3 cycles at each 250 ms exchange) pulls it to zero (thesis 5.2)."""
    residual = np.array([0.01, 0.0, 0.0])  # [rad/s] offset left after calibration

    def run(with_double: bool) -> float:
        imu = Imu(5, gyro_offset=residual)
        est = AttitudeEstimator(T, calibration=Calibration(np.zeros(3), ACCEL_OFFSET))
        worst = 0.0
        for i in range(1500):
            t = i * T
            rot = torso_in_sole(0.0)
            fsr = DOUBLE if (with_double and i % 25 < 3) else SINGLE
            e = est.step(imu.frame(t, rot, np.zeros(3), walking_accel(t), fsr), rot, "left")
            if t > 5.0:
                worst = max(worst, abs(e.roll))
        return math.degrees(worst)

    drift = run(False)
    reset = run(True)
    assert drift > 2.0
    assert reset < 0.5
    assert reset < 0.2 * drift


def test_double_contact_threshold_is_per_foot():
    est = AttitudeEstimator(T, calibration=Calibration(np.zeros(3), np.zeros(3)))
    rot = np.eye(3)
    thr = est.config.contact_force_threshold
    frame = SensorFrame(time=0.0, joint_positions=np.zeros(26), gyro=np.zeros(3),
                        accel=[0.0, 0.0, G], fsr=np.r_[np.full(4, thr / 4 * 0.9),
                                                        np.full(4, 20.0)])
    assert not est.step(frame, rot, "left").double_contact
    frame = SensorFrame(time=0.0, joint_positions=np.zeros(26), gyro=np.zeros(3),
                        accel=[0.0, 0.0, G], fsr=np.r_[np.full(4, thr / 4 * 1.1),
                                                        np.full(4, 20.0)])
    assert est.step(frame, rot, "left").double_contact
    # the thesis' rule: both feet touching is enough, even a sole rocking on one edge
    on_edge = np.r_[[12.0, 0.2, 12.0, 0.3], np.full(4, 6.0)]  # FL, FR, RL, RR per foot
    frame = SensorFrame(time=0.0, joint_positions=np.zeros(26), gyro=np.zeros(3),
                        accel=[0.0, 0.0, G], fsr=on_edge)
    assert est.step(frame, rot, "left").double_contact
    nan_fsr = np.r_[np.full(4, np.nan), np.full(4, 20.0)]
    frame = SensorFrame(time=0.0, joint_positions=np.zeros(26), gyro=np.zeros(3),
                        accel=[0.0, 0.0, G], fsr=nan_fsr)
    e = est.step(frame, rot, "left")
    assert not e.double_contact and not e.held


def test_missing_readings_hold_estimate_and_flag_repeated_dropouts():
    imu = Imu(6)
    est = AttitudeEstimator(T, calibration=Calibration(GYRO_OFFSET, np.zeros(3)))
    rot = np.eye(3)
    for i in range(50):
        est.step(imu.frame(i * T, rot_y(0.05), np.zeros(3), np.zeros(3)), rot, "left")
    good = est.last
    limit = est.config.max_consecutive_dropouts
    bad = SensorFrame(time=0.5, joint_positions=np.zeros(26), gyro=[np.nan, 0.0, 0.0],
                      accel=[0.0, 0.0, G], fsr=SINGLE)
    for n in range(1, limit + 2):
        e = est.step(bad if n % 2 else None, rot, "left")
        assert e.held and e.roll == good.roll and e.pitch == good.pitch
        assert e.pitch_rate == good.pitch_rate
        assert e.consecutive_dropouts == n
        assert e.sensors_lost == (n >= limit)
        assert all(math.isfinite(v) for v in (e.roll, e.pitch, e.roll_std, e.pitch_std))
    # NaN kinematics is a dropout too.
    e = est.step(imu.frame(0.6, rot_y(0.05), np.zeros(3), np.zeros(3)),
                 np.full((3, 3), np.nan), "left")
    assert e.held
    # A good reading clears the consecutive count; the covariance grew meanwhile.
    e = est.step(imu.frame(0.7, rot_y(0.05), np.zeros(3), np.zeros(3)), rot, "left")
    assert not e.held and not e.sensors_lost and e.consecutive_dropouts == 0
    assert e.total_dropouts == limit + 2
    # A missing gyro z is not a dropout.
    frame = SensorFrame(time=0.8, joint_positions=np.zeros(26), gyro=[0.0, 0.0, np.nan],
                        accel=[0.0, 0.0, G], fsr=SINGLE)
    assert not est.step(frame, rot, "left").held


def test_intermittent_dropouts_raise_flag_through_window():
    imu = Imu(7)
    cfg = AttitudeConfig()
    est = AttitudeEstimator(T, cfg, calibration=Calibration(GYRO_OFFSET, np.zeros(3)))
    rot = np.eye(3)
    flags = []
    for i in range(100):
        frame = None if i % 4 == 0 else imu.frame(i * T, rot, np.zeros(3), np.zeros(3))
        flags.append(est.step(frame, rot, "left").sensors_lost)
    # Never 5 in a row, but 25 in 100 cycles >= 20.
    assert flags[4 * (cfg.max_dropouts_in_window - 1)]
    assert not any(flags[: 4 * (cfg.max_dropouts_in_window - 1)])


def test_plane_filter_equals_textbook_matrix_kalman_filter():
    """Scalar sequential updates == (2.68)-(2.72) with H = I and diagonal R."""
    rng = np.random.default_rng(8)
    sigma_a, r_angle, r_rate = 10.0, 0.08**2, 0.02**2
    f = _PlaneFilter(T, sigma_a)
    f.init(0.01, 0.0, 0.05, 0.01)
    a = np.array([[1.0, T], [0.0, 1.0]])
    g = np.array([[T * T / 2.0], [T]])
    q = sigma_a**2 * (g @ g.T)
    x = np.array([0.01, 0.0])
    p = np.diag([0.05, 0.01])
    r = np.diag([r_angle, r_rate])
    for _ in range(200):
        z = rng.normal(0.0, [0.1, 0.3])
        f.predict()
        f.update(z[0], r_angle, z[1], r_rate)
        x = a @ x
        p = a @ p @ a.T + q
        k = p @ np.linalg.inv(p + r)
        x = x + k @ (z - x)
        p = (np.eye(2) - k) @ p
        np.testing.assert_allclose([f.angle, f.rate], x, atol=1e-12)
        np.testing.assert_allclose([[f.p00, f.p01], [f.p01, f.p11]], p, atol=1e-12)


def test_tilt_signs_follow_frame_conventions():
    """Toe-down sole -> positive pitch; left edge up -> positive roll."""
    est = AttitudeEstimator(T, calibration=Calibration(np.zeros(3), np.zeros(3)))
    toe_down = rot_y(0.1)
    toe = toe_down @ np.array([0.1, 0.0, 0.0])
    assert toe[2] < 0.0
    f = toe_down.T @ np.array([0.0, 0.0, G])
    frame = SensorFrame(time=0.0, joint_positions=np.zeros(26), gyro=np.zeros(3), accel=f,
                        fsr=SINGLE)
    e = est.step(frame, np.eye(3), "left")
    assert e.pitch == pytest.approx(0.1, abs=1e-9)
    est.reset()
    left_up = rot_x(0.1)
    assert (left_up @ np.array([0.0, 0.05, 0.0]))[2] > 0.0
    frame = SensorFrame(time=0.0, joint_positions=np.zeros(26), gyro=np.zeros(3),
                        accel=left_up.T @ np.array([0.0, 0.0, G]), fsr=SINGLE)
    assert est.step(frame, np.eye(3), "left").roll == pytest.approx(0.1, abs=1e-9)


def test_bad_inputs_raise():
    with pytest.raises(InvalidInput, match="period"):
        AttitudeEstimator(0.0)
    with pytest.raises(InvalidInput, match="gyro_rate_noise"):
        AttitudeConfig(gyro_rate_noise=-1.0)
    with pytest.raises(InvalidInput, match="max_consecutive_dropouts"):
        AttitudeConfig(max_consecutive_dropouts=0)
    with pytest.raises(InvalidInput, match="gyro_offset"):
        Calibration(np.zeros(2), np.zeros(3))
    est = AttitudeEstimator(T)
    frame = SensorFrame(time=0.0, joint_positions=np.zeros(26), gyro=np.zeros(3),
                        accel=[0.0, 0.0, G], fsr=SINGLE)
    with pytest.raises(InvalidInput, match="support"):
        est.step(frame, np.eye(3), "middle")
    with pytest.raises(InvalidInput, match="torso_in_support"):
        est.step(frame, np.eye(2), "left")
    with pytest.raises(InvalidInput, match="sole_outline must have shape"):
        ground_from_support(0.0, 0.0, np.zeros((4, 3)))
    with pytest.raises(InvalidInput, match="sole_outline must be finite"):
        ground_from_support(0.0, 0.0, [[0.0, np.nan]])
    with pytest.raises(InvalidInput, match="roll and pitch"):
        estimated_poses_in_ground(NaoModel.default().forward_kinematics(None), np.nan, 0.0,
                                  NaoModel.default())


def test_accepts_4x4_pose_and_switches_support():
    est = AttitudeEstimator(T, calibration=Calibration(np.zeros(3), np.zeros(3)))
    pose = np.eye(4)
    pose[:3, :3] = rot_y(0.05)
    f = rot_y(0.05).T @ np.array([0.0, 0.0, G])  # torso pitched on a flat sole
    frame = SensorFrame(time=0.0, joint_positions=np.zeros(26), gyro=np.zeros(3), accel=f,
                        fsr=SINGLE)
    e = est.step(frame, pose, "right")
    assert e.support == "right" and e.pitch == pytest.approx(0.0, abs=1e-9)


# ---------------------------------------------------------------------- poses in the ground
def test_ground_poses_rock_on_the_right_edge():
    model = NaoModel.default()
    fk = model.forward_kinematics(None, support="left")
    outline = model.foot.sole_outline("left")
    for roll, pitch in [(0.0, 0.1), (0.0, -0.1), (0.08, 0.0), (-0.08, 0.0), (0.05, -0.07)]:
        poses = estimated_poses_in_ground(fk, roll, pitch, model)
        g_s = poses.ground_from_support
        pts = np.c_[outline, np.zeros(len(outline)), np.ones(len(outline))] @ g_s.T
        assert np.min(pts[:, 2]) == pytest.approx(0.0, abs=1e-12)
        pivot_in_sole = np.r_[outline[np.argmin(pts[:, 2])], 0.0]
        # The sole pivots on its lowest outline point, which stays on the ground plane.
        rotation = rot_y(pitch) @ rot_x(roll)
        com_ref = rotation @ fk.com - np.array([0.0, 0.0, (rotation @ pivot_in_sole)[2]])
        np.testing.assert_allclose(poses.com, com_ref, atol=1e-12)
        # Rigid: distances between the CoM and each sole origin are preserved.
        for side in ("left", "right"):
            d_est = np.linalg.norm(poses.com - poses.sole[side][:3, 3])
            d_fk = np.linalg.norm(fk.com - fk.sole[side][:3, 3])
            assert d_est == pytest.approx(d_fk, abs=1e-12)
        np.testing.assert_allclose(poses.torso[:3, :3], rotation @ fk.torso[:3, :3], atol=1e-12)
    # Toe down: the toe is on the ground, the heel up.
    g_s = ground_from_support(0.0, 0.1, outline)
    toe = g_s @ np.array([model.foot.toe_x, 0.0, 0.0, 1.0])
    heel = g_s @ np.array([model.foot.heel_x, 0.0, 0.0, 1.0])
    assert toe[2] < 0.002 and heel[2] > 0.01
    np.testing.assert_allclose(ground_from_support(0.0, 0.0, outline), np.eye(4), atol=1e-15)


def test_an_imu_frozen_while_the_joints_move_counts_as_missing():
    """Readings repeated bit for bit while the joints change are a frozen IMU (3 cycles);
    repeats while the robot is still (a noise-free synthetic robot) are not, so such a robot
    still calibrates."""
    est = AttitudeEstimator(T)
    rot = np.eye(3)

    def frame(k: int, joints: float) -> SensorFrame:
        return SensorFrame(time=k * T, joint_positions=np.full(26, joints),
                           gyro=np.zeros(3), accel=np.array([0.0, 0.0, G]), fsr=DOUBLE)

    moving = [est.step(frame(k, 0.001 * k), rot, "left") for k in range(10)]
    assert [e.held for e in moving] == [False] * 3 + [True] * 7
    assert moving[-1].imu_frozen and moving[-1].consecutive_dropouts == 7
    assert moving[-1].sensors_lost
    still = [est.step(frame(k, 0.0), rot, "left", standing=True) for k in range(10, 200)]
    assert still[0].imu_frozen  # the joints still changed once, to 0
    assert not still[1].imu_frozen and not still[1].held
    assert est.calibrated
