"""Thesis 6.2, gait stability: raw-gyro standard deviation against step size (Fig. 6.1)."""

from __future__ import annotations

import math
from collections import defaultdict
from collections.abc import Sequence

import numpy as np

from naogait.experiments.common import (
    account_trials,
    collect_videos,
    fell,
    fmt_num,
    mean_finite,
    video_flag,
)
from naogait.experiments.metrics import largest_stable
from naogait.experiments.plan import Plan
from naogait.experiments.results import (
    NONE_OF_GRID,
    SectionResult,
    Table,
    compare_effect,
    compare_value,
)
from naogait.experiments.spec import (
    CONTROLLER_NAMES,
    CONTROLLERS,
    TrialRecord,
    TrialSpec,
)
from naogait.experiments.trials import DEFAULT_TRIAL

GAIT_REASONS = {
    "higher": "The simulated body is closer to the controller's model than the real NAO was "
              "(its model error is drawn from stated ranges, and contacts are rigid boxes), so "
              "the open-loop pattern may walk better than on the thesis' robot.",
    "lower": "The simulation's reality gap (40 ms lag, backlash, soft servos, model error) may "
             "be harsher than the thesis' robot, or the controller gains, which the thesis does "
             "not give, may be weaker than the thesis' own.",
}


def specs(plan: Plan) -> tuple[list[TrialSpec], dict[TrialSpec, str]]:
    """Walk trials: step sizes x directions x configurations x seeds; and the video."""
    out, videos = [], {}
    duration = plan.gait_discard + plan.gait_window
    video_step = plan.gait_steps[len(plan.gait_steps) // 2]
    for direction in ("forward", "sideways"):
        for controller in CONTROLLERS:
            for step in plan.gait_steps:
                vx = step / plan.step_duration if direction == "forward" else 0.0
                vy = step / (2.0 * plan.step_duration) if direction == "sideways" else 0.0
                for seed in plan.gait_seeds:
                    chosen = (direction == "forward" and controller == "am_timing"
                              and step == video_step and seed == plan.gait_seeds[0])  # fmt: skip
                    spec = TrialSpec.make(
                        "6.2", "walk", seed, controller, direction=direction, step=step,
                        vx=vx, vy=vy, vtheta=0.0, duration=duration,
                        discard=plan.gait_discard, window=plan.gait_window,
                        step_duration=plan.step_duration,
                        **video_flag(plan, "6.2", chosen))  # fmt: skip
                    out.append(spec)
                    if chosen and "6.2" in plan.videos:
                        videos[spec] = "6.2_forward_walk.mp4"
    return out, videos


def analyse(plan: Plan, records: Sequence[TrialRecord],
            videos: dict[TrialSpec, str]) -> SectionResult:  # fmt: skip
    """Gyro std per step size, largest stable step, and the thesis comparison."""
    res = SectionResult("6.2", "Gait stability", seeds=plan.gait_seeds)
    res.configuration = {
        "step_sizes_m": list(plan.gait_steps), "step_duration_s": plan.step_duration,
        "record_s": plan.gait_discard + plan.gait_window, "discarded_s": plan.gait_discard,
        "window_s": plan.gait_window, "controllers": list(CONTROLLERS),
        "forward_command": "vx = step / T_step", "sideways_command": "vy = step / (2 T_step)",
    }  # fmt: skip
    res.summary = (
        f"After standing {DEFAULT_TRIAL.lead_in:g} s, walks of "
        f"{plan.gait_discard + plan.gait_window:g} s at step sizes "
        f"{', '.join(f'{1000 * s:g}' for s in plan.gait_steps)} mm, forward and sideways, per "
        f"controller configuration and seed; the standard deviation of the raw gyro over "
        f"{plan.gait_window:g} s after discarding {plan.gait_discard:g} s (pitch rate for "
        f"forward walking, roll rate for sideways). A step size is stable if no seed fell.")
    account_trials(res, records)
    cells: dict[tuple[str, str, float], list[TrialRecord]] = defaultdict(list)
    for r in records:
        cells[(r.spec.param("direction"), r.spec.controller, r.spec.param("step"))].append(r)
    largest: dict[tuple[str, str], float | None] = {}
    curves: dict[str, dict[str, dict[str, list]]] = {}
    for direction, axis in (("forward", 1), ("sideways", 0)):
        rows = []
        curves[direction] = {}
        for controller in CONTROLLERS:
            stds, falls, stable = [], [], []
            for step in plan.gait_steps:
                cell = [r for r in cells[(direction, controller, step)] if r.ok]
                values = [r.result["gyro_std"][axis] for r in cell
                          if r.result.get("gyro_std") is not None]  # fmt: skip
                stds.append(mean_finite(values))
                falls.append(sum(fell(r) for r in cell))
                stable.append(bool(cell) and not any(fell(r) for r in cell))
            top = largest_stable(plan.gait_steps, stable)
            largest[(direction, controller)] = top
            curves[direction][controller] = {"step": list(plan.gait_steps), "std": stds,
                                             "falls": falls}  # fmt: skip
            res.metrics[f"{direction}/{controller}"] = {
                "step_m": list(plan.gait_steps), "gyro_std_rad_s": stds, "falls": falls,
                "trials": [len(cells[(direction, controller, s)]) for s in plan.gait_steps],
                "largest_stable_step_m": top,
                "largest_stable_speed_m_s": None if top is None else _speed(plan, direction, top),
            }  # fmt: skip
        for i, step in enumerate(plan.gait_steps):
            row = [f"{1000 * step:g}", f"{_speed(plan, direction, step):.3f}"]
            for controller in CONTROLLERS:
                c = curves[direction][controller]
                n = len(cells[(direction, controller, step)])
                std_deg = math.degrees(c["std"][i]) if math.isfinite(c["std"][i]) else None
                row.append(f"{fmt_num(std_deg, 2)} ({c['falls'][i]}/{n} fell)")
            rows.append(tuple(row))
        res.tables.append(Table(
            f"{direction.capitalize()} walking: gyro std [deg/s] (falls/trials)",
            ("step [mm]", "speed [m/s]", *(CONTROLLER_NAMES[c] for c in CONTROLLERS)),
            tuple(rows)))  # fmt: skip
    thesis = {("forward", "am"): 0.20, ("forward", "open_loop"): 0.08,
              ("sideways", "am"): 0.10, ("sideways", "open_loop"): 0.02}  # fmt: skip
    rows = []
    for direction in ("forward", "sideways"):
        for controller in CONTROLLERS:
            top = largest[(direction, controller)]
            t = thesis.get((direction, controller))
            rows.append((direction, CONTROLLER_NAMES[controller],
                         "none" if top is None else f"{1000 * top:g}",
                         "none" if top is None else fmt_num(_speed(plan, direction, top), 2),
                         "-" if t is None else f"{t:.2f}"))  # fmt: skip
    res.tables.append(Table("Largest stable step size and speed",
                            ("direction", "configuration", "step [mm]", "speed [m/s]",
                             "thesis [m/s]"), tuple(rows)))  # fmt: skip
    for direction in ("forward", "sideways"):
        grid = (plan.gait_steps[1] - plan.gait_steps[0]) if len(plan.gait_steps) > 1 else 0.01
        tol = _speed(plan, direction, grid)
        for controller in ("am", "open_loop"):
            res.comparisons.append(compare_value(
                f"largest stable {direction} speed, {CONTROLLER_NAMES[controller]}",
                thesis[(direction, controller)],
                _speed(plan, direction, largest[(direction, controller)]), tol, "m/s",
                GAIT_REASONS))  # fmt: skip
        res.comparisons.append(compare_effect(
            f"AM raises the largest stable {direction} speed",
            f"{thesis[(direction, 'am')]:.2f} vs {thesis[(direction, 'open_loop')]:.2f} m/s",
            _speed(plan, direction, largest[(direction, "am")]),
            _speed(plan, direction, largest[(direction, "open_loop")]), True, "m/s",
            GAIT_REASONS["higher"]))  # fmt: skip
        both = [i for i, s in enumerate(plan.gait_steps)
                if all(curves[direction][c]["falls"][i] == 0 and math.isfinite(
                    curves[direction][c]["std"][i]) for c in ("am", "open_loop"))]  # fmt: skip
        res.comparisons.append(compare_effect(
            f"AM lowers the gyro std of {direction} walking (step sizes stable in both)",
            "Fig. 6.1: lower with AM at every step size",
            _deg_mean(curves[direction]["am"]["std"], both),
            _deg_mean(curves[direction]["open_loop"]["std"], both), False, "deg/s",
            "Open-loop walking in the simulation may already be calm at these step sizes."))
    top_both = [i for i, s in enumerate(plan.gait_steps)
                if all(curves["sideways"][c]["falls"][i] == 0 for c in ("am", "am_timing"))]
    top = top_both[-1:] if top_both else []
    res.comparisons.append(compare_effect(
        "timing control slightly lowers the sideways gyro std at the top step size",
        "Fig. 6.1b: a slight improvement at the largest step sizes only",
        _deg_mean(curves["sideways"]["am_timing"]["std"], top),
        _deg_mean(curves["sideways"]["am"]["std"], top), False, "deg/s",
        "Undisturbed walking rarely triggers the timing controller; a difference of either "
        "sign this small may be noise between seeds."))
    res.figures["fig6_1"] = {"curves": curves}
    res.videos = collect_videos(records, videos)
    return res


def _deg_mean(values: Sequence[float], idx: Sequence[int]) -> float | None:
    vals = [values[i] for i in idx if math.isfinite(values[i])]
    return math.degrees(float(np.mean(vals))) if vals else None


def _speed(plan: Plan, direction: str, step: float | None) -> float:
    """Walking speed of a step size [m/s]; :data:`NONE_OF_GRID` for no stable step."""
    if step is None:
        return NONE_OF_GRID
    return step / plan.step_duration if direction == "forward" else step / (
        2.0 * plan.step_duration)
