"""Shared fixtures of the model tests."""

from __future__ import annotations

import pytest

from naogait.model import NaoModel


@pytest.fixture(scope="session")
def model() -> NaoModel:
    """The shipped NAO H25 V5 model (read-only; the IK caches live in its private cache)."""
    return NaoModel.default()
