"""The walk engine: one control cycle from velocity command to joint positions (thesis 4.2).

:class:`WalkEngine` (:mod:`naogait.engine.walk_engine`) runs the cycle; :class:`WalkConfig`
(:mod:`naogait.engine.config`) configures it; :class:`WalkTelemetry`
(:mod:`naogait.engine.telemetry`) records each cycle.
"""

from naogait.balance.supervisor import LoopMode
from naogait.engine.config import PostureConfig, StiffnessConfig, WalkConfig
from naogait.engine.telemetry import WalkTelemetry
from naogait.engine.walk_engine import WalkEngine

__all__ = ["LoopMode", "PostureConfig", "StiffnessConfig", "WalkConfig", "WalkEngine",
           "WalkTelemetry"]
