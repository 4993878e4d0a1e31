"""Lateral push while walking on the spot (thesis 6.3.2.1): resynchronisation of the gait.

After a lateral push the robot's weight can stay on the foot the schedule is about to swing:
the real sway has lost its synchrony with the planned one, and for some steps the foot that
should be in the air carries the body. :func:`resynchronisation_time` measures how long this
lasts, from the schedule's support foot and the vertical force under each foot, at the
resolution of the control cycle.
"""

from __future__ import annotations

import itertools
import math

import numpy as np

from naogait.errors import InvalidInput
from naogait.experiments.metrics.checks import samples, time_axis
from naogait.experiments.metrics.config import DEFAULT_METRICS, MetricsConfig

__all__ = ["out_of_step", "resynchronisation_time", "scheduled_steps", "swing_load"]


def swing_load(support: object, foot_force: object) -> np.ndarray:
    """Fraction of the weight on the foot the schedule swings, ``F_swing / (F_l + F_r)`` [-].

    Args:
        support: Scheduled support foot per sample: 0 left, 1 right, -1 none (standing), (n,).
        foot_force: Vertical contact force under the left and right foot [N], (n, 2).

    Returns:
        The swing foot's share of the weight per sample, (n,); 0 where no foot is scheduled
        to swing or neither foot carries any force.

    Raises:
        InvalidInput: Malformed or non-finite arrays, or an unknown support code.
    """
    code = np.asarray(support)
    if code.ndim != 1:
        raise InvalidInput(f"support must be 1-D (one code per sample), got shape {code.shape}")
    force = samples(foot_force, code.size, "foot_force")
    if force.shape != (code.size, 2):
        raise InvalidInput(f"foot_force must be (n, 2) [N], left and right, got {force.shape}")
    if not np.all(np.isin(code, (-1, 0, 1))):
        raise InvalidInput("support codes must be 0 (left), 1 (right) or -1 (none)")
    total = force.sum(axis=1)
    swing = np.where(code == 0, force[:, 1], force[:, 0])
    load = np.divide(swing, total, out=np.zeros(code.size), where=total > 0.0)
    return np.where(code < 0, 0.0, load)


def scheduled_steps(support: object) -> list[tuple[int, int]]:
    """The schedule's complete steps as sample ranges ``[start, stop)``.

    A step is a run of one support foot that begins when the support changes to it from the
    other foot and ends when it changes back; the runs that touch a standing phase (-1) or the
    ends of the log are incomplete and left out.

    Args:
        support: Scheduled support foot per sample: 0 left, 1 right, -1 none, (n,).

    Returns:
        The ``(start, stop)`` index pairs in time order.
    """
    code = np.asarray(support).astype(int)
    change = np.flatnonzero(np.diff(code) != 0) + 1
    steps = []
    for start, stop in itertools.pairwise(change):
        before, this, after = code[start - 1], code[start], code[stop]
        if this >= 0 and before >= 0 and after >= 0:
            steps.append((int(start), int(stop)))
    return steps


def resynchronisation_time(time: object, support: object, foot_force: object,
                           t_disturbance: float,
                           config: MetricsConfig = DEFAULT_METRICS) -> float:  # fmt: skip
    """Time until the weight is off the foot the schedule swings, after a disturbance [s].

    Thesis 6.3.2.1 (Fig. 6.4): without the timing controller the stepping keeps its pace
    after a lateral push, the real sway loses its synchrony with the planned one, and for
    some steps a foot scheduled to swing carries the weight. With the step phase
    ``phi = (i - i_k) / (i_{k+1} - i_k)`` of sample i in each complete scheduled step
    ``[i_k, i_{k+1})`` (:func:`scheduled_steps`; the samples are the control cycles) and
    the swing load ``w`` (:func:`swing_load`), a sample is desynchronised when
    ``phi < phi_end`` and ``w > w_max`` (``config.resync_phase_end``, ``config.resync_load``),
    and

        T_resync = t_{j+1} - t_d,  j the last desynchronised sample at or after t_d,

    0 if there is none, ``inf`` if it lies in the log's last complete step (the log ends
    before the gait is back in step). The resolution is one sample (the control cycle).

    Args:
        time: Time stamps [s], (n,).
        support: Scheduled support foot: 0 left, 1 right, -1 none (standing), (n,).
        foot_force: Vertical force under the left and right foot [N], (n, 2).
        t_disturbance: Start of the disturbance [s].
        config: The load and phase bounds.

    Returns:
        Resynchronisation time [s].

    Raises:
        InvalidInput: Malformed arrays, a non-finite disturbance time, or no complete step
            after the disturbance.
    """
    t = time_axis(time)
    load = swing_load(support, foot_force)
    if load.size != t.size:
        raise InvalidInput(f"support must have {t.size} samples, got {load.size}")
    if not math.isfinite(t_disturbance):
        raise InvalidInput(f"t_disturbance must be finite [s], got {t_disturbance!r}")
    all_steps = scheduled_steps(support)
    mask = _out_of_step(load, all_steps, config)
    steps = [s for s in all_steps if t[s[1]] > t_disturbance]
    if not steps:
        raise InvalidInput(f"the log has no complete scheduled step after t_disturbance "
                           f"{t_disturbance:g} s")  # fmt: skip
    bad = np.flatnonzero(mask & (t >= t_disturbance))
    if bad.size == 0:
        return 0.0
    last = int(bad[-1])
    if last >= steps[-1][0]:
        return math.inf
    return float(t[last + 1] - t_disturbance)


def out_of_step(support: object, foot_force: object,
                config: MetricsConfig = DEFAULT_METRICS) -> np.ndarray:
    """The samples at which the gait is out of step with its schedule (bool, (n,)).

    Early in a complete scheduled step (phase below ``config.resync_phase_end``) the foot
    the schedule swings carries more than ``config.resync_load`` of the weight
    (:func:`resynchronisation_time`).

    Raises:
        InvalidInput: Malformed or non-finite arrays, or an unknown support code.
    """
    return _out_of_step(swing_load(support, foot_force), scheduled_steps(support), config)


def _out_of_step(load: np.ndarray, steps: list[tuple[int, int]],
                 config: MetricsConfig) -> np.ndarray:
    """:func:`out_of_step` from the swing load and the complete steps."""
    mask = np.zeros(load.size, dtype=bool)
    for start, stop in steps:
        phase = np.arange(stop - start) / (stop - start)
        mask[start:stop] = (phase < config.resync_phase_end) & (
            load[start:stop] > config.resync_load)
    return mask
