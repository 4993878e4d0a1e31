"""``walk_config_for``: the engine's compensations follow the simulated robot's knee gain."""

from __future__ import annotations

from dataclasses import replace

import pytest

from naogait.engine import WalkConfig
from naogait.errors import InvalidInput
from naogait.sim import walk_config_for
from naogait.sim.engine_match import STIFF_SERVO_GAIN
from naogait.sim.gap import resolve_gap
from naogait.sim.motors import servo_law


@pytest.mark.parametrize("preset", ["ideal", "thesis", "harsh", "worn"])
def test_compensations_follow_the_knee_gain(preset: str) -> None:
    base = WalkConfig()
    config = walk_config_for(preset, base)
    knee = servo_law(resolve_gap(preset).servo, "LKneePitch").kp  # the reference
    if knee > STIFF_SERVO_GAIN:
        assert config == base.stiff_servos()
    elif knee > 2.0 * base.compliance_model.kp:
        assert config == replace(base, compliance=False)
    else:
        assert config == base
    # everything else is the caller's
    assert config.period == base.period and config.angular_momentum == base.angular_momentum


def test_each_preset_lands_where_its_servos_put_it() -> None:
    assert walk_config_for("worn").compliance  # 21.1 N m/rad, the model's own robot
    assert not walk_config_for("thesis").compliance  # 102 N m/rad knees
    assert walk_config_for("thesis").gyro_damping
    assert not walk_config_for("ideal").gyro_damping  # 300 N m/rad


def test_an_unknown_preset_is_refused() -> None:
    with pytest.raises(InvalidInput, match="preset must be one of"):
        walk_config_for("nope")
