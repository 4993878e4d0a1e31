"""Thesis 6.3.2.1, walking on the spot: a lateral push (Figs. 6.3, 6.4)."""

from __future__ import annotations

import math

from naogait.experiments.claims import thesis_cell
from naogait.experiments.common import fell, fmt_num, median_finite
from naogait.experiments.metrics import DEFAULT_METRICS, largest_stable, survival_rate
from naogait.experiments.plan import Plan
from naogait.experiments.results import NONE_OF_GRID, Measured, Table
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
from naogait.experiments.spec import CONTROLLERS, TrialRecord

__all__ = ["SECTION"]

_REASONS = {
    "higher": "The resynchronisation time here is how long after the push the foot the "
              "schedule swings still carries a quarter of the weight, read from the "
              "simulator's foot forces at every control cycle, not off a plot as in Fig. "
              "6.4; pushes are ideal 0.1 s force pulses, not a stick.",
    "lower": "The simulated push is a clean 0.1 s pulse rather than a stick blow, and the "
             "measure reads the foot forces at every control cycle, not a plot.",
}


def _grid(plan: Plan) -> Grid:
    return Grid((Axis(CONTROLLER, CONTROLLERS), Axis("impulse", plan.push_impulses)),
                plan.push_seeds)


def _params(plan: Plan, cell: Cell, seed: int) -> dict:
    return {"mode": "on_spot", "vx": 0.0, "impulse": cell[1], "direction": math.pi / 2.0,
            "push_time": plan.push_time, "duration": plan.push_time + plan.push_after,
            "step_duration": plan.step_duration, "record": seed == plan.push_seeds[0]}


def _video(plan: Plan) -> Video:
    return Video(("am_timing", plan.push_impulses[len(plan.push_impulses) // 2]),
                 "6.3.2.1_lateral_push.mp4", filmstrip="fig6_3", event=plan.push_time)


def _reduce(plan: Plan, cell: Cell, records: list[TrialRecord]) -> dict:
    """Survival of a cell's trials and the median resynchronisation time of its survivors."""
    ok = [r for r in records if r.ok]
    return {"survival": survival_rate([fell(r) for r in ok]),
            "resync": median_finite(r.result.get("resync_time", math.nan) for r in ok
                                    if not fell(r))}  # fmt: skip


def _analyse(plan: Plan, cells: Cells, stats: dict[Cell, dict]) -> Analysis:
    """Survival and resynchronisation time per impulse vs the thesis."""
    impulses = plan.push_impulses
    configuration = {"impulses_N_s": list(impulses), "pulse_s": 0.1,
                     "direction": "pushes the robot to its left (+y)",
                     "push_time_s": plan.push_time, "record_after_push_s": plan.push_after,
                     "controllers": list(CONTROLLERS)}  # fmt: skip
    summary = (
        "The robot walks on the spot and is pushed sideways (a 0.1 s force pulse on the torso). "
        "The resynchronisation time is how long after the push the robot's weight stays on "
        "the foot the schedule is swinging (the gait out of step with its plan, thesis "
        "6.3.2.1): the time to the last control cycle at which that foot carries more than "
        f"{100 * DEFAULT_METRICS.resync_load:g} % of the weight in the first "
        f"{100 * DEFAULT_METRICS.resync_phase_end:g} % of a step, from the simulator's true "
        "foot forces. Survival is counted per impulse. The thesis compares timing control off "
        "and on (AM on in both).")
    resync = {(c, i): stats[(c, i)]["resync"] for c in CONTROLLERS for i in impulses}
    survival_curves, largest, metrics = {}, {}, {}
    for c in CONTROLLERS:
        rates = [stats[(c, i)]["survival"].rate for i in impulses]
        survival_curves[c] = {"impulse": list(impulses), "rate": rates}
        largest[c] = largest_stable(impulses, [
            s["survival"].trials > 0 and s["survival"].survived == s["survival"].trials
            for s in (stats[(c, i)] for i in impulses)])  # fmt: skip
        metrics[c] = {
            "impulse_N_s": list(impulses), "survival_rate": rates,
            "resync_time_s": [resync[(c, i)] for i in impulses],
            "largest_survived_impulse_N_s": largest[c]}  # fmt: skip

    def cell_text(c: str, impulse: float) -> str:
        s = stats[(c, impulse)]["survival"]
        return (f"{s.survived}/{s.trials} survived, resync "
                f"{fmt_num(resync[(c, impulse)], 2, 's')}")

    shared = [i for i in impulses
              if all(math.isfinite(resync[(c, i)]) or math.isinf(resync[(c, i)])
                     for c in ("am", "am_timing")) and not any(
                         math.isnan(resync[(c, i)]) for c in ("am", "am_timing"))]  # fmt: skip
    pooled = {c: median_finite([resync[(c, i)] for i in shared]) for c in ("am", "am_timing")}

    def largest_text(c: str) -> str:
        return fmt_num(largest[c], 2) if largest[c] is not None else "none"

    tables = [
        configuration_table("Survival and median resynchronisation time (survivors) by impulse",
                            ("impulse [N s]",), impulses, CONTROLLERS,
                            lambda i: (f"{i:g}",), cell_text),
        Table("Thesis comparison (median over the impulses survived by both configurations)",
              ("configuration", "resync [s]", "thesis [s]",
               "largest fully survived impulse [N s]"),
              (("AM (timing off)", fmt_num(pooled["am"], 2),
                thesis_cell("6.3.2.1/resync/am", ".2f"), largest_text("am")),
               ("AM + timing", fmt_num(pooled["am_timing"], 2),
                thesis_cell("6.3.2.1/resync/am_timing", ".2f"), largest_text("am_timing")),
               ("open loop", "-", "-", largest_text("open_loop")))),
    ]  # fmt: skip
    measured = {
        "6.3.2.1/resync/am": Measured(pooled["am"], _REASONS),
        "6.3.2.1/resync/am_timing": Measured(pooled["am_timing"], _REASONS),
        "6.3.2.1/timing_shortens_resync": Measured(
            (pooled["am_timing"], pooled["am"]),
            {"opposite": "The timing controller only delays an exchange; a push toward the "
                         "foot about to swing needs an earlier step, and the pushes here all "
                         "come at the same phase of the gait (docs/balance-design.md, 4)."}),
        "6.3.2.1/timing_survives_larger": Measured(
            tuple(NONE_OF_GRID if largest[c] is None else largest[c]
                  for c in ("am_timing", "am")),
            {"opposite": "The impulse grid may be too coarse to separate the two, or the delay "
                         "rule (one cycle at a time, errata chapter 5) may act too late for a "
                         "pulse this short."}),
    }  # fmt: skip
    survivor = next((i for i in reversed(impulses)
                     if all(any(r.ok and not fell(r) and "series" in r.result
                                for r in cells[(c, i)]) for c in ("am", "am_timing"))),
                    impulses[0])  # fmt: skip
    traces = {}
    for c in CONTROLLERS:
        for r in cells[(c, survivor)]:
            if r.ok and "series" in r.result:
                traces[c] = r.result["series"]
                break
    figures = {"fig6_4": {"traces": traces, "impulse": survivor, "push_time": plan.push_time},
               "fig6_4b": {"curves": survival_curves}}
    return Analysis(summary, configuration, tables, measured, metrics, figures)


#: Thesis 6.3.2.1: lateral pushes on the spot per configuration x impulse x seed.
SECTION = TrialSection("6.3.2.1", "Walking on the spot, lateral plane: push", "push", _grid,
                       _params, _reduce, _analyse, _video)
