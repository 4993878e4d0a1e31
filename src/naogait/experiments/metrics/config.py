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
        resync_load: Share of the weight on the foot the schedule swings above which the
            gait counts as out of step [-]; a quarter of the weight. Walking undisturbed on
            the spot (training seeds 0 and 1) that foot carries under 2 % until it lands.
        resync_phase_end: Step phase up to which the swing load is checked [-]; 0.6. The
            swing foot takes weight from phase 0.7 on, when it lands before the scheduled
            exchange (8-30 % at 0.72, 76-100 % after, undisturbed on the same seeds).
    """

    stability_discard: float = 5.0
    stability_window: float = 30.0
    rebound_band: float = 0.05
    settling_rate_band: float = 0.1
    settling_angle_band: float = math.radians(1.0)
    settling_final_window: float = 1.0
    resync_load: float = 0.25
    resync_phase_end: float = 0.6

DEFAULT_METRICS = MetricsConfig()
