"""Compare two report directories of ``naogait reproduce``: the same but for the timings?

``python tests/experiments/compare_reports.py BEFORE AFTER`` prints every difference between
the two ``metrics.json`` files (by path), the two ``report.md`` texts (by line) and the
figure files (by bytes), and exits with status 1 if there is any. Only the timings may
differ, and are not compared:

- ``metrics.json``: ``run.wall_time_s`` and every ``sections.<key>.cpu_time_s``;
- ``report.md``: the ``- wall_time_s: ...`` line of the header and the last column
  (``CPU time [s]``) of the summary table.
"""

from __future__ import annotations

import argparse
import difflib
import json
import re
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

#: Paths in ``metrics.json`` whose values are timings (``*`` matches any key).
TIMING_PATHS: tuple[tuple[str, ...], ...] = (
    ("run", "wall_time_s"),
    ("sections", "*", "cpu_time_s"),
)
#: Header line of ``report.md`` that gives the wall time.
_WALL_TIME_LINE = re.compile(r"^- wall_time_s: ")
#: First line of the summary table of ``report.md``; its last column is the CPU time.
_SUMMARY_HEADER = "| section | trials | agrees | differs | undetermined | errors | CPU time [s] |"


def _is_timing(path: tuple[str, ...]) -> bool:
    return any(len(p) == len(path) and all(a in ("*", b) for a, b in zip(p, path, strict=True))
               for p in TIMING_PATHS)  # fmt: skip


def json_differences(a: Any, b: Any, path: tuple[str, ...] = ()) -> Iterator[str]:
    """Paths (``/``-joined) where two JSON values differ, timings left out."""
    if _is_timing(path):
        return
    where = "/".join(path) or "<root>"
    if type(a) is not type(b):
        yield f"{where}: {a!r} != {b!r}"
    elif isinstance(a, dict):
        for key in sorted(set(a) | set(b)):
            if key not in a or key not in b:
                if not _is_timing((*path, key)):
                    yield f"{where}/{key}: only in {'after' if key in b else 'before'}"
            else:
                yield from json_differences(a[key], b[key], (*path, key))
    elif isinstance(a, list):
        if len(a) != len(b):
            yield f"{where}: {len(a)} items != {len(b)} items"
        for i, (x, y) in enumerate(zip(a, b, strict=False)):
            yield from json_differences(x, y, (*path, str(i)))
    elif a != b:
        yield f"{where}: {a!r} != {b!r}"


def _without_timings(report: str) -> list[str]:
    lines, in_summary = [], False
    for line in report.splitlines():
        if _WALL_TIME_LINE.match(line):
            line = "- wall_time_s: <timing>"
        elif line == _SUMMARY_HEADER:
            in_summary = True
        elif in_summary and line.startswith("|"):
            if not line.startswith("|---"):
                line = line[:line.rstrip(" |").rfind("|") + 1] + " <timing> |"
        else:
            in_summary = False
        lines.append(line)
    return lines


def report_differences(a: str, b: str) -> Iterator[str]:
    """Lines where two ``report.md`` texts differ, timings left out (``-`` before, ``+`` after)."""
    before, after = _without_timings(a), _without_timings(b)
    matcher = difflib.SequenceMatcher(a=before, b=after, autojunk=False)
    for tag, i1, i2, j1, j2 in matcher.get_opcodes():
        if tag == "equal":
            continue
        for i in range(i1, i2):
            yield f"report.md line {i + 1} - {before[i]}"
        for j in range(j1, j2):
            yield f"report.md line {j + 1} + {after[j]}"


def differences(before: Path, after: Path) -> list[str]:
    """Every difference between two report directories, timings left out."""
    out = list(json_differences(json.loads((before / "metrics.json").read_text()),
                                json.loads((after / "metrics.json").read_text())))
    out += report_differences((before / "report.md").read_text(),
                              (after / "report.md").read_text())  # fmt: skip
    names = {p.name for d in (before, after) for p in (d / "figures").glob("*.png")}
    for name in sorted(names):
        a, b = before / "figures" / name, after / "figures" / name
        if not (a.exists() and b.exists()):
            out.append(f"figures/{name}: only in {'after' if b.exists() else 'before'}")
        elif a.read_bytes() != b.read_bytes():
            out.append(f"figures/{name}: the images differ")
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("before", type=Path, help="report directory (metrics.json, report.md)")
    parser.add_argument("after", type=Path, help="report directory to compare with it")
    args = parser.parse_args(argv)
    found = differences(args.before, args.after)
    for line in found:
        print(line)
    print(f"{len(found)} difference(s) apart from the timings")
    return 1 if found else 0


if __name__ == "__main__":
    sys.exit(main())
