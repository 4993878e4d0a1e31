"""The experiments of the thesis' chapter 6, and two beyond it, as seeded scenarios.

Each section builds its trials (:class:`~naogait.experiments.campaign.TrialSpec`) from a
:class:`~naogait.experiments.plan.Plan`, runs them through a
:class:`~naogait.experiments.campaign.Campaign` and analyses the records into a
:class:`~naogait.experiments.results.SectionResult`: tables next to the thesis' own result,
comparisons whose verdicts are computed from the numbers, metrics and figure data.

Sections (numbered as in the thesis):

- ``6.2`` gait stability: raw-gyro standard deviation against step size, forward and
  sideways, and the largest stable step size, per controller configuration (Fig. 6.1).
- ``6.3.1`` tilt and release of the standing robot: rebound peak-rate reduction, settling
  time and the largest recovered tilt (Fig. 6.2).
- ``6.3.2.1`` lateral push while walking on the spot: resynchronisation of the real and
  planned CoM oscillation and survival against impulse (Figs. 6.3, 6.4).
- ``6.3.2.2`` pendulum ball in the back while walking on the spot (Figs. 6.5, 6.6).
- ``6.3.3`` the ball from behind while walking forward (Fig. 6.7).
- ``map`` push-recovery map: largest survived impulse in 8 directions while standing,
  walking on the spot and walking forward, by bisection over seeds.
- ``speeds`` fastest forward, sideways and turning speeds, by bisection.
"""

from __future__ import annotations

import math
from collections import defaultdict
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from naogait.errors import InvalidInput
from naogait.experiments.campaign import (
    CONTROLLERS,
    BisectionOutcome,
    BisectionProblem,
    Campaign,
    TrialRecord,
    TrialSpec,
)
from naogait.experiments.metrics import largest_stable, survival_rate
from naogait.experiments.plan import Plan
from naogait.experiments.results import (
    SectionResult,
    Table,
    compare_effect,
    compare_rate,
    compare_value,
)
from naogait.experiments.trials import DEFAULT_TRIAL

__all__ = ["CONTROLLER_NAMES", "SECTIONS", "SECTION_ORDER", "parse_only", "run_sections"]

#: Readable names of the controller configurations.
CONTROLLER_NAMES: dict[str, str] = {
    "open_loop": "open loop",
    "am": "AM",
    "am_timing": "AM + timing",
}

#: Push direction names [rad -> text]: the direction the push moves the robot.
_DIRECTION_NAMES = {0: "forward", 45: "forward-left", 90: "left", 135: "backward-left",
                    180: "backward", 225: "backward-right", 270: "right",
                    315: "forward-right"}  # fmt: skip


def _direction_name(angle: float) -> str:
    deg = round(math.degrees(angle)) % 360
    return _DIRECTION_NAMES.get(deg, f"{deg} deg")


def _mean(values: Iterable[float]) -> float:
    vals = [v for v in values if v is not None and math.isfinite(v)]
    return float(np.mean(vals)) if vals else float("nan")


def _median(values: Iterable[float]) -> float:
    vals = [v for v in values if v is not None and not math.isnan(v)]
    return float(np.median(vals)) if vals else float("nan")


def _num(value: float | None, digits: int = 2, unit: str = "") -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "n/a"
    if math.isinf(value):
        return "not reached"
    return f"{value:.{digits}f}{(' ' + unit) if unit else ''}"


def _errors(records: Sequence[TrialRecord]) -> list[str]:
    return [f"{r.spec.label}: {r.error.splitlines()[0]}" for r in records if not r.ok]


def _realised(records: Sequence[TrialRecord]) -> dict[str, str]:
    """Engine switches each configuration's trials really set (from the trial results)."""
    out: dict[str, str] = {}
    for r in records:
        applied = r.result.get("controller") if r.ok else None
        if r.spec.controller in out or not isinstance(applied, dict):
            continue
        switches = ", ".join(f"{k}={v}" for k, v in applied.items() if k != "missing")
        missing = applied.get("missing") or []
        text = switches or "no switches"
        if missing:
            text += f" (not in the engine, so not applied: {', '.join(missing)})"
        out[r.spec.controller] = text
    return out


def _fell(record: TrialRecord) -> bool:
    return bool(record.result.get("fell", True))


def _videos(records: Sequence[TrialRecord], names: dict[TrialSpec, str]) -> dict[str, bytes]:
    out = {}
    for r in records:
        data = r.result.get("video_mp4") if r.ok else None
        if data and r.spec in names:
            out[names[r.spec]] = bytes(data)
    return out


def _video_flag(plan: Plan, section: str, chosen: bool) -> dict[str, Any]:
    return {"video": True} if (chosen and section in plan.videos) else {}


