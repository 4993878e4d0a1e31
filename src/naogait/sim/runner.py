"""The simulated NAO as a backend: :class:`Simulation` and its result :class:`SimResult`.

One control cycle (``period``, 10 ms as on a NAOqi NAO) of :meth:`Simulation.run`:

1. disturbances act (:mod:`naogait.sim.disturbances`);
2. :meth:`Simulation.sensor_frame`: true sensors -> reality gap (calibration errors, noise,
   quantisation) -> sensor delay line -> :class:`~naogait.signals.SensorFrame`;
3. ``engine.tick(frame)`` -> :class:`~naogait.signals.JointCommand`;
4. :meth:`Simulation.apply`: a command with NaN or out-of-limit values is refused (the last
   good command is held and the event recorded), a good one enters the command delay line;
5. :meth:`Simulation.advance`: ``period / timestep`` physics steps; at each step the servo law
   ``tau = clip(kp (q_cmd - q_out), +-s tau_max)`` (``s`` the commanded stiffness; see
   :class:`~naogait.sim.gap.ServoConfig`) sets the motor torques from the delayed command and
   the joint output angles.

The low-level methods (:meth:`reset`, :meth:`sensor_frame`, :meth:`apply`, :meth:`advance`,
:attr:`time`, :attr:`fallen`) are the backend interface other clients (the LoLA peer) use.

Fall detection (:class:`FallConfig`): the robot has fallen once its torso's z axis is more than
60 degrees from the vertical or the torso origin is below half its standing height. 60 degrees
lets a tilt-and-release experiment start at the thesis' 45 degrees (6.3.1) without counting
as a fall; a NAO past 60 degrees cannot recover (it tips over its sole edge beyond about 21).
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar

import mujoco
import numpy as np

from naogait.errors import InvalidInput
from naogait.model.joints import JOINT_INDEX, JOINT_NAMES
from naogait.model.kinematics import joint_vector
from naogait.model.nao import NaoModel
from naogait.model.postures import WALKING_STIFFNESS
from naogait.signals import JointCommand, SensorFrame
from naogait.sim.builder import BallConfig, SceneConfig, apply_model_error, build_spec
from naogait.sim.disturbances import PendulumBall, Push, TiltRelease
from naogait.sim.gap import DelayLine, RealityGap, SensorErrors, quantize, resolve_gap
from naogait.sim.sensors import FootContact, NaoIndex, TrueSensors, roll_pitch, rotation_tilt

#: Stiffness the servos hold before the first command arrives, in NAOqi order: the walking
#: stiffness (:data:`naogait.model.postures.WALKING_STIFFNESS`, thesis 3.4.2).
DEFAULT_STIFFNESS = np.array([WALKING_STIFFNESS[n] for n in JOINT_NAMES])

_LIMIT_TOLERANCE = 1e-6  # [rad] slack on joint limits for commands clipped exactly to them
_HYP_R = JOINT_INDEX["RHipYawPitch"]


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
            ``"ball_caught"``, ``"tilt_release"``, ``"command"``.
        detail: Human-readable detail.
    """

    time: float
    kind: str
    detail: str = ""


@dataclass
class SimResult:
    """Outcome and log of one :meth:`Simulation.run`.

    Attributes:
        fell: The robot fell (see :class:`FallConfig`).
        fall_time: Time of the fall [s], ``None`` if it did not fall.
        duration: Simulated time [s] (shorter than asked if the run stopped after a fall).
        distance: Horizontal displacement of the torso from start to end [m].
        displacement: The same as a world (x, y) vector [m].
        forward_distance: Displacement along the initial heading [m].
        mean_velocity: ``distance / duration`` [m/s].
        gyro_std: Gait stability of thesis 6.2: ``sqrt(std(gx)^2 + std(gy)^2)`` of the raw gyro
            readings after the first ``min(5 s, duration / 2)`` [rad/s].
        com_error_rms: RMS horizontal distance between the true CoM and the engine's CoM
            reference before any fall [m]; NaN without telemetry.
        zmp_error_rms: RMS horizontal distance between the true ZMP (net contact CoP) and the
            engine's ZMP reference [m]; NaN without telemetry.
        max_sole_tilt: Largest tilt of the loaded sole before any fall [rad].
        bad_commands: Number of refused commands.
        events: What happened, in time order.
        log: Per-cycle arrays (see :meth:`Simulation.run`).
        preset: Reality-gap preset name.
        seed: Seed of the run.
        heading_change: Torso yaw at the end less at the start, unwrapped [rad] (before any
            fall; NaN without a log).
    """

    fell: bool
    fall_time: float | None
    duration: float
    distance: float
    displacement: np.ndarray
    forward_distance: float
    mean_velocity: float
    gyro_std: float
    com_error_rms: float
    zmp_error_rms: float
    max_sole_tilt: float
    bad_commands: int
    events: list[Event]
    log: dict[str, np.ndarray] = field(repr=False)
    preset: str = "thesis"
    seed: int = 0
    heading_change: float = math.nan

    def metrics(self) -> dict[str, Any]:
        """The scalar results as a JSON-ready dict (NaN -> ``None``)."""

        def num(x: float) -> float | None:
            return None if x is None or not math.isfinite(x) else float(x)

        return {
            "fell": bool(self.fell), "fall_time": num(self.fall_time) if self.fell else None,
            "distance": num(self.distance), "mean_velocity": num(self.mean_velocity),
            "gyro_std": num(self.gyro_std), "duration": num(self.duration),
            "preset": self.preset, "seed": int(self.seed),
            "forward_distance": num(self.forward_distance),
            "com_error_rms": num(self.com_error_rms), "zmp_error_rms": num(self.zmp_error_rms),
            "max_sole_tilt": num(self.max_sole_tilt), "bad_commands": int(self.bad_commands),
            "heading_change": num(self.heading_change),
        }  # fmt: skip

    def save_log(self, path: str | Path) -> Path:
        """Write the log, the metrics and the events to ``path`` (``.npz``)."""
        path = Path(path)
        if path.suffix != ".npz":
            path = path.with_suffix(path.suffix + ".npz") if path.suffix else \
                path.with_suffix(".npz")
        import json

        extra = {"metrics_json": np.array(json.dumps(self.metrics())),
                 "events_json": np.array(json.dumps([e.__dict__ for e in self.events]))}
        np.savez_compressed(path, **self.log, **extra)
        return path


