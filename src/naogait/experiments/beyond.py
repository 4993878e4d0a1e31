"""Beyond the thesis: the push-recovery map and the fastest speeds, by bisection."""

from __future__ import annotations

import math

from naogait.experiments.campaign import BisectionOutcome
from naogait.experiments.claims import CLAIMS, thesis_cell
from naogait.experiments.common import direction_name
from naogait.experiments.gait import GAIT_REASONS
from naogait.experiments.plan import Plan
from naogait.experiments.results import NONE_OF_GRID, Measured, Table
from naogait.experiments.section import (
    CONTROLLER,
    Analysis,
    Axis,
    Cell,
    Grid,
    SearchSection,
    configuration_table,
)
from naogait.experiments.spec import CONTROLLER_NAMES, CONTROLLERS, MAP_CONTROLLERS, TrialRecord
from naogait.walk import CommandLimits

__all__ = ["MAP", "SPEEDS", "threshold_text"]

#: Motions of the speed search with their units.
_MOTIONS = (("forward", "m/s"), ("sideways", "m/s"), ("turn", "rad/s"))


def threshold_text(outcome: BisectionOutcome, at_zero: str = "fails at 0") -> str:
    """A bisection result as text: ``>= hi``, ``< lo`` or the largest survived value.

    ``at_zero`` names a search whose bracket starts at 0 and fails there already (a robot
    that falls without any push, or on the spot).
    """
    th = outcome.threshold
    if th.censored == "above":
        return f">= {th.lower:g}"
    if th.censored == "below":
        return at_zero if th.upper == 0.0 else f"< {th.upper:g}"
    return f"{th.lower:.2f}"


# --------------------------------------------------------------------------------------------
# the push-recovery map


def _map_grid(plan: Plan) -> Grid:
    return Grid((Axis("mode", plan.map_modes), Axis("direction", plan.map_directions),
                 Axis(CONTROLLER, MAP_CONTROLLERS)), plan.map_seeds)  # fmt: skip


def _map_bracket(plan: Plan, cell: Cell) -> tuple[float, float, float]:
    return (*plan.map_bracket, plan.map_tolerance)


def _map_speed(plan: Plan, mode: str) -> float:
    """The forward speed of a map mode [m/s]."""
    return {"forward": plan.map_forward_speed, "forward_fast": plan.map_fast_speed}.get(mode, 0.0)


def _map_mode_label(plan: Plan, mode: str) -> str:
    """A map mode as text: ``on the spot``, ``forward 0.1 m/s``."""
    if mode in ("forward", "forward_fast"):
        return f"forward {_map_speed(plan, mode):g} m/s"
    return mode.replace("_", " ")


def _map_params(plan: Plan, cell: Cell, value: float, seed: int) -> dict:
    mode, direction, _ = cell
    impulse = round(value, 6)
    params = {"mode": mode, "vx": _map_speed(plan, mode), "impulse": impulse,
              # no push has no direction: one shared trial for every direction
              "direction": direction if impulse > 0.0 else 0.0,
              "push_time": plan.map_push_time, "duration": plan.map_push_time + plan.map_after}
    if mode == "forward_fast":  # beyond the default limits: walked, not clipped (Plan)
        params["command_limits"] = "reach"
    return params


def _map_name(cell: Cell) -> str:
    mode, direction, controller = cell
    return f"{mode}/{direction_name(direction)}/{controller}"


def _map_analyse(plan: Plan, outcomes: dict[Cell, BisectionOutcome]) -> Analysis:
    """Tables and polar figure of the largest survived impulses."""
    configuration = {"directions_deg": [math.degrees(d) for d in plan.map_directions],
                     "modes": list(plan.map_modes), "pulse_s": 0.1,
                     "bracket_N_s": list(plan.map_bracket), "tolerance_N_s": plan.map_tolerance,
                     "forward_speed_m_s": plan.map_forward_speed,
                     "fast_speed_m_s": plan.map_fast_speed,
                     "fast_command_limits": "the legs' reach (WalkConfig(command=None))",
                     "push_time_s": plan.map_push_time, "record_after_push_s": plan.map_after,
                     "level_survived": "every seed survives"}  # fmt: skip
    summary = (
        f"The largest impulse (0.1 s pulse on the torso) that every seed survives, in "
        f"{len(plan.map_directions)} directions, while "
        f"{', '.join(_map_mode_label(plan, m) for m in plan.map_modes)}, per "
        f"configuration, by bisection on [{plan.map_bracket[0]:g}, {plan.map_bracket[1]:g}] "
        f"N s to {plan.map_tolerance:g} N s. Directions name where the push moves the robot. "
        f"'>= x' means even the top of the bracket was survived; 'falls unpushed' that the "
        f"gait fell without a push. The thesis publishes no such map.")
    metrics = {}
    values: dict[str, dict[str, list[float]]] = {}
    tables = []
    for mode in plan.map_modes:
        values[mode] = {c: [] for c in MAP_CONTROLLERS}
        for direction in plan.map_directions:
            for c in MAP_CONTROLLERS:
                o = outcomes[(mode, direction, c)]
                th = o.threshold
                values[mode][c].append(0.0 if th.lower is None else float(th.lower))
                metrics[o.problem.key] = {
                    "lower_N_s": th.lower, "upper_N_s": th.upper, "censored": th.censored,
                    "evaluations": [list(e) for e in th.evaluations]}  # fmt: skip
        tables.append(configuration_table(
            f"Largest survived impulse [N s], {_map_mode_label(plan, mode)}",
            ("push moves the robot",), plan.map_directions, MAP_CONTROLLERS,
            lambda d: (direction_name(d),),
            lambda c, d, m=mode: threshold_text(outcomes[(m, d, c)], "falls unpushed")))
    rows = []
    for better, worse in (("am", "open_loop"), ("am_timing", "am"), ("am_timing", "open_loop"),
                          ("am_timing_step", "am_timing"), ("am_timing_step", "open_loop"),
                          ("defaults", "am_timing_step")):
        wins = ties = losses = 0
        for mode in plan.map_modes:
            for a, b in zip(values[mode][better], values[mode][worse], strict=True):
                if a > b + plan.map_tolerance:
                    wins += 1
                elif b > a + plan.map_tolerance:
                    losses += 1
                else:
                    ties += 1
        rows.append((f"{CONTROLLER_NAMES[better]} vs {CONTROLLER_NAMES[worse]}", str(wins),
                     str(ties), str(losses)))  # fmt: skip
    tables.append(Table(
        f"Cells (mode x direction) where the first configuration survives more (by more than "
        f"the {plan.map_tolerance:g} N s tolerance), the same, or less",
        ("pair", "more", "same", "less"), tuple(rows)))
    return Analysis(summary, configuration, tables, {}, metrics,
                    {"map": {"directions": list(plan.map_directions), "values": values,
                             "labels": {m: _map_mode_label(plan, m) for m in plan.map_modes}}})


