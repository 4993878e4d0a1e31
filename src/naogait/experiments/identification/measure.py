"""The measurements of the identification, each on one simulated robot (a gap and a seed).

- :func:`lag`: a 2 Hz sinusoid commanded to one joint of the standing robot; the peak of the
  cross-correlation between command and joint reading (thesis 3.4.1, Fig. 3.8).
- :func:`play`: the standing robot pushed back and forth at the chest (pitch), or standing on
  its left foot pushed sideways (roll); the sweep of the torso angle that the left leg's joint
  readings imply, less the commanded one (thesis 3.4.2, Fig. 3.9).
- :func:`imu`: the accelerometer's quantum, read off the measured signal, and the gyro's and
  accelerometer's gain errors against the simulator's truth (thesis 3.2, 3.3.2, 3.3.3).
- :func:`standing_still`: how still the standing robot is once it settled.
- :func:`open_loop_walk`: the thesis' open-loop gait (chapter 4: no feedback and no servo
  compensation) for 35 s at a forward or sideways step size with 250 ms steps (thesis 6.2).
- :func:`tilt_release`: the standing robot, open loop, tilted about the outer edge of its left
  sole and released; the rebound reduction of the roll rate and how long it oscillates
  (thesis 6.3.1, Fig. 6.2).
"""

from __future__ import annotations

import functools
import math
from typing import Any

import numpy as np

from naogait.errors import InvalidInput
from naogait.experiments.identification.targets import (
    DEFAULT_IDENTIFICATION,
    IdentificationConfig,
)

__all__ = ["imu", "lag", "open_loop_walk", "play", "standing_still", "thesis_open_loop",
           "tilt_release", "xcorr_lag"]


@functools.lru_cache(maxsize=1)
def _model():
    from naogait.model import NaoModel

    return NaoModel.default()


def _simulation(gap: Any, seed: int, config: IdentificationConfig, period: float = 0.01):
    from naogait.sim import Simulation

    return Simulation(_model(), preset=gap, seed=seed, period=period, scene=config.scene)


def thesis_open_loop():
    """The engine configuration of the thesis' open-loop gait (chapter 4).

    No feedback (no sensor is read) and none of the engine's additions beyond the thesis
    (no servo-compliance feed-forward): the experiments' open-loop configuration
    (:func:`naogait.experiments.rig.controller_config`).
    """
    from naogait.experiments.rig import controller_config

    return controller_config("open_loop")[0]


def xcorr_lag(command: np.ndarray, reading: np.ndarray, period: float,
              max_lag: int = 30) -> float:  # fmt: skip
    """Lag of the cross-correlation peak between two sampled signals [s].

    ``c(k) = mean((u_i - u_mean) (y_{i+k} - y_mean))`` for ``k = 0 .. max_lag``; the peak is
    refined by a parabola through its neighbours.
    """
    u = command - command.mean()
    y = reading - reading.mean()
    n = len(u)
    xc = np.array([np.dot(u[: n - k], y[k:]) / (n - k) for k in range(max_lag + 1)])
    k = int(np.argmax(xc))
    offset = 0.0
    if 0 < k < max_lag:
        y0, y1, y2 = xc[k - 1], xc[k], xc[k + 1]
        offset = 0.5 * (y0 - y2) / (y0 - 2.0 * y1 + y2)
    return (k + offset) * period


def lag(gap: Any, seed: int, joint: str, amplitude: float,
        config: IdentificationConfig = DEFAULT_IDENTIFICATION) -> float:  # fmt: skip
    """Sensorimotor lag of ``joint`` at 2 Hz in the standing robot [ms] (thesis 3.4.1)."""
    from naogait.model.joints import JOINT_INDEX
    from naogait.signals import JointCommand
    from naogait.sim import HoldPose

    model = _model()
    index = JOINT_INDEX[joint]

    class Sinusoid(HoldPose):
        def __init__(self) -> None:
            super().__init__(model=model)
            self.base = self.positions.copy()
            self.cycle = 0

        def tick(self, frame: object) -> JointCommand:
            q = self.base.copy()
            q[index] += amplitude * math.sin(2.0 * math.pi * 2.0 * self.cycle * self.period)
            self.cycle += 1
            return JointCommand(q, self.stiffness, "standing")

    sim = _simulation(gap, seed, config)
    log = sim.run(Sinusoid(), config.lag_duration).log
    keep = log["time"] >= 1.0
    return 1000.0 * xcorr_lag(log["cmd_positions"][keep, index],
                              log["meas_joints"][keep, index], sim.period)


