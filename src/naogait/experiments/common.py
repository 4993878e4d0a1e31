"""Helpers shared by the experiment sections: direction names, number formats, record helpers."""

from __future__ import annotations

import math
from collections import defaultdict
from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np

from naogait.experiments.spec import TrialRecord, TrialSpec

#: Push direction names [rad -> text]: the direction the push moves the robot.
_DIRECTION_NAMES = {0: "forward", 45: "forward-left", 90: "left", 135: "backward-left",
                    180: "backward", 225: "backward-right", 270: "right",
                    315: "forward-right"}  # fmt: skip


def direction_name(angle: float) -> str:
    """Name of a push direction [rad] (0 forward, pi/2 left), by where it moves the robot."""
    deg = round(math.degrees(angle)) % 360
    return _DIRECTION_NAMES.get(deg, f"{deg} deg")


def mean_finite(values: Iterable[float]) -> float:
    """Mean of the finite values (NaN if there are none)."""
    vals = [v for v in values if v is not None and math.isfinite(v)]
    return float(np.mean(vals)) if vals else float("nan")


def median_finite(values: Iterable[float]) -> float:
    """Median of the values that are not NaN (infinity counts); NaN if none."""
    vals = [v for v in values if v is not None and not math.isnan(v)]
    return float(np.median(vals)) if vals else float("nan")


def fmt_num(value: float | None, digits: int = 2, unit: str = "") -> str:
    """A number as text with ``digits`` decimals and a unit; n/a for None/NaN."""
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "n/a"
    if math.isinf(value):
        return "not reached"
    return f"{value:.{digits}f}{(' ' + unit) if unit else ''}"


def trial_errors(records: Sequence[TrialRecord]) -> list[str]:
    """One line per trial that raised: ``label: first line of the error``."""
    return [f"{r.spec.label}: {r.error.splitlines()[0]}" for r in records if not r.ok]


def account_trials(section: Any, records: Sequence[TrialRecord]) -> None:
    """Set a section result's ``trials``, ``errors`` and ``realised`` from its records."""
    section.trials = len(records)
    section.errors = trial_errors(records)
    section.realised = realised(records)


def realised(records: Sequence[TrialRecord]) -> dict[str, dict[str, Any]]:
    """Engine switches each configuration's trials set, and how often the loop was closed.

    Both come from the trials' own results: ``{"switches": {...}, "closed_loop_fraction":
    mean over trials or None}`` per configuration.
    """
    out: dict[str, dict[str, Any]] = {}
    closed: dict[str, list[float]] = defaultdict(list)
    for r in records:
        if r.ok and "closed_loop_fraction" in r.result:
            closed[r.spec.controller].append(float(r.result["closed_loop_fraction"]))
    for r in records:
        applied = r.result.get("controller") if r.ok else None
        if r.spec.controller in out or not isinstance(applied, dict):
            continue
        fractions = closed[r.spec.controller]
        out[r.spec.controller] = {
            "switches": dict(applied),
            "closed_loop_fraction": float(np.mean(fractions)) if fractions else None,
        }
    return out


def fell(record: TrialRecord) -> bool:
    """Whether a trial fell (a trial without the flag counts as fallen)."""
    return bool(record.result.get("fell", True))


def collect_videos(records: Sequence[TrialRecord],
                   names: dict[TrialSpec, str]) -> dict[str, bytes]:  # fmt: skip
    """MP4 bytes of the trials chosen for a video, by file name."""
    out = {}
    for r in records:
        data = r.result.get("video_mp4") if r.ok else None
        if data and r.spec in names:
            out[names[r.spec]] = bytes(data)
    return out

