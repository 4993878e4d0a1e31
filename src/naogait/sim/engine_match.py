"""The engine configuration that matches a simulated robot's servos.

:func:`walk_config_for` switches off the engine's compensations where the simulated robot's
servos are stiffer than the engine's servo model assumes.
"""

from __future__ import annotations

from dataclasses import replace
from typing import TYPE_CHECKING

from naogait.sim.gap import RealityGap, resolve_gap
from naogait.sim.motors import servo_law

if TYPE_CHECKING:
    from naogait.engine.config import WalkConfig

__all__ = ["STIFF_SERVO_GAIN", "walk_config_for"]


#: Servo gain above which a simulated robot counts as stiff-servoed [N m/rad]: ten times the
#: NAO's identified 21.1 (``shared/nao/servos.md``); only the ``ideal`` preset is above it.
STIFF_SERVO_GAIN = 211.0


def walk_config_for(preset: str | RealityGap, base: WalkConfig | None = None) -> WalkConfig:
    """The engine configuration that matches the simulated robot of ``preset``.

    The engine's compliance feed-forward (``WalkConfig.compliance``) commands each joint past
    its plan by ``tau / kp`` with the engine's servo model ``compliance_model.kp``; on a
    robot whose leg joints are stiffer it over-compensates by their ratio. So:

    - knee gain above :data:`STIFF_SERVO_GAIN` (the ``ideal`` preset): no feed-forward and no
      gyro damping (``WalkConfig.stiff_servos``);
    - knee gain more than twice the engine's model (the feed-forward would add more error
      than it removes; the identified ``thesis`` and ``harsh`` robots, 82-102 N m/rad against
      16.9): no feed-forward. Measured on the thesis preset (seeds 0-4, on the spot): 4 of 5
      engines fell within 2 s with it, 1 of 5 without;
    - otherwise (``worn``, 21.1 N m/rad) the engine's defaults.

    Args:
        preset: Preset name or :class:`RealityGap`.
        base: Engine configuration to start from; ``None`` is ``WalkConfig()``.
    """
    from naogait.engine.config import WalkConfig

    base = base if base is not None else WalkConfig()
    knee_gain = servo_law(resolve_gap(preset).servo, "LKneePitch").kp
    if knee_gain > STIFF_SERVO_GAIN:
        return base.stiff_servos()
    if knee_gain > 2.0 * base.compliance_model.kp:
        return replace(base, compliance=False)
    return base
