"""Poses of the feet, torso and CoM in the ground frame from the estimated sole tilt (thesis 5.2).

The attitude estimator gives the support sole's tilt relative to the ground; forward
kinematics gives everything in the support-sole frame. Composing both places the robot in the
ground frame (z up along gravity, the support sole's heading), with the support sole resting
on its lowest outline point, the edge it rocks on when tilted.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from naogait.errors import InvalidInput
from naogait.model.transforms import rot_x, rot_y

if TYPE_CHECKING:
    from naogait.model import ForwardKinematics, NaoModel


@dataclass(frozen=True)
class GroundPoses:
    """Estimated poses in the ground frame (thesis 5.2: "through FK").

    The ground frame has z up along gravity, the support sole's heading, its origin on the
    ground plane straight below the support-sole origin; the support sole touches the plane
    at its lowest outline point (the edge it rocks on).

    Attributes:
        ground_from_support: Pose of the support-sole frame in the ground frame, 4x4.
        com: CoM position [m], (3,).
        torso: Torso pose, 4x4.
        sole: ``{"left": 4x4, "right": 4x4}`` sole poses.
    """

    ground_from_support: np.ndarray
    com: np.ndarray
    torso: np.ndarray
    sole: Mapping[str, np.ndarray]


def ground_from_support(roll: float, pitch: float, sole_outline: np.ndarray) -> np.ndarray:
    """Pose of the tilted support-sole frame in the ground frame, 4x4.

    ``R = Ry(pitch) Rx(roll)``; the translation lifts the sole origin so that the lowest
    point of the sole outline (rotated by R) lies on the ground plane z = 0.

    Args:
        roll: Estimated sole roll [rad].
        pitch: Estimated sole pitch [rad].
        sole_outline: Support-sole outline in its own frame [m], (n, 2).

    Raises:
        InvalidInput: non-finite tilt, or an outline that is not finite with shape (n>=1, 2).
    """
    if not (math.isfinite(roll) and math.isfinite(pitch)):
        raise InvalidInput(f"roll and pitch must be finite [rad], got {roll!r}, {pitch!r}")
    outline = np.asarray(sole_outline, dtype=float)
    if outline.ndim != 2 or outline.shape[1] != 2 or len(outline) == 0:
        raise InvalidInput(f"sole_outline must have shape (n, 2), got {outline.shape}")
    if not np.all(np.isfinite(outline)):
        raise InvalidInput("sole_outline must be finite [m]")
    rotation = rot_y(pitch) @ rot_x(roll)
    heights = outline @ rotation[2, :2]
    out = np.eye(4)
    out[:3, :3] = rotation
    out[2, 3] = -float(np.min(heights))
    return out


def estimated_poses_in_ground(fk: ForwardKinematics, roll: float, pitch: float,
                              model: NaoModel) -> GroundPoses:
    """Feet, torso and CoM in the ground frame from the estimated sole tilt and FK (thesis 5.2).

    Args:
        fk: Forward kinematics in the support-sole frame
            (:class:`naogait.model.ForwardKinematics`: ``.com``, ``.torso``, ``.sole``,
            ``.support``).
        roll: Estimated support-sole roll [rad].
        pitch: Estimated support-sole pitch [rad].
        model: The NAO model (sole outline).

    Returns:
        The poses in the ground frame.

    Raises:
        InvalidInput: non-finite tilt.
    """
    g_s = ground_from_support(roll, pitch, model.foot.sole_outline(fk.support))
    rotation, offset = g_s[:3, :3], g_s[:3, 3]
    return GroundPoses(
        ground_from_support=g_s,
        com=rotation @ np.asarray(fk.com, dtype=float) + offset,
        torso=g_s @ fk.torso,
        sole={side: g_s @ pose for side, pose in fk.sole.items()},
    )
