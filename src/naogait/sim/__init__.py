"""MuJoCo simulation of the NAO with an honest reality gap (thesis chapter 3).

``Simulation(model, preset="thesis", seed=0).run(engine, duration, command=...)`` runs a walking
engine in closed loop and returns a :class:`SimResult`; see :mod:`naogait.sim.runner` (the
loop), :mod:`naogait.sim.plant` (the physics backend) and :mod:`naogait.sim.result` (log and
metrics). The gap (sensorimotor lag, gear play, soft servos, sensor errors, model error) is
described in :mod:`naogait.sim.gap`, the model in :mod:`naogait.sim.builder`, the
disturbances of the thesis' chapter 6 in :mod:`naogait.sim.disturbances`.

Importing this package selects MuJoCo's headless EGL renderer (``MUJOCO_GL=egl``) when no
display is available and MuJoCo has not been imported yet.
"""

import os
import sys

if "mujoco" not in sys.modules and not os.environ.get("DISPLAY"):
    os.environ.setdefault("MUJOCO_GL", "egl")

from naogait.sim.disturbances import PendulumBall, Push, TiltRelease
from naogait.sim.engine_match import walk_config_for
from naogait.sim.gap import PRESETS, RealityGap, harsh, ideal, thesis, worn
from naogait.sim.hold_pose import HoldPose
from naogait.sim.plant import Event, FallConfig
from naogait.sim.result import SimResult
from naogait.sim.runner import Simulation
from naogait.sim.servos import DEFAULT_STIFFNESS

__all__ = [
    "DEFAULT_STIFFNESS",
    "PRESETS",
    "Event",
    "FallConfig",
    "HoldPose",
    "PendulumBall",
    "Push",
    "RealityGap",
    "SimResult",
    "Simulation",
    "TiltRelease",
    "harsh",
    "ideal",
    "thesis",
    "walk_config_for",
    "worn",
]
