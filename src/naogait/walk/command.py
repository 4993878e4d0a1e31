"""The walk command: a ground velocity ``(vx, vy, vtheta)`` [m/s, m/s, rad/s] (thesis 4.2).

Commands beyond the engine's limits are scaled back onto an ellipsoid of maxima, keeping their
direction:

    e = (vx / vx_max)^2 + (vy / vy_max)^2 + (vtheta / vtheta_max)^2,
    v_clipped = v / sqrt(e)   if e > 1,

with ``vx_max`` the forward or the backward maximum depending on the sign of vx. Non-finite
commands are refused with :class:`~naogait.errors.InvalidCommand`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from naogait.errors import InvalidCommand


@dataclass(frozen=True)
class CommandLimits:
    """Maxima of the walk command (semi-axes of the clipping ellipsoid).

    Attributes:
        forward: Largest forward speed [m/s]; 0.20 m/s, the thesis' best forward walk with
            feedback (6.2, headline results).
        backward: Largest backward speed [m/s]; half the forward one, since the heel-first
            landing of backward steps has a shorter lever behind the ankle (the ankle sits
            closer to the heel than to the toe, thesis 4.5).
        sideways: Largest sideways speed [m/s]; 0.10 m/s, the thesis' best sideways walk (6.2).
        turn: Largest turning rate [rad/s]; 0.5 rad/s, the thesis' turning walks (a leading
            foot's yaw of 2 x 0.5 x 0.25 s = 0.25 rad a step). The derived limit is 1.5
            rad/s, beyond 1.25 rad/s on longer steps (:func:`command_step_ticks`); asked
            for it the simulated robot turns at about 1.2-1.3 rad/s
            (``docs/balance-design.md`` section 16).
    """

    forward: float = 0.20
    backward: float = 0.10
    sideways: float = 0.10
    turn: float = 0.5


@dataclass(frozen=True)
class WalkCommand:
    """A ground-velocity command [m/s, m/s, rad/s] in the robot's odometry frame.

    Attributes:
        vx: Forward speed [m/s].
        vy: Leftward speed [m/s].
        vtheta: Counter-clockwise turning rate [rad/s].
    """

    vx: float = 0.0
    vy: float = 0.0
    vtheta: float = 0.0

    def as_tuple(self) -> tuple[float, float, float]:
        """``(vx, vy, vtheta)``."""
        return (self.vx, self.vy, self.vtheta)


def command_step_ticks(vtheta: float, base_ticks: int, period: float,
                       max_turn_acceleration: float, max_step_duration: float) -> int:
    """Duration of a commanded step [cycles]: the gait's, or longer for a fast turn.

    A walk turning at ``vtheta`` turns the torso by ``vtheta T`` every step of duration ``T``,
    from rest to rest (the coupled HipYawPitch legs turn it with the swing foot, and both
    soles rest at the exchange), so its peak yaw acceleration, which the loaded sole's
    friction must provide, grows as ``vtheta / T`` (``6 vtheta / (f^2 T)`` for the swing's
    cubic over the horizontal part ``f T`` of the step). The step is therefore

        T = max(T_gait, |vtheta| / max_turn_acceleration),   at most max_step_duration,

    rounded to whole cycles, and the stride ``vtheta T`` keeps the commanded rate.

    Args:
        vtheta: Commanded turning rate [rad/s].
        base_ticks: The gait's step [cycles] (``FootstepConfig.step_duration``).
        period: Control period [s].
        max_turn_acceleration: ``FootstepConfig.max_turn_acceleration`` [rad/s^2].
        max_step_duration: ``FootstepConfig.max_step_duration`` [s].
    """
    longest = min(abs(vtheta) / max_turn_acceleration, max_step_duration)
    return max(base_ticks, round(longest / period))


def clip_command(vx: float, vy: float, vtheta: float,
                 limits: CommandLimits) -> tuple[WalkCommand, bool]:
    """Validate a command and scale it onto the ellipsoid of maxima if it lies outside.

    Args:
        vx: Forward speed [m/s].
        vy: Leftward speed [m/s].
        vtheta: Turning rate [rad/s].
        limits: The ellipsoid's semi-axes.

    Returns:
        ``(command, clipped)``: the command in force and whether it was scaled down.

    Raises:
        InvalidCommand: a component is not a finite number.
    """
    values = []
    for name, value in (("vx", vx), ("vy", vy), ("vtheta", vtheta)):
        try:
            f = float(value)
        except (TypeError, ValueError) as exc:
            raise InvalidCommand(f"{name} must be a finite number, got {value!r}") from exc
        if not math.isfinite(f):
            raise InvalidCommand(f"{name} must be finite [m/s or rad/s], got {value!r}")
        values.append(f)
    fx, fy, ft = values
    x_max = limits.forward if fx >= 0.0 else limits.backward
    e = (fx / x_max) ** 2 + (fy / limits.sideways) ** 2 + (ft / limits.turn) ** 2
    if e <= 1.0:
        return WalkCommand(fx, fy, ft), False
    k = 1.0 / math.sqrt(e)
    return WalkCommand(fx * k, fy * k, ft * k), True