# ============================================================================================
# 6.2 gait stability

_GAIT_REASONS = {
    "higher": "The simulated body is closer to the controller's model than the real NAO was "
              "(its model error is drawn from stated ranges, and contacts are rigid boxes), so "
              "the open-loop pattern may walk better than on the thesis' robot.",
    "lower": "The simulation's reality gap (40 ms lag, backlash, soft servos, model error) may "
             "be harsher than the thesis' robot, or the controller gains, which the thesis does "
             "not give, may be weaker than the thesis' own.",
}


def _gait_specs(plan: Plan) -> tuple[list[TrialSpec], dict[TrialSpec, str]]:
    specs, videos = [], {}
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
                        **_video_flag(plan, "6.2", chosen))  # fmt: skip
                    specs.append(spec)
                    if chosen and "6.2" in plan.videos:
                        videos[spec] = "6.2_forward_walk.mp4"
    return specs, videos


def _gait_analyse(plan: Plan, records: Sequence[TrialRecord],
                  videos: dict[TrialSpec, str]) -> SectionResult:  # fmt: skip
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
    res.trials = len(records)
    res.errors = _errors(records)
    res.realised = _realised(records)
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
                stds.append(_mean(values))
                falls.append(sum(_fell(r) for r in cell))
                stable.append(bool(cell) and not any(_fell(r) for r in cell))
            top = largest_stable(plan.gait_steps, stable)
            largest[(direction, controller)] = top
            curves[direction][controller] = {"step": list(plan.gait_steps), "std": stds,
                                             "falls": falls}  # fmt: skip
            res.metrics[f"{direction}/{controller}"] = {
                "step_m": list(plan.gait_steps), "gyro_std_rad_s": stds, "falls": falls,
                "trials": [len(cells[(direction, controller, s)]) for s in plan.gait_steps],
                "largest_stable_step_m": top,
                "largest_stable_speed_m_s": _speed(plan, direction, top),
            }  # fmt: skip
        for i, step in enumerate(plan.gait_steps):
            row = [f"{1000 * step:g}", f"{_speed(plan, direction, step):.3f}"]
            for controller in CONTROLLERS:
                c = curves[direction][controller]
                n = len(cells[(direction, controller, step)])
                std_deg = math.degrees(c["std"][i]) if math.isfinite(c["std"][i]) else None
                row.append(f"{_num(std_deg, 2)} ({c['falls'][i]}/{n} fell)")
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
                         _num(_speed(plan, direction, top), 2),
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
                _GAIT_REASONS))  # fmt: skip
        res.comparisons.append(compare_effect(
            f"AM raises the largest stable {direction} speed",
            f"{thesis[(direction, 'am')]:.2f} vs {thesis[(direction, 'open_loop')]:.2f} m/s",
            _speed(plan, direction, largest[(direction, "am")]),
            _speed(plan, direction, largest[(direction, "open_loop")]), True, "m/s",
            _GAIT_REASONS["higher"]))  # fmt: skip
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
    res.videos = _videos(records, videos)
    return res


def _deg_mean(values: Sequence[float], idx: Sequence[int]) -> float | None:
    vals = [values[i] for i in idx if math.isfinite(values[i])]
    return math.degrees(float(np.mean(vals))) if vals else None


def _speed(plan: Plan, direction: str, step: float | None) -> float | None:
    if step is None:
        return None
    return step / plan.step_duration if direction == "forward" else step / (
        2.0 * plan.step_duration)


# ============================================================================================
# 6.3.1 tilt and release

#: Configurations of the tilt experiment: the thesis compares AM on and off; the timing
#: controller acts only on support exchanges, and a standing robot makes none.
TILT_CONTROLLERS = ("open_loop", "am")

_TILT_REASONS = {
    "higher": "The simulated foot lands on a rigid box with MuJoCo's soft contact, which may "
              "absorb the landing differently from the real NAO's rubber soles.",
    "lower": "Gear backlash and servo compliance in the simulation may let the body rock "
             "longer than on the thesis' robot, or the AM gain (not given in the thesis) may "
             "be lower than the thesis' own.",
}


