"""The compiled kernels (``naogait._kernels``) against the Python functions they transcribe.

Both paths must give the same floats bit for bit (signs of zeros included), so the choice
between them changes only the speed:

- :func:`nao_leg_chain` against :func:`naogait.model.kinematics._nao_leg_chain` on random
  angles, exact zeros of either sign, huge and non-finite angles;
- :func:`solve_legs_fast` against :func:`naogait.model.ik_geometry.solve_legs`'s Python code
  on random targets across and beyond the workspace: where the kernel answers it is the
  Python result; where a joint limit or a knee's reach is involved it declines (None) and
  the Python code decides;
- :func:`ik_step` through :class:`naogait.model.ik.LegIK`: two solvers, one with the
  kernels and one without, fed the same walking-like target sequences (with targets out of
  reach, of other types, non-finite), give the same results cycle after cycle, and then the
  same standalone solves;
- the whole engine: a reference case run with ``NAOGAIT_PURE_PYTHON=1`` in a fresh process
  gives the reference digests, which this process (compiled, where built) also gives
  (``tests/test_reference_logs.py``).
"""

from __future__ import annotations

import json
import math
import os
import shutil
import struct
import subprocess
import sys
import sysconfig
from pathlib import Path

import numpy as np
import pytest

import naogait.model.ik_geometry as ik_geometry
from naogait.model import NaoModel
from naogait.model.ik import LegIK, _rpy_rows
from naogait.model.ik_geometry import (
    FK_SIZES,
    LegGeometry,
    _side_constants,
    nested_floats,
    solve_legs,
)
from naogait.model.kinematics import FastLegKinematics, _nao_leg_chain
from naogait.model.transforms import pose_from_xyz_rpy
from naogait.native import PURE_PYTHON_VARIABLE, kernels, load_kernels

needs_kernels = pytest.mark.skipif(kernels is None, reason="naogait._kernels is not built")


def _bits(value: object) -> bytes:
    """IEEE bytes of a float or nested tuples of floats (a NaN's payload ignored)."""
    if isinstance(value, tuple):
        return b"".join(_bits(v) for v in value)
    return b"nan" if math.isnan(value) else struct.pack("<d", value)  # type: ignore[arg-type]


def test_the_environment_variable_turns_the_kernels_off() -> None:
    assert load_kernels({PURE_PYTHON_VARIABLE: "1"}) is None
    assert load_kernels({PURE_PYTHON_VARIABLE: "yes"}) is None
    built = load_kernels({})
    assert load_kernels({PURE_PYTHON_VARIABLE: "0"}) is built
    assert load_kernels({PURE_PYTHON_VARIABLE: ""}) is built


def test_the_kernels_are_built_where_the_machine_can_build_them() -> None:
    # The install (``pip install -e .``) compiles them when a C compiler and Python's headers
    # are there; a machine without them runs the Python functions.
    include = Path(sysconfig.get_paths()["include"]) / "Python.h"
    if os.environ.get(PURE_PYTHON_VARIABLE, "") not in ("", "0"):
        pytest.skip("the kernels are turned off in this process")
    if not (include.exists() and (shutil.which("cc") or shutil.which("gcc"))):
        pytest.skip("no C compiler or Python headers here")
    assert kernels is not None, "naogait._kernels was not built (run pip install -e . again)"


def _angles(seed: int, n: int) -> list[tuple[float, ...]]:
    rng = np.random.default_rng(seed)
    out = []
    for k in range(n):
        q = rng.uniform(-3.5, 3.5, 6)
        if k % 4 == 1:
            q[rng.integers(0, 6, 3)] = rng.choice([0.0, -0.0], 3)
        if k % 16 == 3:
            q[rng.integers(0, 6)] = rng.choice([1e300, -1e-310, math.pi, 5e-324])
        out.append(tuple(q.tolist()))
    return out


