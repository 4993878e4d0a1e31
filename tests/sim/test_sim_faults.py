"""Simulated sensor faults: their checks, what each does to a frame, their seeds and events,
and the walking engine on the simulated robot with lost frames and a dead IMU."""

from __future__ import annotations

import math

import numpy as np
import pytest
from sim_helpers import MODEL

from naogait.balance.supervisor import LoopMode
from naogait.engine import WalkConfig, WalkEngine
from naogait.errors import InvalidInput
from naogait.signals import SensorFrame
from naogait.sim import Simulation, walk_config_for
from naogait.sim.faults import (
    DeadFsr,
    FrameDrops,
    GyroSaturation,
    ImuDeath,
    ImuSpikes,
    SensorFaults,
    StaleFrames,
)
from naogait.sim.plant import Event


class Host:
    """The two members of the plant a fault injector uses: the clock and the event record."""

    def __init__(self) -> None:
        self.time = 0.0
        self.events: list[Event] = []

    def record_event(self, kind: str, detail: str = "") -> None:
        self.events.append(Event(self.time, kind, detail))


def frame(k: int) -> SensorFrame:
    """A frame whose every reading changes with ``k``."""
    rng = np.random.default_rng(k)
    return SensorFrame(time=0.01 * k, joint_positions=rng.normal(0, 0.1, 26),
                       gyro=rng.normal(0, 0.1, 3), accel=np.array([0.0, 0.0, 9.81])
                       + rng.normal(0, 0.1, 3), fsr=rng.uniform(0, 10, 8),
                       torso_angles=rng.normal(0, 0.05, 2))  # fmt: skip


def inject(faults: SensorFaults, n: int, seed: int = 0):
    """Frames 0..n-1 through the faults: (frames out, masks, host)."""
    host = Host()
    injector = faults.injector(seed)
    out, masks = [], []
    for k in range(n):
        host.time = 0.01 * k
        out.append(injector.apply(host, frame(k)))
        masks.append(injector.mask)
    injector.finish(host)
    return out, masks, host


@pytest.mark.parametrize("make, match", [
    (lambda: FrameDrops(-0.05), "FrameDrops.rate"),
    (lambda: FrameDrops(1.5), "FrameDrops.rate"),
    (lambda: StaleFrames(math.nan), "StaleFrames.rate"),
    (lambda: FrameDrops(0.1, start=2.0, end=1.0), "FrameDrops.end must be after start"),
    (lambda: FrameDrops(0.1, start=-1.0), r"FrameDrops.start \[s\]"),
    (lambda: DeadFsr("LFsrXX"), "DeadFsr.sensor must be one of"),
    (lambda: DeadFsr(8), "DeadFsr.sensor must be an index 0-7"),
    (lambda: DeadFsr(0, value=-1.0), r"DeadFsr.value \[N\]"),
    (lambda: GyroSaturation(0.0), "GyroSaturation.limit"),
    (lambda: ImuSpikes(0.1, gyro=-1.0), "ImuSpikes.gyro"),
    (lambda: ImuDeath(1.0, mode="melted"), "ImuDeath.mode must be one of"),
    (lambda: SensorFaults([object()]), "faults must be FrameDrops"),
    (lambda: SensorFaults([], seed=-3), "SensorFaults.seed"),
])  # fmt: skip
def test_bad_faults_get_a_clear_error(make, match) -> None:
    with pytest.raises(InvalidInput, match=match):
        make()


def test_frame_drops_lose_about_their_rate_and_name_themselves() -> None:
    out, masks, host = inject(SensorFaults([FrameDrops(0.05)]), 4000)
    lost = sum(f is None for f in out)
    assert 4000 * 0.05 - 4 * math.sqrt(4000 * 0.05) < lost < 4000 * 0.05 + 4 * math.sqrt(200)
    assert [bool(m) for m in masks] == [f is None for f in out]
    assert [e.kind for e in host.events] == ["fault_start", "fault_end"]
    assert host.events[0].detail == "frame_drops: rate 0.05, seed 0"
    assert host.events[1].detail == f"frame_drops: {lost} frames changed"


