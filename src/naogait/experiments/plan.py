"""How much of each experiment to run: the full reproduction and the quick one.

A :class:`Plan` fixes grids, seeds and durations for every section. :data:`FULL` follows the
thesis' chapter 6 (35 s gait records, ball impacts per configuration, ...) and adds seeds;
:data:`QUICK` keeps every section but with one or two seeds, short runs and coarse grids, so
that the whole reproduction runs in minutes (``naogait reproduce --quick``).

Every seed is from the held-out range 10-29: seeds 0-9 are the ones any setting of the
simulator or the controllers was chosen on (``docs/plant-identification.md``,
``docs/balance-design.md``), so the reproduction reports robots no choice saw.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from naogait.experiments.metrics import DEFAULT_METRICS

__all__ = ["FULL", "QUICK", "Plan"]


def _deg(*values: float) -> tuple[float, ...]:
    return tuple(math.radians(v) for v in values)


@dataclass(frozen=True)
class Plan:
    """Grids, seeds and durations of the reproduction.

    Attributes:
        name: ``"full"`` or ``"quick"``.
        step_duration: Scheduled step duration [s] (thesis 6.2: 250 ms); converts a step size
            to a command (forward ``vx = s / T``; sideways, led by one foot that moves by
            ``2 vy T``, ``vy = s / (2 T)``).
        gait_steps: Step sizes [m] (thesis 6.2: 0 to 50 mm by 10 mm).
        gait_seeds: Seeds per step size and configuration.
        gait_discard: Start of each gait record discarded [s] (thesis: 5 s, as the metrics'
            ``stability_discard``).
        gait_window: Gyro statistics window after it [s] (thesis: 30 s, as the metrics'
            ``stability_window``).
        tilt_angles: Initial tilts about the outer sole edge [rad] (thesis: 45 degrees as
            printed; a parameter here, see errata 6.3.1).
        tilt_seeds: Seeds per tilt and configuration.
        tilt_duration: Record after the release [s] (thesis Fig. 6.2: about 5 s).
        push_impulses: Lateral impulses [N s] of 6.3.2.1 (0.1 s pulse).
        push_seeds: Seeds per impulse and configuration.
        push_time: When the push starts, after the walk on the spot has settled [s].
        push_after: Record after the push [s].
        ball_seeds: Seeds of the ball in the back while walking on the spot (thesis: 10; here
            20, so that a rate of 18 in 20 can be told from 10 in 10).
        ball_energy: Energy of the pendulum ball at impact [J] (thesis 6.3.2.2: 1.89 J).
        ball_time: When the ball is released [s]; it hits about 1 s later (a quarter period
            of the 4 m pendulum).
        ball_after: Record after the release [s].
        forward_ball_seeds: Seeds of the ball from behind while walking forward (6.3.3).
        forward_ball_speed: Forward speed of 6.3.3 [m/s] (thesis: 0.12 m/s).
        map_directions: Push directions of the push-recovery map [rad] (0 = from behind,
            pushing forward; pi/2 = pushing to the left).
        map_modes: Gaits of the map: ``standing``, ``on_spot``, ``forward`` (at
            ``map_forward_speed``) and ``forward_fast`` (at ``map_fast_speed``).
        map_forward_speed: Forward speed of the map's ``forward`` mode [m/s].
        map_fast_speed: Forward speed of the map's ``forward_fast`` mode [m/s]; 0.25 m/s, the
            fastest walking cell of the push targets beyond the thesis. Its walks have the
            legs' reach as their command limits (``WalkConfig(command=None)``), since the
            engine's default limits (0.2 m/s forward) would clip the command.
        map_seeds: Seeds per level; a level is survived when every seed survives it.
        map_bracket: Impulse bracket of the bisection [N s].
        map_tolerance: Final bracket width [N s].
        map_push_time: When the map's push starts [s].
        map_after: Record after the push [s].
        speed_seeds: Seeds per level of the speed search.
        speed_duration: Walk duration of the speed search [s].
        speed_progress: Fraction of the commanded displacement a walk must achieve
            [-]; 80 %, counted from the first step.
        speed_tolerance: Final bracket widths (forward and sideways [m/s], turning [rad/s]).
        videos: Sections that render an MP4 of one of their trials (rendering costs about
            as much as the physics of the trial).
    """

    name: str
    step_duration: float = 0.25
    gait_steps: tuple[float, ...] = (0.0, 0.01, 0.02, 0.03, 0.04, 0.05)
    gait_seeds: tuple[int, ...] = (10, 11, 12)
    gait_discard: float = DEFAULT_METRICS.stability_discard
    gait_window: float = DEFAULT_METRICS.stability_window
    tilt_angles: tuple[float, ...] = _deg(2.5, 5, 7.5, 10, 12.5, 15, 17.5, 20, 25, 30, 35, 45)
    tilt_seeds: tuple[int, ...] = (10, 11, 12)
    tilt_duration: float = 6.0
    push_impulses: tuple[float, ...] = (0.25, 0.5, 0.75, 1.0, 1.25, 1.5, 1.75, 2.0, 2.5, 3.0)
    push_seeds: tuple[int, ...] = (10, 11, 12, 13, 14)
    push_time: float = 5.0
    push_after: float = 5.0
    ball_seeds: tuple[int, ...] = tuple(range(10, 30))
    ball_energy: float = 1.89
    ball_time: float = 5.0
    ball_after: float = 5.0
    forward_ball_seeds: tuple[int, ...] = tuple(range(10, 20))
    forward_ball_speed: float = 0.12
    map_directions: tuple[float, ...] = tuple(k * math.pi / 4.0 for k in range(8))
    map_modes: tuple[str, ...] = ("standing", "on_spot", "forward", "forward_fast")
    map_forward_speed: float = 0.1
    map_fast_speed: float = 0.25
    map_seeds: tuple[int, ...] = (10, 11, 12)
    map_bracket: tuple[float, float] = (0.0, 6.0)
    map_tolerance: float = 0.1
    map_push_time: float = 4.0
    map_after: float = 4.0
    speed_seeds: tuple[int, ...] = (10, 11)
    speed_duration: float = 20.0
    speed_progress: float = 0.8
    speed_tolerance: tuple[float, float, float] = (0.01, 0.01, 0.05)
    videos: tuple[str, ...] = ("6.2", "6.3.1", "6.3.2.1", "6.3.2.2", "6.3.3")


FULL = Plan(name="full")

QUICK = Plan(
    name="quick",
    gait_steps=(0.0, 0.04),
    gait_seeds=(10,),
    gait_discard=1.0,
    gait_window=3.0,
    tilt_angles=_deg(5, 15, 30),
    tilt_seeds=(10,),
    tilt_duration=3.0,
    push_impulses=(0.75, 2.0),
    push_seeds=(10,),
    push_time=3.5,
    push_after=3.0,
    ball_seeds=(10, 11),
    ball_time=2.5,
    ball_after=3.0,
    forward_ball_seeds=(10,),
    map_directions=tuple(k * math.pi / 2.0 for k in range(4)),
    map_modes=("on_spot",),
    map_seeds=(10,),
    map_bracket=(0.0, 4.0),
    map_tolerance=2.0,
    map_push_time=2.5,
    map_after=1.5,
    speed_seeds=(10,),
    speed_duration=4.0,
    speed_tolerance=(0.1, 0.05, 0.25),
    videos=("6.3.1",),
)
