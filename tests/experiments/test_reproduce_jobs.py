"""``naogait reproduce`` gives the same report on one local process and on two.

A small subset (the quick plan's tilt-and-release section, no videos): its ``metrics.json``
and ``report.md`` must be the same but for the timings and the executor's name, and its
figures the same bytes (``compare_reports.differences``).
"""

from __future__ import annotations

import json

from click.testing import CliRunner
from compare_reports import differences

from naogait.cli import main


def test_reproduce_with_one_job_and_with_two_writes_the_same_report(tmp_path) -> None:
    outs = []
    for jobs in ("1", "2"):
        out = tmp_path / f"jobs{jobs}"
        result = CliRunner().invoke(main, [
            "reproduce", "--quick", "--only", "6.3.1", "--no-video", "--no-progress",
            "--json", "--jobs", jobs, "--out", str(out)])
        assert result.exit_code == 0, result.output + repr(result.exception)
        summary = json.loads(result.output.strip().splitlines()[-1])
        assert summary["errors"] == 0 and summary["trials"] == 6
        outs.append(out)
    # Only the line that says where the trials ran may differ (besides the timings).
    assert differences(outs[0], outs[1]) == [
        "run/executor: '1 local process' != '2 local processes'",
        "report.md line 7 - - executor: 1 local process",
        "report.md line 7 + - executor: 2 local processes"]
    metrics = json.loads((outs[0] / "metrics.json").read_text())
    assert metrics["sections"]["6.3.1"]["figures"]  # figures were compared too
