"""Figure of a walk to a pose: the path from above, and the distance to go against time.

:func:`plot_walk_to` draws a :class:`~naogait.sim.walk_to.WalkToResult`, everything in the
frame of the torso's pose at the start (x forward, y left):

- from above: the planned footsteps (outlines), the soles as they landed (filled, the
  simulator's truth), the torso's true path, the measured odometry's and the plan's, the
  start, the target and the true final pose (arrows give the headings);
- against time: the distance from the torso to the target by the truth, by the measured
  odometry and by the plan.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from naogait.plotting.plan import sole_outline

__all__ = ["plot_walk_to"]

_COLORS = {"left": "tab:blue", "right": "tab:red"}


def _arrow(ax: Any, pose: tuple[float, float, float], color: str, label: str,
           length: float) -> None:
    x, y, yaw = pose
    ax.annotate("", xy=(x + length * math.cos(yaw), y + length * math.sin(yaw)), xytext=(x, y),
                arrowprops={"arrowstyle": "->", "color": color, "lw": 1.8})
    ax.plot(x, y, "o", color=color, ms=5, label=label)


def plot_walk_to(result: Any, path: str | Path,
                 sole_rectangle: tuple[float, float, float, float], title: str = "") -> Path:
    """Write the figure of a walk to a pose (PNG, PDF or SVG by suffix); returns the path.

    Args:
        result: A :class:`~naogait.sim.walk_to.WalkToResult`.
        path: Output file.
        sole_rectangle: The left sole's ``(x_min, x_max, y_min, y_max)`` in its frame [m]
            (``model.foot.sole_rectangle("left")``).
        title: Figure title.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig = plt.figure(figsize=(13, 6.5), constrained_layout=True)
    grid = fig.add_gridspec(1, 2, width_ratios=[1.5, 1.0])
    top = fig.add_subplot(grid[0, 0])
    ax_t = fig.add_subplot(grid[0, 1])
    for side, x, y, yaw in result.footsteps:
        o = sole_outline(sole_rectangle, side, x, y, yaw)
        top.plot(o[:, 0], o[:, 1], color=_COLORS[side], lw=0.6, alpha=0.5)
    for side, x, y, yaw in result.landed:
        o = sole_outline(sole_rectangle, side, x, y, yaw)
        top.fill(o[:, 0], o[:, 1], color=_COLORS[side], alpha=0.12)
    true, plan, measured = result.true_path, result.plan_path, result.measured_path
    top.plot(plan[:, 0], plan[:, 1], color="tab:orange", ls=":", lw=1.3, label="plan")
    top.plot(measured[:, 0], measured[:, 1], color="tab:green", ls="--", lw=1.3,
             label="measured odometry")
    top.plot(true[:, 0], true[:, 1], color="k", lw=1.6, label="true torso")
    span = max(0.3, float(np.ptp(np.concatenate([true[:, :2], [result.target[:2]]]), axis=0)
                          .max()) if len(true) else 0.3)  # fmt: skip
    length = 0.08 * span
    _arrow(top, (0.0, 0.0, 0.0), "0.4", "start", length)
    _arrow(top, result.target, "tab:purple", "target", length)
    _arrow(top, result.final_pose, "k", "true final pose", length)
    top.plot([], [], color=_COLORS["left"], lw=0.8, label="left: planned (outline), landed")
    top.plot([], [], color=_COLORS["right"], lw=0.8, label="right: planned (outline), landed")
    top.set_aspect("equal", adjustable="datalim")
    top.set_xlabel("x [m] (start frame)")
    top.set_ylabel("y [m]")
    status = result.status + ("" if result.time_to_arrive is None
                              else f" in {result.time_to_arrive:.1f} s")  # fmt: skip
    top.set_title(f"Path from above: {status}, error {result.position_error * 100:.1f} cm, "
                  f"{math.degrees(result.heading_error):.1f} deg (truth)")
    top.grid(alpha=0.3)
    top.legend(loc="best", fontsize=8)

    gx, gy = result.target[0], result.target[1]
    for track, color, ls, label in ((true, "k", "-", "truth"),
                                    (measured, "tab:green", "--", "measured odometry"),
                                    (plan, "tab:orange", ":", "plan")):
        ax_t.plot(result.time, np.hypot(track[:, 0] - gx, track[:, 1] - gy), color=color,
                  ls=ls, lw=1.3, label=label)  # fmt: skip
    if result.time_to_arrive is not None:
        ax_t.axvline(result.time[0] + result.time_to_arrive, color="tab:purple", lw=0.8,
                     label="arrived")  # fmt: skip
    ax_t.set_xlabel("time [s]")
    ax_t.set_ylabel("distance to the target [m]")
    ax_t.set_title("Distance to go")
    ax_t.grid(alpha=0.3)
    ax_t.legend(loc="best", fontsize=8)
    if title:
        fig.suptitle(title)
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out