def test_the_same_seed_draws_the_same_faults_and_another_fault_does_not_change_them() -> None:
    a, _, _ = inject(SensorFaults([FrameDrops(0.1)]), 500, seed=4)
    b, _, _ = inject(SensorFaults([FrameDrops(0.1)]), 500, seed=4)
    c, _, _ = inject(SensorFaults([FrameDrops(0.1)]), 500, seed=5)
    d, _, _ = inject(SensorFaults([FrameDrops(0.1), DeadFsr(3)]), 500, seed=4)
    lost = [f is None for f in a]
    assert lost == [f is None for f in b] == [f is None for f in d]
    assert lost != [f is None for f in c]
    # The collection's own seed overrides the simulation's.
    e, _, _ = inject(SensorFaults([FrameDrops(0.1)], seed=4), 500, seed=99)
    assert lost == [f is None for f in e]


def test_a_stale_frame_is_the_last_delivered_frame_again() -> None:
    out, masks, _ = inject(SensorFaults([StaleFrames(0.3)]), 300)
    stale = [k for k in range(1, 300) if masks[k]]
    assert 40 < len(stale) < 140
    for k in stale:
        assert out[k] is out[k - 1]
        assert out[k].time < 0.01 * k - 1e-12
    fresh = [k for k in range(300) if not masks[k]]
    assert all(out[k].time == pytest.approx(0.01 * k) for k in fresh)


def test_a_window_limits_a_fault_in_time() -> None:
    out, _, host = inject(SensorFaults([FrameDrops(1.0, start=1.0, end=2.0)]), 300)
    lost = [k for k, f in enumerate(out) if f is None]
    assert lost == list(range(100, 200))
    assert [(e.kind, round(e.time, 2)) for e in host.events] == [("fault_start", 1.0),
                                                                  ("fault_end", 2.0)]


def test_sensor_faults_change_only_their_readings() -> None:
    out, _, host = inject(SensorFaults([DeadFsr("RFsrRL"), GyroSaturation(0.05)]), 50)
    for k, f in enumerate(out):
        ref = frame(k)
        assert f.fsr[6] == 0.0
        np.testing.assert_array_equal(np.delete(f.fsr, 6), np.delete(ref.fsr, 6))
        np.testing.assert_array_equal(f.gyro, np.clip(ref.gyro, -0.05, 0.05))
        np.testing.assert_array_equal(f.joint_positions, ref.joint_positions)
        np.testing.assert_array_equal(f.accel, ref.accel)
    assert host.events[0].detail == "dead_fsr: RFsrRL reads 0 N, seed 0"


def test_an_imu_spike_moves_one_axis_by_its_size_for_one_cycle() -> None:
    out, masks, _ = inject(SensorFaults([ImuSpikes(0.2, gyro=5.0, accel=30.0)]), 400)
    spiked = 0
    for k, f in enumerate(out):
        diff = np.r_[f.gyro - frame(k).gyro, f.accel - frame(k).accel]
        changed = np.nonzero(diff)[0]
        assert bool(masks[k]) == (len(changed) == 1)
        if len(changed):
            spiked += 1
            axis = changed[0]
            assert abs(diff[axis]) == pytest.approx(5.0 if axis < 3 else 30.0)
    assert 40 < spiked < 130


@pytest.mark.parametrize("mode", ["frozen", "zero", "nan"])
def test_a_dead_imu_reads_its_mode_from_its_death_on(mode) -> None:
    out, _, _ = inject(SensorFaults([ImuDeath(0.5, mode=mode)]), 100)
    for k in range(50):
        np.testing.assert_array_equal(out[k].gyro, frame(k).gyro)
    before = frame(49)
    for k in range(50, 100):
        f = out[k]
        imu = np.r_[f.gyro, f.accel, f.torso_angles]
        if mode == "frozen":
            np.testing.assert_array_equal(
                imu, np.r_[before.gyro, before.accel, before.torso_angles])
        elif mode == "zero":
            assert np.all(imu == 0.0)
        else:
            assert np.all(np.isnan(imu))
        np.testing.assert_array_equal(f.joint_positions, frame(k).joint_positions)


