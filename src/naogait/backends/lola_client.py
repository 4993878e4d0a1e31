"""The NAO V6 client over LoLA: one sensor packet in, one engine tick, one actuator map out.

Every 12 ms LoLA writes one 896-byte sensor packet to its Unix socket; the client answers each
packet with one actuator map (``shared/nao/lola.md``). :class:`LolaClient` connects, runs the
engine on its own thread (:class:`~naogait.backends.lola_worker.EngineWorker`) and serves the
packets with a :class:`~naogait.backends.lola_session.Session` (read, decode, supervise, tick
within the deadline, answer, log; the steps are listed there) until the stop sequence of the
:class:`~naogait.backends.lola_safety.SafetySupervisor` (stand, crouch, release) ends.
If LoLA leaves during the run (closed, reset, silent) the client connects again within
``reconnect_timeout``; a LoLA that comes back gets the robot crouched from its measured pose
and released, and the run ends as ``server_restart`` (the engine is not resumed).

Walk commands (:meth:`LolaClient.command`, :meth:`~LolaClient.walk_to`,
:meth:`~LolaClient.set_footsteps`, :meth:`~LolaClient.stand`,
:meth:`~LolaClient.stop_walking`, :meth:`~LolaClient.request_stop`) may come from any
thread; they reach the engine on its thread, in order, with the next frame it is given (a
walk only once the ramp-up is over).
"""

from __future__ import annotations

import dataclasses
import logging
import math
import socket
import sys
import threading
import time
from collections.abc import Callable, Iterable

from naogait.backends.lola_config import LolaConfig
from naogait.backends.lola_log import LolaRunResult
from naogait.backends.lola_protocol import LedFrame
from naogait.backends.lola_safety import Phase, SafetySupervisor
from naogait.backends.lola_session import Requests, Session
from naogait.backends.lola_worker import EngineWorker
from naogait.command_safety import SafetyLimits
from naogait.errors import InvalidCommand, InvalidInput, NaogaitError
from naogait.model import NaoModel
from naogait.signals import Engine
from naogait.walk.footstep_requests import FootstepRequest

logger = logging.getLogger("naogait.backends.lola")


class LolaConnectionError(NaogaitError, ConnectionError):
    """The LoLA socket could not be reached."""


