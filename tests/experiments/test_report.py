"""Scenarios and report on a synthetic robot with known answers (no physics)."""

from __future__ import annotations

import json
import math
import re
from dataclasses import replace

import pytest
import synthetic

from naogait.errors import InvalidInput
from naogait.experiments.campaign import Campaign
from naogait.experiments.executors import LocalExecutor
from naogait.experiments.plan import QUICK
from naogait.experiments.report import jsonable, write_report
from naogait.experiments.results import AGREES, DIFFERS
from naogait.experiments.scenarios import SECTION_ORDER, parse_only, run_sections
from naogait.experiments.spec import CONTROLLERS

PLAN = replace(QUICK, gait_steps=(0.0, 0.01, 0.02, 0.03, 0.04, 0.05), gait_seeds=(0, 1),
               tilt_angles=tuple(math.radians(a) for a in (5, 10, 15, 20, 25)),
               tilt_duration=12.0, push_impulses=(0.5, 1.0, 1.5, 2.0, 2.5), push_time=3.0,
               push_after=4.0, map_tolerance=0.05, speed_tolerance=(0.01, 0.01, 0.02),
               videos=("6.2", "6.3.2.1", "6.3.3"))  # fmt: skip


@pytest.fixture(scope="module")
def outcome(tmp_path_factory):
    campaign = Campaign(LocalExecutor(1), synthetic.trial, progress=False)
    sections = run_sections(PLAN, campaign)
    out = tmp_path_factory.mktemp("report")
    report = write_report(out, sections, {"plan": PLAN.name, "jobs": 1})
    return {s.key: s for s in sections}, out, report


def comparison(section, claim):
    found = [c for c in section.comparisons if c.claim == claim]
    assert len(found) == 1, [c.claim for c in section.comparisons]
    return found[0]


def test_gait_section_finds_the_known_limits(outcome):
    sections, _, _ = outcome
    m = sections["6.2"].metrics
    for (direction, controller), limit in synthetic.STEP_LIMIT.items():
        assert m[f"{direction}/{controller}"]["largest_stable_step_m"] == pytest.approx(limit)
    # forward AM: 0.05 m -> 0.20 m/s, as the thesis; open loop 0.02 m -> 0.08 m/s, as well.
    assert comparison(sections["6.2"], "largest stable forward speed, AM").verdict == AGREES
    assert comparison(sections["6.2"], "largest stable forward speed, open loop").verdict \
        == AGREES
    # sideways AM: 0.04 m -> 0.08 m/s against 0.10 (tolerance 0.02 m/s, one grid step:
    # agrees); open loop only on the spot: 0.00 against 0.02 m/s, agrees too.
    assert comparison(sections["6.2"], "largest stable sideways speed, AM").verdict == AGREES
    side_ol = comparison(sections["6.2"], "largest stable sideways speed, open loop")
    assert side_ol.verdict == AGREES and side_ol.simulated == "0.00 m/s"
    # the synthetic AM robot has a smaller gyro std than open loop at every step size
    assert comparison(sections["6.2"],
                      "AM lowers the gyro std of forward walking (step sizes stable in both)"
                      ).verdict == AGREES


def test_tilt_section_reports_the_closed_form_reduction(outcome):
    sections, _, _ = outcome
    s = sections["6.3.1"]
    assert s.configuration["reference_tilt_deg"] == pytest.approx(10.0)
    for c in ("open_loop", "am"):
        sigma, omega = synthetic.TILT_DECAY[c]
        expected = 100.0 * (1.0 - math.exp(-sigma * math.pi / omega))
        i = s.metrics[c]["tilt_deg"].index(pytest.approx(10.0))
        assert s.metrics[c]["rebound_reduction_percent"][i] == pytest.approx(expected, abs=3)
        assert s.metrics[c]["largest_recovered_tilt_deg"] == pytest.approx(
            math.degrees(synthetic.TILT_LIMIT[c]))
    # Synthetic open loop: 100 (1 - exp(-0.4 pi / 6)) = 19 %, thesis 18 %: agrees.
    assert comparison(s, "rebound reduction, open loop").verdict == AGREES
    # Synthetic AM: 100 (1 - exp(-4 pi / 6)) = 88 %: agrees.
    assert comparison(s, "rebound reduction, AM").verdict == AGREES
    assert comparison(s, "AM raises the rebound reduction").verdict == AGREES
    assert comparison(s, "largest recovered tilt, AM").verdict == DIFFERS


