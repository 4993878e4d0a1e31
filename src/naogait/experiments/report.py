"""The reproduction report: ``report.md``, PNG figures, ``metrics.json`` and MP4 videos.

:func:`write_report` turns a list of :class:`~naogait.experiments.results.SectionResult`
into a directory::

    DIR/report.md          one section per experiment, numbered as in the thesis
    DIR/metrics.json       every number of the report (NaN and infinity as null)
    DIR/figures/*.png      figures mirroring thesis Figs. 6.1-6.7, the map and the speeds
    DIR/videos/*.mp4       one trial per key scenario

Every verdict in the report comes from a :class:`~naogait.experiments.results.Comparison`,
whose rule is printed next to it; the text around it only restates those verdicts.
"""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from naogait.experiments.results import (
    AGREES,
    DIFFERS,
    UNDETERMINED,
    SectionResult,
    Table,
    count_verdicts,
)
from naogait.experiments.spec import CONTROLLER_NAMES
from naogait.physics import GRAVITY

__all__ = ["jsonable", "write_report"]

_COLOURS = {"open_loop": "tab:red", "am": "tab:blue", "am_timing": "tab:green"}
#: Sampling rate of the thesis' film strips (Figs. 6.3 and 6.7) [Hz].
FILMSTRIP_RATE = 12.0
#: Frames in a film strip [-].
FILMSTRIP_FRAMES = 12


# --------------------------------------------------------------------------------------------
# JSON


