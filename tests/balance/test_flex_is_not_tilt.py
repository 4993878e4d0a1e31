"""The mechanism behind the AM-alone falls (``docs/balance-design.md``): the legs' flex.

On the identified robot the torso is not where the joints were commanded: servo sag and gear
play flex the legs by degrees. The thesis' estimator took the torso as commanded relative to
the sole (5.2), so that flex read as sole tilt, which the angular-momentum controller
integrates. Physics as the reference: the simulator's true sole and torso orientations.

- the tilt the thesis' assumption would read (true torso attitude composed with the commanded
  torso-in-sole rotation) is degrees away from the true sole tilt;
- the engine's estimate (torso in the sole from the encoders) follows the true sole within a
  degree.
"""

from __future__ import annotations

import numpy as np
import pytest

from naogait.model import NaoModel

SEEDS = (0, 1, 2)  # fixed before any run


@pytest.fixture(scope="module")
def model() -> NaoModel:
    return NaoModel.default()


@pytest.mark.parametrize("seed", SEEDS)
def test_the_legs_flex_is_degrees_and_the_estimate_does_not_take_it_for_tilt(model, seed):
    pytest.importorskip("mujoco")
    from naogait.engine import WalkEngine
    from naogait.model.transforms import roll_pitch
    from naogait.sim import Simulation, walk_config_for

    engine = WalkEngine(model, walk_config_for("thesis"))
    sim = Simulation(model, preset="thesis", seed=seed)
    assumed_error, estimate_error = [], []

    def on_cycle(s, frame, cmd) -> None:
        t = engine.telemetry
        if t is None or not t.closed_loop or s.time < 3.0:
            return
        _, sole = s.truth.sole_pose(s.mj_data, t.support)
        torso = s.truth.torso_rotation(s.mj_data)
        commanded = model.forward_kinematics(cmd.positions, t.support).torso[:3, :3]
        true_pitch = roll_pitch(sole)[1]
        assumed_error.append(roll_pitch(torso @ commanded.T)[1] - true_pitch)
        estimate_error.append(float(t.sole_tilt[1]) - true_pitch)

    result = sim.run(engine, 8.0, command=[(0.0, None), (3.5, (0.0, 0.0, 0.0))],
                     on_cycle=on_cycle)  # fmt: skip
    assert not result.fell
    assumed = np.degrees(np.abs(assumed_error))
    estimate = np.degrees(np.sqrt(np.mean(np.square(estimate_error))))
    # seed 0: 4.0 degrees median for the assumption, 0.3 RMS for the estimate
    assert np.median(assumed) > 2.0, np.median(assumed)  # the flex, read as tilt
    assert estimate < 1.0, estimate  # the encoders' estimate: the sole's true tilt
