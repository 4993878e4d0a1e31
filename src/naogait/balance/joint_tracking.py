"""Joint tracking: a PID on each leg joint's tracking error, read from the encoders.

For what the servo-compliance feed-forward (:mod:`naogait.walk.compliance`) cannot know: model
errors and the dynamic part of the load. Each leg joint's error, planned angle minus encoder
reading, is fed back into its command, with the 40 ms sensorimotor lag accounted for (the
reading of a cycle shows the command of ``lag`` cycles before), eq. (1) of
:class:`JointTrackingIntegrator`.

Measured in the ``thesis`` simulation (``benchmarks/balance_acceptance.py``): integral gains
of 2/s and more, or a derivative of 0.06 s, excite the compliant body's lean mode (about
0.75 Hz) while standing; lower gains change nothing measurable. Off by default
(``WalkConfig.joint_tracking``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from naogait.errors import InvalidInput
from naogait.model.joints import JOINT_INDEX, LEG_JOINTS, SIDES, other_side

__all__ = ["JointTrackingConfig", "JointTrackingIntegrator"]


@dataclass(frozen=True)
class JointTrackingConfig:
    """PID feedback on the leg joints' tracking error (measured encoders), eq. (1).

    Attributes:
        gain: Integral gain [1/s]: 1, a time constant of 1 s (four steps): slower than the
            compliant body's lean mode (about 0.75 Hz with kp 21 N m/rad) so that it removes
            drift without pumping that mode.
        proportional: Proportional gain [-]: 0 (off by default).
        derivative: Derivative gain [s]: 0 (off by default). ``derivative * kp`` adds to the
            servo's damping.
        derivative_filter: Time constant of the first-order filter on the error's rate [s]:
            0.02, two cycles (encoder quantisation: one step of 2 pi / 4096 in a 10 ms cycle
            reads as 0.15 rad/s).
        lag: Cycles between a command and the reading that shows it [cycles]: 4, the 40 ms
            the thesis measured (3.4.1) at its 10 ms cycle; the error is the reading minus the
            planned angle of ``lag`` cycles before.
        limit: Bound of the integral correction of one joint [rad]: 0.1 (6 degrees; the
            residual after the feed-forward is a few degrees, more means the model is off).
        feedback_limit: Bound of the proportional plus derivative correction [rad]: 0.1.
    """

    gain: float = 1.0
    proportional: float = 0.0
    derivative: float = 0.0
    derivative_filter: float = 0.02
    lag: int = 4
    limit: float = 0.1
    feedback_limit: float = 0.1

    def __post_init__(self) -> None:
        for name in ("gain", "proportional", "derivative", "derivative_filter", "limit",
                     "feedback_limit"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0.0):
                raise InvalidInput(f"JointTrackingConfig.{name} must be a non-negative number,"
                                   f" got {value!r}")  # fmt: skip
        if not isinstance(self.lag, int) or isinstance(self.lag, bool) or self.lag < 0:
            raise InvalidInput(f"JointTrackingConfig.lag must be a non-negative int [cycles], "
                               f"got {self.lag!r}")  # fmt: skip


class JointTrackingIntegrator:
    """PID on (planned - measured) per leg joint; one integral per leg and role.

    The load of a leg joint changes with its role (support or swing), so does the residual
    the feed-forward leaves: each leg keeps one integral per role and applies the one of its
    current role. With the roles known ``lag`` cycles back, the reading of cycle ``k``
    updates the role the leg had when the command it shows was sent::

        e_j(k) = q_plan_j(k - lag) - q_meas_j(k)
        I[side, role(k - lag)] += gain * period * e_j(k)                           (1)
        u_j(k) = I[side, role(k)] + proportional * e_j(k) + derivative * de_j/dt

    ``I`` is clipped to ``+-limit``, the other two terms together to ``+-feedback_limit``;
    the rate is filtered (first order, ``derivative_filter``). Standing, both legs are in the
    support role.

    Args:
        period: Control cycle [s].
        config: Gains; ``None`` is :class:`JointTrackingConfig` ().
    """

    def __init__(self, period: float, config: JointTrackingConfig | None = None) -> None:
        self.config = config if config is not None else JointTrackingConfig()
        self.period = float(period)
        self._legs = {side: [JOINT_INDEX[n] for n in LEG_JOINTS[side]] for side in SIDES}
        self._legs["right"] = self._legs["right"][1:]  # the HipYawPitch motor is the left's
        tc = self.config.derivative_filter
        self._alpha = 1.0 if tc <= 0.0 else self.period / (tc + self.period)
        self.reset()

    def reset(self) -> None:
        """Zero the integrals and forget the history."""
        self._integral = {(side, role): [0.0] * len(self._legs[side])
                          for side in SIDES for role in ("support", "swing")}  # fmt: skip
        n = len(JOINT_INDEX)
        self._error = [0.0] * n
        self._rate = [0.0] * n
        self._has_error = False
        self._history: list[tuple[list[float], dict[str, str]]] = []

    @staticmethod
    def roles(support: str, both_feet: bool) -> dict[str, str]:
        """Role of each leg: ``"support"`` or ``"swing"``."""
        if both_feet:
            return {"left": "support", "right": "support"}
        return {support: "support", other_side(support): "swing"}

    def update(self, measured: np.ndarray | None) -> None:
        """Eq. (1) from one frame's joint readings (NaN entries are skipped).

        Call once per cycle before :meth:`apply`; ``None`` (no frame) holds the state.
        """
        cfg = self.config
        hist = self._history
        if measured is None or len(hist) <= cfg.lag:
            return
        planned, roles = hist[-1 - cfg.lag]
        step, limit = cfg.gain * self.period, cfg.limit
        inv_dt, alpha = 1.0 / self.period, self._alpha
        meas = measured.tolist()
        err, rate = self._error, self._rate
        for side, index in self._legs.items():
            acc = self._integral[(side, roles[side])]
            for k, i in enumerate(index):
                m = meas[i]
                if m != m:  # NaN reading
                    continue
                e = planned[i] - m
                if self._has_error:
                    rate[i] += alpha * ((e - err[i]) * inv_dt - rate[i])
                err[i] = e
                acc[k] = min(limit, max(-limit, acc[k] + step * e))
        self._has_error = True

    def apply(self, planned: np.ndarray, command: np.ndarray, support: str,
              both_feet: bool) -> np.ndarray:
        """Record this cycle's plan and add the feedback of eq. (1) to ``command``.

        Args:
            planned: This cycle's planned angles, (26,) [rad] (the reference of eq. (1)).
            command: The command so far (e.g. with the feed-forward), (26,) [rad]; modified.
            support: The support foot.
            both_feet: Standing on both feet.

        Returns:
            ``command``.
        """
        cfg = self.config
        roles = self.roles(support, both_feet)
        self._history.append((planned.tolist(), roles))
        if len(self._history) > cfg.lag + 1:
            del self._history[0]
        kp, kd, bound = cfg.proportional, cfg.derivative, cfg.feedback_limit
        err, rate = self._error, self._rate
        for side, index in self._legs.items():
            acc = self._integral[(side, roles[side])]
            for k, i in enumerate(index):
                fb = min(bound, max(-bound, kp * err[i] + kd * rate[i]))
                command[i] += acc[k] + fb
        command[JOINT_INDEX["RHipYawPitch"]] = command[JOINT_INDEX["LHipYawPitch"]]
        return command

    @property
    def integrals(self) -> dict[tuple[str, str], tuple[float, ...]]:
        """The integrals per (side, role) [rad], hip to ankle."""
        return {key: tuple(v) for key, v in self._integral.items()}