@needs_kernels
def test_the_compiled_chain_is_the_python_chain_bit_for_bit(legs: FastLegKinematics) -> None:
    for side in ("left", "right"):
        _, params = legs._chains[side]
        for q in _angles(11, 20000):
            assert _bits(kernels.nao_leg_chain(params, *q)) == _bits(_nao_leg_chain(params, *q))
        nan = (0.1, math.nan, -0.4, 0.8, -0.4, 0.0)
        assert _bits(kernels.nao_leg_chain(params, *nan)) == _bits(_nao_leg_chain(params, *nan))
        # an infinite angle, or angles whose sum overflows: math.cos refuses it, and so does
        # the kernel
        for q in ((0.1, math.inf, -0.4, 0.8, -0.4, 0.0), (0.0, 0.0, 1e308, 1e308, 0.0, 0.0),
                  (0.0, 0.0, 0.0, 1e308, 1e308, 0.0), (0.0, 0.0, 0.0, 0.0, 0.0, -math.inf)):
            for chain in (kernels.nao_leg_chain, _nao_leg_chain):
                with pytest.raises(ValueError, match="math domain error"):
                    chain(params, *q)


@needs_kernels
def test_the_compiled_chain_refuses_malformed_arguments(legs: FastLegKinematics) -> None:
    _, params = legs._chains["left"]
    with pytest.raises(TypeError):
        kernels.nao_leg_chain(params[:-1], 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    with pytest.raises(TypeError):
        kernels.nao_leg_chain(params, 0.0, 0.0, 0.0, 0.0, 0.0)
    with pytest.raises(TypeError):
        kernels.nao_leg_chain(params, "a", 0.0, 0.0, 0.0, 0.0, 0.0)


def _python_solve(geo: LegGeometry, *args: object) -> object:
    saved = ik_geometry._kernels
    ik_geometry._kernels = None
    try:
        return solve_legs(geo, *args)  # type: ignore[arg-type]
    finally:
        ik_geometry._kernels = saved


def _targets(seed: int, n: int) -> list[tuple]:
    """Support side, hip, torso, swing ankle and normal: the walk's range and well beyond."""
    rng = np.random.default_rng(seed)
    out = []
    for k in range(n):
        support = "left" if k % 2 else "right"
        side = 1.0 if support == "left" else -1.0
        wide = 3.0 if k % 5 == 0 else 1.0  # every fifth target far out: limits, reach
        # the hip 0.2 m above the ankle walking (the leg is 0.203 m long, the sole 0.045 m)
        hip = (rng.normal(0, 0.02 * wide), side * rng.normal(0.0, 0.015 * wide),
               rng.uniform(0.17, 0.23 + 0.01 * wide))
        torso = _rpy_rows(*rng.normal(0.0, [0.08 * wide, 0.08 * wide, 0.25 * wide]))
        ankle = (rng.normal(0, 0.05 * wide), -side * rng.normal(0.1, 0.03 * wide),
                 0.045 + abs(rng.normal(0, 0.02 * wide)))
        normal = rng.normal(0.0, [0.05 * wide, 0.05 * wide, 0.0]) + np.array([0.0, 0.0, 1.0])
        normal /= np.linalg.norm(normal)
        out.append((support, tuple(float(v) for v in hip), torso, ankle,
                    tuple(normal.tolist())))
    return out


@needs_kernels
def test_the_compiled_closed_form_is_the_python_one_or_declines(model: NaoModel) -> None:
    geo = LegGeometry.from_model(model)
    answered = declined = 0
    for support, hip, torso, ankle, normal in _targets(5, 20000):
        reference = _python_solve(geo, support, hip, torso, ankle, normal)
        fast = kernels.solve_legs_fast(_side_constants(geo, support).kernel_constants, hip,
                                       torso, ankle, normal)  # fmt: skip
        if fast is None:
            declined += 1
        else:
            answered += 1
            # an answer only where the Python code clamps nothing and notes nothing
            assert reference.limited_joints == () and reference.unreachable == ()
            assert _bits(fast) == _bits((reference.q_support, reference.q_swing))
        # and solve_legs itself (with the kernel) returns the Python result either way
        assert solve_legs(geo, support, hip, torso, ankle, normal) == reference
    # both branches are exercised by these targets
    assert answered > 5000 and declined > 1000


@needs_kernels
def test_the_compiled_closed_form_declines_clamped_and_malformed_targets(
        model: NaoModel) -> None:
    geo = LegGeometry.from_model(model)
    constants = _side_constants(geo, "left").kernel_constants
    upright = _rpy_rows(0.0, 0.0, 0.0)
    # hip beyond the leg's reach: the Python code notes it and straightens the knee
    far = ((0.0, 0.05, 0.5), upright, (0.0, -0.1, 0.05), (0.0, 0.0, 1.0))
    assert _python_solve(geo, "left", *far).unreachable
    assert kernels.solve_legs_fast(constants, *far) is None
    # a torso yawed past HipYawPitch's range: clamped
    yawed = ((0.0, 0.0, 0.22), _rpy_rows(0.0, 0.0, 1.5), (0.0, -0.1, 0.05), (0.0, 0.0, 1.0))
    assert _python_solve(geo, "left", *yawed).limited_joints
    assert kernels.solve_legs_fast(constants, *yawed) is None
    # lists, short tuples and NaN go to the Python code, which reports them its own way
    flat = ((0.0, 0.0, 0.22), upright, (0.0, -0.1, 0.05), (0.0, 0.0, 1.0))
    assert kernels.solve_legs_fast(constants, *flat) is not None
    assert kernels.solve_legs_fast(constants, [0.0, 0.0, 0.22], *flat[1:]) is None
    assert kernels.solve_legs_fast(constants, (0.0, 0.0), *flat[1:]) is None
    assert kernels.solve_legs_fast(constants, (math.nan, 0.0, 0.22), *flat[1:]) is None
    with pytest.raises(TypeError):
        kernels.solve_legs_fast(constants[:-1], *flat)


def _result_bits(result: object) -> tuple:
    """Every field of an IKResult, floats by their bytes."""
    fields = []
    for name in ("status", "limited_joints", "support", "iterations", "detail"):
        fields.append(getattr(result, name))
    for name in ("torso_yaw", "com_error", "swing_position_error", "swing_orientation_error",
                 "swing_yaw_error", "torso_roll_error", "torso_pitch_error"):
        fields.append(_bits(getattr(result, name)))
    fields.append(_bits(tuple(result.q_vector.tolist())))
    fields.append(_bits(tuple(result.reached)))
    return tuple(fields)


def _walk_targets(seed: int, n: int) -> list[tuple]:
    """Per-cycle targets that move smoothly, change support, and now and then jump far out."""
    rng = np.random.default_rng(seed)
    out = []
    phase = 0.0
    for k in range(n):
        phase += 0.04
        support = "left" if (k // 25) % 2 == 0 else "right"
        side = 1.0 if support == "left" else -1.0
        com = (0.01 * math.sin(phase), -side * 0.05 + 0.01 * math.cos(phase), 0.26)
        swing = (0.04 * math.sin(phase), -side * 0.1, 0.015 * max(0.0, math.sin(2 * phase)))
        rpy = (0.0, 0.05 * math.sin(phase), 0.2 * math.sin(0.5 * phase))
        if k % 37 == 5:  # far out of reach, or a deep crouch: clamps, reach notes
            com = (rng.normal(0, 0.1), rng.normal(0, 0.1), rng.uniform(0.1, 0.4))
        out.append((support, com, pose_from_xyz_rpy(swing, rpy), (0.02, 0.05)))
    return out


@needs_kernels
@pytest.mark.parametrize("upper_body", [None, {"HeadYaw": 0.3, "LShoulderPitch": 1.2,
                                               "RHand": 0.5, "RWristYaw": -0.4}])
def test_the_compiled_iteration_is_the_python_one(model: NaoModel, upper_body) -> None:
    # (the kernel writes the whole joint vector: a posture of its own checks the upper body)
    compiled, python = LegIK(model, upper_body), LegIK(model, upper_body)
    assert compiled._kernel_setup is not None
    python._kernel_setup = None
    for k, (support, com, swing, rp) in enumerate(_walk_targets(3, 1500)):
        # other types of targets (the Python parser's), a Fortran-ordered pose (read through
        # its strides), a NaN (held), an unknown support (held)
        if k % 7 == 3:
            com = np.array(com)
        if k % 11 == 4:
            swing = np.asfortranarray(swing)
        if k % 13 == 5:
            rp = np.array(rp)
        if k % 17 == 6:  # a float32 vector, a list: the Python parser's
            com = np.array(com, dtype=np.float32) if k % 2 else list(com)
        if k % 97 == 50:
            com = (math.nan, com[1], com[2])
        if k % 199 == 100:
            support = "middle"
        a = compiled.step(support, com, swing, rp)
        b = _pure(python.step, support, com, swing, rp)
        assert _result_bits(a) == _result_bits(b)
    # standalone solves (Newton's yaw gain, many iterations) from the same warm start
    for support, com, swing, rp in _walk_targets(4, 300)[::10]:
        a = compiled.solve(support, com, swing, rp)
        b = _pure(python.solve, support, com, swing, rp)
        assert _result_bits(a) == _result_bits(b)


@needs_kernels
def test_the_compiled_step_refuses_a_malformed_setup_or_state(model: NaoModel) -> None:
    ik = LegIK(model)
    setup = ik._kernel_setup["left"]
    args = ((0.0, -0.05, 0.26), pose_from_xyz_rpy((0.0, -0.1, 0.0), (0.0, 0.0, 0.0)),
            (0.0, 0.0), 0.045, 0.5, 0.5, 1)
    assert kernels.ik_step(setup, ik._fk, *args) is not None
    with pytest.raises(TypeError):
        kernels.ik_step(setup[:-8], ik._fk, *args)  # one double short
    with pytest.raises(TypeError):
        kernels.ik_step(tuple(setup), ik._fk, *args)
    with pytest.raises(TypeError):
        kernels.ik_step(setup, ik._fk[:4], *args)
    # the kernel's own packed kinematics, as it hands them back, and the same as tuples
    packed = kernels.ik_step(setup, ik._fk, *args)[2]
    assert type(packed) is bytes
    nested = nested_floats(packed, FK_SIZES)
    assert [len(part) for part in nested] == list(FK_SIZES)
    assert kernels.ik_step(setup, packed, *args) == kernels.ik_step(setup, nested, *args)
    with pytest.raises(TypeError):
        kernels.ik_step(setup, packed[:-8], *args)
    with pytest.raises(TypeError):
        kernels.ik_step(setup, ik._fk, *args[:-1])


def _pure(method, *args):
    """``method(*args)`` with stage 3's kernel off too (a solver without ``_kernel_setup``)."""
    saved = ik_geometry._kernels
    ik_geometry._kernels = None
    try:
        return method(*args)
    finally:
        ik_geometry._kernels = saved


@needs_kernels
def test_the_engine_runs_the_kernels(model: NaoModel) -> None:
    """The walk engine's IK and leg kinematics take the compiled path (not only a test's)."""
    from naogait.engine import WalkEngine

    engine = WalkEngine(model)
    assert engine._parts.ik._kernel_setup is not None
    for legs in (engine._parts.legs, engine._parts.ik._fk_model):
        assert all(legs._chains[side][0] is kernels.nao_leg_chain for side in ("left", "right"))


def test_the_pure_python_engine_reproduces_the_reference_run() -> None:
    """A reference case in a fresh process with the kernels off: the reference digests."""
    tests = Path(__file__).parent.parent
    script = (
        "import json, sys\n"
        "sys.path.insert(0, sys.argv[1])\n"
        "import naogait.native as native\n"
        "from reference_logs import CASES, load, platform_fingerprint, run_case\n"
        "arrays, meta = load()\n"
        "case = next(c for c in CASES if c.name == 'ideal_sideways')\n"
        "rec = run_case(case)\n"
        "ref = meta['cases'][case.name]\n"
        "print(json.dumps({'kernels': native.kernels is not None,\n"
        "                  'same': meta['platform'] == platform_fingerprint(),\n"
        "                  'command': rec.command_sha == ref['command_sha'],\n"
        "                  'telemetry': rec.telemetry_sha == ref['telemetry_sha']}))\n"
    )
    env = dict(os.environ, **{PURE_PYTHON_VARIABLE: "1"})
    out = subprocess.run([sys.executable, "-c", script, str(tests)], env=env, check=True,
                         capture_output=True, text=True, timeout=300)  # fmt: skip
    result = json.loads(out.stdout.strip().splitlines()[-1])
    assert result["kernels"] is False
    if not result["same"]:
        pytest.skip("the reference logs were recorded on another platform")
    assert result["command"] and result["telemetry"]
