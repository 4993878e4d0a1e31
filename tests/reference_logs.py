"""Reference logs: short seeded runs whose every number a refactoring must reproduce.

Each case is a closed-loop simulation (open loop, AM, AM + timing, the default engine, a push,
the pendulum ball, tilt and release, the ``ideal`` preset). For each case the reference file
keeps:

- the SHA-256 of every array of the run's log and of the run's metrics (the closed loop:
  simulator and engine together);
- the frames the engine received, the calibration it was given and the walk commands with
  the cycle they were given at, so that the engine alone can be replayed without the
  simulator (the plant may change, the engine's answer to the same frames may not);
- the SHA-256 of the commands and of the engine's telemetry, cycle by cycle.

Record (only when the behaviour is meant to change, e.g. a new simulated plant):
``python tests/reference_logs.py --record``. Before recording, ``--compare`` says how far the
current code is from the file: per case, the largest difference of the commanded positions
over the first 100 and 300 cycles and over the whole case, and the first cycle that differs,
for the engine replayed on the recorded frames and for the closed loop. The file names the
platform it was recorded on; the exact comparison applies on that platform (see
``tests/test_reference_logs.py``).
"""

from __future__ import annotations

import argparse
import dataclasses
import hashlib
import json
import math
import platform
import sys
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from naogait.model import NaoModel
from naogait.signals import JointCommand, SensorFrame

REFERENCE_FILE = Path(__file__).parent / "data" / "reference_logs.npz"

#: Telemetry fields folded into the per-cycle digest (numbers, arrays, strings, flags).
TELEMETRY_FIELDS = (
    "time", "tick", "state", "support", "phase", "exchanged", "command", "com",
    "com_velocity", "com_acceleration", "zmp_mpc", "zmp_ref", "left_sole", "right_sole",
    "swing_target", "odometry", "measured_odometry", "ik_com_error", "held", "mode",
    "closed_loop", "calibrated", "sole_tilt", "sole_tilt_rate", "torso_tilt", "sensor_held",
    "am_shift", "am_bounded", "exchange_delayed", "step_delay", "predicted_exchange",
    "heading_error", "heading_correction",
)  # fmt: skip

#: Frame fields of the log, in SensorFrame order.
FRAME_KEYS = ("meas_joints", "meas_gyro", "meas_accel", "meas_fsr", "meas_torso_angles")


@dataclass(frozen=True)
class Case:
    """One reference run.

    Attributes:
        name: Case name (key prefix in the reference file).
        controller: ``"open_loop"``, ``"am"``, ``"am_timing"`` (the experiments' switches,
            heading off) or ``"default"`` (``WalkConfig()`` for the preset).
        preset: Reality-gap preset (``worn``: the plant the logs were first recorded on).
        seed: Simulation seed.
        duration: Simulated time [s].
        command: Walk command from t = 0 (vx, vy, vtheta).
        calibrated: Hand the engine the IMU offsets of a 5 s standing run first (as the
            experiments do).
        disturbances: Factory of the run's disturbances.
        foreign_cycles: Closed-loop cycles compared on another platform (see
            ``tests/test_reference_logs.py``); 0 where a last-bit difference already changes
            the first readings.
    """

    name: str
    controller: str
    preset: str = "worn"
    seed: int = 0
    duration: float = 4.0
    command: tuple[float, float, float] = (0.0, 0.0, 0.0)
    calibrated: bool = True
    disturbances: Callable[[], list] = field(default=lambda: [])
    foreign_cycles: int = 100


def _push() -> list:
    from naogait.sim import Push

    return [Push(2.0, 1.0, "left")]


def _ball() -> list:
    from naogait.sim import PendulumBall

    return [PendulumBall(1.0, side="back", energy=1.89)]


def _tilt() -> list:
    from naogait.sim import TiltRelease

    return [TiltRelease(math.radians(10.0))]


CASES: tuple[Case, ...] = (
    Case("open_loop_on_spot", "open_loop", calibrated=False),
    Case("am_on_spot", "am"),
    Case("am_timing_on_spot", "am_timing", seed=1),
    Case("default_forward", "default", duration=7.0, command=(0.15, 0.0, 0.0),
         calibrated=False),
    Case("push_on_spot", "am_timing", duration=4.0, disturbances=_push),
    Case("ball_on_spot", "am_timing", seed=2, duration=4.5, disturbances=_ball),
    # the tilted robot's first accelerometer reading lies on a quantisation step (0.175 m/s^2):
    # a last-bit difference (as 3.12's sum() once gave against 3.11's) flips it by a step and the
    # inertial board's angle by 0.3 rad, so another platform compares its engine replay only
    Case("tilt_release", "am", duration=3.0, disturbances=_tilt, foreign_cycles=0),
    Case("ideal_sideways", "default", preset="ideal", seed=3, command=(0.0, 0.05, 0.2),
         calibrated=False),
)  # fmt: skip

