"""Thesis 6.3.2.2 and 6.3.3: the pendulum ball in the back (Figs. 6.5-6.7).

Two sections with one grid (configuration x seed): :data:`ON_SPOT` while the robot walks on
the spot (6.3.2.2) and :data:`FORWARD` while it walks forward (6.3.3).
"""

from __future__ import annotations

from naogait.experiments.claims import thesis_cell
from naogait.experiments.common import fell, fmt_num, mean_finite
from naogait.experiments.metrics import survival_rate
from naogait.experiments.plan import Plan
from naogait.experiments.results import Measured, Table
from naogait.experiments.section import (
    CONTROLLER,
    Analysis,
    Axis,
    Cell,
    Cells,
    Grid,
    TrialSection,
    Video,
)
from naogait.experiments.spec import CONTROLLER_NAMES, CONTROLLERS, TrialRecord

__all__ = ["FORWARD", "ON_SPOT"]


def _reasons(plan: Plan) -> dict[str, str]:
    return {
        "higher": "The simulated ball hits a rigid torso box; the impact's duration and the "
                  f"robot's compliance at the torso set how much of the {plan.ball_energy:g} J "
                  "turns into a tipping moment, and these may be milder than on the real robot.",
        "lower": "The simulated body may tip over its heel more easily (the ankle-heel distance "
                 "and backlash), or the AM gain and phase-space bounds (not given in the "
                 "thesis) may be weaker than the thesis' own.",
    }  # fmt: skip


def _seeds(plan: Plan, forward: bool) -> tuple[int, ...]:
    return plan.forward_ball_seeds if forward else plan.ball_seeds


def _grid(plan: Plan, forward: bool) -> Grid:
    return Grid((Axis(CONTROLLER, CONTROLLERS),), _seeds(plan, forward))


def _params(plan: Plan, cell: Cell, seed: int, forward: bool) -> dict:
    return {"mode": "forward" if forward else "on_spot",
            "vx": plan.forward_ball_speed if forward else 0.0, "energy": plan.ball_energy,
            "side": "back", "release_time": plan.ball_time,
            "duration": plan.ball_time + plan.ball_after, "step_duration": plan.step_duration,
            "record": True}  # fmt: skip


def _video(plan: Plan, forward: bool) -> Video:
    if forward:
        return Video(("am_timing",), "6.3.3_forward_ball.mp4", filmstrip="fig6_7_frames",
                     event=plan.ball_time)
    return Video(("am",), "6.3.2.2_ball_on_spot.mp4")


def _reduce(plan: Plan, cell: Cell, records: list[TrialRecord]) -> dict:
    """Survival, mean step delays [cycles per trial] and fall times [s] of a configuration."""
    ok = [r for r in records if r.ok]
    return {"survival": survival_rate([fell(r) for r in ok]),
            "delays": mean_finite(float(r.result.get("timing_delays", 0)) for r in ok),
            "fall_times": [r.result.get("fall_time") for r in ok if fell(r)]}


def _analyse(plan: Plan, cells: Cells, stats: dict[Cell, dict], forward: bool) -> Analysis:
    """Survival counts (Wilson intervals) and step delays vs the thesis."""
    section = "6.3.3" if forward else "6.3.2.2"
    seeds = _seeds(plan, forward)
    configuration = {"energy_J": plan.ball_energy, "ball": "450 g, 200 mm, 4 m cords",
                     "impact_height_m": 0.29, "release_time_s": plan.ball_time,
                     "record_after_release_s": plan.ball_after,
                     "gait": (f"forward {plan.forward_ball_speed:g} m/s" if forward
                              else "walking on the spot"),
                     "controllers": list(CONTROLLERS)}  # fmt: skip
    gait = f"walks forward at {plan.forward_ball_speed:g} m/s" if forward else "walks on the spot"
    summary = (
        f"A 450 g pendulum ball with {plan.ball_energy:g} J hits the robot's back 290 mm above "
        f"the ground while it {gait}; {len(seeds)} trials per configuration (seeds "
        f"{seeds[0]}-{seeds[-1]}).")
    surv = {c: stats[(c,)]["survival"] for c in CONTROLLERS}
    delays = {c: stats[(c,)]["delays"] for c in CONTROLLERS}
    tables = [Table(
        "Trials survived",
        ("configuration", "survived", "95 % interval", "thesis",
         "support exchanges delayed [cycles per trial]"),
        tuple((CONTROLLER_NAMES[c], f"{surv[c].survived}/{surv[c].trials}",
               f"[{surv[c].low:.2f}, {surv[c].high:.2f}]",
               thesis_cell(f"{section}/survived/{c}"), fmt_num(delays[c], 1))
              for c in CONTROLLERS))]  # fmt: skip
    reasons = _reasons(plan)
    if forward:
        measured = {
            "6.3.3/survived/am_timing": Measured(surv["am_timing"], reasons),
            "6.3.3/full_beats_open_loop": Measured((surv["am_timing"].rate,
                                                    surv["open_loop"].rate),
                                                   {"opposite": reasons["higher"]}),
            "6.3.3/timing_delays": Measured(
                (delays["am_timing"], delays["am"]),
                {"opposite": "The impact may not push the CoM off its orbit far enough for the "
                             "orbital-energy rule to call for a delay, or the engine does not "
                             "report delays."}),
        }  # fmt: skip
    else:
        measured = {
            "6.3.2.2/survived/am": Measured(surv["am"], reasons),
            "6.3.2.2/survived/open_loop": Measured(surv["open_loop"], reasons),
            "6.3.2.2/am_turns_falls": Measured((surv["am"].rate, surv["open_loop"].rate),
                                               {"opposite": reasons["higher"]}),
        }  # fmt: skip
    metrics = {c: {"survived": surv[c].survived, "trials": surv[c].trials,
                   "rate": surv[c].rate, "wilson_low": surv[c].low,
                   "wilson_high": surv[c].high, "timing_delays_mean": delays[c],
                   "fall_times_s": stats[(c,)]["fall_times"]}
               for c in CONTROLLERS}  # fmt: skip
    traces = {c: [(r.spec.seed, fell(r), r.result["series"]) for r in cells[(c,)]
                  if r.ok and "series" in r.result] for c in CONTROLLERS}  # fmt: skip
    figures: dict = {"fig6_7" if forward else "fig6_6": {"traces": traces}}
    if not forward:
        figures["fig6_5"] = {"energy": plan.ball_energy}
    return Analysis(summary, configuration, tables, measured, metrics, figures)


def _section(key: str, title: str, forward: bool) -> TrialSection:
    def grid(plan: Plan) -> Grid:
        return _grid(plan, forward)

    def params(plan: Plan, cell: Cell, seed: int) -> dict:
        return _params(plan, cell, seed, forward)

    def analyse(plan: Plan, cells: Cells, stats: dict[Cell, dict]) -> Analysis:
        return _analyse(plan, cells, stats, forward)

    def video(plan: Plan) -> Video:
        return _video(plan, forward)

    return TrialSection(key, title, "ball", grid, params, _reduce, analyse, video)


#: Thesis 6.3.2.2: the ball in the back while walking on the spot, configuration x seed.
ON_SPOT = _section("6.3.2.2", "Walking on the spot, sagittal plane: the ball in the back",
                   forward=False)
#: Thesis 6.3.3: the ball from behind while walking forward, configuration x seed.
FORWARD = _section("6.3.3", "Forward motion: the ball from behind", forward=True)
