"""Figure of an open-loop walking pattern (thesis Figs. 4.5-4.8).

:class:`PlanRecord` runs a :class:`~naogait.engine.WalkEngine` without a robot (no sensor
frames) and keeps, per cycle, the telemetry and the joint targets; :func:`plot_plan` draws

- the footsteps, the ZMP reference, the MPC's ZMP and the CoM seen from above (Figs. 4.5, 4.8),
- the same against time, per world axis (Fig. 4.6 c, d), with the CoM acceleration
  (Fig. 4.6 a, b),
- the leg joint trajectories (Fig. 4.7).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from naogait.engine import WalkEngine, WalkTelemetry
from naogait.model.joints import JOINT_INDEX, LEG_JOINTS
from naogait.walk.footsteps import Footstep


@dataclass(frozen=True)
class PlanRecord:
    """Per-cycle record of an open-loop run.

    Attributes:
        telemetry: One :class:`WalkTelemetry` per cycle.
        positions: Joint targets per cycle, (n, 26) NAOqi order [rad].
        footsteps: The executed steps, in order.
        sole_rectangle: Left sole ``(x_min, x_max, y_min, y_max)`` in its frame [m].
        period: Control period [s].
    """

    telemetry: tuple[WalkTelemetry, ...]
    positions: np.ndarray
    footsteps: tuple[Footstep, ...]
    sole_rectangle: tuple[float, float, float, float]
    period: float

    @classmethod
    def run(cls, engine: WalkEngine, vx: float, vy: float, vtheta: float, duration: float,
            settle: float = 4.0,
            progress: Callable[[int], None] | None = None) -> PlanRecord:
        """Command ``(vx, vy, vtheta)`` for ``duration`` [s], then stand and let it settle.

        Args:
            engine: A standing engine (it is driven with ``frame=None``).
            vx: Forward speed [m/s].
            vy: Sideways speed [m/s].
            vtheta: Turning rate [rad/s].
            duration: Walking time before :meth:`WalkEngine.stand` [s].
            settle: Longest time allowed to come back to standing after it [s].
            progress: Called with the number of cycles done, once per cycle.
        """
        engine.command(vx, vy, vtheta)
        telemetry, positions, steps = [], [], []
        walk_ticks = round(duration / engine.period)
        limit = walk_ticks + round(settle / engine.period)
        for i in range(limit):
            if i == walk_ticks:
                engine.stand()
            out = engine.tick(None)
            t = engine.telemetry
            telemetry.append(t)
            positions.append(out.positions)
            current = engine.scheduler.current
            if current is not None and (not steps or steps[-1] is not current):
                steps.append(current)
            if progress is not None:
                progress(i + 1)
            if i > walk_ticks and t.state == "standing" and abs(t.com_velocity).max() < 1e-4:
                break
        foot = engine.model.foot
        return cls(telemetry=tuple(telemetry), positions=np.array(positions),
                   footsteps=tuple(steps), sole_rectangle=foot.sole_rectangle("left"),
                   period=engine.period)  # fmt: skip

    def zmp_errors(self) -> np.ndarray:
        """Distance between the MPC's ZMP and the reference per cycle [m], (n,)."""
        ref = np.array([t.zmp_ref for t in self.telemetry])
        mpc = np.array([t.zmp_mpc for t in self.telemetry])
        return np.hypot(*(mpc - ref).T)


def sole_outline(rect: tuple[float, float, float, float], side: str, x: float, y: float,
                 yaw: float) -> np.ndarray:
    """The closed outline (5, 2) of a sole rectangle ``rect`` at ``(x, y, yaw)`` [m]."""
    x0, x1, y0, y1 = rect
    if side == "right":
        y0, y1 = -y1, -y0
    corners = np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1], [x0, y0]])
    c, s = np.cos(yaw), np.sin(yaw)
    return corners @ np.array([[c, s], [-s, c]]) + (x, y)