# (the step adjustment is off in the thesis' configurations; the references were recorded
# before it existed)
_SWITCHES = {
    "open_loop": {"angular_momentum": False, "step_timing": False, "heading": False,
                  "open_loop": True, "step_adjustment": False},
    "am": {"angular_momentum": True, "step_timing": False, "heading": False,
           "step_adjustment": False},
    "am_timing": {"angular_momentum": True, "step_timing": True, "heading": False,
                  "step_adjustment": False},
}  # fmt: skip


def walk_config(case: Case):
    """The engine configuration of ``case``."""
    from naogait.engine import WalkConfig
    from naogait.sim import walk_config_for

    if case.controller == "default":
        return walk_config_for(case.preset)
    return WalkConfig(**_SWITCHES[case.controller])


def calibration(case: Case):
    """The IMU offsets of a 5 s standing run of the same simulated robot (AM switches)."""
    from naogait.engine import WalkConfig, WalkEngine
    from naogait.sim import Simulation

    model = NaoModel.default()
    engine = WalkEngine(model, WalkConfig(**_SWITCHES["am"]))
    Simulation(model, preset=case.preset, seed=case.seed).run(engine, 5.0)
    return engine.attitude.calibration


def telemetry_digest(tel) -> bytes:
    """Bytes of the telemetry fields of one cycle (``b"none"`` without telemetry)."""
    if tel is None:
        return b"none"
    parts = []
    for name in TELEMETRY_FIELDS:
        value = getattr(tel, name)
        if isinstance(value, np.ndarray):
            parts.append(np.ascontiguousarray(value, dtype=float).tobytes())
        elif isinstance(value, tuple):
            parts.append(np.asarray(value, dtype=float).tobytes())
        else:
            parts.append(repr(value).encode())
    return b"|".join(parts)


def command_digest(cmd: JointCommand) -> bytes:
    """Bytes of one joint command."""
    return cmd.positions.tobytes() + cmd.stiffness.tobytes() + cmd.state.encode()


def sha(data: bytes) -> str:
    """SHA-256 hex digest."""
    return hashlib.sha256(data).hexdigest()


def array_digests(log: dict[str, np.ndarray]) -> dict[str, str]:
    """SHA-256 of every log array (shape and dtype included)."""
    out = {}
    for key in sorted(log):
        arr = np.ascontiguousarray(log[key])
        out[key] = sha(f"{arr.dtype}{arr.shape}".encode() + arr.tobytes())
    return out


def platform_fingerprint() -> dict[str, object]:
    """What the exact floating-point results depend on besides the code."""
    import mujoco
    import scipy

    simd = {}
    try:
        from numpy.lib._utils_impl import _opt_info  # numpy's SIMD dispatch report

        simd = {"numpy_simd": _opt_info()}
    except ImportError:  # pragma: no cover - numpy internals moved
        simd = {}
    return {"machine": platform.machine(), "python": platform.python_version(),
            "numpy": np.__version__, "scipy": scipy.__version__,
            "mujoco": mujoco.__version__, **simd}  # fmt: skip


@dataclass
class Recorded:
    """What one case produced."""

    log: dict[str, np.ndarray]
    metrics: dict
    commands: list[tuple[int, tuple[float, float, float]]]
    calibration: tuple[np.ndarray, np.ndarray] | None
    command_sha: list[str]
    telemetry_sha: list[str]


def run_case(case: Case) -> Recorded:
    """Run ``case`` in closed loop and collect its log and per-cycle digests."""
    from naogait.engine import WalkEngine
    from naogait.sim import Simulation

    model = NaoModel.default()
    cal = calibration(case) if case.calibrated else None
    engine = WalkEngine(model, walk_config(case), calibration=cal)
    sim = Simulation(model, preset=case.preset, seed=case.seed)
    command_sha: list[str] = []
    telemetry_sha: list[str] = []

    def on_cycle(_sim, _frame, cmd) -> None:
        command_sha.append(sha(command_digest(cmd)))
        telemetry_sha.append(sha(telemetry_digest(engine.telemetry)))

    result = sim.run(engine, case.duration, command=case.command,
                     disturbances=case.disturbances(), on_cycle=on_cycle)
    commands = [(0, case.command)]
    return Recorded(
        log=result.log, metrics=result.metrics(), commands=commands,
        calibration=None if cal is None else (cal.gyro_offset.copy(), cal.accel_offset.copy()),
        command_sha=command_sha, telemetry_sha=telemetry_sha)  # fmt: skip