def test_transport_faults_act_after_the_sensor_faults() -> None:
    # Given first, the drops still act last: a dropped frame stays dropped, and a stale
    # frame repeats the frame as the sensor faults left it.
    out, _, _ = inject(SensorFaults([FrameDrops(0.2), StaleFrames(0.2), DeadFsr(0)]), 300)
    assert any(f is None for f in out)
    assert all(f.fsr[0] == 0.0 for f in out if f is not None)


# ------------------------------------------------------------------ on the simulated robot
def walk(seed: int, faults, duration: float = 20.0, vx: float = 0.15):
    """The default engine walking at ``vx`` on the thesis robot, with the loop modes."""
    engine = WalkEngine(MODEL, walk_config_for("thesis", WalkConfig()))
    sim = Simulation(MODEL, preset="thesis", seed=seed, period=engine.period)
    modes: list[LoopMode] = []
    res = sim.run(engine, duration, command=(vx, 0.0, 0.0), faults=faults,
                  on_cycle=lambda s, f, c: modes.append(engine.mode))
    return res, modes, engine


def test_walking_through_five_percent_lost_frames_keeps_the_loop_and_the_walk() -> None:
    """Seeds 0-2, 20 s at 0.15 m/s, 5 % of the frames lost.

    The loop stays closed, no bad command, the walk goes on. At most one of the three
    robots may fall: the undisturbed gait itself falls now and then in walks this long
    (training seeds 0-9, 20 s at 0.15 m/s: 1 fall in 10 with the thesis' swing and none
    with the engine's; with the frames lost, none and 1, seed 2 at 16.9 s), and this test
    is about the dropouts, not about that rate.
    """
    falls = []
    for seed in (0, 1, 2):
        res, modes, _ = walk(seed, [FrameDrops(0.05)])
        lost = int(np.count_nonzero(res.log["frame_faults"]))
        assert 0.03 * len(modes) < lost < 0.07 * len(modes)
        assert np.all(np.isnan(res.log["meas_gyro"][res.log["frame_faults"] > 0]))
        assert res.bad_commands == 0
        # The dropouts stay below the estimator's limits: the loop stays closed once it
        # closed, until a detected fall.
        after = modes[modes.index(LoopMode.CLOSED_LOOP):]
        if LoopMode.FALLEN in after:
            assert res.fell
            after = after[:after.index(LoopMode.FALLEN)]
        assert all(m is LoopMode.CLOSED_LOOP for m in after)
        falls.append(res.fell)
        if not res.fell:
            assert res.forward_distance > 0.5 * 0.15 * (20.0 - 2.0)
    assert sum(falls) <= 1, falls


@pytest.mark.parametrize("mode", ["frozen", "zero", "nan"])
def test_a_dead_imu_in_mid_walk_opens_the_loop_and_the_robot_walks_on(mode) -> None:
    """The documented safe behaviour (docs/reliability.md): within 0.1 s of the death the
    supervisor is in ``sensors_lost``, the balance controllers are off and the gait goes on
    open loop, for good (a dead board never delivers the second of good readings that would
    close the loop again)."""
    death = 8.0
    res, modes, engine = walk(0, [ImuDeath(death, mode=mode)], duration=16.0)
    k = round(death / 0.01)
    assert modes[k - 1] is LoopMode.CLOSED_LOOP
    assert all(m is LoopMode.SENSORS_LOST for m in modes[k + 10:])
    assert not res.fell, res.events
    assert res.bad_commands == 0
    assert np.all(np.isfinite(res.log["cmd_positions"]))
    events = [e for e in res.events if e.kind.startswith("fault")]
    assert [(e.kind, e.time) for e in events] == [("fault_start", death),
                                                  ("fault_end", res.duration)]
    assert events[0].detail == f"imu_death: reads {mode}, seed 0"
    assert engine.telemetry is not None and not engine.telemetry.closed_loop
