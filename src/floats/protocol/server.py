"""A Tracksail-compatible TCP server over any :class:`~floats.protocol.commands.BoatLink`.

One I/O thread serves every client with non-blocking sockets and a selector: a client that is
slow, silent or gone never holds up the others, and the boat's simulation runs in its own thread
(:mod:`floats.protocol.simboat`). Per client:

* requests are cut by :class:`~floats.protocol.framing.RequestFramer` (NUL, ``\\n``, ``\\r\\n`` or
  no terminator) and answered in order, each reply ASCII plus one NUL;
* replies wait in an output buffer and are sent as the socket accepts them; a client that lets
  more than ``max_backlog_bytes`` of replies pile up (it sends without reading) is dropped;
* a client that sends a request longer than 255 bytes gets ``ERROR-4:Missing or invalid
  command`` for it; binary garbage gets Tracksail's error strings; nothing a client sends can
  stop the server or touch another client's session.
"""

from __future__ import annotations

import selectors
import socket
import threading
import time
from dataclasses import dataclass, field

from floats.errors import FloatsError

from .commands import ERR_COMMAND, BoatLink, respond
from .framing import OVERLONG, RequestFramer


@dataclass
class _Client:
    sock: socket.socket
    addr: tuple
    framer: RequestFramer
    out: bytearray = field(default_factory=bytearray)
    requests: int = 0


class TracksailServer:
    """Serve ``boat`` over TCP at ``host:port`` (port 0 picks a free port: see ``address``).

    ``start()`` runs the I/O loop in a daemon thread; ``stop()`` ends it and closes every
    connection. Also a context manager. ``on_connect`` / ``on_disconnect`` are called (from the
    I/O thread) with the number of clients connected after the change. ``extensions=False``
    answers floats' extra commands with ERROR-4, as real Tracksail does (to test clients).
    """

    def __init__(self, boat: BoatLink, host: str = "127.0.0.1", port: int = 5555, *,
                 idle_s: float = 0.2, max_backlog_bytes: int = 256 * 1024,
                 max_clients: int = 512, extensions: bool = True, on_connect=None,
                 on_disconnect=None):
        self.boat = boat
        self.extensions = bool(extensions)
        self.idle_s = float(idle_s)
        self.max_backlog_bytes = int(max_backlog_bytes)
        self.max_clients = int(max_clients)
        self.on_connect = on_connect
        self.on_disconnect = on_disconnect
        self.requests_served = 0
        self.connections_closed = 0
        if isinstance(port, bool) or not isinstance(port, int) or not 0 <= port <= 65535:
            raise FloatsError(f"--port: must be an integer in 0..65535, got {port!r}")
        try:
            self._listener = socket.create_server((host, port), backlog=128)
        except OSError as exc:
            raise FloatsError(f"--host/--port: cannot listen on {host}:{port}: "
                              f"{exc.strerror or exc}") from None
        self._listener.setblocking(False)
        self._sel = selectors.DefaultSelector()
        self._sel.register(self._listener, selectors.EVENT_READ, None)
        self._wake_r, self._wake_w = socket.socketpair()
        self._wake_r.setblocking(False)
        self._sel.register(self._wake_r, selectors.EVENT_READ, "wake")
        self._clients: dict[int, _Client] = {}
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    # --- lifecycle ------------------------------------------------------------------------
    @property
    def address(self) -> tuple[str, int]:
        host, port = self._listener.getsockname()[:2]
        return host, port

    @property
    def n_clients(self) -> int:
        return len(self._clients)

    def start(self) -> TracksailServer:
        if self._thread is None:
            self._thread = threading.Thread(target=self._loop, name="tracksail-io", daemon=True)
            self._thread.start()
        return self

    def stop(self, timeout: float = 5.0) -> None:
        self._stop.set()
        try:
            self._wake_w.send(b"x")
        except OSError:
            pass
        if self._thread is not None and self._thread is not threading.current_thread():
            self._thread.join(timeout)
        self._close_all()

    def __enter__(self) -> TracksailServer:
        return self.start()

    def __exit__(self, *exc) -> None:
        self.stop()

    # --- the I/O loop ---------------------------------------------------------------------
    def _loop(self) -> None:
        while not self._stop.is_set():
            deadlines = [d for c in self._clients.values()
                         if (d := c.framer.deadline()) is not None]
            now = time.monotonic()
            timeout = 0.5 if not deadlines else max(0.0, min(deadlines) - now)
            try:
                events = self._sel.select(min(timeout, 0.5))
            except OSError:  # pragma: no cover - selector closed under us by stop()
                break
            for key, mask in events:
                if key.fileobj is self._listener:
                    self._accept()
                elif key.fileobj is self._wake_r:
                    try:
                        self._wake_r.recv(4096)
                    except OSError:
                        pass
                else:
                    client = key.data
                    try:
                        if mask & selectors.EVENT_READ:
                            self._read(client)
                        if mask & selectors.EVENT_WRITE and client.sock.fileno() in self._clients:
                            self._write(client)
                    except Exception:  # noqa: BLE001 - one client's trouble never ends the loop
                        self._drop(client)
            if deadlines:
                now = time.monotonic()
                for client in list(self._clients.values()):
                    due = client.framer.flush_due(now)
                    if due:
                        try:
                            self._answer(client, due)
                        except Exception:  # noqa: BLE001
                            self._drop(client)

    def _accept(self) -> None:
        for _ in range(64):
            try:
                sock, addr = self._listener.accept()
            except (BlockingIOError, InterruptedError):
                return
            except OSError:
                return
            if len(self._clients) >= self.max_clients:
                sock.close()
                continue
            sock.setblocking(False)
            sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            client = _Client(sock, addr, RequestFramer(idle_s=self.idle_s))
            self._clients[sock.fileno()] = client
            self._sel.register(sock, selectors.EVENT_READ, client)
            if self.on_connect is not None:
                try:
                    self.on_connect(len(self._clients))
                except Exception:  # noqa: BLE001 - a callback's bug must not end the loop
                    pass

    def _read(self, client: _Client) -> None:
        try:
            data = client.sock.recv(65536)
        except (BlockingIOError, InterruptedError):
            return
        except OSError:
            self._drop(client)
            return
        if not data:
            self._drop(client)
            return
        requests = client.framer.feed(data, time.monotonic())
        if requests:
            self._answer(client, requests)

    def _answer(self, client: _Client, requests: list[bytes]) -> None:
        for raw in requests:
            if raw == OVERLONG:
                reply = ERR_COMMAND
            else:
                try:
                    reply = respond(raw, self.boat, self.extensions)
                except Exception:  # noqa: BLE001 - a bug must never take the server down
                    reply = ERR_COMMAND
                if reply is None:
                    continue
            client.out += reply.encode("ascii", "replace") + b"\0"
            client.requests += 1
            self.requests_served += 1
        if len(client.out) > self.max_backlog_bytes:
            self._drop(client)
            return
        self._write(client)

    def _write(self, client: _Client) -> None:
        if client.out:
            try:
                sent = client.sock.send(client.out)
            except (BlockingIOError, InterruptedError):
                sent = 0
            except OSError:
                self._drop(client)
                return
            del client.out[:sent]
        events = selectors.EVENT_READ | (selectors.EVENT_WRITE if client.out else 0)
        try:
            self._sel.modify(client.sock, events, client)
        except (KeyError, ValueError, OSError):
            pass

    def _drop(self, client: _Client) -> None:
        fd = client.sock.fileno()
        if fd in self._clients:
            del self._clients[fd]
            try:
                self._sel.unregister(client.sock)
            except (KeyError, ValueError, OSError):
                pass
            self.connections_closed += 1
            if self.on_disconnect is not None:
                try:
                    self.on_disconnect(len(self._clients))
                except Exception:  # noqa: BLE001
                    pass
        try:
            client.sock.close()
        except OSError:
            pass

    def _close_all(self) -> None:
        for client in list(self._clients.values()):
            self._drop(client)
        for s in (self._listener, self._wake_r, self._wake_w):
            try:
                s.close()
            except OSError:
                pass
        try:
            self._sel.close()
        except (OSError, RuntimeError):
            pass


