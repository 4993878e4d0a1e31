"""The sensor path: true sensors -> reality-gap errors -> delay line -> SensorFrame.

Once per control cycle :meth:`SensorPath.read` turns the simulator's ground truth
(:class:`~naogait.sim.sensors.TrueSensors`) into what a controller receives:

1. joint output angles quantised to the encoder resolution
   (:func:`~naogait.sim.gap.quantize`);
2. gyro and accelerometer through the robot's calibration errors and fresh noise, the FSR
   loads through their gains, dead bands and noise (:class:`~naogait.sim.gap.SensorErrors`:
   the calibration is drawn once per seed, the noise every cycle, in that order);
3. the inertial board's roll and pitch from the measured gyro and accelerometer
   (:class:`~naogait.sim.imu_board.ImuBoardFilter`), or the true angles when its time
   constant is 0;
4. all of it through the sensor delay line (``sensor_delay`` rounded to whole periods),
   then packed into a :class:`~naogait.signals.SensorFrame`.

A cycle's readings are written into one fresh array of :data:`FRAME_SIZE` floats (joints,
gyro, accelerometer, FSRs, board angles: the frame's fields in order), made read-only before
it enters the delay line; the frame's arrays are views of it
(:meth:`~naogait.signals.SensorFrame.trusted`, no copies or shape checks). Nothing writes
the array again, so a frame the engine or the log keeps never changes.

The gyro and accelerometer values in ``mjData`` are already the period's means over its
physics steps (:meth:`naogait.sim.plant.Plant.advance`).
"""

from __future__ import annotations

import mujoco
import numpy as np

from naogait.model.transforms import roll_pitch
from naogait.native import kernels as _kernels
from naogait.signals import N_FSR, N_JOINTS, NORMAL_TEMPERATURES, SensorFrame
from naogait.sim.gap import DelayLine, RealityGap, SensorErrors, quantize
from naogait.sim.imu_board import ImuBoardFilter
from naogait.sim.readings import measure_flat
from naogait.sim.sensors import FootContact, TrueSensors

#: Where a frame's fields are in the array of one cycle's readings (see the module docstring).
_GYRO = N_JOINTS
_ACCEL = _GYRO + 3
_FSR = _ACCEL + 3
_ANGLES = _FSR + N_FSR
#: Floats of one cycle's readings: joints, gyro, accelerometer, FSRs, board roll and pitch.
FRAME_SIZE = _ANGLES + 2


