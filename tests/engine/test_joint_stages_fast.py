"""The scalar fast paths of the joint-command end of the cycle against their numpy formulas.

The swing sole's roll (eq. (1) of :mod:`naogait.balance.swing_levelling`) from the last row
of the product only, the clip of the joint command, and the telemetry record built from one
array per cycle: each against the numpy expression it replaces, on random inputs or on a
closed-loop walk.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from naogait.engine import WalkEngine
from naogait.engine.stages.joints import _clipped, ground_roll
from naogait.engine.telemetry import WalkTelemetry, _telemetry
from naogait.model import NaoModel
from naogait.model.transforms import matrix_from_rpy, roll_pitch, rot_x, rot_y
from naogait.sim import Simulation, walk_config_for


def _rotation(rng: np.random.Generator) -> np.ndarray:
    return matrix_from_rpy(*rng.uniform(-math.pi, math.pi, 3))[:3, :3]


def test_ground_roll_is_the_roll_of_the_whole_product() -> None:
    rng = np.random.default_rng(0)
    for _ in range(500):
        roll, pitch = rng.uniform(-0.5, 0.5, 2)
        support_torso, torso_swing = _rotation(rng), _rotation(rng)
        # the numpy formula of the stage before: sole_in_ground() @ rot @ torso_swing
        expected = roll_pitch(rot_y(pitch) @ rot_x(roll) @ support_torso @ torso_swing)[0]
        fast = ground_roll(roll, pitch, support_torso.tolist(),
                           tuple(torso_swing.ravel().tolist()))
        assert fast == pytest.approx(expected, abs=1e-12)


def test_the_clip_equals_np_clip_and_keeps_the_positions_within_limits() -> None:
    rng = np.random.default_rng(1)
    lower, upper = -rng.uniform(0.1, 2.0, 26), rng.uniform(0.1, 2.0, 26)
    for scale in (0.05, 3.0):
        positions = rng.normal(0.0, scale, 26)
        before = positions.copy()
        out = _clipped(positions, lower, upper)
        np.testing.assert_array_equal(out, np.clip(positions, lower, upper))
        inside = (positions >= lower) & (positions <= upper)
        assert out[inside].tobytes() == positions[inside].tobytes()
        np.testing.assert_array_equal(positions, before)  # not modified
        assert out is not positions
    positions[3] = math.nan
    assert math.isnan(_clipped(positions, lower, upper)[3])


@pytest.fixture(scope="module")
def walk() -> tuple[WalkEngine, list[WalkTelemetry], list[dict[str, object]]]:
    """A closed-loop walk; every cycle's telemetry and a deep copy of its fields then."""
    model = NaoModel.default()
    engine = WalkEngine(model, walk_config_for("thesis"))
    sim = Simulation(model, preset="thesis", seed=0, period=engine.period)
    kept, copies = [], []

    def keep(*_) -> None:
        tel = engine.telemetry
        kept.append(tel)
        copies.append({name: (np.array(value) if isinstance(value, np.ndarray) else value)
                       for name, value in vars(tel).items()})

    sim.run(engine, 3.0, command=(0.1, 0.0, 0.0), on_cycle=keep)
    return engine, kept, copies


def test_telemetry_stays_as_it_was_after_later_cycles(walk) -> None:
    _, kept, copies = walk
    assert len(kept) > 100 and {t.mode for t in kept} >= {"calibrating", "closed_loop"}
    for tel, copy in zip(kept, copies, strict=True):
        for name, value in copy.items():
            now = getattr(tel, name)
            if isinstance(value, np.ndarray):
                assert now.tobytes() == value.tobytes(), name
                assert not now.flags.writeable, name
            else:
                assert now is value or now == value, name


def test_the_fast_record_is_the_dataclass_record(walk) -> None:
    _, kept, _ = walk
    names = list(WalkTelemetry.__dataclass_fields__)
    for tel in kept[::37]:
        assert sorted(vars(tel)) == sorted(names)
        values = {name: getattr(tel, name) for name in names}
        built = WalkTelemetry(**values)
        again = _telemetry(dict(values))
        for name in names:
            assert getattr(built, name) is getattr(tel, name) is getattr(again, name)
        with pytest.raises(AttributeError):
            tel.tick = 0  # frozen