def recorded_inputs(case: Case, arrays: dict[str, np.ndarray], meta: dict) -> tuple[
        dict[str, np.ndarray], tuple[np.ndarray, np.ndarray] | None,
        list[tuple[int, tuple[float, float, float]]]]:  # fmt: skip
    """What the engine of ``case`` was given: its frames, calibration and walk commands.

    In the order :func:`replay_engine` takes them, from the reference file's ``arrays`` and
    ``meta`` (:func:`load`).
    """
    frames = {key: arrays[f"{case.name}/{key}"] for key in ("time", *FRAME_KEYS)}
    cal = None
    if f"{case.name}/gyro_offset" in arrays:
        cal = (arrays[f"{case.name}/gyro_offset"], arrays[f"{case.name}/accel_offset"])
    commands = [(int(k), tuple(v)) for k, v in meta["cases"][case.name]["commands"]]
    return frames, cal, commands


def replay_engine(case: Case, frames: dict[str, np.ndarray],
                  cal: tuple[np.ndarray, np.ndarray] | None,
                  commands: list[tuple[int, tuple[float, float, float]]],
                  ) -> tuple[list[str], list[str], np.ndarray]:  # fmt: skip
    """Feed the recorded frames to a fresh engine.

    Returns:
        Per-cycle command and telemetry digests, and the commanded positions (n, 26).
    """
    from naogait.balance.attitude import Calibration
    from naogait.engine import WalkEngine

    model = NaoModel.default()
    calibration_ = None if cal is None else Calibration(gyro_offset=cal[0], accel_offset=cal[1])
    engine = WalkEngine(model, walk_config(case), calibration=calibration_)
    engine.reset()
    by_tick = dict(commands)
    command_sha, telemetry_sha, positions = [], [], []
    for k in range(len(frames["time"])):
        if k in by_tick:
            engine.command(*by_tick[k])
        frame = SensorFrame(float(frames["time"][k]),
                            *(frames[key][k] for key in FRAME_KEYS))  # fmt: skip
        cmd = engine.tick(frame)
        command_sha.append(sha(command_digest(cmd)))
        telemetry_sha.append(sha(telemetry_digest(engine.telemetry)))
        positions.append(cmd.positions)
    return command_sha, telemetry_sha, np.array(positions)


def record(path: Path = REFERENCE_FILE) -> None:
    """Run every case and write the reference file."""
    arrays: dict[str, np.ndarray] = {}
    meta: dict[str, object] = {"platform": platform_fingerprint(), "cases": {}}
    for case in CASES:
        rec = run_case(case)
        for key in ("time", *FRAME_KEYS, "cmd_positions", "cmd_stiffness"):
            arrays[f"{case.name}/{key}"] = rec.log[key]
        if rec.calibration is not None:
            arrays[f"{case.name}/gyro_offset"] = rec.calibration[0]
            arrays[f"{case.name}/accel_offset"] = rec.calibration[1]
        meta["cases"][case.name] = {
            "case": {k: v for k, v in dataclasses.asdict(case).items() if k != "disturbances"},
            "log_sha": array_digests(rec.log), "metrics": rec.metrics,
            "commands": rec.commands, "command_sha": rec.command_sha,
            "telemetry_sha": rec.telemetry_sha,
        }  # fmt: skip
        print(f"{case.name}: {len(rec.log['time'])} cycles, fell={rec.metrics['fell']}")
    arrays["meta_json"] = np.array(json.dumps(meta))
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(path, **arrays)
    print(f"wrote {path} ({path.stat().st_size / 1e3:.0f} kB)")


def compare(path: Path = REFERENCE_FILE) -> None:
    """Print how far the current engine and closed loop are from the reference file."""
    arrays, meta = load(path)

    def row(label: str, new: np.ndarray, old: np.ndarray) -> str:
        n = min(len(new), len(old))
        d = np.abs(new[:n] - old[:n]).max(axis=1)
        first = next((k for k, v in enumerate(d) if v != 0.0), None)
        return (f"  {label:12s} max |dq| first 100: {d[:100].max():.1e}, "
                f"300: {d[:300].max():.1e}, all: {d.max():.1e} rad; first differing cycle "
                f"{first}; {len(new)} cycles against {len(old)}")

    for case in CASES:
        _, _, replayed = replay_engine(case, *recorded_inputs(case, arrays, meta))
        recorded = arrays[f"{case.name}/cmd_positions"]
        print(case.name)
        print(row("replay", replayed, recorded))
        print(row("closed loop", run_case(case).log["cmd_positions"], recorded))


def load(path: Path = REFERENCE_FILE) -> tuple[dict[str, np.ndarray], dict]:
    """The reference arrays and metadata."""
    with np.load(path, allow_pickle=False) as data:
        arrays = {k: data[k] for k in data.files}
    meta = json.loads(str(arrays.pop("meta_json")))
    return arrays, meta


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--record", action="store_true", help="run the cases, write the file")
    parser.add_argument("--compare", action="store_true",
                        help="print how far the current code is from the file")
    args = parser.parse_args()
    if args.compare:
        compare()
    elif args.record:
        record()
    else:
        parser.print_help()
        sys.exit(2)
