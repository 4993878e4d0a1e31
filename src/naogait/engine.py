"""The walk engine: one control cycle from velocity command to joint positions (thesis 4.2).

Per cycle, in this order (thesis Fig. 4.1):

1. **Phase scheduler** (:mod:`naogait.walk.schedule`): commits real footsteps from the
   planner 0.5 s ahead and exchanges the support foot when a step ends.
2. **Swing foot** (:mod:`naogait.walk.swing`): the swing sole's pose in the support-sole frame.
3. **ZMP reference** (:mod:`naogait.walk.zmp_reference`): the support ankles over the next
   N cycles, real footsteps then artificial ones (thesis 4.5).
4. **CoM MPC** (:mod:`naogait.walk.com_mpc`): one per world axis; the LIPM separates the two
   horizontal axes in any fixed frame, so the MPC runs in the world (odometry) frame, where
   its state stays continuous across support exchanges.
5. **Inverse kinematics** (:class:`naogait.model.ik.LegIK`): one warm-started iteration with
   the CoM and the swing sole in the support-sole frame, the torso upright (thesis 4.2).

Open loop for now: ``frame`` is accepted but not read. The balance controllers of chapter 5
slot in around step 4: the attitude estimator reads the frame before the MPC, the
angular-momentum controller writes the MPC state (:attr:`WalkEngine.com_state`), and the
step-timing controller delays the exchange (:meth:`WalkEngine.delay_exchange`).
"""

from __future__ import annotations

import math

import numpy as np

from naogait.errors import InvalidInput
from naogait.model.ik import IKResult, IKStatus, LegIK, walking_stance
from naogait.model.joints import JOINT_NAMES, LEG_JOINTS
from naogait.model.nao import NaoModel
from naogait.model.postures import WALKING_UPPER_BODY
from naogait.signals import JointCommand, SensorFrame
from naogait.walk.com_mpc import CoMMpc
from naogait.walk.command import WalkCommand, clip_command
from naogait.walk.config import PostureConfig, StiffnessConfig, WalkConfig
from naogait.walk.footsteps import FootstepPlanner
from naogait.walk.ground import GroundPose
from naogait.walk.reach import FootstepLimits
from naogait.walk.schedule import PhaseScheduler
from naogait.walk.swing import SwingTrajectory
from naogait.walk.telemetry import WalkTelemetry
from naogait.walk.zmp_reference import zmp_reference

__all__ = ["PostureConfig", "StiffnessConfig", "WalkConfig", "WalkEngine", "WalkTelemetry"]



def _readonly(arr: np.ndarray) -> np.ndarray:
    arr.setflags(write=False)
    return arr


def _six(pose: GroundPose) -> np.ndarray:
    return np.array([pose.x, pose.y, 0.0, 0.0, 0.0, pose.yaw])


