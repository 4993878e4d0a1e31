"""The report's figures: PNGs mirroring thesis Figs. 6.1-6.7, the push map and the speeds.

:data:`FIGURES` maps a figure key of :attr:`~naogait.experiments.results.SectionResult.figures`
to its caption and the function that draws it from the section's figure data;
:data:`FILMSTRIPS` the keys of the film strips, which :func:`filmstrip` draws from frames of
a section's video.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from naogait.experiments.spec import CONTROLLER_NAMES
from naogait.physics import GRAVITY

__all__ = ["FIGURES", "FILMSTRIPS", "FILMSTRIP_FRAMES", "FILMSTRIP_RATE", "filmstrip"]

#: Colour of each controller configuration in every figure.
_COLOURS = {"open_loop": "tab:red", "am": "tab:blue", "am_timing": "tab:green",
            "am_timing_step": "tab:purple", "defaults": "tab:orange"}
#: Sampling rate of the thesis' film strips (Figs. 6.3 and 6.7) [Hz].
FILMSTRIP_RATE = 12.0
#: Frames in a film strip [-].
FILMSTRIP_FRAMES = 12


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
        if "out_of_step_load" in s:
            # out of step: early in a step, the foot the schedule swings carries the weight
            twin = ax.twinx()
            twin.fill_between(t, 100.0 * np.asarray(s["out_of_step_load"]), color="0.5",
                              alpha=0.35, lw=0, step="mid")  # fmt: skip
            twin.set_ylim(0.0, 100.0)
            twin.set_ylabel("out of step: weight on the\nscheduled swing foot [%]", fontsize=8)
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
        ax.set_title(data.get("labels", {}).get(mode, mode.replace("_", " ")), pad=14)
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


def filmstrip(data: Mapping[str, Any], path: Path, videos: Path, title: str) -> Path | None:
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


#: Figure writers by figure key, with the caption naming the thesis figure they mirror.
FIGURES: dict[str, tuple[str, Callable[[Mapping[str, Any], Path], Path]]] = {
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
#: Film strips (frames of a section's video) by figure key, with their captions.
FILMSTRIPS: dict[str, str] = {
    "fig6_3": "Fig. 6.3: lateral disturbance rejection",
    "fig6_7_frames": "Fig. 6.7: sagittal disturbance during forward walking",
}
