"""The record of a LoLA run: the per-frame :class:`LolaLog` and the :class:`LolaRunResult`."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from naogait.backends.lola_protocol import MALFORMED_REASONS
from naogait.backends.lola_safety import Phase
from naogait.signals import N_FSR, N_JOINTS

#: LED states in the order of their codes in the log.
LED_STATES: tuple[str, ...] = ("standing", "walking", "fallen", "error")
#: Battery entries in the order of the log's ``battery`` columns (whatever the wire layout).
BATTERY_FIELDS: tuple[str, ...] = ("charge", "status", "current", "temperature")
#: Why a run ended.
END_REASONS: tuple[str, ...] = ("stopped", "disconnected", "silent", "no_valid_packet",
                                 "server_restart")


@dataclass
class LolaLog:
    """Per-frame record of a run (one row per packet), saved as ``.npz`` by :meth:`save`.

    Names shared with the simulator's log (:meth:`naogait.sim.Simulation.run`) mean the same:
    ``time`` [s] (packet count x period), ``walk_command`` (vx, vy, vtheta in force),
    ``cmd_positions``, ``cmd_stiffness`` (N, 26; what was sent, NaN when nothing was),
    ``meas_joints`` (N, 26), ``meas_gyro``, ``meas_accel`` (N, 3), ``meas_fsr`` (N, 8) [N],
    ``meas_torso_angles`` (N, 2) (the frame the engine received; NaN for a refused packet),
    ``com_ref``, ``zmp_ref`` (N, 3; engine telemetry of the tick that answered, NaN if none),
    ``support`` (0 left, 1 right, -1 unknown).

    LoLA's own: ``packet_ok``, ``fresh`` (engine answered in time), ``missed`` (deadline
    missed), ``malformed_reason`` (index into ``malformed_reasons``, -1 if fine), ``phase``
    (:class:`Phase` value, names in ``phases``), ``led_state`` (index into ``led_states``),
    ``meas_stiffness``, ``meas_temperature`` [deg C], ``meas_temperature_status``,
    ``meas_current`` [A] (N, 26), ``meas_battery`` (N, 4; :data:`BATTERY_FIELDS`), ``tilt``
    [rad], ``engine_tick`` (wall [s] of the tick that answered, NaN if none),
    ``answer_latency`` (wall [s] from arrival to sending), ``packet_gap`` (wall [s] since the
    previous packet), ``skipped`` (older packets dropped in the same read).
    """

    rows: dict[str, list] = field(default_factory=lambda: {k: [] for k in _LOG_FIELDS})

    def append(self, **values: object) -> None:
        """Add one frame; every field of ``_LOG_FIELDS`` must be given."""
        for key in _LOG_FIELDS:
            self.rows[key].append(values[key])

    def __len__(self) -> int:
        return len(self.rows["time"])

    def arrays(self) -> dict[str, np.ndarray]:
        """The log as numpy arrays plus the name tables."""
        out: dict[str, np.ndarray] = {}
        for key, (shape, dtype) in _LOG_FIELDS.items():
            rows = self.rows[key]
            out[key] = (np.array(rows, dtype=dtype) if rows
                        else np.zeros((0, *shape), dtype=dtype))  # fmt: skip
        out["malformed_reasons"] = np.array(MALFORMED_REASONS)
        out["led_states"] = np.array(LED_STATES)
        out["phases"] = np.array([p.name.lower() for p in Phase])
        return out

    def save(self, path: str | Path) -> Path:
        """Write the log to ``path`` (``.npz``, compressed) and return the path."""
        path = Path(path)
        np.savez_compressed(path, **self.arrays())
        return path


_LOG_FIELDS: dict[str, tuple[tuple[int, ...], type]] = {
    "time": ((), float), "walk_command": ((3,), float),
    "cmd_positions": ((N_JOINTS,), float), "cmd_stiffness": ((N_JOINTS,), float),
    "meas_joints": ((N_JOINTS,), float), "meas_gyro": ((3,), float),
    "meas_accel": ((3,), float), "meas_fsr": ((N_FSR,), float),
    "meas_torso_angles": ((2,), float), "com_ref": ((3,), float), "zmp_ref": ((3,), float),
    "support": ((), np.int8),
    "packet_ok": ((), bool), "fresh": ((), bool), "missed": ((), bool),
    "malformed_reason": ((), int), "phase": ((), int), "led_state": ((), int),
    "meas_stiffness": ((N_JOINTS,), float), "meas_temperature": ((N_JOINTS,), float),
    "meas_temperature_status": ((N_JOINTS,), float), "meas_current": ((N_JOINTS,), float),
    "meas_battery": ((4,), float), "tilt": ((), float), "engine_tick": ((), float),
    "answer_latency": ((), float), "packet_gap": ((), float), "skipped": ((), int),
}  # fmt: skip


@dataclass(frozen=True)
class LolaRunResult:
    """Summary of :meth:`naogait.backends.lola_client.LolaClient.run`.

    Attributes:
        end_reason: ``"stopped"`` (stop sequence finished), ``"disconnected"``, ``"silent"``
            (and LoLA did not come back within ``reconnect_timeout``), ``"no_valid_packet"``
            (none within ``first_packet_timeout`` of packets) or ``"server_restart"`` (LoLA
            left and came back; the robot was crouched from its measured pose and released).
        frames: Packets answered or refused (reads).
        ticks: Engine ticks whose command arrived in time.
        missed_deadlines: Frames the engine did not answer by the deadline.
        malformed: Refused packets by reason (:data:`MALFORMED_REASONS`).
        skipped_packets: Older packets dropped because several were queued.
        late_packets: Gaps between packets over ``late_packet_factor`` x period.
        engine_errors: Ticks that raised.
        non_finite_commands: Engine commands refused for NaN or inf.
        reconnects: Times LoLA left and the client connected again.
        repeated_packets: Packets equal to one of the last ``repeat_window`` (a stale repeat;
            LoLA packets carry no sequence number, so reordering cannot be told otherwise).
        truncated_packets: Packets cut short by the connection closing.
        command_safety: What the command policy did (:class:`~naogait.command_safety.
            SafetyCounts`).
        safe_reason: Why the safe crouch was entered, or None.
        final_phase: Phase at the end, lower-case.
        log: The per-frame log.
    """

    end_reason: str
    frames: int
    ticks: int
    missed_deadlines: int
    malformed: dict[str, int]
    skipped_packets: int
    late_packets: int
    engine_errors: int
    non_finite_commands: int
    safe_reason: str | None
    final_phase: str
    log: LolaLog
    reconnects: int = 0
    repeated_packets: int = 0
    truncated_packets: int = 0
    command_safety: dict[str, int] = field(default_factory=dict)

    def summary(self) -> dict[str, object]:
        """The scalar fields as a JSON-friendly mapping."""
        return {"end_reason": self.end_reason, "frames": self.frames, "ticks": self.ticks,
                "missed_deadlines": self.missed_deadlines, "malformed": dict(self.malformed),
                "skipped_packets": self.skipped_packets, "late_packets": self.late_packets,
                "engine_errors": self.engine_errors,
                "non_finite_commands": self.non_finite_commands,
                "safe_reason": self.safe_reason, "final_phase": self.final_phase,
                "reconnects": self.reconnects, "repeated_packets": self.repeated_packets,
                "truncated_packets": self.truncated_packets,
                "command_safety": dict(self.command_safety)}
