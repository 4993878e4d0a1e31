"""The engine on its own thread: :class:`EngineWorker` runs one ``engine.tick`` at a time.

The LoLA session hands each frame to the worker and waits for its command until a deadline
(:mod:`naogait.backends.lola_session`); a tick that is still running when the next frame
arrives is not interrupted, and the frames that arrive meanwhile are not given to it. Walk
calls (``engine.command``, ``engine.stand``, ``engine.walk_to``, ``engine.set_footsteps``,
``engine.stop``) queued with a frame run on the worker's thread, in order, just before that
frame's tick, so the engine is only ever touched from one thread.
"""

from __future__ import annotations

import logging
import threading
import time
from dataclasses import dataclass

import numpy as np

from naogait.signals import Engine, JointCommand, SensorFrame, Telemetry

logger = logging.getLogger("naogait.backends.lola")


@dataclass(frozen=True)
class EngineResult:
    """One tick's outcome.

    Attributes:
        seq: Sequence number of the frame it answers.
        command: The engine's command, or None if the tick raised.
        error: The exception the tick raised, if any.
        duration: Wall time of the tick [s].
        telemetry: ``engine.telemetry`` right after the tick (None if the engine has none).
    """

    seq: int
    command: JointCommand | None
    error: BaseException | None
    duration: float
    telemetry: Telemetry | None = None


class EngineWorker:
    """Runs ``engine.tick`` on a daemon thread, one frame at a time.

    :meth:`submit` refuses a frame while a tick is running; :meth:`wait` waits for one frame's
    result until a deadline; :meth:`take_late` returns a result that arrived after its
    deadline (once).
    """

    def __init__(self, engine: Engine) -> None:
        """Start the thread for ``engine``."""
        self._engine = engine
        self._cv = threading.Condition()
        self._job: tuple[int, SensorFrame, list[tuple]] | None = None
        self._result: EngineResult | None = None
        self._consumed = True
        self._busy = False
        self._closed = False
        self.call_errors = 0
        self.walk_command = np.zeros(3)  # (vx, vy, vtheta) in force, as the engine clipped it
        self.call_error: BaseException | None = None  # the last call's refusal, if any
        self._thread = threading.Thread(target=self._loop, name="naogait-engine", daemon=True)
        self._thread.start()

    @property
    def busy(self) -> bool:
        """True while a tick runs."""
        with self._cv:
            return self._busy

    def submit(self, seq: int, frame: SensorFrame, calls: list[tuple]) -> bool:
        """Queue ``calls`` and a tick.

        A call is ``("command", vx, vy, vtheta)``, ``("stand",)``, ``("walk_to", x, y,
        theta)``, ``("footsteps", steps)`` or ``("stop",)`` (finish the step, stand).

        Returns:
            False (nothing queued) while the previous tick is still running.
        """
        with self._cv:
            if self._busy or self._closed:
                return False
            self._job = (seq, frame, list(calls))
            self._busy = True
            self._cv.notify_all()
            return True

    def wait(self, seq: int, deadline: float) -> EngineResult | None:
        """The result of frame ``seq`` if it is ready by ``deadline`` (``perf_counter`` [s])."""
        with self._cv:
            while self._result is None or self._result.seq != seq:
                remaining = deadline - time.perf_counter()
                if remaining <= 0.0:
                    return None
                self._cv.wait(remaining)
            self._consumed = True
            return self._result

    def take_late(self) -> EngineResult | None:
        """A finished result nobody has taken yet (it came after its deadline), else None."""
        with self._cv:
            if self._consumed or self._result is None:
                return None
            self._consumed = True
            return self._result

    def close(self, timeout: float = 1.0) -> None:
        """Stop the thread (waits up to ``timeout`` [s] for a running tick)."""
        with self._cv:
            self._closed = True
            self._cv.notify_all()
        self._thread.join(timeout)

    def _call(self, call: tuple) -> None:
        """Run one walk call on the engine (an engine without the capability raises)."""
        kind, args = call[0], call[1:]
        engine = self._engine
        if kind == "command":
            clipped = engine.command(*args)
            self.walk_command = np.array(clipped.as_tuple(), dtype=float)
        elif kind == "stand":
            engine.stand()
            self.walk_command = np.zeros(3)
        elif kind == "walk_to":
            engine.walk_to(*args)
        elif kind == "footsteps":
            engine.set_footsteps(*args)
        elif kind == "stop":
            engine.stop()
        else:
            raise ValueError(f"unknown engine call {call!r}")

    def _loop(self) -> None:
        while True:
            with self._cv:
                while self._job is None and not self._closed:
                    self._cv.wait()
                if self._closed:
                    return
                seq, frame, calls = self._job
                self._job = None
            for call in calls:
                try:
                    self._call(call)
                except Exception as exc:
                    self.call_errors += 1
                    self.call_error = exc
                    logger.exception("engine call %s failed", call)
            t0 = time.perf_counter()
            command, error = None, None
            try:
                command = self._engine.tick(frame)
            except Exception as exc:
                error = exc
            telemetry = self._engine.telemetry
            walk = getattr(telemetry, "command", ()) if telemetry is not None else ()
            if walk is None:
                self.walk_command = np.zeros(3)
            elif len(walk) == 3:
                self.walk_command = np.array(walk, dtype=float)
            result = EngineResult(seq, command, error, time.perf_counter() - t0, telemetry)
            with self._cv:
                self._result = result
                self._consumed = False
                self._busy = False
                self._cv.notify_all()