#: The push-recovery map: per gait mode x direction x configuration, the largest impulse
#: every seed survives.
MAP = SearchSection("map", "Beyond the thesis: push-recovery map", "push", _map_grid,
                    _map_bracket, _map_params, _map_name, _map_analyse)


# --------------------------------------------------------------------------------------------
# the fastest speeds


def _speed_limits() -> tuple[float, float, float]:
    """Engine command maxima (forward, sideways [m/s], turn [rad/s]): the bisection tops."""
    limits = CommandLimits()
    return (limits.forward, limits.sideways, limits.turn)


def _speeds_grid(plan: Plan) -> Grid:
    return Grid((Axis("motion", tuple(m for m, _ in _MOTIONS)), Axis(CONTROLLER, CONTROLLERS)),
                plan.speed_seeds)


def _speeds_bracket(plan: Plan, cell: Cell) -> tuple[float, float, float]:
    i = [m for m, _ in _MOTIONS].index(cell[0])
    return 0.0, _speed_limits()[i], plan.speed_tolerance[i]


def _speeds_params(plan: Plan, cell: Cell, value: float, seed: int) -> dict:
    motion = cell[0]
    v = round(value, 6)
    discard = min(2.0, plan.speed_duration / 2.0)
    # a zero command is the same walk on the spot for every motion: shared
    return {"direction": motion if v > 0.0 else "on_spot",
            "vx": v if motion == "forward" else 0.0, "vy": v if motion == "sideways" else 0.0,
            "vtheta": v if motion == "turn" else 0.0, "duration": plan.speed_duration,
            "discard": discard, "window": plan.speed_duration - discard}  # fmt: skip


def _speeds_survived(plan: Plan, record: TrialRecord) -> bool:
    return (record.ok and not record.result.get("fell", True)
            and record.result.get("progress", 0.0) >= plan.speed_progress)  # fmt: skip


def _speeds_analyse(plan: Plan, outcomes: dict[Cell, BisectionOutcome]) -> Analysis:
    """Fastest speeds, next to the largest stable speeds of thesis 6.2."""
    limits = _speed_limits()
    configuration = {"duration_s": plan.speed_duration, "progress": plan.speed_progress,
                     "engine_limits": {"forward_m_s": limits[0], "sideways_m_s": limits[1],
                                       "turn_rad_s": limits[2]},
                     "tolerances": list(plan.speed_tolerance)}  # fmt: skip
    summary = (
        f"The fastest command that every seed walks for {plan.speed_duration:g} s without "
        f"falling while covering at least {100 * plan.speed_progress:g} % of the commanded "
        f"displacement (or turn), by bisection up to the engine's command limits "
        f"({limits[0]:g} m/s, {limits[1]:g} m/s, {limits[2]:g} rad/s); '>=' marks a "
        f"search that reached the limit.")
    rows, metrics, measured = [], {}, {}
    for (motion, unit), tol in zip(_MOTIONS, plan.speed_tolerance, strict=True):
        for c in CONTROLLERS:
            o = outcomes[(motion, c)]
            claim = f"speeds/{motion}/{c}"
            rows.append((motion, CONTROLLER_NAMES[c], threshold_text(o, "falls on the spot"),
                         unit, thesis_cell(claim, ".2f")))  # fmt: skip
            metrics[o.problem.key] = {"lower": o.threshold.lower, "upper": o.threshold.upper,
                                      "censored": o.threshold.censored,
                                      "evaluations": [list(e)
                                                      for e in o.threshold.evaluations]}
            if claim in CLAIMS:
                measured[claim] = Measured(
                    NONE_OF_GRID if o.threshold.lower is None else o.threshold.lower,
                    GAIT_REASONS, resolution=tol,
                    lower_bound=o.threshold.censored == "above")  # fmt: skip
    tables = [Table("Fastest speed per configuration",
                    ("motion", "configuration", "fastest", "unit", "thesis (6.2)"),
                    tuple(rows))]  # fmt: skip
    figures = {"speeds": {"values": {
        motion: {c: outcomes[(motion, c)].threshold.lower for c in CONTROLLERS}
        for motion, _ in _MOTIONS}}}  # fmt: skip
    return Analysis(summary, configuration, tables, measured, metrics, figures)


#: The fastest speeds: per motion x configuration, the fastest command every seed walks.
SPEEDS = SearchSection("speeds", "Beyond the thesis: fastest speeds", "walk", _speeds_grid,
                       _speeds_bracket, _speeds_params, lambda cell: f"{cell[0]}/{cell[1]}",
                       _speeds_analyse, _speeds_survived)
