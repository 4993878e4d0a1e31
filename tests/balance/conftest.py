"""Shared fixtures of the balance tests."""

from __future__ import annotations

from collections.abc import Callable

import pytest


@pytest.fixture(scope="session")
def pushed_walk_fell() -> Callable[..., bool]:
    """``fell(config, seed, vx, direction, duration)``: a pushed walk on the simulated robot.

    The identified robot (``thesis`` preset) of ``seed`` stands 1.5 s, walks forward at
    ``vx`` [m/s] with the engine ``config`` and is pushed by 1.5 N s (0.1 s on the torso)
    along ``direction`` (radians or a name, :class:`naogait.sim.Push`) at 5.0 s, 3.5 s after
    the walk's start; the run lasts ``duration`` [s] and stops at a fall. Returns whether it
    fell.
    """
    from naogait.engine import WalkEngine
    from naogait.model import NaoModel
    from naogait.sim import Push, Simulation

    model = NaoModel.default()

    def fell(config, seed: int, vx: float, direction, duration: float) -> bool:
        sim = Simulation(model, preset="thesis", seed=seed)
        result = sim.run(WalkEngine(model, config), duration,
                         command=[(0.0, None), (1.5, (vx, 0.0, 0.0))],
                         disturbances=[Push(time=5.0, impulse=1.5, direction=direction)],
                         stop_after_fall=0.0)  # fmt: skip
        return bool(result.fell)

    return fell
