"""Tunables of the chapter-6 metrics, in one frozen configuration."""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = ["DEFAULT_METRICS", "MetricsConfig"]


@dataclass(frozen=True)
class MetricsConfig:
    """Tunables of the chapter-6 metrics, each with its unit and reason.

    Attributes:
        stability_discard: Start of the walk discarded before the gyro statistics [s]
            (thesis 6.2: the first 5 s of each 35 s record).
        stability_window: Length of the gyro statistics window [s] (thesis 6.2: 30 s).
        rebound_band: Hysteresis band on the tilt rate that separates the release swing from
            the rebound [rad/s]; 0.05 rad/s (about 3 deg/s) lies above the gyro noise of a
            NAO (about 0.01 rad/s) and far below the release peak of any tilt worth testing.
        settling_rate_band: Tilt-rate band that counts as settled [rad/s]; 0.1 rad/s
            (about 6 deg/s) is the rate at which a NAO rocks on gear backlash while standing.
        settling_angle_band: Tilt band around the final tilt that counts as settled [rad];
            1 degree, a quarter of the 4 degree roll backlash of the leg (thesis 3.4.2).
        settling_final_window: End of the log whose mean tilt is the final tilt [s]; one
            second averages out backlash rattle.
        resync_tolerance: Phase error between real and planned lateral CoM oscillation that
            counts as synchronised [rad]; pi/4 is an eighth of a gait cycle (62 ms at the
            thesis' 250 ms steps), half of the 150 ms desynchronisation of thesis Fig. 6.4.
        resync_relative_bandwidth: Half width of the band-pass around the oscillation
            frequency, relative to it [-]; 0.5 keeps the step frequency and rejects the
            double-support harmonic at twice it.
        resync_baseline_window: Window before the disturbance whose mean phase error is the
            undisturbed offset between real and planned CoM [s]; two gait cycles at 2 Hz.
        resync_margin_periods: Oscillation periods excluded before the disturbance (from the
            baseline) and at the end of the log (filter and Hilbert edge effects) [-].
    """

    stability_discard: float = 5.0
    stability_window: float = 30.0
    rebound_band: float = 0.05
    settling_rate_band: float = 0.1
    settling_angle_band: float = math.radians(1.0)
    settling_final_window: float = 1.0
    resync_tolerance: float = math.pi / 4.0
    resync_relative_bandwidth: float = 0.5
    resync_baseline_window: float = 1.0
    resync_margin_periods: float = 1.0


DEFAULT_METRICS = MetricsConfig()
