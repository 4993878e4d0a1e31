"""Explicit footsteps: validated, clipped to the footstep region, planned one after the other.

A footstep request names the foot that swings and its landing pose ``(x, y, yaw)``
[m, m, rad] in the frame of the previous footstep's sole, which is the support sole of this
step (NAOqi's ``setFootSteps`` convention: each step relative to the other foot). The sides
alternate. Each request may carry its own duration [s].

Clipping (thesis 4.3, :mod:`naogait.walk.reach`), in the support-sole frame:

1. the yaw to ``|yaw| <= FootstepConfig.max_step_yaw``;
2. the position to the nearest point of the reach disk less the collision wedge, for that
   yaw (:func:`~naogait.walk.reach.nearest_feasible`);
3. the duration to ``[min_step_duration, max_step_duration]``, in whole cycles.

What was clipped is reported per step (:class:`ClippedFootstep`). The planner then executes
the steps in order (:func:`~naogait.walk.footsteps.plan_explicit_step`) and ends with a
closing step that puts the other foot beside the last one
(:func:`~naogait.walk.footsteps.plan_closing_step`), so that the robot stands with its feet
side by side, as after a walk.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass

from naogait.errors import InvalidInput
from naogait.walk.footsteps import FootstepConfig
from naogait.walk.ground import GroundPose
from naogait.walk.reach import FootstepLimits, nearest_feasible

__all__ = ["ClippedFootstep", "FootstepPlan", "FootstepRequest", "clip_footsteps"]

_SIDES = ("left", "right")


def _finite(value: object, name: str, unit: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise InvalidInput(f"{name} must be a finite number [{unit}], got {value!r}")
    f = float(value)
    if not math.isfinite(f):
        raise InvalidInput(f"{name} must be finite [{unit}], got {value!r}")
    return f


@dataclass(frozen=True)
class FootstepRequest:
    """One explicit footstep.

    Attributes:
        side: The foot that swings, ``"left"`` or ``"right"``.
        x: Landing position forward of the previous step's sole [m].
        y: Landing position left of the previous step's sole [m] (about +0.1 m for a left
            foot beside a right one).
        yaw: Landing heading relative to the previous step's sole [rad].
        duration: Step duration [s]; ``None`` is the planner's step duration.
    """

    side: str
    x: float
    y: float
    yaw: float = 0.0
    duration: float | None = None

    @classmethod
    def parse(cls, item: object, index: int = 0) -> FootstepRequest:
        """A request from a :class:`FootstepRequest`, a mapping or a sequence.

        Mappings have the keys ``side``, ``x``, ``y`` and optionally ``yaw`` and
        ``duration``; sequences are ``(side, x, y[, yaw[, duration]])``.

        Raises:
            InvalidInput: an unknown side, a missing, non-finite or non-numeric value, a
                non-positive duration, or an unknown key (the message names the step).
        """
        where = f"footstep {index}"
        if isinstance(item, FootstepRequest):
            fields = {"side": item.side, "x": item.x, "y": item.y, "yaw": item.yaw,
                      "duration": item.duration}  # fmt: skip
        elif isinstance(item, Mapping):
            unknown = sorted(set(item) - {"side", "x", "y", "yaw", "duration"})
            if unknown:
                raise InvalidInput(f"{where} has unknown keys {unknown}; use side, x, y, yaw, "
                                   f"duration")
            missing = [k for k in ("side", "x", "y") if k not in item]
            if missing:
                raise InvalidInput(f"{where} lacks {missing}")
            fields = {"yaw": 0.0, "duration": None, **item}
        elif isinstance(item, Sequence) and not isinstance(item, str) and 3 <= len(item) <= 5:
            values = [*item, 0.0, None][:5] if len(item) == 3 else [*item, None][:5]
            fields = dict(zip(("side", "x", "y", "yaw", "duration"), values, strict=True))
        else:
            raise InvalidInput(f"{where} must be (side, x, y[, yaw[, duration]]) or a mapping "
                               f"with side, x, y, yaw, duration; got {item!r}")
        side = fields["side"]
        if side not in _SIDES:
            raise InvalidInput(f"{where}: side must be 'left' or 'right', got {side!r}")
        duration = fields["duration"]
        if duration is not None:
            duration = _finite(duration, f"{where}: duration", "s")
            if duration <= 0.0:
                raise InvalidInput(f"{where}: duration must be positive [s], got {duration}")
        return cls(side=side, x=_finite(fields["x"], f"{where}: x", "m"),
                   y=_finite(fields["y"], f"{where}: y", "m"),
                   yaw=_finite(fields["yaw"], f"{where}: yaw", "rad"), duration=duration)

    @property
    def pose(self) -> GroundPose:
        """The landing pose in the previous step's sole frame."""
        return GroundPose(self.x, self.y, self.yaw)