class HoldPose:
    """The smallest controller: holds one pose at fixed stiffness.

    It has the engine interface ``run`` uses (``period``, ``command``, ``stand``, ``tick``,
    ``telemetry``, ``reset``) and stands in for the walking engine in standing tests and gap
    measurements.

    Args:
        pose: Joint angles [rad]: a mapping of NAOqi names (missing joints 0) or a (26,) array;
            ``None`` uses ``naogait.model.ik.walking_stance(model)``.
        model: NAO model for the default pose.
        stiffness: Stiffness per joint (26,) or one value; default :data:`DEFAULT_STIFFNESS`.
        period: Control period [s].
    """

    telemetry = None

    def __init__(self, pose: Mapping[str, float] | np.ndarray | None = None,
                 model: NaoModel | None = None, stiffness: float | np.ndarray | None = None,
                 period: float = 0.01) -> None:
        if pose is None:
            from naogait.model.ik import walking_stance

            pose = walking_stance(model or NaoModel.default())
        self.positions = joint_vector(pose)
        stiff = DEFAULT_STIFFNESS if stiffness is None else np.broadcast_to(
            np.asarray(stiffness, dtype=float), (len(JOINT_NAMES),))
        self.stiffness = np.array(stiff, dtype=float)
        self.period = float(period)

    def reset(self) -> None:
        """Nothing to forget."""

    def command(self, vx: float = 0.0, vy: float = 0.0, vtheta: float = 0.0) -> tuple:
        """Walking is not possible: every command is clipped to zero."""
        return (0.0, 0.0, 0.0)

    def stand(self) -> None:
        """Already standing."""

    def tick(self, frame: SensorFrame | None) -> JointCommand:
        """The held pose."""
        return JointCommand(self.positions, self.stiffness, "standing")


def _schedule(command: object) -> list[tuple[float, tuple[float, float, float] | None]]:
    """Normalise ``command`` to a time-sorted list of (time, (vx, vy, vtheta) or None)."""

    def vel(v: object, where: str) -> tuple[float, float, float] | None:
        if v is None:
            return None
        try:
            arr = np.asarray(v, dtype=float)
        except (TypeError, ValueError) as exc:
            raise InvalidInput(f"{where} must be (vx, vy, vtheta) or None, got {v!r}") from exc
        if arr.shape != (3,) or not np.all(np.isfinite(arr)):
            raise InvalidInput(f"{where} must be 3 finite numbers (vx [m/s], vy [m/s], "
                               f"vtheta [rad/s]) or None, got {v!r}")
        return (float(arr[0]), float(arr[1]), float(arr[2]))

    if command is None:
        return [(0.0, None)]
    if isinstance(command, Sequence | np.ndarray) and len(command) and all(
            isinstance(c, int | float | np.floating) for c in command):
        return [(0.0, vel(command, "command"))]
    if not isinstance(command, Iterable):
        raise InvalidInput(f"command must be (vx, vy, vtheta), a list of (time, (vx, vy, "
                           f"vtheta)) or None, got {command!r}")
    out = []
    for item in command:
        if not (isinstance(item, Sequence) and len(item) == 2):
            raise InvalidInput(f"command list entries must be (time, (vx, vy, vtheta)), "
                               f"got {item!r}")
        t = item[0]
        if not isinstance(t, int | float | np.floating) or not math.isfinite(t) or t < 0:
            raise InvalidInput(f"command time must be a finite number >= 0 [s], got {t!r}")
        out.append((float(t), vel(item[1], f"command at t={t}")))
    out.sort(key=lambda e: e[0])
    return out or [(0.0, None)]


