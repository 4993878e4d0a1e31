"""Thesis 6.2, gait stability: raw-gyro standard deviation against step size (Fig. 6.1)."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from naogait.experiments.claims import thesis_cell
from naogait.experiments.common import fell, fmt_num, mean_finite
from naogait.experiments.metrics import largest_stable
from naogait.experiments.plan import Plan
from naogait.experiments.results import NONE_OF_GRID, Measured, Table
from naogait.experiments.rig import DEFAULT_TRIAL
from naogait.experiments.section import (
    CONTROLLER,
    Analysis,
    Axis,
    Cell,
    Cells,
    Grid,
    TrialSection,
    Video,
    configuration_table,
)
from naogait.experiments.spec import CONTROLLER_NAMES, CONTROLLERS, TrialRecord

__all__ = ["GAIT_REASONS", "SECTION", "step_speed"]

GAIT_REASONS = {
    "higher": "The simulated body is closer to the controller's model than the real NAO was "
              "(its model error is drawn from stated ranges, and contacts are rigid boxes), so "
              "the open-loop pattern may walk better than on the thesis' robot.",
    "lower": "The simulation's reality gap (40 ms lag, backlash, soft servos, model error) may "
             "be harsher than the thesis' robot, or the controller gains, which the thesis does "
             "not give, may be weaker than the thesis' own.",
}

#: Walking directions and the gyro axis whose standard deviation measures each (the pitch
#: rate for forward walking, the roll rate for sideways walking).
_DIRECTIONS = (("forward", 1), ("sideways", 0))


def step_speed(plan: Plan, direction: str, step: float | None) -> float:
    """Walking speed of a step size [m/s]; :data:`NONE_OF_GRID` for no stable step.

    Forward ``vx = step / T_step``; sideways, led by one foot that moves by ``2 vy T_step``,
    ``vy = step / (2 T_step)``.
    """
    if step is None:
        return NONE_OF_GRID
    return step / plan.step_duration if direction == "forward" else step / (
        2.0 * plan.step_duration)


def _grid(plan: Plan) -> Grid:
    return Grid((Axis("direction", tuple(d for d, _ in _DIRECTIONS)),
                 Axis(CONTROLLER, CONTROLLERS), Axis("step", plan.gait_steps)),
                plan.gait_seeds)  # fmt: skip


def _params(plan: Plan, cell: Cell, seed: int) -> dict:
    direction, _, step = cell
    speed = step_speed(plan, direction, step)
    return {"direction": direction, "step": step,
            "vx": speed if direction == "forward" else 0.0,
            "vy": speed if direction == "sideways" else 0.0, "vtheta": 0.0,
            "duration": plan.gait_discard + plan.gait_window, "discard": plan.gait_discard,
            "window": plan.gait_window, "step_duration": plan.step_duration}  # fmt: skip


def _video(plan: Plan) -> Video:
    return Video(("forward", "am_timing", plan.gait_steps[len(plan.gait_steps) // 2]),
                 "6.2_forward_walk.mp4")


def _reduce(plan: Plan, cell: Cell, records: list[TrialRecord]) -> dict:
    """Mean gyro std of the direction's axis [rad/s], falls, stability and trials of a cell."""
    axis = dict(_DIRECTIONS)[cell[0]]
    ok = [r for r in records if r.ok]
    values = [r.result["gyro_std"][axis] for r in ok if r.result.get("gyro_std") is not None]
    return {"std": mean_finite(values), "falls": sum(fell(r) for r in ok),
            "stable": bool(ok) and not any(fell(r) for r in ok), "trials": len(records)}


def _deg_mean(values: Sequence[float], idx: Sequence[int]) -> float | None:
    vals = [values[i] for i in idx if math.isfinite(values[i])]
    return math.degrees(float(np.mean(vals))) if vals else None


