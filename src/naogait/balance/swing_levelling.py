"""Swing-foot levelling: the swing sole lands parallel to the ground, from the encoders.

Beyond the thesis. The MPC and the swing trajectory assume the swing sole parallel to the
support sole, and the IK commands it so. On the NAO the swing leg hangs on its gear play
(4.5 degrees of roll play per joint, ``shared/nao``) and the support hip sags toward the
swing side: on the identified robot the swing sole hangs 3.5 degrees outer edge down in mid
swing and 4.5 degrees as it lands, every step (training seeds 0-1, walking on the spot).
The foot then lands on its outer edge and rolls flat under the body's weight, which is most
of the loaded sole's tilt (``docs/balance-design.md``).

The encoders read the joints' outputs, behind the play, so the swing sole's tilt relative to
the ground is measured each cycle from the forward kinematics of the measured angles and the
estimated support-sole tilt (thesis 5.2)::

    R_ground_swing = R_ground_support (estimate) R_support_torso (encoders)
                     R_torso_swing (encoders)                                           (1)

and its roll ``e`` averaged over the free part of the swing,
``measure_start <= phase < landing_phase``. The error repeats from step to step (play under
the hanging foot's weight, the support's sag), so it is removed by learning over steps
rather than by a fast loop through the 40 ms lag: after each swing of side ``s``::

    d_s <- clip(d_s - alpha * mean(e), -d_max, d_max)                                  (2)

and the offset ``w d_s`` is added to that leg's AnkleRoll command: while
the leg swings, ``w`` rises linearly from 0 at lift-off to 1 at ``ramp_in`` and stays 1 to
the exchange; in the step that follows, with the leg now the support, it falls linearly to 0
at the support phase ``support_fade``. The offset is held through the landing because the
foot lands while the support hip still sags toward it: released at the landing, the new
support sole rests on its outer edge until the CoM has come over it (about 2 degrees of roll
up to the support phase 0.3, flat from 0.4, training seeds 0-2). The ankle is the last link
of the leg, so an offset on its roll joint turns the sole about its own x axis by about the
offset: (2) converges to ``d_s = -e_0`` (the error without offset) at the rate
``alpha`` per step of that side.

Tried on the training seeds 0-4 (8 s on the spot and at 0.15 m/s, AM alone; the loaded
sole's tilt, 95th percentile, is 3.9 and 3.5 degrees without levelling), first with roll
and pitch learnt: the offset faded out between the landing and the exchange, 2.8 / 2.7
degrees (2.6 / 2.6 averaging from the phase 0.55); learning from the new support sole's
estimated tilt early in its support instead of the swing sole's in the air, 2.4 / 2.6
degrees, and with the offset held into the support 1.5 / 1.7; the offset held into the
support and faded over 0.3, 0.45, 0.6 or 0.75 of it: 1.6 / 1.7, 0.7 / 1.1, 0.7 / 1.8 and
0.9 / 1.3 degrees. Learning the pitch as well, on the AnklePitch joint: the pitch offsets
alternated in sign from step to step (the swing sole's pitch in the air follows the leg's
swing, not the play), and walking sideways at 0.05 m/s they ran to the clip (7-8 degrees)
and the robot turned by 2 rad in 20 s (seed 2, 0.2 rad without levelling); roll alone:
0.8 / 1.2 degrees on the spot and forward, 2.5 and 2.8 degrees sideways at 0.05 and 0.1 m/s
(4.3 and 5.7 without), turning 0.4 rad in the same sideways walk. None of the others is in
the code.

The pitch, held each cycle. A push along the walk tips the body over the support ankle
(the support leg's soft servos yield under the load) and the swing leg turns with it: its
sole pitches by 8-9 degrees in the air, so its toe, 100 mm ahead of the ankle, drops by
14 mm, about the swing's height, and stubs on the floor. The foot is stopped short of its
target: on training seed 0, pushed forward by 1.5 N s on the spot, the swing foot touched the
floor 50 ms early and landed 62 mm behind the target the step adjustment had moved forward,
and the robot then fell backward over the short step. That is no repeating error to learn
(the pitch learning above alternated from step to step): the swing sole's pitch ``p`` in the
ground frame, from the same rotation (1), is fed back in the same cycle to that leg's
AnklePitch, beyond a deadband::

    u = -sign(p) min(k max(0, |p| - p_0), u_max)                                       (3)

all through the swing (``u_max`` = 16 degrees bounds it when a falling robot's estimate
tilts far). The ankle is the last joint of the leg, so an offset ``u`` turns the
sole by ``u`` about its y axis. Chosen on the training seeds 0-5 (1.5 N s pushes in 8
directions 3.5 s after the walk's start, on the spot and forward at 0.1 and 0.25 m/s: 144
walks; and 42 undisturbed walks of 20 s at 7 commands), the engine's defaults otherwise:

| ``k`` | ``p_0`` [deg] | pushes survived of 144 | undisturbed falls of 42 |
|---|---|---|---|
| 0 (without (3)) | | 65 | 2 |
| 1 | 1 | 105 | 2 |
| 1 | 2 | 101 | 2 |
| 1.5 | 2 | 109 | 2 |
| **1.5** | **3** | **112** | **1** |
| 1.5 | 4 | 101 | 1 |
| 1.5 | 5 | 104 | 1 |
| 2 | 3 | 111 | 2 |
| 2 | 1 | 106 | 6 |
| 3 | 1 | 82 | |
| 1.5, ``u_max`` 16 degrees | 3 | 111 | 1 |

On the seeds 6-9 (the same protocol, checked after the choice): 48 of 96 pushes survived
without (3), 67 with (66 with the bound); no undisturbed fall of 28 either way. The
sensorimotor lag (20 ms and the cycle) puts a pure-delay loop's limit at ``k = 1``; the
servo's soft, lagging response to an ankle offset takes part of the gain, and ``k = 2``
already costs undisturbed walks.
The same law on the swing sole's roll (``k = 1``, ``p_0 = 3`` degrees, on top of the learnt
offsets) changed nothing (111 pushes survived) and is not in the code; a Smith predictor on
the pitch (the offsets applied 2-4 cycles ago taken out of the measured pitch) fell more
(47-82 of 144); a larger gain for a heel-down pitch only (2, 2.5 and 3, for the backward
pushes, with the bound): 106, 115 and 104 of 144 against 111, the backward pushes 6, 8 and
4 of 18 against 5, no consistent gain.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from naogait.errors import InvalidInput
from naogait.model.joints import JOINT_INDEX, SIDES, other_side
from naogait.native import kernels as _kernels

__all__ = ["SwingLevelling", "SwingLevellingConfig"]


@dataclass(frozen=True)
class SwingLevellingConfig:
    """Tunables of eq. (1)-(2) (module docstring): the roll of the swing sole.

    Attributes:
        learning_rate: ``alpha`` [-]; 0.5: half the measured error is removed after each
            swing of a side, so the offset converges in about four steps of each foot and
            the per-step noise of the average (about 0.3 degrees) moves it by half as much.
        measure_start: Step phase from which the swing sole's tilt is averaged [-]; 0.4: the
            foot has left the ground and the ramp-in of the offset is over.
        landing_phase: Step phase at which the swing foot takes the weight, where the
            averaging ends [-]; 0.7: walking on the spot the scheduled swing foot carries
            under 2 % of the weight up to phase 0.68 and 8-30 % at 0.72 (training seeds 0-1).
        ramp_in: Step phase over which the offset is blended in after lift-off [-]; 0.2
            (50 ms at the 250 ms step): no ankle jump while the foot leaves the ground.
        support_fade: Support phase by which the offset of the leg that just landed is
            faded out [-]; 0.45: without levelling the loaded sole is flat from the support
            phase 0.4 on (module docstring).
        max_offset: Largest offset per joint [rad]; 0.14 (8 degrees), twice the measured
            landing roll; a larger error is not play and is not learnt away.
        pitch_gain: ``k`` of the pitch feedback (3) [-]; 1.5 (module docstring); 0 turns it
            off.
        pitch_deadband: ``p_0`` of (3) [rad]; 3 degrees: the undisturbed swing sole's pitch
            stays within about 2 degrees of the ground, and (3) acts on the pitch of a
            body tipped by a push.
        max_pitch_offset: Largest pitch offset (3) [rad]; 16 degrees, twice the offset a
            stubbing swing needed (8.4 degrees for the 8.6 degrees traced), so that a
            falling robot's estimate does not drive the ankle to its limit (training seeds
            0-5: 111 of 144 pushes survived against 112 without a limit; 8 and 12 degrees
            gave 103 and 109).
    """

    learning_rate: float = 0.5
    measure_start: float = 0.4
    landing_phase: float = 0.7
    ramp_in: float = 0.2
    max_offset: float = math.radians(8.0)
    support_fade: float = 0.45
    pitch_gain: float = 1.5
    pitch_deadband: float = math.radians(3.0)
    max_pitch_offset: float = math.radians(16.0)

    def __post_init__(self) -> None:
        if not 0.0 < self.learning_rate <= 1.0:
            raise InvalidInput(f"SwingLevellingConfig.learning_rate must be in (0, 1], got "
                               f"{self.learning_rate!r}")  # fmt: skip
        if not 0.0 < self.ramp_in <= self.measure_start < self.landing_phase < 1.0:
            raise InvalidInput(
                "SwingLevellingConfig needs 0 < ramp_in <= measure_start < landing_phase < 1, "
                f"got {self.ramp_in!r}, {self.measure_start!r}, {self.landing_phase!r}")
        if not 0.0 < self.support_fade <= 1.0:
            raise InvalidInput(f"SwingLevellingConfig.support_fade must be in (0, 1], got "
                               f"{self.support_fade!r}")  # fmt: skip
        if not (math.isfinite(self.max_offset) and self.max_offset > 0.0):
            raise InvalidInput(f"SwingLevellingConfig.max_offset must be positive [rad], got "
                               f"{self.max_offset!r}")  # fmt: skip
        for name in ("pitch_gain", "pitch_deadband", "max_pitch_offset"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int | float) \
                    or not (math.isfinite(value) and value >= 0.0):
                raise InvalidInput(f"SwingLevellingConfig.{name} must be a finite number "
                                   f">= 0, got {value!r}")  # fmt: skip


class SwingLevelling:
    """Eq. (1)-(3): the learnt roll offsets, their profile over a swing, the pitch fed back.

    Args:
        config: Tunables; defaults per :class:`SwingLevellingConfig`.
    """

    def __init__(self, config: SwingLevellingConfig | None = None) -> None:
        self.config = config or SwingLevellingConfig()
        self._roll_index = {s: JOINT_INDEX[f"{s[0].upper()}AnkleRoll"] for s in SIDES}
        self._pitch_index = {s: JOINT_INDEX[f"{s[0].upper()}AnklePitch"] for s in SIDES}
        self.reset()

    @property
    def holds_pitch(self) -> bool:
        """The pitch feedback (3) is on (``pitch_gain > 0``)."""
        return self.config.pitch_gain > 0.0

    def pitch_offset(self, pitch: float | None) -> float:
        """Eq. (3): the swing AnklePitch offset for the swing sole's pitch ``pitch`` [rad].

        ``-sign(p) min(k max(0, |p| - p_0), u_max)``; 0 for ``None`` or a non-finite pitch
        (nothing measured this cycle).
        """
        if pitch is None or not math.isfinite(pitch):
            return 0.0
        c = self.config
        excess = abs(pitch) - c.pitch_deadband
        if excess <= 0.0:
            return 0.0
        return -math.copysign(min(c.pitch_gain * excess, c.max_pitch_offset), pitch)

    def reset(self) -> None:
        """Forget the learnt offsets and the current swing."""
        self._offset = {s: 0.0 for s in SIDES}
        self._sum = 0.0
        self._count = 0
        self._swing: str | None = None

    @property
    def offsets(self) -> dict[str, float]:
        """The learnt AnkleRoll offset of each leg [rad]."""
        return dict(self._offset)

    def weights(self, phase: float) -> tuple[float, float]:
        """``w`` of the swing leg and of the support leg at the step phase ``phase`` [-]."""
        c = self.config
        swing = min(1.0, max(0.0, phase / c.ramp_in))
        support = max(0.0, 1.0 - phase / c.support_fade)
        return swing, support

    def measures(self, phase: float) -> bool:
        """The swing sole's roll at the step phase ``phase`` enters the average (eq. (2)).

        ``measure_start <= phase < landing_phase``; :meth:`step` ignores the roll elsewhere.
        """
        c = self.config
        return c.measure_start <= phase < c.landing_phase

    def step(self, positions: np.ndarray, swing: str | None, phase: float,
             swing_roll: float | None, swing_pitch: float | None = None, *,
             out: np.ndarray | None = None) -> np.ndarray:
        """One cycle: learn from this cycle's swing-sole roll and apply the offsets.

        Args:
            positions: Joint command before the offsets, (26,) [rad]; not modified.
            swing: The swinging leg, or ``None`` when no step runs.
            phase: The step's phase [0, 1].
            swing_roll: Roll of the swing sole in the ground frame, eq. (1) [rad], or
                ``None`` when it is not measured this cycle (no frame, estimate not valid, a
                non-finite reading).
            swing_pitch: Pitch of the swing sole in the ground frame [rad] for (3), or
                ``None`` (not measured: no pitch offset this cycle).
            out: A (26,) float array to write the command with the offsets into, in place of
                a new one (not ``positions`` itself).

        Returns:
            The command with the offsets (``out``, or a new (26,) array without it), or
            ``positions`` itself when no offset applies.
        """
        if swing != self._swing:
            self._finish_swing()
            self._swing = swing
        if swing is None:
            return positions
        c = self.config
        if swing_roll is not None and c.measure_start <= phase < c.landing_phase \
                and math.isfinite(swing_roll):  # measures(phase)
            self._sum += swing_roll
            self._count += 1
        # weights(phase), written out: min(1, max(0, phase / ramp_in)), max(0, 1 - phase / fade)
        w_swing = phase / c.ramp_in
        w_swing = 1.0 if w_swing >= 1.0 else w_swing
        w_support = 1.0 - phase / c.support_fade
        offset_swing = self._offset[swing]
        support = other_side(swing)
        offset_support = self._offset[support]
        pitch_offset = self.pitch_offset(swing_pitch)
        roll_swing = w_swing > 0.0 and offset_swing != 0.0
        roll_support = w_support > 0.0 and offset_support != 0.0
        if not (roll_swing or roll_support or pitch_offset != 0.0):
            return positions
        # the offsets as (joint, offset) pairs, flat, in the order they are added
        adds: tuple[int | float, ...] = ()
        if roll_swing:
            adds = (self._roll_index[swing], w_swing * offset_swing)
        if roll_support:
            adds += (self._roll_index[support], w_support * offset_support)
        if pitch_offset != 0.0:
            adds += (self._pitch_index[swing], pitch_offset)
        if out is not None and _kernels is not None \
                and _kernels.offsets_into(out, positions, adds):  # the same floats, compiled
            return out
        if out is None:
            out = positions.copy()
        else:
            np.copyto(out, positions)
        for k in range(0, len(adds), 2):
            out[adds[k]] += adds[k + 1]
        return out

    def _finish_swing(self) -> None:
        """Eq. (2) for the swing that just ended."""
        if self._swing is not None and self._count > 0:
            c = self.config
            value = self._offset[self._swing] - c.learning_rate * self._sum / self._count
            self._offset[self._swing] = max(-c.max_offset, min(c.max_offset, value))
        self._sum = 0.0
        self._count = 0
