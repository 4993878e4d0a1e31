"""The per-cycle leg kinematics' fast paths against their references.

- :func:`_nao_leg_chain` (the pitch joints chained in their plane; compiled or not, as the
  model uses it) against the general :func:`_leg_chain`: equal to rounding (1e-15), zeros
  of either sign included;
- :meth:`FastLegKinematics.fresh_com_and_soles` against :meth:`~FastLegKinematics.com_and_soles`
  bit for bit, the memo untouched;
- the one-entry memo of :class:`FastLegKinematics`: a repeat returns the same result, a
  changed angle (or a zero of the other sign) recomputes;
- :func:`leg_angles` against the plain per-joint fallback rule.
"""

from __future__ import annotations

import math
import struct

import numpy as np

from naogait.model import JOINT_INDEX, NaoModel
from naogait.model.joints import LEG_JOINT_INDEX, leg_angles
from naogait.model.kinematics import FastLegKinematics, _leg_chain, _nao_leg_chain
from naogait.native import kernels

#: The chain the NAO's legs use: the compiled one where it is built.
_NAO_CHAIN = _nao_leg_chain if kernels is None else kernels.nao_leg_chain


def _bits(value: object) -> bytes:
    """The IEEE bytes of a float or of nested tuples of floats (signs of zeros included)."""
    if isinstance(value, tuple):
        return b"".join(_bits(v) for v in value)
    return struct.pack("<d", value)


def _angle_sets(seed: int, n: int) -> list[tuple[float, ...]]:
    """Random leg angles, a third of them with exact zeros of either sign."""
    rng = np.random.default_rng(seed)
    out = []
    for k in range(n):
        q = rng.uniform(-1.5, 1.5, 6)
        if k % 3 == 1:
            q[rng.integers(0, 6, 3)] = rng.choice([0.0, -0.0], 3)
        if k % 9 == 2:
            q[:] = rng.choice([0.0, -0.0], 6)
        out.append(tuple(q.tolist()))
    return out


def _flat(value: object) -> list[float]:
    if isinstance(value, tuple):
        return [x for v in value for x in _flat(v)]
    return [value]  # type: ignore[list-item]


def test_the_nao_chain_is_the_general_chain_to_rounding(legs: FastLegKinematics) -> None:
    for side in ("left", "right"):
        chain, params = legs._chains[side]
        assert chain is _NAO_CHAIN  # the shipped model has the NAO's offsets
        for q in _angle_sets(7, 3000):
            fast = _flat(chain(params, *q))
            reference = _flat(_leg_chain(legs._params[side], *q))
            assert len(fast) == len(reference) == 15
            # Moments [kg m] ~0.1, rotations ~1, positions [m] ~0.3: rounding is ~1e-16.
            assert max(abs(a - b) for a, b in zip(fast, reference, strict=True)) < 1e-15


def _own_chain(legs: FastLegKinematics, side: str, q: tuple[float, ...]) -> tuple:
    chain, params = legs._chains[side]
    return chain(params, *q)


def test_the_fresh_chains_are_com_and_soles_without_the_memo(model: NaoModel) -> None:
    legs = FastLegKinematics(model, np.zeros(26))
    kept = (0.1, 0.05, -0.4, 0.8, -0.4, -0.05)
    legs.leg("left", kept)
    memo = [list(legs._memo[side]) for side in ("left", "right")]
    for q in _angle_sets(3, 300):
        other = tuple(-v for v in q)
        fresh = legs.fresh_com_and_soles(q, other)
        assert [list(legs._memo[side]) for side in ("left", "right")] == memo
        assert _bits(fresh) == _bits(legs.com_and_soles(q, other))
        legs._memo = {"left": list(memo[0]), "right": list(memo[1])}


def test_a_model_without_the_nao_offsets_takes_the_general_chain(model: NaoModel) -> None:
    from dataclasses import replace

    joints = dict(model.joints)
    joints["LHipRoll"] = replace(joints["LHipRoll"], origin=np.array([0.0, 0.001, 0.0]))
    other = replace(model, joints=joints, _cache={})
    legs = FastLegKinematics(other, np.zeros(26))
    assert legs._chains["left"][0] is _leg_chain
    assert legs._chains["right"][0] is _NAO_CHAIN


def test_the_memo_returns_the_same_result_and_recomputes_on_a_change(
        legs: FastLegKinematics) -> None:
    q = [0.1, 0.05, -0.4, 0.8, -0.4, -0.05]
    first = legs.leg("left", q)
    assert legs.leg("left", tuple(q)) is first  # a repeat, as a list or a tuple
    assert legs.com_and_soles(q, q)[1] == first[1]
    changed = legs.leg("left", [*q[:5], -0.0500001])
    assert changed is not first
    assert _bits(changed) == _bits(_own_chain(legs, "left", (*q[:5], -0.0500001)))
    # the right leg's memo is its own
    right = legs.leg("right", q)
    assert _bits(right) == _bits(_own_chain(legs, "right", tuple(q)))
    assert legs.leg("left", [*q[:5], -0.0500001]) is changed


def test_the_memo_tells_the_signs_of_zeros_apart(legs: FastLegKinematics) -> None:
    for q in ((0.0, 0.0, -0.4, 0.8, -0.4, 0.0), (0.0, -0.0, 0.0, 0.0, -0.0, 0.0)):
        legs.leg("right", q)
        flipped = tuple(-v if v == 0.0 else v for v in q)
        out = legs.leg("right", flipped)
        assert _bits(out) == _bits(_own_chain(legs, "right", flipped))


def test_leg_angles_fall_back_joint_by_joint() -> None:
    rng = np.random.default_rng(2)
    for _ in range(200):
        measured = rng.uniform(-1.0, 1.0, 26)
        fallback = rng.uniform(-1.0, 1.0, 26)
        bad = rng.integers(0, 26, rng.integers(0, 4))
        measured[bad] = rng.choice([np.nan, np.inf, -np.inf], len(bad))
        for side in ("left", "right"):
            expected = [float(measured[i]) if math.isfinite(measured[i]) else float(fallback[i])
                        for i in LEG_JOINT_INDEX[side]]  # fmt: skip
            got = leg_angles(side, measured, fallback)
            assert got == expected and all(type(v) is float for v in got)
            assert leg_angles(side, None, fallback) == [float(fallback[i])
                                                         for i in LEG_JOINT_INDEX[side]]
    # huge finite readings whose sum overflows are still readings
    measured = np.full(26, 1e308)
    assert leg_angles("left", measured, np.zeros(26)) == [1e308] * 6
    # the right leg's HipYawPitch is read from LHipYawPitch (one motor)
    q = np.arange(26.0)
    assert leg_angles("right", q, q)[0] == JOINT_INDEX["LHipYawPitch"]
