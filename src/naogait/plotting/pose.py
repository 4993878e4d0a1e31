"""Stick figure of one NAO pose from the forward kinematics (thesis 3.5).

:func:`plot_pose` draws, in the support-sole frame (origin at the support ankle's projection
on the sole, x forward, y left, z up):

- a 3D view: legs, pelvis, torso, neck and head, arms; both soles' outlines; the whole-body
  CoM, a plumb line and its ground projection; the support polygon on the ground;
- a top view of the ground: soles, support polygon, ankle projections and the CoM
  projection, with its distance to the polygon's edge.

The support polygon is the convex hull of the outlines of the soles that are on the ground
(sole plane within :data:`GROUND_CONTACT_HEIGHT` of z = 0 and tilted less than
:data:`GROUND_CONTACT_TILT`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from naogait.errors import InvalidInput
from naogait.model.kinematics import ForwardKinematics, forward_kinematics
from naogait.model.nao import NaoModel

#: A sole counts as on the ground when its plane is this close to z = 0 [m].
GROUND_CONTACT_HEIGHT = 0.002
#: ... and its normal is tilted less than this from vertical [rad] (1 deg).
GROUND_CONTACT_TILT = math.radians(1.0)

#: Colours of the figure (one per side, plus CoM and support polygon).
_COLOURS = {"left": "#1f77b4", "right": "#d62728", "body": "#444444", "com": "#000000",
            "support": "#2ca02c"}  # fmt: skip


def _point(fk: ForwardKinematics, link: str,
           offset: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> np.ndarray:
    t = fk.links[link]
    return t[:3, :3] @ np.asarray(offset) + t[:3, 3]


def _sole_outline_3d(model: NaoModel, fk: ForwardKinematics, side: str) -> np.ndarray:
    outline = model.foot.sole_outline(side)
    pts = np.column_stack([outline, np.zeros(len(outline)), np.ones(len(outline))])
    return (fk.sole[side] @ pts.T).T[:, :3]


def soles_on_ground(fk: ForwardKinematics) -> list[str]:
    """Sides whose sole lies flat on the support-sole plane (z = 0)."""
    out = []
    for side in ("left", "right"):
        sole = fk.sole[side]
        tilt = math.acos(max(-1.0, min(1.0, float(sole[2, 2]))))
        if abs(float(sole[2, 3])) <= GROUND_CONTACT_HEIGHT and tilt <= GROUND_CONTACT_TILT:
            out.append(side)
    return out


def support_polygon(model: NaoModel, fk: ForwardKinematics) -> np.ndarray:
    """Convex hull of the grounded soles' outlines on the ground, (n, 2) counter-clockwise [m]."""
    from scipy.spatial import ConvexHull

    grounded = soles_on_ground(fk) or [fk.support]
    pts = np.vstack([_sole_outline_3d(model, fk, side)[:, :2] for side in grounded])
    hull = ConvexHull(pts)
    return pts[hull.vertices]


def _signed_distance_inside(polygon: np.ndarray, point: np.ndarray) -> float:
    """Distance from ``point`` to the polygon's boundary, positive inside [m]."""
    n = len(polygon)
    best = math.inf
    inside = True
    for i in range(n):
        a, b = polygon[i], polygon[(i + 1) % n]
        edge = b - a
        rel = point - a
        cross = edge[0] * rel[1] - edge[1] * rel[0]
        if cross < 0.0:
            inside = False
        t = min(1.0, max(0.0, float(rel @ edge) / float(edge @ edge)))
        best = min(best, float(np.linalg.norm(rel - t * edge)))
    return best if inside else -best


