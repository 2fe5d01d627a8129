"""Cutting a client's byte stream into requests.

Tracksail treats whatever one ``read()`` of at most 255 bytes returns as one request; its clients
end a request with NUL, ``\\n``, ``\\r\\n`` or nothing at all. :class:`RequestFramer` handles all
of them:

* ``\\0``, ``\\n`` and ``\\r`` each end a request; empty requests (the ``\\n`` of a ``\\r\\n``,
  a ``\\0`` after a ``\\n``) are dropped silently, so any mix of terminators gives one reply per
  request.
* Bytes left without a terminator at the end of a read:
  - from a client that has never sent a terminator (a Tracksail-style client), they are a
    request at once, unless they could be the start of a longer command (``get comp``,
    ``set rudder``), in which case the framer waits up to ``idle_s`` for more bytes;
  - from a client that has sent terminators before, they wait for the terminator, or
    ``idle_s`` seconds of silence, whichever comes first.
* A request longer than ``max_bytes`` (255, Tracksail's buffer) is cut as Tracksail cuts it: its
  first ``max_bytes`` bytes are the request, and the rest is discarded up to the next request
  boundary: a terminator, a read that starts a new request (``get ``/``set ``, after leading
  blanks and control bytes), or a read after ``idle_s`` of silence. So a client that never
  sends terminators is never left unheard (its next request is a new read).
* ``per_read=True`` (``floats serve --tracksail-only``): a read that holds more than one
  terminated request is one request, the whole read, as Tracksail takes it (its field splitter
  then stops at the first ``\\n``/``\\r``; a NUL stays inside the text), and bytes left
  without a terminator are a request at once (unless they could continue) even from a client
  that has used terminators.
"""

from __future__ import annotations

import re

from .commands import MAX_REQUEST_BYTES, could_continue

_TERMINATOR = re.compile(rb"[\0\n\r]")
_REQUEST_START = re.compile(rb"[\x00-\x20]*(?:get|set) ", re.IGNORECASE)


def _blank(piece: bytes) -> bool:
    """Nothing left after Java's trim (every byte up to 0x20)."""
    return all(b <= 0x20 for b in piece)


class RequestFramer:
    """Per-client request splitter; not thread-safe (one per connection, used by the I/O loop).

    ``feed(data, now)`` (one call per socket read) and ``flush_due(now)`` return the requests
    that are complete, in order, each a non-empty ``bytes`` of at most ``max_bytes``.
    """

    def __init__(self, max_bytes: int = MAX_REQUEST_BYTES, idle_s: float = 0.2,
                 per_read: bool = False):
        self.max_bytes = int(max_bytes)
        self.idle_s = float(idle_s)
        self.per_read = bool(per_read)
        self._buf = bytearray()
        self._last_rx = -1e18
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
        if self._discarding and (now - self._last_rx >= self.idle_s
                                 or _REQUEST_START.match(data)):
            self._discarding = False  # a new read, a new request (as Tracksail reads them)
        self._last_rx = now
        if self.per_read and not self._discarding:
            pieces = _TERMINATOR.split(data)
            if sum(1 for p in pieces[:-1] if not _blank(p)) + (not _blank(pieces[-1])) > 1:
                self.seen_terminator = True
                self._emit(bytes(self._buf) + data, out)  # several requests: one, as Tracksail
                self._buf.clear()
                return out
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
            if len(self._buf) > self.max_bytes:
                self._emit(bytes(self._buf), out)
                self._buf.clear()
                self._discarding = True
            elif ((self.per_read or not self.seen_terminator)
                  and not could_continue(bytes(self._buf))):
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
        self._emit(piece, out)

    def _emit(self, line: bytes, out: list[bytes]) -> None:
        line = line[:self.max_bytes]  # Tracksail's 255-byte read: the rest is not this request
        if not _blank(line):
            out.append(line)
