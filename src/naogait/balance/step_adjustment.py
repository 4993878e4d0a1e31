"""Capture-point step adjustment: the next footstep moves with the CoM's divergent motion.

Beyond the thesis (it names step-location adaptation as future work). On the 3D-LIPM of the
gait (thesis 4.5, 5.12) the CoM's *divergent component of motion*, the instantaneous capture
point, is

    xi = c + c_dot / omega,        omega = sqrt(g / z_c)                               (1)

and with the ZMP held at ``p`` it diverges from it as ``xi(t) = p + (xi(0) - p) e^{omega t}``
(Englsberger et al. 2015). The undisturbed gait has a capture point ``xi_plan`` at each
moment of the step, the measured CoM state one ``xi_est``
(:mod:`naogait.balance.capture_point` measures ``xi_est`` from the encoders and the attitude,
and learns ``xi_plan`` as the undisturbed gait's own). If the ZMP stays where the gait puts
it, their difference at the scheduled touchdown, ``t_r`` from now, is

    delta_T = (xi_est - xi_plan) e^{omega t_r}                                          (2)

and a footstep moved by ``delta_T`` lands with the capture point where the gait has it
relative to the new support: the next step starts from the nominal offset again (Khadiv et
al. 2016, the step location from the DCM's end-of-step value). The adjustment applied is

    d_i = gain e^{omega t_r} sign(e_i) max(0, |e_i| - m_i),   e = xi_est - xi_plan      (3)

per axis ``i`` of the support sole: the ankle's torque can hold the ZMP anywhere in the
sole, and with the ZMP moved by ``m`` toward the error the capture point's divergence (2)
only grows from what exceeds ``m``; ``m_i`` is ``zmp_reach`` of the distance from the ankle
to the sole's edge in the error's direction (toe, heel, outer or inner edge). The error now
is where its noise is the same all through the step (the undisturbed gait's error stays
within about 1 cm); a deadband on ``delta_T`` would let that noise through early in the
step, where ``e^{omega t_r}`` is 4.6. The adjusted target
``u_nom + d`` (support-sole frame, the nominal yaw kept) is moved to the nearest point of
the footstep region (reach and foot collision, :func:`naogait.walk.reach.nearest_feasible`),
updated every cycle up to ``retarget_end`` of the step, and the swing retargets from its
current position and velocity (:meth:`naogait.walk.swing.SwingTrajectory.retarget`); the
plan after the step moves with the landed foot (:meth:`naogait.walk.schedule.PhaseScheduler.
adjust_current`).

Beyond one step. When the capture point is further than the footstep region reaches, the
step lands at the nearest point of the region (the furthest it can go toward the capture
point; ``shortfall`` says by how much it falls short) and the following steps adjust again.

Slowing down. After an adjustment larger than ``slowdown_distance`` the walk command is
scaled by ``slowdown_factor``, recovering linearly to 1 over ``slowdown_recovery``: the
robot leaves the walk's speed until it has caught itself. The steps queued at the full
speed are planned again at the slowed one when the slowdown begins
(:class:`naogait.engine.stages.pattern.ScheduleStage`), so the step after the adjusted one
is already short.

Tried on the training seeds 0-5 and removed (``docs/balance-design.md``): a deadband on
``delta_T`` (30 and 40 mm: the undisturbed walk fell in 1-3 of 4); a round deadband of
15 mm on ``e`` (sagittal errors the ankle holds made long backward steps); an error against
the plan's capture point instead of the gait's own (the plan follows the adjusted
footsteps, so the adjustment undid itself and oscillated: 3 of 4 undisturbed walks fell); a
target that only grows within a step; emergency steps that touch down early (80-120 ms from
the decision) when the target falls short of the region by 2 cm: the swing leg could not
reach the target in that time, and 4 of 4 walks fell to 1.5 N s pushes that 2 of 4
survived without; ignoring the step-timing delays of an adjusted step; limiting ``t_r`` in
(2) to 0.12 s; no slowing down (34 falls against 32); and a larger footstep region for the
adjusted steps (reach fractions 0.6 and 0.8 of the leg, which the IK reaches at touchdown:
no fewer falls: 30 and 31 of 48 against 30).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import NamedTuple

from naogait.errors import InvalidInput
from naogait.model.joints import SIDES, other_side
from naogait.native import kernels as _kernels
from naogait.physics import GRAVITY

#: The footstep region: ``(swing_side, x, y, yaw) -> (x, y, clipped)``, the nearest landing
#: point inside it in the support-sole frame (:func:`naogait.walk.reach.nearest_feasible`);
#: a pure function of its arguments (:class:`StepAdjustment` reuses its last answer).
FootstepRegion = Callable[[str, float, float, float], tuple[float, float, bool]]

#: Builds a named tuple from a tuple of its fields without its Python-level ``__new__``
#: (the per-cycle results).
_new_tuple = tuple.__new__

__all__ = [
    "AdjustmentDecision",
    "FootstepRegion",
    "StepAdjustment",
    "StepAdjustmentConfig",
    "adjusted_footstep",
]


@dataclass(frozen=True)
class StepAdjustmentConfig:
    """Tunables of the capture-point step adjustment.

    Attributes:
        gain: Fraction of the predicted capture-point error (2) the footstep follows [-];
            1, the LIPM's full correction.
        zmp_reach: Fraction of the ankle-to-edge distance of the support sole the ZMP is
            taken to reach (3) [-]; 0.5: 50 mm toward the toe, 27 toward the heel, 26 and
            19 toward the outer and inner edges. On the training seeds 0-5 (12 walks and
            pushes each, ``docs/balance-design.md``) 31 falls against 37 without the
            adjustment, and none where the walk without it had none; 0.3 gave 32, with
            falls on the spot that the walk without it survived.
        retarget_end: Step phase after which the target is no longer changed [-]; the swing's
            horizontal motion ends at 0.85 of the step (the engine's swing; 0.9 in the
            thesis' 4.4), and a later target would have to be reached in too short a time.
        slowdown_distance: An adjustment larger than this slows the walk [m]; 80 mm. The
            undisturbed gait's own adjustments grow with speed: at 0.25 m/s the capture
            point's nominal, learnt at the speeds of the walk's start, is 2-4 cm off early
            in each step for a few seconds, and the target moves 5-10 cm for a few cycles
            before it comes back (training seed 0). A threshold above most of those keeps a
            fast walk from being slowed by its own gait. Since the queued steps are planned
            again when a slowdown begins (``docs/balance-design.md`` section 20), 60 mm
            (before) slowed the undisturbed fast walks at once: training seeds 0-9, 30 s,
            forward 0.25 m/s 6 of 10 walks kept 80 % of the distance against 9 with 80 mm,
            and turning at -1.5 rad/s 6 against 10; the 1.5 N s pushes in 8 directions
            survived 196 against 193 of 240 (100 mm: 195, and sideways at the reach 5 of 10
            walks passed against 6). 30 mm in the first design (twice its 15 mm round
            deadband).
        slowdown_factor: Command scale right after such an adjustment [-]; 0.3 (0.15 and 0.5
            with the 80 mm threshold: 198 and 195 of the 240 pushes against 193, the
            undisturbed walks no better).
        slowdown_recovery: Time over which the scale returns to 1 [s]; 2 s, eight steps.
    """

    gain: float = 1.0
    zmp_reach: float = 0.5
    retarget_end: float = 0.6
    slowdown_distance: float = 0.08
    slowdown_factor: float = 0.3
    slowdown_recovery: float = 2.0

    def __post_init__(self) -> None:
        for name in ("gain", "slowdown_distance", "slowdown_recovery"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise InvalidInput(f"StepAdjustmentConfig.{name} must be positive and finite, "
                                   f"got {value!r}")  # fmt: skip
        if not (math.isfinite(self.zmp_reach) and 0.0 <= self.zmp_reach <= 1.0):
            raise InvalidInput(f"StepAdjustmentConfig.zmp_reach must be in [0, 1], "
                               f"got {self.zmp_reach!r}")  # fmt: skip
        for name in ("retarget_end", "slowdown_factor"):
            value = getattr(self, name)
            if not 0.0 < value <= 1.0:
                raise InvalidInput(f"StepAdjustmentConfig.{name} must be in (0, 1], "
                                   f"got {value!r}")  # fmt: skip


def adjusted_footstep(region: FootstepRegion, swing_side: str, nominal: tuple[float, float],
                      yaw: float, offset: tuple[float, float]) -> tuple[float, float, float]:
    """The nominal landing point moved by ``offset``, then into the footstep region.

    Args:
        region: The footstep region.
        swing_side: The foot that lands.
        nominal: Nominal landing ankle ``(x, y)`` in the support-sole frame [m].
        yaw: Landing yaw relative to the support sole [rad] (kept).
        offset: Desired displacement ``(dx, dy)`` [m].

    Returns:
        ``(x, y, shortfall)``: the feasible landing point and its distance from the desired
        one [m] (0 when the desired point is feasible).
    """
    want_x, want_y = nominal[0] + offset[0], nominal[1] + offset[1]
    x, y, clipped = region(swing_side, want_x, want_y, yaw)
    return x, y, (math.hypot(want_x - x, want_y - y) if clipped else 0.0)


class AdjustmentDecision(NamedTuple):
    """One cycle of :meth:`StepAdjustment.step`, in the support-sole frame (a named tuple).

    Attributes:
        target: Landing ankle ``(x, y)`` [m] (the nominal one when nothing is adjusted).
        offset: ``target`` less the nominal landing point [m].
        capture_error: The capture-point error now [m] (3).
        predicted_error: The same at touchdown, (2) [m].
        shortfall: Distance from the desired target to the footstep region [m]: how far the
            capture point is beyond what this step reaches.
        changed: The target differs from last cycle's (the swing must retarget).
        speed_scale: Scale of the walk command [-].
    """

    target: tuple[float, float]
    offset: tuple[float, float]
    capture_error: tuple[float, float]
    predicted_error: tuple[float, float]
    shortfall: float
    changed: bool
    speed_scale: float


class StepAdjustment:
    """Moves the running step's landing point with the capture-point error (1)-(3).

    Args:
        region: The footstep region (the planner's).
        soles: Each sole's edges from its ankle ``(x_min, x_max, y_min, y_max)`` [m], by
            side (``NaoModel.foot.sole_rectangle``).
        period: Control period [s].
        config: Tunables.
        com_height: CoM height of the LIPM [m] (the gait's).
        gravity: g [m/s^2].

    Raises:
        InvalidInput: a non-positive or non-finite period or CoM height.
    """

    #: Smallest change of the target passed on to the swing [m]: below a tenth of a
    #: millimetre the retarget would only churn.
    _MIN_CHANGE = 1e-4

    def __init__(self, region: FootstepRegion,
                 soles: Mapping[str, tuple[float, float, float, float]], period: float,
                 config: StepAdjustmentConfig | None = None, *, com_height: float,
                 gravity: float = GRAVITY) -> None:
        for name, value in (("period", period), ("com_height", com_height)):
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0.0):
                raise InvalidInput(f"{name} must be a positive finite number, got {value!r}")
        self.region = region
        self.period = float(period)
        self.config = config or StepAdjustmentConfig()
        k = self.config.zmp_reach
        # margins (forward, backward, left, right) of each support foot [m]
        self._margins = {side: (k * x_max, -k * x_min, k * y_max, -k * y_min)
                         for side, (x_min, x_max, y_min, y_max) in soles.items()}
        # the same by swing side (the support is the other foot)
        self._swing_margins = {other_side(side): m for side, m in self._margins.items()}
        self.omega = math.sqrt(gravity / com_height)
        c = self.config
        self._recovery_per_cycle = (1.0 - c.slowdown_factor) / c.slowdown_recovery * self.period
        # the last question to the region and its answer: region, (side, x, y, yaw), (x, y,
        # clipped)
        self._region_memo: tuple[FootstepRegion, tuple[str, float, float, float],
                                 tuple[float, float, bool]] | None = None
        # the compiled cycle (naogait._kernels.adjust_step) for the planner's footstep region,
        # which carries its limits (naogait.walk.reach.footstep_region); another runs in Python
        limits = getattr(region, "limits", None)
        self._region_floats = getattr(limits, "floats", None)
        self._kernel_constants = (self.omega, float(c.retarget_end), float(c.gain),
                                  self._MIN_CHANGE, float(c.slowdown_distance),
                                  float(c.slowdown_factor), self._recovery_per_cycle)
        self.reset()

    def reset(self) -> None:
        """No step, full speed."""
        self._step_key: tuple | None = None
        self._nominal = (0.0, 0.0)
        self._target = (0.0, 0.0)
        self._scale = 1.0
        self.last: AdjustmentDecision | None = None

    def idle(self) -> float:
        """A cycle without a step to adjust: the speed scale recovers; returns it."""
        self._recover()
        return self._scale

    def _recover(self) -> None:
        """The scale recovers by ``(1 - slowdown_factor) / slowdown_recovery`` per second."""
        self._scale = min(1.0, self._scale + self._recovery_per_cycle)

    def _region(self, swing_side: str, x: float, y: float, yaw: float) -> tuple[
            float, float, bool]:
        """The region's answer, asked again only for another question.

        The question repeats cycle after cycle while the error stays within the margins.
        """
        question = (swing_side, x, y, yaw)
        memo = self._region_memo
        region = self.region
        if memo is not None and memo[0] is region and memo[1] == question:
            return memo[2]
        answer = region(swing_side, x, y, yaw)
        self._region_memo = (region, question, answer)
        return answer

    def step(self, step_key: tuple, swing_side: str, nominal: tuple[float, float], yaw: float,
             capture_error: tuple[float, float], remaining: float,
             phase: float) -> AdjustmentDecision:
        """One cycle while a step runs.

        Args:
            step_key: Identifies the step (a new key starts a new step: its nominal target
                is taken afresh).
            swing_side: The foot that lands, ``"left"`` or ``"right"``.
            nominal: The step's nominal landing ankle ``(x, y)`` in the support-sole frame [m].
            yaw: Its landing yaw relative to the support sole [rad].
            capture_error: ``xi_est - xi_plan`` in the support-sole frame [m]
                (:class:`naogait.balance.capture_point.CapturePointEstimator`).
            remaining: Scheduled time to touchdown [s] (delays included).
            phase: Step phase [-].

        Returns:
            The decision; with a non-finite input the target stays as it is.

        Raises:
            InvalidInput: ``swing_side`` is not ``"left"``/``"right"``.
        """
        if swing_side not in SIDES:
            raise InvalidInput(f"swing_side must be 'left' or 'right', got {swing_side!r}")
        c = self.config
        if step_key != self._step_key:
            self._step_key = step_key
            self._nominal = (float(nominal[0]), float(nominal[1]))
            self._target = self._nominal
        ex, ey = capture_error
        previous = self._target
        limits = self._region_floats
        if limits is not None and _kernels is not None:  # the same floats, compiled
            out = _kernels.adjust_step(
                self._nominal, previous, yaw, ex, ey, remaining, phase,
                self._swing_margins[swing_side], limits, 1.0 if swing_side == "left" else -1.0,
                self._scale, self._kernel_constants)  # fmt: skip
            if out is not None:
                moved, x, y, off_x, off_y, grown_x, grown_y, shortfall, self._scale = out
                if moved:
                    self._target = (x, y)
                decision = _new_tuple(AdjustmentDecision, (
                    self._target, (off_x, off_y), (ex, ey), (grown_x, grown_y), shortfall, moved,
                    self._scale))  # fmt: skip
                self.last = decision
                return decision
        shortfall = 0.0
        growth = 0.0
        isfinite = math.isfinite
        if not (isfinite(ex) and isfinite(ey) and isfinite(remaining) and isfinite(phase)
                and isfinite(yaw)):  # fmt: skip
            ex = ey = 0.0
        else:
            growth = math.exp(self.omega * max(0.0, remaining))
            if phase <= c.retarget_end:
                front, back, left, right = self._swing_margins[swing_side]
                rx = max(0.0, ex - front) if ex > 0.0 else min(0.0, ex + back)
                ry = max(0.0, ey - left) if ey > 0.0 else min(0.0, ey + right)
                keep = c.gain * growth
                # adjusted_footstep(region, swing_side, nominal, yaw, (keep rx, keep ry))
                want_x, want_y = self._nominal[0] + keep * rx, self._nominal[1] + keep * ry
                # _region(swing_side, want_x, want_y, yaw): the last answer for the same question
                memo = self._region_memo
                question = (swing_side, want_x, want_y, yaw)
                if memo is not None and memo[0] is self.region and memo[1] == question:
                    x, y, clipped = memo[2]
                else:
                    x, y, clipped = self._region(swing_side, want_x, want_y, yaw)
                shortfall = math.hypot(want_x - x, want_y - y) if clipped else 0.0
                if (abs(x - previous[0]) > self._MIN_CHANGE
                        or abs(y - previous[1]) > self._MIN_CHANGE):  # fmt: skip
                    self._target = (x, y)
        target = self._target
        offset = (target[0] - self._nominal[0], target[1] - self._nominal[1])
        if math.hypot(offset[0], offset[1]) > c.slowdown_distance:
            self._scale = min(self._scale, c.slowdown_factor)
        else:  # _recover()
            self._scale = min(1.0, self._scale + self._recovery_per_cycle)
        decision = _new_tuple(AdjustmentDecision, (
            target, offset, (ex, ey), (ex * growth, ey * growth), shortfall,
            target != previous, self._scale))
        self.last = decision
        return decision
