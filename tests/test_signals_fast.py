"""``SensorFrame.trusted`` (no copies, no checks) against the checked constructor."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from naogait.signals import SensorFrame


def _arrays(seed: int) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(seed)
    return {"joint_positions": rng.normal(size=26), "gyro": rng.normal(size=3),
            "accel": rng.normal(size=3), "fsr": rng.uniform(0, 10, 8),
            "torso_angles": rng.normal(size=2), "temperature_status": rng.integers(0, 3, 26)
            .astype(float)}  # fmt: skip


def _same(a: SensorFrame, b: SensorFrame) -> None:
    assert type(a) is type(b) and list(vars(a)) == list(vars(b))
    for f in dataclasses.fields(SensorFrame):
        x, y = getattr(a, f.name), getattr(b, f.name)
        if isinstance(x, np.ndarray):
            assert x.dtype == y.dtype and x.shape == y.shape and not x.flags.writeable
            np.testing.assert_array_equal(x, y)
        else:
            assert x == y


@pytest.mark.parametrize("defaults", [False, True])
def test_a_trusted_frame_is_the_checked_frame(defaults: bool) -> None:
    arrays = _arrays(1)
    if defaults:
        del arrays["torso_angles"], arrays["temperature_status"]
    checked = SensorFrame(time=0.5, chest_button=True, **arrays)
    trusted = SensorFrame.trusted(0.5, chest_button=True, **arrays)
    _same(trusted, checked)
    assert trusted.joint_positions is arrays["joint_positions"]  # handed over, not copied
    with pytest.raises(ValueError):
        arrays["gyro"][0] = 1.0
    with pytest.raises(dataclasses.FrozenInstanceError):
        trusted.time = 1.0  # type: ignore[misc]
    assert trusted.joint("LKneePitch") == checked.joint("LKneePitch")


def test_a_trusted_command_is_the_checked_command() -> None:
    from naogait.signals import JointCommand

    rng = np.random.default_rng(3)
    positions, stiffness = rng.normal(size=26), rng.uniform(0, 1, 26)
    checked = JointCommand(positions, stiffness, "walking")
    trusted = JointCommand.trusted(positions, stiffness, "walking")
    assert type(trusted) is JointCommand and list(vars(trusted)) == list(vars(checked))
    assert trusted.positions is positions and trusted.stiffness is stiffness  # not copied
    for name in ("positions", "stiffness"):
        x, y = getattr(trusted, name), getattr(checked, name)
        assert x.dtype == y.dtype and x.shape == y.shape and not x.flags.writeable
        np.testing.assert_array_equal(x, y)
    assert trusted.state == checked.state and trusted == trusted
    assert JointCommand.trusted(positions, stiffness).state == "standing"
    with pytest.raises(dataclasses.FrozenInstanceError):
        trusted.state = "fallen"  # type: ignore[misc]
    with pytest.raises(ValueError):
        positions[0] = 1.0
