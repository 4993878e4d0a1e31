"""Fast turns on longer steps, on the simulated robot: the support sole twists back less.

Physics as the reference: the identified robot (``thesis`` preset) with the engine's
defaults and the legs' reach as the command limits turns on the spot at 1.5 rad/s for 10 s
from its first step, on the fixed seeds 0 and 1 (the first two training seeds, not chosen by
outcome), on the steps of ``FootstepConfig.max_turn_acceleration`` (0.30 s at this rate)
and with the same engine on the gait's 0.25 s steps (the bound set so high that it never
lengthens a step). On the short steps the torso's rest-to-rest yaw acceleration asks more
torque than the loaded sole's friction holds, and the sole turns back on the floor
(``docs/balance-design.md`` section 16).
"""

from __future__ import annotations

import dataclasses
import math

import pytest

from naogait.engine import WalkEngine
from naogait.model import NaoModel
from naogait.sim import Simulation, walk_config_for

SEEDS = (0, 1)
RATE = 1.5  # [rad/s]
#: Standing before the command, and the queue time before the first step [s].
LEAD_IN, QUEUE = 1.5, 0.5
WALK = 10.0


def _turned(seed: int, max_turn_acceleration: float | None) -> tuple[bool, float, int]:
    """Fell, the torso's turn from the first step over the commanded, and the step [cycles]."""
    model = NaoModel.default()
    config = dataclasses.replace(walk_config_for("thesis"), command=None)
    if max_turn_acceleration is not None:
        config = dataclasses.replace(config, footsteps=dataclasses.replace(
            config.footsteps, max_turn_acceleration=max_turn_acceleration))
    engine = WalkEngine(model, config)
    sim = Simulation(model, preset="thesis", seed=seed, period=engine.period)
    track = {"last": None, "turn": 0.0, "ticks": 0}

    def on_cycle(s, frame, command) -> None:
        if s.time < LEAD_IN + QUEUE:
            return
        yaw = s.torso_yaw()
        if track["last"] is not None:
            track["turn"] += math.remainder(yaw - track["last"], math.tau)
        track["last"] = yaw
        step = engine.scheduler.current
        if step is not None:
            track["ticks"] = max(track["ticks"], step.duration_ticks)

    result = sim.run(engine, LEAD_IN + QUEUE + WALK,
                     command=[(0.0, None), (LEAD_IN, (0.0, 0.0, RATE))],
                     on_cycle=on_cycle)  # fmt: skip
    return bool(result.fell), track["turn"] / (RATE * WALK), track["ticks"]


@pytest.mark.slow
@pytest.mark.parametrize("seed", SEEDS)
def test_a_fast_turn_on_longer_steps_turns_further(seed: int) -> None:
    fell, longer, ticks = _turned(seed, None)
    fell_short, short, short_ticks = _turned(seed, 1e6)
    assert (ticks, short_ticks) == (30, 25)  # 0.30 s against the gait's 0.25 s
    assert not fell and not fell_short
    assert longer >= short + 0.05  # 0.77 against 0.60 and 0.75 against 0.67 of the turn
