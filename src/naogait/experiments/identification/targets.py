"""What the thesis measured on its robot, as targets for the simulated one.

Only hardware measurements (thesis chapter 3) and open-loop results (chapter 6 with every
controller off) are targets. Closed-loop results are never used: they are the held-out test
of the controllers.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from naogait.errors import InvalidInput

__all__ = ["DEFAULT_IDENTIFICATION", "TARGETS", "IdentificationConfig", "Target"]


@dataclass(frozen=True)
class Target:
    """One measured fact of the thesis' robot.

    Attributes:
        key: Identifier (the measurement's key in :func:`~.run.summarise`).
        quantity: What is measured, as the report prints it.
        value: The thesis' value or bound, in ``unit``.
        tolerance: Accepted distance from ``value`` (``kind == "value"``), or the slack on a
            bound (the measurement's own resolution).
        unit: Unit of ``value`` and ``tolerance``.
        kind: ``"value"``: within ``value +- tolerance``; ``"at_most"``: at most
            ``value + tolerance``; ``"at_least"``: at least ``value - tolerance``.
        source: Where the thesis states it.
    """

    key: str
    quantity: str
    value: float
    tolerance: float
    unit: str
    kind: str
    source: str

    def __post_init__(self) -> None:
        if self.kind not in ("value", "at_most", "at_least"):
            raise InvalidInput(f"Target.kind must be 'value', 'at_most' or 'at_least', got "
                               f"{self.kind!r}")  # fmt: skip

    def met(self, measured: float) -> bool:
        """Whether ``measured`` meets the target (NaN never does)."""
        if not math.isfinite(measured):
            return False
        if self.kind == "value":
            return abs(measured - self.value) <= self.tolerance
        if self.kind == "at_most":
            return measured <= self.value + self.tolerance
        return measured >= self.value - self.tolerance

    def bound(self) -> str:
        """The target as text, e.g. ``40 +- 5 ms``."""
        if self.kind == "value":
            return f"{self.value:g} +- {self.tolerance:g} {self.unit}"
        sign = "<=" if self.kind == "at_most" else ">="
        return f"{sign} {self.value:g} {self.unit}"


#: The training targets. Tolerances: the lag is read off a cross-correlation sampled every
#: 10 ms cycle (+-5 ms); the play, the rebound and the oscillation are read off figures the
#: text rounds ("10 degrees", "18 %", "the next four seconds"); the gain errors are the
#: datasheet accuracies plus the resolution of their fit on a 3 s record (0.5 %).
TARGETS: tuple[Target, ...] = (
    Target("lag_unloaded", "lag at 2 Hz, unloaded joint (HeadYaw)", 40.0, 5.0, "ms", "value",
           "3.4.1, Fig. 3.8"),
    Target("lag_loaded", "lag at 2 Hz, loaded leg joint (LKneePitch, standing)", 40.0, 5.0,
           "ms", "value", "3.4.1, Fig. 3.8"),
    Target("play_pitch", "torso pitch play, standing robot pushed back and forth", 10.0, 3.0,
           "deg", "value", "3.4.2, Fig. 3.9a"),
    Target("play_roll", "torso roll play, one-leg stance pushed sideways", 4.0, 1.5, "deg",
           "value", "3.4.2, Fig. 3.9b"),
    Target("accel_quantum", "accelerometer quantum", 0.175, 0.001, "m/s^2", "value",
           "3.3.2, Fig. 3.4"),
    Target("accel_gain", "largest accelerometer gain error", 1.0, 0.5, "%", "at_most",
           "3.2 (datasheet: 1 %)"),
    Target("gyro_gain", "largest gyro gain error", 5.0, 0.5, "%", "at_most",
           "3.2 (datasheet: 5 %)"),
    Target("standing_still", "gyro rate of the standing robot (std, 2-5 s)", 0.5, 0.0,
           "deg/s", "at_most", "5.2 (the gyro offset is calibrated on the still robot)"),
    Target("stable_forward", "largest stable forward step, open loop", 20.0, 0.0, "mm",
           "value", "6.2, Fig. 6.1a: 0.08 m/s"),
    Target("falls_forward_30", "trials falling at 30 mm forward steps, open loop", 50.0, 0.0,
           "%", "at_least", "6.2, Fig. 6.1a: unstable above 0.08 m/s"),
    Target("stable_sideways", "largest stable sideways step, open loop", 10.0, 0.0, "mm",
           "value", "6.2, Fig. 6.1b: 0.02 m/s"),
    Target("falls_sideways_20", "trials falling at 20 mm sideways steps, open loop", 50.0, 0.0,
           "%", "at_least", "6.2, Fig. 6.1b: barely stable at 0.02 m/s"),
    Target("rebound", "rebound reduction after tilt and release, open loop", 18.0, 10.0, "%",
           "value", "6.3.1, Fig. 6.2"),
    Target("oscillation", "oscillation after tilt and release, open loop", 4.0, 1.5, "s",
           "value", "6.3.1, Fig. 6.2: 'during the next four seconds'"),
)  # fmt: skip


@dataclass(frozen=True)
class IdentificationConfig:
    """How the measurements are made.

    Attributes:
        lag_amplitude_unloaded: Sinusoid amplitude on HeadYaw [rad] (0.1: far above the
            encoder quantum, as a bench test would use).
        lag_amplitude_loaded: Sinusoid amplitude on LKneePitch [rad] (0.05: the standing robot
            bobs by millimetres and does not fall).
        lag_duration: Record [s]; the first second is discarded (start-up transient).
        pitch_push: Impulse of the chest pushes, backward then forward [N s]: hand pushes that
            make the hip and ankle pitch of every simulated robot cross their play without
            tipping it (at 0.5 N s some robots leave one of them on a stop, and the sweep
            splits into two groups); the knee, loaded by the robot's weight, stays on its
            stop. The sweep is that play plus the servos' compliance under the push, as on
            the thesis' robot.
        roll_push: Impulse of the lateral pushes on the one-leg stance [N s]: the same for
            the hip and ankle roll (at 0.3 N s not every robot crosses them).
        push_height: Height of the pushed point [m] (the chest).
        still_window: Window of the standing-still measurement [s] (the first 2 s settle).
        step_sizes_forward: Forward step sizes of the 6.2 envelope [m] (thesis: 0-50 mm in
            10 mm increments; the targets need 0-30).
        step_sizes_sideways: Sideways step sizes [m].
        walk_duration: Walk after the lead-in [s] (thesis 6.2: 35 s records).
        lead_in: Standing before the walk [s].
        stable_fall_fraction: Largest share of trials that may fall at a stable step size:
            one in ten (a population of simulated robots, each with its own model error, of
            which one may be a three-sigma robot).
        tilts_deg: Initial tilts of 6.3.1 [deg]: the thesis' 45 is not literal (errata); three
            tilts below the tipping angle (about 21 deg), and the median over them.
        tilt_duration: Record after the release [s].
        scene: Physics options of the simulations (:class:`naogait.sim.SceneConfig`);
            ``None`` is the default (the numerics check halves the step and changes the
            integrator here).
    """

    lag_amplitude_unloaded: float = 0.1
    lag_amplitude_loaded: float = 0.05
    lag_duration: float = 4.0
    pitch_push: float = 0.8
    roll_push: float = 0.4
    push_height: float = 0.35
    still_window: tuple[float, float] = (2.0, 5.0)
    step_sizes_forward: tuple[float, ...] = (0.0, 0.01, 0.02, 0.03)
    step_sizes_sideways: tuple[float, ...] = (0.01, 0.02)
    walk_duration: float = 35.0
    lead_in: float = 1.5
    stable_fall_fraction: float = 0.1
    tilts_deg: tuple[float, ...] = (10.0, 15.0, 20.0)
    tilt_duration: float = 6.0
    scene: Any = None


DEFAULT_IDENTIFICATION = IdentificationConfig()
