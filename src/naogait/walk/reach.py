"""Where the swing foot may land: kinematic reach and foot collision (thesis 4.3, Fig. 4.2).

All coordinates are in the support-sole frame (origin at the support ankle's ground
projection, x forward, y left). ``side_sign`` is +1 when the left foot swings (the support is
the right foot) and -1 when the right foot swings.

Reach. With the support hip above the support ankle and the torso's sagittal plane bisecting
the two feet's headings, the swing hip projects to ``H = 2 w s (-sin(a/2), cos(a/2))`` for a
landing yaw ``a`` (w: hip half-width, s: side sign). The swing ankle may land inside the circle
``|A - H| <= r``.

Collision. The soles are rectangles. When the swing foot turns away from the support foot
(``s a >= 0``) the inner heel corners meet first, otherwise the inner toe corners. The apex
``A*`` is the swing-ankle position at which the two corners touch:
``A* = c_support - R(a) c_swing``. From ``A*`` two half-lines run parallel to each foot's long
axis; the wedge between them on the support foot's side is forbidden:

    forbidden  <=>  n1 . (A - A*) > 0  and  n2 . (A - A*) > 0,
    n1 = (0, -s),  n2 = R(a) (0, -s).

For convex soles the wedge contains every colliding position (a convex polygon lies inside the
cone of its two edges at any vertex), so the test is conservative. A target outside the allowed
region is replaced by the nearest allowed point, keeping its yaw (thesis 4.3).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

from naogait.model.nao import NaoModel
from naogait.native import kernels as _kernels


@dataclass(frozen=True)
class FootstepLimits:
    """Geometry of the footstep region, from the NAO model (thesis 4.3).

    Attributes:
        hip_half_width: Lateral distance of each hip joint from the torso's mid-plane [m]
            (model ``HipOffsetY``); the nominal stance puts each ankle under its hip.
        toe_x: Sole front edge in the sole frame [m] (model foot).
        heel_x: Sole back edge in the sole frame [m] (model foot, negative).
        inner_half_width: Distance from the ankle to the sole's inner edge [m], widened by
            half the collision clearance.
        reach_radius: Radius of the reachable circle around the swing hip projection [m].
    """

    hip_half_width: float
    toe_x: float
    heel_x: float
    inner_half_width: float
    reach_radius: float

    @classmethod
    def from_model(cls, model: NaoModel, reach_fraction: float,
                   collision_clearance: float) -> FootstepLimits:
        """Limits of ``model``: hips from ``HipOffsetY``, soles from ``model.foot``.

        Args:
            model: The NAO description.
            reach_fraction: Reach radius as a fraction of ThighLength + TibiaLength [-].
            collision_clearance: Minimum gap kept between the two soles [m].
        """
        leg = model.lengths["ThighLength"] + model.lengths["TibiaLength"]
        return cls(hip_half_width=model.lengths["HipOffsetY"], toe_x=model.foot.toe_x,
                   heel_x=model.foot.heel_x,
                   inner_half_width=abs(model.foot.inner_y) + 0.5 * collision_clearance,
                   reach_radius=reach_fraction * leg)  # fmt: skip

    @functools.cached_property
    def floats(self) -> tuple[float, float, float, float, float]:
        """The five limits as floats in field order (what the compiled kernels read)."""
        return (float(self.hip_half_width), float(self.toe_x), float(self.heel_x),
                float(self.inner_half_width), float(self.reach_radius))

    @property
    def nominal_width(self) -> float:
        """Ankle-to-ankle distance of the nominal stance [m] (twice the hip half-width)."""
        return 2.0 * self.hip_half_width


def swing_hip(limits: FootstepLimits, side_sign: float, yaw: float) -> tuple[float, float]:
    """Ground projection of the swing hip for a landing yaw ``yaw`` [rad], in the support frame."""
    d = limits.nominal_width * side_sign
    return -d * math.sin(0.5 * yaw), d * math.cos(0.5 * yaw)


def collision_apex(limits: FootstepLimits, side_sign: float,
                   yaw: float) -> tuple[float, float, float, float, float, float]:
    """Apex and inward normals of the collision wedge: ``(ax, ay, n1x, n1y, n2x, n2y)``."""
    cx = limits.heel_x if side_sign * yaw >= 0.0 else limits.toe_x
    w = limits.inner_half_width
    c, s = math.cos(yaw), math.sin(yaw)
    # support corner (cx, s w); swing corner (cx, -s w) in the swing frame, rotated by yaw
    ax = cx - (c * cx + s * side_sign * w)
    ay = side_sign * w - (s * cx - c * side_sign * w)
    return ax, ay, 0.0, -side_sign, side_sign * s, -side_sign * c


def in_collision_wedge(limits: FootstepLimits, side_sign: float, x: float, y: float,
                       yaw: float) -> bool:
    """True when an ankle at ``(x, y)`` with yaw ``yaw`` lies in the forbidden wedge."""
    ax, ay, n1x, n1y, n2x, n2y = collision_apex(limits, side_sign, yaw)
    dx, dy = x - ax, y - ay
    return n1x * dx + n1y * dy > 0.0 and n2x * dx + n2y * dy > 0.0


def is_feasible(limits: FootstepLimits, side_sign: float, x: float, y: float, yaw: float,
                tolerance: float = 1e-9) -> bool:
    """True when ``(x, y, yaw)`` is inside the reach circle and outside the collision wedge."""
    hx, hy = swing_hip(limits, side_sign, yaw)
    if math.hypot(x - hx, y - hy) > limits.reach_radius + tolerance:
        return False
    ax, ay, n1x, n1y, n2x, n2y = collision_apex(limits, side_sign, yaw)
    dx, dy = x - ax, y - ay
    return not (n1x * dx + n1y * dy > tolerance and n2x * dx + n2y * dy > tolerance)


def _nearest_in_disk_halfplane(px: float, py: float, hx: float, hy: float, r: float,
                               ax: float, ay: float, nx: float,
                               ny: float) -> tuple[float, float] | None:
    """Nearest point to p in {|q - h| <= r} with n . (q - a) <= 0, or None if empty."""
    # projection on the half-plane
    dist = nx * (px - ax) + ny * (py - ay)
    qx, qy = (px - dist * nx, py - dist * ny) if dist > 0.0 else (px, py)
    if math.hypot(qx - hx, qy - hy) <= r:
        return qx, qy
    # projection on the disk
    dh = math.hypot(px - hx, py - hy)
    if dh > r:  # (inside the disk, p itself is the disk projection and it is not in H)
        qx, qy = hx + (px - hx) * r / dh, hy + (py - hy) * r / dh
        if nx * (qx - ax) + ny * (qy - ay) <= 0.0:
            return qx, qy
    # the nearest point is one of the two intersections of the circle with the boundary line
    e = nx * (hx - ax) + ny * (hy - ay)  # signed distance of the circle centre to the line
    if abs(e) > r:
        return None if e > 0.0 else (hx, hy)
    half = math.sqrt(r * r - e * e)
    fx, fy = hx - e * nx, hy - e * ny  # foot of the centre on the line
    tx, ty = -ny, nx
    candidates = ((fx + half * tx, fy + half * ty), (fx - half * tx, fy - half * ty))
    return min(candidates, key=lambda q: math.hypot(q[0] - px, q[1] - py))


def nearest_feasible(limits: FootstepLimits, side_sign: float, x: float, y: float,
                     yaw: float) -> tuple[float, float, bool]:
    """Nearest allowed ankle position to ``(x, y)`` for landing yaw ``yaw`` (thesis 4.3).

    The allowed set is the reach disk minus the collision wedge, i.e. the union of the disk cut
    by each of the wedge's two half-planes; the nearer of the two projections wins.

    Returns:
        ``(x, y, clipped)`` [m]: the position and whether it was moved. If the region is empty
        (a yaw too large for the reach radius), the swing hip projection is returned.

    With the compiled kernels (:mod:`naogait.native`) this is ``naogait._kernels
    .nearest_feasible``, its transcription (the same floats bit for bit).
    """
    if _kernels is not None:
        return _kernels.nearest_feasible(limits.floats, side_sign, x, y, yaw)
    # is_feasible(..., tolerance=0.0), its hip and wedge kept for the projection; the hip
    # (swing_hip) and the wedge (collision_apex) written out, the same expressions
    d = 2.0 * limits.hip_half_width * side_sign
    hx, hy = -d * math.sin(0.5 * yaw), d * math.cos(0.5 * yaw)
    cx = limits.heel_x if side_sign * yaw >= 0.0 else limits.toe_x
    w = limits.inner_half_width
    c, s = math.cos(yaw), math.sin(yaw)
    ax = cx - (c * cx + s * side_sign * w)
    ay = side_sign * w - (s * cx - c * side_sign * w)
    n1x, n1y, n2x, n2y = 0.0, -side_sign, side_sign * s, -side_sign * c
    r = limits.reach_radius
    if not math.hypot(x - hx, y - hy) > r + 0.0:
        dx, dy = x - ax, y - ay
        if not (n1x * dx + n1y * dy > 0.0 and n2x * dx + n2y * dy > 0.0):
            return x, y, False
    best = None
    for nx, ny in ((n1x, n1y), (n2x, n2y)):
        q = _nearest_in_disk_halfplane(x, y, hx, hy, r, ax, ay, nx, ny)
        if q is not None and (best is None or math.hypot(q[0] - x, q[1] - y)
                              < math.hypot(best[0] - x, best[1] - y)):  # fmt: skip
            best = q
    if best is None:
        return hx, hy, True
    return best[0], best[1], True


def footstep_region(limits: FootstepLimits):
    """:func:`nearest_feasible` by swing side: ``(side, x, y, yaw) -> (x, y, clipped)``.

    The footstep region as a controller outside ``walk`` takes it
    (:data:`naogait.balance.step_adjustment.FootstepRegion`). It carries ``limits``, which a
    compiled caller reads (the step adjustment's kernel computes the same region).
    """

    def region(swing_side: str, x: float, y: float, yaw: float) -> tuple[float, float, bool]:
        return nearest_feasible(limits, 1.0 if swing_side == "left" else -1.0, x, y, yaw)

    region.limits = limits  # type: ignore[attr-defined]
    return region