class SensorPath:
    """The readings of one simulated robot (see the module docstring).

    Args:
        gap: The reality gap (sensor errors, delay, encoder resolution, board filter).
        truth: Ground-truth reader of the model.
        period: Control period [s].
        calibration_seed: Seed of the robot's calibration errors.
        noise_seed: Seed of the per-cycle noise.

    Attributes:
        errors: The robot's sensor calibration and noise (drawn again by :meth:`reset`).
    """

    def __init__(self, gap: RealityGap, truth: TrueSensors, period: float,
                 calibration_seed: np.random.SeedSequence,
                 noise_seed: np.random.SeedSequence) -> None:
        self.gap = gap
        self.truth = truth
        self._calibration_seed = calibration_seed
        self._noise_seed = noise_seed
        self._delay_cycles = round(gap.lag.sensor_delay / period)
        tau = gap.imu.angle_time_constant
        self._board = ImuBoardFilter(tau, period) if tau > 0.0 else None
        self.reset()

    def reset(self) -> None:
        """Draw the calibration again from its seed, restart the noise, empty the delay line."""
        self.errors = SensorErrors(self.gap, np.random.default_rng(self._calibration_seed))
        self.errors.rng = np.random.default_rng(self._noise_seed)
        self._kernel_args = self._compiled_arguments()
        self._normals = np.empty(14)  # the compiled path's draws, one buffer
        self._line = DelayLine(self._delay_cycles)
        self._last: tuple[SensorFrame, np.ndarray] | None = None
        self.restart_board()

    def restart_board(self) -> None:
        """The inertial board's filter starts again at the accelerometer angles."""
        if self._board is not None:
            self._board.reset()

    def _compiled_arguments(self) -> tuple | None:
        """The constants of ``naogait._kernels.sensor_readings``, or None where it does not apply.

        It applies in the usual case of the errors (:func:`naogait.sim.readings.measure_flat`)
        with the inertial board's filter and the joints' hinges in reduceat groups.
        """
        usual, board, groups = self.errors.usual, self._board, self.truth.joint_groups
        if _kernels is None or usual is None or board is None or groups is None:
            return None
        span, starts = groups
        imu, shared, fsr = usual
        ix = self.truth.ix
        return ((span.start, span.stop), tuple(starts.tolist()), self.gap.servo.encoder_resolution,
                ix.gyro_adr, ix.accel_adr, (*imu, *shared, *fsr),
                (board.time_constant, board.period))  # fmt: skip

    def read(self, d: mujoco.MjData, contacts: FootContact, time: float) -> SensorFrame:
        """This cycle's frame from ``d`` and its foot contacts, stamped ``time`` [s]."""
        tr = self.truth
        values = np.empty(FRAME_SIZE)  # fresh each cycle, read-only once filled
        errors = self.errors
        usual = errors.usual
        normals = None
        args = self._kernel_args
        if args is not None:  # the same floats, compiled (naogait.native)
            start, starts, step, gyro, accel, constants, board = args
            normals = errors.rng.standard_normal(out=self._normals)  # 14, in place
            angles = _kernels.sensor_readings(values, d.qpos, start, starts, step,
                                              d.sensordata, gyro, accel, contacts.fsr,
                                              constants, normals, board,
                                              self._board.angles)  # fmt: skip
            if angles is not None:
                self._board.angles = angles
                return self._finish(values, time)
            # declined (FSR loads that are not a float64 vector): the same draws in Python
        joints = values[:N_JOINTS]
        tr.joint_positions(d, out=joints)
        quantize(joints, self.gap.servo.encoder_resolution, out=joints)
        if usual is not None:  # gyro, accel, FSRs as one list, each element written out
            draws = (errors.rng.standard_normal(14) if normals is None else normals).tolist()
            measured = measure_flat(usual, draws, tr.imu_values(d),
                                    np.asarray(contacts.fsr, dtype=float).tolist())
        else:
            gyro, accel, fsr = errors.measure(tr.imu_values(d), contacts.fsr.tolist())
            measured = [*gyro, *accel, *fsr]
        if self._board is None:
            measured += roll_pitch(tr.torso_rotation(d))
        else:
            measured += self._board.update_floats(*measured[:6])
        values[_GYRO:] = measured
        return self._finish(values, time)

    def _finish(self, values: np.ndarray, time: float) -> SensorFrame:
        """The frame of this cycle's ``values``, through the delay line."""
        values.setflags(write=False)
        values = self._line.push(values)  # the delay line keeps arrays that nothing writes
        frame = _frame(time, values)
        self._last = (frame, values)
        return frame

    def readings_of(self, frame: SensorFrame) -> np.ndarray | None:
        """The read-only array of :data:`FRAME_SIZE` readings whose views ``frame``'s fields are.

        Only for the frame :meth:`read` returned last (``None`` for any other frame).
        """
        last = self._last
        return last[1] if last is not None and last[0] is frame else None


def _frame(time: float, values: np.ndarray) -> SensorFrame:
    """The frame of one cycle's read-only readings ``values`` (:data:`FRAME_SIZE`,).

    What :meth:`~naogait.signals.SensorFrame.trusted` builds from the five views, without its
    ``setflags`` calls: views of a read-only array are read-only already.
    """
    frame = _new(SensorFrame)  # the dataclass's fields as __dict__, as __init__ sets them
    _set(frame, "__dict__", {
        "time": time, "joint_positions": values[:_GYRO], "gyro": values[_GYRO:_ACCEL],
        "accel": values[_ACCEL:_FSR], "fsr": values[_FSR:_ANGLES],
        "torso_angles": values[_ANGLES:], "temperature_status": NORMAL_TEMPERATURES,
        "chest_button": False})  # fmt: skip
    return frame


_new, _set = object.__new__, object.__setattr__
