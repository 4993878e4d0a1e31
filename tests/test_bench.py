"""``naogait bench``: the closed-loop figures come from one walk and its physics replay.

Timings are never asserted (they belong to the machine); what is checked is that the keys
the performance targets are stated in exist, that they are consistent with each other, and
that the replay behind ``physics_realtime_factor`` retraced the walk it times.
"""

from __future__ import annotations

import json

import pytest
from click.testing import CliRunner

from naogait.bench import sim as bench_sim
from naogait.cli import main
from naogait.native import kernels


def test_closed_loop_figures_are_consistent():
    out = bench_sim.closed_loop(quick=True)
    tick = out["closed_loop_tick_us"]
    assert 0.0 < tick["median"] <= tick["p99"]
    assert out["realtime_factor"] > 0.0
    # the loop contains the physics, so it cannot run faster than the physics alone
    assert out["realtime_factor"] < out["physics_realtime_factor"]
    assert out["closed_loop_fraction_of_physics"] == pytest.approx(
        out["realtime_factor"] / out["physics_realtime_factor"])
    assert out["closed_loop_fell"] is False


def test_replay_that_does_not_retrace_is_refused(monkeypatch):
    real = bench_sim.Simulation

    def other_robot(model, preset, seed, period):
        return real(model, preset=preset, seed=seed + 1, period=period)

    calls = []

    def simulation(*args, **kwargs):
        calls.append(kwargs)
        return (real if len(calls) == 1 else other_robot)(*args, **kwargs)

    monkeypatch.setattr(bench_sim, "Simulation", simulation)
    with pytest.raises(RuntimeError, match="did not retrace"):
        bench_sim.closed_loop(quick=True)


def test_bench_json_has_the_closed_loop_keys():
    result = CliRunner().invoke(main, ["bench", "--quick", "--json", "--only", "closed_loop",
                                       "--only", "realtime_factor", "--only", "physics"])
    assert result.exit_code == 0, result.output
    data = json.loads(result.output.strip().splitlines()[-1])
    assert set(data) == {"closed_loop_tick_us", "closed_loop_fell", "realtime_factor",
                         "physics_realtime_factor", "closed_loop_fraction_of_physics",
                         "compiled_kernels"}
    assert data["compiled_kernels"] is (kernels is not None)
    assert set(data["closed_loop_tick_us"]) == {"median", "p99"}