class Simulation:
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

    Raises:
        InvalidInput: unknown preset, bad seed or period.
    """

    def __init__(self, model: NaoModel | None = None, preset: str | RealityGap = "thesis",
                 seed: int = 0, period: float = 0.01, *, scene: SceneConfig | None = None,
                 fall: FallConfig | None = None, spec: mujoco.MjSpec | None = None) -> None:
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
        self.model_error = apply_model_error(self.mj_model, list(self.index.robot_bodies),
                                             self.gap, np.random.default_rng(seeds[0]))
        mujoco.mj_setConst(self.mj_model, self.mj_data)
        self._calibration_seed = seeds[1]
        self._noise_seed = seeds[2]
        self.truth = TrueSensors(self.mj_model, self.index)
        ix = self.index
        self._servo_kp = self.gap.servo.kp
        self._gain_scaling = self.gap.servo.gain_follows_stiffness
        self._torque_limit = ix.torque_limit
        n_act = len(ix.actuated)
        if not np.array_equal(ix.actuator_id, np.arange(n_act)) or self.mj_model.nu != n_act:
            raise InvalidInput("model actuators must be the joint servos, in NAOqi order")
        self._servo_err = np.zeros(n_act)
        self._servo_q = np.zeros(n_act)
        # q_out (actuated joints) = selector @ qpos: motor angle plus play angle
        self._output_selector = np.zeros((n_act, self.mj_model.nq))
        self._output_selector[np.arange(n_act), ix.motor_qadr[ix.actuated]] = 1.0
        play_rows = np.nonzero(ix.has_play[ix.actuated])[0]
        self._output_selector[play_rows, ix.play_qadr[ix.actuated][play_rows]] = 1.0
        # Accepted command range: the joint limits with a little slack; RHipYawPitch is not a
        # motor (LHipYawPitch drives both), so any finite value passes.
        self._cmd_low = ix.lower - _LIMIT_TOLERANCE
        self._cmd_high = ix.upper + _LIMIT_TOLERANCE
        self._cmd_low[_HYP_R] = -np.inf
        self._cmd_high[_HYP_R] = np.inf
        self._ball_park = np.array(self.scene.ball_park, dtype=float)
        self.reset()

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_urdf(cls, path: str | Path, preset: str | RealityGap = "thesis", seed: int = 0,
                  period: float = 0.01, model: NaoModel | None = None,
                  scene: SceneConfig | None = None) -> Simulation:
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
        spec = spec_from_urdf(path, model, gap, scene)
        return cls(model, preset=gap, seed=seed, period=period, scene=scene, spec=spec)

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
    def ball_active(self) -> bool:
        """The pendulum ball is in play."""
        return self._ball_active

    def reset(self, pose: Mapping[str, float] | np.ndarray | None = None) -> None:
        """Put the robot, standing on both flat feet, in ``pose``; clear every buffer.

        The torso is placed so that the soles are level, touch the floor and the point between
        the sole frames is at the world origin, heading along +x. The servos hold ``pose`` at
        :data:`DEFAULT_STIFFNESS` until the first command arrives.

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
        self._park_ball_state()
        mujoco.mj_forward(m, d)
        self._tick = 0
        self._set_servo(q.copy(), DEFAULT_STIFFNESS.copy())
        self._commands: deque = deque()
        self._last_good: JointCommand | None = None
        self._bad_commands = 0
        self._events: list[Event] = []
        self._fall_time: float | None = None
        self._pushes: list[tuple[float, float, np.ndarray, float | None]] = []
        self._ball_active = False
        self._ball_impact_pending = False
        #: Per-run state of the disturbances (keyed by ``id(disturbance)``), cleared by reset.
        self.disturbance_state: dict[int, object] = {}
        self._errors = SensorErrors(self.gap, np.random.default_rng(self._calibration_seed))
        self._errors.rng = np.random.default_rng(self._noise_seed)
        n_delay = round(self.gap.lag.sensor_delay / self.period)
        self._sensor_line = DelayLine(n_delay)
        self._frame: tuple[int, SensorFrame] | None = None
        self._contacts: tuple[int, FootContact] | None = None
        self._angles: np.ndarray | None = None
        self._standing_height = float(d.xpos[ix.torso_body][2])
        self._start_position = d.xpos[ix.torso_body].copy()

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
        lowest = min(self._sole_bottom(side) for side in ("left", "right"))
        d.qpos[qa + 2] -= lowest
        mujoco.mj_kinematics(m, d)

    def _sole_bottom(self, side: str) -> float:
        """Lowest z of ``side``'s sole box corners [m] (after kinematics)."""
        m, d = self.mj_model, self.mj_data
        g = self.index.sole_geom[side]
        size = m.geom_size[g]
        rot = d.geom_xmat[g].reshape(3, 3)
        corners = np.array([[sx, sy, -1.0] for sx in (-1, 1) for sy in (-1, 1)]) * size
        return float(np.min(d.geom_xpos[g][2] + corners @ rot[2]))

    # ------------------------------------------------------------------ backend interface
    def sensor_frame(self) -> SensorFrame:
        """The readings a controller gets this cycle, through the reality gap.

        True values -> calibration errors and noise (:class:`~naogait.sim.gap.SensorErrors`),
        encoder quantisation -> sensor delay line (``sensor_delay`` rounded to whole periods).
        Calling it again in the same cycle returns the same frame.
        """
        if self._frame is not None and self._frame[0] == self._tick:
            return self._frame[1]
        d = self.mj_data
        tr = self.truth
        joints = quantize(tr.joint_positions(d), self.gap.servo.encoder_resolution)
        gyro, accel = self._errors.imu(tr.gyro(d), tr.accel(d))
        fsr = self._errors.fsr(self.contacts().fsr)
        angles = self._torso_angles(gyro, accel)
        joints, gyro, accel, fsr, angles = self._sensor_line.push(
            (joints, gyro, accel, fsr, angles))
        frame = SensorFrame(time=self.time, joint_positions=joints, gyro=gyro, accel=accel,
                            fsr=fsr, torso_angles=angles)
        self._frame = (self._tick, frame)
        return frame

    def _torso_angles(self, gyro: np.ndarray, accel: np.ndarray) -> np.ndarray:
        """Roll and pitch as the inertial board reports them [rad].

        A complementary filter of gyro and accelerometer with time constant
        ``imu.angle_time_constant``; the true angles when that is 0.
        """
        tau = self.gap.imu.angle_time_constant
        if tau <= 0.0:
            return np.array(roll_pitch(self.truth.torso_rotation(self.mj_data)))
        acc_roll = math.atan2(accel[1], accel[2])
        acc_pitch = math.atan2(-accel[0], math.hypot(accel[1], accel[2]))
        if self._angles is None:
            self._angles = np.array([acc_roll, acc_pitch])
            return self._angles.copy()
        roll, pitch = self._angles
        dt = self.period
        cp = max(math.cos(pitch), 1e-3)
        roll_rate = gyro[0] + (math.sin(roll) * gyro[1] + math.cos(roll) * gyro[2]) * \
            math.sin(pitch) / cp
        pitch_rate = math.cos(roll) * gyro[1] - math.sin(roll) * gyro[2]
        alpha = dt / (tau + dt)
        roll = (1 - alpha) * (roll + dt * roll_rate) + alpha * acc_roll
        pitch = (1 - alpha) * (pitch + dt * pitch_rate) + alpha * acc_pitch
        self._angles = np.array([roll, pitch])
        return self._angles.copy()

    def apply(self, command: JointCommand) -> bool:
        """Send a joint command through the command delay line.

        A command with a non-finite value, a position outside the joint limits (RHipYawPitch
        excepted: one motor, driven by LHipYawPitch) or a stiffness outside [0, 1] is refused:
        the last good command is sent again (none before the first good one) and a
        ``"bad_command"`` event is recorded.

        Returns:
            True if the command was accepted.

        Raises:
            InvalidInput: ``command`` is not a :class:`~naogait.signals.JointCommand`.
        """
        if not isinstance(command, JointCommand):
            raise InvalidInput(f"command must be a JointCommand, got {type(command).__name__}")
        problem = self._command_problem(command)
        if problem:
            self._bad_commands += 1
            self.record_event("bad_command", problem)
            if self._last_good is None:
                return False
            command = self._last_good
            accepted = False
        else:
            self._last_good = command
            accepted = True
        self._commands.append((self._tick * self._substeps + round(
            self.gap.lag.command_delay / self.timestep), command.positions,
            command.stiffness))
        return accepted

    def _command_problem(self, command: JointCommand) -> str:
        """Empty string for a good command, else what is wrong with it."""
        pos, stiff = command.positions, command.stiffness
        # NaN fails every comparison, so these two checks also catch non-finite values.
        if np.all((pos >= self._cmd_low) & (pos <= self._cmd_high)) and \
                np.all((stiff >= 0.0) & (stiff <= 1.0)):
            return ""
        if not command.is_finite():
            bad = [JOINT_NAMES[i] for i in np.nonzero(~(np.isfinite(pos) & np.isfinite(stiff)))[0]]
            return f"non-finite values for {', '.join(bad)}"
        out = (pos < self._cmd_low) | (pos > self._cmd_high)
        if np.any(out):
            bad = [f"{JOINT_NAMES[i]}={pos[i]:.4f}" for i in np.nonzero(out)[0]]
            return f"outside joint limits: {', '.join(bad)}"
        bad = [f"{JOINT_NAMES[i]}={stiff[i]:.3f}" for i in
               np.nonzero((stiff < 0.0) | (stiff > 1.0))[0]]
        return f"stiffness outside [0, 1]: {', '.join(bad)}"

    def advance(self) -> None:
        """Simulate one control period; then update fall detection.

        The servo law and a physics step run ``period / timestep`` times. The gyro and the
        accelerometer deliver their mean over the period's physics steps, as an IMU's own
        low-pass and decimation filter does: a single physics step's value aliases the
        motion inside the period (with stiff servos the same slice of each cycle is seen
        every cycle, a bias of up to 0.4 m/s^2 and 0.44 deg/s while walking forward).
        """
        m, d = self.mj_model, self.mj_data
        ix = self.index
        step0 = self._tick * self._substeps
        torso = ix.torso_body
        qpos, ctrl = d.qpos, d.ctrl
        q_out, err = self._servo_q, self._servo_err
        select = self._output_selector
        sensordata = d.sensordata
        gyro = slice(ix.gyro_adr, ix.gyro_adr + 3)
        accel = slice(ix.accel_adr, ix.accel_adr + 3)
        gyro_sum = np.zeros(3)
        accel_sum = np.zeros(3)
        for k in range(self._substeps):
            step = step0 + k
            queue = self._commands
            if queue and queue[0][0] <= step:
                while queue and queue[0][0] <= step:
                    _, pos, stiff = queue.popleft()
                self._set_servo(pos, stiff)
            # servo law on the output angles (motor + play): tau = clip(kp (q_cmd - q_out))
            np.dot(select, qpos, out=q_out)
            np.subtract(self._target_act, q_out, out=err)
            err *= self._kp_act
            np.clip(err, self._neg_limit_act, self._limit_act, out=ctrl)
            if self._pushes:
                t = step * self.timestep
                d.xfrc_applied[torso] = 0.0
                for t0, t1, force, height in self._pushes:
                    if t0 - 1e-12 <= t < t1 - 1e-12:
                        com = d.xipos[torso]
                        point = com if height is None else np.array([com[0], com[1], height])
                        d.xfrc_applied[torso, :3] += force
                        d.xfrc_applied[torso, 3:] += np.cross(point - com, force)
            mujoco.mj_step(m, d)
            gyro_sum += sensordata[gyro]
            accel_sum += sensordata[accel]
        sensordata[gyro] = gyro_sum / self._substeps
        sensordata[accel] = accel_sum / self._substeps
        if self._pushes:
            d.xfrc_applied[torso] = 0.0
            self._pushes = []
        self._tick += 1
        if self._fall_time is None and self._detect_fall():
            self._fall_time = self.time
            self.record_event("fall", f"torso tilt {math.degrees(self.torso_tilt()):.0f} deg, "
                                      f"height {self.mj_data.xpos[torso][2]:.3f} m")

    def _set_servo(self, positions: np.ndarray, stiffness: np.ndarray) -> None:
        """New servo set points: target angles and per-joint gain and torque limit."""
        act = self.index.actuated
        self._target = positions
        self._stiffness = stiffness
        s = stiffness[act]
        self._target_act = positions[act].copy()
        self._limit_act = s * self._torque_limit
        self._neg_limit_act = -self._limit_act
        self._kp_act = self._servo_kp * s if self._gain_scaling else \
            np.full(len(act), self._servo_kp)

    def _detect_fall(self) -> bool:
        cfg = self.fall_config
        height = float(self.mj_data.xpos[self.index.torso_body][2])
        return self.torso_tilt() > cfg.tilt or height < cfg.height_fraction * \
            self._standing_height

    def contacts(self) -> FootContact:
        """True foot contact state of the current cycle (cached per cycle)."""
        if self._contacts is None or self._contacts[0] != self._tick:
            self._contacts = (self._tick, self.truth.contacts(self.mj_data))
        return self._contacts[1]

    # ------------------------------------------------------------------ helpers for disturbances
    def torso_tilt(self) -> float:
        """Angle between the torso z axis and the vertical [rad]."""
        return rotation_tilt(self.truth.torso_rotation(self.mj_data))

    def torso_yaw(self) -> float:
        """Heading of the torso x axis in the world [rad]."""
        r = self.mj_data.xmat[self.index.torso_body]
        return math.atan2(r[3], r[0])

    def record_event(self, kind: str, detail: str = "") -> None:
        """Append an :class:`Event` at the current time."""
        self._events.append(Event(self.time, kind, detail))

    def first_event_time(self, kind: str) -> float | None:
        """Time of the first event of ``kind`` since reset, or ``None``."""
        for e in self._events:
            if e.kind == kind:
                return e.time
        return None

    def add_torso_force(self, force: np.ndarray, height: float | None, t0: float,
                        t1: float) -> None:
        """Apply ``force`` [N] (world) to the torso during ``[t0, t1)`` of the next period.

        The force acts at ``height`` [m] above the ground on the vertical through the torso
        CoM (``None``: at the CoM).
        """
        self._pushes.append((t0, t1, np.asarray(force, dtype=float), height))

    def ball_parameters(self) -> tuple[float, float, float]:
        """Mass [kg], radius [m] and cord length [m] of the pendulum ball."""
        b = self.ball_config
        return b.mass, b.radius, b.cord_length

    def release_ball(self, travel_yaw: float, height: float, angle: float) -> None:
        """Hang the pendulum by the torso and release it at rest from ``angle`` [rad].

        Its lowest point touches the torso at ``height`` [m] and it swings along the world
        heading ``travel_yaw`` [rad].
        """
        m, d = self.mj_model, self.mj_data
        ix = self.index
        _, radius, length = self.ball_parameters()
        u = np.array([math.cos(travel_yaw), math.sin(travel_yaw), 0.0])
        rot = d.xmat[ix.torso_body].reshape(3, 3)
        box = self.scene.torso_box
        centre_t = np.array([(box[0] + box[1]) / 2, (box[2] + box[3]) / 2, (box[4] + box[5]) / 2])
        half = np.array([(box[1] - box[0]) / 2, (box[3] - box[2]) / 2, (box[5] - box[4]) / 2])
        u_t = rot.T @ u
        reach = float(np.abs(u_t) @ half)
        surface = d.xpos[ix.torso_body] + rot @ centre_t - reach * u
        lowest = surface - radius * u
        pivot = np.array([lowest[0], lowest[1], height + length])
        m.body_pos[ix.ball_pivot] = pivot
        m.body_quat[ix.ball_pivot] = (math.cos(travel_yaw / 2), 0.0, 0.0,
                                      math.sin(travel_yaw / 2))
        d.qpos[ix.ball_qadr] = angle
        d.qvel[ix.ball_dof] = 0.0
        self._ball_active = True
        self._ball_impact_pending = True
        mujoco.mj_kinematics(m, d)

    def park_ball(self) -> None:
        """Take the pendulum ball out of play."""
        self._park_ball_state()
        self._ball_active = False

    def _park_ball_state(self) -> None:
        m, d = self.mj_model, self.mj_data
        ix = self.index
        m.body_pos[ix.ball_pivot] = self._ball_park
        m.body_quat[ix.ball_pivot] = (1.0, 0.0, 0.0, 0.0)
        d.qpos[ix.ball_qadr] = 0.0
        d.qvel[ix.ball_dof] = 0.0

    def tilt_about_edge(self, axis: str, edge: str, angle: float) -> None:
        """Rotate the whole robot by ``angle`` [rad] about a sole edge on the floor.

        The edge is the outer edge of the ``edge`` sole (axis ``"roll"``) or the toe or heel
        line (axis ``"pitch"``).
        """
        m, d = self.mj_model, self.mj_data
        ix = self.index
        mujoco.mj_kinematics(m, d)
        foot = self.model.foot
        if axis == "roll":
            side = edge
            p, r = self.truth.sole_pose(d, side)
            point = p + r @ np.array([0.0, foot.outer_edge_y(side), 0.0])
            direction = r[:, 0]
            sign = -1.0 if side == "left" else 1.0
        else:
            pl, rl = self.truth.sole_pose(d, "left")
            x = foot.toe_x if edge == "front" else foot.heel_x
            point = pl + rl @ np.array([x, 0.0, 0.0])
            direction = rl[:, 1]
            sign = 1.0 if edge == "front" else -1.0
        point = point.copy()
        point[2] = 0.0
        rot = _axis_angle(direction, sign * angle)
        qa = ix.root_qadr
        pos = d.qpos[qa:qa + 3].copy()
        d.qpos[qa:qa + 3] = point + rot @ (pos - point)
        quat_r = np.empty(4)
        mujoco.mju_mat2Quat(quat_r, rot.reshape(-1))
        quat = np.empty(4)
        mujoco.mju_mulQuat(quat, quat_r, d.qpos[qa + 3:qa + 7].copy())
        d.qpos[qa + 3:qa + 7] = quat
        mujoco.mj_forward(m, d)
        lowest = min(self._sole_bottom(s) for s in ("left", "right"))
        d.qpos[qa + 2] -= lowest
        mujoco.mj_forward(m, d)
        self._frame = None
        self._contacts = None
        self._angles = None

    # ------------------------------------------------------------------ the closed loop
    def run(self, engine: Any, duration: float, command: object = None,
            disturbances: Sequence[Push | PendulumBall | TiltRelease] = (),
            video: str | Path | None = None, log: str | Path | None = None,
            progress: bool = False, pose: Mapping[str, float] | np.ndarray | None = None,
            stop_after_fall: float = 1.0,
            on_cycle: Callable[[Simulation, SensorFrame, JointCommand], None] | None = None,
            ) -> SimResult:
        """Run ``engine`` in closed loop for ``duration`` seconds.

        Args:
            engine: A walking engine (``period``, ``command(vx, vy, vtheta)``, ``stand()``,
                ``tick(frame) -> JointCommand``, optional ``telemetry`` and ``reset()``).
            duration: Simulated time [s] (> 0).
            command: ``(vx, vy, vtheta)`` [m/s, m/s, rad/s] from t = 0, a list of
                ``(time, (vx, vy, vtheta))`` or ``None`` (stand; also as a list entry).
            disturbances: :class:`Push`, :class:`PendulumBall`, :class:`TiltRelease`.
            video: MP4 path: render the ``follow`` camera at 30 fps.
            log: ``.npz`` path for the log.
            progress: Show a progress bar.
            pose: Initial pose (default: the engine's ``stance`` if it has one, else the
                walking stance).
            stop_after_fall: Keep simulating this long after a fall, then stop [s].
            on_cycle: Called every cycle after ``apply`` with (sim, frame, command).

        Returns:
            The :class:`SimResult`. Its ``log`` holds per-cycle arrays: ``time``;
            ``walk_command`` (vx, vy, vtheta); ``cmd_positions``, ``cmd_stiffness`` (what the
            engine sent); ``meas_joints``, ``meas_gyro``, ``meas_accel``, ``meas_fsr``,
            ``meas_torso_angles`` (the frame the engine received); ``true_joints`` (output
            angles), ``motor_joints``, ``true_gyro``, ``true_accel``, ``true_fsr``,
            ``torso_pos``, ``torso_rpy``, ``com``, ``zmp`` (net CoP), ``cop_left``,
            ``cop_right`` (world), ``foot_force`` (2,), ``sole_tilt`` (2,), ``sole_pos``
            (2, 3), ``com_ref``, ``zmp_ref`` (engine telemetry, NaN if none), ``support``
            (0 left, 1 right, -1 unknown), ``fallen``.

        Raises:
            InvalidInput: bad duration, command, disturbance, or an engine period that differs
                from the simulation's.
        """
        try:
            duration = float(duration)
        except (TypeError, ValueError) as exc:
            raise InvalidInput(f"duration must be a number [s], got {duration!r}") from exc
        if not math.isfinite(duration) or duration <= 0.0:
            raise InvalidInput(f"duration must be a finite positive number [s], got {duration}")
        schedule = _schedule(command)
        disturbances = list(disturbances)
        for dist in disturbances:
            if not isinstance(dist, Push | PendulumBall | TiltRelease):
                raise InvalidInput(f"disturbances must be Push, PendulumBall or TiltRelease, "
                                   f"got {type(dist).__name__}")
        engine_period = getattr(engine, "period", self.period)
        if abs(float(engine_period) - self.period) > 1e-9:
            raise InvalidInput(f"engine.period {engine_period} s differs from the simulation's "
                               f"period {self.period} s")
        if pose is None:
            pose = getattr(engine, "stance", None)  # the engine's own standing pose, if any
        self.reset(pose)
        if callable(getattr(engine, "reset", None)):
            engine.reset()
        for dist in disturbances:
            dist.start(self)
        n = max(1, round(duration / self.period))
        logger = _Log(n, self)
        recorder = None
        if video is not None:
            from naogait.sim.video import VideoRecorder

            recorder = VideoRecorder(self, video)
        bar = None
        if progress:
            from tqdm import tqdm

            bar = tqdm(total=n, unit="cycle", desc="simulating", leave=False)
        next_cmd = 0
        walk = np.zeros(3)
        start = self.mj_data.xpos[self.index.torso_body].copy()
        heading0 = self.torso_yaw()
        try:
            for k in range(n):
                while next_cmd < len(schedule) and schedule[next_cmd][0] <= self.time + 1e-9:
                    vel = schedule[next_cmd][1]
                    if vel is None:
                        engine.stand()
                        walk = np.zeros(3)
                    else:
                        clipped = engine.command(*vel)
                        if hasattr(clipped, "as_tuple"):
                            clipped = clipped.as_tuple()
                        walk = np.array(clipped if clipped is not None else vel, dtype=float)
                    self.record_event("command", "stand" if vel is None else
                                      f"vx={vel[0]:.3g} vy={vel[1]:.3g} vtheta={vel[2]:.3g}")
                    next_cmd += 1
                for dist in disturbances:
                    dist.before_cycle(self)
                frame = self.sensor_frame()
                cmd = engine.tick(frame)
                self.apply(cmd)
                if on_cycle is not None:
                    on_cycle(self, frame, cmd)
                logger.record(k, self, frame, cmd, walk, getattr(engine, "telemetry", None))
                self.advance()
                if self._ball_impact_pending and self.contacts().ball_contact:
                    self._ball_impact_pending = False
                    self.record_event("ball_impact", "")
                if recorder is not None:
                    recorder.maybe_capture(self.time)
                if bar is not None:
                    bar.update(1)
                if self.fallen and self.time >= self._fall_time + stop_after_fall - 1e-9:
                    logger.truncate(k + 1)
                    break
        finally:
            if bar is not None:
                bar.close()
            if recorder is not None:
                recorder.close()
        result = self._result(logger.arrays(), start, heading0)
        if log is not None:
            result.save_log(log)
        return result

    def _result(self, log: dict[str, np.ndarray], start: np.ndarray, heading0: float
                ) -> SimResult:
        end = self.mj_data.xpos[self.index.torso_body]
        disp = (end - start)[:2].copy()
        duration = self.time
        t = log["time"]
        before_fall = t < (self._fall_time if self._fall_time is not None else np.inf)
        discard = min(5.0, 0.5 * duration)
        keep = t >= discard
        if np.count_nonzero(keep) >= 2:
            g = log["meas_gyro"][keep]
            gyro_std = float(math.sqrt(np.var(g[:, 0]) + np.var(g[:, 1])))
        else:
            gyro_std = math.nan
        com_err = _rms_xy(log["com"][before_fall], log["com_ref"][before_fall])
        zmp_err = _rms_xy(log["zmp"][before_fall], log["zmp_ref"][before_fall])
        ff = log["foot_force"][before_fall]
        tilt = log["sole_tilt"][before_fall]
        if len(ff):
            loaded = np.where(ff[:, 0] >= ff[:, 1], tilt[:, 0], tilt[:, 1])
            max_tilt = float(np.max(loaded))
        else:
            max_tilt = math.nan
        yaw = np.unwrap(log["torso_rpy"][before_fall, 2]) if len(t) else np.empty(0)
        heading_change = float(yaw[-1] - yaw[0]) if len(yaw) >= 2 else math.nan
        return SimResult(
            fell=self.fallen, fall_time=self._fall_time, duration=duration,
            distance=float(np.hypot(*disp)), displacement=disp,
            forward_distance=float(disp @ [math.cos(heading0), math.sin(heading0)]),
            mean_velocity=float(np.hypot(*disp) / duration) if duration > 0 else math.nan,
            gyro_std=gyro_std, com_error_rms=com_err, zmp_error_rms=zmp_err,
            max_sole_tilt=max_tilt, bad_commands=self._bad_commands, events=self.events,
            log=log, preset=self.gap.name, seed=self.seed,
            heading_change=heading_change)  # fmt: skip


