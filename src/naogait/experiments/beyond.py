"""Beyond the thesis: the push-recovery map and the fastest speeds, by bisection."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import replace

from naogait.experiments.campaign import BisectionOutcome, BisectionProblem
from naogait.experiments.common import account_trials, direction_name
from naogait.experiments.gait import GAIT_REASONS
from naogait.experiments.plan import Plan
from naogait.experiments.results import (
    NONE_OF_GRID,
    SectionResult,
    Table,
    compare_value,
)
from naogait.experiments.spec import CONTROLLER_NAMES, CONTROLLERS, TrialRecord, TrialSpec


def map_problems(plan: Plan) -> list[BisectionProblem]:
    """One bisection per gait mode, direction and configuration."""
    problems = []
    lo, hi = plan.map_bracket
    for mode in plan.map_modes:
        for direction in plan.map_directions:
            for controller in CONTROLLERS:
                def specs(value: float, mode=mode, direction=direction,
                          controller=controller) -> list[TrialSpec]:  # fmt: skip
                    impulse = round(value, 6)
                    return [TrialSpec.make(
                        "map", "push", seed, controller, mode=mode,
                        vx=plan.map_forward_speed if mode == "forward" else 0.0,
                        impulse=impulse,
                        # no push has no direction: one shared trial for every direction
                        direction=direction if impulse > 0.0 else 0.0,
                        push_time=plan.map_push_time,
                        duration=plan.map_push_time + plan.map_after) for seed in plan.map_seeds]

                key = f"{mode}/{direction_name(direction)}/{controller}"
                problems.append(BisectionProblem(key, lo, hi, plan.map_tolerance, specs))
    return problems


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


def map_analyse(plan: Plan, outcomes: Sequence[BisectionOutcome]) -> SectionResult:
    """Tables and polar figure of the largest survived impulses."""
    res = SectionResult("map", "Beyond the thesis: push-recovery map", seeds=plan.map_seeds)
    res.configuration = {"directions_deg": [math.degrees(d) for d in plan.map_directions],
                         "modes": list(plan.map_modes), "pulse_s": 0.1,
                         "bracket_N_s": list(plan.map_bracket),
                         "tolerance_N_s": plan.map_tolerance,
                         "forward_speed_m_s": plan.map_forward_speed,
                         "push_time_s": plan.map_push_time, "record_after_push_s": plan.map_after,
                         "level_survived": "every seed survives"}  # fmt: skip
    res.summary = (
        f"The largest impulse (0.1 s pulse on the torso) that every seed survives, in "
        f"{len(plan.map_directions)} directions, while "
        f"{', '.join(m.replace('_', ' ') for m in plan.map_modes)}, per "
        f"configuration, by bisection on [{plan.map_bracket[0]:g}, {plan.map_bracket[1]:g}] "
        f"N s to {plan.map_tolerance:g} N s. Directions name where the push moves the robot. "
        f"'>= x' means even the top of the bracket was survived; 'falls unpushed' that the "
        f"gait fell without a push. The thesis publishes no such map.")
    records = list({r.spec: r for o in outcomes for r in o.records}.values())  # shared once
    account_trials(res, records)
    by_key = {o.problem.key: o for o in outcomes}
    values: dict[str, dict[str, list[float]]] = {}
    for mode in plan.map_modes:
        rows = []
        values[mode] = {c: [] for c in CONTROLLERS}
        for direction in plan.map_directions:
            name = direction_name(direction)
            row = [name]
            for c in CONTROLLERS:
                o = by_key[f"{mode}/{name}/{c}"]
                row.append(threshold_text(o, "falls unpushed"))
                th = o.threshold
                values[mode][c].append(0.0 if th.lower is None else float(th.lower))
                res.metrics[o.problem.key] = {
                    "lower_N_s": th.lower, "upper_N_s": th.upper, "censored": th.censored,
                    "evaluations": [list(e) for e in th.evaluations]}  # fmt: skip
            rows.append(tuple(row))
        res.tables.append(Table(f"Largest survived impulse [N s], {mode.replace('_', ' ')}",
                                ("push moves the robot", *(CONTROLLER_NAMES[c]
                                                           for c in CONTROLLERS)),
                                tuple(rows)))  # fmt: skip
    rows = []
    for better, worse in (("am", "open_loop"), ("am_timing", "am"), ("am_timing", "open_loop")):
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
    res.tables.append(Table(
        f"Cells (mode x direction) where the first configuration survives more (by more than "
        f"the {plan.map_tolerance:g} N s tolerance), the same, or less",
        ("pair", "more", "same", "less"), tuple(rows)))
    res.figures["map"] = {"directions": list(plan.map_directions), "values": values}
    return res




def _speed_limits() -> tuple[float, float, float]:
    """Engine command maxima (forward, sideways [m/s], turn [rad/s]): the bisection tops."""
    try:
        from naogait.walk.command import CommandLimits

        lim = CommandLimits()
        return (lim.forward, lim.sideways, lim.turn)
    except ImportError:  # the walk package is not installed: thesis maxima
        return (0.20, 0.10, 0.5)


def speed_problems(plan: Plan) -> list[BisectionProblem]:
    """One bisection per motion (forward, sideways, turn) and configuration."""
    problems = []
    limits = _speed_limits()
    for axis, top, tol in zip(("forward", "sideways", "turn"), limits, plan.speed_tolerance,
                              strict=True):  # fmt: skip
        for controller in CONTROLLERS:
            def specs(value: float, axis=axis, controller=controller) -> list[TrialSpec]:
                v = round(value, 6)
                return [TrialSpec.make(
                    # a zero command is the same walk on the spot for every axis: shared
                    "speeds", "walk", seed, controller, direction=axis if v > 0.0 else "on_spot",
                    vx=v if axis == "forward" else 0.0, vy=v if axis == "sideways" else 0.0,
                    vtheta=v if axis == "turn" else 0.0, duration=plan.speed_duration,
                    discard=min(2.0, plan.speed_duration / 2.0),
                    window=plan.speed_duration - min(2.0, plan.speed_duration / 2.0))
                    for seed in plan.speed_seeds]  # fmt: skip

            def survived(record: TrialRecord, p=plan.speed_progress) -> bool:
                return (record.ok and not record.result.get("fell", True)
                        and record.result.get("progress", 0.0) >= p)  # fmt: skip

            problems.append(BisectionProblem(f"{axis}/{controller}", 0.0, top, tol, specs,
                                             survived=survived))  # fmt: skip
    return problems


def speeds_analyse(plan: Plan, outcomes: Sequence[BisectionOutcome]) -> SectionResult:
    """Fastest speeds, next to the largest stable speeds of thesis 6.2."""
    res = SectionResult("speeds", "Beyond the thesis: fastest speeds", seeds=plan.speed_seeds)
    limits = _speed_limits()
    res.configuration = {"duration_s": plan.speed_duration, "progress": plan.speed_progress,
                         "engine_limits": {"forward_m_s": limits[0], "sideways_m_s": limits[1],
                                           "turn_rad_s": limits[2]},
                         "tolerances": list(plan.speed_tolerance)}  # fmt: skip
    res.summary = (
        f"The fastest command that every seed walks for {plan.speed_duration:g} s without "
        f"falling while covering at least {100 * plan.speed_progress:g} % of the commanded "
        f"displacement (or turn), by bisection up to the engine's command limits "
        f"({limits[0]:g} m/s, {limits[1]:g} m/s, {limits[2]:g} rad/s); '>=' marks a "
        f"search that reached the limit.")
    records = list({r.spec: r for o in outcomes for r in o.records}.values())  # shared once
    account_trials(res, records)
    by_key = {o.problem.key: o for o in outcomes}
    thesis = {("forward", "am"): 0.20, ("forward", "open_loop"): 0.08,
              ("sideways", "am"): 0.10, ("sideways", "open_loop"): 0.02}  # fmt: skip
    rows = []
    for axis, unit, tol in zip(("forward", "sideways", "turn"), ("m/s", "m/s", "rad/s"),
                               plan.speed_tolerance, strict=True):  # fmt: skip
        for c in CONTROLLERS:
            o = by_key[f"{axis}/{c}"]
            t = thesis.get((axis, c))
            rows.append((axis, CONTROLLER_NAMES[c], threshold_text(o, "falls on the spot"), unit,
                         "-" if t is None else f"{t:.2f}"))  # fmt: skip
            res.metrics[o.problem.key] = {"lower": o.threshold.lower,
                                          "upper": o.threshold.upper,
                                          "censored": o.threshold.censored,
                                          "evaluations": [list(e)
                                                          for e in o.threshold.evaluations]}
            if t is not None:
                # the thesis' own grid step (10 mm steps: 0.04 m/s forward, 0.02 m/s
                # sideways) or the search's resolution, whichever is coarser
                grid = 0.04 if axis == "forward" else 0.02
                cmp = compare_value(f"fastest {axis} speed, {CONTROLLER_NAMES[c]}", t,
                                    NONE_OF_GRID if o.threshold.lower is None
                                    else o.threshold.lower, max(grid, tol), unit,
                                    GAIT_REASONS)  # fmt: skip
                if o.threshold.censored == "above":
                    cmp = replace(cmp, simulated=f">= {cmp.simulated} (engine limit)")
                res.comparisons.append(cmp)
    res.tables.append(Table("Fastest speed per configuration",
                            ("motion", "configuration", "fastest", "unit", "thesis (6.2)"),
                            tuple(rows)))  # fmt: skip
    res.figures["speeds"] = {
        "values": {axis: {c: by_key[f"{axis}/{c}"].threshold.lower for c in CONTROLLERS}
                   for axis in ("forward", "sideways", "turn")}}  # fmt: skip
    return res
