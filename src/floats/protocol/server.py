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

import errno
import os
import queue
import selectors
import socket
import threading
import time
from dataclasses import dataclass, field

from floats.errors import FloatsError

from .commands import (
    CLOSE,
    ERR_BUSY,
    ERR_COMMAND,
    EXIT,
    MAX_REQUEST_BYTES,
    BoatLink,
    HelmBusy,
    respond,
    respond_tracksail,
)
from .framing import RequestFramer


@dataclass(eq=False)
class _Client:
    sock: socket.socket
    addr: tuple
    framer: RequestFramer
    out: bytearray = field(default_factory=bytearray)
    requests: int = 0
    link: object = None
    last_rx: float = 0.0
    closing: bool = False  # close once the output is sent (Tracksail-only: a request it drops)

    @property
    def label(self) -> str:
        return f"{self.addr[0]}:{self.addr[1]}" if len(self.addr) >= 2 else str(self.addr)


class _HelmLink:
    """A client's view of the shared boat: it reads freely; the first client to send a ``set``
    owns the helm until it disconnects, and the others' ``set`` raise HelmBusy."""

    def __init__(self, server: TracksailServer, client: _Client):
        self._server = server
        self._client = client

    def state(self):
        return self._server.boat.state()

    def _helm(self):
        srv = self._server
        if srv.helm is None:
            srv.helm = self._client
        elif srv.helm is not self._client:
            raise HelmBusy
        return srv.boat

    def set_rudder(self, rudder_deg: float) -> None:
        self._helm().set_rudder(rudder_deg)

    def set_sheet(self, sheet_deg: float) -> None:
        self._helm().set_sheet(sheet_deg)

    def skip_waypoint(self) -> None:
        self._helm().skip_waypoint()


