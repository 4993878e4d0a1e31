"""Thesis 6.3.2.2 and 6.3.3: the pendulum ball in the back (Figs. 6.5-6.7)."""

from __future__ import annotations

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
from naogait.experiments.metrics import survival_rate
from naogait.experiments.plan import Plan
from naogait.experiments.results import (
    SectionResult,
    Table,
    compare_effect,
    compare_rate,
)
from naogait.experiments.spec import (
    CONTROLLER_NAMES,
    CONTROLLERS,
    TrialRecord,
    TrialSpec,
)

_REASONS = {
    "higher": "The simulated ball hits a rigid torso box; the impact's duration and the "
              "robot's compliance at the torso set how much of the 1.89 J turns into a "
              "tipping moment, and these may be milder than on the real robot.",
    "lower": "The simulated body may tip over its heel more easily (the ankle-heel distance "
             "and backlash), or the AM gain and phase-space bounds (not given in the thesis) "
             "may be weaker than the thesis' own.",
}


def specs(plan: Plan, section: str) -> tuple[list[TrialSpec], dict[TrialSpec, str]]:
    """Ball trials of section 6.3.2.2 (on the spot) or 6.3.3 (walking forward)."""
    forward = section == "6.3.3"
    seeds = plan.forward_ball_seeds if forward else plan.ball_seeds
    out, videos = [], {}
    video_controller = "am_timing" if forward else "am"
    for controller in CONTROLLERS:
        for seed in seeds:
            chosen = controller == video_controller and seed == seeds[0]
            spec = TrialSpec.make(
                section, "ball", seed, controller, mode="forward" if forward else "on_spot",
                vx=plan.forward_ball_speed if forward else 0.0, energy=plan.ball_energy,
                side="back", release_time=plan.ball_time,
                duration=plan.ball_time + plan.ball_after, step_duration=plan.step_duration,
                record=True, **video_flag(plan, section, chosen))  # fmt: skip
            out.append(spec)
            if chosen and section in plan.videos:
                videos[spec] = ("6.3.3_forward_ball.mp4" if forward
                                else "6.3.2.2_ball_on_spot.mp4")  # fmt: skip
    return out, videos


def analyse(plan: Plan, records: Sequence[TrialRecord], videos: dict[TrialSpec, str],
            section: str) -> SectionResult:  # fmt: skip
    """Survival counts (Wilson intervals) and step delays vs the thesis."""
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
    account_trials(res, records)
    by_controller: dict[str, list[TrialRecord]] = defaultdict(list)
    for r in records:
        by_controller[r.spec.controller].append(r)
    surv = {c: survival_rate([fell(r) for r in by_controller[c] if r.ok]) for c in CONTROLLERS}
    thesis = ({"am_timing": (1, 1)} if forward
              else {"am": (10, 10), "open_loop": (0, 10)})  # fmt: skip
    delays = {c: mean_finite(float(r.result.get("timing_delays", 0)) for r in by_controller[c]
                       if r.ok) for c in CONTROLLERS}  # fmt: skip
    res.tables.append(Table(
        "Trials survived",
        ("configuration", "survived", "95 % interval", "thesis",
         "support exchanges delayed [cycles per trial]"),
        tuple((CONTROLLER_NAMES[c], f"{surv[c].survived}/{surv[c].trials}",
               f"[{surv[c].low:.2f}, {surv[c].high:.2f}]",
               f"{thesis[c][0]}/{thesis[c][1]}" if c in thesis else "-", fmt_num(delays[c], 1))
              for c in CONTROLLERS)))  # fmt: skip
    for c, (k, n) in thesis.items():
        res.comparisons.append(compare_rate(f"ball survived, {CONTROLLER_NAMES[c]}", k, n,
                                            surv[c], _REASONS))
    if not forward:
        res.comparisons.append(compare_effect(
            "AM turns falls into recoveries", "10/10 vs 0/10", surv["am"].rate,
            surv["open_loop"].rate, True, "", _REASONS["higher"]))
    else:
        res.comparisons.append(compare_effect(
            "the full controller survives the ball more often than open loop",
            "the thesis shows a recovery with both controllers",
            surv["am_timing"].rate, surv["open_loop"].rate, True, "",
            _REASONS["higher"]))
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
                                           if r.ok and fell(r)]}  # fmt: skip
    traces = {c: [(r.spec.seed, fell(r), r.result["series"]) for r in by_controller[c]
                  if r.ok and "series" in r.result] for c in CONTROLLERS}  # fmt: skip
    key = "fig6_7" if forward else "fig6_6"
    res.figures[key] = {"traces": traces}
    if not forward:
        res.figures["fig6_5"] = {"energy": plan.ball_energy}
    res.videos = collect_videos(records, videos)
    if forward and res.videos:
        res.figures["fig6_7_frames"] = {"video": next(iter(res.videos)), "event": plan.ball_time}
    return res