def jsonable(value: Any) -> Any:
    """``value`` as plain JSON: numpy to Python, NaN and infinity to None, tuples to lists."""
    if isinstance(value, Mapping):
        return {str(k): jsonable(v) for k, v in value.items()}
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return jsonable(dataclasses.asdict(value))
    if isinstance(value, list | tuple):
        return [jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return jsonable(value.tolist())
    if isinstance(value, bytes):
        return f"<{len(value)} bytes>"
    if isinstance(value, np.bool_ | bool):
        return bool(value)
    if isinstance(value, np.integer | int):
        return int(value)
    if isinstance(value, np.floating | float):
        v = float(value)
        return v if math.isfinite(v) else None
    return value


# --------------------------------------------------------------------------------------------
# figures


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig: Any, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    _plt().close(fig)
    return path


def _fig6_1(data: Mapping[str, Any], path: Path) -> Path:
    plt = _plt()
    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    for ax, (direction, label) in zip(axes, (("forward", "(a) forward walking"),
                                             ("sideways", "(b) sideways walking")),
                                      strict=True):  # fmt: skip
        for controller, curve in data["curves"][direction].items():
            step = 1000.0 * np.asarray(curve["step"])
            std = np.degrees(np.asarray(curve["std"], dtype=float))
            ax.plot(step, std, "o-", color=_COLOURS[controller],
                    label=CONTROLLER_NAMES[controller])  # fmt: skip
            for s, v, n in zip(step, std, curve["falls"], strict=True):
                if n and math.isfinite(v):
                    ax.plot(s, v, "x", color="k", ms=9)
                    ax.annotate(f"{n} fell", (s, v), textcoords="offset points", xytext=(4, 4),
                                fontsize=7)  # fmt: skip
        ax.set_title(label)
        ax.set_xlabel("step size [mm]")
        ax.set_ylabel("gyro standard deviation [deg/s]")
        ax.grid(alpha=0.3)
        ax.legend()
    return _save(fig, path)


def _fig6_2(data: Mapping[str, Any], path: Path) -> Path:
    plt = _plt()
    traces = data["traces"]
    fig, axes = plt.subplots(max(1, len(traces)), 1, figsize=(8, 2.8 * max(1, len(traces))),
                             sharex=True, squeeze=False)  # fmt: skip
    for ax, (controller, s) in zip(axes[:, 0], traces.items(), strict=False):
        t = np.asarray(s["t"])
        ax.plot(t, np.degrees(s["rate"]), color=_COLOURS[controller], label="roll rate [deg/s]")
        ax.set_ylabel("roll rate [deg/s]")
        twin = ax.twinx()
        twin.plot(t, np.degrees(s["tilt"]), color="0.4", ls="--", label="roll [deg]")
        twin.set_ylabel("roll [deg]")
        ax.set_title(f"{CONTROLLER_NAMES[controller]}: released from {data['tilt_deg']:g} deg")
        ax.axhline(0.0, color="k", lw=0.5)
        ax.grid(alpha=0.3)
    axes[-1, 0].set_xlabel("time after release [s]")
    return _save(fig, path)


def _fig6_4(data: Mapping[str, Any], path: Path) -> Path:
    plt = _plt()
    rows = [c for c in ("am", "am_timing", "open_loop") if c in data["traces"]]
    fig, axes = plt.subplots(max(1, len(rows)), 1, figsize=(8, 2.6 * max(1, len(rows))),
                             sharex=True, squeeze=False)  # fmt: skip
    for ax, controller in zip(axes[:, 0], rows, strict=False):
        s = data["traces"][controller]
        t = np.asarray(s["t"]) - data["push_time"]
        ax.plot(t, 1000.0 * np.asarray(s["com_plan_y"]), color="0.3", label="planned (MPC)")
        ax.plot(t, 1000.0 * np.asarray(s["com_real_y"]), color=_COLOURS[controller],
                label="real")  # fmt: skip
        ax.axvline(0.0, color="k", ls=":", lw=1)
        ax.set_title(f"{CONTROLLER_NAMES[controller]}: lateral push {data['impulse']:g} N s at "
                     "t = 0")
        ax.set_ylabel("lateral CoM [mm]")
        ax.set_xlim(-1.5, min(4.0, float(t[-1])))
        ax.grid(alpha=0.3)
        ax.legend(loc="upper right", fontsize=8)
    axes[-1, 0].set_xlabel("time after push [s]")
    return _save(fig, path)


def _fig6_4b(data: Mapping[str, Any], path: Path) -> Path:
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6, 3.6))
    for controller, curve in data["curves"].items():
        ax.plot(curve["impulse"], curve["rate"], "o-", color=_COLOURS[controller],
                label=CONTROLLER_NAMES[controller])  # fmt: skip
    ax.set_xlabel("lateral impulse [N s] (0.1 s pulse)")
    ax.set_ylabel("survival rate [-]")
    ax.set_ylim(-0.05, 1.05)
    ax.grid(alpha=0.3)
    ax.legend()
    ax.set_title("Survival against lateral pushes while walking on the spot")
    return _save(fig, path)


def _fig6_5(data: Mapping[str, Any], path: Path) -> Path:
    """Layout of the pendulum experiment, drawn to scale from its parameters."""
    plt = _plt()
    cord, impact, mass, g = 4.0, 0.29, 0.45, GRAVITY
    h = data["energy"] / (mass * g)
    angle = math.acos(1.0 - h / cord)
    pivot = (0.0, impact + cord)
    ball = (-cord * math.sin(angle), pivot[1] - cord * math.cos(angle))
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.plot([pivot[0], ball[0]], [pivot[1], ball[1]], color="0.5", lw=1)
    ax.plot([pivot[0], 0.0], [pivot[1], impact], color="0.8", lw=1, ls="--")
    ax.add_patch(plt.Circle(ball, 0.1, color="tab:orange"))
    ax.add_patch(plt.Circle((-0.1, impact), 0.1, color="tab:orange", alpha=0.3))
    ax.add_patch(plt.Rectangle((0.0, 0.0), 0.1, 0.57, color="0.6"))
    ax.annotate(f"released {1000 * h:.0f} mm above the impact point ({data['energy']:g} J)",
                (ball[0], ball[1]), xytext=(ball[0] - 0.1, ball[1] + 0.35), fontsize=8,
                arrowprops={"arrowstyle": "->"})  # fmt: skip
    ax.annotate("impact 290 mm above the ground, on the back", (0.0, impact),
                xytext=(0.2, impact + 0.25), fontsize=8, arrowprops={"arrowstyle": "->"})
    ax.set_xlim(-1.9, 1.2)
    ax.set_ylim(-0.05, 1.3)
    ax.set_aspect("equal")
    ax.set_xlabel("[m] (cords 4 m long, pivot above the frame)")
    ax.set_title("Pendulum ball: 450 g, 200 mm, 4 m cords")
    return _save(fig, path)