def _analyse(plan: Plan, cells: Cells, stats: dict[Cell, dict]) -> Analysis:
    """Gyro std per step size, largest stable step, and the thesis comparison."""
    steps = plan.gait_steps
    configuration = {
        "step_sizes_m": list(steps), "step_duration_s": plan.step_duration,
        "record_s": plan.gait_discard + plan.gait_window, "discarded_s": plan.gait_discard,
        "window_s": plan.gait_window, "controllers": list(CONTROLLERS),
        "forward_command": "vx = step / T_step", "sideways_command": "vy = step / (2 T_step)",
    }  # fmt: skip
    summary = (
        f"After standing {DEFAULT_TRIAL.lead_in:g} s, walks of "
        f"{plan.gait_discard + plan.gait_window:g} s at step sizes "
        f"{', '.join(f'{1000 * s:g}' for s in steps)} mm, forward and sideways, per "
        f"controller configuration and seed; the standard deviation of the raw gyro over "
        f"{plan.gait_window:g} s after discarding {plan.gait_discard:g} s (pitch rate for "
        f"forward walking, roll rate for sideways). A step size is stable if no seed fell.")
    largest: dict[tuple[str, str], float | None] = {}
    curves: dict[str, dict[str, dict[str, list]]] = {}
    metrics: dict[str, dict] = {}
    tables: list[Table] = []
    for direction, _ in _DIRECTIONS:
        curves[direction] = {}
        for c in CONTROLLERS:
            cell = [stats[(direction, c, s)] for s in steps]
            top = largest_stable(steps, [s["stable"] for s in cell])
            largest[(direction, c)] = top
            curves[direction][c] = {"step": list(steps), "std": [s["std"] for s in cell],
                                    "falls": [s["falls"] for s in cell]}  # fmt: skip
            metrics[f"{direction}/{c}"] = {
                "step_m": list(steps), "gyro_std_rad_s": [s["std"] for s in cell],
                "falls": [s["falls"] for s in cell], "trials": [s["trials"] for s in cell],
                "largest_stable_step_m": top,
                "largest_stable_speed_m_s": None if top is None else step_speed(plan, direction,
                                                                                top),
            }  # fmt: skip

        def std_cell(c: str, step: float, direction: str = direction) -> str:
            s = stats[(direction, c, step)]
            std_deg = math.degrees(s["std"]) if math.isfinite(s["std"]) else None
            return f"{fmt_num(std_deg, 2)} ({s['falls']}/{s['trials']} fell)"

        tables.append(configuration_table(
            f"{direction.capitalize()} walking: gyro std [deg/s] (falls/trials)",
            ("step [mm]", "speed [m/s]"), steps, CONTROLLERS,
            lambda step, d=direction: (f"{1000 * step:g}", f"{step_speed(plan, d, step):.3f}"),
            std_cell))  # fmt: skip
    rows = []
    for direction, _ in _DIRECTIONS:
        for c in CONTROLLERS:
            top = largest[(direction, c)]
            rows.append((direction, CONTROLLER_NAMES[c],
                         "none" if top is None else f"{1000 * top:g}",
                         "none" if top is None else fmt_num(step_speed(plan, direction, top), 2),
                         thesis_cell(f"6.2/{direction}/{c}", ".2f")))  # fmt: skip
    tables.append(Table("Largest stable step size and speed",
                        ("direction", "configuration", "step [mm]", "speed [m/s]",
                         "thesis [m/s]"), tuple(rows)))  # fmt: skip
    measured: dict[str, Measured] = {}
    for direction, _ in _DIRECTIONS:
        grid = (steps[1] - steps[0]) if len(steps) > 1 else 0.01
        speed = {c: step_speed(plan, direction, largest[(direction, c)]) for c in CONTROLLERS}
        for c in ("am", "open_loop"):
            measured[f"6.2/{direction}/{c}"] = Measured(
                speed[c], GAIT_REASONS, resolution=step_speed(plan, direction, grid))
        measured[f"6.2/{direction}/am_raises_speed"] = Measured(
            (speed["am"], speed["open_loop"]), {"opposite": GAIT_REASONS["higher"]})
        both = [i for i in range(len(steps))
                if all(curves[direction][c]["falls"][i] == 0 and math.isfinite(
                    curves[direction][c]["std"][i]) for c in ("am", "open_loop"))]  # fmt: skip
        measured[f"6.2/{direction}/am_lowers_gyro"] = Measured(
            (_deg_mean(curves[direction]["am"]["std"], both),
             _deg_mean(curves[direction]["open_loop"]["std"], both)),
            {"opposite": "Open-loop walking in the simulation may already be calm at these "
                         "step sizes."})  # fmt: skip
    top_both = [i for i in range(len(steps))
                if all(curves["sideways"][c]["falls"][i] == 0 for c in ("am", "am_timing"))]
    top = top_both[-1:] if top_both else []
    measured["6.2/sideways/timing_lowers_gyro"] = Measured(
        (_deg_mean(curves["sideways"]["am_timing"]["std"], top),
         _deg_mean(curves["sideways"]["am"]["std"], top)),
        {"opposite": "Undisturbed walking rarely triggers the timing controller; a difference "
                     "of either sign this small may be noise between seeds."})  # fmt: skip
    return Analysis(summary, configuration, tables, measured, metrics,
                    {"fig6_1": {"curves": curves}})


#: Thesis 6.2: walks per direction x configuration x step size x seed.
SECTION = TrialSection("6.2", "Gait stability", "walk", _grid, _params, _reduce, _analyse,
                       _video)
