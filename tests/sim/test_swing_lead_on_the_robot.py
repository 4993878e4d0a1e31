"""The swing's lateral lead on the simulated robot: the sideways walk covers its command.

Physics as the reference: the identified robot (``thesis`` preset) with the engine's
defaults walks sideways at 0.1 m/s for 10 s from its first step, on the fixed seeds 0 and 1
(the first two training seeds, not chosen by outcome), with the engine's lateral lead of the
swing (``walk.swing`` (L), 20 ms) and with the same engine without it. Without the lead the
swing foot lands before its lateral motion is done and the walk covers about three quarters
of the commanded distance (``docs/balance-design.md`` section 12).
"""

from __future__ import annotations

import dataclasses

import pytest

from naogait.engine import WalkEngine
from naogait.model import NaoModel
from naogait.sim import Simulation, walk_config_for

SEEDS = (0, 1)
COMMAND = (0.0, 0.1, 0.0)
#: Standing before the command, and the queue time before the first step [s].
LEAD_IN, QUEUE = 1.5, 0.5
WALK = 10.0


def _lateral_progress(seed: int, lead: float | None) -> tuple[bool, float]:
    """Fell, and the torso's lateral displacement from the first step over the commanded."""
    model = NaoModel.default()
    config = walk_config_for("thesis")
    if lead is not None:
        config = dataclasses.replace(config,
                                     swing=dataclasses.replace(config.swing, lateral_lead=lead))
    engine = WalkEngine(model, config)
    sim = Simulation(model, preset="thesis", seed=seed, period=engine.period)
    start: list[float] = []

    def on_cycle(s, frame, command) -> None:
        if not start and s.time >= LEAD_IN + QUEUE:
            start.append(float(s.mj_data.xpos[s.index.torso_body][1]))

    result = sim.run(engine, LEAD_IN + QUEUE + WALK, command=[(0.0, None), (LEAD_IN, COMMAND)],
                     on_cycle=on_cycle)  # fmt: skip
    y = float(sim.mj_data.xpos[sim.index.torso_body][1])
    return bool(result.fell), (y - start[0]) / (COMMAND[1] * WALK)


@pytest.mark.slow
@pytest.mark.parametrize("seed", SEEDS)
def test_the_lateral_lead_lets_the_sideways_walk_cover_its_command(seed: int) -> None:
    assert walk_config_for("thesis").swing.lateral_lead > 0.0  # the engine's default
    fell, led = _lateral_progress(seed, None)
    fell_without, plain = _lateral_progress(seed, 0.0)
    assert not fell and not fell_without
    assert led >= 0.85  # 92-93 % on these seeds
    assert plain <= led - 0.1  # 75-77 %