def plot_plan(record: PlanRecord, path: str | Path, title: str = "") -> Path:
    """Draw the walking pattern of ``record`` into a PNG at ``path``; returns the path."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    tel = record.telemetry
    time = np.array([t.time for t in tel])
    com = np.array([t.com[:2] for t in tel])
    acc = np.array([t.com_acceleration for t in tel])
    zmp_ref = np.array([t.zmp_ref for t in tel])
    zmp_mpc = np.array([t.zmp_mpc for t in tel])
    odo = np.array([t.odometry for t in tel])
    colors = {"left": "tab:blue", "right": "tab:red"}

    fig = plt.figure(figsize=(15, 11.5), constrained_layout=True)
    grid = fig.add_gridspec(3, 2, height_ratios=[1.2, 1.0, 1.0])
    top = fig.add_subplot(grid[0:2, 0])
    ax_x = fig.add_subplot(grid[0, 1])
    ax_y = fig.add_subplot(grid[1, 1], sharex=ax_x)
    legs = [fig.add_subplot(grid[2, 0], sharex=ax_x), fig.add_subplot(grid[2, 1], sharex=ax_x)]

    # --- from above (Figs. 4.5, 4.8)
    first = tel[0]
    for side, pose in (("left", first.left_sole), ("right", first.right_sole)):
        yaw = float(np.arctan2(pose[1, 0], pose[0, 0]))
        o = sole_outline(record.sole_rectangle, side, pose[0, 3], pose[1, 3], yaw)
        top.plot(o[:, 0], o[:, 1], color=colors[side], lw=1.0, ls="--")
    for step in record.footsteps:
        g = step.target
        o = sole_outline(record.sole_rectangle, step.swing_side, g.x, g.y, g.yaw)
        top.fill(o[:, 0], o[:, 1], color=colors[step.swing_side], alpha=0.06)
        top.plot(o[:, 0], o[:, 1], color=colors[step.swing_side], lw=0.7, alpha=0.8)
        top.plot(g.x, g.y, "+", color=colors[step.swing_side], ms=6)
    top.plot(zmp_ref[:, 0], zmp_ref[:, 1], color="0.35", lw=0.8, ls=":", label="ZMP reference")
    top.plot(zmp_mpc[:, 0], zmp_mpc[:, 1], color="tab:green", lw=1.2, label="ZMP (MPC)")
    top.plot(com[:, 0], com[:, 1], color="k", lw=1.6, label="CoM")
    top.plot(odo[:, 0], odo[:, 1], color="tab:orange", lw=1.0, ls="--", label="odometry")
    top.plot([], [], color=colors["left"], lw=1.0, label="left footsteps")
    top.plot([], [], color=colors["right"], lw=1.0, label="right footsteps")
    top.set_aspect("equal", adjustable="datalim")
    top.set_xlabel("world x [m]")
    top.set_ylabel("world y [m]")
    top.set_title("Footsteps, ZMP and CoM from above")
    top.grid(alpha=0.3)
    top.legend(loc="best", fontsize=8)

    # --- against time (Fig. 4.6)
    for ax, k, name in ((ax_x, 0, "x"), (ax_y, 1, "y")):
        ax.step(time, zmp_ref[:, k], where="post", color="0.35", lw=1.0, ls=":",
                label="ZMP reference")  # fmt: skip
        ax.plot(time, zmp_mpc[:, k], color="tab:green", lw=1.2, label="ZMP (MPC)")
        ax.plot(time, com[:, k], color="k", lw=1.6, label="CoM")
        ax.set_ylabel(f"world {name} [m]")
        ax.grid(alpha=0.3)
        twin = ax.twinx()
        twin.plot(time, acc[:, k], color="tab:purple", lw=0.7, alpha=0.6)
        twin.set_ylabel(f"CoM acceleration {name} [m/s$^2$]", color="tab:purple")
        twin.tick_params(axis="y", colors="tab:purple")
        ax.legend(loc="upper left", fontsize=8)
    ax_x.set_title("ZMP tracking by the MPC (acceleration in purple, right axis)")

    # --- leg joints (Fig. 4.7)
    for ax, side in zip(legs, ("left", "right"), strict=True):
        for name in LEG_JOINTS[side]:
            ax.plot(time, np.degrees(record.positions[:, JOINT_INDEX[name]]), lw=1.1,
                    label=name)  # fmt: skip
        ax.set_title(f"{side.capitalize()} leg joint targets")
        ax.set_xlabel("time [s]")
        ax.set_ylabel("angle [deg]")
        ax.grid(alpha=0.3)
        ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.18), fontsize=7, ncol=6,
                  frameon=False)  # fmt: skip
    if title:
        fig.suptitle(title)
    out = Path(path)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out