def _ball_traces(data: Mapping[str, Any], path: Path, title: str) -> Path:
    plt = _plt()
    controllers = [c for c, rows in data["traces"].items() if rows]
    fig, axes = plt.subplots(1, max(1, len(controllers)), figsize=(4.2 * max(1, len(controllers)),
                                                                   3.4),
                             sharey=True, squeeze=False)  # fmt: skip
    for ax, controller in zip(axes[0], controllers, strict=False):
        rows = data["traces"][controller]
        fell = sum(1 for _, f, _ in rows if f)
        for _, f, s in rows:
            t = np.asarray(s["t"])
            colour = "tab:red" if f else _COLOURS[controller]
            ax.plot(t, np.degrees(s["pitch"]), color=colour, lw=0.9, alpha=0.8)
            est = np.asarray(s.get("pitch_est", []), dtype=float)
            if est.size == t.size and np.any(np.isfinite(est)):
                ax.plot(t, np.degrees(est), color=colour, lw=0.6, ls="--", alpha=0.6)
        ax.set_title(f"{CONTROLLER_NAMES[controller]}: {len(rows) - fell}/{len(rows)} recovered")
        ax.set_xlabel("time after the impact [s]")
        ax.set_ylim(-45, 45)
        ax.grid(alpha=0.3)
    axes[0, 0].set_ylabel("torso pitch change [deg]")
    fig.suptitle(title + " (red: fell; solid: true torso pitch, dashed: the engine's estimate "
                 "of the sole pitch)", fontsize=9)
    return _save(fig, path)


def _fig6_6(data: Mapping[str, Any], path: Path) -> Path:
    return _ball_traces(data, path, "Ball in the back while walking on the spot")


def _fig6_7(data: Mapping[str, Any], path: Path) -> Path:
    return _ball_traces(data, path, "Ball from behind while walking forward")


def _map(data: Mapping[str, Any], path: Path) -> Path:
    plt = _plt()
    modes = list(data["values"])
    fig, axes = plt.subplots(1, max(1, len(modes)), figsize=(4.4 * max(1, len(modes)), 4.4),
                             subplot_kw={"projection": "polar"}, squeeze=False)  # fmt: skip
    angles = list(data["directions"])
    for ax, mode in zip(axes[0], modes, strict=False):
        for controller, vals in data["values"][mode].items():
            a = [*angles, angles[0]]
            v = [*vals, vals[0]]
            ax.plot(a, v, "o-", color=_COLOURS[controller], label=CONTROLLER_NAMES[controller])
        ax.set_theta_zero_location("N")
        ax.set_title(mode.replace("_", " "), pad=14)
    axes[0, 0].legend(loc="lower left", bbox_to_anchor=(-0.2, -0.2), fontsize=8)
    fig.suptitle("Largest survived impulse [N s] by the direction the push moves the robot\n"
                 "(up = forward, left = to the robot's left)", fontsize=9)
    return _save(fig, path)


def _speeds(data: Mapping[str, Any], path: Path) -> Path:
    plt = _plt()
    axes_names = list(data["values"])
    fig, axes = plt.subplots(1, len(axes_names), figsize=(3.4 * len(axes_names), 3.4),
                             squeeze=False)  # fmt: skip
    for ax, motion in zip(axes[0], axes_names, strict=True):
        vals = data["values"][motion]
        names = list(vals)
        heights = [0.0 if vals[c] is None else vals[c] for c in names]
        ax.bar([CONTROLLER_NAMES[c] for c in names], heights, color=[_COLOURS[c] for c in names])
        ax.set_title(motion)
        ax.set_ylabel("rad/s" if motion == "turn" else "m/s")
        ax.tick_params(axis="x", labelsize=8)
    fig.suptitle("Fastest speed without a fall")
    return _save(fig, path)


