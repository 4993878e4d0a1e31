"""The one definition of NAO joint names and orders.

NAOqi order (26 names) is the canonical order inside naogait. ``RHipYawPitch`` is in it
because NAOqi lists it, but it is not an independent degree of freedom: one motor drives both
HipYawPitch joints, so ``RHipYawPitch`` always equals ``LHipYawPitch`` (25 independent joints).

LoLA (NAO V6) order has 25 entries and no ``RHipYawPitch`` (see ``shared/nao/lola.md``).
"""

from __future__ import annotations

import math
import operator

import numpy as np

#: NAOqi joint order for the NAO H25 (ALMotion "Body" names).
JOINT_NAMES: tuple[str, ...] = (
    "HeadYaw", "HeadPitch",
    "LShoulderPitch", "LShoulderRoll", "LElbowYaw", "LElbowRoll", "LWristYaw", "LHand",
    "LHipYawPitch", "LHipRoll", "LHipPitch", "LKneePitch", "LAnklePitch", "LAnkleRoll",
    "RHipYawPitch", "RHipRoll", "RHipPitch", "RKneePitch", "RAnklePitch", "RAnkleRoll",
    "RShoulderPitch", "RShoulderRoll", "RElbowYaw", "RElbowRoll", "RWristYaw", "RHand",
)  # fmt: skip

#: LoLA joint order (25 entries, no RHipYawPitch; right leg before right arm).
LOLA_JOINT_NAMES: tuple[str, ...] = (
    "HeadYaw", "HeadPitch",
    "LShoulderPitch", "LShoulderRoll", "LElbowYaw", "LElbowRoll", "LWristYaw",
    "LHipYawPitch", "LHipRoll", "LHipPitch", "LKneePitch", "LAnklePitch", "LAnkleRoll",
    "RHipRoll", "RHipPitch", "RKneePitch", "RAnklePitch", "RAnkleRoll",
    "RShoulderPitch", "RShoulderRoll", "RElbowYaw", "RElbowRoll", "RWristYaw",
    "LHand", "RHand",
)  # fmt: skip

#: Index of each joint in :data:`JOINT_NAMES`.
JOINT_INDEX: dict[str, int] = {name: i for i, name in enumerate(JOINT_NAMES)}

#: Leg joints of each side, hip to ankle, in NAOqi names.
LEG_JOINTS: dict[str, tuple[str, ...]] = {
    side: tuple(f"{p}{j}" for j in ("HipYawPitch", "HipRoll", "HipPitch", "KneePitch",
                                     "AnklePitch", "AnkleRoll"))
    for side, p in (("left", "L"), ("right", "R"))
}  # fmt: skip

#: NAOqi indices of each leg's joints hip to ankle; the right leg's HipYawPitch is read from
#: LHipYawPitch (one motor, as in ``naogait.model.kinematics.joint_vector``).
LEG_JOINT_INDEX: dict[str, tuple[int, ...]] = {
    side: (JOINT_INDEX["LHipYawPitch"], *(JOINT_INDEX[n] for n in LEG_JOINTS[side][1:]))
    for side in ("left", "right")
}  # fmt: skip

#: The 11 independent leg joints (both legs, RHipYawPitch omitted).
LEG_JOINT_NAMES: tuple[str, ...] = LEG_JOINTS["left"] + LEG_JOINTS["right"][1:]

#: For each LoLA index, the index of the same joint in NAOqi order.
LOLA_TO_NAOQI: np.ndarray = np.array([JOINT_INDEX[n] for n in LOLA_JOINT_NAMES], dtype=np.intp)

#: Joints that are an opening fraction in [0, 1], not an angle.
HAND_JOINTS: tuple[str, ...] = ("LHand", "RHand")

SIDES: tuple[str, str] = ("left", "right")


def leg_angles(side: str, measured: np.ndarray | None, fallback: np.ndarray) -> list[float]:
    """The six angles of one leg, hip to ankle [rad], with a fallback for missing readings.

    The readings, ``fallback``'s where one is not finite (or all of them when ``measured``
    is ``None``).

    Args:
        side: ``"left"`` or ``"right"``.
        measured: Readings in NAOqi order, (26,) [rad], or ``None``.
        fallback: Angles in NAOqi order, (26,) [rad].
    """
    idx = LEG_JOINT_INDEX[side]
    if measured is None:
        return _pick(fallback, idx)
    q = _pick(measured, idx)
    if math.isfinite(q[0] + q[1] + q[2] + q[3] + q[4] + q[5]):  # all six finite
        return q
    fb = _pick(fallback, idx)  # a NaN or an inf made the sum non-finite (or it overflowed)
    return [v if math.isfinite(v) else f for v, f in zip(q, fb, strict=True)]


#: Per side, the six leg angles of a joint vector as a tuple (an ``operator.itemgetter``).
_LEG_GETTERS = tuple(operator.itemgetter(*LEG_JOINT_INDEX[side]) for side in SIDES)


def both_leg_angles(measured: np.ndarray | None, fallback: np.ndarray) -> tuple[
        tuple[float, ...], tuple[float, ...]]:
    """:func:`leg_angles` of the left and the right leg, as two 6-tuples.

    The readings are converted once (a float array's ``tolist``); a leg with a reading that
    is not finite takes :func:`leg_angles`' joint-by-joint fallback.

    Args:
        measured: Readings in NAOqi order, (26,) float array [rad], or ``None``.
        fallback: Angles in NAOqi order, (26,) [rad].
    """
    if measured is None:
        return tuple(leg_angles("left", None, fallback)), tuple(leg_angles("right", None,
                                                                            fallback))
    values = measured.tolist()
    left, right = _LEG_GETTERS
    q_left, q_right = left(values), right(values)
    if not math.isfinite(q_left[0] + q_left[1] + q_left[2] + q_left[3] + q_left[4] + q_left[5]):
        q_left = tuple(leg_angles("left", measured, fallback))
    if not math.isfinite(q_right[0] + q_right[1] + q_right[2] + q_right[3] + q_right[4]
                         + q_right[5]):  # fmt: skip
        q_right = tuple(leg_angles("right", measured, fallback))
    return q_left, q_right


def _pick(values: np.ndarray, idx: tuple[int, ...]) -> list[float]:
    """``values[i]`` for the six ``i`` in ``idx``, as Python floats (an array's via ``tolist``)."""
    v = values.tolist() if isinstance(values, np.ndarray) else values
    i0, i1, i2, i3, i4, i5 = idx
    return [float(v[i0]), float(v[i1]), float(v[i2]), float(v[i3]), float(v[i4]), float(v[i5])]


def other_side(side: str) -> str:
    """Return the other foot: ``"left"`` <-> ``"right"``."""
    return "right" if side == "left" else "left"


def naoqi_from_lola(values_lola: np.ndarray) -> np.ndarray:
    """Reorder a 25-vector in LoLA order to a 26-vector in NAOqi order.

    ``RHipYawPitch`` is copied from ``LHipYawPitch`` (one motor drives both).
    """
    values_lola = np.asarray(values_lola, dtype=float)
    out = np.empty(len(JOINT_NAMES))
    out[LOLA_TO_NAOQI] = values_lola
    out[JOINT_INDEX["RHipYawPitch"]] = out[JOINT_INDEX["LHipYawPitch"]]
    return out


def lola_from_naoqi(values_naoqi: np.ndarray) -> np.ndarray:
    """Reorder a 26-vector in NAOqi order to a 25-vector in LoLA order (RHipYawPitch dropped)."""
    return np.asarray(values_naoqi, dtype=float)[LOLA_TO_NAOQI]
