"""Gyro damping of the body's lean on soft servos: ankle commands from the torso's rate.

Beyond the thesis. On the NAO's soft position servos (``shared/nao/servos.md``: kp about
21 N m/rad) with gear play in every leg joint, the whole body above the ankles has a lean
mode of its own: the torso rocks over the compliant chain at about 0.75 Hz, and the only
damping of that motion is the servos' (small) damping and the friction in the gears. A
touchdown, a push or a change of the command excites it; in the ``thesis`` simulation it
decays with a time constant of about 1 s, long enough to add up over steps and to hold back
the gyro calibration of a robot that was just set down (thesis 5.2 needs it still).

The servos only take position targets, so the damping is commanded as a position offset
proportional to the rate of the lean, measured by the gyro and expressed in the support-sole
frame (``w_sole = R_sole_torso w_gyro``, the attitude estimator's kinematics)::

    dq_AnklePitch = k_pitch * w_sole_y            dq_AnkleRoll = k_roll * w_sole_x       (1)

on the support leg's ankle (both ankles while both soles carry the robot, i.e. standing).
A servo of stiffness ``kp`` turns (1) into the ankle torque ``kp k w``: a viscous damper of
coefficient ``c = kp k`` between the foot and the leg, acting on the lean. Signs: a torso
pitching forward (``w_y > 0``, toward the toes) gets a positive AnklePitch offset (foot toe
down against the shank), which pushes the shank and the body back; the same for roll.

Gain, from the lean mode (thesis 5.3.2's pendulum numbers): the body's inertia about the
ankles is ``I = m z^2 = 5.3 kg (0.26 m)^2 = 0.36 kg m^2``; at 0.75 Hz its lean stiffness is
``K = I (2 pi 0.75)^2 = 8 N m/rad``, and critical damping needs ``c = 2 sqrt(K I) = 3.4
N m s/rad``. Two ankles at ``k = 0.03 s`` give ``2 x 21 x 0.03 = 1.3 N m s/rad``, a damping
ratio of about 0.4 while standing, 0.2 on one ankle. The 40 ms sensorimotor lag costs
``2 pi 0.75 x 0.04 = 11`` degrees of phase at that frequency; the limit is set by the faster
modes of the chain (the feet and shanks rattling in the gear play at several Hz), where the
lag turns the damper into an exciter: in the simulation ``k = 0.1 s`` rocks the standing
robot in a limit cycle, ``0.02``-``0.05`` halve the settling time. Each offset is clipped to
``max_offset``.

The gyro offset enters (1) as a constant position offset of ``k`` times it (0.5 mrad at the
simulator's 1 deg/s), so the damping can run before the gyro is calibrated: it is what lets a
robot set down rocking come to rest for the calibration. The engine applies it only then
(:class:`~naogait.balance.supervisor.LoopMode` ``CALIBRATING``): once the loop is closed the
angular-momentum controller acts on the same lean, and the two together are worse than the
controller alone. Measured on the simulated robot before the plant identification (today's
``worn`` preset): a robot tilted 15 degrees onto a sole edge and released (thesis 6.3.1,
seed 0) settles in 0.9 s with the controller alone and falls with the damping also acting
while standing with the loop closed; in the full 6.3.1 campaign it recovered 2 of 3 seeds
at 15 degrees and took 3.3 s instead of 0.85 s. On the edge, the ankle offset turns the foot
instead of pushing the body. While walking it made more walks fall (seeds 0-4, 30 s: 12 of
25 fell with pitch and roll gains 0.03, 6-10 with 0.01 or 0.03 on one plane only, 5
without).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from naogait.errors import InvalidInput
from naogait.model.joints import JOINT_INDEX, SIDES

__all__ = ["GyroDamping", "GyroDampingConfig"]


@dataclass(frozen=True)
class GyroDampingConfig:
    """Gains of eq. (1) (module docstring).

    Attributes:
        ankle_pitch: ``k_pitch`` [rad per rad/s = s]; 0.03 (module docstring).
        ankle_roll: ``k_roll`` [s]; 0.03, the same reasoning in the frontal plane (the body's
            inertia about the sole edge is about the same).
        max_offset: Largest offset per joint [rad]; 0.05: what a rate of 1.7 rad/s asks for
            at the default gains, more than a standing robot rocks; it bounds what a faulty
            gyro can command.
    """

    ankle_pitch: float = 0.03
    ankle_roll: float = 0.03
    max_offset: float = 0.05

    def __post_init__(self) -> None:
        for name in ("ankle_pitch", "ankle_roll", "max_offset"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0.0):
                raise InvalidInput(f"GyroDampingConfig.{name} must be a finite number >= 0, "
                                   f"got {value!r}")  # fmt: skip


class GyroDamping:
    """Eq. (1): ankle offsets from the torso's rate in the support-sole frame.

    Args:
        config: Gains; ``None`` is :class:`GyroDampingConfig` ().
    """

    def __init__(self, config: GyroDampingConfig | None = None) -> None:
        self.config = config if config is not None else GyroDampingConfig()
        self._pitch = {side: JOINT_INDEX[f"{side[0].upper()}AnklePitch"] for side in SIDES}
        self._roll = {side: JOINT_INDEX[f"{side[0].upper()}AnkleRoll"] for side in SIDES}
        #: The offsets of the last :meth:`apply`, (2,) pitch and roll [rad] (0 when skipped).
        self.offsets = np.zeros(2)

    def apply(self, positions: np.ndarray, gyro: np.ndarray, torso_in_support: np.ndarray,
              support: str, both_feet: bool) -> np.ndarray:
        """Add eq. (1) to the ankles of ``positions``.

        Args:
            positions: Joint command in NAOqi order, (26,) [rad]; not modified.
            gyro: Torso angular velocity in the torso frame, (3,) [rad/s] (an array or three
                floats; offset removed when it is known); a non-finite x or y leaves
                ``positions`` as they are.
            torso_in_support: ``R_sole_torso``, 3x3 (an array or three rows of floats).
            support: ``"left"`` or ``"right"``.
            both_feet: Both soles carry the robot (standing): both ankles get the offsets;
                otherwise (a step runs) only the support ankle.

        Returns:
            A new (26,) array.

        Raises:
            InvalidInput: unknown ``support``.
        """
        if support not in SIDES:
            raise InvalidInput(f"support must be 'left' or 'right', got {support!r}")
        out = np.array(positions, dtype=float)
        wx, wy = float(gyro[0]), float(gyro[1])
        wz = float(gyro[2]) if math.isfinite(gyro[2]) else 0.0
        if not (math.isfinite(wx) and math.isfinite(wy)):
            self.offsets = np.zeros(2)
            return out
        r = np.asarray(torso_in_support, dtype=float)
        w_sole_x = r[0, 0] * wx + r[0, 1] * wy + r[0, 2] * wz
        w_sole_y = r[1, 0] * wx + r[1, 1] * wy + r[1, 2] * wz
        c = self.config
        bound = c.max_offset
        d_pitch = min(bound, max(-bound, c.ankle_pitch * w_sole_y))
        d_roll = min(bound, max(-bound, c.ankle_roll * w_sole_x))
        for side in (SIDES if both_feet else (support,)):
            out[self._pitch[side]] += d_pitch
            out[self._roll[side]] += d_roll
        self.offsets = np.array([d_pitch, d_roll])
        return out