def play(gap: Any, seed: int, axis: str,
         config: IdentificationConfig = DEFAULT_IDENTIFICATION) -> float:  # fmt: skip
    """Play of the left leg's chain under pushes [deg] (thesis 3.4.2, Fig. 3.9).

    ``axis == "pitch"``: standing on both feet, pushed backward at 1 s and forward at 2.5 s;
    ``"roll"``: on the left foot (right foot 3 cm up, CoM 5 mm towards the stance foot's outer
    edge), pushed to the left then to the right. The result is the peak-to-peak of
    ``angle(FK(readings)) - angle(FK(commands))`` of the torso in the left sole frame after
    0.8 s; NaN if the robot fell.
    """
    from naogait.model.ik import inverse_kinematics
    from naogait.model.transforms import pose_from_xyz_rpy
    from naogait.sim import HoldPose, Push

    model = _model()
    h = config.push_height
    if axis == "pitch":
        pose = None
        pushes = [Push(1.0, config.pitch_push, "backward", height=h),
                  Push(2.5, config.pitch_push, "forward", height=h)]
        k = 1
    elif axis == "roll":
        pose = inverse_kinematics(model, "left", [0.0, 0.005, 0.26],
                                  pose_from_xyz_rpy([0.0, -0.1, 0.03], [0.0, 0.0, 0.0])).q
        pushes = [Push(1.0, config.roll_push, "left", height=h),
                  Push(2.5, config.roll_push, "right", height=h)]
        k = 0
    else:
        raise InvalidInput(f"axis must be 'pitch' or 'roll', got {axis!r}")
    sim = _simulation(gap, seed, config)
    engine = HoldPose(pose, model=model)
    result = sim.run(engine, 4.0, disturbances=pushes, pose=pose)
    if result.fell:
        return math.nan
    log = result.log
    keep = log["time"] >= 0.8
    error = [model.forward_kinematics(qm, "left").torso_rpy()[k]
             - model.forward_kinematics(qc, "left").torso_rpy()[k]
             for qm, qc in zip(log["meas_joints"][keep], log["cmd_positions"][keep],
                               strict=True)]  # fmt: skip
    return math.degrees(float(np.ptp(error)))


def imu(gap: Any, seed: int,
        config: IdentificationConfig = DEFAULT_IDENTIFICATION) -> dict[str, float]:
    """Accelerometer quantum and the IMU gain errors, from a tilt and release (open loop).

    The robot released at 15 degrees rocks on its sole edges: roll rates of 100 deg/s and
    lateral specific forces of 2-3 m/s^2, far above the quantum. The quantum is the smallest
    non-zero change between consecutive accelerometer readings [m/s^2]; the gains are
    least-squares fits ``measured = k true + o`` per axis on the axes that moved (the reading
    is ``sensor_delay`` behind the truth; samples near the sensor's range are left out, the
    impacts saturate it), reported as the largest ``|k - 1|`` [%].
    """
    from naogait.engine import WalkEngine
    from naogait.sim import TiltRelease

    model = _model()
    walk = thesis_open_loop()
    sim = _simulation(gap, seed, config, walk.period)
    log = sim.run(WalkEngine(model, walk), 3.0,
                  disturbances=[TiltRelease(math.radians(15.0), axis="roll")]).log
    acc = log["meas_accel"]
    diffs = np.abs(np.diff(acc, axis=0)).ravel()
    diffs = diffs[diffs > 1e-9]
    out = {"accel_quantum": float(diffs.min()) if diffs.size else math.nan}
    delay = round(gap.lag.sensor_delay / sim.period)
    imu = gap.imu
    for name, meas, true, spread, rng in (
            ("gyro_gain", log["meas_gyro"], log["true_gyro"], 0.3, imu.gyro_range),
            ("accel_gain", acc, log["true_accel"], 1.0, imu.accel_range)):  # fmt: skip
        errors = []
        for axis in range(3):
            x = true[: len(true) - delay, axis]
            y = meas[delay:, axis]
            inside = np.abs(x) < 0.9 * rng  # a saturated reading says nothing of the gain
            x, y = x[inside], y[inside]
            if x.size < 50 or np.std(x) < spread:
                continue  # too little motion on this axis to fit a gain
            a = np.column_stack([x, np.ones_like(x)])
            (k, _), *_ = np.linalg.lstsq(a, y, rcond=None)
            errors.append(abs(k - 1.0))
        out[name] = 100.0 * max(errors) if errors else math.nan
    return out


