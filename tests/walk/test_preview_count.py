"""The preview's artificial steps cut to what the ZMP reference reads (``_preview_steps``).

While a step runs, the support timeline needs only as many artificial steps as cover the
MPC's horizon after the running step's end; before, it always planned ``horizon // d + 2``.
The cut must change nothing the engine computes: two closed-loop walks, one with each count,
must command the same joints bit for bit in every cycle, through pushes (step adjustments,
their delays), command changes and a stop, explicit footsteps and a walk to a pose.
"""

from __future__ import annotations

import numpy as np
import pytest

from naogait.engine import WalkEngine
from naogait.model import NaoModel
from naogait.sim import Push, Simulation, walk_config_for
from naogait.walk.schedule import PhaseScheduler

MODEL = NaoModel.default()


def _walk(scenario: str, always_full: bool, monkeypatch) -> tuple[np.ndarray, list[int]]:
    """The joint commands of one walk, and the artificial counts the timelines asked for."""
    counts: list[int] = []
    rule = PhaseScheduler._preview_steps

    def preview_steps(self, horizon: int) -> int:
        n = horizon // self.planner.duration_ticks + 2 if always_full else rule(self, horizon)
        counts.append(n)
        return n

    monkeypatch.setattr(PhaseScheduler, "_preview_steps", preview_steps)
    engine = WalkEngine(MODEL, walk_config_for("thesis"))
    sim = Simulation(MODEL, preset="thesis", seed=5, period=engine.period)
    disturbances, start, command = [], None, (0.12, 0.0, 0.0)
    if scenario == "pushed":
        disturbances = [Push(3.0, impulse=1.4, direction="backward"),
                        Push(4.5, impulse=1.4, direction="left")]
    elif scenario == "commands":
        command = [(0.0, (0.1, 0.0, 0.0)), (2.5, (0.0, 0.08, 0.0)), (3.5, (0.05, 0.0, 0.3)),
                   (4.5, None)]
    elif scenario == "footsteps":
        command = None
        start = lambda e: e.set_footsteps([("left", 0.05, 0.1, 0.0), ("right", 0.06, -0.1, 0.1),  # noqa: E731
                                           ("left", 0.0, 0.12, 0.0)])  # fmt: skip
    elif scenario == "walk_to":
        command = None
        start = lambda e: e.walk_to(0.3, 0.1, 0.4)  # noqa: E731
    commands = []
    sim.run(engine, 6.0, command=command, disturbances=disturbances, start=start,
            on_cycle=lambda _s, _f, cmd: commands.append(cmd.positions.copy()))  # fmt: skip
    return np.array(commands), counts


@pytest.mark.parametrize("scenario", ["pushed", "commands", "footsteps", "walk_to"])
def test_the_cut_preview_walks_the_same_walk(scenario, monkeypatch) -> None:
    cut, cut_counts = _walk(scenario, False, monkeypatch)
    full, full_counts = _walk(scenario, True, monkeypatch)
    assert cut.tobytes() == full.tobytes()
    if scenario == "footsteps":  # explicit footsteps keep the full count
        assert cut_counts == full_counts
    else:
        assert sum(cut_counts) < sum(full_counts)  # the cut was taken
