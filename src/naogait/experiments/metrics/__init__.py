"""Metrics of the experiments of the thesis' chapter 6, as pure functions on numpy arrays.

Every function takes plain arrays (time stamps [s] and signals in SI units) and returns
numbers or small frozen dataclasses, so the metrics can be checked on synthetic logs with
known answers and applied to any log (simulation or real robot).

- Gait stability (thesis 6.2): standard deviation of the raw gyro over a window that starts
  after discarding the first seconds of the walk, :func:`gyro_std`
  (:mod:`~naogait.experiments.metrics.stability`).
- Tilt and release (thesis 6.3.1): reduction of the peak tilt rate from the release swing
  to the first rebound, :func:`rebound_reduction`; settling time, :func:`settling_time` and
  :func:`tilt_settling_time` (:mod:`~naogait.experiments.metrics.rebound`).
- Lateral push while walking on the spot (thesis 6.3.2.1): time until the weight is off the
  foot the schedule swings, :func:`resynchronisation_time`
  (:mod:`~naogait.experiments.metrics.support`).
- Survival counts with a Wilson interval, :func:`survival_rate`, and the largest stable
  value of a grid (step size, speed), :func:`largest_stable`
  (:mod:`~naogait.experiments.metrics.survival`); the largest survived value of a
  disturbance by bisection, :class:`Bisection` and :func:`bisect_threshold`
  (:mod:`~naogait.experiments.metrics.bisection`).
- Their tunables: :class:`MetricsConfig` (:mod:`~naogait.experiments.metrics.config`); the
  input checks they share: :mod:`~naogait.experiments.metrics.checks`.
"""

from naogait.experiments.metrics.bisection import Bisection, Threshold, bisect_threshold
from naogait.experiments.metrics.config import DEFAULT_METRICS, MetricsConfig
from naogait.experiments.metrics.rebound import (
    Rebound,
    rebound_reduction,
    settling_time,
    tilt_settling_time,
)
from naogait.experiments.metrics.stability import gyro_std, window_std
from naogait.experiments.metrics.support import (
    out_of_step,
    resynchronisation_time,
    scheduled_steps,
    swing_load,
)
from naogait.experiments.metrics.survival import (
    Survival,
    largest_stable,
    survival_rate,
    survives_over_seeds,
)

__all__ = [
    "DEFAULT_METRICS",
    "Bisection",
    "MetricsConfig",
    "Rebound",
    "Survival",
    "Threshold",
    "bisect_threshold",
    "gyro_std",
    "largest_stable",
    "out_of_step",
    "rebound_reduction",
    "resynchronisation_time",
    "scheduled_steps",
    "settling_time",
    "survival_rate",
    "survives_over_seeds",
    "swing_load",
    "tilt_settling_time",
    "window_std",
]
