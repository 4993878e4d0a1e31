"""Disturbances of the thesis' experiments (6.3): pushes, the pendulum ball, tilt-and-release.

Each disturbance is a small frozen dataclass handed to :meth:`Simulation.run
<naogait.sim.runner.Simulation.run>`; the simulation calls :meth:`start` once after reset and
:meth:`before_cycle` at the start of every control cycle. Directions are in the robot's
heading frame at the moment the disturbance acts (x forward, y left), so "from behind" means
the same for any walking direction.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from naogait.errors import InvalidInput
from naogait.physics import GRAVITY

if TYPE_CHECKING:  # pragma: no cover
    from naogait.sim.runner import Simulation

#: Travel direction of the ball at impact relative to the robot's heading, per side hit [rad].
_BALL_SIDES = {"back": 0.0, "front": math.pi, "left": -0.5 * math.pi, "right": 0.5 * math.pi}

_NAMED_DIRECTIONS = {"forward": 0.0, "backward": math.pi, "left": 0.5 * math.pi,
                     "right": -0.5 * math.pi}  # fmt: skip


def _finite(value: object, name: str, positive: bool = False) -> float:
    try:
        out = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError) as exc:
        raise InvalidInput(f"{name} must be a number, got {value!r}") from exc
    if not math.isfinite(out) or (positive and out <= 0.0):
        raise InvalidInput(f"{name} must be a finite{' positive' if positive else ''} number, "
                           f"got {value!r}")
    return out


def _heading_angle(direction: float | str | Sequence[float]) -> float:
    """Direction in the robot's heading frame as an angle [rad] (0 forward, pi/2 left)."""
    if isinstance(direction, str):
        if direction not in _NAMED_DIRECTIONS:
            raise InvalidInput(f"direction must be one of {sorted(_NAMED_DIRECTIONS)}, an angle "
                               f"[rad] or a horizontal vector, got {direction!r}")
        return _NAMED_DIRECTIONS[direction]
    if isinstance(direction, int | float | np.floating):
        return _finite(direction, "direction")
    try:
        vec = np.asarray(direction, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InvalidInput(f"direction must be an angle or a vector, got {direction!r}") from exc
    if vec.shape not in ((2,), (3,)) or not np.all(np.isfinite(vec)):
        raise InvalidInput(f"direction vector must be 2 or 3 finite numbers, got {direction!r}")
    if vec.shape == (3,) and abs(vec[2]) > 1e-9:
        raise InvalidInput(f"direction must be horizontal (z = 0), got {direction!r}")
    if math.hypot(vec[0], vec[1]) < 1e-12:
        raise InvalidInput(f"direction vector must not be zero, got {direction!r}")
    return math.atan2(vec[1], vec[0])


@dataclass(frozen=True)
class Push:
    """A push on the torso: impulse ``J`` [N s] spread as a constant force ``J / duration``.

    Attributes:
        time: Start of the push [s].
        impulse: Impulse [N s] (> 0).
        direction: Direction the push moves the robot, in its heading frame when the push
            starts (then fixed in the world): an angle [rad] (0 forward, pi/2 to the left), a
            horizontal 2- or 3-vector, or one of ``"forward"``, ``"backward"``, ``"left"``,
            ``"right"``.
        height: Height above the ground of the point pushed [m], on the vertical through the
            torso's CoM; ``None`` pushes at the torso's CoM (no torque about it).
        duration: Time over which the impulse is spread [s] (a hand push, 0.1 s).
    """

    time: float
    impulse: float
    direction: float | str | Sequence[float] = "backward"
    height: float | None = None
    duration: float = 0.1

    def __post_init__(self) -> None:
        _finite(self.time, "Push.time")
        _finite(self.impulse, "Push.impulse [N s]", positive=True)
        _finite(self.duration, "Push.duration [s]", positive=True)
        _heading_angle(self.direction)
        if self.height is not None:
            _finite(self.height, "Push.height [m]", positive=True)

    @property
    def force(self) -> float:
        """Force magnitude during the push [N]."""
        return self.impulse / self.duration

    def start(self, sim: Simulation) -> None:
        """Nothing to prepare."""

    def before_cycle(self, sim: Simulation) -> None:
        """Register the push force for the physics steps inside its time window."""
        t0, t1 = sim.time, sim.time + sim.period
        if t1 <= self.time or t0 >= self.time + self.duration:
            return
        if t0 <= self.time < t1:
            sim.record_event("push", f"{self.impulse:.3g} N s, {self.force:.3g} N for "
                                     f"{self.duration:.3g} s")
        # The direction is fixed in the world when the push starts (a hand pushes along a line).
        angle = sim.disturbance_state.setdefault(
            id(self), sim.torso_yaw() + _heading_angle(self.direction))
        force = self.force * np.array([math.cos(angle), math.sin(angle), 0.0])
        sim.add_torso_force(force, self.height, self.time, self.time + self.duration)


@dataclass(frozen=True)
class PendulumBall:
    """The thesis' pendulum: a 450 g, 200 mm ball on 4 m cords hits the robot (6.3.2.2).

    The ball is a free rigid body on a pendulum hinge (the two cords of Fig. 6.5 keep it in
    one swing plane). At ``time`` it is released, at rest, from the height ``h = E / (m g)``
    above its lowest point (430 mm for 1.89 J); its lowest point is where its surface touches
    the robot's torso at ``height`` above the ground (290 mm, 30 mm over the CoM). The impact
    follows about a quarter pendulum period later (about 1.0 s for 4 m). The ball is caught
    ``catch_after`` seconds after the first impact, as an experimenter would.

    Attributes:
        time: Release time [s].
        side: Where the ball hits: ``"back"`` (it moves forward into the robot's back),
            ``"front"``, ``"left"`` or ``"right"``.
        energy: Potential energy at release [J] (1.89 J in the thesis).
        height: Height of the impact point (ball centre at the lowest point) [m].
        catch_after: Time after the first impact at which the ball is removed [s].
    """

    time: float = 0.0
    side: str = "back"
    energy: float = 1.89
    height: float = 0.29
    catch_after: float = 1.0


    def __post_init__(self) -> None:
        _finite(self.time, "PendulumBall.time")
        _finite(self.energy, "PendulumBall.energy [J]", positive=True)
        _finite(self.height, "PendulumBall.height [m]", positive=True)
        _finite(self.catch_after, "PendulumBall.catch_after [s]", positive=True)
        if self.side not in _BALL_SIDES:
            raise InvalidInput(f"PendulumBall.side must be one of {sorted(_BALL_SIDES)}, "
                               f"got {self.side!r}")

    def drop_height(self, mass: float) -> float:
        """Release height above the lowest point [m]: ``h = E / (m g)``."""
        return self.energy / (mass * GRAVITY)

    def start(self, sim: Simulation) -> None:
        """Check that the energy fits the pendulum (release below the pivot)."""
        mass, _, length = sim.ball_parameters()
        if self.drop_height(mass) >= length:
            raise InvalidInput(
                f"PendulumBall.energy {self.energy} J lifts the {mass} kg ball above its "
                f"{length} m pivot (at most {mass * GRAVITY * length:.3g} J)")

    def before_cycle(self, sim: Simulation) -> None:
        """Release the ball in the cycle that contains ``time``; catch it after the impact."""
        if sim.time <= self.time < sim.time + sim.period - 1e-12:
            mass, _, length = sim.ball_parameters()
            h = self.drop_height(mass)
            angle = math.acos(1.0 - h / length)
            travel = sim.torso_yaw() + _BALL_SIDES[self.side]
            sim.release_ball(travel, self.height, angle)
            sim.record_event("ball_release", f"{self.energy:.3g} J from {h * 1000:.0f} mm, "
                                             f"side {self.side}")
        impact = sim.first_event_time("ball_impact")
        if impact is not None and sim.time >= impact + self.catch_after and sim.ball_active:
            sim.park_ball()
            sim.record_event("ball_caught", "")


@dataclass(frozen=True)
class TiltRelease:
    """Start tilted about a sole edge and let go (thesis 6.3.1).

    The thesis tilts 45 degrees about the outer edge, the robot standing on that edge; a NAO
    tipped beyond about 21 degrees falls over that edge (errata: treat the tilt as a
    parameter).

    Attributes:
        angle: Tilt [rad], in (0, 80 deg].
        axis: ``"roll"`` (about the outer edge of one sole) or ``"pitch"`` (about both toe or
            heel edges).
        edge: For roll, the side leaned on: ``"left"`` (default) or ``"right"``; for pitch,
            ``"front"`` (default, about the toes) or ``"back"`` (heels).
    """

    angle: float
    axis: str = "roll"
    edge: str | None = None

    def __post_init__(self) -> None:
        a = _finite(self.angle, "TiltRelease.angle [rad]", positive=True)
        if a > math.radians(80.0):
            raise InvalidInput(f"TiltRelease.angle must be at most 80 deg, got {a} rad")
        edges = {"roll": ("left", "right"), "pitch": ("front", "back")}
        if self.axis not in edges:
            raise InvalidInput(f"TiltRelease.axis must be 'roll' or 'pitch', got {self.axis!r}")
        if self.edge is not None and self.edge not in edges[self.axis]:
            raise InvalidInput(f"TiltRelease.edge for axis {self.axis!r} must be one of "
                               f"{edges[self.axis]}, got {self.edge!r}")

    @property
    def resolved_edge(self) -> str:
        """The edge, with the default filled in."""
        if self.edge is not None:
            return self.edge
        return "left" if self.axis == "roll" else "front"

    def start(self, sim: Simulation) -> None:
        """Rotate the standing robot about the edge line."""
        sim.tilt_about_edge(self.axis, self.resolved_edge, self.angle)
        sim.record_event("tilt_release", f"{math.degrees(self.angle):.1f} deg {self.axis} "
                                         f"about the {self.resolved_edge} edge")

    def before_cycle(self, sim: Simulation) -> None:
        """Nothing per cycle."""


Disturbance = Push | PendulumBall | TiltRelease
