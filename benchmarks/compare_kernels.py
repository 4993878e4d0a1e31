"""The closed loop with the compiled kernels and without, interleaved in one process.

``naogait bench``'s closed-loop measurement (``naogait.bench.sim.closed_loop``: thesis
preset, seed 0, every controller on, 10 s forward at 0.1 m/s) run in pairs, the pure-Python
path first, then the kernels (:mod:`naogait.native`), each time on a new model and engine.
Interleaving in one process puts both paths under the same machine state, which on a shared
virtual machine wanders by 10-30 % from minute to minute; the table gives each path's median
and range over the pairs. Both paths walk the same walk bit for bit (checked: the final
physics state of every run is the same), so only the speed differs.

Usage::

    python benchmarks/compare_kernels.py [--pairs 5]
"""

from __future__ import annotations

import argparse
import statistics

import naogait.balance.attitude as attitude
import naogait.command_safety as command_safety
import naogait.model.ik as ik_module
import naogait.model.ik_geometry as ik_geometry
import naogait.model.kinematics as kinematics
import naogait.sim.sensor_path as sensor_path
import naogait.sim.sensors as sensors
import naogait.walk.landing as landing
import naogait.walk.reach as reach
from naogait.bench.sim import closed_loop
from naogait.native import kernels

#: The modules that read the kernels (each binds ``naogait.native.kernels`` at import).
_READERS = (kinematics, ik_geometry, ik_module, attitude, command_safety, sensors, sensor_path,
            landing, reach)
KEYS = ("tick median", "tick p99", "realtime_factor", "physics_realtime_factor",
        "closed_loop_fraction_of_physics")  # fmt: skip


def _measure(use_kernels: bool) -> dict[str, float]:
    for module in _READERS:
        module._kernels = kernels if use_kernels else None
    try:
        out = closed_loop(quick=False)
    finally:
        for module in _READERS:
            module._kernels = kernels
    tick = out["closed_loop_tick_us"]
    return {"tick median": tick["median"], "tick p99": tick["p99"],
            **{k: out[k] for k in KEYS[2:]}, "final_state": out["final_state"]}  # fmt: skip


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--pairs", type=int, default=5)
    args = parser.parse_args()
    if kernels is None:
        raise SystemExit("naogait._kernels is not built or is turned off")
    runs: dict[bool, list[dict[str, float]]] = {False: [], True: []}
    for pair in range(args.pairs):
        for use in (False, True):
            runs[use].append(_measure(use))
        print(f"pair {pair + 1}: tick median {runs[False][-1]['tick median']:.1f} -> "
              f"{runs[True][-1]['tick median']:.1f} us", flush=True)  # fmt: skip
    states = {r["final_state"] for use in runs for r in runs[use]}
    if len(states) != 1:
        raise SystemExit("the walks differ between the paths (final physics states differ)")
    print(f"{'':34s} {'pure Python':>24s} {'kernels':>24s}")
    for key in KEYS:
        cells = []
        for use in (False, True):
            values = [r[key] for r in runs[use]]
            cells.append(f"{statistics.median(values):8.3g} ({min(values):.3g}-{max(values):.3g})")
        print(f"{key:34s} {cells[0]:>24s} {cells[1]:>24s}")


if __name__ == "__main__":
    main()
