"""The section skeleton on toy sections (two configurations, two seeds, no simulation)."""

from __future__ import annotations

from dataclasses import replace

import pytest

from naogait.errors import InvalidInput
from naogait.experiments.campaign import Campaign, probe_trial
from naogait.experiments.executors import LocalExecutor
from naogait.experiments.plan import QUICK
from naogait.experiments.section import (
    CONTROLLER,
    Analysis,
    Axis,
    Grid,
    SearchSection,
    TrialSection,
    Video,
    configuration_table,
)
from naogait.experiments.spec import TrialRecord, TrialSpec

PLAN = replace(QUICK, videos=("toy",))
IMPULSES = (1.0, 2.0)


def toy_grid(plan):
    return Grid((Axis(CONTROLLER, ("open_loop", "am")), Axis("impulse", IMPULSES)), (3, 5))


def toy_params(plan, cell, seed):
    return {"impulse": cell[1], "duration": 2.0, "record": seed == 3}


def toy_reduce(plan, cell, records):
    return {"seeds": [r.spec.seed for r in records], "falls": sum(r.result["fell"] for r in
                                                                  records if r.ok)}


def toy_analyse(plan, cells, stats):
    table = configuration_table("falls by impulse", ("impulse [N s]",), IMPULSES,
                                ("open_loop", "am"), lambda i: (f"{i:g}",),
                                lambda c, i: f"{stats[(c, i)]['falls']} fell")
    return Analysis("toy summary", {"impulses": list(IMPULSES)}, [table], {},
                    {"stats": {f"{c}/{i:g}": s for (c, i), s in stats.items()}},
                    {"toy_figure": {"cells": len(cells)}})


TOY = TrialSection("toy", "Toy section", "probe", toy_grid, toy_params, toy_reduce,
                   toy_analyse, lambda plan: Video(("am", 2.0), "toy.mp4", "toy_strip", 1.5))


def record(spec, fell, error=None):
    if error:
        return TrialRecord(spec, {}, error)
    return TrialRecord(spec, {"fell": fell, "cpu_time": 0.5, "video_mp4": b"mp4"})


def test_a_toy_section_makes_its_specs_in_grid_order():
    specs, videos = TOY.specs(PLAN)
    assert [(s.controller, s.param("impulse"), s.seed) for s in specs] == [
        (c, i, seed) for c in ("open_loop", "am") for i in IMPULSES for seed in (3, 5)]
    assert all((s.experiment, s.kind, s.param("duration")) == ("toy", "probe", 2.0)
               for s in specs)  # fmt: skip
    assert [s.param("record") for s in specs] == [True, False] * 4
    filmed = TrialSpec.make("toy", "probe", 3, "am", impulse=2.0, duration=2.0, record=True,
                            video=True)  # fmt: skip
    assert videos == {filmed: "toy.mp4"}
    assert [s for s in specs if s.param("video", False)] == [filmed]
    # Without the section in the plan's videos, no trial is filmed.
    specs, videos = TOY.specs(QUICK)
    assert videos == {} and not any(s.param("video", False) for s in specs)


def test_a_toy_section_groups_its_records_by_cell_and_tabulates_them():
    specs, videos = TOY.specs(PLAN)
    fell = {(s.controller, s.param("impulse"), s.seed): s.param("impulse") > 1.5
            and (s.controller == "open_loop" or s.seed == 5) for s in specs}  # fmt: skip
    records = [record(s, fell[(s.controller, s.param("impulse"), s.seed)],
                      error="RuntimeError: boom" if s.seed == 5 and s.controller == "am"
                      and s.param("impulse") == 1.0 else None) for s in specs]  # fmt: skip
    res = TOY.result(PLAN, records, videos)
    assert (res.key, res.title, res.seeds, res.summary) == ("toy", "Toy section", (3, 5),
                                                            "toy summary")  # fmt: skip
    assert res.metrics["stats"] == {
        "open_loop/1": {"seeds": [3, 5], "falls": 0}, "open_loop/2": {"seeds": [3, 5], "falls": 2},
        "am/1": {"seeds": [3, 5], "falls": 0}, "am/2": {"seeds": [3, 5], "falls": 1}}
    (table,) = res.tables
    assert table.columns == ("impulse [N s]", "open loop", "AM")
    assert table.rows == (("1", "0 fell", "0 fell"), ("2", "2 fell", "1 fell"))
    assert res.comparisons == []  # the toy section has no claims of the thesis
    assert res.trials == 8 and res.errors == [
        "toy/probe/am/seed5(duration=2,impulse=1,record=False): RuntimeError: boom"]
    assert res.cpu_time == pytest.approx(7 * 0.5)
    assert res.videos == {"toy.mp4": b"mp4"}
    assert res.figures == {"toy_figure": {"cells": 4},
                           "toy_strip": {"video": "toy.mp4", "event": 1.5}}
    with pytest.raises(InvalidInput, match="records must be those of its trials"):
        TOY.result(PLAN, records[::-1], videos)


def probe_params(plan, cell, value, seed):
    return {"value": value, "threshold": 1.7 if cell[0] == "am" else 0.9}


def probe_analyse(plan, outcomes):
    return Analysis("probe", {}, [], {}, {f"{c}": o.threshold.lower
                                          for (c,), o in outcomes.items()})


def test_a_toy_search_section_bisects_each_cell():
    section = SearchSection(
        "toy", "Toy search", "probe",
        lambda plan: Grid((Axis(CONTROLLER, ("open_loop", "am")),), (0, 1)),
        lambda plan, cell: (0.0, 4.0, 0.1), probe_params, lambda cell: f"probe/{cell[0]}",
        probe_analyse)  # fmt: skip
    problems = section.problems(PLAN)
    assert [p.key for p in problems] == ["probe/open_loop", "probe/am"]
    assert [s.seed for s in problems[1].specs(2.0)] == [0, 1]
    outcomes = Campaign(LocalExecutor(1), probe_trial, progress=False).bisect(problems)
    res = section.result(PLAN, outcomes)
    assert res.metrics["open_loop"] < 0.9 <= res.metrics["open_loop"] + 0.1
    assert res.metrics["am"] < 1.7 <= res.metrics["am"] + 0.1
    # Both searches start at 0: that level's two trials are shared, counted once.
    assert res.trials == len({r.spec for o in outcomes for r in o.records})
    with pytest.raises(InvalidInput, match="outcomes must be those of its searches"):
        section.result(PLAN, outcomes[::-1])


def test_grids_are_checked():
    with pytest.raises(InvalidInput, match="one of them 'controller'"):
        Grid((Axis("impulse", IMPULSES),), (0,))
    with pytest.raises(InvalidInput, match="unique names"):
        Grid((Axis(CONTROLLER, ("am",)), Axis(CONTROLLER, ("am",))), (0,))
    with pytest.raises(InvalidInput, match="seeds must not be empty"):
        Grid((Axis(CONTROLLER, ("am",)),), ())
    grid = Grid((Axis("mode", ("a", "b")), Axis(CONTROLLER, ("am", "open_loop"))), (0,))
    assert grid.cells == [("a", "am"), ("a", "open_loop"), ("b", "am"), ("b", "open_loop")]
    assert grid.controller(("b", "open_loop")) == "open_loop"
