"""The experiments reproduce the reference campaign (``reference_campaign.py``), and the
report comparison (``compare_reports.py``) tells timings from results.

On the platform the reference was recorded on, the comparison is exact: every number, text
and figure sample of every section, and the whole ``report.md``. On another platform
floating-point results may differ in the last bit and a falling robot amplifies such bits,
so only what does not depend on the physics is compared there: the sections, the columns of
their tables and the claims with their thesis values and rules.
"""

from __future__ import annotations

import json

import pytest
import reference_campaign
from compare_reports import differences, json_differences

REFERENCE = reference_campaign.load()
SAME_PLATFORM = REFERENCE["platform"] == reference_campaign.platform_fingerprint()


@pytest.fixture(scope="module")
def run():
    return reference_campaign.run_reference()


def physics_free(sections):
    """What a section states whatever the simulated robot did."""
    return {key: {"title": s["title"], "columns": [t["columns"] for t in s["tables"]],
                  "claims": [(c["claim"], c["thesis"], c["rule"]) for c in s["comparisons"]]}
            for key, s in sections.items()}  # fmt: skip


def test_sections_reproduce_the_reference(run):
    if SAME_PLATFORM:
        found = list(json_differences(REFERENCE["sections"], run["sections"]))
    else:
        found = list(json_differences(physics_free(REFERENCE["sections"]),
                                      physics_free(run["sections"])))  # fmt: skip
    assert not found, "\n".join(found[:30])


def test_report_reproduces_the_reference(run):
    if not SAME_PLATFORM:
        pytest.skip("the report's numbers are compared on the recording platform only")
    assert run["report"].splitlines() == REFERENCE["report"].splitlines()


def write_report_dir(path, wall, cpu, gyro):
    path.mkdir()
    (path / "figures").mkdir()
    (path / "figures" / "fig.png").write_bytes(b"\x89PNG same")
    metrics = {"run": {"plan": "quick", "wall_time_s": wall},
               "sections": {"6.2": {"cpu_time_s": cpu, "metrics": {"gyro": [gyro, None]}}}}
    (path / "metrics.json").write_text(json.dumps(metrics))
    (path / "report.md").write_text(
        f"# title\n\n- plan: quick\n- wall_time_s: {wall}\n\n"
        "| section | trials | agrees | differs | undetermined | errors | CPU time [s] |\n"
        "|---|---|---|---|---|---|---|\n"
        f"| 6.2 Gait stability | 12 | 3 | 5 | 1 | 0 | {cpu:.0f} |\n"
        f"| all | 12 | 3 | 5 | 1 | 0 | {cpu:.0f} |\n\n"
        f"gyro std {gyro} deg/s\n")


def test_report_comparison_ignores_timings_only(tmp_path):
    write_report_dir(tmp_path / "a", 38.6, 14.0, 0.25)
    write_report_dir(tmp_path / "b", 46.5, 9.0, 0.25)
    assert differences(tmp_path / "a", tmp_path / "b") == []
    write_report_dir(tmp_path / "c", 46.5, 9.0, 0.2500000001)
    found = differences(tmp_path / "a", tmp_path / "c")
    assert found[0] == "sections/6.2/metrics/gyro/0: 0.25 != 0.2500000001"
    assert "report.md line 11 - gyro std 0.25 deg/s" in found
    assert "report.md line 11 + gyro std 0.2500000001 deg/s" in found
    (tmp_path / "c" / "figures" / "fig.png").write_bytes(b"\x89PNG other")
    assert "figures/fig.png: the images differ" in differences(tmp_path / "a", tmp_path / "c")