class LolaClient:
    """Drives a walking engine on a NAO V6 through LoLA (see the module docstring).

    Example::

        engine = naogait.WalkEngine(model, naogait.WalkConfig.nao_v6())  # 12 ms cycle
        client = LolaClient(engine)
        client.command(0.1, 0.0, 0.0)                    # walks once the ramp-up is over
        result = client.run(duration=20.0)               # then stands, crouches, releases
    """

    def __init__(self, engine: Engine, config: LolaConfig | None = None,
                 model: NaoModel | None = None) -> None:
        """Create a client (nothing is connected yet).

        Args:
            engine: The walking engine (:class:`naogait.signals.Engine`); its ``period`` must
                equal ``config.period``; its ``holding_command``, if any, sets where the
                ramp-up starts (:mod:`naogait.backends.lola_safety`).
            config: Client settings (default :class:`LolaConfig`).
            model: NAO model for the joint limits (default ``NaoModel.default()``).

        Raises:
            InvalidInput: The engine's period differs from LoLA's cycle.
        """
        self.config = config or LolaConfig()
        period = engine.period
        if not (isinstance(period, int | float) and math.isclose(period, self.config.period,
                                                                 rel_tol=1e-6)):
            raise InvalidInput(f"engine.period must equal the LoLA cycle {self.config.period} s,"
                               f" got {period!r}")
        self.engine = engine
        model = model or NaoModel.default()
        limits = SafetyLimits.for_model(model, self.config.period)
        self.supervisor = SafetySupervisor(self.config, limits.lower, limits.upper,
                                           engine.holding_command, limits.max_step)
        self._requests = Requests()
        self._led_cache: dict[tuple[str, int], LedFrame] = {}

    # ----------------------------------------------------------------- thread-safe control
    def command(self, vx: float, vy: float, vtheta: float) -> None:
        """Walk with (vx [m/s], vy [m/s], vtheta [rad/s]) once running (any thread).

        Raises:
            InvalidCommand: A value is not a finite number.
        """
        values = (vx, vy, vtheta)
        for name, value in zip(("vx", "vy", "vtheta"), values, strict=True):
            if not (isinstance(value, int | float) and not isinstance(value, bool)
                    and math.isfinite(value)):
                raise InvalidCommand(f"{name} must be a finite number, got {value!r}")
        self._requests.command(float(vx), float(vy), float(vtheta))

    def walk_to(self, x: float, y: float, theta: float) -> None:
        """Walk to the pose (x [m], y [m], theta [rad]) once running (any thread).

        The pose is in the frame of the robot when the engine receives it
        (:meth:`naogait.engine.WalkEngine.walk_to`).

        Raises:
            InvalidCommand: A value is not a finite number.
        """
        for name, value in zip(("x", "y", "theta"), (x, y, theta), strict=True):
            if not (isinstance(value, int | float) and not isinstance(value, bool)
                    and math.isfinite(value)):
                raise InvalidCommand(f"walk_to {name} must be a finite number, got {value!r}")
        self._requests.walk_to(float(x), float(y), float(theta))

    def set_footsteps(self, steps: object) -> None:
        """Walk these footsteps once running, then stand (any thread).

        Each is ``(side, x, y, yaw[, duration])`` or a mapping with those keys
        (:meth:`naogait.engine.WalkEngine.set_footsteps`); they are checked here, clipped by
        the engine.

        Raises:
            InvalidInput: A malformed footstep.
        """
        if isinstance(steps, str | bytes) or not isinstance(steps, Iterable):
            raise InvalidInput(f"steps must be a sequence of footsteps, got {steps!r}")
        parsed = tuple(FootstepRequest.parse(item, i) for i, item in enumerate(steps))
        if not parsed:
            raise InvalidInput("steps must hold at least one footstep")
        self._requests.footsteps(parsed)

    def stand(self) -> None:
        """Stop walking and stand (any thread)."""
        self._requests.stand()

    def stop_walking(self) -> None:
        """Finish the running step, then stand with the feet side by side (any thread).

        Unlike :meth:`request_stop`, the run goes on.
        """
        self._requests.stop_walking()

    def request_stop(self) -> None:
        """End the run: stand, crouch, release stiffness (any thread)."""
        self._requests.request_stop()

    # ----------------------------------------------------------------- the run
    def connect(self) -> socket.socket:
        """Connect to ``config.socket_path``, retrying for ``connect_timeout``.

        Raises:
            LolaConnectionError: Still unreachable after ``connect_timeout``.
        """
        deadline = time.monotonic() + self.config.connect_timeout
        while True:
            sock = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
            try:
                sock.connect(self.config.socket_path)
                return sock
            except (FileNotFoundError, ConnectionRefusedError) as exc:
                sock.close()
                if time.monotonic() > deadline:
                    raise LolaConnectionError(
                        f"cannot connect to LoLA at {self.config.socket_path!r} within "
                        f"{self.config.connect_timeout} s: {exc}") from None
                time.sleep(0.05)

    def _resumable(self) -> bool:
        """A run that lost LoLA is worth a reconnection: it had started and not ended.

        After a reconnection the robot is crouched and released, so one is enough.
        """
        return (self.config.reconnect_timeout > 0.0 and self.supervisor.safe_reason
                != "server_restart" and self.supervisor.phase not in (Phase.WAITING,
                                                                       Phase.DONE))

    def _reconnect(self, deadline: float) -> socket.socket | None:
        """Connect again before ``deadline`` (``time.monotonic``); None if LoLA is not back."""
        while time.monotonic() < deadline:
            sock = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
            try:
                sock.connect(self.config.socket_path)
                return sock
            except (FileNotFoundError, ConnectionRefusedError):
                sock.close()
                time.sleep(0.02)
        return None

    def run(self, duration: float | None = None, stop_event: threading.Event | None = None,
            on_frame: Callable[[LolaClient], None] | None = None) -> LolaRunResult:
        """Connect, ramp up, run the engine, and stop after ``duration`` or on request.

        Args:
            duration: Time from the end of the ramp-up to the stop [s] (packets x period,
                whatever the phase, the safe crouch included); then the stop sequence runs.
                None: until :meth:`request_stop` or ``stop_event``.
            stop_event: Setting it requests the stop (like :meth:`request_stop`).
            on_frame: Called after each answered frame on the loop thread (for tests and
                tools; keep it short).

        Returns:
            Counters and the per-frame log.

        Raises:
            LolaConnectionError: LoLA is unreachable.
            InvalidInput: ``duration`` is negative or not finite.
        """
        if duration is not None and not (math.isfinite(duration) and duration >= 0.0):
            raise InvalidInput(f"duration must be a finite number >= 0 [s], got {duration!r}")
        cfg = self.config
        sock = self.connect()
        worker = EngineWorker(self.engine)
        old_switch = sys.getswitchinterval()
        sys.setswitchinterval(cfg.gil_switch_interval)
        self.supervisor.reset()
        session = Session(sock, worker, self.supervisor, self._requests, cfg, self._led_cache)
        state = session.state
        reconnects = 0
        frame_hook = None if on_frame is None else lambda: on_frame(self)
        try:
            reason = session.run(duration, stop_event, frame_hook)
            if reason in ("disconnected", "silent") and self._resumable():
                deadline = time.monotonic() + cfg.reconnect_timeout
                lost_in = self.supervisor.phase
                self.supervisor.resume_after_restart()
                while time.monotonic() < deadline:  # a LoLA going down may still accept
                    sock.close()
                    new = self._reconnect(deadline)
                    if new is None:
                        break
                    sock = new
                    resumed = dataclasses.replace(
                        cfg, first_packet_timeout=max(deadline - time.monotonic(), 0.01))
                    session = Session(sock, worker, self.supervisor, self._requests, resumed,
                                      self._led_cache, state)
                    again = session.run(duration, stop_event, frame_hook)
                    if self.supervisor.phase is not Phase.WAITING:  # LoLA answered
                        logger.warning("LoLA came back: the robot was crouched from its "
                                       "measured pose and released")
                        reconnects += 1
                        reason = "server_restart" if again == "stopped" else again
                        break
                if not reconnects:
                    self.supervisor.phase = lost_in  # report the phase LoLA was lost in
            state.end_reason = reason
        finally:
            sys.setswitchinterval(old_switch)
            worker.close()
            sock.close()
        return LolaRunResult(
            end_reason=state.end_reason, frames=state.frames, ticks=state.ticks,
            missed_deadlines=state.missed, malformed=dict(state.malformed),
            skipped_packets=state.skipped, late_packets=state.late_packets,
            engine_errors=state.engine_errors,
            non_finite_commands=self.supervisor.non_finite_commands,
            reconnects=reconnects, repeated_packets=state.repeated_packets,
            truncated_packets=state.truncated_packets,
            command_safety=self.supervisor.safety_counts.as_dict(),
            safe_reason=self.supervisor.safe_reason,
            final_phase=self.supervisor.phase.name.lower(), log=state.log)