def serve(config, host: str = "127.0.0.1", port: int = 5555, *, linger_s: float = 5.0,
          extensions: bool = True, announce=None, report=None, on_started=None) -> list[dict]:
    """``floats serve``: simulate one boat (a :class:`~floats.protocol.simboat.ServeConfig`) and
    serve it until its run ends (``on_end="exit"``; the final state stays readable until every
    client has left or ``linger_s`` wall seconds have passed) or until KeyboardInterrupt
    (``on_end="wait"`` serves run after run). ``announce(host, port)`` is called once listening;
    ``report(summary)`` after every run. ``on_started(boat, server)`` (e.g. ``floats serve
    --view``) is called once both run; what it returns, if not None, is ``close()``-d at the end
    (before the server stops, so a viewer sees the final state until then). Returns the runs'
    summaries; raises RuntimeError if the simulation thread failed (after closing every
    connection)."""
    from .simboat import SimBoat

    boat = SimBoat(config)
    reported = 0

    def _report_new():
        nonlocal reported
        while reported < len(boat.summaries):
            if report is not None:
                report(boat.summaries[reported])
            reported += 1

    server = TracksailServer(boat, host, port, extensions=extensions,
                             on_connect=boat.clients_changed, on_disconnect=boat.clients_changed)
    attached = None
    try:
        server.start()
        boat.start()
        if announce is not None:
            announce(*server.address)
        if on_started is not None:
            attached = on_started(boat, server)
        while not boat.ended.wait(0.2):
            _report_new()
        _report_new()
        t_end = time.monotonic() + linger_s
        while boat.n_clients > 0 and time.monotonic() < t_end:
            time.sleep(0.05)
    finally:
        if attached is not None:
            attached.close()
        server.stop()
        boat.stop()
        _report_new()
    if boat.error is not None:
        raise RuntimeError(f"the simulation stopped: {boat.error}")
    return boat.summaries
