"""What the LoLA client sends each frame: ramps, the engine's command, fallbacks, safe crouch.

:class:`SafetySupervisor` is the client's state machine, free of sockets and threads so that
every rule is tested frame by frame. One frame is one LoLA packet (12 ms); all times count
frames, never the wall clock.

Phases:

- ``WAITING``: no valid packet yet; nothing is sent (the robot keeps what it has).
- ``RAMP_UP``: from the measured pose and stiffness of the first valid packet to the engine's
  command over ``ramp_up_duration`` (N frames), with the smoothstep ``s = 3x^2 - 2x^3``,
  ``x = k / N``. Stiffness: ``kp = kp_meas + s (kp_engine - kp_meas)``. Pose, per joint:
  ``q = q_start + s (q_engine - q_start)`` from ``q_start = q_meas + s0 (q_hold - q_meas)``.
  ``q_hold`` is the command that holds the measured pose under the robot's weight (a P servo
  holding a load stands off its target by the sag, so commanding the measured pose of a stiff
  robot would let it sink): the engine's
  :meth:`~naogait.engine.WalkEngine.holding_command` when the client has one, else the
  measured pose. ``s0 = min(kp_meas / kp_engine, 1)`` is the part of the holding torque the
  measured stiffness already delivers, capped so that the first target step
  ``|q_start - q_meas|`` is at most ``max_start_step``. A limp robot (``kp_meas = 0``)
  starts exactly at its measured pose; a robot a previous program holds stiff keeps its
  holding torque and starts where it stands, without a jump to the engine's first command.
- ``RUNNING``: the engine's command.
- ``STOPPING``: the engine was asked to stand; its command until it reports ``standing`` (or
  ``stop_walk_timeout``).
- ``CROUCHING``: from the last command to the crouch pose (smoothstep, ``crouch_duration``) at
  the stiffness it had; then ``RELEASING``: stiffness to 0 (``release_duration``); ``DONE``.
- ``SAFE`` (latched): from the last command to the crouch while the stiffness goes down to
  ``min(stiffness, safe_stiffness)`` over ``safe_crouch_duration``, then held. Entered after
  more than ``max_stale_frames`` consecutive frames without a fresh engine command (late,
  malformed packet, engine error or non-finite output), on a fall (torso tilt over
  ``fall_tilt`` for ``fall_confirm_frames`` frames, or the engine reporting ``fallen``), or when
  a joint's temperature status reaches ``temperature_status_limit``. A stop (requested
  before or after the fault) releases the stiffness once the safe crouch is reached.
  After LoLA came back (:meth:`SafetySupervisor.resume_after_restart`): from the measured
  pose and stiffness of its first valid packet (what the robot does after the outage is
  unknown), with reason ``server_restart``, then released; the engine is not resumed.

A stale frame is answered with the last good command: the newest engine command that arrived
(even late), else the last one sent. A non-finite engine command is never used: it counts as a
stale frame and as a held command of the command policy.

Every command sent passes through the command policy (:mod:`naogait.command_safety`, the
simulator's as well): positions clipped to the joint limits, each joint's step per frame
limited, stiffness clipped to [0, 1], each intervention counted (:attr:`SafetySupervisor.
safety_counts`). Its reference is the measured pose and stiffness of the first valid packet
(the command LoLA holds is not reported), then the last command sent.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from enum import Enum

import numpy as np

from naogait.backends.lola_config import LolaConfig
from naogait.backends.lola_protocol import LolaSensorPacket
from naogait.command_safety import CommandSafety, SafetyCounts, SafetyLimits
from naogait.model.joints import JOINT_INDEX
from naogait.model.postures import CROUCH_POSTURE, WALKING_UPPER_BODY
from naogait.signals import N_JOINTS, JointCommand


class Phase(Enum):
    """Phase of the client (see the module docstring)."""

    WAITING = 0
    RAMP_UP = 1
    RUNNING = 2
    STOPPING = 3
    CROUCHING = 4
    RELEASING = 5
    SAFE = 6
    DONE = 7


#: Why the client entered the safe crouch.
SAFE_REASONS: tuple[str, ...] = ("missed_frames", "fall", "temperature", "engine_error",
                                  "server_restart")


def crouch_pose() -> np.ndarray:
    """The crouch a run ends in and a fault falls back to: the robot's one crouch.

    The legs take :data:`naogait.model.postures.CROUCH_POSTURE` (the posture the engine's own
    fall safety ramps to), the head and arms :data:`~naogait.model.postures.WALKING_UPPER_BODY`,
    where the engine holds them while it walks and stands: a stop, which starts from the
    engine's standing command, moves only the legs, and the engine and the client crouch the
    robot the same way. The torso stays about upright (pitched back by the posture's
    ``HipPitch + KneePitch + AnklePitch``) with the CoM over the feet and the hands beside,
    not on, the thighs (checked against FK in the tests).

    Returns:
        Joint angles in NAOqi order [rad], (26,).
    """
    q = np.zeros(N_JOINTS)
    for name, value in (*WALKING_UPPER_BODY.items(), *CROUCH_POSTURE.items()):
        q[JOINT_INDEX[name]] = value
    return q


def smoothstep(x: float) -> float:
    """``3x^2 - 2x^3`` for x clipped to [0, 1]: 0 -> 1 with zero slope at both ends."""
    x = min(max(x, 0.0), 1.0)
    return x * x * (3.0 - 2.0 * x)


def torso_tilt(torso_angles: np.ndarray, accel: np.ndarray) -> float:
    """Angle between the torso z axis and the vertical [rad], NaN if unknown.

    From the IMU's roll r and pitch p: ``acos(cos r cos p)``; without them, from the specific
    force a (upright: along +z): ``acos(a_z / |a|)``.
    """
    roll, pitch = float(torso_angles[0]), float(torso_angles[1])
    if math.isfinite(roll) and math.isfinite(pitch):
        return math.acos(max(-1.0, min(1.0, math.cos(roll) * math.cos(pitch))))
    norm = float(np.linalg.norm(accel))
    if not math.isfinite(norm) or norm < 1e-6:
        return math.nan
    return math.acos(max(-1.0, min(1.0, float(accel[2]) / norm)))


@dataclass(frozen=True)
class Observation:
    """What :meth:`SafetySupervisor.observe` found in a packet.

    Attributes:
        stand_requested: The chest button was pressed while walking: the engine must stand.
        tilt: Torso tilt [rad] (NaN if unknown).
    """

    stand_requested: bool
    tilt: float


class SafetySupervisor:
    """Per-frame state machine of the LoLA client (see the module docstring).

    Call :meth:`observe` with each valid packet, then :meth:`step` once per packet (valid or
    not) with the engine's command or None; send what :meth:`step` returns.
    """

    def __init__(self, config: LolaConfig, lower: np.ndarray, upper: np.ndarray,
                 holding: Callable[[np.ndarray], np.ndarray] | None = None,
                 max_step: np.ndarray | None = None) -> None:
        """Create the supervisor.

        Args:
            config: Durations, thresholds and stiffness of the ramps and the safe crouch.
            lower: Lower joint limits in NAOqi order [rad], (26,).
            upper: Upper joint limits [rad], (26,).
            max_step: Largest step of a joint per frame [rad], (26,): the command policy's
                (:meth:`naogait.command_safety.SafetyLimits.for_model`); ``None``: no step
                limit (unit tests of the phases alone).
            holding: Measured pose (26,) -> the command that holds it under the robot's
                weight (``WalkEngine.holding_command``); ``None``: the measured pose. A
                failing or non-finite result falls back to the measured pose.
        """
        self.config = config
        self._holding = holding
        self._lower = np.asarray(lower, dtype=float)
        self._upper = np.asarray(upper, dtype=float)
        step = np.full(N_JOINTS, np.pi * 2.0) if max_step is None else max_step
        self._limits = SafetyLimits(lower=self._lower, upper=self._upper, max_step=step)
        self._crouch = np.clip(crouch_pose(), self._lower, self._upper)
        self._n_ramp = self._frames(config.ramp_up_duration)
        self._n_stop_walk = self._frames(config.stop_walk_timeout)
        self._n_crouch = self._frames(config.crouch_duration)
        self._n_release = self._frames(config.release_duration)
        self._n_safe = self._frames(config.safe_crouch_duration)
        self.reset()

    def _frames(self, duration: float) -> int:
        return max(1, round(duration / self.config.period))

    def reset(self) -> None:
        """Back to ``WAITING`` with no command sent."""
        self.phase = Phase.WAITING
        self.safe_reason: str | None = None
        self.stale_frames = 0
        self.safety = CommandSafety(self._limits)
        self._restarted = False
        self._k = 0
        self._tilted_frames = 0
        self._button_was_pressed = False
        self._stop_requested = False
        self._engine_state = "standing"
        self._last: JointCommand | None = None
        self._latest_engine: JointCommand | None = None
        self._start_q = np.zeros(N_JOINTS)
        self._hold_q = np.zeros(N_JOINTS)
        self._start_stiffness = np.zeros(N_JOINTS)
        self._ramp_from: np.ndarray | None = None
        self._target_stiffness = np.zeros(N_JOINTS)

    # --------------------------------------------------------------------- queries
    @property
    def wants_engine(self) -> bool:
        """True in the phases that use the engine's command."""
        return self.phase in (Phase.RAMP_UP, Phase.RUNNING, Phase.STOPPING)

    @property
    def done(self) -> bool:
        """True once a stop has ended in the released crouch."""
        return self.phase is Phase.DONE

    @property
    def last_command(self) -> JointCommand | None:
        """The last command :meth:`step` returned (None before the first valid packet)."""
        return self._last

    @property
    def led_state(self) -> str:
        """``"standing"``, ``"walking"``, ``"fallen"`` or ``"error"`` for the LEDs."""
        if self.phase is Phase.SAFE:
            return "fallen" if self.safe_reason == "fall" else "error"
        if self.phase in (Phase.RUNNING, Phase.STOPPING) and self._engine_state == "walking":
            return "walking"
        return "standing"

    @property
    def progress(self) -> float:
        """Ramp progress 0..1 shown on the ears (1 while the engine runs, 0 in a fault)."""
        if self.phase is Phase.RAMP_UP:
            return self._k / self._n_ramp
        if self.phase in (Phase.RUNNING, Phase.STOPPING):
            return 1.0
        if self.phase is Phase.CROUCHING:
            return 1.0 - 0.5 * self._k / self._n_crouch
        if self.phase is Phase.RELEASING:
            return 0.5 * (1.0 - self._k / self._n_release)
        return 0.0

    @property
    def safety_counts(self) -> SafetyCounts:
        """What the command policy did since :meth:`reset` (held, clipped, step-limited)."""
        return self.safety.counts

    @property
    def non_finite_commands(self) -> int:
        """Engine commands refused for a NaN or inf (held by the command policy)."""
        return self.safety.counts.held_non_finite

    @property
    def crouch(self) -> np.ndarray:
        """The crouch pose in NAOqi order [rad], (26,)."""
        return self._crouch.copy()

    # --------------------------------------------------------------------- events
    def request_stop(self) -> None:
        """Stop: stand, crouch, release (in a fault: the safe crouch, then release). Idempotent."""
        self._stop_requested = True
        if self.phase is Phase.WAITING:
            self._enter(Phase.DONE)
        elif self.phase is Phase.RAMP_UP:
            self._enter(Phase.CROUCHING)
        elif self.phase is Phase.RUNNING:
            self._enter(Phase.STOPPING)
        # SAFE: the safe crouch is finished first, then released (see _output)

    def resume_after_restart(self) -> None:
        """LoLA left and came back: at its first valid packet, crouch safely, then release.

        The counters and the command policy's totals are kept; the stop is requested, so the
        run ends once the robot is released.
        """
        self.phase = Phase.WAITING
        self._restarted = True
        self._stop_requested = True
        self._tilted_frames = 0
        self._k = 0

    @property
    def stop_requested(self) -> bool:
        """True once :meth:`request_stop` was called."""
        return self._stop_requested

    def observe(self, packet: LolaSensorPacket) -> Observation:
        """Check one valid packet: start, fall, temperature and the chest button.

        Args:
            packet: The decoded packet.

        Returns:
            Whether the engine must be told to stand (chest button while walking).
        """
        frame = packet.frame
        if self.phase is Phase.WAITING and (self._restarted or not self._stop_requested):
            self._start_q = frame.joint_positions.copy()
            self._hold_q = self._holding_pose(self._start_q)
            self._start_stiffness = np.clip(packet.stiffness, 0.0, 1.0)
            self.safety.reset(self._start_q, self._start_stiffness)
            self._last = self._guard(self._start_q, self._start_stiffness)
            self._enter(Phase.RAMP_UP)
            if self._restarted:
                self._restarted = False
                self._enter_safe("server_restart")
        tilt = torso_tilt(frame.torso_angles, frame.accel)
        watched = self.phase in (Phase.RAMP_UP, Phase.RUNNING, Phase.STOPPING,
                                 Phase.CROUCHING)  # fmt: skip
        self._tilted_frames = self._tilted_frames + 1 if tilt > self.config.fall_tilt else 0
        if watched and self._tilted_frames >= self.config.fall_confirm_frames:
            self._enter_safe("fall")
        elif watched and np.any(frame.temperature_status >= self.config.temperature_status_limit):
            self._enter_safe("temperature")
        pressed = frame.chest_button
        edge = pressed and not self._button_was_pressed
        self._button_was_pressed = pressed
        return Observation(stand_requested=edge and self.phase is Phase.RUNNING, tilt=tilt)

    # --------------------------------------------------------------------- the output
    def step(self, engine_command: JointCommand | None, fresh: bool = True,
             ) -> JointCommand | None:
        """The command to send for this packet; None only in ``WAITING``.

        Args:
            engine_command: The engine's newest command (None if it has none for this frame).
            fresh: The command answers this frame in time. A late command (``fresh=False``)
                still replaces the held one, but the frame counts as stale.

        Returns:
            Finite targets within the joint limits and stiffness in [0, 1].
        """
        if self.phase is Phase.WAITING or self._last is None:
            return None  # nothing was ever sent: the robot keeps what it has
        if engine_command is not None and not self.safety.screen(engine_command):
            engine_command, fresh = None, False
        if engine_command is not None:
            self._latest_engine = engine_command
            self._engine_state = engine_command.state
        if self.wants_engine:
            self.stale_frames = 0 if (fresh and engine_command is not None) else (
                self.stale_frames + 1)
            if self.stale_frames > self.config.max_stale_frames:
                self._enter_safe("missed_frames")
            elif engine_command is not None and engine_command.state == "fallen":
                self._enter_safe("fall")
            elif engine_command is not None and engine_command.state == "error":
                self._enter_safe("engine_error")
        self._k += 1
        out = self._output(engine_command, fresh)
        self._last = out
        return out

    def _output(self, engine_command: JointCommand | None, fresh: bool) -> JointCommand:
        """This frame's command by phase; ``self._last`` is set (checked in :meth:`step`)."""
        last = self._last
        phase = self.phase
        if phase is Phase.RAMP_UP:
            if engine_command is None:
                return last
            if self._ramp_from is None:
                self._ramp_from = self._ramp_start(engine_command)
            s = smoothstep(self._k / self._n_ramp)
            q = self._ramp_from + s * (engine_command.positions - self._ramp_from)
            kp = self._start_stiffness + s * (engine_command.stiffness - self._start_stiffness)
            if self._k >= self._n_ramp and fresh:
                self._enter(Phase.RUNNING)
            return self._guard(q, kp)
        if phase in (Phase.RUNNING, Phase.STOPPING):
            if engine_command is None:
                return last
            if phase is Phase.STOPPING and (
                    (fresh and engine_command.state == "standing" and self._k > 1)
                    or self._k >= self._n_stop_walk):
                self._enter(Phase.CROUCHING)
            return self._guard(engine_command.positions, engine_command.stiffness)
        if phase is Phase.CROUCHING:
            s = smoothstep(self._k / self._n_crouch)
            q = self._start_q + s * (self._crouch - self._start_q)
            if self._k >= self._n_crouch:
                self._enter(Phase.RELEASING)
            return self._guard(q, self._start_stiffness)
        if phase is Phase.RELEASING:
            s = smoothstep(self._k / self._n_release)
            q = self._start_q + s * (self._crouch - self._start_q)
            kp = (1.0 - s) * self._start_stiffness
            if self._k >= self._n_release:
                self._enter(Phase.DONE)
            return self._guard(q, kp)
        if phase is Phase.SAFE:
            s = smoothstep(self._k / self._n_safe)
            q = self._start_q + s * (self._crouch - self._start_q)
            kp = self._start_stiffness + s * (self._target_stiffness - self._start_stiffness)
            out = self._guard(q, kp)
            if self._stop_requested and self._k >= self._n_safe:
                self._last = out
                self._enter(Phase.RELEASING)  # a stop, even one asked before the fault
            return out
        return self._guard(last.positions, np.zeros(N_JOINTS))  # DONE: released crouch

    # --------------------------------------------------------------------- helpers
    def _holding_pose(self, measured: np.ndarray) -> np.ndarray:
        """``q_hold`` (module docstring); the measured pose if there is no usable one."""
        if self._holding is None:
            return measured.copy()
        try:
            hold = np.asarray(self._holding(measured.copy()), dtype=float)
        except Exception:
            return measured.copy()
        if hold.shape != measured.shape:
            return measured.copy()
        return np.where(np.isfinite(hold) & np.isfinite(measured), hold, measured)

    def _ramp_start(self, engine_command: JointCommand) -> np.ndarray:
        """The ramp's first pose ``q_start = q_meas + s0 (q_hold - q_meas)`` (docstring).

        ``s0 = min(kp_meas / kp_engine, 1)``; the step ``|q_start - q_meas|`` is capped at
        ``max_start_step``.
        """
        kp_engine = engine_command.stiffness
        with np.errstate(divide="ignore", invalid="ignore"):
            done = np.clip(np.where(kp_engine > 0.0, self._start_stiffness / kp_engine, 1.0),
                           0.0, 1.0)
        step = done * (self._hold_q - self._start_q)
        cap = self.config.max_start_step
        return self._start_q + np.clip(step, -cap, cap)

    def _guard(self, positions: np.ndarray, stiffness: np.ndarray) -> JointCommand:
        """The command policy on what is about to be sent (the module docstring)."""
        command = JointCommand(positions=positions, stiffness=stiffness, state=self.led_state)
        return self.safety.filter(command)

    def _enter(self, phase: Phase) -> None:
        """Switch phase; the new phase starts from the last command sent."""
        self.phase = phase
        self._k = 0
        if self._last is not None and phase not in (Phase.RAMP_UP,):
            self._start_q = self._last.positions.copy()
            self._start_stiffness = self._last.stiffness.copy()

    def _enter_safe(self, reason: str) -> None:
        if self.phase in (Phase.SAFE, Phase.DONE, Phase.WAITING):
            return
        self.safe_reason = reason
        self._enter(Phase.SAFE)
        self._target_stiffness = np.minimum(self._start_stiffness, self.config.safe_stiffness)
        if self._latest_engine is not None:
            self._engine_state = self._latest_engine.state