def _tilt_specs(plan: Plan) -> tuple[list[TrialSpec], dict[TrialSpec, str]]:
    specs, videos = [], {}
    video_angle = plan.tilt_angles[len(plan.tilt_angles) // 2]
    for controller in TILT_CONTROLLERS:
        for angle in plan.tilt_angles:
            for seed in plan.tilt_seeds:
                chosen = controller == "am" and angle == video_angle and seed == plan.tilt_seeds[0]
                spec = TrialSpec.make("6.3.1", "tilt", seed, controller, angle=angle,
                                      duration=plan.tilt_duration,
                                      record=seed == plan.tilt_seeds[0],
                                      **_video_flag(plan, "6.3.1", chosen))  # fmt: skip
                specs.append(spec)
                if chosen and "6.3.1" in plan.videos:
                    videos[spec] = "6.3.1_tilt_release.mp4"
    return specs, videos


def _recovered(r: TrialRecord) -> bool:
    return r.ok and not _fell(r) and math.isfinite(r.result.get("settling_time", math.inf))


def _tilt_analyse(plan: Plan, records: Sequence[TrialRecord],
                  videos: dict[TrialSpec, str]) -> SectionResult:  # fmt: skip
    res = SectionResult("6.3.1", "Disturbance rejection, still robot: tilt and release",
                        seeds=plan.tilt_seeds)  # fmt: skip
    res.configuration = {"tilts_deg": [math.degrees(a) for a in plan.tilt_angles],
                         "record_after_release_s": plan.tilt_duration,
                         "controllers": list(TILT_CONTROLLERS),
                         "stance": "standing, MPC active, ZMP held between the feet"}  # fmt: skip
    res.summary = (
        "The standing robot (feet still, MPC active, ZMP reference between the feet) starts "
        "tilted laterally about the outer edge of a sole and is released. The rebound "
        "reduction compares the peak roll rate of the first rebound with that of the release "
        "swing; the settling time is when roll rate and roll stay inside their bands. A tilt "
        "is recovered if no seed falls and every seed settles. The timing controller is not "
        "run here: it acts on support exchanges and a standing robot makes none.")
    res.trials = len(records)
    res.errors = _errors(records)
    res.realised = _realised(records)
    cells: dict[tuple[str, float], list[TrialRecord]] = defaultdict(list)
    for r in records:
        cells[(r.spec.controller, r.spec.param("angle"))].append(r)
    largest: dict[str, float | None] = {}
    stats: dict[tuple[str, float], dict[str, float]] = {}
    for controller in TILT_CONTROLLERS:
        flags = []
        for angle in plan.tilt_angles:
            cell = cells[(controller, angle)]
            rec = [r for r in cell if _recovered(r)]
            flags.append(bool(cell) and len(rec) == len(cell))
            stats[(controller, angle)] = {
                "reduction": _mean(r.result["rebound_reduction"] for r in rec),
                "settling": _mean(r.result["settling_time"] for r in rec),
                "falls": float(sum(_fell(r) for r in cell if r.ok)),
                "trials": float(len(cell)),
                "recovered": float(len(rec)),
            }
        largest[controller] = largest_stable(plan.tilt_angles, flags)
    common = [largest[c] for c in TILT_CONTROLLERS]
    reference = min(common) if all(c is not None for c in common) else plan.tilt_angles[0]
    res.configuration["reference_tilt_deg"] = math.degrees(reference)
    rows = []
    for angle in plan.tilt_angles:
        row = [f"{math.degrees(angle):g}"]
        for controller in TILT_CONTROLLERS:
            s = stats[(controller, angle)]
            row.append(f"{_num(s['reduction'], 0, '%')} / {_num(s['settling'], 2, 's')} / "
                       f"{int(s['recovered'])}/{int(s['trials'])}")
        rows.append(tuple(row))
    res.tables.append(Table("Rebound reduction / settling time / recovered trials, by tilt",
                            ("tilt [deg]", *(CONTROLLER_NAMES[c] for c in TILT_CONTROLLERS)),
                            tuple(rows)))  # fmt: skip
    thesis_red = {"open_loop": 18.0, "am": 88.0}
    thesis_settle = {"open_loop": 4.0, "am": 1.25}
    ref = {c: stats[(c, reference)] for c in TILT_CONTROLLERS}
    res.tables.append(Table(
        f"At the reference tilt {math.degrees(reference):g} deg (the largest recovered by "
        "every configuration)",
        ("configuration", "rebound reduction [%]", "thesis [%]", "settling [s]", "thesis [s]",
         "largest recovered tilt [deg]"),
        tuple((CONTROLLER_NAMES[c], _num(ref[c]["reduction"], 0), f"{thesis_red[c]:g}",
               _num(ref[c]["settling"], 2), f"{thesis_settle[c]:g}",
               "none" if largest[c] is None else f"{math.degrees(largest[c]):g}")
              for c in TILT_CONTROLLERS)))  # fmt: skip
    for c in TILT_CONTROLLERS:
        res.comparisons.append(compare_value(
            f"rebound reduction, {CONTROLLER_NAMES[c]}", thesis_red[c], ref[c]["reduction"],
            15.0, "%", _TILT_REASONS, digits=0))  # fmt: skip
        res.comparisons.append(compare_value(
            f"settling time, {CONTROLLER_NAMES[c]}", thesis_settle[c], ref[c]["settling"],
            0.5 if c == "am" else 1.5, "s", {
                "higher": _TILT_REASONS["lower"], "lower": _TILT_REASONS["higher"]},
            thesis_text="about 4 s" if c == "open_loop" else None))  # fmt: skip
    res.comparisons.append(compare_effect(
        "AM raises the rebound reduction", "88 % vs 18 %", ref["am"]["reduction"],
        ref["open_loop"]["reduction"], True, "%", _TILT_REASONS["lower"], digits=0))
    res.comparisons.append(compare_effect(
        "AM shortens the settling time", "1.25 s vs about 4 s", ref["am"]["settling"],
        ref["open_loop"]["settling"], False, "s", _TILT_REASONS["lower"]))
    res.comparisons.append(compare_value(
        "largest recovered tilt, AM", 45.0,
        None if largest["am"] is None else math.degrees(largest["am"]), 5.0, "deg", {
            "lower": "The thesis' 45 degrees cannot be literal (errata 6.3.1): a NAO tilted "
                     "that far onto a sole edge is past its tipping angle.",
            "higher": "The tilt grid stops at its largest angle."}, digits=1))  # fmt: skip
    for c in TILT_CONTROLLERS:
        res.metrics[c] = {
            "tilt_deg": [math.degrees(a) for a in plan.tilt_angles],
            "rebound_reduction_percent": [stats[(c, a)]["reduction"] for a in plan.tilt_angles],
            "settling_time_s": [stats[(c, a)]["settling"] for a in plan.tilt_angles],
            "recovered": [stats[(c, a)]["recovered"] for a in plan.tilt_angles],
            "trials": [stats[(c, a)]["trials"] for a in plan.tilt_angles],
            "largest_recovered_tilt_deg": None if largest[c] is None else math.degrees(
                largest[c]),
        }
    traces = {}
    for c in TILT_CONTROLLERS:
        for r in cells[(c, reference)]:
            if r.ok and "series" in r.result:
                traces[c] = r.result["series"]
                break
    res.figures["fig6_2"] = {"traces": traces, "tilt_deg": math.degrees(reference)}
    res.videos = _videos(records, videos)
    return res


# ============================================================================================
# 6.3.2.1 lateral push while walking on the spot

_PUSH_REASONS = {
    "higher": "The resynchronisation time here is measured from the phase of the band-passed "
              "lateral CoM (resolution about a quarter of the 0.5 s gait cycle), not read off "
              "a plot as in Fig. 6.4; pushes are ideal 0.1 s force pulses, not a stick.",
    "lower": "The phase measure cannot resolve times below about a quarter of the gait "
             "cycle, and the simulated push is a clean pulse rather than a stick blow.",
}


def _push_specs(plan: Plan) -> tuple[list[TrialSpec], dict[TrialSpec, str]]:
    specs, videos = [], {}
    video_impulse = plan.push_impulses[len(plan.push_impulses) // 2]
    for controller in CONTROLLERS:
        for impulse in plan.push_impulses:
            for seed in plan.push_seeds:
                chosen = (controller == "am_timing" and impulse == video_impulse
                          and seed == plan.push_seeds[0])  # fmt: skip
                spec = TrialSpec.make(
                    "6.3.2.1", "push", seed, controller, mode="on_spot", vx=0.0,
                    impulse=impulse, direction=math.pi / 2.0, push_time=plan.push_time,
                    duration=plan.push_time + plan.push_after, step_duration=plan.step_duration,
                    record=seed == plan.push_seeds[0], **_video_flag(plan, "6.3.2.1", chosen))
                specs.append(spec)
                if chosen and "6.3.2.1" in plan.videos:
                    videos[spec] = "6.3.2.1_lateral_push.mp4"
    return specs, videos


def _push_analyse(plan: Plan, records: Sequence[TrialRecord],
                  videos: dict[TrialSpec, str]) -> SectionResult:  # fmt: skip
    res = SectionResult("6.3.2.1", "Walking on the spot, lateral plane: push",
                        seeds=plan.push_seeds)
    res.configuration = {"impulses_N_s": list(plan.push_impulses), "pulse_s": 0.1,
                         "direction": "pushes the robot to its left (+y)",
                         "push_time_s": plan.push_time,
                         "record_after_push_s": plan.push_after,
                         "controllers": list(CONTROLLERS)}  # fmt: skip
    res.summary = (
        "The robot walks on the spot and is pushed sideways (a 0.1 s force pulse on the torso). "
        "The resynchronisation time is how long the phase of the real lateral CoM oscillation "
        "stays away from that of the planned one (the MPC's CoM) after the push; survival is "
        "counted per impulse. The thesis compares timing control off and on (AM on in both).")
    res.trials = len(records)
    res.errors = _errors(records)
    res.realised = _realised(records)
    cells: dict[tuple[str, float], list[TrialRecord]] = defaultdict(list)
    for r in records:
        cells[(r.spec.controller, r.spec.param("impulse"))].append(r)
    rows, survival_curves, largest = [], {}, {}
    resync: dict[tuple[str, float], float] = {}
    for controller in CONTROLLERS:
        rates, flags = [], []
        for impulse in plan.push_impulses:
            cell = [r for r in cells[(controller, impulse)] if r.ok]
            s = survival_rate([_fell(r) for r in cell])
            rates.append(s.rate)
            flags.append(bool(cell) and s.survived == s.trials)
            resync[(controller, impulse)] = _median(
                r.result.get("resync_time", math.nan) for r in cell if not _fell(r))
        survival_curves[controller] = {"impulse": list(plan.push_impulses), "rate": rates}
        largest[controller] = largest_stable(plan.push_impulses, flags)
        res.metrics[controller] = {
            "impulse_N_s": list(plan.push_impulses), "survival_rate": rates,
            "resync_time_s": [resync[(controller, i)] for i in plan.push_impulses],
            "largest_survived_impulse_N_s": largest[controller]}  # fmt: skip
    for impulse in plan.push_impulses:
        row = [f"{impulse:g}"]
        for controller in CONTROLLERS:
            cell = [r for r in cells[(controller, impulse)] if r.ok]
            s = survival_rate([_fell(r) for r in cell])
            row.append(f"{s.survived}/{s.trials} survived, resync "
                       f"{_num(resync[(controller, impulse)], 2, 's')}")
        rows.append(tuple(row))
    res.tables.append(Table("Survival and median resynchronisation time (survivors) by impulse",
                            ("impulse [N s]", *(CONTROLLER_NAMES[c] for c in CONTROLLERS)),
                            tuple(rows)))  # fmt: skip
    shared = [i for i in plan.push_impulses
              if all(math.isfinite(resync[(c, i)]) or math.isinf(resync[(c, i)])
                     for c in ("am", "am_timing")) and not any(
                         math.isnan(resync[(c, i)]) for c in ("am", "am_timing"))]  # fmt: skip
    pooled = {c: _median([resync[(c, i)] for i in shared]) for c in ("am", "am_timing")}
    res.tables.append(Table(
        "Thesis comparison (median over the impulses survived by both configurations)",
        ("configuration", "resync [s]", "thesis [s]", "largest fully survived impulse [N s]"),
        (("AM (timing off)", _num(pooled["am"], 2), "0.15",
          _num(largest["am"], 2) if largest["am"] is not None else "none"),
         ("AM + timing", _num(pooled["am_timing"], 2), "0.06",
          _num(largest["am_timing"], 2) if largest["am_timing"] is not None else "none"),
         ("open loop", "-", "-",
          _num(largest["open_loop"], 2) if largest["open_loop"] is not None else "none"))))
    res.comparisons.append(compare_value("resynchronisation time, timing off", 0.15,
                                         pooled["am"], 0.1, "s", _PUSH_REASONS))
    res.comparisons.append(compare_value("resynchronisation time, timing on", 0.06,
                                         pooled["am_timing"], 0.1, "s", _PUSH_REASONS))
    res.comparisons.append(compare_effect(
        "timing control shortens the resynchronisation", "60 ms vs 150 ms",
        pooled["am_timing"], pooled["am"], False, "s",
        "Without a step delay the simulated CoM may still fall back into step within the "
        "same gait cycle; the phase measure's resolution is about 0.12 s."))
    res.comparisons.append(compare_effect(
        "timing control survives larger lateral pushes",
        "Fig. 6.4: recovery although the push is considerably stronger",
        largest["am_timing"] if largest["am_timing"] is not None else 0.0,
        largest["am"] if largest["am"] is not None else 0.0, True, "N s",
        "The impulse grid may be too coarse to separate the two, or the delay rule "
        "(one cycle at a time, errata chapter 5) may act too late for a pulse this short."))
    survivor = next((i for i in reversed(plan.push_impulses)
                     if all(any(r.ok and not _fell(r) and "series" in r.result
                                for r in cells[(c, i)]) for c in ("am", "am_timing"))),
                    plan.push_impulses[0])  # fmt: skip
    traces = {}
    for c in CONTROLLERS:
        for r in cells[(c, survivor)]:
            if r.ok and "series" in r.result:
                traces[c] = r.result["series"]
                break
    res.figures["fig6_4"] = {"traces": traces, "impulse": survivor,
                             "push_time": plan.push_time}  # fmt: skip
    res.figures["fig6_4b"] = {"curves": survival_curves}
    res.videos = _videos(records, videos)
    if res.videos:
        res.figures["fig6_3"] = {"video": next(iter(res.videos)), "event": plan.push_time}
    return res


# ============================================================================================
# 6.3.2.2 and 6.3.3: the pendulum ball

_BALL_REASONS = {
    "higher": "The simulated ball hits a rigid torso box; the impact's duration and the "
              "robot's compliance at the torso set how much of the 1.89 J turns into a "
              "tipping moment, and these may be milder than on the real robot.",
    "lower": "The simulated body may tip over its heel more easily (the ankle-heel distance "
             "and backlash), or the AM gain and phase-space bounds (not given in the thesis) "
             "may be weaker than the thesis' own.",
}


def _ball_specs(plan: Plan, section: str) -> tuple[list[TrialSpec], dict[TrialSpec, str]]:
    forward = section == "6.3.3"
    seeds = plan.forward_ball_seeds if forward else plan.ball_seeds
    specs, videos = [], {}
    video_controller = "am_timing" if forward else "am"
    for controller in CONTROLLERS:
        for seed in seeds:
            chosen = controller == video_controller and seed == seeds[0]
            spec = TrialSpec.make(
                section, "ball", seed, controller, mode="forward" if forward else "on_spot",
                vx=plan.forward_ball_speed if forward else 0.0, energy=plan.ball_energy,
                side="back", release_time=plan.ball_time,
                duration=plan.ball_time + plan.ball_after, step_duration=plan.step_duration,
                record=True, **_video_flag(plan, section, chosen))  # fmt: skip
            specs.append(spec)
            if chosen and section in plan.videos:
                videos[spec] = ("6.3.3_forward_ball.mp4" if forward
                                else "6.3.2.2_ball_on_spot.mp4")  # fmt: skip
    return specs, videos


def _ball_analyse(plan: Plan, records: Sequence[TrialRecord], videos: dict[TrialSpec, str],
                  section: str) -> SectionResult:  # fmt: skip
    forward = section == "6.3.3"
    seeds = plan.forward_ball_seeds if forward else plan.ball_seeds
    title = ("Forward motion: the ball from behind" if forward
             else "Walking on the spot, sagittal plane: the ball in the back")  # fmt: skip
    res = SectionResult(section, title, seeds=seeds)
    res.configuration = {"energy_J": plan.ball_energy, "ball": "450 g, 200 mm, 4 m cords",
                         "impact_height_m": 0.29, "release_time_s": plan.ball_time,
                         "record_after_release_s": plan.ball_after,
                         "gait": (f"forward {plan.forward_ball_speed:g} m/s" if forward
                                  else "walking on the spot"),
                         "controllers": list(CONTROLLERS)}  # fmt: skip
    gait = f"walks forward at {plan.forward_ball_speed:g} m/s" if forward else "walks on the spot"
    res.summary = (
        f"A 450 g pendulum ball with {plan.ball_energy:g} J hits the robot's back 290 mm above "
        f"the ground while it {gait}; {len(seeds)} trials per configuration (seeds "
        f"{seeds[0]}-{seeds[-1]}).")
    res.trials = len(records)
    res.errors = _errors(records)
    res.realised = _realised(records)
    by_controller: dict[str, list[TrialRecord]] = defaultdict(list)
    for r in records:
        by_controller[r.spec.controller].append(r)
    surv = {c: survival_rate([_fell(r) for r in by_controller[c] if r.ok]) for c in CONTROLLERS}
    thesis = ({"am_timing": (1, 1)} if forward
              else {"am": (10, 10), "open_loop": (0, 10)})  # fmt: skip
    delays = {c: _mean(float(r.result.get("timing_delays", 0)) for r in by_controller[c]
                       if r.ok) for c in CONTROLLERS}  # fmt: skip
    res.tables.append(Table(
        "Trials survived",
        ("configuration", "survived", "95 % interval", "thesis",
         "support exchanges delayed [cycles per trial]"),
        tuple((CONTROLLER_NAMES[c], f"{surv[c].survived}/{surv[c].trials}",
               f"[{surv[c].low:.2f}, {surv[c].high:.2f}]",
               f"{thesis[c][0]}/{thesis[c][1]}" if c in thesis else "-", _num(delays[c], 1))
              for c in CONTROLLERS)))  # fmt: skip
    for c, (k, n) in thesis.items():
        res.comparisons.append(compare_rate(f"ball survived, {CONTROLLER_NAMES[c]}", k, n,
                                            surv[c], _BALL_REASONS))
    if not forward:
        res.comparisons.append(compare_effect(
            "AM turns falls into recoveries", "10/10 vs 0/10", surv["am"].rate,
            surv["open_loop"].rate, True, "", _BALL_REASONS["higher"]))
    else:
        res.comparisons.append(compare_effect(
            "the full controller survives the ball more often than open loop",
            "the thesis shows a recovery with both controllers",
            surv["am_timing"].rate, surv["open_loop"].rate, True, "",
            _BALL_REASONS["higher"]))
        res.comparisons.append(compare_effect(
            "the timing controller delays support exchanges after the impact",
            "Fig. 6.7: the next step waits until the frontal rotation is reduced",
            delays["am_timing"], delays["am"], True, "cycles",
            "The impact may not push the CoM off its orbit far enough for the orbital-energy "
            "rule to call for a delay, or the engine does not report delays.", digits=1))
    for c in CONTROLLERS:
        res.metrics[c] = {"survived": surv[c].survived, "trials": surv[c].trials,
                          "rate": surv[c].rate, "wilson_low": surv[c].low,
                          "wilson_high": surv[c].high, "timing_delays_mean": delays[c],
                          "fall_times_s": [r.result.get("fall_time") for r in by_controller[c]
                                           if r.ok and _fell(r)]}  # fmt: skip
    traces = {c: [(r.spec.seed, _fell(r), r.result["series"]) for r in by_controller[c]
                  if r.ok and "series" in r.result] for c in CONTROLLERS}  # fmt: skip
    key = "fig6_7" if forward else "fig6_6"
    res.figures[key] = {"traces": traces}
    if not forward:
        res.figures["fig6_5"] = {"energy": plan.ball_energy}
    res.videos = _videos(records, videos)
    if forward and res.videos:
        res.figures["fig6_7_frames"] = {"video": next(iter(res.videos)), "event": plan.ball_time}
    return res


# ============================================================================================
# map: push-recovery


def _map_problems(plan: Plan) -> list[BisectionProblem]:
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

                key = f"{mode}/{_direction_name(direction)}/{controller}"
                problems.append(BisectionProblem(key, lo, hi, plan.map_tolerance, specs))
    return problems


def _threshold_text(outcome: BisectionOutcome) -> str:
    th = outcome.threshold
    if th.censored == "above":
        return f">= {th.lower:g}"
    if th.censored == "below":
        return f"< {th.upper:g}"
    return f"{th.lower:.2f}"


def _map_analyse(plan: Plan, outcomes: Sequence[BisectionOutcome]) -> SectionResult:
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
        f"{len(plan.map_directions)} directions, while {', '.join(plan.map_modes)}, per "
        f"configuration, by bisection on [{plan.map_bracket[0]:g}, {plan.map_bracket[1]:g}] "
        f"N s to {plan.map_tolerance:g} N s. Directions name where the push moves the robot. "
        f"'>= x' means even the top of the bracket was survived; '< x' that even its bottom "
        f"failed. The thesis publishes no such map.")
    records = list({r.spec: r for o in outcomes for r in o.records}.values())  # shared once
    res.trials = len(records)
    res.errors = _errors(records)
    res.realised = _realised(records)
    by_key = {o.problem.key: o for o in outcomes}
    values: dict[str, dict[str, list[float]]] = {}
    for mode in plan.map_modes:
        rows = []
        values[mode] = {c: [] for c in CONTROLLERS}
        for direction in plan.map_directions:
            name = _direction_name(direction)
            row = [name]
            for c in CONTROLLERS:
                o = by_key[f"{mode}/{name}/{c}"]
                row.append(_threshold_text(o))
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


# ============================================================================================
# speeds


def _speed_limits() -> tuple[float, float, float]:
    """Engine command maxima (forward, sideways [m/s], turn [rad/s]): the bisection tops."""
    try:
        from naogait.walk.command import CommandLimits

        lim = CommandLimits()
        return (lim.forward, lim.sideways, lim.turn)
    except ImportError:  # the walk package is not installed: thesis maxima
        return (0.20, 0.10, 0.5)


def _speed_problems(plan: Plan) -> list[BisectionProblem]:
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


def _speeds_analyse(plan: Plan, outcomes: Sequence[BisectionOutcome]) -> SectionResult:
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
    res.trials = len(records)
    res.errors = _errors(records)
    res.realised = _realised(records)
    by_key = {o.problem.key: o for o in outcomes}
    thesis = {("forward", "am"): 0.20, ("forward", "open_loop"): 0.08,
              ("sideways", "am"): 0.10, ("sideways", "open_loop"): 0.02}  # fmt: skip
    rows = []
    for axis, unit, tol in zip(("forward", "sideways", "turn"), ("m/s", "m/s", "rad/s"),
                               plan.speed_tolerance, strict=True):  # fmt: skip
        for c in CONTROLLERS:
            o = by_key[f"{axis}/{c}"]
            t = thesis.get((axis, c))
            rows.append((axis, CONTROLLER_NAMES[c], _threshold_text(o), unit,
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
                                    o.threshold.lower, max(grid, tol), unit,
                                    _GAIT_REASONS)  # fmt: skip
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


# ============================================================================================
# registry


@dataclass(frozen=True)
class Section:
    """One experiment: how to run it and analyse it.

    Attributes:
        key: Section number (``"6.2"``) or name (``"map"``).
        title: Title.
        run: ``(plan, campaign) -> SectionResult``.
    """

    key: str
    title: str
    run: Callable[[Plan, Campaign], SectionResult]


def _mapped(specs_fn: Callable[[Plan], tuple[list[TrialSpec], dict[TrialSpec, str]]],
            analyse: Callable[..., SectionResult], key: str,
            **extra: Any) -> Callable[[Plan, Campaign], SectionResult]:  # fmt: skip
    def run(plan: Plan, campaign: Campaign) -> SectionResult:
        specs, videos = specs_fn(plan)
        records = campaign.map(specs, desc=key)
        return analyse(plan, records, videos, **extra)

    return run


def _bisected(problems_fn: Callable[[Plan], list[BisectionProblem]],
              analyse: Callable[[Plan, Sequence[BisectionOutcome]], SectionResult],
              key: str) -> Callable[[Plan, Campaign], SectionResult]:  # fmt: skip
    def run(plan: Plan, campaign: Campaign) -> SectionResult:
        return analyse(plan, campaign.bisect(problems_fn(plan), desc=key))

    return run


SECTIONS: dict[str, Section] = {
    "6.2": Section("6.2", "Gait stability", _mapped(_gait_specs, _gait_analyse, "6.2")),
    "6.3.1": Section("6.3.1", "Tilt and release", _mapped(_tilt_specs, _tilt_analyse, "6.3.1")),
    "6.3.2.1": Section("6.3.2.1", "Lateral push on the spot",
                       _mapped(_push_specs, _push_analyse, "6.3.2.1")),
    "6.3.2.2": Section("6.3.2.2", "Ball in the back on the spot",
                       _mapped(lambda p: _ball_specs(p, "6.3.2.2"), _ball_analyse, "6.3.2.2",
                               section="6.3.2.2")),
    "6.3.3": Section("6.3.3", "Ball from behind, walking forward",
                     _mapped(lambda p: _ball_specs(p, "6.3.3"), _ball_analyse, "6.3.3",
                             section="6.3.3")),
    "map": Section("map", "Push-recovery map", _bisected(_map_problems, _map_analyse, "map")),
    "speeds": Section("speeds", "Fastest speeds",
                      _bisected(_speed_problems, _speeds_analyse, "speeds")),
}

#: Report order: as in the thesis, then the map and the speeds.
SECTION_ORDER: tuple[str, ...] = tuple(SECTIONS)


def parse_only(only: str | Sequence[str] | None) -> tuple[str, ...]:
    """Section keys to run from ``--only``; None or empty: all.

    Comma-separated keys; a prefix such as ``6.3`` selects every section under it.

    Raises:
        InvalidInput: A key that matches no section.
    """
    if not only:
        return SECTION_ORDER
    items = only.split(",") if isinstance(only, str) else list(only)
    chosen: list[str] = []
    for item in (i.strip() for i in items):
        if not item:
            continue
        matches = [k for k in SECTION_ORDER if k == item or k.startswith(item + ".")]
        if not matches:
            raise InvalidInput(f"--only: unknown section {item!r}; choose from "
                               f"{', '.join(SECTION_ORDER)}")  # fmt: skip
        chosen.extend(m for m in matches if m not in chosen)
    return tuple(k for k in SECTION_ORDER if k in chosen)


def run_sections(plan: Plan, campaign: Campaign,
                 only: Sequence[str] = SECTION_ORDER) -> list[SectionResult]:  # fmt: skip
    """Run the chosen sections in report order (each result records its wall time)."""
    import time

    results = []
    for key in only:
        started = time.perf_counter()
        result = SECTIONS[key].run(plan, campaign)
        result.wall_time = time.perf_counter() - started
        results.append(result)
    return results
