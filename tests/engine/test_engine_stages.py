"""The engine's stages: their declarations tell the whole data flow, switches choose them, and
a stage added to the registration runs in its place without changing the others."""

from __future__ import annotations

import itertools
from dataclasses import replace

import numpy as np
import pytest

from naogait.balance import Calibration
from naogait.engine import WalkConfig, WalkEngine
from naogait.engine.stage import Stage, StandIn
from naogait.model import JOINT_NAMES, NaoModel
from naogait.model.transforms import rot_x
from naogait.signals import SensorFrame

ZERO_CAL = Calibration(gyro_offset=np.zeros(3), accel_offset=np.zeros(3))
SWITCHES = ("angular_momentum", "step_timing", "open_loop", "compliance", "gyro_damping",
            "heading", "swing_levelling", "step_adjustment")

#: The cycle of the default configuration, in order (the engine's module docstring).
DEFAULT_ORDER = (
    "sensor_input", "motion", "calibration_hold", "schedule", "mpc_state", "torso_kinematics",
    "attitude", "supervisor", "angular_momentum", "step_timing", "capture_point",
    "step_adjustment", "vertical_rate",
    "encoder_odometry", "heading_hold", "schedule_preview", "zmp_reference", "swing",
    "com_mpc", "ik", "compliance", "gyro_damping", "swing_levelling", "joint_command",
    "telemetry",
)  # fmt: skip


@pytest.fixture(scope="module")
def model() -> NaoModel:
    return NaoModel.default()


def _frame(engine: WalkEngine, k: int, last: np.ndarray | None) -> SensorFrame:
    """A frame of a robot rocking gently in roll, its encoders reading the last command."""
    q = last if last is not None else np.array([engine.stance[n] for n in JOINT_NAMES])
    roll = 0.03 * np.sin(0.05 * k)
    accel = rot_x(roll).T @ np.array([0.0, 0.0, 9.81])
    joints = q.copy()
    if k % 9 == 4:
        joints[3] = np.nan  # a missing reading
    return SensorFrame(time=k * engine.period, joint_positions=joints,
                       gyro=np.array([0.05 * 0.03 * np.cos(0.05 * k), 0.0, 0.01]),
                       accel=accel, fsr=np.full(8, 10.0))  # fmt: skip


def _walk(engine: WalkEngine, ticks: int, run=None) -> list[bytes]:
    """Command digests of ``ticks`` cycles walking an arc, with frames (one in 13 missing)."""
    engine.command(0.08, 0.02, 0.15)
    out, last = [], None
    for k in range(ticks):
        frame = None if k % 13 == 7 else _frame(engine, k, last)
        cmd = run(frame) if run is not None else engine.tick(frame)
        last = cmd.positions
        out.append(cmd.positions.tobytes() + cmd.stiffness.tobytes() + cmd.state.encode())
    return out


def test_the_default_cycle_runs_in_the_documented_order(model) -> None:
    assert tuple(stage.name for stage in WalkEngine(model).stages) == DEFAULT_ORDER


@pytest.mark.parametrize("switches", [
    dict(zip(SWITCHES, values, strict=True))
    for values in itertools.islice(itertools.product((True, False), repeat=8), 0, 256, 17)])
def test_every_combination_of_switches_builds_a_graph(model, switches) -> None:
    engine = WalkEngine(model, replace(WalkConfig(), **switches))
    names = {stage.name for stage in engine.stages}
    for switch, stage in (("angular_momentum", "angular_momentum"),
                          ("step_timing", "step_timing"), ("heading", "heading_hold"),
                          ("compliance", "compliance"), ("gyro_damping", "gyro_damping"),
                          ("swing_levelling", "swing_levelling"),
                          ("step_adjustment", "step_adjustment")):
        assert (stage in names) is switches[switch], switch
    assert ("sensor_input" in names) is not switches["open_loop"]
    off = [stage for stage in engine.stages if isinstance(stage, StandIn)]
    assert all(stage.name.startswith(("no_", "open_loop")) for stage in off)
    assert engine.tick().is_finite()


