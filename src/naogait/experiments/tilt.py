"""Thesis 6.3.1, still robot: tilt and release (Fig. 6.2)."""

from __future__ import annotations

import math
from collections import defaultdict
from collections.abc import Sequence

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
    TrialRecord,
    TrialSpec,
)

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


def specs(plan: Plan) -> tuple[list[TrialSpec], dict[TrialSpec, str]]:
    """Tilt-and-release trials: tilts x configurations x seeds; and the video."""
    out, videos = [], {}
    video_angle = plan.tilt_angles[len(plan.tilt_angles) // 2]
    for controller in TILT_CONTROLLERS:
        for angle in plan.tilt_angles:
            for seed in plan.tilt_seeds:
                chosen = controller == "am" and angle == video_angle and seed == plan.tilt_seeds[0]
                spec = TrialSpec.make("6.3.1", "tilt", seed, controller, angle=angle,
                                      duration=plan.tilt_duration,
                                      record=seed == plan.tilt_seeds[0],
                                      **video_flag(plan, "6.3.1", chosen))  # fmt: skip
                out.append(spec)
                if chosen and "6.3.1" in plan.videos:
                    videos[spec] = "6.3.1_tilt_release.mp4"
    return out, videos


def _recovered(r: TrialRecord) -> bool:
    return r.ok and not fell(r) and math.isfinite(r.result.get("settling_time", math.inf))


def analyse(plan: Plan, records: Sequence[TrialRecord],
            videos: dict[TrialSpec, str]) -> SectionResult:  # fmt: skip
    """Rebound reduction, settling time and largest recovered tilt vs the thesis."""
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
    account_trials(res, records)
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
                "reduction": mean_finite(r.result["rebound_reduction"] for r in rec),
                "settling": mean_finite(r.result["settling_time"] for r in rec),
                "falls": float(sum(fell(r) for r in cell if r.ok)),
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
            row.append(f"{fmt_num(s['reduction'], 0, '%')} / {fmt_num(s['settling'], 2, 's')} / "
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
        tuple((CONTROLLER_NAMES[c], fmt_num(ref[c]["reduction"], 0), f"{thesis_red[c]:g}",
               fmt_num(ref[c]["settling"], 2), f"{thesis_settle[c]:g}",
               "none" if largest[c] is None else f"{math.degrees(largest[c]):g}")
              for c in TILT_CONTROLLERS)))  # fmt: skip
    for c in TILT_CONTROLLERS:
        res.comparisons.append(compare_value(
            f"rebound reduction, {CONTROLLER_NAMES[c]}", thesis_red[c], ref[c]["reduction"],
            15.0, "%", _REASONS, digits=0))  # fmt: skip
        res.comparisons.append(compare_value(
            f"settling time, {CONTROLLER_NAMES[c]}", thesis_settle[c], ref[c]["settling"],
            0.5 if c == "am" else 1.5, "s", {
                "higher": _REASONS["lower"], "lower": _REASONS["higher"]},
            thesis_text="about 4 s" if c == "open_loop" else None))  # fmt: skip
    res.comparisons.append(compare_effect(
        "AM raises the rebound reduction", "88 % vs 18 %", ref["am"]["reduction"],
        ref["open_loop"]["reduction"], True, "%", _REASONS["lower"], digits=0))
    res.comparisons.append(compare_effect(
        "AM shortens the settling time", "1.25 s vs about 4 s", ref["am"]["settling"],
        ref["open_loop"]["settling"], False, "s", _REASONS["lower"]))
    res.comparisons.append(compare_value(
        "largest recovered tilt, AM", 45.0,
        NONE_OF_GRID if largest["am"] is None else math.degrees(largest["am"]), 5.0, "deg", {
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
    res.videos = collect_videos(records, videos)
    return res