def open_loop_walk(gap: Any, seed: int, direction: str, step: float,
                   config: IdentificationConfig = DEFAULT_IDENTIFICATION
                   ) -> dict[str, float | bool | None]:  # fmt: skip
    """The thesis' open-loop gait at one step size (thesis 6.2).

    Forward: ``vx = step / T``; sideways: ``vy = step / (2 T)`` (one foot advances per
    stride), ``T`` the 250 ms step.

    Returns:
        ``fell``, ``fall_time`` [s] and the raw-gyro standard deviation about the axis of the
        walk (pitch forward, roll sideways) after the first 5 s of walking [deg/s].
    """
    from naogait.engine import WalkEngine

    model = _model()
    walk = thesis_open_loop()
    t_step = walk.footsteps.step_duration
    cmd = (step / t_step, 0.0, 0.0) if direction == "forward" else (0.0, step / (2 * t_step), 0.0)
    sim = _simulation(gap, seed, config, walk.period)
    lead = config.lead_in
    result = sim.run(WalkEngine(model, walk), lead + config.walk_duration,
                     command=[(0.0, None), (lead, cmd)], stop_after_fall=0.1)  # fmt: skip
    t = result.log["time"]
    end = result.fall_time if result.fell else math.inf
    keep = (t >= lead + 5.0) & (t < end)
    axis = 1 if direction == "forward" else 0
    std = float(np.degrees(np.std(result.log["meas_gyro"][keep, axis]))) if keep.sum() > 100 \
        else math.nan
    return {"fell": bool(result.fell), "fall_time": result.fall_time, "gyro_std": std}


def tilt_release(gap: Any, seed: int, angle_deg: float,
                 config: IdentificationConfig = DEFAULT_IDENTIFICATION
                 ) -> dict[str, float | bool]:  # fmt: skip
    """Tilt and release of the standing robot, open loop (thesis 6.3.1).

    Returns:
        ``fell``, the rebound reduction of the true roll rate [%] and the settling time of
        roll and roll rate [s] (the metrics of the 6.3.1 experiment).
    """
    from naogait.engine import WalkEngine
    from naogait.experiments.metrics import rebound_reduction, tilt_settling_time
    from naogait.sim import TiltRelease

    model = _model()
    walk = thesis_open_loop()
    sim = _simulation(gap, seed, config, walk.period)
    result = sim.run(WalkEngine(model, walk), config.tilt_duration,
                     disturbances=[TiltRelease(math.radians(angle_deg), axis="roll",
                                               edge="left")])  # fmt: skip
    log = result.log
    t = log["time"]
    rate, roll = log["true_gyro"][:, 0], log["torso_rpy"][:, 0]
    rebound = rebound_reduction(t, rate, float(t[0]))
    settle = math.inf if result.fell else tilt_settling_time(t, roll, rate, float(t[0]))
    return {"fell": bool(result.fell), "rebound": float(rebound.reduction_percent),
            "settling": float(settle)}


def standing_still(gap: Any, seed: int,
                   config: IdentificationConfig = DEFAULT_IDENTIFICATION) -> float:
    """Std of the true torso rate of the robot standing in the thesis' stance [deg/s].

    ``sqrt(std(w_x)^2 + std(w_y)^2)`` over ``config.still_window``, with the thesis' open-loop
    engine holding the walking stance. A real NAO stands still enough to calibrate its gyro
    offsets (thesis 5.2); a servo that hunts around its gear play does not.
    """
    from naogait.engine import WalkEngine

    model = _model()
    walk = thesis_open_loop()
    start, stop = config.still_window
    sim = _simulation(gap, seed, config, walk.period)
    log = sim.run(WalkEngine(model, walk), stop).log
    keep = (log["time"] >= start) & (log["time"] < stop)
    rate = log["true_gyro"][keep]
    return math.degrees(math.hypot(float(np.std(rate[:, 0])), float(np.std(rate[:, 1]))))


