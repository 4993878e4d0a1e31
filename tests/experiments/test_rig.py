"""The trial rig without physics: engine configurations, the telemetry probe, decimation."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from naogait.errors import InvalidInput
from naogait.experiments.rig import Probe, controller_config, decimate


def test_controller_configurations_report_what_they_set():
    for name, wanted in (("open_loop", (False, False, True)), ("am", (True, False, False)),
                         ("am_timing", (True, True, False))):  # fmt: skip
        config, applied = controller_config(name, step_duration=0.25)
        assert config.footsteps.step_duration == 0.25
        for beyond_thesis in ("heading", "compliance", "gyro_damping"):
            assert getattr(config, beyond_thesis) is False and applied[beyond_thesis] is False
        for switch, value in zip(("angular_momentum", "step_timing", "open_loop"), wanted,
                                 strict=True):  # fmt: skip
            assert getattr(config, switch) is value and applied[switch] is value
    with pytest.raises(InvalidInput, match="controller must be one of"):
        controller_config("closed_loop")


@pytest.mark.parametrize("preset", ["thesis", "ideal"])
def test_the_engine_defaults_are_the_engine_matched_to_the_robot(preset):
    from naogait.sim import walk_config_for

    config, applied = controller_config("defaults", preset=preset)
    assert config == walk_config_for(preset)
    assert applied == {name: getattr(config, name) for name in applied}
    assert applied["step_adjustment"] and applied["swing_levelling"] and applied["heading"]
    assert not applied["open_loop"]


def test_the_experiments_run_the_thesis_swing_and_the_engine_its_own():
    from naogait.engine import WalkConfig
    from naogait.walk.swing import SwingConfig

    thesis = SwingConfig()  # 4.4: 20 mm, the horizontal motion done by 90 % of the step
    assert (thesis.step_height, thesis.horizontal_end_fraction) == (0.02, 0.9)
    assert thesis.lateral_lead == 0.0
    for name in ("open_loop", "am", "am_timing", "am_timing_step"):
        assert controller_config(name)[0].swing == thesis
    engine = WalkConfig().swing
    assert controller_config("defaults")[0].swing == engine  # the map's engine defaults
    assert (engine.step_height, engine.horizontal_end_fraction) == (0.025, 0.85)
    assert engine.lateral_lead == 0.02
    assert engine.apex_fraction == thesis.apex_fraction


def test_probe_reads_the_engine_telemetry():
    # The probe records, per cycle, the telemetry's estimated sole tilt, its planned
    # odometry, whether the step-timing controller delayed the exchange and whether the
    # balance loop was closed.
    engine = SimpleNamespace(telemetry=None)
    probe = Probe(engine)
    cycles = [(np.array([0.01, -0.02]), np.array([0.1, 0.0, 0.05]), False, True),
              (np.array([np.nan, np.nan]), np.array([0.2, 0.01, 0.05]), True, False)]
    for tilt, odometry, delayed, closed in cycles:
        engine.telemetry = SimpleNamespace(sole_tilt=tilt, odometry=odometry,
                                           exchange_delayed=delayed, closed_loop=closed)
        probe(None, None, None)
    assert probe.roll[0] == 0.01 and probe.pitch[0] == -0.02
    assert math.isnan(probe.roll[1]) and math.isnan(probe.pitch[1])
    np.testing.assert_array_equal(probe.odometry[1], [0.2, 0.01, 0.05])
    assert (probe.cycles, probe.delays, probe.closed_loop) == (2, 1, 1)


def test_series_decimates_to_the_requested_rate():
    t = np.arange(0.0, 2.0, 0.01)
    out = decimate(t, 50.0, x=np.sin(t), rate=np.cos(t))
    assert out["t"].dtype == np.float32 and out["t"].size == 100
    np.testing.assert_allclose(out["rate"], np.cos(t[::2]), atol=1e-6)


def test_a_trial_walks_the_speed_it_reports():
    # The engine clips a command to its limits; a trial beyond them would walk another
    # speed than the one in its record, so setup refuses it. The map's fast mode asks the
    # legs' reach as the limits (beyond the default 0.2 m/s forward).
    from naogait.experiments.rig import DEFAULT_TRIAL, setup
    from naogait.experiments.spec import TrialSpec
    from naogait.walk.command import CommandLimits, clip_command

    def spec(**extra):
        return TrialSpec.make("map", "push", 0, "open_loop", mode="forward_fast", vx=0.25,
                              impulse=0.0, direction=0.0, push_time=1.0, duration=2.0,
                              **extra)  # fmt: skip

    assert CommandLimits().forward < 0.25
    with pytest.raises(InvalidInput, match="beyond the command limits"):
        setup(spec(), DEFAULT_TRIAL)
    with pytest.raises(InvalidInput, match="command_limits must be"):
        setup(spec(command_limits="wide"), DEFAULT_TRIAL)
    _, engine, _ = setup(spec(command_limits="reach"), DEFAULT_TRIAL)
    assert engine.command_limits != CommandLimits()
    assert engine.command_limits.forward > 0.25
    assert not clip_command(0.25, 0.0, 0.0, engine.command_limits)[1]


def test_every_push_map_mode_walks_its_speed():
    # Each mode of the full map: the speed it names, and limits that do not clip it.
    from naogait.experiments.beyond import MAP
    from naogait.experiments.plan import FULL
    from naogait.experiments.rig import DEFAULT_TRIAL, setup
    from naogait.experiments.spec import TrialSpec

    speeds = {"standing": 0.0, "on_spot": 0.0, "forward": FULL.map_forward_speed,
              "forward_fast": FULL.map_fast_speed}
    assert set(FULL.map_modes) == set(speeds) and FULL.map_fast_speed == 0.25
    for mode in FULL.map_modes:
        params = MAP.params(FULL, (mode, math.pi, "open_loop"), 1.0, 10)
        assert params["vx"] == speeds[mode]
        _, engine, _ = setup(TrialSpec.make("map", "push", 10, "open_loop", **params),
                             DEFAULT_TRIAL)  # fmt: skip
        assert engine.command_limits.forward >= speeds[mode]
