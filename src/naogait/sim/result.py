"""The log and the result of a closed-loop run: :class:`RunLog`, :class:`SimResult`, metrics.

:class:`RunLog` stores the raw state of each cycle (the frame the engine received, its
command and telemetry, the contacts, the torso and sole poses, ``qpos`` and ``sensordata``)
and derives the other signals once, vectorised, at the end (:meth:`RunLog.arrays`).
:func:`summarize` turns the log into a :class:`SimResult` with the scalar metrics, among
among them a one-number summary of the gyro's sway (:func:`gyro_stability`).
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from naogait.signals import SUPPORT_CODE, JointCommand, SensorFrame, Telemetry
from naogait.sim.plant import Event, Plant


def gyro_stability(time: np.ndarray, gyro: np.ndarray, discard: float) -> float:
    """One-number gyro sway of a run [rad/s]: ``sqrt(std(g_x)^2 + std(g_y)^2)``.

    A summary for any run length, not the thesis' 6.2 measure: that one is per axis over a
    fixed window after a fixed discard (:func:`naogait.experiments.metrics.gyro_std`), and
    the experiments report it. This is its two axes' root sum of squares over whatever the
    run leaves after ``discard``.

    The population standard deviations of the raw gyro's x and y readings over the samples
    with ``time >= discard`` (the first seconds are a start-up transient); the standard
    deviation, not the mean, so that the gyro's zero offset drops out.

    Args:
        time: Time stamps [s], (n,).
        gyro: Raw gyro readings [rad/s], (n, 3).
        discard: Samples before this time are left out [s].

    Returns:
        The measure, NaN with fewer than 2 samples kept.
    """
    keep = time >= discard
    if np.count_nonzero(keep) < 2:
        return math.nan
    g = gyro[keep]
    return float(math.sqrt(np.var(g[:, 0]) + np.var(g[:, 1])))


def rms_xy(true: np.ndarray, ref: np.ndarray) -> float:
    """RMS horizontal distance [m] between two (n, 3) tracks.

    Over the rows where both are finite in x and y; NaN if there is none.
    """
    ok = np.all(np.isfinite(true[:, :2]), axis=1) & np.all(np.isfinite(ref[:, :2]), axis=1)
    if not np.any(ok):
        return math.nan
    diff = true[ok, :2] - ref[ok, :2]
    return float(math.sqrt(np.mean(np.sum(diff**2, axis=1))))


def carried_by_support(log: Mapping[str, np.ndarray], reference: np.ndarray) -> np.ndarray:
    """The engine's references ``(n, >= 2)`` carried by the support foot into the world.

    ``S_true (+) (S_plan^-1 (+) r)`` per cycle (:mod:`naogait.sim.plots`): ``S_plan`` is the log's
    ``support_ref`` (the planned support sole, the engine's frame), ``S_true`` the true pose
    of the same sole (``sole_pos``, ``sole_heading``) for the engine's support side
    (``support``). Cycles without a support side or pose are NaN. Only x and y are carried;
    the columns beyond stay as they are.
    """
    ref = np.array(reference, dtype=float)
    plan = np.asarray(log["support_ref"], dtype=float)
    support = np.asarray(log["support"])
    n = len(ref)
    side = np.clip(support, 0, 1).astype(int)
    rows = np.arange(n)
    true_xy = np.asarray(log["sole_pos"], dtype=float)[rows, side, :2]
    true_yaw = np.asarray(log["sole_heading"], dtype=float)[rows, side]
    dx, dy = ref[:, 0] - plan[:, 0], ref[:, 1] - plan[:, 1]
    c, s = np.cos(plan[:, 2]), np.sin(plan[:, 2])
    lx, ly = c * dx + s * dy, -s * dx + c * dy  # in the planned support sole
    c, s = np.cos(true_yaw), np.sin(true_yaw)
    ref[:, 0] = true_xy[:, 0] + c * lx - s * ly
    ref[:, 1] = true_xy[:, 1] + s * lx + c * ly
    ref[support < 0, :2] = np.nan
    return ref


#: The log's planned support pose for a telemetry that gives none.
_NO_POSE = (math.nan, math.nan, math.nan)


@dataclass
class SimResult:
    """Outcome and log of one :meth:`naogait.sim.Simulation.run`.

    Attributes:
        fell: The robot fell (see :class:`~naogait.sim.plant.FallConfig`).
        fall_time: Time of the fall [s], ``None`` if it did not fall.
        duration: Simulated time [s] (shorter than asked if the run stopped after a fall).
        distance: Horizontal displacement of the torso from start to end [m].
        displacement: The same as a world (x, y) vector [m].
        forward_distance: Displacement along the initial heading [m].
        mean_velocity: ``distance / duration`` [m/s].
        gyro_std: Gyro sway (:func:`gyro_stability`) of the raw gyro readings after the
            first ``min(5 s, duration / 2)`` [rad/s]; the thesis' per-axis 6.2 measure is
            :func:`naogait.experiments.metrics.gyro_std`.
        com_error_rms: RMS horizontal distance between the true CoM and the engine's CoM
            reference carried by the support foot into the world
            (:func:`carried_by_support`) before any fall [m]; NaN without telemetry.
        zmp_error_rms: The same for the true ZMP (net contact CoP) and the engine's ZMP
            reference [m].
        max_sole_tilt: Largest tilt of the loaded sole before any fall [rad].
        bad_commands: Number of refused commands.
        events: What happened, in time order.
        log: Per-cycle arrays (see :meth:`naogait.sim.Simulation.run`).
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
        extra = {"metrics_json": np.array(json.dumps(self.metrics())),
                 "events_json": np.array(json.dumps([e.__dict__ for e in self.events]))}
        np.savez_compressed(path, **self.log, **extra)
        return path


def summarize(plant: Plant, log: dict[str, np.ndarray], start: np.ndarray,
              heading0: float) -> SimResult:
    """The result of a run that ended now.

    Args:
        plant: The simulation, at the end of the run.
        log: The run's arrays (:meth:`RunLog.arrays`).
        start: Torso position at the start [m], (3,).
        heading0: Torso yaw at the start [rad].
    """
    end = plant.mj_data.xpos[plant.index.torso_body]
    disp = (end - start)[:2].copy()
    duration = plant.time
    t = log["time"]
    fall_time = plant.fall_time
    before_fall = t < (fall_time if fall_time is not None else np.inf)
    gyro_std = gyro_stability(t, log["meas_gyro"], min(5.0, 0.5 * duration))
    # the references carried by the support foot into the world (the engine's own frame
    # parts from the world by the plan's drift, no tracking error)
    com_err = rms_xy(log["com"][before_fall], carried_by_support(log, log["com_ref"])[before_fall])
    zmp_err = rms_xy(log["zmp"][before_fall], carried_by_support(log, log["zmp_ref"])[before_fall])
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
        fell=plant.fallen, fall_time=fall_time, duration=duration,
        distance=float(np.hypot(*disp)), displacement=disp,
        forward_distance=float(disp @ [math.cos(heading0), math.sin(heading0)]),
        mean_velocity=float(np.hypot(*disp) / duration) if duration > 0 else math.nan,
        gyro_std=gyro_std, com_error_rms=com_err, zmp_error_rms=zmp_err,
        max_sole_tilt=max_tilt, bad_commands=plant.bad_commands, events=plant.events,
        log=log, preset=plant.gap.name, seed=plant.seed,
        heading_change=heading_change)  # fmt: skip


