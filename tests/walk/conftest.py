"""Shared fixtures of the walking-pattern tests."""

from __future__ import annotations

import pytest

from naogait.model import NaoModel
from naogait.walk import FootstepConfig, FootstepLimits


@pytest.fixture(scope="session")
def model() -> NaoModel:
    """The shipped NAO H25 V5 model."""
    return NaoModel.default()


@pytest.fixture(scope="session")
def footstep_config() -> FootstepConfig:
    return FootstepConfig()


@pytest.fixture(scope="session")
def limits(model: NaoModel, footstep_config: FootstepConfig) -> FootstepLimits:
    return FootstepLimits.from_model(model, footstep_config.reach_fraction,
                                     footstep_config.collision_clearance)
