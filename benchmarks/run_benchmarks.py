"""Run naogait's per-stage benchmarks (the same as ``naogait bench``) and print a table.

Usage: ``python benchmarks/run_benchmarks.py [--quick] [--only PREFIX ...]``
"""

import argparse
import json

from naogait.bench import run_all


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--only", nargs="*", default=())
    args = parser.parse_args()
    results = run_all(quick=args.quick, only=tuple(args.only))
    print(json.dumps(results, indent=1))


if __name__ == "__main__":
    main()
