"""The slowdown planning the queued steps again, on the simulated robot.

Physics as the reference: the identified robot (``thesis`` preset) walking forward at
0.25 m/s with the engine's defaults (the legs' reach as the command limits, so that the speed
is walked), pushed backward by 1.5 N s (0.1 s on the torso) 3.5 s after the walk's start, on
the fixed seeds 0-9 (the training seeds, not chosen by outcome). The comparison is the same
engine with the queued steps kept at the full stride when the slowdown begins
(``PhaseScheduler.drop_pending`` made a no-op: a walk at a constant command orders nothing
else of it): planned again, fewer walks fall, and some that fall without it are survived.
"""

from __future__ import annotations

import dataclasses
import math

import pytest

from naogait.sim import walk_config_for
from naogait.walk.schedule import PhaseScheduler

SEEDS = tuple(range(10))


@pytest.fixture(scope="module")
def outcomes(pushed_walk_fell) -> dict[tuple[int, bool], bool]:
    config = dataclasses.replace(walk_config_for("thesis"), command=None)
    fell = {}
    for seed in SEEDS:
        for planned_again in (True, False):
            with pytest.MonkeyPatch.context() as patch:
                if not planned_again:
                    patch.setattr(PhaseScheduler, "drop_pending", lambda self: None)
                fell[(seed, planned_again)] = pushed_walk_fell(config, seed, 0.25, math.pi,
                                                               9.0)  # fmt: skip
    return fell


def test_fewer_fast_backward_falls_with_the_queue_planned_again(outcomes):
    kept = sum(f for (_, again), f in outcomes.items() if not again)
    planned_again = sum(f for (_, again), f in outcomes.items() if again)
    assert planned_again < kept, outcomes
    rescued = [s for s in SEEDS if outcomes[(s, False)] and not outcomes[(s, True)]]
    assert rescued, outcomes