class RunLog:
    """Per-cycle arrays of a run of ``n`` cycles (see :meth:`naogait.sim.Simulation.run`).

    Raw state is stored each cycle, derived signals are computed once at the end (vectorised).
    A cycle's vectors are stored with one ``np.concatenate`` into a row of one (n, width)
    buffer (:attr:`_ROW`, then ``qpos`` and ``sensordata``); :meth:`arrays` hands out views of
    its columns.

    Args:
        n: Number of cycles to make room for.
        plant: The simulation the run is on.
    """

    _SHAPES: ClassVar[dict[str, tuple[int, ...]]] = {
        "time": (), "walk_command": (3,), "cmd_positions": (26,), "cmd_stiffness": (26,),
        "meas_joints": (26,), "meas_gyro": (3,), "meas_accel": (3,), "meas_fsr": (8,),
        "meas_torso_angles": (2,), "true_fsr": (8,), "torso_pos": (3,), "torso_xmat": (9,),
        "zmp": (3,), "cop_left": (3,), "cop_right": (3,), "foot_force": (2,),
        "sole_zz": (2,), "sole_pos": (2, 3), "sole_axis": (2, 2), "com_ref": (3,),
        "zmp_ref": (3,), "support_ref": (3,), "support": (), "fallen": (),
    }  # fmt: skip
    #: The scalars, one (n,) array each.
    _SCALARS: ClassVar[tuple[str, ...]] = ("time", "support", "fallen")
    #: The vectors in the order :meth:`record` concatenates them into a row.
    #: The ``meas_*`` columns are a frame's readings in :mod:`~naogait.sim.sensor_path`'s
    #: order and the contact columns (``foot_force`` to ``zmp``, with the soles' CoPs
    #: :data:`_UNLOGGED`) the array of :meth:`~naogait.sim.sensors.TrueSensors.contacts`, so
    #: each goes in as one piece.
    _ROW: ClassVar[tuple[str, ...]] = (
        "walk_command", "cmd_positions", "cmd_stiffness", "meas_joints", "meas_gyro",
        "meas_accel", "meas_fsr", "meas_torso_angles", "foot_force", "cop_left", "cop_right",
        "cop_in_sole", "true_fsr", "zmp", "torso_pos", "torso_xmat", "sole_zz", "sole_pos",
        "sole_axis", "com_ref", "zmp_ref", "support_ref")  # fmt: skip
    #: Row columns that are not in the log: the soles' CoPs in the sole frames (2 x 2).
    _UNLOGGED: ClassVar[dict[str, int]] = {"cop_in_sole": 4}

    def __init__(self, n: int, plant: Plant) -> None:
        self.n = n
        self.plant = plant
        self._columns: dict[str, tuple[int, int]] = {}
        width = 0
        for key in self._ROW:
            size = self._UNLOGGED.get(key) or math.prod(self._SHAPES[key])
            self._columns[key] = (width, width + size)
            width += size
        self._frame_width = (self._columns["meas_torso_angles"][1]
                             - self._columns["meas_joints"][0])
        self._contact_width = self._columns["zmp"][1] - self._columns["foot_force"][0]
        nq, ns = plant.mj_model.nq, plant.mj_model.nsensordata
        self._columns["qpos"] = (width, width + nq)
        self._columns["sensordata"] = (width + nq, width + nq + ns)
        self._rows = np.full((n, width + nq + ns), np.nan)
        self._scalars = {k: np.full(n, np.nan) for k in self._SCALARS}
        self._no_frame = np.full(self._frame_width, np.nan)
        self._no_telemetry = np.full(9, np.nan)
        self._refs = np.full(9, np.nan)  # the references' columns, filled each cycle
        self._support_ref: tuple = (None, _NO_POSE)  # (telemetry's support matrix, pose)
        self._bind_views()

    def _bind_views(self) -> None:
        """Take the views of the plant's state that the log copies each cycle.

        mjData's buffers stay put, so views taken once serve the whole run.
        """
        plant = self.plant
        d, ix = plant.mj_data, plant.index
        left, right = plant.truth.sole_sites
        self._state = (d.xpos[ix.torso_body], d.site_xmat[ix.torso_site])
        # the soles' zz, positions and x axes' (x, y) (xmat entries 0 and 3)
        self._soles = (d.site_xmat[left, 8:9], d.site_xmat[right, 8:9], d.site_xpos[left],
                       d.site_xpos[right], d.site_xmat[left, 0:4:3],
                       d.site_xmat[right, 0:4:3])  # fmt: skip
        self._mj_state = (d.qpos, d.sensordata)

    _VIEWS: ClassVar[tuple[str, ...]] = ("_state", "_soles", "_mj_state")

    def __getstate__(self) -> dict[str, object]:
        """The log without its views of mjData (a copy would detach them from the data)."""
        return {k: v for k, v in self.__dict__.items() if k not in self._VIEWS}

    def __setstate__(self, state: dict[str, object]) -> None:
        """Restore a copied log and take its views of the (copied) plant's mjData again."""
        self.__dict__.update(state)
        self._bind_views()

    def record(self, k: int, frame: SensorFrame | None, cmd: JointCommand, walk: np.ndarray,
               telemetry: Telemetry | None) -> None:
        """Store cycle ``k``.

        Args:
            k: Cycle index.
            frame: The frame the engine received (``None``: none, a dropped frame).
            cmd: The engine's command.
            walk: Walk velocity in force (vx, vy, vtheta) [m/s, m/s, rad/s].
            telemetry: The engine's telemetry; ``None`` leaves the references NaN.
        """
        sim = self.plant
        contact = sim.contacts()
        parts = [walk, cmd.positions, cmd.stiffness]
        if frame is None:  # a dropped frame leaves the readings NaN
            parts.append(self._no_frame)
        else:
            values = sim.sensor_path.readings_of(frame)  # the frame's fields as one array
            if values is not None:
                parts.append(values)
            else:  # a frame the faults made
                parts += (frame.joint_positions, frame.gyro, frame.accel, frame.fsr,
                          frame.torso_angles)
        force = contact.force.base  # force, CoPs, CoPs in the soles, FSRs, ZMP: one array
        if (force is not None and force.size == self._contact_width
                and contact.zmp_world.base is force):
            parts.append(force)
        else:
            parts += (contact.force, contact.cop_world.reshape(6),
                      contact.cop_in_sole.reshape(4), contact.fsr, contact.zmp_world)
        parts += self._state  # torso position, torso rotation
        parts += self._soles  # the soles' zz, positions and x axes (left, right each)
        if telemetry is not None:  # the ZMP reference's z stays NaN
            refs = self._refs
            references = getattr(type(telemetry), "references", None)
            if references is not None:  # the engine's floats, without its vectors
                refs[:5] = references(telemetry)
            else:
                refs[:3], refs[3:5] = telemetry.com, telemetry.zmp_ref[:2]
            refs[6:9] = self._support_pose(telemetry)
            parts.append(refs)
        else:
            parts.append(self._no_telemetry)
        parts += self._mj_state
        np.concatenate(parts, out=self._rows[k])
        scalars = self._scalars
        scalars["time"][k] = sim.time
        if telemetry is not None:
            scalars["support"][k] = SUPPORT_CODE.get(telemetry.support, -1)
        scalars["fallen"][k] = float(sim.fallen)

    def _support_pose(self, telemetry: Telemetry) -> tuple[float, ...]:
        """The planned support sole's ``(x, y, yaw)``, NaN for a telemetry without it.

        A :class:`~naogait.engine.telemetry.WalkTelemetry`'s support matrix is shared by a
        step's cycles: its pose is worked out once per matrix.
        """
        pose_of = getattr(type(telemetry), "support_sole_pose", None)
        if pose_of is None:
            return _NO_POSE
        soles = telemetry.__dict__.get("_soles")
        key = None if soles is None else soles[0]
        if key is None or key is not self._support_ref[0]:
            self._support_ref = (key, pose_of(telemetry))
        return self._support_ref[1]

    def _column(self, key: str, n: int) -> np.ndarray:
        """The first ``n`` rows of ``key``'s columns, shaped (n, *shape) (a view)."""
        lo, hi = self._columns[key]
        shape = self._SHAPES.get(key, (hi - lo,))
        return self._rows[:n, lo:hi].reshape(n, *shape)

    def truncate(self, n: int) -> None:
        """Keep only the first ``n`` cycles."""
        self.n = n

    def arrays(self) -> dict[str, np.ndarray]:
        """The log: the stored and the derived per-cycle arrays."""
        n = self.n
        ix = self.plant.index
        out = {k: (self._scalars[k][:n] if k in self._scalars else self._column(k, n))
               for k in self._SHAPES}
        qpos = self._column("qpos", n)
        sd = self._column("sensordata", n)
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
        axis = out.pop("sole_axis")
        out["sole_heading"] = np.arctan2(axis[:, :, 1], axis[:, :, 0])
        out["fallen"] = out["fallen"] > 0.5
        out["support"] = np.nan_to_num(out["support"], nan=-1.0).astype(np.int8)
        return out
