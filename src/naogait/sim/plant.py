"""The simulated NAO as a physics backend: MuJoCo model and data, servos, sensors, falls.

:class:`Plant` is the backend other clients drive one control period (``period``, 10 ms as
on a NAOqi NAO) at a time, through its low-level interface: :meth:`~Plant.reset`,
:meth:`~Plant.sensor_frame`, :meth:`~Plant.apply`, :meth:`~Plant.advance`,
:attr:`~Plant.time`, :attr:`~Plant.fallen`, :attr:`~Plant.fall_time`, ``period`` (the LoLA
peer's :class:`~naogait.backends.lola_peer.SimulatedRobot`; :class:`naogait.sim.Simulation`
adds the closed loop). Its parts, each in its own module:

- the MuJoCo model, built from the controller's :class:`~naogait.model.nao.NaoModel` with the
  reality gap's model error and gear play (:mod:`naogait.sim.builder`);
- the command policy (:mod:`naogait.command_safety`, the LoLA client's as well), then the
  servos: command delay line and servo law (:mod:`naogait.sim.servos`);
- the sensor path: true sensors -> reality-gap errors -> delay line ->
  :class:`~naogait.signals.SensorFrame` (:mod:`naogait.sim.sensor_path`, with the inertial
  board's filter in :mod:`naogait.sim.imu_board`; contacts and FSR loads in
  :mod:`naogait.sim.sensors`);
- fall detection (:class:`FallConfig`) and the run's events (:class:`Event`).

Disturbances (:mod:`naogait.sim.disturbances`) act through a few more members: model, data
and index access, :meth:`~Plant.add_torso_force` (the external-force hook),
:meth:`~Plant.robot_relocated`, :attr:`~Plant.disturbance_state` and the event record.

Fall detection: the robot has fallen once its torso's z axis is more than 60 degrees from the
vertical or the torso origin is below half its standing height. 60 degrees lets a
tilt-and-release experiment start at the thesis' 45 degrees (6.3.1) without counting as a
fall; a NAO past 60 degrees cannot recover (it tips over its sole edge beyond about 21).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Self

import mujoco
import numpy as np

from naogait.command_safety import CommandSafety, SafetyCounts, SafetyLimits
from naogait.errors import InvalidInput
from naogait.model.kinematics import joint_vector
from naogait.model.nao import NaoModel
from naogait.signals import JointCommand, SensorFrame
from naogait.sim.builder import BallConfig, SceneConfig, apply_model_error, build_spec, nao_frames
from naogait.sim.frames import RobotFrames
from naogait.sim.gap import RealityGap, resolve_gap
from naogait.sim.sensor_path import SensorPath
from naogait.sim.sensors import FootContact, NaoIndex, TrueSensors, rotation_tilt
from naogait.sim.servos import DEFAULT_STIFFNESS, Servos


@dataclass(frozen=True)
class FallConfig:
    """Fall detection thresholds.

    Attributes:
        tilt: Torso z axis to vertical beyond which the robot has fallen [rad] (60 deg; see the
            module docstring).
        height_fraction: Fallen when the torso origin is below this fraction of its standing
            height [-] (a NAO sitting or kneeling is below half).
    """

    tilt: float = math.radians(60.0)
    height_fraction: float = 0.5


@dataclass(frozen=True)
class Event:
    """Something that happened during a run.

    Attributes:
        time: Simulation time [s].
        kind: ``"bad_command"``, ``"fall"``, ``"push"``, ``"ball_release"``, ``"ball_impact"``,
            ``"ball_caught"``, ``"tilt_release"``, ``"command"``, ``"fault_start"``,
            ``"fault_end"`` (:mod:`naogait.sim.faults`).
        detail: Human-readable detail.
    """

    time: float
    kind: str
    detail: str = ""


class Plant:
    """The NAO in MuJoCo with the reality gap: a backend for a walking engine.

    Args:
        model: The controller's NAO model; the simulated body is built from it (with the gap's
            model error). Default ``NaoModel.default()``.
        preset: Reality gap: ``"ideal"``, ``"thesis"`` (default), ``"harsh"`` or a
            :class:`~naogait.sim.gap.RealityGap`.
        seed: Seed of every random draw (model error, sensor calibration, noise).
        period: Control period [s], in [0.001, 0.1]; the physics step is the largest that
            divides it and is at most ``scene.max_timestep`` (2.5 ms).
        scene: Physics options and shapes (:class:`~naogait.sim.builder.SceneConfig`).
        fall: Fall thresholds.
        spec: Internal: a prepared spec (:meth:`from_urdf`).
        frames: Internal: the :class:`~naogait.sim.frames.RobotFrames` of ``spec`` (default:
            those of the data-file model).

    Attributes:
        mj_model, mj_data: The MuJoCo model and data.
        index: Ids and addresses in ``mj_model``.
        truth: Ground-truth reader (:class:`~naogait.sim.sensors.TrueSensors`).
        servos: The joint servos (:class:`~naogait.sim.servos.Servos`).
        sensor_path: The sensor path (:class:`~naogait.sim.sensor_path.SensorPath`).
        disturbance_state: Per-run state of the disturbances (keyed by ``id(disturbance)``, each
            entry the disturbance and its state, :mod:`naogait.sim.disturbances`),
            cleared by :meth:`reset`.

    Raises:
        InvalidInput: unknown preset, bad seed or period.
    """

    def __init__(self, model: NaoModel | None = None, preset: str | RealityGap = "thesis",
                 seed: int = 0, period: float = 0.01, *, scene: SceneConfig | None = None,
                 fall: FallConfig | None = None, spec: mujoco.MjSpec | None = None,
                 frames: RobotFrames | None = None) -> None:
        self.model = model if model is not None else NaoModel.default()
        if not isinstance(self.model, NaoModel):
            raise InvalidInput(f"model must be a NaoModel, got {type(model).__name__}")
        self.gap = resolve_gap(preset)
        if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
            raise InvalidInput(f"seed must be an integer >= 0, got {seed!r}")
        self.seed = int(seed)
        self.scene = scene or SceneConfig()
        self.fall_config = fall or FallConfig()
        self.ball_config = BallConfig()
        try:
            period = float(period)
        except (TypeError, ValueError) as exc:
            raise InvalidInput(f"period must be a number [s], got {period!r}") from exc
        if not (math.isfinite(period) and 0.001 <= period <= 0.1):
            raise InvalidInput(f"period must be a number in [0.001, 0.1] s, got {period!r}")
        substeps = math.ceil(period / self.scene.max_timestep - 1e-9)
        self.timestep = period / substeps
        self.period = period
        self._substeps = substeps
        spec = spec if spec is not None else build_spec(self.model, self.gap, self.scene,
                                                        self.ball_config)
        self.spec = spec
        self.mj_model = spec.compile()
        self.mj_model.opt.timestep = self.timestep
        self.mj_data = mujoco.MjData(self.mj_model)
        self.index = NaoIndex(self.mj_model)
        seeds = np.random.SeedSequence(self.seed).spawn(3)
        frames = frames if frames is not None else nao_frames(self.model)
        bodies = list(self.index.robot_bodies)
        self.model_error = apply_model_error(
            self.mj_model, bodies, self.gap, np.random.default_rng(seeds[0]),
            [frames.nao_axes[self.mj_model.body(b).name] for b in bodies])
        mujoco.mj_setConst(self.mj_model, self.mj_data)
        self.truth = TrueSensors(self.mj_model, self.index)
        self.servos = Servos(self.mj_model, self.index, self.gap.servo,
                             round(self.gap.lag.command_delay / self.timestep))
        self.safety_limits = SafetyLimits.for_model(self.model, period, lower=self.index.lower,
                                                    upper=self.index.upper)
        self.sensor_path = SensorPath(self.gap, self.truth, period, seeds[1], seeds[2])
        pivot = self.index.ball_pivot
        self._ball_pivot_pose = (self.mj_model.body_pos[pivot].copy(),
                                 self.mj_model.body_quat[pivot].copy())
        self._imu_index = self._imu_sensor_index()
        self._imu_sum = np.zeros(6)
        self.reset()

    @classmethod
    def from_urdf(cls, path: str | Path, preset: str | RealityGap = "thesis", seed: int = 0,
                  period: float = 0.01, model: NaoModel | None = None,
                  scene: SceneConfig | None = None) -> Self:
        """The same simulator on an external NAO description (URDF).

        The URDF must use NAOqi joint names and the ROS frames ``torso``, ``l_sole``,
        ``r_sole``; see :func:`naogait.sim.urdf.spec_from_urdf`.

        Raises:
            InvalidInput: the file is missing or lacks required joints or frames.
        """
        from naogait.sim.urdf import spec_from_urdf

        model = model if model is not None else NaoModel.default()
        gap = resolve_gap(preset)
        scene = scene or SceneConfig()
        spec, frames = spec_from_urdf(path, model, gap, scene)
        return cls(model, preset=gap, seed=seed, period=period, scene=scene, spec=spec,
                   frames=frames)

    # ------------------------------------------------------------------ state
    @property
    def time(self) -> float:
        """Simulation time [s]: control ticks times the period."""
        return self._tick * self.period

    @property
    def fallen(self) -> bool:
        """The robot has fallen (latched; see :class:`FallConfig`)."""
        return self._fall_time is not None

    @property
    def fall_time(self) -> float | None:
        """Time of the fall [s], ``None`` before any."""
        return self._fall_time

    @property
    def events(self) -> list[Event]:
        """Events since the last :meth:`reset`."""
        return list(self._events)

    @property
    def bad_commands(self) -> int:
        """Commands the command policy altered since the last :meth:`reset` (held or clipped)."""
        return self.command_safety.counts.altered

    @property
    def safety_counts(self) -> SafetyCounts:
        """What the command policy did since the last :meth:`reset`, by kind."""
        return self.command_safety.counts

    def reset(self, pose: Mapping[str, float] | np.ndarray | None = None) -> None:
        """Put the robot, standing on both flat feet, in ``pose``; clear every buffer.

        The torso is placed so that the soles are level, touch the floor and the point between
        the sole frames is at the world origin, heading along +x. The servos hold ``pose`` at
        :data:`~naogait.sim.servos.DEFAULT_STIFFNESS` until the first command arrives. The
        model fields a disturbance moves (the pendulum ball's pivot) are restored as built:
        the ball is out of play.

        Args:
            pose: Joint angles [rad] (mapping or (26,) NAOqi order); default the walking stance
                (``naogait.model.ik.walking_stance``). Clipped to the joint limits.

        Raises:
            InvalidInput: malformed ``pose``.
        """
        if pose is None:
            from naogait.model.ik import walking_stance

            pose = walking_stance(self.model)
        q = np.clip(joint_vector(pose), self.index.lower, self.index.upper)
        m, d = self.mj_model, self.mj_data
        mujoco.mj_resetData(m, d)
        ix = self.index
        d.qpos[ix.motor_qadr] = q
        d.qpos[ix.play_qadr[ix.has_play]] = 0.0
        self._place_on_floor()
        m.body_pos[ix.ball_pivot], m.body_quat[ix.ball_pivot] = self._ball_pivot_pose
        mujoco.mj_forward(m, d)
        self._tick = 0
        self.servos.reset(q.copy(), DEFAULT_STIFFNESS.copy())
        self.command_safety = CommandSafety(self.safety_limits)
        self.command_safety.reset(q, DEFAULT_STIFFNESS)  # the command in force
        self._events: list[Event] = []
        self._fall_time: float | None = None
        self._pushes: list[tuple[float, float, np.ndarray, float | None]] = []
        self.disturbance_state: dict[int, tuple[object, object]] = {}
        self.sensor_path.reset()
        self._frame: tuple[int, SensorFrame] | None = None
        self._contacts: tuple[int, FootContact] | None = None
        self._standing_height = float(d.xpos[ix.torso_body][2])

    def _place_on_floor(self) -> None:
        m, d = self.mj_model, self.mj_data
        ix = self.index
        qa = ix.root_qadr
        d.qpos[qa:qa + 3] = 0.0
        d.qpos[qa + 3:qa + 7] = (1.0, 0.0, 0.0, 0.0)
        mujoco.mj_kinematics(m, d)
        sole_rot = d.site_xmat[ix.sole_site["left"]].reshape(3, 3)
        rot = sole_rot.T  # torso orientation that makes the left sole level
        quat = np.empty(4)
        mujoco.mju_mat2Quat(quat, rot.reshape(-1))
        d.qpos[qa + 3:qa + 7] = quat
        mujoco.mj_kinematics(m, d)
        mid = 0.5 * (d.site_xpos[ix.sole_site["left"]] + d.site_xpos[ix.sole_site["right"]])
        d.qpos[qa:qa + 2] -= mid[:2]
        lowest = min(self.truth.sole_bottom(d, side) for side in ("left", "right"))
        d.qpos[qa + 2] -= lowest
        mujoco.mj_kinematics(m, d)

    # ------------------------------------------------------------------ backend interface
    def sensor_frame(self) -> SensorFrame:
        """The readings a controller gets this cycle, through the reality gap.

        See :mod:`naogait.sim.sensor_path`. Calling it again in the same cycle returns the
        same frame.
        """
        if self._frame is not None and self._frame[0] == self._tick:
            return self._frame[1]
        frame = self.sensor_path.read(self.mj_data, self.contacts(), self.time)
        self._frame = (self._tick, frame)
        return frame

    def apply(self, command: JointCommand) -> bool:
        """Send a joint command, through the command policy, into the command delay line.

        The policy (:class:`~naogait.command_safety.CommandSafety`, the same as the LoLA
        client's) holds the last safe command in place of one with a non-finite value, clips
        positions to the joint limits, limits each joint's step per cycle and clips stiffness
        to [0, 1]; the command it returns is sent. Each altered command is counted
        (:attr:`bad_commands`, :attr:`safety_counts`) and recorded as a ``"bad_command"``
        event saying what was done.

        Returns:
            True if the command passed unaltered.

        Raises:
            InvalidInput: ``command`` is not a :class:`~naogait.signals.JointCommand`.
        """
        if not isinstance(command, JointCommand):
            raise InvalidInput(f"command must be a JointCommand, got {type(command).__name__}")
        safety = self.command_safety
        safe = safety.filter(command)
        accepted = safe is command
        if not accepted:
            self.record_event("bad_command", safety.last_intervention)
        self.servos.send(self._tick * self._substeps, safe)
        return accepted

    def advance(self) -> None:
        """Simulate one control period; then update fall detection.

        The servo law (:meth:`~naogait.sim.servos.Servos.control`), the external forces
        (:meth:`add_torso_force`) and a physics step run ``period / timestep`` times. The gyro
        and the accelerometer deliver their mean over the period's physics steps, as an IMU's
        own low-pass and decimation filter does: a single physics step's value aliases the
        motion inside the period (with stiff servos the same slice of each cycle is seen
        every cycle, a bias of up to 0.4 m/s^2 and 0.44 deg/s while walking forward).
        """
        m, d = self.mj_model, self.mj_data
        step0 = self._tick * self._substeps
        qpos, ctrl = d.qpos, d.ctrl
        control = self.servos.control
        mj_step = mujoco.mj_step
        add = np.add
        sensordata, imu = d.sensordata, self._imu_index
        imu_sum = self._imu_sum  # gyro and accelerometer, (6,), summed over the steps
        imu_sum.fill(0.0)
        for k in range(self._substeps):
            step = step0 + k
            control(step, qpos, ctrl)
            if self._pushes:
                self._apply_torso_forces(step * self.timestep)
            mj_step(m, d)
            add(imu_sum, sensordata[imu], out=imu_sum)
        sensordata[imu] = np.divide(imu_sum, self._substeps, out=imu_sum)
        if self._pushes:
            d.xfrc_applied[self.index.torso_body] = 0.0
            self._pushes = []
        self._tick += 1
        if self._fall_time is None and self._detect_fall():
            self._fall_time = self.time
            self.record_event("fall", f"torso tilt {math.degrees(self.torso_tilt()):.0f} deg, "
                                      f"height {d.xpos[self.index.torso_body][2]:.3f} m")

    def _imu_sensor_index(self) -> slice | np.ndarray:
        """Where the gyro and the accelerometer are in ``sensordata``, gyro first.

        A slice (a view, no copy) when the accelerometer follows the gyro, as built.
        """
        g, a = self.index.gyro_adr, self.index.accel_adr
        if a == g + 3:
            return slice(g, g + 6)
        return np.r_[g:g + 3, a:a + 3]

    def _detect_fall(self) -> bool:
        cfg = self.fall_config
        d, ix = self.mj_data, self.index
        height = float(d.xpos[ix.torso_body, 2])
        # torso tilt (rotation_tilt of torso_rotation): acos of the rotation's zz entry
        tilt = math.acos(min(1.0, max(-1.0, float(d.site_xmat[ix.torso_site, 8]))))
        return tilt > cfg.tilt or height < cfg.height_fraction * self._standing_height

    def contacts(self) -> FootContact:
        """True foot contact state of the current cycle (cached per cycle)."""
        if self._contacts is None or self._contacts[0] != self._tick:
            self._contacts = (self._tick, self.truth.contacts(self.mj_data))
        return self._contacts[1]

    def torso_tilt(self) -> float:
        """Angle between the torso z axis and the vertical [rad]."""
        return rotation_tilt(self.truth.torso_rotation(self.mj_data))

    def torso_yaw(self) -> float:
        """Heading of the torso x axis in the world [rad]."""
        r = self.mj_data.site_xmat[self.index.torso_site]
        return math.atan2(r[3], r[0])

    def record_event(self, kind: str, detail: str = "") -> None:
        """Append an :class:`Event` at the current time."""
        self._events.append(Event(self.time, kind, detail))

    # ------------------------------------------------------------------ for disturbances
    def ball_parameters(self) -> tuple[float, float, float]:
        """Mass [kg], radius [m] and cord length [m] of the pendulum ball."""
        b = self.ball_config
        return b.mass, b.radius, b.cord_length

    def add_torso_force(self, force: np.ndarray, height: float | None, t0: float,
                        t1: float) -> None:
        """Apply ``force`` [N] (world) to the torso during ``[t0, t1)`` of the next period.

        The force acts at ``height`` [m] above the ground on the vertical through the torso
        CoM (``None``: at the CoM). It is given again each period it lasts; :meth:`advance`
        forgets it at the end of the period.
        """
        self._pushes.append((t0, t1, np.asarray(force, dtype=float), height))

    def _apply_torso_forces(self, t: float) -> None:
        """The torso wrench ``mjData.xfrc_applied`` of the forces acting at time ``t`` [s]."""
        d = self.mj_data
        torso = self.index.torso_body
        d.xfrc_applied[torso] = 0.0
        for t0, t1, force, height in self._pushes:
            if t0 - 1e-12 <= t < t1 - 1e-12:
                com = d.xipos[torso]
                point = com if height is None else np.array([com[0], com[1], height])
                d.xfrc_applied[torso, :3] += force
                d.xfrc_applied[torso, 3:] += np.cross(point - com, force)

    def robot_relocated(self) -> None:
        """The robot was moved outside the physics (placed by hand, e.g. tilted onto an edge).

        This cycle's readings are taken again from the new state, and the inertial board's
        angle filter restarts at the accelerometer angles, as after :meth:`reset`.
        """
        self._frame = None
        self._contacts = None
        self.sensor_path.restart_board()