def plot_pose(model: NaoModel, q: Mapping[str, float] | np.ndarray | None, path: str | Path,
              support: str = "left", *, title: str | None = None) -> Path:
    """Draw the pose ``q`` as a 3D stick figure plus a top view and save it as a PNG.

    Args:
        model: The NAO model.
        q: Joint angles [rad] (mapping from NAOqi names, missing joints at 0, or a (26,)
            NAOqi vector); ``None`` is the zero pose.
        path: Output PNG path (parent directories are created).
        support: The foot whose sole frame is the reference (and is on the ground).
        title: Figure title (default: CoM height and support foot).

    Returns:
        The path written.

    Raises:
        InvalidInput: bad ``q`` or ``support`` (see :func:`forward_kinematics`).
    """
    from matplotlib.figure import Figure
    from matplotlib.patches import Polygon

    fk = forward_kinematics(model, q, support=support)
    out = Path(path)
    if out.suffix.lower() != ".png":
        raise InvalidInput(f"path must end in .png, got {str(path)!r}")
    out.parent.mkdir(parents=True, exist_ok=True)

    hand_tip = (model.lengths.get("HandOffsetX", 0.05775), 0.0, 0.0)
    chains: dict[str, list[np.ndarray]] = {}
    for side, p in (("left", "L"), ("right", "R")):
        chains[f"{side} leg"] = [_point(fk, p + "Hip"), _point(fk, p + "Tibia"),
                                 _point(fk, p + "Foot"), fk.sole[side][:3, 3]]
        chains[f"{side} arm"] = [_point(fk, p + "Shoulder"), _point(fk, p + "Elbow"),
                                 _point(fk, p + "Hand"), _point(fk, p + "Hand", hand_tip)]
    torso_outline = [_point(fk, "LShoulder"), _point(fk, "RShoulder"), _point(fk, "RHip"),
                     _point(fk, "LHip"), _point(fk, "LShoulder")]
    neck = [_point(fk, "Neck"), _point(fk, "Head", (0.0, 0.0, 0.05))]
    head_centre = _point(fk, "Head", (0.0, 0.0, 0.05))
    com = fk.com
    soles = {side: _sole_outline_3d(model, fk, side) for side in ("left", "right")}
    polygon = support_polygon(model, fk)
    margin = _signed_distance_inside(polygon, com[:2])
    grounded = soles_on_ground(fk)

    fig = Figure(figsize=(12.0, 6.5), dpi=110)
    grid = fig.add_gridspec(1, 2, width_ratios=(1.35, 1.0), wspace=0.25, left=0.02,
                            right=0.97, top=0.88, bottom=0.1)
    ax3 = fig.add_subplot(grid[0, 0], projection="3d")
    ax2 = fig.add_subplot(grid[0, 1])

    # ---------------------------------------------------------------- 3D view
    def line3(points: list[np.ndarray] | np.ndarray, **kw: object) -> None:
        arr = np.asarray(points)
        ax3.plot(arr[:, 0], arr[:, 1], arr[:, 2], **kw)

    for name, pts in chains.items():
        side = name.split()[0]
        line3(pts, color=_COLOURS[side], lw=2.5 if "leg" in name else 2.0, marker="o", ms=3)
    line3(torso_outline, color=_COLOURS["body"], lw=2.0)
    line3(neck, color=_COLOURS["body"], lw=2.0)
    ax3.scatter(*head_centre, s=260, color="#bbbbbb", edgecolor=_COLOURS["body"], depthshade=False)
    for side, outline in soles.items():
        line3(np.vstack([outline, outline[:1]]), color=_COLOURS[side], lw=1.5)
    ground = np.column_stack([polygon, np.zeros(len(polygon))])
    line3(np.vstack([ground, ground[:1]]), color=_COLOURS["support"], lw=1.5, ls="--")
    ax3.plot_trisurf(ground[:, 0], ground[:, 1], ground[:, 2], color=_COLOURS["support"],
                     alpha=0.15, linewidth=0)  # fmt: skip
    ax3.scatter(*com, s=60, color=_COLOURS["com"], depthshade=False, label="CoM")
    line3([com, (com[0], com[1], 0.0)], color=_COLOURS["com"], lw=1.0, ls=":")
    ax3.scatter(com[0], com[1], 0.0, s=50, marker="x", color=_COLOURS["com"], depthshade=False)

    every = np.vstack([*chains.values(), torso_outline, neck, ground, *soles.values(),
                       [head_centre + np.array([0.0, 0.0, 0.05])]])
    lo, hi = every.min(axis=0), every.max(axis=0)
    centre, half = (lo + hi) / 2.0, (hi - lo).max() / 2.0 + 0.01
    ax3.set_xlim(centre[0] - half, centre[0] + half)
    ax3.set_ylim(centre[1] - half, centre[1] + half)
    ax3.set_zlim(0.0, 2.0 * half)
    ax3.set_box_aspect((1.0, 1.0, 1.0), zoom=1.2)
    ax3.view_init(elev=12.0, azim=-50.0)
    from matplotlib.lines import Line2D

    ax3.legend(handles=[Line2D([], [], color=_COLOURS["left"], lw=2.5, label="left leg / arm"),
                        Line2D([], [], color=_COLOURS["right"], lw=2.5,
                               label="right leg / arm"),
                        Line2D([], [], color=_COLOURS["com"], marker="o", ls=":",
                               label="CoM and plumb line"),
                        Line2D([], [], color=_COLOURS["support"], ls="--",
                               label="support polygon")],
               loc="upper left", fontsize=8)  # fmt: skip
    ax3.set_xlabel("x [m]")
    ax3.set_ylabel("y [m]")
    ax3.set_zlabel("z [m]")
    ax3.set_title(f"{support} sole frame")

    # ---------------------------------------------------------------- top view
    ax2.add_patch(Polygon(polygon, closed=True, facecolor=_COLOURS["support"], alpha=0.15,
                          edgecolor=_COLOURS["support"], ls="--",
                          label="support polygon"))  # fmt: skip
    for side, outline in soles.items():
        state = "on ground" if side in grounded else "in the air"
        closed = np.vstack([outline, outline[:1]])
        ax2.plot(closed[:, 0], closed[:, 1], color=_COLOURS[side], lw=1.5,
                 label=f"{side} sole ({state})")
        ankle = fk.sole[side][:3, 3]
        ax2.plot(ankle[0], ankle[1], "+", color=_COLOURS[side], ms=9)
    ax2.plot(com[0], com[1], "x", color=_COLOURS["com"], ms=10, mew=2,
             label="CoM projection")
    ax2.set_aspect("equal")
    ax2.grid(True, alpha=0.3)
    ax2.set_xlabel("x [m] (forward)")
    ax2.set_ylabel("y [m] (left)")
    where = "inside" if margin >= 0.0 else "outside"
    ax2.set_title(f"ground: CoM {abs(margin) * 1e3:.1f} mm {where} the polygon edge")
    ax2.legend(loc="best", fontsize=8, framealpha=0.85)

    fig.suptitle(title or (f"NAO pose: CoM ({com[0] * 1e3:.1f}, {com[1] * 1e3:.1f}, "
                           f"{com[2] * 1e3:.1f}) mm, support {support}"))  # fmt: skip
    fig.savefig(out)
    return out
