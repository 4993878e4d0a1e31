"""Shared fixtures of the model tests."""

from __future__ import annotations

import numpy as np
import pytest

from naogait.model import NaoModel
from naogait.model.kinematics import FastLegKinematics


@pytest.fixture(scope="session")
def model() -> NaoModel:
    """The shipped NAO H25 V5 model (read-only; the IK caches live in its private cache)."""
    return NaoModel.default()


@pytest.fixture(scope="module")
def legs(model: NaoModel) -> FastLegKinematics:
    """The per-cycle leg kinematics of the model, the upper body at zero."""
    return FastLegKinematics(model, np.zeros(26))
