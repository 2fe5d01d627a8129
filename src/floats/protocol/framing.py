"""Cutting a client's byte stream into requests.

Tracksail's clients end a request with NUL, ``\\n``, ``\\r\\n`` or nothing at all (Tracksail itself
treats whatever one ``read()`` returns as one request). :class:`RequestFramer` handles all four:

* ``\\0``, ``\\n`` and ``\\r`` each end a request; empty requests (the ``\\n`` of a ``\\r\\n``,
  a ``\\0`` after a ``\\n``) are dropped silently, so any mix of terminators gives one reply per
  request.
* Bytes left without a terminator at the end of a read:
  - from a client that has never sent a terminator (a Tracksail-style client), they are a
    request at once, unless they could be the start of a longer command (``get comp``,
    ``set rudder``), in which case the framer waits up to ``idle_s`` for more bytes;
  - from a client that has sent terminators before, they wait for the terminator, or
    ``idle_s`` seconds of silence, whichever comes first.
* A request longer than ``max_bytes`` (255, Tracksail's buffer) is answered once with an error
  (the framer yields :data:`OVERLONG`) and the rest of it, up to its terminator, is discarded.
"""

from __future__ import annotations

import re

from .commands import MAX_REQUEST_BYTES, could_continue

OVERLONG = b""  # the marker the framer yields for a request that was too long (never empty data)
_TERMINATOR = re.compile(rb"[\0\n\r]")


class RequestFramer:
    """Per-client request splitter; not thread-safe (one per connection, used by the I/O loop).

    ``feed(data, now)`` and ``flush_due(now)`` return the requests that are complete, in order:
    each a non-empty ``bytes`` request or :data:`OVERLONG`.
    """

    def __init__(self, max_bytes: int = MAX_REQUEST_BYTES, idle_s: float = 0.2):
        self.max_bytes = int(max_bytes)
        self.idle_s = float(idle_s)
        self._buf = bytearray()
        self._last_rx = 0.0
        self._discarding = False
        self.seen_terminator = False

    @property
    def pending(self) -> int:
        """Bytes held back, waiting for a terminator."""
        return len(self._buf)

    def deadline(self) -> float | None:
        """When the held-back bytes become a request by themselves (None if nothing is held)."""
        return self._last_rx + self.idle_s if self._buf else None

    def feed(self, data: bytes, now: float) -> list[bytes]:
        out: list[bytes] = []
        pos = 0
        for m in _TERMINATOR.finditer(data):
            self._take_line(data[pos:m.start()], out)
            pos = m.end()
            self.seen_terminator = True
        tail = data[pos:]
        if tail:
            if self._discarding:
                return out
            self._buf += tail
            self._last_rx = now
            if len(self._buf) > self.max_bytes:
                out.append(OVERLONG)
                self._buf.clear()
                self._discarding = True
            elif not self.seen_terminator and not could_continue(bytes(self._buf)):
                self._emit(bytes(self._buf), out)
                self._buf.clear()
        return out

    def flush_due(self, now: float) -> list[bytes]:
        """The held-back bytes as a request if the client has been silent for ``idle_s``."""
        out: list[bytes] = []
        if self._buf and now - self._last_rx >= self.idle_s:
            self._emit(bytes(self._buf), out)
            self._buf.clear()
        return out

    def _take_line(self, piece: bytes, out: list[bytes]) -> None:
        if self._discarding:  # the end of an overlong request: drop it, resume after it
            self._discarding = False
            self._buf.clear()
            return
        if self._buf:
            piece = bytes(self._buf) + piece
            self._buf.clear()
        if len(piece) > self.max_bytes:
            out.append(OVERLONG)
        else:
            self._emit(piece, out)

    @staticmethod
    def _emit(line: bytes, out: list[bytes]) -> None:
        if line.strip(b" \t"):
            out.append(line)
