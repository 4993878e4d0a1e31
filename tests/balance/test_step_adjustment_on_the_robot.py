"""The step adjustment on the simulated robot: pushes the engine without it falls to.

Physics as the reference: the identified robot (``thesis`` preset) walking forward at
0.1 m/s with the engine's defaults, pushed sideways by 1.5 N s (0.1 s on the torso) 3.5 s
after the walk's start, to the left and to the right, on the fixed seeds 0-5 (the first six
training seeds, not chosen by outcome). With the step adjustment fewer of these walks fall,
and some that fall without it are survived.
"""

from __future__ import annotations

import dataclasses

import pytest

from naogait.sim import walk_config_for

SEEDS = (0, 1, 2, 3, 4, 5)
DIRECTIONS = ("left", "right")


@pytest.fixture(scope="module")
def outcomes(pushed_walk_fell) -> dict[tuple[int, str, bool], bool]:
    fell = {}
    for seed in SEEDS:
        for direction in DIRECTIONS:
            for adjust in (False, True):
                config = dataclasses.replace(walk_config_for("thesis"), step_adjustment=adjust)
                fell[(seed, direction, adjust)] = pushed_walk_fell(config, seed, 0.1, direction,
                                                                   9.0)  # fmt: skip
    return fell


def test_fewer_falls_with_the_step_adjustment(outcomes):
    without = sum(f for (_, _, adjust), f in outcomes.items() if not adjust)
    with_it = sum(f for (_, _, adjust), f in outcomes.items() if adjust)
    assert with_it < without, outcomes
    rescued = [(s, d) for s in SEEDS for d in DIRECTIONS
               if outcomes[(s, d, False)] and not outcomes[(s, d, True)]]
    assert rescued, outcomes
