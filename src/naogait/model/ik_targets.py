"""The targets of the leg IK, parsed once per call (support-sole frame, SI units).

The per-cycle parser (:func:`parse_targets`) never raises: it returns the reason a target is
refused, and :class:`~naogait.model.ik.LegIK` then holds its previous solution. The standalone
parser (:func:`validated_targets`) raises. Both clip the CoM and the swing-sole position to a
box around the support sole and derive what the three stages need: the swing ankle (the
sole moved up by FootHeight along its normal, thesis 3.34), the sole's normal and its yaw.
The held head and arm posture is parsed here too (:func:`upper_body_vector`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

from naogait.errors import InvalidInput, InvalidTarget
from naogait.model.joints import JOINT_INDEX, JOINT_NAMES, SIDES
from naogait.model.postures import UPPER_BODY_JOINTS, WALKING_UPPER_BODY

__all__ = ["IKTargets", "parse_targets", "targets_from_floats", "upper_body_vector",
           "validated_targets"]

#: Tolerance for the orthonormality check of a standalone swing-sole target [-].
_ROTATION_CHECK_TOLERANCE = 1e-6


class IKTargets:
    """Parsed targets in the support-sole frame (internal, built once per call)."""

    __slots__ = ("ankle", "com", "normal", "pitch", "position", "raw_com", "raw_position",
                 "roll", "rotation", "support", "yaw")

    def __init__(self, support: str, com: tuple[float, float, float],
                 position: tuple[float, float, float], rotation: tuple[float, ...],
                 ankle: tuple[float, float, float], normal: tuple[float, float, float],
                 yaw: float, roll: float, pitch: float, raw_com: tuple[float, float, float],
                 raw_position: tuple[float, float, float]) -> None:
        self.support = support            # "left" | "right"
        self.com = com                    # CoM_ref (clipped) [m]
        self.position = position          # swing-sole position (clipped) [m]
        self.rotation = rotation          # swing-sole rotation, row-major 9-tuple
        self.ankle = ankle                # swing ankle = position + FH * normal [m]
        self.normal = normal              # swing-sole z axis (unit)
        self.yaw = yaw                    # swing-sole yaw [rad]
        self.roll = roll                  # torso roll [rad]
        self.pitch = pitch                # torso pitch [rad]
        self.raw_com = raw_com            # CoM_ref as given [m]
        self.raw_position = raw_position  # swing-sole position as given [m]


def targets_from_floats(support: str, com: list[float], pose: list[list[float]],
                        rp: list[float], foot_height: float, clip: float) -> IKTargets:
    """The targets of already checked floats (the common end of the parsers).

    The CoM and the swing-sole position are clipped to ``[-clip, clip]`` per axis; the
    sole's normal is its pose's z column, normalised (a degenerate column keeps the sole
    flat); the swing ankle is the clipped position moved by ``foot_height`` along the normal
    (thesis 3.34); the yaw is ``atan2(R[1][0], R[0][0])``.

    Args:
        support: ``"left"`` or ``"right"`` (not checked).
        com: CoM target in the support-sole frame [m], three finite floats.
        pose: The swing-sole pose as rows (at least the first three rows of four finite
            floats, as ``ndarray.tolist()`` of a 4x4 gives them).
        rp: Torso roll and pitch [rad], two finite floats.
        foot_height: FootHeight [m].
        clip: Half-width of the target box around the support sole [m].
    """
    row0, row1, row2 = pose[0], pose[1], pose[2]
    nx, ny, nz = row0[2], row1[2], row2[2]
    norm = math.sqrt(nx * nx + ny * ny + nz * nz)
    if norm > 1e-9 and norm < math.inf:
        nx, ny, nz = nx / norm, ny / norm, nz / norm
    else:  # degenerate rotation: keep the sole flat
        nx, ny, nz = 0.0, 0.0, 1.0
    cx, cy, cz = com[0], com[1], com[2]
    px, py, pz = row0[3], row1[3], row2[3]
    lo = -clip
    c = (lo if cx < lo else (clip if cx > clip else cx),
         lo if cy < lo else (clip if cy > clip else cy),
         lo if cz < lo else (clip if cz > clip else cz))
    p = (lo if px < lo else (clip if px > clip else px),
         lo if py < lo else (clip if py > clip else py),
         lo if pz < lo else (clip if pz > clip else pz))
    return IKTargets(
        support, c, p, (row0[0], row0[1], row0[2], row1[0], row1[1], row1[2],
                        row2[0], row2[1], row2[2]),
        (p[0] + foot_height * nx, p[1] + foot_height * ny, p[2] + foot_height * nz),
        (nx, ny, nz), math.atan2(row1[0], row0[0]), rp[0], rp[1], (cx, cy, cz), (px, py, pz))


def parse_targets(support: object, com: object, swing_sole: object, torso_rp: object,
                   foot_height: float, clip: float) -> IKTargets | str:
    """Per-cycle target parsing: a :class:`IKTargets`, or the reason it was refused."""
    if not isinstance(support, str) or (support != "left" and support != "right"):
        return f"support must be 'left' or 'right', got {support!r}"
    try:
        c = np.asarray(com, dtype=float)
        t = np.asarray(swing_sole, dtype=float)
        rp = np.asarray(torso_rp, dtype=float)
    except Exception as exc:  # whatever the object is, the control cycle must not raise
        return f"targets must be numbers ({type(exc).__name__}: {exc})"
    if c.shape != (3,) or t.shape != (4, 4) or rp.shape != (2,):
        return (f"shapes must be com (3,), swing_sole (4, 4), torso_rp (2,); got "
                f"{c.shape}, {t.shape}, {rp.shape}")  # fmt: skip
    cl, tl, rpl = c.tolist(), t.tolist(), rp.tolist()
    isfinite = math.isfinite
    if not (all(map(isfinite, cl)) and all(map(isfinite, rpl)) and all(map(isfinite, tl[0]))
            and all(map(isfinite, tl[1])) and all(map(isfinite, tl[2]))):
        return "targets must be finite"
    return targets_from_floats(support, cl, tl, rpl, foot_height, clip)  # type: ignore[arg-type]


def validated_targets(support: object, com: object, swing_sole: object, torso_rp: object,
                       foot_height: float, clip: float) -> IKTargets:
    """Standalone target checks; raises instead of falling back."""
    if support not in SIDES:
        raise InvalidInput(f"support must be 'left' or 'right', got {support!r}")
    arrays = {}
    for name, value, shape, unit in (("com", com, (3,), "m"),
                                     ("swing_sole", swing_sole, (4, 4), "4x4 pose"),
                                     ("torso_rp", torso_rp, (2,), "rad")):  # fmt: skip
        try:
            arr = np.asarray(value, dtype=float)
        except (TypeError, ValueError) as exc:
            raise InvalidTarget(f"{name} must be numbers [{unit}], got {value!r}") from exc
        if arr.shape != shape:
            raise InvalidTarget(f"{name} must have shape {shape} [{unit}], got {arr.shape}")
        if not np.all(np.isfinite(arr)):
            raise InvalidTarget(f"{name} must be finite [{unit}], got {arr.tolist()}")
        arrays[name] = arr
    t = arrays["swing_sole"]
    r = t[:3, :3]
    if (np.max(np.abs(r.T @ r - np.eye(3))) > _ROTATION_CHECK_TOLERANCE
            or np.linalg.det(r) <= 0.0
            or np.max(np.abs(t[3] - (0.0, 0.0, 0.0, 1.0))) > _ROTATION_CHECK_TOLERANCE):
        raise InvalidTarget(
            f"swing_sole must be a rigid 4x4 pose (orthonormal rotation, last row 0 0 0 1), "
            f"got {t.tolist()}")
    return targets_from_floats(support, arrays["com"].tolist(), t.tolist(),  # type: ignore[arg-type]
                                arrays["torso_rp"].tolist(), foot_height, clip)


def upper_body_vector(upper_body: Mapping[str, float] | None) -> np.ndarray:
    """(26,) NAOqi vector with the upper-body posture and zero legs.

    Missing upper-body joints take their :data:`WALKING_UPPER_BODY` value.

    Raises:
        InvalidInput: a leg joint or an unknown name, or a non-finite angle.
    """
    posture = dict(WALKING_UPPER_BODY)
    if upper_body is not None:
        if not isinstance(upper_body, Mapping):
            raise InvalidInput(
                f"upper_body must be a mapping joint name -> rad, got {type(upper_body)!r}")
        for name, value in upper_body.items():
            if name not in UPPER_BODY_JOINTS:
                raise InvalidInput(
                    f"upper_body: {name!r} is not an upper-body joint (legs come from the IK)")
            try:
                angle = float(value)
            except (TypeError, ValueError) as exc:
                raise InvalidInput(f"upper_body[{name!r}] must be a number, got {value!r}") \
                    from exc
            if not math.isfinite(angle):
                raise InvalidInput(f"upper_body[{name!r}] must be finite [rad], got {angle!r}")
            posture[name] = angle
    out = np.zeros(len(JOINT_NAMES))
    for name, value in posture.items():
        out[JOINT_INDEX[name]] = value
    return out


def cycle_targets(support: object, com: object, swing_sole: object, torso_rp: object,
                   foot_height: float, clip: float) -> IKTargets | str:
    """:func:`.ik_targets.parse_targets`, without numpy for the engine's own call.

    The engine passes ``com`` and ``torso_rp`` as tuples of floats and ``swing_sole`` as a
    float 4x4 array: those are read as floats directly (the same numbers
    ``parse_targets`` reads through ``np.asarray``). Anything else goes to
    ``parse_targets``. Never raises; a refused target returns the reason.
    """
    if not (type(com) is tuple and type(torso_rp) is tuple and type(swing_sole) is np.ndarray
            and len(com) == 3 and len(torso_rp) == 2 and swing_sole.shape == (4, 4)
            and swing_sole.dtype.char == "d" and type(support) is str
            and (support == "left" or support == "right")):
        return parse_targets(support, com, swing_sole, torso_rp, foot_height, clip)
    try:
        c = [float(com[0]), float(com[1]), float(com[2])]
        rp = [float(torso_rp[0]), float(torso_rp[1])]
    except (TypeError, ValueError):
        return parse_targets(support, com, swing_sole, torso_rp, foot_height, clip)
    t = swing_sole.tolist()
    isfinite = math.isfinite
    if not (isfinite(c[0]) and isfinite(c[1]) and isfinite(c[2]) and isfinite(rp[0])
            and isfinite(rp[1]) and all(map(isfinite, t[0])) and all(map(isfinite, t[1]))
            and all(map(isfinite, t[2]))):
        return "targets must be finite"
    return targets_from_floats(support, c, t, rp, foot_height, clip)  # type: ignore[arg-type]
