"""The walk engine: one control cycle from velocity command to joint positions (thesis 4.2).

- :mod:`~naogait.engine.walk_engine`: :class:`WalkEngine`, its public API and the cycle, a
  loop over the stages.
- :mod:`~naogait.engine.config`: :class:`WalkConfig`, the feature switches and one frozen
  config per stage.
- :mod:`~naogait.engine.stage` and :mod:`~naogait.engine.graph`: what a stage declares
  (requires, uses, provides) and the graph that checks and orders the stages.
- :mod:`~naogait.engine.wiring`: the components and the one registration of the stages;
  how to add a controller.
- :mod:`~naogait.engine.stages`: the stages; :mod:`~naogait.engine.telemetry`:
  :class:`WalkTelemetry`, the record of each cycle, and its stage.

This package is the only place that knows the order of the cycle; :mod:`naogait.walk`,
:mod:`naogait.balance` and :mod:`naogait.model` do not import it.
"""

from naogait.balance.supervisor import LoopMode
from naogait.engine.config import PostureConfig, StiffnessConfig, WalkConfig
from naogait.engine.telemetry import WalkTelemetry
from naogait.engine.walk_engine import WalkEngine

__all__ = ["LoopMode", "PostureConfig", "StiffnessConfig", "WalkConfig", "WalkEngine",
           "WalkTelemetry"]