class TracksailServer:
    """Serve ``boat`` over TCP at ``host:port`` (port 0 picks a free port: see ``address``).

    ``start()`` runs the I/O loop in a daemon thread; ``stop()`` ends it and closes every
    connection. Also a context manager. ``on_connect`` / ``on_disconnect`` are called (from the
    I/O thread) with the number of clients connected after the change. ``extensions=False``
    (``floats serve --tracksail-only``) behaves as real Tracksail does: floats' extra commands
    are unknown (ERROR-4), every read of up to 255 bytes is one request, a request Tracksail
    cannot parse closes the connection without a reply, ``set unwind`` ends the server
    (``exit_requested`` is set), and after :meth:`hold` no request gets a reply.
    """

    def __init__(self, boat: BoatLink | None, host: str = "127.0.0.1", port: int = 5555, *,
                 idle_s: float = 0.2, max_backlog_bytes: int = 256 * 1024,
                 max_clients: int = 64, idle_timeout_s: float | None = 60.0,
                 extensions: bool = True, fleet=None, helm: bool = True, on_connect=None,
                 on_disconnect=None):
        self.boat = boat
        self.fleet = fleet  # per-client boats: fleet.attach(label) -> BoatLink, .detach(link)
        self.helm_rule = bool(helm)
        self.helm: _Client | None = None  # the client that owns the shared boat's helm
        self.extensions = bool(extensions)
        self.idle_s = float(idle_s)
        self.max_backlog_bytes = int(max_backlog_bytes)
        self.max_clients = int(max_clients)
        self.idle_timeout_s = idle_timeout_s
        self.on_connect = on_connect
        self.on_disconnect = on_disconnect
        self.requests_served = 0
        self.connections_closed = 0
        self.rejected = 0
        self.timed_out = 0
        self.exit_requested = threading.Event()  # Tracksail-only: ``set unwind`` was received
        self._held = False
        self.hold_when = None  # Tracksail-only: a callable, true once no reply is to be given
        if (boat is None) == (fleet is None):
            raise ValueError("TracksailServer: give a boat or a fleet")
        if not 1 <= self.max_clients <= MAX_CLIENTS:
            raise FloatsError(f"--max-clients: must be in 1..{MAX_CLIENTS:,}, got "
                              f"{max_clients!r}")
        if idle_timeout_s is not None and not idle_timeout_s > 0:
            raise FloatsError(f"--idle-timeout: must be > 0, got {idle_timeout_s!r}")
        if isinstance(port, bool) or not isinstance(port, int) or not 0 <= port <= 65535:
            raise FloatsError(f"--port: must be an integer in 0..65535, got {port!r}")
        try:
            self._listener = socket.create_server((host, port), backlog=128)
        except OSError as exc:
            raise FloatsError(f"--host/--port: cannot listen on {host}:{port}: "
                              f"{exc.strerror or exc}") from None
        self._listener.setblocking(False)
        self._address = tuple(self._listener.getsockname()[:2])
        self._sel = selectors.DefaultSelector()
        self._sel.register(self._listener, selectors.EVENT_READ, None)
        self._wake_r, self._wake_w = socket.socketpair()
        self._wake_r.setblocking(False)
        self._sel.register(self._wake_r, selectors.EVENT_READ, "wake")
        self._clients: dict[int, _Client] = {}
        # one file descriptor held back, to refuse a client with ERROR-6 when the process has
        # no other left (accept() failing with EMFILE would otherwise spin the loop)
        self._reserve = self._open_reserve()
        self._listen_again_at: float | None = None
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    # --- lifecycle ------------------------------------------------------------------------
    @property
    def address(self) -> tuple[str, int]:
        if not hasattr(self, "_address"):
            self._address = tuple(self._listener.getsockname()[:2])
        return self._address

    @property
    def n_clients(self) -> int:
        return len(self._clients)

    def start(self) -> TracksailServer:
        if self._thread is None:
            self._thread = threading.Thread(target=self._loop, name="tracksail-io", daemon=True)
            self._thread.start()
        return self

    def hold(self) -> None:
        """Answer nothing from now on (Tracksail between winning a race and its exit)."""
        self._held = True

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

    def snapshot(self) -> dict:
        """Every boat served, for a live view (thread-safe): the fleet's or the shared boat's
        ``snapshot()``, plus ``clients`` (connected now) and ``helm`` (the owner's address)."""
        src = self.fleet if self.fleet is not None else self.boat
        snap = src.snapshot() if hasattr(src, "snapshot") else {"boats": []}
        helm = self.helm
        snap["clients"] = len(self._clients)
        snap["helm"] = helm.label if helm is not None else None
        return snap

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
            if self._listen_again_at is not None:
                self._resume_listening(time.monotonic())
            if self.idle_timeout_s is not None:
                self._expire_idle(time.monotonic())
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
            except OSError as exc:
                if exc.errno in (errno.EMFILE, errno.ENFILE):
                    self._shed()  # out of file descriptors: refuse the newest, never spin
                return
            if len(self._clients) >= self.max_clients:
                self._reject(sock)
                continue
            sock.setblocking(False)
            sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            client = _Client(sock, addr, RequestFramer(idle_s=self.idle_s,
                                                      per_read=not self.extensions),
                             last_rx=time.monotonic())
            try:
                client.link = (self.fleet.attach(client.label) if self.fleet is not None
                               else _HelmLink(self, client) if self.helm_rule else self.boat)
            except Exception:  # noqa: BLE001 - no boat for it (the fleet is full or failed)
                self._reject(sock)
                continue
            self._clients[sock.fileno()] = client
            self._sel.register(sock, selectors.EVENT_READ, client)
            if self.on_connect is not None:
                try:
                    self.on_connect(len(self._clients))
                except Exception:  # noqa: BLE001 - a callback's bug must not end the loop
                    pass

    def _shed(self) -> None:
        """accept() failed for want of file descriptors (the process's limit is below
        ``max_clients``): free the reserve descriptor, accept the waiting connection and refuse
        it with ERROR-6, then take the reserve again. Without a reserve, stop listening for
        0.2 s. Either way the loop does not spin on a listener it cannot empty."""
        if self._reserve is not None:
            os.close(self._reserve)
            self._reserve = None
            try:
                sock, _ = self._listener.accept()
            except OSError:
                sock = None
            if sock is not None:
                self._reject(sock)
            self._reserve = self._open_reserve()
            if sock is not None:
                return
        self._pause_listening(0.2)

    @staticmethod
    def _open_reserve() -> int | None:
        try:
            return os.open(os.devnull, os.O_RDONLY)
        except OSError:
            return None

    def _pause_listening(self, seconds: float) -> None:
        try:
            self._sel.unregister(self._listener)
        except (KeyError, ValueError, OSError):
            return
        self._listen_again_at = time.monotonic() + seconds

    def _resume_listening(self, now: float) -> None:
        if self._listen_again_at is not None and now >= self._listen_again_at:
            self._listen_again_at = None
            if self._reserve is None:
                self._reserve = self._open_reserve()
            try:
                self._sel.register(self._listener, selectors.EVENT_READ, None)
            except (KeyError, ValueError, OSError):
                pass

    def _reject(self, sock: socket.socket) -> None:
        """One error line to a client over the limit, then close."""
        self.rejected += 1
        try:
            sock.setblocking(False)
            sock.send(ERR_BUSY.encode("ascii") + b"\0")
        except OSError:
            pass
        try:
            sock.close()
        except OSError:
            pass

    def _expire_idle(self, now: float) -> None:
        limit = self.idle_timeout_s
        if now - getattr(self, "_last_idle_check", 0.0) < min(1.0, limit / 4):
            return
        self._last_idle_check = now
        for client in list(self._clients.values()):
            if now - client.last_rx > limit:
                self.timed_out += 1
                self._drop(client)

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
        # only a request that gets a reply counts as activity for the idle timeout (blank
        # lines, partial or discarded bytes do not: they could hold a slot for ever)
        now = time.monotonic()
        if not self.extensions:  # as Tracksail: each read of up to 255 bytes is one request
            self._answer_tracksail(client, [data[i:i + MAX_REQUEST_BYTES]
                                            for i in range(0, len(data), MAX_REQUEST_BYTES)])
            return
        requests = client.framer.feed(data, now)
        if requests:
            self._answer(client, requests)

    def _answer_tracksail(self, client: _Client, reads: list[bytes]) -> None:
        for raw in reads:
            if self._held or client.closing or (self.hold_when is not None and self.hold_when()):
                break
            try:
                reply, then = respond_tracksail(raw, client.link)
            except Exception:  # noqa: BLE001 - a bug must never take the server down
                reply, then = ERR_COMMAND, None
            if reply is not None:
                client.out += reply.encode("ascii", "replace") + b"\0"
                client.requests += 1
                self.requests_served += 1
                client.last_rx = time.monotonic()
            if then == EXIT:  # no new connection from here on, as the process is gone
                self.exit_requested.set()
                self._close_listener()
                client.closing = True
            elif then == CLOSE:
                client.closing = True
        self._write(client)

    def _answer(self, client: _Client, requests: list[bytes]) -> None:
        for raw in requests:
            try:
                reply = respond(raw, client.link, self.extensions)
            except Exception:  # noqa: BLE001 - a bug must never take the server down
                reply = ERR_COMMAND
            if reply is None:
                continue
            client.out += reply.encode("ascii", "replace") + b"\0"
            client.requests += 1
            self.requests_served += 1
            client.last_rx = time.monotonic()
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
        if client.closing and not client.out:
            self._drop(client)
            return
        events = selectors.EVENT_READ | (selectors.EVENT_WRITE if client.out else 0)
        try:
            self._sel.modify(client.sock, events, client)
        except (KeyError, ValueError, OSError):
            pass

    def _drop(self, client: _Client) -> None:
        fd = client.sock.fileno()
        if fd in self._clients:
            del self._clients[fd]
            if self.helm is client:
                self.helm = None  # the helm is free again
            if self.fleet is not None and client.link is not None:
                try:
                    self.fleet.detach(client.link)
                except Exception:  # noqa: BLE001 - a fleet's bug must not end the loop
                    pass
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

    def _close_listener(self) -> None:
        try:
            self._sel.unregister(self._listener)
        except (KeyError, ValueError, OSError):
            pass
        try:
            self._listener.close()
        except OSError:
            pass

    def _close_all(self) -> None:
        # the listener first: a client that sees its connection close and reconnects at once
        # must be refused (as by an exited Tracksail), not queued in the backlog and then reset
        self._close_listener()
        for client in list(self._clients.values()):
            self._drop(client)
        if self._reserve is not None:
            try:
                os.close(self._reserve)
            except OSError:
                pass
            self._reserve = None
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
          extensions: bool = True, boats: str = "shared", max_clients: int = 64,
          idle_timeout_s: float | None = 60.0, sync_s: float | None = None, announce=None,
          report=None, on_started=None) -> list[dict]:
    """``floats serve``: simulate the boat(s) of a :class:`~floats.protocol.simboat.ServeConfig`
    and serve them.

    ``boats="shared"``: one boat every client sees; the first client to send a ``set`` owns the
    helm until it disconnects. ``boats="per-client"``: each connection sails its own boat
    (:mod:`floats.protocol.fleet`; ``sync_s``: each boat waits for its client every ``sync_s``
    simulated seconds). With ``on_end="exit"`` the server ends when the run has
    ended (shared: the final state stays readable until every client has left or ``linger_s``
    wall seconds have passed; per-client: once some boat's run has ended and no client is
    connected, after ``linger_s``); ``on_end="wait"`` serves until KeyboardInterrupt.
    ``announce(host, port)`` is called once listening; ``report(summary)`` after every run;
    ``on_started(boat_or_fleet, server)`` once started (it may return an object with
    ``close()``, closed when serve() ends). Returns the runs' summaries; raises RuntimeError if
    the simulation thread failed (after closing every connection)."""
    from .fleet import Fleet
    from .simboat import SimBoat

    if boats not in BOATS:
        raise FloatsError(f"--boats: must be one of {', '.join(BOATS)}, got {boats!r}")
    if sync_s is not None and boats != "per-client":
        raise FloatsError("--sync: needs --boats per-client (a shared boat waits for nobody)")
    if boats == "per-client":
        sim = Fleet(config, max_clients, sync_s=sync_s)
        server = TracksailServer(None, host, port, extensions=extensions, fleet=sim,
                                 max_clients=max_clients, idle_timeout_s=idle_timeout_s)
    else:
        sim = SimBoat(config)
        server = TracksailServer(sim, host, port, extensions=extensions,
                                 max_clients=max_clients, idle_timeout_s=idle_timeout_s,
                                 on_connect=sim.clients_changed,
                                 on_disconnect=sim.clients_changed)
    def _report_new():
        while True:
            try:
                summary = sim.reports.get_nowait()
            except queue.Empty:
                return
            if report is not None:
                report(summary)

    def _over() -> bool:
        if server.exit_requested.is_set():  # Tracksail-only: ``set unwind``
            return True
        if boats == "shared":
            return sim.ended.is_set()
        return sim.ended.is_set() or (config.on_end == "exit" and bool(sim.summaries)
                                      and sim.n_clients == 0)

    hook = None
    if not extensions and config.on_end == "exit":
        server.hold_when = sim.ended.is_set  # Tracksail answers nothing once the race is won
    try:
        server.start()
        sim.start()
        if announce is not None:
            announce(*server.address)
        if on_started is not None:
            hook = on_started(sim, server)
        while True:
            while not _over():
                time.sleep(0.2)
                _report_new()
            _report_new()
            if server.exit_requested.is_set():
                break
            if not extensions and config.on_end == "exit":
                # Tracksail exits as the race is won (or time is up): no request is answered
                # any more, and its process is gone about a second later (measured: a request
                # sent 0.3 s after the win got no reply; the connection closed within 1.5 s)
                server.hold()
                time.sleep(TRACKSAIL_EXIT_S)
                break
            t_end = time.monotonic() + linger_s
            while sim.n_clients > 0 and time.monotonic() < t_end:
                time.sleep(0.05)
            if boats == "shared" or sim.error is not None or _over():
                break
    finally:
        server.stop()
        sim.stop()
        _report_new()
        if hook is not None and hasattr(hook, "close"):
            try:
                hook.close()
            except Exception:  # noqa: BLE001 - a view's trouble never hides the server's
                pass
    if sim.error is not None:
        raise RuntimeError(f"the simulation stopped: {sim.error}")
    return list(sim.summaries)


BOATS = ("shared", "per-client")
# --max-clients at most: a per-client fleet allocates every boat up front (about 3 KB each, so
# 30 MB at the bound; 1,000,000 took 2.9 GB); more connections than this on one 2-core
# machine would starve each other anyway.
MAX_CLIENTS = 10_000
TRACKSAIL_EXIT_S = 1.0  # --tracksail-only: from the race's end to the server's exit
