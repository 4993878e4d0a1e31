"""Run the identification: every measurement on a set of seeds, reduced to the targets.

:func:`identify` measures one reality gap; :func:`ablation_gaps` and :func:`numerics_configs`
give the variants of the ablation (each gap component removed, and each alone) and of the
numerics check (half the physics step, another integrator); :func:`format_table` prints the
targets next to the thesis' values.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from typing import Any

import numpy as np

from naogait.experiments.identification import measure
from naogait.experiments.identification.targets import (
    DEFAULT_IDENTIFICATION,
    TARGETS,
    IdentificationConfig,
    Target,
)

__all__ = ["OPEN_LOOP_KINDS", "TargetResult", "ablation_gaps", "format_table", "identify",
           "measure_all", "numerics_configs", "summarise"]  # fmt: skip


@dataclass(frozen=True)
class TargetResult:
    """One target measured on the simulated robot.

    Attributes:
        target: The thesis' target.
        measured: The simulated robot's value (NaN: not measurable, e.g. every trial fell).
        met: Whether it meets the target.
        detail: The numbers behind it.
    """

    target: Target
    measured: float
    met: bool
    detail: str = ""


#: Measurement kinds of the open-loop walking and standing targets (the ablation's subset).
OPEN_LOOP_KINDS = ("walk", "still")


def _jobs(seeds: Sequence[int], config: IdentificationConfig,
          kinds: Sequence[str] | None = None) -> list[tuple]:  # fmt: skip
    jobs: list[tuple] = []
    for seed in seeds:
        jobs += [("lag_unloaded", seed, ()), ("lag_loaded", seed, ()), ("play_pitch", seed, ()),
                 ("play_roll", seed, ()), ("imu", seed, ()), ("still", seed, ())]
        jobs += [("walk", seed, ("forward", s)) for s in config.step_sizes_forward]
        jobs += [("walk", seed, ("sideways", s)) for s in config.step_sizes_sideways]
        jobs += [("tilt", seed, (a,)) for a in config.tilts_deg]
    if kinds is not None:
        jobs = [j for j in jobs if j[0] in kinds]
    return jobs


def _run_job(args: tuple) -> tuple:
    kind, seed, params, gap, config = args
    m = measure
    runs: dict[str, Callable[[], Any]] = {
        "lag_unloaded": lambda: m.lag(gap, seed, "HeadYaw", config.lag_amplitude_unloaded,
                                      config),
        "lag_loaded": lambda: m.lag(gap, seed, "LKneePitch", config.lag_amplitude_loaded,
                                    config),
        "play_pitch": lambda: m.play(gap, seed, "pitch", config),
        "play_roll": lambda: m.play(gap, seed, "roll", config),
        "imu": lambda: m.imu(gap, seed, config),
        "still": lambda: m.standing_still(gap, seed, config),
        "walk": lambda: m.open_loop_walk(gap, seed, *params, config=config),
        "tilt": lambda: m.tilt_release(gap, seed, *params, config=config),
    }  # fmt: skip
    return kind, seed, params, runs[kind]()


def measure_all(gap: Any, seeds: Sequence[int], jobs: int = 2,
                config: IdentificationConfig = DEFAULT_IDENTIFICATION,
                kinds: Sequence[str] | None = None, progress: bool = False,
                label: str = "identify") -> list[tuple]:  # fmt: skip
    """Every measurement (of ``kinds``, default all) on ``gap`` for ``seeds``.

    Returns:
        ``(kind, seed, params, value)`` per measurement, in submission order.
    """
    work = [(*job, gap, config) for job in _jobs(seeds, config, kinds)]
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(work), unit="run", desc=label, leave=False)
    raw = []
    if jobs <= 1:
        results = map(_run_job, work)
        for item in results:
            raw.append(item)
            if bar is not None:
                bar.update(1)
    else:
        with ProcessPoolExecutor(jobs) as pool:
            for item in pool.map(_run_job, work):
                raw.append(item)
                if bar is not None:
                    bar.update(1)
    if bar is not None:
        bar.close()
    return raw


def _median(values: Sequence[float]) -> float:
    finite = [v for v in values if math.isfinite(v)]
    return float(np.median(finite)) if finite else math.nan


def _spread(values: Sequence[float]) -> str:
    finite = [v for v in values if math.isfinite(v)]
    if not finite:
        return "no value"
    return f"median of {len(finite)}, {min(finite):.3g} to {max(finite):.3g}"


def _largest_stable(falls: dict[float, list[bool]], allowed: float) -> float:
    """Largest step size of the stable range from the smallest [mm] (NaN: none is stable).

    A step size is stable when at most ``allowed`` of its trials fell.
    """
    best = math.nan
    for step in sorted(falls):
        if np.mean(falls[step]) > allowed + 1e-12:
            break
        best = 1000.0 * step
    return best


def summarise(raw: list[tuple],
              config: IdentificationConfig = DEFAULT_IDENTIFICATION) -> list[TargetResult]:
    """The targets from the raw measurements of :func:`measure_all` (missing ones: NaN)."""
    by_kind: dict[str, list] = {}
    for kind, _seed, params, value in raw:
        by_kind.setdefault(kind, []).append((params, value))
    found: dict[str, tuple[float, str]] = {}
    for key in ("lag_unloaded", "lag_loaded", "play_pitch", "play_roll"):
        values = [v for _, v in by_kind.get(key, [])]
        found[key] = (_median(values), _spread(values))
    imus = [v for _, v in by_kind.get("imu", [])]
    if imus:
        quanta = [v["accel_quantum"] for v in imus]
        found["accel_quantum"] = (_median(quanta), _spread(quanta))
        for key in ("accel_gain", "gyro_gain"):
            errors = [v[key] for v in imus if math.isfinite(v[key])]
            found[key] = (max(errors, default=math.nan), f"largest of {len(errors)}")
    still = [v for _, v in by_kind.get("still", [])]
    if still:
        found["standing_still"] = (max(still), f"largest of {len(still)}")
    walks = by_kind.get("walk", [])
    for direction, key, top_key, top in (("forward", "stable_forward", "falls_forward_30", 0.03),
                                         ("sideways", "stable_sideways", "falls_sideways_20",
                                          0.02)):  # fmt: skip
        falls: dict[float, list[bool]] = {}
        for params, v in walks:
            if params[0] == direction:
                falls.setdefault(params[1], []).append(bool(v["fell"]))
        if not falls:
            continue
        text = ", ".join(f"{1000 * s:.0f} mm: {sum(f)}/{len(f)} fell"
                         for s, f in sorted(falls.items()))  # fmt: skip
        found[key] = (_largest_stable(falls, config.stable_fall_fraction), text)
        if top in falls:
            found[top_key] = (100.0 * float(np.mean(falls[top])), text)
    tilts = [v for _, v in by_kind.get("tilt", [])]
    if tilts:
        upright = [v for v in tilts if not v["fell"]]
        fell = f"{len(tilts) - len(upright)}/{len(tilts)} fell"
        rebounds = [v["rebound"] for v in upright]
        settling = [v["settling"] for v in upright]
        found["rebound"] = (_median(rebounds), f"{_spread(rebounds)}; {fell}")
        found["oscillation"] = (_median(settling), f"{_spread(settling)}; {fell}")
    out = []
    for target in TARGETS:
        value, detail = found.get(target.key, (math.nan, "not measured"))
        out.append(TargetResult(target, value, target.met(value), detail))
    return out


def identify(gap: Any, seeds: Sequence[int], jobs: int = 2,
             config: IdentificationConfig = DEFAULT_IDENTIFICATION, progress: bool = False,
             kinds: Sequence[str] | None = None) -> list[TargetResult]:  # fmt: skip
    """Measure ``gap`` on ``seeds`` and reduce to the targets (:data:`TARGETS`)."""
    raw = measure_all(gap, seeds, jobs, config, kinds, progress)
    return summarise(raw, config)


def ablation_gaps(base: Any, ideal: Any) -> dict[str, Any]:
    """The ablation's reality gaps: each component of ``base`` removed, and each alone.

    Components: lag (transport delays), play (gear backlash), servo (gain, damping, armature,
    friction, torque limit and where the loop closes: softness), model error, contact (sole
    shape and rubber) and sensors (IMU and FSR errors: the open loop reads none, so they show
    what the ablation's noise floor is). "Removed" takes the component from ``ideal``;
    "alone" is ``ideal`` with the component of ``base``.
    """
    components = ("lag", "backlash", "servo", "model_error", "contact")
    names = {"lag": "lag", "backlash": "play", "servo": "servo", "model_error": "model error",
             "contact": "contact"}
    out = {"all": base}
    for c in components:
        out[f"without {names[c]}"] = dataclasses.replace(base, **{c: getattr(ideal, c)})
    for c in components:
        out[f"{names[c]} alone"] = dataclasses.replace(ideal, **{c: getattr(base, c)})
    out["none (ideal)"] = ideal
    return out


def numerics_configs(config: IdentificationConfig = DEFAULT_IDENTIFICATION
                     ) -> dict[str, IdentificationConfig]:  # fmt: skip
    """The numerics check: the default step and integrator, half the step, RK4."""
    from naogait.sim.builder import SceneConfig

    base = config.scene or SceneConfig()
    return {
        "default": config,
        "half step": dataclasses.replace(config, scene=dataclasses.replace(
            base, max_timestep=0.5 * base.max_timestep)),
        "RK4": dataclasses.replace(config, scene=dataclasses.replace(base, integrator="rk4")),
    }  # fmt: skip


def format_table(results: Sequence[TargetResult]) -> str:
    """Markdown table: target, the thesis' value, the simulated value, met, detail."""
    rows = ["| target | thesis | simulation | met | detail |", "|---|---|---|---|---|"]
    for r in results:
        t = r.target
        value = "n/a" if not math.isfinite(r.measured) else f"{r.measured:.3g} {t.unit}"
        rows.append(f"| {t.quantity} ({t.source}) | {t.bound()} | {value} | "
                    f"{'yes' if r.met else '**no**'} | {r.detail} |")
    return "\n".join(rows)
