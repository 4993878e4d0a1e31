"""Per-cycle cost of the kinematics (thesis 3.5, 3.6).

- ``model.fk_com_soles``: the fast forward kinematics the per-cycle IK runs once a cycle
  (whole-body CoM and both sole poses in the torso frame, upper body in a fixed posture).
- ``model.ik_cycle``: one :meth:`LegIK.step` (stages 1-3 plus that FK, residuals and the
  result object) on the targets of a walk at 0.2 m/s, one target per 10 ms cycle.
- ``model.fk_full``: the generic whole-body :func:`forward_kinematics` (every link, both
  frames), for comparison.
- ``model.ik_standalone``: :func:`inverse_kinematics` iterated to convergence (tests, tools).
"""

from __future__ import annotations

import itertools
import math

import numpy as np

from naogait.bench import stage, time_call_us
from naogait.model import NaoModel
from naogait.model.ik import LegIK, inverse_kinematics, walking_stance
from naogait.model.kinematics import FastLegKinematics, forward_kinematics, joint_vector
from naogait.model.postures import WALKING_COM_HEIGHT
from naogait.model.transforms import pose_from_xyz_rpy

PERIOD = 0.01  # [s] NAO V5 control cycle


def _repeats(quick: bool) -> int:
    return 500 if quick else 5000


def _walk_targets(cycles: int, step_length: float = 0.05) -> list[tuple]:
    """(support, CoM, swing sole, torso rp) of a straight walk, in the support-sole frames.

    Footstep k at (k L, +-0.05) m, 0.25 s steps, swing sole from footstep k-1 to k+1 with a
    2 cm lift, CoM advancing at L / 0.25 s and swaying 3 cm towards the support foot.
    """
    duration, lift, sway, height = 0.25, 0.02, 0.03, WALKING_COM_HEIGHT
    out = []
    for k in range(cycles):
        t = k * PERIOD
        n = int(t / duration + 1e-9)
        ph = t / duration - n
        support = "left" if n % 2 == 0 else "right"
        s = 1.0 if support == "left" else -1.0
        foot = np.array([n * step_length, s * 0.05, 0.0])
        start, end = (n - 1) * step_length, (n + 1) * step_length
        x = start + (end - start) * (0.5 - 0.5 * math.cos(math.pi * ph))
        com = np.array([(n - 0.5 + ph) * step_length, sway * math.sin(math.pi * (n + ph)),
                        height]) - foot
        sole = pose_from_xyz_rpy([x - foot[0], -2.0 * s * 0.05, lift * math.sin(math.pi * ph)],
                                 [0.0, 0.0, 0.0])
        out.append((support, com, sole, (0.0, 0.0)))
    return out


@stage("model.fk_com_soles")
def fk_com_soles(quick: bool) -> dict[str, float]:
    """:meth:`FastLegKinematics.com_and_soles` on walking leg angles."""
    model = NaoModel.default()
    stance = joint_vector(walking_stance(model))
    fk = FastLegKinematics(model, stance)
    legs = [(tuple(stance[8:14] + d), tuple(stance[14:20] - d))
            for d in np.linspace(-0.1, 0.1, 50)]  # fmt: skip
    cycle = itertools.cycle(legs)
    return time_call_us(lambda: fk.com_and_soles(*next(cycle)), _repeats(quick))


@stage("model.ik_cycle")
def ik_cycle(quick: bool) -> dict[str, float]:
    """One per-cycle :meth:`LegIK.step` (with the FK it needs) along a 0.2 m/s walk."""
    model = NaoModel.default()
    ik = LegIK(model)
    ik.reset(walking_stance(model))
    cycle = itertools.cycle(_walk_targets(400))
    return time_call_us(lambda: ik.step(*next(cycle)), _repeats(quick))


@stage("model.fk_full")
def fk_full(quick: bool) -> dict[str, float]:
    """Generic :func:`forward_kinematics` of the walking stance (all links, both frames)."""
    model = NaoModel.default()
    q = joint_vector(walking_stance(model))
    return time_call_us(lambda: forward_kinematics(model, q, "left"), _repeats(quick) // 5)


@stage("model.ik_standalone")
def ik_standalone(quick: bool) -> dict[str, float]:
    """:func:`inverse_kinematics` to convergence (tolerance 1e-7) on walk targets."""
    model = NaoModel.default()
    cycle = itertools.cycle(_walk_targets(100))

    def solve() -> object:
        support, com, sole, rp = next(cycle)
        return inverse_kinematics(model, support, com, sole, rp)

    return time_call_us(solve, _repeats(quick) // 10, warmup=10)