def _filmstrip(data: Mapping[str, Any], path: Path, videos: Path, title: str) -> Path | None:
    """Frames at 12 Hz from a trial's video, from just before the event (thesis 6.3.2.1)."""
    import imageio.v3 as iio

    video = videos / data["video"]
    if not video.exists():
        return None
    meta = iio.immeta(video)
    fps = float(meta.get("fps", 30.0))
    start = max(0.0, data["event"] - 0.1)
    wanted = {round((start + k / FILMSTRIP_RATE) * fps) for k in range(FILMSTRIP_FRAMES)}
    frames = []
    for i, frame in enumerate(iio.imiter(video)):
        if i in wanted:
            frames.append(frame)
        if len(frames) == len(wanted):
            break
    if not frames:
        return None
    plt = _plt()
    cols = 4
    rows = math.ceil(len(frames) / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(3 * cols, 2.4 * rows), squeeze=False)
    for k, ax in enumerate(axes.flat):
        ax.axis("off")
        if k < len(frames):
            ax.imshow(frames[k])
            ax.set_title(f"t = {start + k / FILMSTRIP_RATE - data['event']:+.2f} s", fontsize=8)
    fig.suptitle(f"{title} (frames at {FILMSTRIP_RATE:g} Hz)")
    return _save(fig, path)


#: Figure writers by figure key, with the thesis figure they mirror.
_FIGURES: dict[str, tuple[str, Callable[[Mapping[str, Any], Path], Path]]] = {
    "fig6_1": ("Fig. 6.1: gait stability", _fig6_1),
    "fig6_2": ("Fig. 6.2: tilt and release of the still robot", _fig6_2),
    "fig6_4": ("Fig. 6.4: real and planned lateral CoM after a push", _fig6_4),
    "fig6_4b": ("Survival against lateral impulse (beyond Fig. 6.4)", _fig6_4b),
    "fig6_5": ("Fig. 6.5: the pendulum experiment's layout", _fig6_5),
    "fig6_6": ("Fig. 6.6: sole pitch through the ball impacts", _fig6_6),
    "fig6_7": ("Fig. 6.7: the ball while walking forward (sole pitch)", _fig6_7),
    "map": ("Push-recovery map", _map),
    "speeds": ("Fastest speeds", _speeds),
}
_FILMSTRIPS = {
    "fig6_3": "Fig. 6.3: lateral disturbance rejection",
    "fig6_7_frames": "Fig. 6.7: sagittal disturbance during forward walking",
}


# --------------------------------------------------------------------------------------------
# Markdown


def _md_table(table: Table) -> list[str]:
    lines = [f"*{table.title}*", "", "| " + " | ".join(table.columns) + " |",
             "|" + "|".join("---" for _ in table.columns) + "|"]  # fmt: skip
    lines += ["| " + " | ".join(str(c) for c in row) + " |" for row in table.rows]
    return [*lines, ""]


_VERDICT_MARK = {AGREES: "agrees", DIFFERS: "**differs**", UNDETERMINED: "undetermined"}


