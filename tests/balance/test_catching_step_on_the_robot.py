"""The catching step on the simulated robot: backward pushes the plain retarget falls to.

Physics as the reference: the identified robot (``thesis`` preset) walking on the spot with
the engine's defaults, pushed backward by 1.5 N s (0.1 s on the torso) 3.5 s after the walk's
start, on the fixed seeds 0-9 (the training seeds, not chosen by outcome). The same engine
with the retarget of the thesis' swing (no lead (A), no higher apex: ``adjustment_lead`` 0,
``catch_step_height`` None) is the comparison: with the catching step fewer walks fall, and
some that fall without it are survived.
"""

from __future__ import annotations

import dataclasses
import math

import pytest

from naogait.sim import walk_config_for

SEEDS = tuple(range(10))


@pytest.fixture(scope="module")
def outcomes(pushed_walk_fell) -> dict[tuple[int, bool], bool]:
    engine_config = walk_config_for("thesis")
    plain = dataclasses.replace(engine_config, swing=dataclasses.replace(
        engine_config.swing, adjustment_lead=0.0, catch_step_height=None))
    fell = {}
    for seed in SEEDS:
        for catching, config in ((True, engine_config), (False, plain)):
            fell[(seed, catching)] = pushed_walk_fell(config, seed, 0.0, math.pi, 8.5)
    return fell


def test_fewer_backward_falls_with_the_catching_step(outcomes):
    without = sum(f for (_, catching), f in outcomes.items() if not catching)
    with_it = sum(f for (_, catching), f in outcomes.items() if catching)
    assert with_it < without, outcomes
    rescued = [s for s in SEEDS if outcomes[(s, False)] and not outcomes[(s, True)]]
    assert rescued, outcomes
