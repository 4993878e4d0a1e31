"""``naogait reproduce --quick`` end to end on the simulator, on 2 local processes."""

from __future__ import annotations

import json
import re

import pytest
from click.testing import CliRunner

from naogait.cli import main

# Two LocalClusters in parallel test workers (pytest -n 2) both try the default HTTP port
# of a Dask node; the second moves elsewhere and says so. Nothing is wrong.
pytestmark = pytest.mark.filterwarnings("ignore:Port 8787 is already in use")


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("quick")
    result = CliRunner().invoke(main, ["reproduce", "--quick", "--jobs", "2", "--out", str(out),
                                       "--no-progress", "--json"])  # fmt: skip
    return result, out


def test_quick_reproduction_writes_the_whole_report(quick_run):
    result, out = quick_run
    assert result.exit_code == 0, result.output + repr(result.exception)
    summary = json.loads(result.output.strip().splitlines()[-1])
    assert summary["errors"] == 0 and summary["trials"] > 0
    text = (out / "report.md").read_text()
    headings = [m.group(1) for m in re.finditer(r"^## (\S+)", text, re.M)]
    assert headings[:5] == ["6.2", "6.3.1", "6.3.2.1", "6.3.2.2", "6.3.3"]
    assert "push-recovery map" in text and "fastest speeds" in text
    metrics = json.loads((out / "metrics.json").read_text())
    assert set(metrics["sections"]) == {"6.2", "6.3.1", "6.3.2.1", "6.3.2.2", "6.3.3", "map",
                                        "speeds"}  # fmt: skip
    assert sum(metrics["verdicts"].values()) == sum(summary["verdicts"].values())
    # Each verdict in metrics.json is also the one printed in the report's tables.
    for section in metrics["sections"].values():
        for c in section["comparisons"]:
            row = next(line for line in text.splitlines()
                       if line.startswith(f"| {c['claim']} | {c['thesis']} |"))
            assert row.rstrip().endswith(("agrees |", "**differs** |", "undetermined |"))
            assert ("differs" in row) == (c["verdict"] == "differs")
        for fig in section["figures"]:
            assert (out / "figures" / fig).read_bytes()[:4] == b"\x89PNG"
        for video in section["videos"]:
            assert (out / "videos" / video).stat().st_size > 1000
    # Every trial ran the thesis preset with the requested seeds.
    assert metrics["run"]["simulator_preset"] == "thesis"


def test_reproduce_rejects_an_unknown_section(tmp_path):
    result = CliRunner().invoke(main, ["reproduce", "--only", "7.2", "--out", str(tmp_path)])
    assert result.exit_code == 2
    assert "unknown section '7.2'" in result.output


def test_reproduce_on_a_dask_cluster(tmp_path):
    # The command line's --cluster path: the same campaign on a LocalCluster's scheduler.
    distributed = pytest.importorskip("dask.distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:  # fmt: skip
        result = CliRunner().invoke(main, [
            "reproduce", "--quick", "--only", "6.3.1", "--no-video", "--no-progress", "--json",
            "--cluster", cluster.scheduler_address, "--out", str(tmp_path)])
    assert result.exit_code == 0, result.output + repr(result.exception)
    summary = json.loads(result.output.strip().splitlines()[-1])
    assert summary["errors"] == 0 and summary["trials"] == 6
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    assert metrics["run"]["executor"].startswith("Dask cluster at tcp://")
    assert list(metrics["sections"]) == ["6.3.1"]
