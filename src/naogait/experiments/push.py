"""Thesis 6.3.2.1, walking on the spot: a lateral push (Figs. 6.3, 6.4)."""

from __future__ import annotations

import math
from collections import defaultdict
from collections.abc import Sequence

from naogait.experiments.common import (
    account_trials,
    collect_videos,
    fell,
    fmt_num,
    median_finite,
    video_flag,
)
from naogait.experiments.metrics import DEFAULT_METRICS, largest_stable, survival_rate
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

_REASONS = {
    "higher": "The resynchronisation time here is measured from the phase of the band-passed "
              "lateral CoM (resolution about a quarter of the 0.5 s gait cycle), not read off "
              "a plot as in Fig. 6.4; pushes are ideal 0.1 s force pulses, not a stick.",
    "lower": "The phase measure cannot resolve times below about a quarter of the gait "
             "cycle, and the simulated push is a clean pulse rather than a stick blow.",
}


def specs(plan: Plan) -> tuple[list[TrialSpec], dict[TrialSpec, str]]:
    """Lateral pushes on the spot: impulses x configurations x seeds; and the video."""
    out, videos = [], {}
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
                    record=seed == plan.push_seeds[0], **video_flag(plan, "6.3.2.1", chosen))
                out.append(spec)
                if chosen and "6.3.2.1" in plan.videos:
                    videos[spec] = "6.3.2.1_lateral_push.mp4"
    return out, videos


def analyse(plan: Plan, records: Sequence[TrialRecord],
            videos: dict[TrialSpec, str]) -> SectionResult:  # fmt: skip
    """Survival and resynchronisation time per impulse vs the thesis."""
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
        "stays away from that of the planned one (the MPC's CoM) after the push, by more than "
        f"{math.degrees(DEFAULT_METRICS.resync_tolerance):g} degrees of phase; 'real' is the "
        "simulator's true CoM, where the thesis (Fig. 6.4) used its estimate. Survival is "
        "counted per impulse. The thesis compares timing control off and on (AM on in both).")
    account_trials(res, records)
    cells: dict[tuple[str, float], list[TrialRecord]] = defaultdict(list)
    for r in records:
        cells[(r.spec.controller, r.spec.param("impulse"))].append(r)
    rows, survival_curves, largest = [], {}, {}
    resync: dict[tuple[str, float], float] = {}
    for controller in CONTROLLERS:
        rates, flags = [], []
        for impulse in plan.push_impulses:
            cell = [r for r in cells[(controller, impulse)] if r.ok]
            s = survival_rate([fell(r) for r in cell])
            rates.append(s.rate)
            flags.append(bool(cell) and s.survived == s.trials)
            resync[(controller, impulse)] = median_finite(
                r.result.get("resync_time", math.nan) for r in cell if not fell(r))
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
            s = survival_rate([fell(r) for r in cell])
            row.append(f"{s.survived}/{s.trials} survived, resync "
                       f"{fmt_num(resync[(controller, impulse)], 2, 's')}")
        rows.append(tuple(row))
    res.tables.append(Table("Survival and median resynchronisation time (survivors) by impulse",
                            ("impulse [N s]", *(CONTROLLER_NAMES[c] for c in CONTROLLERS)),
                            tuple(rows)))  # fmt: skip
    shared = [i for i in plan.push_impulses
              if all(math.isfinite(resync[(c, i)]) or math.isinf(resync[(c, i)])
                     for c in ("am", "am_timing")) and not any(
                         math.isnan(resync[(c, i)]) for c in ("am", "am_timing"))]  # fmt: skip
    pooled = {c: median_finite([resync[(c, i)] for i in shared]) for c in ("am", "am_timing")}
    res.tables.append(Table(
        "Thesis comparison (median over the impulses survived by both configurations)",
        ("configuration", "resync [s]", "thesis [s]", "largest fully survived impulse [N s]"),
        (("AM (timing off)", fmt_num(pooled["am"], 2), "0.15",
          fmt_num(largest["am"], 2) if largest["am"] is not None else "none"),
         ("AM + timing", fmt_num(pooled["am_timing"], 2), "0.06",
          fmt_num(largest["am_timing"], 2) if largest["am_timing"] is not None else "none"),
         ("open loop", "-", "-",
          fmt_num(largest["open_loop"], 2) if largest["open_loop"] is not None else "none"))))
    res.comparisons.append(compare_value("resynchronisation time, timing off", 0.15,
                                         pooled["am"], 0.1, "s", _REASONS))
    res.comparisons.append(compare_value("resynchronisation time, timing on", 0.06,
                                         pooled["am_timing"], 0.1, "s", _REASONS))
    res.comparisons.append(compare_effect(
        "timing control shortens the resynchronisation", "60 ms vs 150 ms",
        pooled["am_timing"], pooled["am"], False, "s",
        "Without a step delay the simulated CoM may still fall back into step within the "
        "same gait cycle; the phase measure's resolution is about 0.12 s."))
    res.comparisons.append(compare_effect(
        "timing control survives larger lateral pushes",
        "Fig. 6.4: recovery although the push is considerably stronger",
        NONE_OF_GRID if largest["am_timing"] is None else largest["am_timing"],
        NONE_OF_GRID if largest["am"] is None else largest["am"], True, "N s",
        "The impulse grid may be too coarse to separate the two, or the delay rule "
        "(one cycle at a time, errata chapter 5) may act too late for a pulse this short."))
    survivor = next((i for i in reversed(plan.push_impulses)
                     if all(any(r.ok and not fell(r) and "series" in r.result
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
    res.videos = collect_videos(records, videos)
    if res.videos:
        res.figures["fig6_3"] = {"video": next(iter(res.videos)), "event": plan.push_time}
    return res
