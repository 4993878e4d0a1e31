"""From the planned angles to the joint command: feed-forward, gyro damping, the fall's crouch.

In the order of the cycle, each stage takes the positions of the one before:

- ``compliance``: the servo-compliance feed-forward (:mod:`naogait.walk.compliance`): each
  leg joint commanded past its planned angle by the deflection of a soft servo under the
  planned load; the ground reaction acts at the MPC's ZMP ``c - (h / g) c_ddot`` (thesis
  4.3) with the MPC's CoM acceleration, both in the support-sole frame. Reads no sensor.
- ``gyro_damping``: ankle offsets from the torso's rate (:mod:`naogait.balance.gyro_damping`)
  while the engine stands and calibrates the gyro (loop mode ``CALIBRATING``).
- ``swing_levelling``: the swing leg's ankle offsets that land its sole parallel to the
  ground, from the encoders: the roll learnt over the steps, the pitch fed back each cycle
  (:mod:`naogait.balance.swing_levelling`).
- ``joint_command``: the command with the walking stiffness, or after a detected fall the
  ramp from the last command to :data:`~naogait.model.postures.CROUCH_POSTURE` at the crouch
  stiffness; the fall also stops the walk (``command_in_force`` becomes ``None``).

The planned angles stay the engine's reference (warm start, crouch ramp, kinematics).
"""

from __future__ import annotations

import math
import operator
from typing import Any

import numpy as np

from naogait.balance.gyro_damping import GyroDamping
from naogait.balance.supervisor import LoopMode
from naogait.balance.swing_levelling import SwingLevelling
from naogait.engine.stage import Stage
from naogait.errors import InvalidInput
from naogait.model.joints import LEG_JOINT_INDEX, SIDES, other_side
from naogait.model.kinematics import FastLegKinematics
from naogait.native import kernels as _kernels
from naogait.physics import GRAVITY
from naogait.signals import N_JOINTS, JointCommand
from naogait.walk.compliance import ComplianceCompensator

__all__ = ["ComplianceStage", "GyroDampingStage", "JointCommandStage", "SwingLevellingStage"]

# the loop modes read every cycle, looked up once (an enum member's lookup costs ~0.1 us)
_CALIBRATING = LoopMode.CALIBRATING
_CLOSED = LoopMode.CLOSED_LOOP  # ``loop_mode.closed`` is ``loop_mode is _CLOSED``
_FALLEN = LoopMode.FALLEN


class ComplianceStage(Stage):
    """The planned angles plus the servo deflection under their load (``feedforward_positions``).

    Args:
        compensator: The compliance feed-forward.
        com_height: CoM height of the cart-table model [m].
    """

    name = "compliance"
    requires = ("planned_positions", "support_side", "support_pose", "step", "com_state")
    provides = ("feedforward_positions",)

    def __init__(self, compensator: ComplianceCompensator, com_height: float) -> None:
        self.compensator = compensator
        self._h_over_g = com_height / GRAVITY

    def reset(self, record: Any) -> None:
        """Nothing to restart."""

    def update(self, record: Any) -> None:
        """Eq. (1) of :mod:`naogait.walk.compliance` at the MPC's ZMP and acceleration."""
        sx, sy = record.com_state
        support = record.support_pose
        h_over_g = self._h_over_g
        zmp = support.local_point(float(sx[0] - h_over_g * sx[2]), float(sy[0] - h_over_g * sy[2]))
        acceleration = support.local_vector(float(sx[2]), float(sy[2]))
        record.feedforward_positions = self.compensator.compensate(
            record.planned_positions, record.support_side, record.step is None, zmp,
            acceleration)  # fmt: skip


class GyroDampingStage(Stage):
    """The feed-forward positions plus the ankles' gyro damping (``damped_positions``).

    Args:
        damping: The gyro damping.
    """

    name = "gyro_damping"
    requires = ("loop_mode", "sensor_frame", "torso_rows", "gyro_rate", "support_side",
                "step", "feedforward_positions")
    provides = ("damped_positions",)

    def __init__(self, damping: GyroDamping) -> None:
        self.damping = damping

    def reset(self, record: Any) -> None:
        """Nothing to restart."""

    def update(self, record: Any) -> None:
        """Damp with a frame and the leg kinematics while calibrating."""
        positions = record.feedforward_positions
        rot = record.torso_rows  # R_sole_torso's rows (read as an array by apply)
        if record.sensor_frame is not None and rot is not None \
                and record.loop_mode is _CALIBRATING:
            positions = self.damping.apply(positions, record.gyro_rate, rot,
                                           record.support_side, record.step is None)  # fmt: skip
        record.damped_positions = positions


