"""Reference campaign: a tiny seeded run of every section whose every number must not change.

The plan :data:`TINY` runs each section with one seed, one grid value and runs of about a
second (about 35 trials, some 10 s of CPU). The reference file keeps, per section, what the
report is made of (summary, configuration, tables, comparisons, metrics and figure data) and
the ``report.md`` written from it, with the CPU times set to zero (they are the only numbers
that may change between runs).

Record (only when the experiments' results are meant to change):
``python tests/experiments/reference_campaign.py --record``. The file names the platform it
was recorded on; the exact comparison applies on that platform
(``tests/experiments/test_reference_campaign.py``).
"""

from __future__ import annotations

import argparse
import dataclasses
import importlib.util
import json
import math
import sys
import tempfile
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from naogait.experiments.campaign import Campaign
from naogait.experiments.executors import LocalExecutor
from naogait.experiments.plan import QUICK
from naogait.experiments.report import write_report
from naogait.experiments.results import SectionResult
from naogait.experiments.scenarios import run_sections

REFERENCE_FILE = Path(__file__).resolve().parents[1] / "data" / "reference_campaign.json"

#: One seed and one grid value per section, runs of about a second.
TINY = replace(
    QUICK, name="tiny",
    gait_steps=(0.02,), gait_seeds=(0,), gait_discard=0.0, gait_window=0.3,
    tilt_angles=(math.radians(10.0),), tilt_seeds=(0,), tilt_duration=1.0,
    push_impulses=(1.0,), push_seeds=(0,), push_time=1.6, push_after=0.6,
    ball_seeds=(0,), ball_time=0.1, ball_after=1.2, forward_ball_seeds=(0,),
    map_directions=(math.pi / 2.0,), map_modes=("standing",), map_seeds=(0,),
    map_bracket=(0.0, 2.0), map_tolerance=2.0, map_push_time=0.2, map_after=0.3,
    speed_seeds=(0,), speed_duration=0.3, speed_tolerance=(0.2, 0.1, 0.5),
    videos=(),
)  # fmt: skip

#: Facts of the run printed in the report's header (fixed: the report must not vary).
RUN_INFO = {"plan": TINY.name, "executor": "1 local process"}


def plain(value: Any) -> Any:
    """``value`` as exact JSON: numpy to Python, tuples to lists, non-finite floats as text.

    Floats keep every bit (JSON writes the shortest repr that reads back the same double);
    NaN and infinities become ``"nan"``, ``"inf"`` and ``"-inf"`` so that they compare equal.
    """
    if isinstance(value, dict):
        return {str(k): plain(v) for k, v in value.items()}
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return plain(dataclasses.asdict(value))
    if isinstance(value, list | tuple):
        return [plain(v) for v in value]
    if isinstance(value, np.ndarray):
        return plain(value.tolist())
    if isinstance(value, bytes):
        return f"<{len(value)} bytes>"
    if isinstance(value, bool | np.bool_):
        return bool(value)
    if isinstance(value, int | np.integer):
        return int(value)
    if isinstance(value, float | np.floating):
        v = float(value)
        return v if math.isfinite(v) else str(v)
    return value


def section_snapshot(section: SectionResult) -> dict[str, Any]:
    """Everything of a section result the report is made of, apart from its CPU time."""
    return plain({
        "title": section.title, "summary": section.summary,
        "configuration": section.configuration, "seeds": section.seeds,
        "trials": section.trials, "errors": section.errors, "realised": section.realised,
        "tables": section.tables, "comparisons": section.comparisons,
        "metrics": section.metrics, "figures": section.figures,
        "videos": sorted(section.videos), "notes": section.notes,
    })  # fmt: skip


def run_reference() -> dict[str, Any]:
    """Run :data:`TINY` in this process; the snapshot of every section and the report text."""
    sections = run_sections(TINY, Campaign(LocalExecutor(1), progress=False))
    for section in sections:
        section.cpu_time = 0.0
    with tempfile.TemporaryDirectory() as tmp:
        report = write_report(Path(tmp), sections, RUN_INFO).read_text()
    return {"sections": {s.key: section_snapshot(s) for s in sections}, "report": report}


def platform_fingerprint() -> dict[str, object]:
    """What exact floating-point results depend on besides the code (as the reference logs)."""
    path = Path(__file__).resolve().parents[1] / "reference_logs.py"
    spec = importlib.util.spec_from_file_location("_reference_logs", path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses look their module up while it loads
    spec.loader.exec_module(module)
    return module.platform_fingerprint()


def load() -> dict[str, Any]:
    """The recorded reference: ``{"platform", "sections", "report"}``."""
    return json.loads(REFERENCE_FILE.read_text())


def record() -> None:
    """Run the reference campaign and write :data:`REFERENCE_FILE`."""
    data = {"platform": platform_fingerprint(), **run_reference()}
    REFERENCE_FILE.write_text(json.dumps(data, indent=1, sort_keys=True) + "\n")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--record", action="store_true", help="write the reference file")
    args = parser.parse_args(argv)
    if args.record:
        record()
        print(f"wrote {REFERENCE_FILE}")
        return 0
    parser.print_help()
    return 2


if __name__ == "__main__":
    sys.exit(main())
