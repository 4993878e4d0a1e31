"""The reality gap: what separates the simulated NAO from a perfect model (thesis 3.3-3.4).

The thesis' open-loop gait walked in simulation and failed on the real robot; chapter 3
measured why. :class:`RealityGap` gathers every effect, each a named parameter with its source,
in small frozen configs:

* :class:`LagConfig`: transport delays. With the sampling cycle and the servo's own response
  they make the 40 ms the thesis measured between a 2 Hz command and the joint reading
  (3.4.1, Fig. 3.8), on an unloaded and on a loaded joint.
* :class:`ServoConfig`: position servos built from the joint motors (:mod:`naogait.sim.motors`):
  a proportional loop on the motor boards whose gain is the boards' duty per radian times each
  joint's stall torque, the motors' back-EMF as damping, NAOqi's stiffness as a cap on the
  duty (``shared/nao/servos.md``).
* :class:`BacklashConfig`: gear play in the leg joints, an unactuated hinge in series with
  each joint with friction inside; 10 degrees of torso pitch and 4 of roll when the robot is
  pushed (3.4.2, Fig. 3.9).
* :class:`ImuConfig`: accelerometer quantised at 0.175 m/s^2 with offset and gain error
  (3.3.2, Fig. 3.4), gyro with offset, noise and 5 % gain error (3.3.3).
* :class:`FsrConfig`: FSRs noisy and uneven per sensor, fine for contact, useless for the CoP
  (3.3.1, Figs. 3.2-3.3).
* :class:`ModelErrorConfig`: the simulated body differs from the controller's ``NaoModel``
  (link masses and CoMs), seeded.
* :class:`ContactConfig`: the soles' shape and rubber.

Presets: :func:`thesis` (default): the thesis' robot, identified on its hardware measurements
and open-loop results (``docs/plant-identification.md``, ``naogait identify``); :func:`worn`:
the simulated robot as it was before the identification; :func:`harsh`: harsher than
``thesis`` (assumed scalings); :func:`ideal`: every effect off. Values without a measured
source are marked "assumed" or "fitted" (with the target and the plausible range) in their
comment; none was set from a closed-loop result.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field, replace

import numpy as np

from naogait.errors import InvalidInput
from naogait.physics import GRAVITY
from naogait.sim.readings import usual_constants

_DEG = math.pi / 180.0


@dataclass(frozen=True)
class LagConfig:
    """Transport delays between the controller and the joints.

    Attributes:
        command_delay: Time from a command leaving the controller to its reaching the servo
            [s]. One 10 ms DCM cycle: the DCM applies a command in the cycle after it is
            written (thesis 3.4.1 setup; SPL teams report about 3 LoLA frames from request to
            measured execution on V6, ``shared/nao/servos.md``).
        sensor_delay: Age of the readings a controller receives [s]: one control cycle, the
            readings of a cycle are sampled before the middleware update (thesis 3.4.1). Rounded
            to whole control periods.
    """

    command_delay: float = 0.010
    sensor_delay: float = 0.010


@dataclass(frozen=True)
class ServoConfig:
    """Joint position servo: ``tau = clip(kp (q_cmd - q_fb), -s tau_max, s tau_max) - D w``.

    ``s`` is the commanded NAOqi stiffness (0..1): a fraction of the maximum torque. NAOqi
    documents stiffness as a torque limitation: the joint reaches its target unless that needs
    more torque than the limit (``shared/nao/servos.md``), so the proportional gain of the motor
    board's loop stays ``kp`` and only the limit scales (``gain_follows_stiffness`` switches to
    ``s kp`` as well). ``q_fb`` is the angle the board regulates (``feedback``); the encoders
    the engine reads always measure the joint output, after the gear play. ``D w`` is the
    damping on the motor side, ``w`` the motor-side joint rate. Per-joint values follow from
    the joint motors (:mod:`naogait.sim.motors`).

    Attributes:
        kp: Proportional gain at stiffness 1 [N m/rad], the same on every joint, used when
            ``board_gain`` is ``None``: 21.1, identified on a NAO V6 by HULKs
            (``shared/nao/servos.md``; the ``worn`` preset).
        board_gain: The motor boards' proportional gain ``c`` [1/rad] (duty per radian of
            error): each joint's gain is ``c`` times its stall torque (``motors`` eq. 1);
            ``None`` uses ``kp`` on every joint. 12/rad (full duty at 4.8 degrees of error),
            fitted to the 40 ms lag of the unloaded head yaw and of a loaded knee (thesis
            3.4.1) in the plausible range 2.5-20/rad (2.5: HULKs' 21.1 N m/rad on a pitch
            joint; 20: full duty at 3 degrees): knees, hip and ankle pitch 102 N m/rad, hip
            and ankle roll 157, head yaw 26 (``docs/plant-identification.md``).
        torque_limit: Torque at stiffness 1 [N m], capped per joint by the joint stall torque
            from the V6 datasheet (``motor_V6_datasheet``) when ``cap_at_stall_torque``:
            unbounded, so the cap is the stall torque itself (NAOqi's stiffness caps the
            duty, ``motors`` eq. 1). HULKs' uniform 5 N m (``worn``) is below the leg
            motors' 8.5-13 N m.
        damping: Viscous damping on the motor side [N m s/rad], the same on every joint;
            ``None`` (default): each joint's back-EMF damping ``tau_s / w_0`` from its motor
            (``motors`` eq. 1): 1.22 on the pitch joints of the legs, close to HULKs'
            identified 1.084, 2.89 on the roll joints, 0.29 on the head yaw.
        armature: Rotor inertia reflected through the gear [kg m^2]. Order of a 22 mm coreless
            motor's rotor (about 3 g cm^2, assumed) times the leg gear ratio squared (130.85^2,
            datasheet).
        frictionloss: Dry friction of the gear train [N m] (HULKs identification).
        feedback: The angle the motor board regulates: ``"output"``, the joint output behind
            the play (what the encoders read), or ``"motor"`` (default), the motor side of the
            play. Identified: a servo stiff enough for the measured lag that regulates the
            output behind the measured play hunts around it (the standing robot sways by 3
            degrees at 1.4 Hz), which the real robot does not (its gyro offset is calibrated
            on the still robot, thesis 5.2); regulating the motor side it stands still.
        encoder_resolution: Joint reading quantum [rad]: 12-bit magnetic rotary encoders,
            2 pi / 4096 (V6 datasheet, ``other_sensor_frames.encoders``); 0 for exact readings.
        cap_at_stall_torque: Cap ``torque_limit`` per joint at the datasheet stall torque.
        gain_follows_stiffness: Scale the gain with stiffness too (``s kp``). Off by default:
            NAOqi defines stiffness as a torque limit. With it on, the walking stance held at
            leg stiffness 0.7 sags 15 degrees backwards and, with the gear play, falls.
    """

    kp: float = 21.1
    board_gain: float | None = 12.0
    torque_limit: float = math.inf
    damping: float | None = None
    armature: float = 0.005
    frictionloss: float = 0.03
    feedback: str = "motor"
    encoder_resolution: float = 2.0 * math.pi / 4096.0
    gain_follows_stiffness: bool = False
    cap_at_stall_torque: bool = True

    def __post_init__(self) -> None:
        if self.feedback not in ("output", "motor"):
            raise InvalidInput(f"ServoConfig.feedback must be 'output' or 'motor', got "
                               f"{self.feedback!r}")  # fmt: skip


@dataclass(frozen=True)
class BacklashConfig:
    """Gear play, split evenly over the joints of each chain of one leg (thesis 3.4.2).

    Attributes:
        pitch_chain: Total play of HipPitch + KneePitch + AnklePitch [rad]: 9 degrees, fitted
            so that the standing robot pushed back and forth sweeps the thesis' 10 degrees of
            torso pitch (Fig. 3.9a; with the servos' compliance on top), range 6-12.
        roll_chain: Total play of HipRoll + AnkleRoll [rad]: 4.5 degrees, fitted to the 4
            degrees of torso roll of the one-leg stance pushed sideways (Fig. 3.9b), range
            3-6.
        hip_yaw_pitch: Play of the HipYawPitch joints [rad]: not measured in the thesis; 0 so
            the chains carry exactly the measured totals.
        play_damping: Viscous friction inside the play [N m s/rad] (assumed: grease between
            the teeth; small against the servo's damping).
        play_friction: Dry friction inside the play [N m]: the gear stages behind the
            clearance drag on the output while it crosses the play; 0.05 (assumed, of the
            order of the gear train's 0.03 N m).
        play_armature: Inertia added to each play joint [kg m^2] (numerical regularisation,
            well below the output links' own inertia).
    """

    pitch_chain: float = 9.0 * _DEG
    roll_chain: float = 4.5 * _DEG
    hip_yaw_pitch: float = 0.0
    play_damping: float = 0.005
    play_friction: float = 0.05
    play_armature: float = 1e-5

    def width(self, joint: str) -> float:
        """Full play width of one joint [rad] (0 for joints without play)."""
        if joint.endswith(("HipPitch", "KneePitch", "AnklePitch")):
            return self.pitch_chain / 3.0
        if joint.endswith(("HipRoll", "AnkleRoll")):
            return self.roll_chain / 2.0
        if joint.endswith("HipYawPitch"):
            return self.hip_yaw_pitch
        return 0.0


@dataclass(frozen=True)
class ImuConfig:
    """Inertial unit errors. Offsets and gains are drawn once per seed, noise every cycle.

    Attributes:
        accel_step: Accelerometer quantisation step [m/s^2] (thesis 3.3.2, Fig. 3.4); 0 = none.
        accel_offset_std: Std of the per-axis accelerometer offset [m/s^2] (assumed; Fig. 3.4
            shows a positive mean on x and more than g on z, so offset and gain need tuning).
        accel_gain_error: Bound of the per-axis gain error (uniform) [-]: 1 % accuracy in the
            2 g range (datasheet, thesis 3.3.2).
        accel_noise_std: White noise std before quantisation [m/s^2] (assumed: about half a
            quantisation step, so the raw signal toggles between neighbouring steps as in
            Fig. 3.4).
        gyro_offset_std: Std of the per-axis gyro offset [rad/s] (assumed, about 1 deg/s; Fig.
            3.7 shows integrated gyro angles drifting within seconds).
        gyro_gain_error: Bound of the per-axis gain error (uniform) [-]: 5 % accuracy
            (datasheet, thesis 3.3.3).
        gyro_noise_std: White noise std [rad/s] (assumed, about 0.3 deg/s).
        gyro_range: Saturation [rad/s]: 500 deg/s (``imu.V5_V6_specs``).
        accel_range: Saturation [m/s^2]: 2 g (``imu.V5_V6_specs``).
        angle_time_constant: Time constant of the complementary filter that stands in for the
            inertial board's own roll/pitch output [s] (assumed); 0 reports the true angles.
    """

    accel_step: float = 0.175
    accel_offset_std: float = 0.10
    accel_gain_error: float = 0.01
    accel_noise_std: float = 0.08
    gyro_offset_std: float = 0.017
    gyro_gain_error: float = 0.05
    gyro_noise_std: float = 0.005
    gyro_range: float = 500.0 * _DEG
    accel_range: float = 2.0 * GRAVITY
    angle_time_constant: float = 0.5


@dataclass(frozen=True)
class FsrConfig:
    """Foot pressure sensor errors, per sensor (thesis 3.3.1).

    The thesis found the FSRs uneven and abrupt, one sensor showing only peaks at the start
    and end of each support phase.

    The reading is ``clip(g_i max(0, f_i - d_i) + noise, 0, range)`` with a per-sensor gain
    ``g_i`` and dead band ``d_i`` drawn once per seed.

    Attributes:
        gain_min: Lowest per-sensor gain [-] (assumed: a sensor that barely responds, Fig. 3.2).
        gain_max: Highest per-sensor gain [-] (assumed).
        deadband_max: Largest per-sensor dead band [N] (assumed: a corner that reads only the
            load peaks at the start and end of a support phase, Fig. 3.2; a quarter of a
            foot's standing load is about 6.5 N).
        noise_std: White noise std [N] (assumed; abrupt oscillations of Fig. 3.2).
        range_max: Saturation [N]: 25 N (Aldebaran FSR page, V6 datasheet).
    """

    gain_min: float = 0.5
    gain_max: float = 1.3
    deadband_max: float = 3.0
    noise_std: float = 0.5
    range_max: float = 25.0


@dataclass(frozen=True)
class ContactConfig:
    """The soles' contact with the floor.

    Attributes:
        sole: Collision shape of each sole: ``"outline"``, small pads on the vertices of the
            sole outline (the fewest that keep 97 % of its area,
            :func:`naogait.sim.soles.sole_pads`), or ``"box"``, the outline's bounding box
            (14 % more support area than the foot).
            Default ``"outline"``: the foot's shape (thesis-era HULKs outline, 12.3 cm^2).
        solref: MuJoCo contact reference of the soles (time constant [s], damping ratio):
            20 ms as MuJoCo's default, damping ratio 0.3 (rubber gives back part of an
            impact): fitted to the 18 % rebound reduction of 6.3.1 in the range 0.2-1.0
            (below 0.2 the soles bounce; 1.0 is MuJoCo's critically damped default).
    """

    sole: str = "outline"
    solref: tuple[float, float] = (0.02, 0.3)

    def __post_init__(self) -> None:
        if self.sole not in ("outline", "box"):
            raise InvalidInput(f"ContactConfig.sole must be 'outline' or 'box', got "
                               f"{self.sole!r}")  # fmt: skip
        tau, zeta = self.solref
        if not (math.isfinite(tau) and tau > 0.0 and math.isfinite(zeta) and zeta > 0.0):
            raise InvalidInput(f"ContactConfig.solref must be (time constant > 0 [s], damping "
                               f"ratio > 0), got {self.solref!r}")  # fmt: skip


@dataclass(frozen=True)
class ModelErrorConfig:
    """Differences between the simulated body and the controller's ``NaoModel``, seeded.

    Attributes:
        mass_std: Relative std of each link's mass [-] (assumed; the V6 datasheet weighs 5.48 kg
            against a 5.36 kg model sum, 2 % unmodelled mass: cables, screws, wear).
        com_std: Std of each link CoM offset per axis [m] (assumed).
    """

    mass_std: float = 0.05
    com_std: float = 0.003


@dataclass(frozen=True)
class RealityGap:
    """Every effect between the simulated NAO and a perfect model; see the module docstring.

    Attributes:
        name: Preset name (for logs).
        lag: Transport delays.
        servo: Servo model.
        backlash: Gear play in the legs.
        imu: Inertial unit errors.
        fsr: Foot pressure sensor errors.
        model_error: Simulated body vs controller model.
        contact: The soles' contact with the floor.
    """

    name: str = "thesis"
    lag: LagConfig = field(default_factory=LagConfig)
    servo: ServoConfig = field(default_factory=ServoConfig)
    backlash: BacklashConfig = field(default_factory=BacklashConfig)
    imu: ImuConfig = field(default_factory=ImuConfig)
    fsr: FsrConfig = field(default_factory=FsrConfig)
    model_error: ModelErrorConfig = field(default_factory=ModelErrorConfig)
    contact: ContactConfig = field(default_factory=ContactConfig)


def thesis() -> RealityGap:
    """The default gap: the robot of the thesis, identified (``docs/plant-identification.md``).

    Fitted on seeds 0-9 to the thesis' hardware measurements (chapter 3) and its open-loop
    results (chapter 6), inside physically plausible ranges; every value states its source
    or ``fitted``.
    """
    return RealityGap()


def ideal() -> RealityGap:
    """Every effect off: no lag, no play, exact sensors, exact model, stiff servos.

    The servos stay position servos (something has to hold the joints) but are stiff and fast:
    kp 300 N m/rad and 20 N m at stiffness 1, damped for a response of a few milliseconds.
    """
    return RealityGap(
        name="ideal",
        lag=LagConfig(command_delay=0.0, sensor_delay=0.0),
        servo=ServoConfig(kp=300.0, board_gain=None, torque_limit=20.0, damping=1.5,
                          armature=0.005, frictionloss=0.0, feedback="output",
                          encoder_resolution=0.0, cap_at_stall_torque=False),
        backlash=BacklashConfig(pitch_chain=0.0, roll_chain=0.0, hip_yaw_pitch=0.0,
                                play_friction=0.0),
        imu=ImuConfig(accel_step=0.0, accel_offset_std=0.0, accel_gain_error=0.0,
                      accel_noise_std=0.0, gyro_offset_std=0.0, gyro_gain_error=0.0,
                      gyro_noise_std=0.0, gyro_range=math.inf, accel_range=math.inf,
                      angle_time_constant=0.0),
        fsr=FsrConfig(gain_min=1.0, gain_max=1.0, deadband_max=0.0, noise_std=0.0,
                      range_max=math.inf),
        model_error=ModelErrorConfig(mass_std=0.0, com_std=0.0),
        contact=ContactConfig(sole="box", solref=(0.02, 1.0)),
    )  # fmt: skip


def harsh() -> RealityGap:
    """A worn robot (assumed scalings of :func:`thesis`, not measured).

    Half as much play again (13.5 / 6.75 degrees), 20 % weaker servos (board gain) with twice
    the gear friction, one more cycle of command lag, twice the sensor errors and the model
    error.
    """
    base = thesis()
    board_gain = None if base.servo.board_gain is None else 0.8 * base.servo.board_gain
    return RealityGap(
        name="harsh",
        lag=replace(base.lag, command_delay=0.020),
        servo=replace(base.servo, kp=0.8 * base.servo.kp, board_gain=board_gain,
                      frictionloss=2.0 * base.servo.frictionloss),
        backlash=replace(base.backlash, pitch_chain=1.5 * base.backlash.pitch_chain,
                         roll_chain=1.5 * base.backlash.roll_chain),
        imu=replace(base.imu, accel_offset_std=2 * base.imu.accel_offset_std,
                    accel_gain_error=2 * base.imu.accel_gain_error,
                    gyro_offset_std=2 * base.imu.gyro_offset_std,
                    gyro_noise_std=2 * base.imu.gyro_noise_std),
        fsr=replace(base.fsr, gain_min=0.25, deadband_max=6.0, noise_std=1.0),
        model_error=ModelErrorConfig(mass_std=0.10, com_std=0.006),
        contact=base.contact,
    )  # fmt: skip


def worn() -> RealityGap:
    """The simulated robot before its identification (kept for comparison).

    The servo damping of every joint is the head yaw's (0.30 N m s/rad, chosen so that the
    unloaded head lags 40 ms), the servos regulate the joint output behind 10 / 4 degrees of
    free play, and the soles are boxes the size of the outline's bounding box. On this robot
    the thesis' open-loop gait falls at every step size and the standing robot loses three
    quarters of its rocking energy at the first rebound (``docs/plant-identification.md``).
    """
    return RealityGap(
        name="worn",
        servo=ServoConfig(kp=21.1, board_gain=None, torque_limit=5.0, damping=0.30,
                          armature=0.005, frictionloss=0.03, feedback="output"),
        backlash=BacklashConfig(pitch_chain=10.0 * _DEG, roll_chain=4.0 * _DEG,
                                play_friction=0.0),
        contact=ContactConfig(sole="box", solref=(0.02, 1.0)),
    )  # fmt: skip


PRESETS = {"ideal": ideal, "thesis": thesis, "harsh": harsh, "worn": worn}


def resolve_gap(preset: str | RealityGap) -> RealityGap:
    """A :class:`RealityGap` from a preset name or an instance.

    Raises:
        InvalidInput: unknown preset name or wrong type.
    """
    if isinstance(preset, RealityGap):
        return preset
    if isinstance(preset, str) and preset in PRESETS:
        return PRESETS[preset]()
    raise InvalidInput(
        f"preset must be one of {sorted(PRESETS)} or a RealityGap, got {preset!r}")


# ---------------------------------------------------------------------- per-run gap state
class DelayLine:
    """A first-in first-out delay of ``n`` pushes.

    :meth:`push` returns the value pushed ``n`` calls earlier (the first value until the line
    has filled).
    """

    def __init__(self, n: int) -> None:
        if n < 0:
            raise InvalidInput(f"delay length must be >= 0, got {n}")
        self.n = n
        self._items: deque = deque(maxlen=n + 1)

    def reset(self) -> None:
        """Forget the stored values."""
        self._items.clear()

    def push(self, value: object) -> object:
        """Store ``value`` and return the value from ``n`` pushes ago."""
        if not self._items:
            for _ in range(self.n):
                self._items.append(value)
        self._items.append(value)
        return self._items[0]


class SensorErrors:
    """The seeded, per-robot sensor errors of one simulation and their per-cycle noise.

    Offsets, gains and dead bands are drawn once from ``rng`` (a robot's calibration); each
    :meth:`imu` / :meth:`fsr` call adds fresh noise.
    """

    def __init__(self, gap: RealityGap, rng: np.random.Generator) -> None:
        imu, fsr = gap.imu, gap.fsr
        self.gap = gap
        self.rng = rng
        self.accel_offset = rng.normal(0.0, imu.accel_offset_std, 3) if imu.accel_offset_std \
            else np.zeros(3)
        self.accel_gain = 1.0 + rng.uniform(-imu.accel_gain_error, imu.accel_gain_error, 3)
        self.gyro_offset = rng.normal(0.0, imu.gyro_offset_std, 3) if imu.gyro_offset_std \
            else np.zeros(3)
        self.gyro_gain = 1.0 + rng.uniform(-imu.gyro_gain_error, imu.gyro_gain_error, 3)
        self.fsr_gain = rng.uniform(fsr.gain_min, fsr.gain_max, 8)
        self.fsr_deadband = rng.uniform(0.0, fsr.deadband_max, 8)
        self._imu_noise = bool(imu.gyro_noise_std or imu.accel_noise_std)
        self._clip_imu = math.isfinite(imu.gyro_range) or math.isfinite(imu.accel_range)
        # measure(): the same numbers as Python floats, per axis gyro x, y, z then accel
        self._imu_gain = [*self.gyro_gain.tolist(), *self.accel_gain.tolist()]
        self._imu_offset = [*self.gyro_offset.tolist(), *self.accel_offset.tolist()]
        self._imu_noise_std = [imu.gyro_noise_std] * 3 + [imu.accel_noise_std] * 3
        self._imu_range = [imu.gyro_range] * 3 + [imu.accel_range] * 3
        self._fsr_gain = self.fsr_gain.tolist()
        self._fsr_deadband = self.fsr_deadband.tolist()
        self._n_noise = (6 if self._imu_noise else 0) + (8 if fsr.noise_std else 0)
        #: The constants of :func:`naogait.sim.readings.measure_flat` where it applies (noise
        #: on both, finite IMU ranges, a quantised accelerometer), else None.
        self.usual = (usual_constants(
            self._imu_gain, self._imu_offset, self._imu_noise_std, self._imu_range,
            imu.accel_step, self._fsr_gain, self._fsr_deadband, fsr.noise_std, fsr.range_max)
            if self._n_noise == 14 and self._clip_imu and imu.accel_step > 0.0 else None)

    def imu(self, gyro_true: np.ndarray, accel_true: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Measured gyro [rad/s] and accelerometer [m/s^2] from the true values.

        ``gyro = clip(k_g w + o_g + n_g)``, ``accel = step round(clip(k_a a + o_a + n_a) / step)``
        (thesis 3.3.2-3.3.3).
        """
        c = self.gap.imu
        gyro = self.gyro_gain * gyro_true + self.gyro_offset
        accel = self.accel_gain * accel_true + self.accel_offset
        if self._imu_noise:
            noise = self.rng.standard_normal(6)
            gyro += c.gyro_noise_std * noise[:3]
            accel += c.accel_noise_std * noise[3:]
        if self._clip_imu:
            np.minimum(gyro, c.gyro_range, out=gyro)
            np.maximum(gyro, -c.gyro_range, out=gyro)
            np.minimum(accel, c.accel_range, out=accel)
            np.maximum(accel, -c.accel_range, out=accel)
        if c.accel_step > 0.0:
            accel = c.accel_step * np.rint(accel / c.accel_step)
        return gyro, accel

    def fsr(self, force_true: np.ndarray) -> np.ndarray:
        """Measured FSR forces [N], (8,), from the true per-sensor loads."""
        c = self.gap.fsr
        out = self.fsr_gain * np.maximum(force_true - self.fsr_deadband, 0.0)
        if c.noise_std:
            out += c.noise_std * self.rng.standard_normal(8)
        np.maximum(out, 0.0, out=out)
        if math.isfinite(c.range_max):
            np.minimum(out, c.range_max, out=out)
        return out


    def measure(self, imu_true: list[float], fsr_true: list[float]
                ) -> tuple[list[float], list[float], list[float]]:
        """:meth:`imu` then :meth:`fsr` on Python floats: the same values, the same noise.

        One cycle's readings, per element the same operations in the same order as the array
        methods (IEEE double either way), and the noise of both in one draw from ``rng``
        (the generator's normals come in sequence: one draw of 14 is the draw of 6 followed by
        the draw of 8).

        Args:
            imu_true: True gyro x, y, z [rad/s] then accelerometer x, y, z [m/s^2].
            fsr_true: True per-sensor loads [N], 8 values.

        Returns:
            Measured gyro (3 values), accelerometer (3) and FSR loads (8).
        """
        noise = self.rng.standard_normal(self._n_noise).tolist() if self._n_noise else []
        if self._imu_noise and self._clip_imu:  # the usual case in one pass, _clip inline
            imu = []
            for k, x, o, s, n, r in zip(self._imu_gain, imu_true, self._imu_offset,
                                        self._imu_noise_std, noise[:6], self._imu_range,
                                        strict=True):  # fmt: skip
                v = k * x + o + s * n
                v = r if r <= v else v
                imu.append(-r if -r >= v else v)
            noise = noise[6:]
        else:
            imu = [k * x + o for k, x, o in zip(self._imu_gain, imu_true, self._imu_offset,
                                                strict=True)]  # fmt: skip
            if self._imu_noise:
                imu = [x + s * n for x, s, n in zip(imu, self._imu_noise_std, noise[:6],
                                                    strict=True)]  # fmt: skip
                noise = noise[6:]
            if self._clip_imu:
                imu = [_clip(x, r) for x, r in zip(imu, self._imu_range, strict=True)]
        gyro, accel = imu[:3], imu[3:]
        step = self.gap.imu.accel_step
        if step > 0.0:
            accel = [step * _rint(x / step) for x in accel]
        f = self.gap.fsr
        std, top = f.noise_std, f.range_max
        # clip(k max(x - b, 0) + noise, 0, top): np.minimum(np.maximum(., 0), top) (top = inf:
        # a no-op, as skipped)
        if std:  # the usual case, _positive and _clip_to inline
            fsr = []
            for k, x, b, n in zip(self._fsr_gain, fsr_true, self._fsr_deadband, noise,
                                  strict=True):  # fmt: skip
                v = x - b
                v = k * (0.0 if v <= 0.0 else v) + std * n
                v = 0.0 if v <= 0.0 else v
                fsr.append(top if top <= v else v)
        else:
            fsr = [_clip_to(_positive(k * _positive(x - b)), top)
                   for k, x, b in zip(self._fsr_gain, fsr_true, self._fsr_deadband, strict=True)]
        return gyro, accel, fsr


# np.minimum / np.maximum on floats: NaN in x stays NaN; on a tie (0.0 and -0.0) the second
# operand is returned.
def _positive(x: float) -> float:
    """``np.maximum(x, 0.0)`` of a float."""
    return 0.0 if x <= 0.0 else x


def _clip_to(x: float, top: float) -> float:
    """``np.minimum(x, top)`` of a float."""
    return top if top <= x else x


def _clip(x: float, r: float) -> float:
    """``np.maximum(np.minimum(x, r), -r)`` of a float."""
    x = r if r <= x else x
    return -r if -r >= x else x


def _rint(x: float) -> float:
    """``np.rint`` of a float: the nearest integer, ties to even, keeping the sign (-0.0).

    Python's ``round`` rounds ties to even too; a non-finite ``x`` is returned as it is.
    """
    if not math.isfinite(x):
        return x
    return math.copysign(round(x), x)


def quantize(values: np.ndarray, step: float, out: np.ndarray | None = None) -> np.ndarray:
    """Round ``values`` to multiples of ``step`` (no-op for ``step <= 0``).

    ``step rint(values / step)``; with ``out`` (may be ``values``) the result is written there.
    """
    if step <= 0.0:
        return values
    if out is None:
        return step * np.rint(values / step)
    np.divide(values, step, out=out)
    np.rint(out, out=out)
    return np.multiply(out, step, out=out)