def _section_md(section: SectionResult, figures: Sequence[tuple[str, str]],
                videos: Sequence[str]) -> list[str]:  # fmt: skip
    number = section.key if section.key[0].isdigit() else ""
    lines = [f"## {number + ' ' if number else ''}{section.title}", "", section.summary, ""]
    lines.append(f"Seeds: {', '.join(str(s) for s in section.seeds) or '-'}; "
                 f"trials run: {section.trials}.")
    lines.append("")
    lines.append("Configuration: " + "; ".join(
        f"{k} = {_plain(v)}" for k, v in section.configuration.items()) + ".")
    lines.append("")
    for table in section.tables:
        lines += _md_table(table)
    if section.comparisons:
        lines += ["*Against the thesis*", "",
                  "| claim | thesis | simulation | rule | verdict |", "|---|---|---|---|---|"]
        for c in section.comparisons:
            lines.append(f"| {c.claim} | {c.thesis} | {c.simulated} | {c.rule} | "
                         f"{_VERDICT_MARK[c.verdict]} |")
        lines.append("")
        agree = [c for c in section.comparisons if c.verdict == AGREES]
        differ = [c for c in section.comparisons if c.verdict == DIFFERS]
        unknown = [c for c in section.comparisons if c.verdict == UNDETERMINED]
        if agree:
            lines.append("The simulation agrees with the thesis on: "
                         + "; ".join(c.claim for c in agree) + ".")
            lines.append("")
        if differ:
            lines.append("It differs on:")
            lines.append("")
            for c in differ:
                how = {"higher": "higher than the thesis", "lower": "lower than the thesis",
                       "opposite": "the effect is absent or reversed"}.get(c.direction or "", "")
                lines.append(f"- {c.claim}: simulation {c.simulated}, thesis {c.thesis} ({how}). "
                             f"Possible reason: {c.reason or 'not known.'}")
            lines.append("")
        if unknown:
            lines.append("Not determined (no data, for example every trial fell or errored): "
                         + "; ".join(c.claim for c in unknown) + ".")
            lines.append("")
    for caption, name in figures:
        lines += [f"![{caption}](figures/{name})", "", f"*{caption}*", ""]
    for note in section.notes:
        lines += [note, ""]
    for name in videos:
        lines.append(f"Video: [videos/{name}](videos/{name})")
        lines.append("")
    if section.errors:
        lines.append(f"{len(section.errors)} trial(s) raised an error:")
        lines.append("")
        lines += [f"- `{e}`" for e in section.errors[:20]]
        lines.append("")
    return lines


def _plain(value: Any) -> str:
    if isinstance(value, float):
        return f"{value:g}"
    if isinstance(value, list | tuple):
        return "[" + ", ".join(_plain(v) for v in value) + "]"
    if isinstance(value, Mapping):
        return "{" + ", ".join(f"{k}: {_plain(v)}" for k, v in value.items()) + "}"
    return str(value)


#: Below this mean fraction of closed-loop cycles a feedback configuration is flagged [-]: its
#: trials then mostly ran open loop (calibrating, sensors lost), whatever its switches say.
CLOSED_LOOP_WARNING = 0.5


def _controllers_md(sections: Sequence[SectionResult]) -> list[str]:
    """What each controller configuration really was, from the trials' own records."""
    realised: dict[str, dict[str, Any]] = {}
    fractions: dict[str, list[float]] = {}
    for s in sections:
        for name, info in s.realised.items():
            realised.setdefault(name, info)
            if info.get("closed_loop_fraction") is not None:
                fractions.setdefault(name, []).append(info["closed_loop_fraction"])
    if not realised:
        return []
    lines = ["Controller configurations as the trials set them:", ""]
    warnings = []
    for name, info in realised.items():
        switches = ", ".join(f"{k}={v}" for k, v in info["switches"].items()) or "no switches"
        text = f"- {CONTROLLER_NAMES.get(name, name)}: {switches}"
        if name in fractions:
            closed = float(np.mean(fractions[name]))
            text += f"; balance loop closed in {100 * closed:.0f} % of the cycles"
            if name != "open_loop" and closed < CLOSED_LOOP_WARNING:
                warnings.append(f"{CONTROLLER_NAMES.get(name, name)} ran closed loop in only "
                                f"{100 * closed:.0f} % of the cycles")
        lines.append(text)
    lines.append("")
    if warnings:
        lines.append("**Caution: " + "; ".join(warnings) + ". Those configurations' results "
                     "show the engine as it ran, not the controllers they are named after.**")
        lines.append("")
    return lines


