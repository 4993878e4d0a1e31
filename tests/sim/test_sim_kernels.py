"""The simulator's compiled kernels against the Python code they transcribe, bit for bit.

``naogait._kernels.foot_contacts`` (:meth:`naogait.sim.sensors.TrueSensors.contacts`) and
``naogait._kernels.sensor_readings`` (:meth:`naogait.sim.sensor_path.SensorPath.read`):
each is run beside its Python path on the states of a walk with a push, on states with
feet in the air, and on perturbed states with special values (NaN, infinities, signed
zeros) in the readings they take; every float must be the same, the sign of a zero and a
NaN included.
"""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest

import naogait.sim.sensor_path as sensor_path
import naogait.sim.sensors as sensors
from naogait.engine import WalkEngine
from naogait.model import NaoModel
from naogait.native import kernels
from naogait.sim import Push, Simulation, walk_config_for

pytestmark = pytest.mark.skipif(kernels is None, reason="naogait._kernels is not built")

SPECIALS = [0.0, -0.0, 1e-300, -1e-300, math.nan, math.inf, -math.inf]


def bits(values) -> np.ndarray:
    """The float64 bit patterns (NaN payloads and the sign of zero count)."""
    return np.asarray(values, dtype=float).view(np.uint64)


def _same_contact(a, b) -> None:
    for name in ("force", "cop_world", "cop_in_sole", "fsr", "zmp_world"):
        np.testing.assert_array_equal(bits(getattr(a, name)), bits(getattr(b, name)),
                                      err_msg=name)  # fmt: skip
        assert not getattr(a, name).flags.writeable
    assert (a.other_contact, a.ball_contact) == (b.other_contact, b.ball_contact)


def _python_contacts(truth, d, monkeypatch):
    with monkeypatch.context() as m:
        m.setattr(sensors, "_kernels", None)
        return truth.contacts(d)


@pytest.fixture(scope="module")
def walk_states():
    """MjData copies along a walk with a push: double and single support, the push."""
    model = NaoModel.default()
    engine = WalkEngine(model, walk_config_for("thesis"))
    sim = Simulation(model, preset="thesis", seed=3, period=engine.period)
    states = []
    cycles = [0]

    def keep(s, _frame, _command) -> None:
        cycles[0] += 1
        if cycles[0] % 7 == 0:
            states.append(copy.copy(s.mj_data))

    sim.run(engine, 4.0, command=(0.1, 0.0, 0.0), on_cycle=keep,
            disturbances=[Push(2.5, impulse=2.0, direction="left")])  # fmt: skip
    return sim, states


def test_compiled_contacts_equal_the_python_contacts_along_a_walk(walk_states, monkeypatch):
    sim, states = walk_states
    truth = sim.truth
    in_air = 0
    for d in states:
        ref = _python_contacts(truth, d, monkeypatch)
        _same_contact(truth.contacts(d), ref)
        in_air += int((ref.force == 0.0).any())
    assert in_air > 10  # single support was among them


def test_compiled_contacts_equal_the_python_contacts_with_special_readings(walk_states,
                                                                          monkeypatch):
    sim, states = walk_states
    truth, ix = sim.truth, sim.truth.ix
    rng = np.random.default_rng(5)
    for trial in range(300):
        d = copy.copy(states[trial % len(states)])
        for k in range(2):  # found, force, centroid and the sole's pose
            a = ix.sole_contact_adr[k]
            for j in rng.choice(7, size=rng.integers(1, 4), replace=False):
                d.sensordata[a + j] = rng.choice([*SPECIALS, -1.0, 1e-7, rng.normal()])
            site = truth.sole_sites[k]
            if trial % 5 == 0:
                d.site_xmat[site, rng.integers(9)] = rng.choice(SPECIALS)
        if trial % 4 == 0:
            d.sensordata[ix.robot_floor_adr] = rng.choice([0.0, 1.0, 2.0, 3.0])
            d.sensordata[ix.ball_contact_adr] = rng.choice([0.0, 1.0, math.nan])
        _same_contact(truth.contacts(d), _python_contacts(truth, d, monkeypatch))


def test_foot_contacts_declines_what_it_cannot_read(walk_states):
    sim, states = walk_states
    d, truth = states[0], sim.truth
    out = np.empty(23)
    args = (d.sensordata, d.site_xpos, d.site_xmat, truth._kernel_layout, truth._kernel_pinv)
    assert kernels.foot_contacts(out, *args) is not None
    assert kernels.foot_contacts(np.empty(22), *args) is None  # too short
    assert kernels.foot_contacts(np.empty(23, dtype=np.float32), *args) is None
    read_only = np.empty(23)
    read_only.setflags(write=False)
    assert kernels.foot_contacts(read_only, *args) is None
    layout = (10**6, *truth._kernel_layout[1:])  # an address outside sensordata
    assert kernels.foot_contacts(out, *args[:3], layout, args[4]) is None
    with pytest.raises(TypeError):
        kernels.foot_contacts(out, *args[:4], args[4][:-1])


def _paths(preset: str, seed: int):
    """A compiled and a Python sensor path of one simulated robot, the same seeds."""
    model = NaoModel.default()
    sim = Simulation(model, preset=preset, seed=seed)
    compiled = sim.sensor_path
    python = copy.deepcopy(compiled)
    python._kernel_args = None
    return sim, compiled, python


def _same_frame(a, b) -> None:
    for name in ("joint_positions", "gyro", "accel", "fsr", "torso_angles"):
        np.testing.assert_array_equal(bits(getattr(a, name)), bits(getattr(b, name)),
                                      err_msg=name)  # fmt: skip
    assert a.time == b.time


