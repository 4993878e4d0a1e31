"""Framing LoLA's byte stream: :class:`PacketReader` cuts it into 896-byte sensor packets.

Bytes that arrive together (no pause longer than ``assembly_timeout``) form one read; a read of
k x 896 bytes holds k packets, of which the newest is used and the older ones are counted as
skipped (the client was late); any other size is a malformed read. Nothing for
``silence_timeout`` (``first_packet_timeout`` before the first packet) raises :class:`Silent`,
a closed or reset connection :class:`Disconnected` (with the bytes of a packet cut short).
"""

from __future__ import annotations

import socket
import time
from dataclasses import dataclass

from naogait.backends.lola_config import LolaConfig
from naogait.backends.lola_protocol import SENSOR_PACKET_SIZE
from naogait.errors import NaogaitError

_RECV_SIZE = 16 * SENSOR_PACKET_SIZE


class Disconnected(NaogaitError):
    """The peer closed the socket; ``partial_bytes`` of a packet had arrived (0: none)."""

    def __init__(self, message: str, partial_bytes: int = 0) -> None:
        super().__init__(message)
        self.partial_bytes = partial_bytes


class Silent(NaogaitError):
    """No packet for ``silence_timeout``."""


@dataclass(frozen=True)
class RawRead:
    """One framed read.

    Attributes:
        data: The newest complete packet, or None if the read was not a whole number of
            packets.
        nbytes: Bytes in the read.
        skipped: Older complete packets in the same read (the client was late).
        arrival: ``perf_counter`` when the first byte arrived [s].
    """

    data: bytes | None
    nbytes: int
    skipped: int
    arrival: float


class PacketReader:
    """Cuts LoLA's byte stream into packets (see the module docstring)."""

    def __init__(self, sock: socket.socket, config: LolaConfig) -> None:
        """Read from ``sock`` with ``config``'s timeouts."""
        self._sock = sock
        self._config = config
        self._started = False

    def read(self) -> RawRead:
        """Block until the next packet (or group of bytes) has arrived.

        Raises:
            Disconnected: The peer closed the socket or reset the connection.
            Silent: Nothing arrived for ``silence_timeout`` (``first_packet_timeout`` before
                the first packet).
        """
        sock = self._sock
        timeout = (self._config.silence_timeout if self._started
                   else self._config.first_packet_timeout)  # fmt: skip
        sock.settimeout(timeout)
        try:
            buf = bytearray(self._recv())
        except TimeoutError:
            raise Silent(f"no LoLA packet for {timeout} s") from None
        self._started = True
        arrival = time.perf_counter()
        sock.settimeout(self._config.assembly_timeout)
        while len(buf) % SENSOR_PACKET_SIZE:
            try:
                buf += self._recv()
            except TimeoutError:
                break
            except Disconnected as exc:  # closed in the middle of a packet
                raise Disconnected(str(exc), len(buf) % SENSOR_PACKET_SIZE) from None
        count, rest = divmod(len(buf), SENSOR_PACKET_SIZE)
        if rest:
            return RawRead(None, len(buf), 0, arrival)
        return RawRead(bytes(buf[-SENSOR_PACKET_SIZE:]), len(buf), count - 1, arrival)

    def _recv(self) -> bytes:
        try:
            chunk = self._sock.recv(_RECV_SIZE)
        except (ConnectionResetError, BrokenPipeError) as exc:
            raise Disconnected(f"LoLA connection lost: {exc}") from None
        if not chunk:
            raise Disconnected("LoLA closed the connection")
        return chunk