def _rms_xy(true: np.ndarray, ref: np.ndarray) -> float:
    ok = np.all(np.isfinite(true[:, :2]), axis=1) & np.all(np.isfinite(ref[:, :2]), axis=1)
    if not np.any(ok):
        return math.nan
    diff = true[ok, :2] - ref[ok, :2]
    return float(math.sqrt(np.mean(np.sum(diff**2, axis=1))))


def _axis_angle(axis: np.ndarray, angle: float) -> np.ndarray:
    axis = np.asarray(axis, dtype=float)
    axis = axis / np.linalg.norm(axis)
    x, y, z = axis
    c, s = math.cos(angle), math.sin(angle)
    v = 1.0 - c
    return np.array([[c + x * x * v, x * y * v - z * s, x * z * v + y * s],
                     [y * x * v + z * s, c + y * y * v, y * z * v - x * s],
                     [z * x * v - y * s, z * y * v + x * s, c + z * z * v]])  # fmt: skip


_TELEMETRY_COM = ("com_reference", "com_ref", "com_target", "com")
_TELEMETRY_ZMP = ("zmp_reference", "zmp_ref", "zmp_target", "zmp")
_TELEMETRY_SUPPORT = ("support", "support_side", "support_foot")


class _Log:
    """Per-cycle arrays of a run.

    Raw state is stored each cycle, derived signals are computed once at the end (vectorised).
    """

    _SHAPES: ClassVar[dict[str, tuple[int, ...]]] = {
        "time": (), "walk_command": (3,), "cmd_positions": (26,), "cmd_stiffness": (26,),
        "meas_joints": (26,), "meas_gyro": (3,), "meas_accel": (3,), "meas_fsr": (8,),
        "meas_torso_angles": (2,), "true_fsr": (8,), "torso_pos": (3,), "torso_xmat": (9,),
        "zmp": (3,), "cop_left": (3,), "cop_right": (3,), "foot_force": (2,),
        "sole_zz": (2,), "sole_pos": (2, 3), "com_ref": (3,), "zmp_ref": (3,), "support": (),
        "fallen": (),
    }  # fmt: skip

    def __init__(self, n: int, sim: Simulation) -> None:
        self.n = n
        self.sim = sim
        self.a = {k: np.full((n, *s), np.nan) for k, s in self._SHAPES.items()}
        self.qpos = np.empty((n, sim.mj_model.nq))
        self.sensordata = np.empty((n, sim.mj_model.nsensordata))
        self._telemetry_names: tuple[str | None, str | None, str | None] | None = None

    def record(self, k: int, sim: Simulation, frame: SensorFrame, cmd: JointCommand,
               walk: np.ndarray, telemetry: object) -> None:
        a = self.a
        d = sim.mj_data
        ix = sim.index
        contact = sim.contacts()
        self.qpos[k] = d.qpos
        self.sensordata[k] = d.sensordata
        a["time"][k] = sim.time
        a["walk_command"][k] = walk
        a["cmd_positions"][k] = cmd.positions
        a["cmd_stiffness"][k] = cmd.stiffness
        a["meas_joints"][k] = frame.joint_positions
        a["meas_gyro"][k] = frame.gyro
        a["meas_accel"][k] = frame.accel
        a["meas_fsr"][k] = frame.fsr
        a["meas_torso_angles"][k] = frame.torso_angles
        a["true_fsr"][k] = contact.fsr
        a["torso_pos"][k] = d.xpos[ix.torso_body]
        a["torso_xmat"][k] = d.xmat[ix.torso_body]
        a["zmp"][k] = contact.zmp_world
        a["cop_left"][k] = contact.cop_world[0]
        a["cop_right"][k] = contact.cop_world[1]
        a["foot_force"][k] = contact.force
        sites = sim.truth._sole_sites
        a["sole_pos"][k] = d.site_xpos[sites, :]
        a["sole_zz"][k] = d.site_xmat[sites, 8]
        if telemetry is not None:
            if self._telemetry_names is None:
                self._telemetry_names = (
                    next((n for n in _TELEMETRY_COM if getattr(telemetry, n, None) is not None),
                         None),
                    next((n for n in _TELEMETRY_ZMP if getattr(telemetry, n, None) is not None),
                         None),
                    next((n for n in _TELEMETRY_SUPPORT
                          if getattr(telemetry, n, None) is not None), None))
            com_name, zmp_name, support_name = self._telemetry_names
            if com_name is not None:
                v = np.asarray(getattr(telemetry, com_name), dtype=float).ravel()
                a["com_ref"][k, :min(3, v.size)] = v[:3]
            if zmp_name is not None:
                v = np.asarray(getattr(telemetry, zmp_name), dtype=float).ravel()
                a["zmp_ref"][k, :min(3, v.size)] = v[:3]
            if support_name is not None:
                side = getattr(telemetry, support_name)
                a["support"][k] = _SUPPORT_CODE.get(str(getattr(side, "value", side)), -1)
        a["fallen"][k] = float(sim.fallen)

    def truncate(self, n: int) -> None:
        self.n = n

    def arrays(self) -> dict[str, np.ndarray]:
        n = self.n
        sim = self.sim
        ix = sim.index
        out = {k: v[:n] for k, v in self.a.items()}
        qpos = self.qpos[:n]
        sd = self.sensordata[:n]
        out["motor_joints"] = qpos[:, ix.motor_qadr]
        true = out["motor_joints"].copy()
        true[:, ix.has_play] += qpos[:, ix.play_qadr[ix.has_play]]
        out["true_joints"] = true
        out["true_gyro"] = sd[:, ix.gyro_adr:ix.gyro_adr + 3]
        out["true_accel"] = sd[:, ix.accel_adr:ix.accel_adr + 3]
        out["com"] = sd[:, ix.com_adr:ix.com_adr + 3]
        r = out.pop("torso_xmat").reshape(n, 3, 3)
        out["torso_rpy"] = np.column_stack([
            np.arctan2(r[:, 2, 1], r[:, 2, 2]), np.arcsin(np.clip(-r[:, 2, 0], -1.0, 1.0)),
            np.arctan2(r[:, 1, 0], r[:, 0, 0])])
        out["sole_tilt"] = np.arccos(np.clip(out.pop("sole_zz"), -1.0, 1.0))
        out["fallen"] = out["fallen"] > 0.5
        out["support"] = np.nan_to_num(out["support"], nan=-1.0).astype(np.int8)
        return out


_SUPPORT_CODE = {"left": 0, "right": 1}