class WalkEngine:
    """Omnidirectional open-loop walk engine for the NAO (thesis chapter 4).

    A new engine stands in the walking stance until its first :meth:`command`.

    Args:
        model: The NAO model (hip width and soles set the footstep limits).
        config: Tunables; ``None`` is :class:`WalkConfig` ().

    Raises:
        InvalidInput: a non-positive period, or a CoM height the legs cannot reach.
    """

    def __init__(self, model: NaoModel, config: WalkConfig | None = None) -> None:
        self.model = model
        self.config = config if config is not None else WalkConfig()
        cfg = self.config
        if not (math.isfinite(cfg.period) and cfg.period > 0.0):
            raise InvalidInput(f"config.period must be a positive number [s], got {cfg.period}")
        self.period = float(cfg.period)
        self.horizon = max(1, round(cfg.mpc.preview_time / self.period))
        self.limits = FootstepLimits.from_model(model, cfg.footsteps.reach_fraction,
                                                cfg.footsteps.collision_clearance)  # fmt: skip
        height = cfg.posture.com_height
        self.mpc_x = CoMMpc(self.period, self.horizon, height, cfg.mpc.r_over_q, cfg.mpc.gravity)
        self.mpc_y = CoMMpc(self.period, self.horizon, height, cfg.mpc.r_over_q, cfg.mpc.gravity)
        self.stance = walking_stance(model, height, self.limits.nominal_width)
        self.ik = LegIK(model, upper_body=WALKING_UPPER_BODY, config=cfg.ik)
        legs = set(LEG_JOINTS["left"]) | set(LEG_JOINTS["right"])
        self.stiffness = np.array([cfg.stiffness.legs if n in legs else cfg.stiffness.upper_body
                                   for n in JOINT_NAMES])  # fmt: skip
        self.stiffness.setflags(write=False)
        self.planner = FootstepPlanner(self.limits, cfg.footsteps, self.period)
        queue_ticks = round(cfg.footsteps.queue_time / self.period)
        self.scheduler = PhaseScheduler(self.planner, queue_ticks)
        self._ref = np.empty((2, self.horizon))
        self.reset()

    # ------------------------------------------------------------------ public API
    def reset(self, odometry: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> None:
        """Stand in the walking stance at ``odometry`` ``(x, y, theta)`` [m, m, rad].

        Raises:
            InvalidInput: ``odometry`` is not three finite numbers.
        """
        try:
            x, y, yaw = (float(v) for v in odometry)
        except (TypeError, ValueError) as exc:
            raise InvalidInput(f"odometry must be (x, y, theta) [m, m, rad], got {odometry!r}") \
                from exc
        if not all(map(math.isfinite, (x, y, yaw))):
            raise InvalidInput(f"odometry must be finite, got {odometry!r}")
        self.planner.reset(GroundPose(x, y, yaw))
        self.scheduler.reset()
        self.mpc_x.reset(np.array([x, 0.0, 0.0]))
        self.mpc_y.reset(np.array([y, 0.0, 0.0]))
        self.ik.reset(self.stance)
        self._tick = 0
        self._command: WalkCommand | None = None
        self._swing: SwingTrajectory | None = None
        self._positions = np.array([self.stance[n] for n in JOINT_NAMES])
        self._support_matrix = _readonly(self.support_pose().matrix())
        self._target_matrix: np.ndarray | None = None
        self.telemetry: WalkTelemetry | None = None

    def command(self, vx: float, vy: float, vtheta: float) -> WalkCommand:
        """Walk at ``(vx, vy, vtheta)`` [m/s, m/s, rad/s]; all zeros walks on the spot.

        The command is clipped onto the ellipsoid of ``config.command`` and applies to the
        footsteps planned from now on (they are committed 0.5 s ahead, thesis 4.5).

        Returns:
            The command in force after clipping.

        Raises:
            InvalidCommand: a component is not finite; the previous command stays.
        """
        cmd, _ = clip_command(vx, vy, vtheta, self.config.command)
        self._command = cmd
        self.planner.set_command(cmd)
        return cmd

    def stand(self) -> None:
        """Stop: ramp the strides down and end with the feet side by side."""
        self._command = None
        self.planner.set_command(None)

    def delay_exchange(self) -> bool:
        """Delay the current step's support exchange by one cycle (thesis 5.4).

        Returns:
            True if a step was running, False when standing.
        """
        return self.scheduler.delay_exchange()

    @property
    def time(self) -> float:
        """Time of the last cycle [s]."""
        return self._tick * self.period

    @property
    def walking(self) -> bool:
        """A step is running or queued."""
        return self.scheduler.walking

    @property
    def com_state(self) -> np.ndarray:
        """MPC CoM states in the world frame, (3, 2) [m, m/s, m/s^2].

        Rows are position, velocity and acceleration, columns the x and y axes. Writable:
        ``engine.com_state = s`` (the balance controllers shift it, thesis Fig. 5.7).
        """
        return np.column_stack([self.mpc_x.state, self.mpc_y.state])

    @com_state.setter
    def com_state(self, value: np.ndarray) -> None:
        arr = np.asarray(value, dtype=float)
        if arr.shape != (3, 2) or not np.all(np.isfinite(arr)):
            raise InvalidInput(f"com_state must be a finite (3, 2) array, got shape {arr.shape}")
        self.mpc_x.set_state(arr[:, 0])
        self.mpc_y.set_state(arr[:, 1])

    def shift_com_in_support(self, dx: float, dy: float) -> None:
        """Move the MPC's CoM position by ``(dx, dy)`` given in the support-sole frame [m].

        The angular-momentum controller's per-cycle correction (thesis 5.8-5.10, errata: the
        CoM state of the MPC is shifted by ``P theta T`` in each plane of the support sole).

        Raises:
            InvalidInput: a component is not finite.
        """
        if not (math.isfinite(dx) and math.isfinite(dy)):
            raise InvalidInput(f"shift must be finite [m], got ({dx!r}, {dy!r})")
        yaw = self.support_pose().yaw
        c, s = math.cos(yaw), math.sin(yaw)
        x, y = self.mpc_x.state, self.mpc_y.state
        self.mpc_x.set_state(np.array([x[0] + c * dx - s * dy, x[1], x[2]]))
        self.mpc_y.set_state(np.array([y[0] + s * dx + c * dy, y[1], y[2]]))

    def support_pose(self) -> GroundPose:
        """World pose of the current support sole (the frame of the IK targets)."""
        return self.scheduler.feet[self.scheduler.support_side]

    # ------------------------------------------------------------------ one cycle
    def tick(self, frame: SensorFrame | None = None) -> JointCommand:
        """Run one control cycle and return the joint targets for it.

        Args:
            frame: This cycle's sensor readings, or ``None``; not read in open loop.

        Returns:
            Positions for all 26 NAOqi joints (arms and head in ``WALKING_UPPER_BODY``) and
            the per-joint stiffness. Never NaN: an unusable IK result holds the previous
            positions (``telemetry.held``).

        Raises:
            InvalidInput: ``frame`` is neither a :class:`SensorFrame` nor ``None``.
        """
        if frame is not None and not isinstance(frame, SensorFrame):
            raise InvalidInput(f"frame must be a SensorFrame or None, got {type(frame)!r}")
        tick = self._tick + 1
        sched = self.scheduler
        event = sched.advance(tick)
        step = sched.current
        # 2. swing foot, in the support-sole frame
        support = sched.feet[sched.support_side]
        if event.exchanged:  # shared by the telemetry of the step's cycles: read-only
            self._support_matrix = _readonly(support.matrix())
            self._target_matrix = None if step is None else _readonly(step.target.matrix())
        if event.started and step is not None:
            self._swing = SwingTrajectory(_six(support.relative(step.start)),
                                          _six(support.relative(step.target)),
                                          step.duration_ticks * self.period, self.config.swing)
        if step is not None and self._swing is not None:
            swing_in_support = self._swing.pose_matrix((tick - sched.current_start) * self.period)
        else:
            other = "left" if sched.support_side == "right" else "right"
            swing_in_support = support.relative(sched.feet[other]).matrix()
        # 3. ZMP reference for cycles tick .. tick + N - 1 (world frame)
        ref = zmp_reference(sched.timeline(self.horizon), tick, self.horizon, self._ref)
        # 4. CoM MPC, both world axes: state at `tick` from the state at `tick - 1`
        sx = self.mpc_x.step(None, ref[0], check=False)
        sy = self.mpc_y.step(None, ref[1], check=False)
        # 5. IK in the support-sole frame
        height = self.config.posture.com_height
        com_rel = support.relative(GroundPose(float(sx[0]), float(sy[0]), support.yaw))
        posture = self.config.posture
        result = self.ik.step(sched.support_side, np.array([com_rel.x, com_rel.y, height]),
                              swing_in_support, (posture.torso_roll, posture.torso_pitch))
        q = result.q_vector
        held = result.status is IKStatus.HELD_PREVIOUS or not np.all(np.isfinite(q))
        if not held:
            self._positions = q
        self._tick = tick
        state = "walking" if sched.walking else "standing"
        self.telemetry = self._telemetry(tick, state, event.exchanged, sx, sy, ref,
                                         support, swing_in_support, result, held)  # fmt: skip
        return JointCommand(self._positions, self.stiffness, state)

    def _telemetry(self, tick: int, state: str, exchanged: bool, sx: np.ndarray,
                   sy: np.ndarray, ref: np.ndarray, support: GroundPose,
                   swing_in_support: np.ndarray, result: IKResult, held: bool) -> WalkTelemetry:
        sched = self.scheduler
        h_over_g = self.config.posture.com_height / self.config.mpc.gravity
        support_m = self._support_matrix
        swing_world = support_m @ swing_in_support
        feet = {sched.support_side: support_m,
                ("left" if sched.support_side == "right" else "right"): swing_world}
        step = sched.current
        odo = sched.odometry(tick)
        cmd = self._command
        return WalkTelemetry(
            time=tick * self.period, tick=tick, state=state, support=sched.support_side,
            phase=sched.phase(tick), exchanged=exchanged,
            command=None if cmd is None else cmd.as_tuple(),
            com=np.array([sx[0], sy[0], self.config.posture.com_height]),
            com_velocity=np.array([sx[1], sy[1]]), com_acceleration=np.array([sx[2], sy[2]]),
            zmp_mpc=np.array([sx[0] - h_over_g * sx[2], sy[0] - h_over_g * sy[2]]),
            zmp_ref=np.array([ref[0, 0], ref[1, 0]]), left_sole=feet["left"],
            right_sole=feet["right"],
            swing_target=None if step is None else self._target_matrix,
            odometry=np.array([odo.x, odo.y, odo.yaw]), ik_status=result.status,
            ik_com_error=result.com_error, held=held)  # fmt: skip