@dataclass(frozen=True)
class ClippedFootstep:
    """A footstep as requested and as it will be executed.

    Attributes:
        requested: The request.
        planned: The request after clipping (its duration a whole number of cycles).
        duration_ticks: The planned duration [cycles].
        position_clipped: The landing position was moved into the footstep region.
        yaw_clipped: The landing yaw was limited to ``max_step_yaw``.
        duration_clipped: The duration was limited to the step-duration range.
    """

    requested: FootstepRequest
    planned: FootstepRequest
    duration_ticks: int
    position_clipped: bool = False
    yaw_clipped: bool = False
    duration_clipped: bool = False

    @property
    def side(self) -> str:
        """The foot that swings."""
        return self.planned.side

    @property
    def pose(self) -> GroundPose:
        """The planned landing pose in the support sole's frame [m, m, rad]."""
        return self.planned.pose

    @property
    def clipped(self) -> bool:
        """Anything was changed (the rounding of the duration to cycles aside)."""
        return self.position_clipped or self.yaw_clipped or self.duration_clipped

    def describe(self) -> str:
        """What was clipped, in words (empty when nothing was)."""
        parts = []
        req, got = self.requested, self.planned
        if self.position_clipped:
            parts.append(f"position ({req.x:.3f}, {req.y:.3f}) m -> ({got.x:.3f}, {got.y:.3f})"
                         f" m")
        if self.yaw_clipped:
            parts.append(f"yaw {req.yaw:.3f} rad -> {got.yaw:.3f} rad")
        if self.duration_clipped:
            parts.append(f"duration {req.duration:.3f} s -> {got.duration:.3f} s")
        return "; ".join(parts)


@dataclass(frozen=True)
class FootstepPlan:
    """Explicit footsteps after clipping, executed in order, then a closing step.

    Attributes:
        steps: The steps, in order.
    """

    steps: tuple[ClippedFootstep, ...]

    @property
    def clipped(self) -> tuple[int, ...]:
        """Indices of the steps that were clipped."""
        return tuple(i for i, step in enumerate(self.steps) if step.clipped)

    def report(self) -> list[str]:
        """One line per clipped step: its index and what was changed."""
        return [f"footstep {i} ({self.steps[i].requested.side}): {self.steps[i].describe()}"
                for i in self.clipped]

    def as_dicts(self) -> list[dict[str, object]]:
        """The planned steps as JSON-ready dicts (with a ``clipped`` list per step)."""
        out = []
        for step in self.steps:
            p = step.planned
            what = [name for name, flag in (("position", step.position_clipped),
                                            ("yaw", step.yaw_clipped),
                                            ("duration", step.duration_clipped)) if flag]
            out.append({"side": p.side, "x": p.x, "y": p.y, "yaw": p.yaw,
                        "duration": p.duration, "clipped": what})  # fmt: skip
        return out


def clip_footsteps(steps: Iterable[object], limits: FootstepLimits, config: FootstepConfig,
                   period: float) -> FootstepPlan:
    """Validate explicit footsteps and clip them to the footstep region (module docstring).

    Args:
        steps: Footsteps (anything :meth:`FootstepRequest.parse` takes), in order.
        limits: The footstep region of the model.
        config: The planner's tunables (``max_step_yaw``, ``min_step_duration``,
            ``max_step_duration``, ``step_duration``).
        period: Control period [s].

    Returns:
        The plan, with what was clipped.

    Raises:
        InvalidInput: no steps, a malformed step, or two consecutive steps of one foot.
    """
    if isinstance(steps, str | bytes | Mapping) or not isinstance(steps, Iterable):
        raise InvalidInput(f"steps must be a sequence of footsteps, got {steps!r}")
    requests = [FootstepRequest.parse(item, i) for i, item in enumerate(steps)]
    if not requests:
        raise InvalidInput("steps must hold at least one footstep")
    for i in range(1, len(requests)):
        if requests[i].side == requests[i - 1].side:
            raise InvalidInput(f"footsteps {i - 1} and {i} both swing the {requests[i].side} "
                               f"foot; the sides must alternate")
    lo = max(1, round(config.min_step_duration / period))
    hi = max(lo, round(config.max_step_duration / period))
    out = []
    for req in requests:
        sign = 1.0 if req.side == "left" else -1.0
        yaw = max(-config.max_step_yaw, min(config.max_step_yaw, req.yaw))
        x, y, moved = nearest_feasible(limits, sign, req.x, req.y, yaw)
        wanted = config.step_duration if req.duration is None else req.duration
        ticks = round(wanted / period)
        duration_clipped = req.duration is not None and not lo <= ticks <= hi
        ticks = min(hi, max(lo, ticks))
        planned = FootstepRequest(req.side, x, y, yaw, ticks * period)
        out.append(ClippedFootstep(req, planned, ticks, position_clipped=moved,
                                   yaw_clipped=yaw != req.yaw,
                                   duration_clipped=duration_clipped))  # fmt: skip
    return FootstepPlan(tuple(out))
