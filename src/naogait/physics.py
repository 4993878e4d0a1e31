"""Physical constants shared by the engine, the simulator and the experiments.

One home for each: every module that needs gravity imports it from here.
"""

from __future__ import annotations

#: Gravitational acceleration [m/s^2] of the gait's pendulum models (thesis 2.3, 4.5) and of
#: the simulated world. 9.81, the value the thesis' LIPM uses; the local value at a
#: RoboCup venue lies within 0.3 % of it, far below the model's other errors.
GRAVITY = 9.81

#: Standard gravity [m/s^2] (ISO 80000-3): the conversion of a kilogram-force reading into
#: newtons (the NAO V6's FSRs report kilograms over LoLA). A unit definition, not a model.
STANDARD_GRAVITY = 9.80665

__all__ = ["GRAVITY", "STANDARD_GRAVITY"]