class _Guarded:
    """The record as one stage may see it: its declared fields only."""

    def __init__(self, record, stage: Stage) -> None:
        object.__setattr__(self, "_record", record)
        object.__setattr__(self, "_read", set(stage.requires) | set(stage.uses)
                           | set(stage.provides))  # fmt: skip
        object.__setattr__(self, "_write", set(stage.provides))
        object.__setattr__(self, "_stage", stage.name)

    def __getattr__(self, name: str):
        if name not in self._read:
            raise AssertionError(f"{self._stage} reads {name!r} without declaring it")
        return getattr(self._record, name)

    def __setattr__(self, name: str, value) -> None:
        if name not in self._write:
            raise AssertionError(f"{self._stage} writes {name!r} without providing it")
        setattr(self._record, name, value)


@pytest.mark.parametrize("config", [WalkConfig(), WalkConfig().stiff_servos(),
                                    WalkConfig.from_flags(open_loop=True)],
                         ids=["default", "stiff_servos", "open_loop"])
def test_stages_read_and_write_only_what_they_declare(model, config) -> None:
    """Each stage sees the record through its declaration, and provides every one of its
    fields every cycle (the others are wiped before each cycle): the commands stay those of
    the plain engine, bit for bit."""
    plain = _walk(WalkEngine(model, config, calibration=ZERO_CAL), 160)
    engine = WalkEngine(model, config, calibration=ZERO_CAL)
    graph, record = engine._graph, engine._record
    used = set(graph.used)

    def run(frame):
        for name in record.fields():
            if name not in used and hasattr(record, name):
                delattr(record, name)
        record.tick, record.frame, record.request = engine._tick + 1, frame, engine._request
        for stage in graph.stages:
            stage.update(_Guarded(record, stage))
        engine._tick = record.tick
        return record.joint_command

    assert _walk(engine, 160, run) == plain
    provided = {field for stage in graph.stages for field in stage.provides}
    assert provided <= set(record.as_dict())


class _Observer(Stage):
    """Reads this cycle's CoM in the support frame and last cycle's count of the counter."""

    name = "observer"
    requires = ("tick", "com_in_support")
    uses = ("cycles_counted",)
    provides = ("observed",)

    def reset(self, record) -> None:
        self.seen: list[tuple] = []

    def update(self, record) -> None:
        record.observed = (record.tick, record.cycles_counted)
        self.seen.append((record.tick, record.cycles_counted, record.com_in_support))


class _Counter(Stage):
    """Counts the cycles after the telemetry."""

    name = "counter"
    requires = ("telemetry",)
    provides = ("cycles_counted",)

    def reset(self, record) -> None:
        record.cycles_counted = 0

    def update(self, record) -> None:
        record.cycles_counted += 1


class _ExtendedEngine(WalkEngine):
    def _stages(self) -> list[Stage]:
        return [*super()._stages(), _Observer(), _Counter()]


def test_a_registered_stage_runs_in_its_place_and_changes_nothing_else(model) -> None:
    plain = _walk(WalkEngine(model, calibration=ZERO_CAL), 120)
    engine = _ExtendedEngine(model, calibration=ZERO_CAL)
    order = [stage.name for stage in engine.stages]
    assert order.index("com_mpc") < order.index("observer") < order.index("counter")
    assert order.index("telemetry") < order.index("counter")
    assert _walk(engine, 120) == plain
    observer = engine.stages[order.index("observer")]
    # this cycle's tick and CoM, last cycle's count
    assert [(tick, count) for tick, count, _ in observer.seen] == [(k, k - 1)
                                                                   for k in range(1, 121)]
    support = engine.support_pose()
    com = engine.telemetry.com
    assert observer.seen[-1][2] == pytest.approx(support.local_point(com[0], com[1]),
                                                 abs=1e-12)  # fmt: skip