@pytest.mark.parametrize("preset", ["thesis", "harsh"])
def test_compiled_readings_equal_the_python_readings_along_a_walk(walk_states, preset):
    _, states = walk_states
    sim, compiled, python = _paths(preset, 11)
    assert compiled._kernel_args is not None  # the usual case applies to these presets
    truth = sim.truth
    for k, d in enumerate(states):
        contacts = truth.contacts(d)
        _same_frame(compiled.read(d, contacts, 0.01 * k), python.read(d, contacts, 0.01 * k))


def test_compiled_readings_equal_the_python_readings_with_special_values(walk_states):
    _, states = walk_states
    sim, compiled, python = _paths("thesis", 12)
    truth, ix = sim.truth, sim.truth.ix
    rng = np.random.default_rng(8)
    for trial in range(400):
        d = copy.copy(states[trial % len(states)])
        span = truth.joint_groups[0]
        if trial % 2 == 0:
            d.qpos[rng.integers(span.start, span.stop)] = rng.choice(SPECIALS)
        imu = [ix.gyro_adr + j for j in range(3)] + [ix.accel_adr + j for j in range(3)]
        for j in rng.choice(imu, size=rng.integers(0, 3), replace=False):
            d.sensordata[j] = rng.choice([*SPECIALS, 1e3, -1e3])
        contacts = truth.contacts(d)
        if trial % 3 == 0:  # true FSR loads at the dead band, special or negative
            fsr = np.array(contacts.fsr)
            fsr[rng.integers(8)] = rng.choice([*SPECIALS, -1.0])
            fsr[rng.integers(8)] = compiled.errors.fsr_deadband[0]
            fsr.setflags(write=False)
            contacts = sensors._foot_contact(np.concatenate(
                [contacts.force, contacts.cop_world.ravel(), contacts.cop_in_sole.ravel(),
                 fsr, contacts.zmp_world]), contacts.other_contact, contacts.ball_contact)
        if trial % 50 == 0:  # the inertial board starts again
            compiled.restart_board()
            python.restart_board()
        _same_frame(compiled.read(d, contacts, 0.01 * trial),
                    python.read(d, contacts, 0.01 * trial))  # fmt: skip


def test_declined_readings_take_the_python_path_with_the_same_draws(walk_states):
    """FSR loads that are not a float64 vector: the same frames and noise stream."""
    _, states = walk_states
    sim, compiled, python = _paths("thesis", 13)
    truth = sim.truth
    for k, d in enumerate(states[:20]):
        contacts = truth.contacts(d)
        as_ints = copy.copy(contacts)
        object.__setattr__(as_ints, "fsr", np.rint(contacts.fsr).astype(np.int64))
        plain = copy.copy(contacts)
        object.__setattr__(plain, "fsr", np.rint(contacts.fsr))
        _same_frame(compiled.read(d, as_ints, 0.01 * k), python.read(d, plain, 0.01 * k))


def test_sensor_readings_apply_only_to_the_usual_case():
    model = NaoModel.default()
    assert Simulation(model, preset="ideal").sensor_path._kernel_args is None
    assert Simulation(model, preset="thesis").sensor_path._kernel_args is not None


def test_a_compiled_walk_is_the_python_walk(monkeypatch):
    """Two closed-loop walks, compiled and Python simulator kernels: the same final state."""
    model = NaoModel.default()

    def walk() -> np.ndarray:
        engine = WalkEngine(model, walk_config_for("thesis"))
        sim = Simulation(model, preset="thesis", seed=4, period=engine.period)
        sim.run(engine, 2.5, command=(0.1, 0.0, 0.0))
        return np.concatenate([sim.mj_data.qpos, sim.mj_data.qvel])

    compiled = walk()
    monkeypatch.setattr(sensors, "_kernels", None)
    monkeypatch.setattr(sensor_path, "_kernels", None)
    python = walk()
    np.testing.assert_array_equal(bits(compiled), bits(python))


def test_an_infinite_gyro_reading_fails_alike_in_both_paths(walk_states):
    """With an unbounded gyro the board's angle can become infinite; its next update then
    takes the cosine of an infinity, which Python's math refuses (ValueError): so must the
    compiled path, and until then both give the same frames."""
    from dataclasses import replace

    from naogait.sim.gap import thesis

    _, states = walk_states
    model = NaoModel.default()
    gap = thesis()
    gap = replace(gap, imu=replace(gap.imu, gyro_range=math.inf))
    sim = Simulation(model, preset=gap, seed=14)
    compiled = sim.sensor_path
    python = copy.deepcopy(compiled)
    python._kernel_args = None
    assert compiled._kernel_args is not None  # the accelerometer's range is finite
    truth, ix = sim.truth, sim.truth.ix
    outcomes = []
    for k, state in enumerate(states[:6]):
        d = copy.copy(state)
        if k == 2:
            d.sensordata[ix.gyro_adr] = math.inf
        contacts = truth.contacts(d)
        results = []
        for path in (compiled, python):
            try:
                results.append(path.read(d, contacts, 0.01 * k))
            except ValueError as error:
                results.append(str(error))
        if isinstance(results[0], str) or isinstance(results[1], str):
            assert results[0] == results[1] == "math domain error"
            outcomes.append("error")
        else:
            _same_frame(*results)
            outcomes.append("frame")
    assert "error" in outcomes and outcomes[0] == "frame"