def write_report(out: str | Path, sections: Sequence[SectionResult],
                 run_info: Mapping[str, Any]) -> Path:  # fmt: skip
    """Write ``report.md``, ``metrics.json``, the figures and the videos into ``out``.

    Args:
        out: Output directory (created if needed).
        sections: Section results in report order.
        run_info: Facts of the run printed in the header and stored in ``metrics.json``
            (plan name, wall time [s], jobs or cluster, versions, simulator preset, ...).

    Returns:
        Path of ``report.md``.
    """
    out = Path(out)
    fig_dir, video_dir = out / "figures", out / "videos"
    fig_dir.mkdir(parents=True, exist_ok=True)
    written_figures: dict[str, list[tuple[str, str]]] = {}
    written_videos: dict[str, list[str]] = {}
    for section in sections:
        names = []
        for name, data in section.videos.items():
            video_dir.mkdir(parents=True, exist_ok=True)
            (video_dir / name).write_bytes(data)
            names.append(name)
        written_videos[section.key] = names
        figs: list[tuple[str, str]] = []
        missing: list[str] = []
        for key, data in section.figures.items():
            if key in _FIGURES:
                caption, plot = _FIGURES[key]
                plot(data, fig_dir / f"{key}.png")
                figs.append((caption, f"{key}.png"))
            elif key in _FILMSTRIPS:
                made = _filmstrip(data, fig_dir / f"{key}.png", video_dir, _FILMSTRIPS[key])
                if made is not None:
                    figs.append((_FILMSTRIPS[key], f"{key}.png"))
                else:
                    missing.append(f"{_FILMSTRIPS[key]}: not drawn, the filmed trial "
                                   f"ended (fell) before the event at {data['event']:g} s.")
        written_figures[section.key] = sorted(figs, key=lambda f: f[1])
        section.notes.extend(missing)
    totals = count_verdicts([c for s in sections for c in s.comparisons])
    lines = ["# naogait: the thesis' chapter 6 reproduced in simulation", ""]
    lines.append("Every experiment of chapter 6 of J. J. Alcaraz-Jiménez's thesis (2014) run in "
                 "the MuJoCo simulation of naogait, next to the thesis' own results, then a "
                 "push-recovery map and the fastest speeds. Verdicts are computed from the "
                 "numbers by the rule printed beside each; nothing was tuned to match.")
    lines.append("")
    lines += [f"- {k}: {_plain(v)}" for k, v in run_info.items()]
    lines.append("")
    lines += _controllers_md(sections)
    lines += ["| section | trials | agrees | differs | undetermined | errors | CPU time [s] |",
              "|---|---|---|---|---|---|---|"]
    for s in sections:
        v = count_verdicts(s.comparisons)
        lines.append(f"| {s.key} {s.title} | {s.trials} | {v[AGREES]} | {v[DIFFERS]} | "
                     f"{v[UNDETERMINED]} | {len(s.errors)} | {s.cpu_time:.0f} |")
    lines.append(f"| all | {sum(s.trials for s in sections)} | {totals[AGREES]} | "
                 f"{totals[DIFFERS]} | {totals[UNDETERMINED]} | "
                 f"{sum(len(s.errors) for s in sections)} | "
                 f"{sum(s.cpu_time for s in sections):.0f} |")
    lines.append("")
    for s in sections:
        lines += _section_md(s, written_figures[s.key], written_videos[s.key])
    report = out / "report.md"
    report.write_text("\n".join(lines))
    metrics = {
        "run": jsonable(dict(run_info)),
        "verdicts": totals,
        "sections": {s.key: jsonable({
            "title": s.title, "seeds": list(s.seeds), "trials": s.trials,
            "cpu_time_s": s.cpu_time, "controllers": s.realised,
            "configuration": s.configuration, "metrics": s.metrics,
            "comparisons": [dataclasses.asdict(c) for c in s.comparisons],
            "errors": s.errors,
            "figures": [f for _, f in written_figures[s.key]],
            "videos": written_videos[s.key]}) for s in sections},
    }  # fmt: skip
    (out / "metrics.json").write_text(json.dumps(metrics, indent=1, allow_nan=False))
    return report
