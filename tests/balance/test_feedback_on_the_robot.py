"""The thesis' feedback against its open loop on the identified robot (physics as reference).

Thesis 6.2: with the angular-momentum controller the real NAO walked at 0.20 m/s, the open
loop at 0.08 m/s. The simulator's ``thesis`` preset, the experiments' protocol (a standing
calibration run of the same robot, 1.5 s standing, then the command), 10 s at 0.2 m/s (the
50 mm steps of 6.2). On the training seeds 0-9 the open loop fell in 9 of 10 walks and AM
alone in 1 (``docs/balance-design.md``); the seeds below were fixed before any run.
"""

from __future__ import annotations

import pytest

SEEDS = (5, 6, 7)
SPEED = (0.2, 0.0, 0.0)


def _walk(controller: str, seed: int) -> bool:
    """Whether the robot of ``seed`` falls in 10 s at 0.2 m/s under ``controller``."""
    from naogait.engine import WalkEngine
    from naogait.experiments import rig
    from naogait.model import NaoModel
    from naogait.sim import Simulation

    model = NaoModel.default()
    config = rig.controller_config(controller)[0]
    calibration = None
    if controller != "open_loop":
        standing = WalkEngine(model, config)
        Simulation(model, preset="thesis", seed=seed).run(standing, 5.0)
        calibration = standing.attitude.calibration
    engine = WalkEngine(model, config, calibration=calibration)
    result = Simulation(model, preset="thesis", seed=seed).run(
        engine, 11.5, command=[(0.0, None), (1.5, SPEED)], stop_after_fall=0.0)
    return bool(result.fell)


@pytest.mark.parametrize("controller", ["open_loop", "am"])
def test_the_angular_momentum_controller_walks_where_the_open_loop_falls(controller):
    pytest.importorskip("mujoco")
    falls = sum(_walk(controller, seed) for seed in SEEDS)
    if controller == "open_loop":
        assert falls >= 2, falls  # the weak open loop of the thesis' robot at 0.2 m/s
    else:
        assert falls <= 1, falls
