"""Thesis 6.3.1, still robot: tilt and release (Fig. 6.2)."""

from __future__ import annotations

import math

from naogait.experiments.claims import CLAIMS, thesis_cell
from naogait.experiments.common import fell, fmt_num, mean_finite
from naogait.experiments.metrics import largest_stable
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
from naogait.experiments.spec import CONTROLLER_NAMES, TrialRecord

__all__ = ["SECTION", "TILT_CONTROLLERS"]

#: Configurations of the tilt experiment: the thesis compares AM on and off; the timing
#: controller acts only on support exchanges, and a standing robot makes none.
TILT_CONTROLLERS = ("open_loop", "am")

_REASONS = {
    "higher": "The simulated foot lands on a rigid box with MuJoCo's soft contact, which may "
              "absorb the landing differently from the real NAO's rubber soles.",
    "lower": "Gear backlash and servo compliance in the simulation may let the body rock "
             "longer than on the thesis' robot, or the AM gain (not given in the thesis) may "
             "be lower than the thesis' own.",
}


def _grid(plan: Plan) -> Grid:
    return Grid((Axis(CONTROLLER, TILT_CONTROLLERS), Axis("angle", plan.tilt_angles)),
                plan.tilt_seeds)


def _params(plan: Plan, cell: Cell, seed: int) -> dict:
    return {"angle": cell[1], "duration": plan.tilt_duration,
            "record": seed == plan.tilt_seeds[0]}


def _video(plan: Plan) -> Video:
    return Video(("am", plan.tilt_angles[len(plan.tilt_angles) // 2]),
                 "6.3.1_tilt_release.mp4")


def _recovered(r: TrialRecord) -> bool:
    return r.ok and not fell(r) and math.isfinite(r.result.get("settling_time", math.inf))


def _reduce(plan: Plan, cell: Cell, records: list[TrialRecord]) -> dict[str, float]:
    """Mean rebound reduction [%] and settling time [s] of the recovered trials, and counts."""
    rec = [r for r in records if _recovered(r)]
    return {
        "reduction": mean_finite(r.result["rebound_reduction"] for r in rec),
        "settling": mean_finite(r.result["settling_time"] for r in rec),
        "falls": float(sum(fell(r) for r in records if r.ok)),
        "trials": float(len(records)),
        "recovered": float(len(rec)),
    }


def _analyse(plan: Plan, cells: Cells, stats: dict[Cell, dict[str, float]]) -> Analysis:
    """Rebound reduction, settling time and largest recovered tilt vs the thesis."""
    angles = plan.tilt_angles
    configuration = {"tilts_deg": [math.degrees(a) for a in angles],
                     "record_after_release_s": plan.tilt_duration,
                     "controllers": list(TILT_CONTROLLERS),
                     "stance": "standing, MPC active, ZMP held between the feet"}  # fmt: skip
    summary = (
        "The standing robot (feet still, MPC active, ZMP reference between the feet) starts "
        "tilted laterally about the outer edge of a sole and is released. The rebound "
        "reduction compares the peak roll rate of the first rebound with that of the release "
        "swing; the settling time is when roll rate and roll stay inside their bands. A tilt "
        "is recovered if no seed falls and every seed settles. The timing controller is not "
        "run here: it acts on support exchanges and a standing robot makes none.")
    largest = {c: largest_stable(angles, [
        s["trials"] > 0 and s["recovered"] == s["trials"]
        for s in (stats[(c, a)] for a in angles)]) for c in TILT_CONTROLLERS}  # fmt: skip
    common = [largest[c] for c in TILT_CONTROLLERS]
    reference = min(common) if all(c is not None for c in common) else angles[0]
    configuration["reference_tilt_deg"] = math.degrees(reference)
    ref = {c: stats[(c, reference)] for c in TILT_CONTROLLERS}

    def cell_text(c: str, angle: float) -> str:
        s = stats[(c, angle)]
        return (f"{fmt_num(s['reduction'], 0, '%')} / {fmt_num(s['settling'], 2, 's')} / "
                f"{int(s['recovered'])}/{int(s['trials'])}")

    tables = [
        configuration_table("Rebound reduction / settling time / recovered trials, by tilt",
                            ("tilt [deg]",), angles, TILT_CONTROLLERS,
                            lambda a: (f"{math.degrees(a):g}",), cell_text),
        Table(f"At the reference tilt {math.degrees(reference):g} deg (the largest recovered "
              "by every configuration)",
              ("configuration", "rebound reduction [%]", "thesis [%]", "settling [s]",
               "thesis [s]", "largest recovered tilt [deg]"),
              tuple((CONTROLLER_NAMES[c], fmt_num(ref[c]["reduction"], 0),
                     thesis_cell(f"6.3.1/rebound/{c}"), fmt_num(ref[c]["settling"], 2),
                     thesis_cell(f"6.3.1/settling/{c}"),
                     "none" if largest[c] is None else f"{math.degrees(largest[c]):g}")
                    for c in TILT_CONTROLLERS)),
    ]  # fmt: skip
    settling_reasons = {"higher": _REASONS["lower"], "lower": _REASONS["higher"]}
    tilt = CLAIMS["6.3.1/largest_tilt/am"]
    measured = {
        **{f"6.3.1/rebound/{c}": Measured(ref[c]["reduction"], _REASONS)
           for c in TILT_CONTROLLERS},
        **{f"6.3.1/settling/{c}": Measured(ref[c]["settling"], settling_reasons)
           for c in TILT_CONTROLLERS},
        "6.3.1/am_raises_rebound": Measured((ref["am"]["reduction"],
                                             ref["open_loop"]["reduction"]),
                                            {"opposite": _REASONS["lower"]}),
        "6.3.1/am_shortens_settling": Measured((ref["am"]["settling"],
                                                ref["open_loop"]["settling"]),
                                               {"opposite": _REASONS["lower"]}),
        "6.3.1/largest_tilt/am": Measured(
            NONE_OF_GRID if largest["am"] is None else math.degrees(largest["am"]), {
                "lower": f"The thesis' {tilt.value:g} degrees cannot be literal (errata "
                         "6.3.1): a NAO tilted that far onto a sole edge is past its tipping "
                         "angle.",
                "higher": "The tilt grid stops at its largest angle."}),
    }  # fmt: skip
    metrics = {c: {
        "tilt_deg": [math.degrees(a) for a in angles],
        "rebound_reduction_percent": [stats[(c, a)]["reduction"] for a in angles],
        "settling_time_s": [stats[(c, a)]["settling"] for a in angles],
        "recovered": [stats[(c, a)]["recovered"] for a in angles],
        "trials": [stats[(c, a)]["trials"] for a in angles],
        "largest_recovered_tilt_deg": None if largest[c] is None else math.degrees(largest[c]),
    } for c in TILT_CONTROLLERS}  # fmt: skip
    traces = {}
    for c in TILT_CONTROLLERS:
        for r in cells[(c, reference)]:
            if r.ok and "series" in r.result:
                traces[c] = r.result["series"]
                break
    return Analysis(summary, configuration, tables, measured, metrics,
                    {"fig6_2": {"traces": traces, "tilt_deg": math.degrees(reference)}})


#: Thesis 6.3.1: tilt-and-release trials per configuration x tilt x seed.
SECTION = TrialSection("6.3.1", "Disturbance rejection, still robot: tilt and release", "tilt",
                       _grid, _params, _reduce, _analyse, _video)
