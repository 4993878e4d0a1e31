"""Step-timing controller: delays the support exchange from the CoM's orbital energy (thesis 5.4).

Frontal plane only. The CoM is modelled as a LIPM whose base is the **outer edge** of the
support sole (thesis 5.4, errata), not the ankle: this makes the prediction conservative.
Coordinates: ``u`` is the CoM's lateral distance from that edge, positive toward the next
support; ``S`` the distance from it to the next pendulum base (the outer edge of the next
sole). Each cycle:

1. Apex phase of the current state, ``t_n = atanh(u_d / (k u)) / k``, ``u_apex = u / cosh(k t_n)``
   (thesis 5.16-5.17, ``k = sqrt(g / z)``).
2. The instant after the apex at which the energy relative to the next base
   ``E_sw = (u_d^2 - k^2 (u - S)^2) / 2`` (5.18) reaches the target ``E_t``:
   ``t_s = acosh((2 E_t + k^2 (S^2 + u_apex^2)) / (2 u_apex k^2 S)) / k`` (5.19). The
   predicted time to the exchange is ``dt_s = t_s - t_n``.
3. Delay rule (thesis 5.4, errata): if ``dt_s - dt_scheduled`` exceeds the sensorimotor lag
   (40 ms), the scheduled exchange is delayed by one control cycle. It is also delayed by one
   cycle when the exchange is due (in this cycle or the next: less than 1.5 periods away,
   whichever side of its scheduler update the engine calls this) while the CoM has covered
   less than ``min_progress`` of ``S`` (thesis: 45 %; here 30 %, see the config). Steps are
   never shortened. Delays added to one step are capped at ``max_delay_per_step`` (an
   addition to the thesis; ``inf`` removes it). The CoM state is the planned one turned by
   the estimated sole tilt (the engine's ``StepTimingStage``).

The target ``E_t`` is the energy, in the same outer-edge geometry, of the undisturbed gait at
its scheduled exchange (:func:`naogait.balance.lipm.nominal_target_energy`); the undisturbed
walk therefore meets it exactly at the scheduled instant and is never delayed.

States off the oscillating orbit (documented decisions, :class:`OrbitStatus`):

- ``NO_APEX_INWARD`` (``u_d >= k u``, ``u > 0``): the CoM heads for the next support with no
  apex. ``atanh`` is undefined, so the same condition ``E_sw = E_t`` is solved without the
  apex (:func:`~naogait.balance.lipm.crossing_position`,
  :func:`~naogait.balance.lipm.time_to_reach`) and the rule applies as usual.
- ``TARGET_BELOW_ORBIT`` (``acosh`` argument < 1): ``E_sw`` exceeds ``E_t`` all along the
  orbit; the exchange is due now (``dt_s = 0``): no delay, and never an earlier step.
- ``BEYOND_EDGE`` (``u <= 0``, the CoM outside the support's outer edge) and
  ``ESCAPING_OUTWARD`` (``u_d <= -k u``, the CoM will pass over the outer edge): solved like
  ``NO_APEX_INWARD`` where the orbit still reaches the crossing; otherwise the next support
  is never reached in the model, ``dt_s`` is set to the prediction horizon, and the rule
  delays (changing support to the inner foot cannot catch an outward fall).
- ``INVALID_GEOMETRY`` (the next ankle less than ``min_ankle_distance`` toward the swing
  side, e.g. a crossed footstep; or non-finite input): no prediction, no delay.

Every output is finite; the predicted time is clipped to ``[-horizon, horizon]``.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, NamedTuple

from naogait.balance.lipm import (
    crossing_position,
    nominal_target_energy,
    pendulum_rate,
    time_to_reach,
)
from naogait.errors import InvalidInput
from naogait.model.joints import SIDES
from naogait.model.postures import WALKING_COM_HEIGHT
from naogait.native import kernels as _kernels
from naogait.physics import GRAVITY

if TYPE_CHECKING:
    from naogait.model import NaoModel


#: Builds a named tuple from a tuple of its fields without its Python-level ``__new__``
#: (the per-cycle results).
_new_tuple = tuple.__new__

#: The exchange counts as due when it is less than this many periods away: in this cycle or
#: the next (a convention of the call interface, not a tunable).
_DUE_PERIODS = 1.5


@dataclass(frozen=True)
class StepTimingConfig:
    """Tunables of the step-timing controller (thesis 5.4).

    Attributes:
        sensorimotor_lag: Threshold on ``dt_s - dt_scheduled`` before a delay [s]; 40 ms, the
            command-to-reading lag measured on the NAO (thesis 3.4, errata).
        min_progress: Fraction of the base-to-base distance S the CoM must have covered when the
            exchange is due, else it is delayed [-]; 0.3. The thesis' 0.45 (5.4) lies in the
            42-50 % the identified robot's gait reaches at an undisturbed exchange, so it
            delayed steps on noise: at 0.15 m/s 6 of 10 walks fell against 2 of 10 without
            timing control, and 0.6 made every walk fall (training seeds 0-9,
            ``docs/balance-design.md``). At 0.3 and below it never fired in the sweep; it is
            kept as the thesis' guard against a CoM that has plainly not left the support.
        prediction_horizon: Clip of the predicted time to the exchange [s]; 1 s, four nominal
            steps: beyond it the LIPM prediction carries no information and the value stands
            for "never" without being infinite.
        max_delay_per_step: Largest total delay added to one step [s]; 0.25 s (doubles a
            250 ms step). The thesis sets no limit; this one keeps the MPC's footstep preview
            meaningful. ``math.inf`` reproduces the thesis.
        min_ankle_distance: Smallest lateral ankle-to-ankle distance toward the swing side
            accepted [m]; 0.05 m: the soles' inner edges are 39 mm from the ankles, so
            closer (or crossed) footsteps overlap and the frontal-plane model does not apply.
    """

    sensorimotor_lag: float = 0.040
    min_progress: float = 0.3
    prediction_horizon: float = 1.0
    max_delay_per_step: float = 0.25
    min_ankle_distance: float = 0.05

    def __post_init__(self) -> None:
        for name in ("sensorimotor_lag", "prediction_horizon", "min_ankle_distance"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise InvalidInput(f"StepTimingConfig.{name} must be positive and finite, "
                                   f"got {value!r}")  # fmt: skip
        if not 0.0 <= self.min_progress < 1.0:
            raise InvalidInput(f"StepTimingConfig.min_progress must be in [0, 1), "
                               f"got {self.min_progress!r}")  # fmt: skip
        if not (self.max_delay_per_step >= 0.0):
            raise InvalidInput(f"StepTimingConfig.max_delay_per_step must be >= 0 [s], "
                               f"got {self.max_delay_per_step!r}")  # fmt: skip


class OrbitStatus(enum.Enum):
    """Which branch of the prediction applied (see the module docstring)."""

    ON_ORBIT = "on_orbit"
    NO_APEX_INWARD = "no_apex_inward"
    TARGET_BELOW_ORBIT = "target_below_orbit"
    BEYOND_EDGE = "beyond_edge"
    ESCAPING_OUTWARD = "escaping_outward"
    INVALID_GEOMETRY = "invalid_geometry"


class DelayReason(enum.Enum):
    """Why the controller did or did not delay this cycle."""

    NONE = "none"
    LATE_PREDICTION = "late_prediction"
    INSUFFICIENT_PROGRESS = "insufficient_progress"
    LIMIT_REACHED = "limit_reached"


# the members of every cycle, read once (an enum member's lookup costs ~0.1 us)
_ON_ORBIT = OrbitStatus.ON_ORBIT
_NO_DELAY = DelayReason.NONE
#: The reasons and statuses of naogait._kernels.timing_step, by the index it returns.
_KERNEL_REASONS = (DelayReason.NONE, DelayReason.LATE_PREDICTION,
                   DelayReason.INSUFFICIENT_PROGRESS, DelayReason.LIMIT_REACHED)
_KERNEL_STATUSES = (OrbitStatus.ON_ORBIT, OrbitStatus.TARGET_BELOW_ORBIT)


class ExchangePrediction(NamedTuple):
    """Result of :func:`predict_exchange` (an immutable named tuple).

    Attributes:
        remaining: Predicted time to the support exchange dt_s [s], clipped to the horizon;
            negative when the target energy was passed already.
        status: Branch that produced it.
        energy: Orbital energy relative to the current base E (5.11) [m^2/s^2].
        energy_next: Orbital energy relative to the next base E_sw now (5.18) [m^2/s^2].
    """

    remaining: float
    status: OrbitStatus
    energy: float
    energy_next: float


def predict_exchange(position: float, velocity: float, step_length: float, target_energy: float,
                     k: float, horizon: float) -> ExchangePrediction:
    """Predicted time until the energy relative to the next base reaches E_t (thesis 5.16-5.19).

    Args:
        position: CoM distance u from the current base (outer sole edge) toward the next [m].
        velocity: CoM velocity u_d in the same direction [m/s].
        step_length: Distance S from the current base to the next one [m], > 0.
        target_energy: E_t [m^2/s^2].
        k: LIPM rate sqrt(g/z) [1/s].
        horizon: Clip of the result [s].

    Returns:
        The prediction; finite for finite input (see the module docstring for the branches).
    """
    # The lipm helpers written out for the on-orbit branch (every cycle of a normal step):
    # orbital_energy, energy_relative_to (5.11, 5.18), apex_phase (5.16-5.17) and
    # apex_exchange_time (5.19), the same expressions.
    kk = k * k
    vv = velocity * velocity
    energy = 0.5 * (vv - kk * position * position)
    d = position - step_length
    energy_next = 0.5 * (vv - kk * d * d)
    if position > 0.0:
        ratio = velocity / (k * position)
        if abs(ratio) < 1.0:
            t_n = math.atanh(ratio) / k
            apex = position / math.cosh(k * t_n)
            arg = (2.0 * target_energy + kk * (step_length * step_length + apex * apex)) / (
                2.0 * apex * k * k * step_length)
            if not arg >= 1.0:
                return _new_tuple(ExchangePrediction, (
                    0.0, OrbitStatus.TARGET_BELOW_ORBIT, energy, energy_next))
            remaining = math.acosh(arg) / k - t_n
            if remaining > horizon:  # _clip
                remaining = horizon
            elif remaining < -horizon:
                remaining = -horizon
            return _new_tuple(ExchangePrediction, (
                remaining, _ON_ORBIT, energy, energy_next))
    if position <= 0.0:
        status = OrbitStatus.BEYOND_EDGE
    elif velocity > 0.0:
        status = OrbitStatus.NO_APEX_INWARD
    else:
        status = OrbitStatus.ESCAPING_OUTWARD
    target = crossing_position(position, velocity, k, step_length, target_energy)
    t = time_to_reach(position, velocity, k, target)
    remaining = horizon if t is None else _clip(t, horizon)
    return ExchangePrediction(remaining, status, energy, energy_next)


def _clip(value: float, limit: float) -> float:
    return limit if value > limit else (-limit if value < -limit else value)


class StepTimingDecision(NamedTuple):
    """Output of one :meth:`StepTimingController.step` (an immutable named tuple).

    Attributes:
        delay: True when the engine must move the scheduled exchange ``delay_time`` later.
        delay_time: Delay to add to the scheduled exchange this cycle [s] (0 or one period).
        reason: Why (or why not).
        predicted_remaining: Predicted time to the exchange dt_s [s].
        scheduled_remaining: Scheduled time to the exchange as given [s].
        status: Prediction branch.
        energy: Orbital energy relative to the current base [m^2/s^2] (5.11).
        energy_next: Orbital energy relative to the next base [m^2/s^2] (5.18).
        target_energy: E_t used [m^2/s^2].
        progress: Fraction of S covered by the CoM [-].
        step_delay: Total delay added to the current step so far, this cycle included [s].
    """

    delay: bool
    delay_time: float
    reason: DelayReason
    predicted_remaining: float
    scheduled_remaining: float
    status: OrbitStatus
    energy: float
    energy_next: float
    target_energy: float
    progress: float
    step_delay: float


class StepTimingController:
    """Delays the support exchange when the CoM is late for it (thesis 5.4).

    The gait's step duration, CoM height and gravity set the target energy E_t and the LIPM
    rate; the engine passes its own (the footstep planner's step duration in whole cycles,
    ``WalkConfig.posture.com_height``).

    Args:
        model: NAO model (the outer sole edge comes from ``model.foot``).
        period: Control period T [s]; one delay is one period (10 ms on V5, 12 ms on V6).
        config: Tunables; defaults per :class:`StepTimingConfig`.
        step_duration: Scheduled (nominal) step duration of the gait [s], for E_t (250 ms in
            the thesis' gait, 6.2).
        com_height: CoM height z of the LIPM [m]
            (:data:`~naogait.model.postures.WALKING_COM_HEIGHT`, as the MPC, thesis Table 4.1).
        gravity: g [m/s^2] (:data:`naogait.physics.GRAVITY`).

    Raises:
        InvalidInput: a non-positive or non-finite period, step duration, CoM height or
            gravity.
    """

    def __init__(self, model: NaoModel, period: float,
                 config: StepTimingConfig | None = None, *, step_duration: float,
                 com_height: float = WALKING_COM_HEIGHT, gravity: float = GRAVITY) -> None:
        for name, value, unit in (("period", period, "s"), ("step_duration", step_duration, "s"),
                                  ("com_height", com_height, "m"),
                                  ("gravity", gravity, "m/s^2")):  # fmt: skip
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0.0):
                raise InvalidInput(f"{name} must be a positive finite number [{unit}], "
                                   f"got {value!r}")  # fmt: skip
        self.config = config or StepTimingConfig()
        self.period = float(period)
        self.step_duration = float(step_duration)
        self.com_height = float(com_height)
        self.gravity = float(gravity)
        self._edge_offset = float(model.foot.outer_y)
        self._outer_edge = {side: float(model.foot.outer_edge_y(side)) for side in SIDES}
        self._k = pendulum_rate(self.com_height, self.gravity)
        self._support: str | None = None
        self._step_delay = 0.0
        # E_t of the last ankle distance: ``(ankle_distance, E_t)`` (steps repeat it)
        self._energy_memo: tuple[float, float] = (math.nan, math.nan)
        # E_t of a step of another duration: ``((duration, ankle_distance), E_t)``
        self._other_step_memo: tuple[tuple[float, float] | None, float] = (None, math.nan)
        self.last: StepTimingDecision | None = None
        # per support side, the constants of the compiled cycle (naogait._kernels.timing_step)
        c = self.config
        self._kernel_constants = {side: (
            self._outer_edge[side], float(c.min_ankle_distance), float(self._k),
            float(c.prediction_horizon), float(c.sensorimotor_lag), self.period,
            float(c.min_progress), float(c.max_delay_per_step), float(_DUE_PERIODS))
            for side in SIDES}  # fmt: skip

    @property
    def k(self) -> float:
        """LIPM rate sqrt(g/z) [1/s]."""
        return self._k

    def reset(self) -> None:
        """Forget the current step (its accumulated delay) and the last decision."""
        self._support = None
        self._step_delay = 0.0
        self.last = None

    def target_energy(self, ankle_distance: float, step_duration: float | None = None) -> float:
        """E_t for a step of lateral ankle-to-ankle distance ``ankle_distance`` [m] (5.18).

        ``step_duration``: the step's T_s [s]; ``None`` is the gait's.
        """
        duration = self.step_duration if step_duration is None else step_duration
        return nominal_target_energy(duration, ankle_distance, self._edge_offset,
                                     self.com_height, self.gravity)  # fmt: skip

    def step(self, com_y: float, com_vy: float, support: str, next_ankle_y: float,
             time_to_exchange: float, target_energy: float | None = None,
             step_duration: float | None = None) -> StepTimingDecision:
        """One cycle of the timing rule (thesis 5.4).

        Args:
            com_y: Lateral CoM position in the support-sole frame [m] (y left).
            com_vy: Lateral CoM velocity in the support-sole frame [m/s].
            support: ``"left"`` or ``"right"``; a change starts a new step.
            next_ankle_y: Lateral position of the next support's ankle (sole origin) in the
                current support-sole frame [m] (negative for a left support).
            time_to_exchange: Time from this cycle to the cycle of the scheduled support
                exchange [s], including the delays already granted (0: this cycle).
            target_energy: E_t [m^2/s^2]; ``None`` computes it from the nominal gait for this
                step's ankle distance (:meth:`target_energy`).
            step_duration: This step's scheduled duration T_s [s] when it is not the gait's
                (a fast turn's longer step, an explicit footstep): E_t is then eq. (5.18) at
                it; ``None`` or the gait's own duration use the nominal gait's. A
                non-finite or non-positive duration has no E_t: status
                ``INVALID_GEOMETRY``, no delay.

        Returns:
            The decision with its diagnostics; the engine adds ``delay_time`` to the
            scheduled exchange when ``delay`` is true.

        Raises:
            InvalidInput: ``support`` is not ``"left"``/``"right"``. Non-finite numbers do not
                raise: they give no delay and status ``INVALID_GEOMETRY``.

        With the compiled kernels (:mod:`naogait.native`) a cycle on the orbit (the first
        branch of :func:`predict_exchange`) with a known E_t is
        ``naogait._kernels.timing_step``, this method's transcription (the same decision bit
        for bit); every other cycle runs the code below.
        """
        if support not in SIDES:
            raise InvalidInput(f"support must be 'left' or 'right', got {support!r}")
        if support != self._support:
            self._support = support
            self._step_delay = 0.0
        if (target_energy is None and step_duration is not None
                and step_duration != self.step_duration):  # fmt: skip
            ankle_distance = (-1.0 if support == "left" else 1.0) * next_ankle_y
            if not (math.isfinite(step_duration) and step_duration > 0.0):
                target_energy = math.nan  # a step of no duration has no E_t: invalid geometry
            elif (math.isfinite(ankle_distance)
                  and ankle_distance >= self.config.min_ankle_distance):  # fmt: skip
                key = (step_duration, ankle_distance)  # E_t again only for another step
                if key != self._other_step_memo[0]:
                    self._other_step_memo = (key, self.target_energy(ankle_distance,
                                                                     step_duration))
                target_energy = self._other_step_memo[1]
        if _kernels is not None:  # on the orbit, the same floats compiled; else None
            out = _kernels.timing_step(com_y, com_vy, support == "left", next_ankle_y,
                                       time_to_exchange, target_energy, self._energy_memo,
                                       self._step_delay, self._kernel_constants[support])
            if out is not None:
                delay, delay_time, reason, remaining, status, energy, energy_next, used, \
                    progress, self._step_delay = out
                decision = _new_tuple(StepTimingDecision, (
                    delay, delay_time, _KERNEL_REASONS[reason], remaining, time_to_exchange,
                    _KERNEL_STATUSES[status], energy, energy_next, used, progress,
                    self._step_delay))  # fmt: skip
                self.last = decision
                return decision
        c = self.config
        inward = -1.0 if support == "left" else 1.0
        edge = self._outer_edge[support]
        next_edge = next_ankle_y - edge  # the next sole is the mirror side: its outer edge
        position = inward * (com_y - edge)
        velocity = inward * com_vy
        step_length = inward * (next_edge - edge)
        ankle_distance = inward * next_ankle_y
        isfinite = math.isfinite
        geometry_ok = (isfinite(com_y) and isfinite(com_vy) and isfinite(next_ankle_y)
                       and isfinite(time_to_exchange)
                       and ankle_distance >= c.min_ankle_distance)  # fmt: skip
        if target_energy is None and geometry_ok:
            key, target_energy = self._energy_memo  # E_t again only for another distance
            if ankle_distance != key:
                target_energy = self.target_energy(ankle_distance)
                self._energy_memo = (ankle_distance, target_energy)
        if (not geometry_ok or target_energy is None or not isfinite(target_energy)):
            decision = StepTimingDecision(
                delay=False, delay_time=0.0, reason=DelayReason.NONE, predicted_remaining=0.0,
                scheduled_remaining=time_to_exchange if isfinite(time_to_exchange) else 0.0,
                status=OrbitStatus.INVALID_GEOMETRY, energy=0.0, energy_next=0.0,
                target_energy=target_energy if target_energy is not None
                and isfinite(target_energy) else 0.0,
                progress=0.0, step_delay=self._step_delay)  # fmt: skip
            self.last = decision
            return decision
        remaining, status, energy, energy_next = predict_exchange(
            position, velocity, step_length, target_energy, self._k, c.prediction_horizon)
        progress = position / step_length
        reason = _NO_DELAY
        if remaining - time_to_exchange > c.sensorimotor_lag:
            reason = DelayReason.LATE_PREDICTION
        elif time_to_exchange < _DUE_PERIODS * self.period and progress < c.min_progress:
            reason = DelayReason.INSUFFICIENT_PROGRESS
        delay = reason is not _NO_DELAY
        if delay and self._step_delay + self.period > c.max_delay_per_step + 1e-12:
            delay, reason = False, DelayReason.LIMIT_REACHED
        if delay:
            self._step_delay += self.period
        decision = _new_tuple(StepTimingDecision, (
            delay, self.period if delay else 0.0, reason, remaining, time_to_exchange, status,
            energy, energy_next, target_energy, progress, self._step_delay))
        self.last = decision
        return decision