class SwingLevellingStage(Stage):
    """The damped positions plus the swing ankle's learnt offsets (``levelled_positions``).

    The swing sole's tilt (eq. (1) of :mod:`naogait.balance.swing_levelling`) is measured
    while the loop is closed with a valid estimate and finite encoder readings of the swing
    leg, in the part of the swing it is averaged over
    (:meth:`~naogait.balance.swing_levelling.SwingLevelling.measures`); the offsets learnt
    so far keep being applied when it is not (they are a property of the robot, not of this
    cycle's readings).

    Args:
        levelling: The swing levelling.
        legs: The leg kinematics of the model.
    """

    name = "swing_levelling"
    requires = ("loop_mode", "sensor_frame", "attitude", "torso_rows", "support_side", "step",
                "step_phase", "damped_positions")
    provides = ("levelled_positions",)

    def __init__(self, levelling: SwingLevelling, legs: FastLegKinematics) -> None:
        self.levelling = levelling
        self._legs = legs
        # the six leg angles hip to ankle of a joint vector (as a list)
        self._leg_angles = {side: operator.itemgetter(*LEG_JOINT_INDEX[side]) for side in SIDES}
        self._bind_factors()

    def _bind_factors(self) -> None:
        """Eq. (1)'s factors: three 3x3 buffers and their flat views, written each cycle."""
        ground, rot, sole = np.empty((3, 3)), np.empty((3, 3)), np.empty((3, 3))
        self._factors = (ground, ground.reshape(9), rot, rot.reshape(9), sole, sole.reshape(9))
        # the levelled command, read by the joint command in the same cycle (which makes its
        # own array from it)
        self._levelled = np.empty(N_JOINTS)

    def __getstate__(self) -> dict[str, object]:
        """The stage without its buffers (a copied view would no longer view its buffer)."""
        return {k: v for k, v in self.__dict__.items() if k not in ("_factors", "_levelled")}

    def __setstate__(self, state: dict[str, object]) -> None:
        """Restore a copied stage with buffers of its own."""
        self.__dict__.update(state)
        self._bind_factors()

    def reset(self, record: Any) -> None:
        """Forget the learnt offsets."""
        self.levelling.reset()

    def update(self, record: Any) -> None:
        """Eq. (1)-(2) of :mod:`naogait.balance.swing_levelling`."""
        if record.step is None:
            record.levelled_positions = self.levelling.step(record.damped_positions, None,
                                                            0.0, None)  # fmt: skip
            return
        swing = other_side(record.support_side)
        phase = float(record.step_phase)
        levelling = self.levelling
        # the roll is averaged only over the measured part of the swing, the pitch is fed
        # back all through it (eq. (3)): the tilt is not formed when neither needs it
        measures = levelling.measures(phase)
        roll = pitch = None
        if measures or levelling.holds_pitch:
            tilt = self._swing_tilt(record, swing)
            if tilt is not None:
                roll = tilt[0] if measures else None
                pitch = tilt[1]
        record.levelled_positions = levelling.step(record.damped_positions, swing, phase, roll,
                                                   pitch, out=self._levelled)  # fmt: skip

    def _swing_tilt(self, record: Any, swing: str) -> tuple[float, float] | None:
        """Roll and pitch of the swing sole in the ground frame, eq. (1), or ``None``.

        ``None`` when unmeasured: the loop open, no valid estimate, no frame or a non-finite
        encoder reading of the swing leg. The angles are those of ``R = Ry(pitch) Rx(roll)``
        (:func:`naogait.model.transforms.roll_pitch`).
        """
        attitude, frame, rows = record.attitude, record.sensor_frame, record.torso_rows
        if not (record.loop_mode is _CLOSED and attitude is not None and attitude.valid
                and frame is not None and rows is not None):
            return None
        params = self._legs.compiled_params[swing]
        if params is not None and _kernels is not None:  # the same floats where numpy's BLAS
            # rounds with FMA: the swing leg's chain and eq. (1), compiled
            tilt = _kernels.swing_sole_tilt(frame.joint_positions, LEG_JOINT_INDEX[swing],
                                            params, attitude.roll, attitude.pitch, rows)
            if tilt is not None:
                return tilt if tilt is not False else None
        q = self._leg_angles[swing](frame.joint_positions.tolist())
        if not all(map(math.isfinite, q)):
            return None
        _, r, _ = self._legs.leg(swing, q)  # R_torso_sole of the swing leg, row-major
        # sole_in_ground() @ R_support_torso @ R_torso_sole, the factors written into three
        # buffers in place of three new arrays (the same products of the same entries)
        ground, ground_entries, rot, rot_entries, sole, sole_entries = self._factors
        ground_entries[:] = _sole_in_ground_entries(attitude.roll, attitude.pitch)
        (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = rows
        rot_entries[:] = (r00, r01, r02, r10, r11, r12, r20, r21, r22)
        sole_entries[:] = r
        r20, r21, r22 = (ground @ rot @ sole)[2].tolist()
        # roll_pitch(rotation), written out (the estimator's convention)
        return math.atan2(r21, r22), math.asin(max(-1.0, min(1.0, -r20)))


def sole_in_ground(roll: float, pitch: float) -> np.ndarray:
    """``Ry(pitch) Rx(roll)``, the attitude estimate's ``sole_in_ground()``, 3x3.

    Written out: each entry of the product is a single product of a sine and a cosine (or
    one of them, or 0), so the entries are those of ``rot_y(pitch) @ rot_x(roll)`` bit for
    bit (tested), without two matrices and a matrix product.
    """
    e = _sole_in_ground_entries(roll, pitch)
    return np.array((e[0:3], e[3:6], e[6:9]))


def _sole_in_ground_entries(roll: float, pitch: float) -> tuple[float, ...]:
    """The entries of :func:`sole_in_ground`, row-major (9 floats)."""
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    return (cp, sp * sr, sp * cr, 0.0, cr, -sr, -sp, cp * sr, cp * cr)


class JointCommandStage(Stage):
    """The joint command; after a detected fall, the ramp to the crouch.

    Provides ``joint_command`` (positions, stiffness, state ``"standing"``, ``"walking"`` or
    ``"fallen"``), ``walk_state`` (that state) and ``command_in_force``: the walk command,
    ``None`` at the cycle of the fall (the telemetry's; the engine replaces its request by
    standing then: the robot stops walking).

    The positions are clipped to the joint limits: the offsets added after the IK (gyro
    damping, levelling) can carry an ankle past its limit (LAnkleRoll to -0.447 rad against
    -0.398 in a fall after a push and a ball), and the robot must never be asked for it.

    Args:
        stiffness: Walking stiffness per joint, (26,) [0..1].
        crouch: Crouch posture, (26,) [rad].
        crouch_stiffness: Crouch stiffness per joint, (26,) [0..1].
        crouch_ticks: Length of the ramp to the crouch [cycles].
        lower: Lower joint limits, (26,) [rad].
        upper: Upper joint limits, (26,) [rad].
    """

    name = "joint_command"
    requires = ("tick", "loop_mode", "walking", "levelled_positions", "planned_positions",
                "command")
    provides = ("joint_command", "walk_state", "command_in_force")

    def __init__(self, stiffness: np.ndarray, crouch: np.ndarray, crouch_stiffness: np.ndarray,
                 crouch_ticks: int, lower: np.ndarray, upper: np.ndarray) -> None:
        self._lower, self._upper = lower, upper
        # read-only copies, checked once: each cycle's command shares one of them
        self._stiffness = _readonly_joints(stiffness, "stiffness")
        self._crouch = crouch
        self._crouch_stiffness = _readonly_joints(crouch_stiffness, "crouch_stiffness")
        self._crouch_ticks = crouch_ticks

    def reset(self, record: Any) -> None:
        """No fall, no command sent."""
        self._fall_tick: int | None = None
        self._fall_positions: np.ndarray | None = None
        self._last_positions: np.ndarray | None = None

    def update(self, record: Any) -> None:
        """The walking stiffness; after a fall, the crouch ramp from the last command."""
        command = record.command
        if record.loop_mode is _FALLEN:
            tick = record.tick
            if self._fall_tick is None:
                self._fall_tick = tick
                last = self._last_positions
                self._fall_positions = (record.planned_positions.copy() if last is None
                                        else last.copy())  # fmt: skip
                command = None
            start = self._fall_positions
            fraction = min(1.0, (tick - self._fall_tick) / self._crouch_ticks)
            positions = start + fraction * (self._crouch - start)
            state = "fallen"
            stiffness = self._crouch_stiffness
        else:
            positions = _clipped(record.levelled_positions, self._lower, self._upper)
            state = "walking" if record.walking else "standing"
            stiffness = self._stiffness
        # a new positions array each cycle, made read-only, and a read-only stiffness: the
        # command keeps both without a copy
        joint_command = JointCommand.trusted(positions, stiffness, state)
        self._last_positions = joint_command.positions
        record.walk_state = state
        record.command_in_force = command
        record.joint_command = joint_command


def _readonly_joints(values: np.ndarray, name: str) -> np.ndarray:
    """``values`` as a read-only float array of the 26 joints (a copy, shape checked once)."""
    arr = np.array(values, dtype=float)
    if arr.shape != (N_JOINTS,):
        raise InvalidInput(f"{name} must have shape ({N_JOINTS},), got {arr.shape}")
    arr.setflags(write=False)
    return arr


def _clipped(positions: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """``min(max(positions, lower), upper)``: a new array; ``positions`` is not modified.

    Compiled (:mod:`naogait.native`) the array is read-only, viewing the kernel's doubles. The
    value of ``np.clip``; a position within its limits is kept as it is (bit for bit,
    bar the sign of a zero equal to a zero limit). Cheaper than testing for a violation
    first (a comparison's ``.any()`` costs more than the two ufuncs). A NaN stays NaN.
    """
    if _kernels is not None:  # the same floats, compiled (a read-only array)
        packed = _kernels.clip_joints(positions, lower, upper)
        if packed is not None:
            return np.frombuffer(packed)
    out = np.maximum(positions, lower)
    return np.minimum(out, upper, out=out)
