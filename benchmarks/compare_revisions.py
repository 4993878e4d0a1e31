"""The closed-loop tick of two revisions, measured alternately on the same host.

The host's speed drifts by about 10 % within minutes, more than most changes of the engine's
cost, so two ``naogait bench`` runs minutes apart do not compare two revisions. This script
checks ``REV`` out into a temporary git worktree, builds its compiled kernels with the flags
of ``setup.py``, and runs ``naogait bench --only closed_loop --json`` on that tree and on this
one by turns (``--rounds`` pairs, each run in a fresh interpreter with the tree first on
``PYTHONPATH``). It prints each run's tick median and p99 [us] and its fraction of the
physics' real-time factor, then the median of the pairs' differences.

Usage::

    python benchmarks/compare_revisions.py REV [--rounds 5] [--cpu 0]

``--cpu`` pins every run to one core (``taskset``), so that other work on the host's other
cores disturbs both revisions alike.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import sysconfig
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
#: setup.py's compile flags (the kernels' bit-identity rests on them).
FLAGS = ["-O2", "-ffp-contract=off", "-fno-builtin", "-std=c99", "-fPIC", "-shared"]
BENCH = ("import sys; from naogait.cli import main; "
         "sys.argv = ['naogait', 'bench', '--only', 'closed_loop', '--json']; main()")  # fmt: skip


def build_kernels(tree: Path) -> None:
    """Compile ``tree``'s kernels in place, as ``setup.py`` does."""
    source = tree / "src" / "naogait" / "_kernels.c"
    if not source.exists():
        return  # a revision without kernels runs its Python
    suffix = sysconfig.get_config_var("EXT_SUFFIX")
    target = source.with_name(f"_kernels{suffix}")
    include = sysconfig.get_paths()["include"]
    subprocess.run(["gcc", *FLAGS, f"-I{include}", str(source), "-o", str(target), "-lm"],
                   check=True)  # fmt: skip


def bench(tree: Path, cpu: int | None) -> dict[str, float]:
    """One closed-loop bench of ``tree`` in a fresh interpreter."""
    command = [sys.executable, "-c", BENCH]
    if cpu is not None:
        command = ["taskset", "-c", str(cpu), *command]
    env = {**os.environ, "PYTHONPATH": str(tree / "src")}
    out = subprocess.run(command, check=True, capture_output=True, text=True, env=env).stdout
    result = json.loads(out.strip().splitlines()[-1])
    tick = result["closed_loop_tick_us"]
    return {"median": tick["median"], "p99": tick["p99"],
            "fraction": result["closed_loop_fraction_of_physics"]}  # fmt: skip


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("rev", help="the revision to compare this tree with")
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--cpu", type=int, default=None, help="pin the runs to this core")
    args = parser.parse_args()
    work = Path(tempfile.mkdtemp(prefix="naogait-compare-"))
    other = work / "tree"
    subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", str(other), args.rev],
                   check=True, capture_output=True)  # fmt: skip
    try:
        build_kernels(other)
        rows = []
        for k in range(args.rounds):
            a, b = bench(other, args.cpu), bench(ROOT, args.cpu)
            rows.append((a, b))
            print(f"round {k + 1}: {args.rev} {a['median']:.1f} / {a['p99']:.1f} us "
                  f"({a['fraction']:.3f}); this tree {b['median']:.1f} / {b['p99']:.1f} us "
                  f"({b['fraction']:.3f})", flush=True)  # fmt: skip
        for key, unit in (("median", "us"), ("p99", "us"), ("fraction", "")):
            diff = np.median([b[key] - a[key] for a, b in rows])
            print(f"median difference of the {key}: {diff:+.3f} {unit}".rstrip())
    finally:
        subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", str(other)],
                       check=False, capture_output=True)  # fmt: skip
        shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    main()
