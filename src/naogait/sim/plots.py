"""Plot of a run's key signals, one panel each on a shared time axis.

CoM and ZMP (reference vs true), sole tilt, gyro, FSR contact and support phases.

The engine's references are in its own frame, the plan's odometry frame, which starts on
the world frame and leaves it as the plan's steps differ from the ones the robot took (slip,
and the heading hold's turns that undo the gait's drift): over 20 s at 0.15 m/s the two part
by 0.85 m sideways (``make demo``), which is no tracking error. The figure therefore shows
them carried by the support foot: each cycle's reference ``r`` goes from the planned support
sole ``S_plan`` to the true one in the world ``S_true``,

    r_world = S_true (+) (S_plan^-1 (+) r),

so that reference and truth differ by what the robot does relative to the foot it stands
on. A log without the support poses (``support_ref``, ``sole_heading``: older logs, other
engines) is drawn in the engine's frame.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np

from naogait.errors import InvalidInput
from naogait.sim.result import carried_by_support

#: Total FSR force above which a foot counts as in contact [N] (a low threshold, thesis 3.3.1).
CONTACT_THRESHOLD = 5.0

_REQUIRED = ("time", "com", "com_ref", "zmp", "zmp_ref", "sole_tilt", "meas_gyro", "true_gyro",
             "meas_fsr", "foot_force", "support")


def plot_run(log: Mapping[str, np.ndarray] | object, path: str | Path,
             title: str = "") -> Path:
    """Write the key-signal figure of a run to ``path`` (PNG, PDF or SVG by suffix).

    Args:
        log: A :class:`~naogait.sim.result.SimResult`, its ``log`` dict, or a loaded ``.npz``.
        path: Output file.
        title: Figure title.

    Returns:
        ``path``.

    Raises:
        InvalidInput: the log lacks a required signal.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    if hasattr(log, "log"):
        log = log.log  # a SimResult
    missing = [k for k in _REQUIRED if k not in log]
    if missing:
        raise InvalidInput(f"log lacks the signals {missing}")
    t = np.asarray(log["time"])
    carried = "support_ref" in log and "sole_heading" in log
    if carried:
        com_ref = carried_by_support(log, log["com_ref"])
        zmp_ref = carried_by_support(log, log["zmp_ref"])
        frame = "carried by the support foot"
    else:
        com_ref, zmp_ref, frame = log["com_ref"], log["zmp_ref"], "engine's frame"
    fig, axes = plt.subplots(6, 1, figsize=(10, 13), sharex=True)
    ax = axes[0]
    for i, (axis, color) in enumerate((("x", "C0"), ("y", "C1"))):
        ax.plot(t, log["com"][:, i], color=color, label=f"CoM {axis} true")
        ax.plot(t, com_ref[:, i], color=color, ls="--",
                label=f"CoM {axis} reference ({frame})")
    ax.set_ylabel("CoM [m]")
    ax.legend(loc="upper left", fontsize=7, ncol=2)
    ax = axes[1]
    for i, (axis, color) in enumerate((("x", "C0"), ("y", "C1"))):
        ax.plot(t, log["zmp"][:, i], color=color, lw=0.8, label=f"ZMP {axis} true (CoP)")
        ax.plot(t, zmp_ref[:, i], color=color, ls="--",
                label=f"ZMP {axis} reference ({frame})")
    ax.set_ylabel("ZMP [m]")
    ax.legend(loc="upper left", fontsize=7, ncol=2)
    ax = axes[2]
    ax.plot(t, np.degrees(log["sole_tilt"][:, 0]), label="left sole")
    ax.plot(t, np.degrees(log["sole_tilt"][:, 1]), label="right sole")
    ax.set_ylabel("sole tilt [deg]")
    ax.legend(loc="upper left", fontsize=7)
    ax = axes[3]
    for i, (axis, color) in enumerate((("x", "C0"), ("y", "C1"))):
        ax.plot(t, log["meas_gyro"][:, i], color=color, lw=0.6, alpha=0.8,
                label=f"gyro {axis} measured")
        ax.plot(t, log["true_gyro"][:, i], color=color, ls="--", lw=0.8,
                label=f"gyro {axis} true")
    ax.set_ylabel("gyro [rad/s]")
    ax.legend(loc="upper left", fontsize=7, ncol=2)
    ax = axes[4]
    fsr = np.asarray(log["meas_fsr"])
    ax.plot(t, fsr[:, :4].sum(axis=1), label="left FSR sum (measured)")
    ax.plot(t, fsr[:, 4:].sum(axis=1), label="right FSR sum (measured)")
    ax.plot(t, log["foot_force"][:, 0], ls="--", lw=0.8, label="left true")
    ax.plot(t, log["foot_force"][:, 1], ls="--", lw=0.8, label="right true")
    ax.axhline(CONTACT_THRESHOLD, color="k", lw=0.5, ls=":")
    ax.set_ylabel("foot force [N]")
    ax.legend(loc="upper left", fontsize=7, ncol=2)
    ax = axes[5]
    contact_l = fsr[:, :4].sum(axis=1) > CONTACT_THRESHOLD
    contact_r = fsr[:, 4:].sum(axis=1) > CONTACT_THRESHOLD
    ax.fill_between(t, 1.6, 2.0, where=contact_l, step="post", color="C0", alpha=0.6,
                    label="left contact (FSR)")
    ax.fill_between(t, 1.1, 1.5, where=contact_r, step="post", color="C1", alpha=0.6,
                    label="right contact (FSR)")
    support = np.asarray(log["support"])
    ax.fill_between(t, 0.5, 0.9, where=support == 0, step="post", color="C0", alpha=0.3,
                    label="engine support: left")
    ax.fill_between(t, 0.0, 0.4, where=support == 1, step="post", color="C1", alpha=0.3,
                    label="engine support: right")
    ax.set_ylim(0.0, 2.9)
    ax.set_yticks([])
    ax.set_ylabel("support")
    ax.set_xlabel("time [s]")
    ax.legend(loc="upper left", fontsize=7, ncol=4)
    if "fallen" in log and np.any(log["fallen"]):
        t_fall = t[np.argmax(np.asarray(log["fallen"]))]
        for a in axes:
            a.axvline(t_fall, color="r", lw=1.0)
    for a in axes:
        a.grid(alpha=0.3)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path
