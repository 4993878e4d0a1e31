"""The engine and the simulator reproduce the reference logs (``tests/reference_logs.py``).

On the platform the logs were recorded on (same CPU feature level, Python, numpy, scipy and
MuJoCo) the comparison is exact: every array of every closed-loop log, every command and
every telemetry record, bit for bit. On another platform floating-point results may differ
in the last bit (SIMD and BLAS kernels are chosen per CPU, the Python version's builds
differ); there the closed loop is compared over its first second, before a chaotic gait
amplifies such bits (not at all for a case whose first readings already sit on a
quantisation step, ``Case.foreign_cycles``), and the engine replay over its first
``FOREIGN_REPLAY_CYCLES``, to a tolerance far below any physical effect: later, a discrete
decision on a value within a last bit of its threshold (a step delayed by one cycle, a
contact detected one cycle later) can differ, and the replay's steps with it.
"""

from __future__ import annotations

import numpy as np
import pytest

from reference_logs import (
    CASES,
    FRAME_KEYS,
    array_digests,
    load,
    platform_fingerprint,
    recorded_inputs,
    replay_engine,
    run_case,
)

ARRAYS, META = load()
SAME_PLATFORM = META["platform"] == platform_fingerprint()
#: Cycles compared on another platform in the closed loop (1 s at 100 Hz).
FOREIGN_CYCLES = 100
#: Cycles of the engine replay compared on another platform (3 s at 100 Hz): with the float
#: sums of Python 3.12's ``sum()`` (before the engine added them itself) the step timing of
#: ``am_timing_on_spot`` decided one cycle differently at cycle 379.
FOREIGN_REPLAY_CYCLES = 300
#: Tolerance on another platform [rad] (encoder quantum 1.5e-3 rad; a last-bit change is 1e-16).
FOREIGN_ATOL = 1e-9


@pytest.mark.parametrize("case", CASES, ids=[c.name for c in CASES])
def test_closed_loop_reproduces_reference(case):
    rec = run_case(case)
    ref = META["cases"][case.name]
    if SAME_PLATFORM:
        digests = array_digests(rec.log)
        changed = sorted(k for k in ref["log_sha"] if digests.get(k) != ref["log_sha"][k])
        assert set(digests) == set(ref["log_sha"]), "the log's arrays changed"
        assert not changed, f"log arrays differ from the reference: {changed}"
        assert rec.metrics == ref["metrics"]
        assert rec.command_sha == ref["command_sha"]
        assert rec.telemetry_sha == ref["telemetry_sha"]
    else:
        n = min(FOREIGN_CYCLES, case.foreign_cycles)
        if n == 0:
            pytest.skip(f"{case.name}: its first readings sit on a quantisation step, so "
                        f"another platform compares the engine replay only")
        for key in ("cmd_positions", *FRAME_KEYS):
            np.testing.assert_allclose(rec.log[key][:n], ARRAYS[f"{case.name}/{key}"][:n],
                                       atol=FOREIGN_ATOL, rtol=0, err_msg=key)


@pytest.mark.parametrize("case", CASES, ids=[c.name for c in CASES])
def test_engine_replay_reproduces_reference(case):
    ref = META["cases"][case.name]
    command_sha, telemetry_sha, positions = replay_engine(
        case, *recorded_inputs(case, ARRAYS, META))
    if SAME_PLATFORM:
        first = next((k for k, (a, b) in enumerate(zip(command_sha, ref["command_sha"],
                                                       strict=True)) if a != b), None)
        assert first is None, f"the command of cycle {first} differs"
        first = next((k for k, (a, b) in enumerate(zip(telemetry_sha, ref["telemetry_sha"],
                                                       strict=True)) if a != b), None)
        assert first is None, f"the telemetry of cycle {first} differs"
    else:
        n = FOREIGN_REPLAY_CYCLES
        np.testing.assert_allclose(positions[:n], ARRAYS[f"{case.name}/cmd_positions"][:n],
                                   atol=FOREIGN_ATOL, rtol=0)