def test_push_section(outcome):
    sections, _, _ = outcome
    s = sections["6.3.2.1"]
    for c in CONTROLLERS:  # (the fourth configuration runs in the map only)
        limit = synthetic.PUSH_LIMIT[c]
        expected = max(i for i in PLAN.push_impulses if i <= limit)
        assert s.metrics[c]["largest_survived_impulse_N_s"] == pytest.approx(expected)
    assert comparison(s, "timing control survives larger lateral pushes").verdict == AGREES
    assert comparison(s, "timing control shortens the resynchronisation").verdict == AGREES


def test_ball_sections(outcome):
    sections, _, _ = outcome
    s = sections["6.3.2.2"]
    assert s.metrics["am"]["survived"] == len(PLAN.ball_seeds)
    assert s.metrics["open_loop"]["survived"] == 0
    # 2/2 survived has a Wilson interval [0.34, 1]: 10/10 inside.
    assert comparison(s, "ball survived, AM").verdict == AGREES
    assert comparison(s, "AM turns falls into recoveries").verdict == AGREES


def test_map_and_speed_bisections_find_the_known_thresholds(outcome):
    sections, _, _ = outcome
    for key, entry in sections["map"].metrics.items():
        limit = synthetic.PUSH_LIMIT[key.split("/")[-1]]
        assert entry["lower_N_s"] <= limit < entry["upper_N_s"], (key, entry)
        assert entry["upper_N_s"] - entry["lower_N_s"] <= PLAN.map_tolerance
    for key, entry in sections["speeds"].metrics.items():
        axis, controller = key.split("/")
        limit = synthetic.SPEED_LIMIT[axis] * (2.0 if controller != "open_loop" else 1.0)
        if entry["censored"] == "above":
            assert entry["lower"] <= limit
        else:
            assert entry["lower"] <= limit < entry["upper"]


def test_report_files_and_verdicts_follow_the_numbers(outcome):
    sections, out, report = outcome
    text = report.read_text()
    for key in ("6.2", "6.3.1", "6.3.2.1", "6.3.2.2", "6.3.3"):
        assert re.search(rf"^## {re.escape(key)} ", text, re.M), key
    headings = [m.group(1) for m in re.finditer(r"^## (\S+)", text, re.M)]
    assert headings[:5] == ["6.2", "6.3.1", "6.3.2.1", "6.3.2.2", "6.3.3"]
    # Every comparison row in the Markdown carries the verdict computed for it.
    for s in sections.values():
        for c in s.comparisons:
            row = f"| {c.claim} | {c.thesis} | {c.simulated} | {c.rule} |"
            assert row in text
            line = next(line for line in text.splitlines() if line.startswith(row))
            assert ("differs" in line) == (c.verdict == DIFFERS)
    metrics = json.loads((out / "metrics.json").read_text())
    assert set(metrics["sections"]) == set(SECTION_ORDER)
    total = sum(len(s.comparisons) for s in sections.values())
    assert sum(metrics["verdicts"].values()) == total
    for name in ("fig6_1", "fig6_2", "fig6_3", "fig6_4", "fig6_4b", "fig6_5", "fig6_6",
                 "fig6_7", "fig6_7_frames", "map", "speeds"):
        png = out / "figures" / f"{name}.png"
        assert png.exists() and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", name
    assert (out / "videos" / "6.2_forward_walk.mp4").read_bytes() == b"not really an mp4"
    assert (out / "videos" / "6.3.2.1_lateral_push.mp4").stat().st_size > 1000
    assert "![Fig. 6.3: lateral disturbance rejection](figures/fig6_3.png)" in text


def test_report_flags_configurations_that_did_not_run_closed_loop(outcome):
    _, _, report = outcome
    text = report.read_text()
    assert "- AM: angular_momentum=True, step_timing=False; balance loop closed in 100 %" in text
    assert "**Caution: AM + timing ran closed loop in only 20 % of the cycles." in text
    assert "Caution: AM ran" not in text


def test_jsonable_replaces_non_finite_numbers():
    import numpy as np

    out = jsonable({"a": np.float64("nan"), "b": (1, np.int64(2)), "c": math.inf,
                    "d": np.array([1.0, np.inf]), "e": np.bool_(True)})  # fmt: skip
    assert out == {"a": None, "b": [1, 2], "c": None, "d": [1.0, None], "e": True}
    json.dumps(out, allow_nan=False)


def test_parse_only():
    assert parse_only(None) == SECTION_ORDER
    assert parse_only("6.3.2") == ("6.3.2.1", "6.3.2.2")
    assert parse_only("map,6.2") == ("6.2", "map")
    with pytest.raises(InvalidInput, match=r"unknown section '7\.1'"):
        parse_only("7.1")
