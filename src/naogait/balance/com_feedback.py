"""CoM feedback: the CoM of the measured joints against the planned one, into the IK target.

For what the servo-compliance feed-forward (:mod:`naogait.walk.compliance`) cannot know: the
soft servos leave the true CoM off the plan, and a swing foot that lands off its target moves
the support under the CoM. Eq. (1) of :class:`CoMFeedback` integrates the error of the
encoders' CoM (support-sole frame, forward kinematics, thesis 3.5) into the IK's CoM target.

Measured in the ``thesis`` simulation (``benchmarks/balance_acceptance.py``): the compliant
body's lean mode limits the gain (2/s and more fall while standing). Off by default
(``WalkConfig.com_feedback``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from naogait.errors import InvalidInput
from naogait.model.joints import JOINT_INDEX, LEG_JOINTS, SIDES
from naogait.model.kinematics import FastLegKinematics
from naogait.model.nao import NaoModel

__all__ = ["CoMFeedback", "CoMFeedbackConfig"]


@dataclass(frozen=True)
class CoMFeedbackConfig:
    """Integral CoM feedback from the encoders, eq. (1).

    Attributes:
        gain: Integral gain [1/s]: 5, a time constant of 0.2 s, five times the 40 ms lag
            (phase margin above 70 degrees) and fast enough to follow the step-to-step
            changes of the CoM relative to the foot that landed (one step is 0.25 s).
        lag: Cycles between a planned CoM and the reading that shows it [cycles]: 4, the
            thesis' 40 ms (3.4.1) at a 10 ms cycle.
        limit: Bound of the correction per axis [m]: 30 mm, the ankle-to-heel margin of the
            sole is about 50 mm; a larger error is a fall, not a bias.
    """

    gain: float = 5.0
    lag: int = 4
    limit: float = 0.03

    def __post_init__(self) -> None:
        for name in ("gain", "limit"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0.0):
                raise InvalidInput(f"CoMFeedbackConfig.{name} must be a non-negative number, "
                                   f"got {value!r}")  # fmt: skip
        if not isinstance(self.lag, int) or isinstance(self.lag, bool) or self.lag < 1:
            raise InvalidInput(f"CoMFeedbackConfig.lag must be a positive int [cycles], "
                               f"got {self.lag!r}")  # fmt: skip


class CoMFeedback:
    """The CoM from the measured joints against the planned one, as an offset of the IK target.

    Soft servos leave the true CoM off the plan: the body sags and leans, and a swing foot
    that lands off its target moves the support under the CoM. The encoders give the CoM in
    the support-sole frame by forward kinematics (thesis 3.5, 3.11; the sole assumed flat,
    its tilt is the angular-momentum controller's job). Its error against the CoM the MPC
    planned ``lag`` cycles before (the one the reading shows) is integrated per support foot,
    and the IK is given the planned CoM minus that integral, so that the true CoM follows the
    plan relative to the real support foot::

        o[s] += gain * period * (c_meas(k) - c_plan(k - lag)),  |o| <= limit          (1)
        c_ik(k) = c_plan(k) - o[support(k)]

    The MPC state is left alone: a persistent offset (a model error) would otherwise shift it
    every cycle and run the plan away.

    Args:
        model: The NAO model.
        upper_body_q: Joint angles in NAOqi order, (26,) [rad] (the arm and head posture).
        period: Control cycle [s].
        config: Gains; ``None`` is :class:`CoMFeedbackConfig` ().
    """

    def __init__(self, model: NaoModel, upper_body_q: np.ndarray, period: float,
                 config: CoMFeedbackConfig | None = None) -> None:
        self.config = config if config is not None else CoMFeedbackConfig()
        self.period = float(period)
        self._fk = FastLegKinematics(model, np.asarray(upper_body_q, dtype=float))
        self._legs = {side: [JOINT_INDEX["LHipYawPitch"]]
                      + [JOINT_INDEX[n] for n in LEG_JOINTS[side][1:]] for side in SIDES}
        self.reset()

    def reset(self) -> None:
        """Zero the offsets and forget the history."""
        self._history: list[tuple[str, float, float]] = []
        self._offset = {side: [0.0, 0.0] for side in SIDES}
        #: The last error c_meas - c_plan in the support-sole frame [m] (NaN before any).
        self.error = (math.nan, math.nan)

    def measured_com(self, measured: np.ndarray, support: str) -> tuple[float, float] | None:
        """CoM of the measured joints in ``support``'s sole frame, (x, y) [m]; None with NaN."""
        meas = measured.tolist()
        ql = [meas[i] for i in self._legs["left"]]
        qr = [meas[i] for i in self._legs["right"]]
        if any(v != v for v in ql + qr):
            return None
        com, rl, pl, rr, pr = self._fk.com_and_soles(ql, qr)
        r, p = (rl, pl) if support == "left" else (rr, pr)
        vx, vy, vz = com[0] - p[0], com[1] - p[1], com[2] - p[2]
        # R_torso_sole^T (com - p_sole)
        return (r[0] * vx + r[3] * vy + r[6] * vz, r[1] * vx + r[4] * vy + r[7] * vz)

    def update(self, measured: np.ndarray | None) -> None:
        """Eq. (1) from one frame's joint readings; ``None`` or NaN readings hold the offsets.

        Call once per cycle before :meth:`target`.
        """
        cfg = self.config
        hist = self._history
        if measured is None or len(hist) < cfg.lag:
            return
        support, px, py = hist[-cfg.lag]
        com = self.measured_com(measured, support)
        if com is None:
            return
        ex, ey = com[0] - px, com[1] - py
        self.error = (ex, ey)
        k, bound = cfg.gain * self.period, cfg.limit
        o = self._offset[support]
        o[0] = min(bound, max(-bound, o[0] + k * ex))
        o[1] = min(bound, max(-bound, o[1] + k * ey))

    def target(self, support: str, com_x: float, com_y: float,
               active: bool = True) -> tuple[float, float]:
        """Record this cycle's planned CoM and return the IK's CoM target, eq. (1) [m].

        Args:
            support: The support foot.
            com_x: Planned CoM x in the support-sole frame [m].
            com_y: Planned CoM y in the support-sole frame [m].
            active: Apply the offset (False: record only and return the plan).
        """
        self._history.append((support, com_x, com_y))
        if len(self._history) > self.config.lag:
            del self._history[0]
        if not active:
            return com_x, com_y
        o = self._offset[support]
        return com_x - o[0], com_y - o[1]

    @property
    def offsets(self) -> dict[str, tuple[float, float]]:
        """The offsets per support foot, (x, y) in its sole frame [m]."""
        return {side: (o[0], o[1]) for side, o in self._offset.items()}
