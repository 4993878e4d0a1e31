"""Per-cycle cost of the open-loop walking pattern generator (thesis chapter 4).

- ``engine_tick_us``: one full :meth:`WalkEngine.tick` while walking an arc with a sideways
  component: phase scheduler, footstep planner (real and cached artificial steps), swing foot,
  ZMP reference, both MPC axes, one leg-IK iteration, telemetry. Target under 300 us.
- ``mpc_step_us``: one :meth:`CoMMpc.step` as the engine calls it (N = 100, precomputed
  gains, no input checks). Target under 10 us.
"""

from __future__ import annotations

import numpy as np

from naogait.bench import stage, time_call_us
from naogait.engine import WalkEngine
from naogait.model import NaoModel
from naogait.walk import CoMMpc


def _repeats(quick: bool) -> int:
    return 500 if quick else 5000


@stage("engine_tick_us")
def engine_tick(quick: bool) -> dict[str, float]:
    """One open-loop engine cycle, walking at (0.1 m/s, 0.03 m/s, 0.2 rad/s)."""
    engine = WalkEngine(NaoModel.default())
    engine.command(0.1, 0.03, 0.2)
    for _ in range(100):  # past the start: steps running, the preview full of footsteps
        engine.tick(None)
    return time_call_us(lambda: engine.tick(None), _repeats(quick))


@stage("mpc_step_us")
def mpc_step(quick: bool) -> dict[str, float]:
    """One CoM MPC cycle (T = 10 ms, N = 100), as called inside the engine."""
    mpc = CoMMpc()
    zmp_ref = np.repeat([0.0, 0.05, -0.05, 0.05], 25)
    return time_call_us(lambda: mpc.step(None, zmp_ref, check=False), _repeats(quick) * 4)
