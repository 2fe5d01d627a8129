"""Figure workers forked from the report's own process (Linux, the calling process running no
other thread): the figure pool's first worker is forked from the main process as it starts,
imports matplotlib and warms (:func:`floats.analysis.figures.warm_process`), forks the other
workers from itself, and then draws the tasks of its own lane. Each worker talks to the main
process over its own socket pair (tasks in, results out, in order), through
``multiprocessing.connection.Connection``.

Against workers forked from multiprocessing's forkserver (the way elsewhere, and whenever
another thread runs here), this saves what the forkserver does before matplotlib: a new
interpreter, numpy's and floats's imports, multiprocessing's own start-up (0.2-0.3 CPU-s
measured, on the first report's critical path), and the named semaphores of a process pool's
queues. A worker ends when its socket reaches end of file (the main process shut its side, or
died: no worker outlives it); the first worker waits for the ones it forked before it ends.
Workers ignore SIGINT (a Ctrl-C reaches the main process, which cancels what has not started)
and keep none of the main process's file descriptors but their socket and stdio (a store's
lock, a database, a pipe stay the main process's alone).
"""

from __future__ import annotations

import os
import signal
import socket
import sys
import threading
import traceback
from collections import deque
from concurrent.futures import Future
from multiprocessing.connection import Connection

# False: the forkserver's workers always (what a test of that path sets)
ENABLED = True


def can_fork() -> bool:
    """Whether figure workers may be forked from this process now: Linux (fork is safe with
    the Agg backend and no threads), :data:`ENABLED`, called from the main thread while no
    other Python thread runs but the reapers of earlier workers (a fork copies no thread, and
    would copy another thread's locks held)."""
    others = [t for t in threading.enumerate() if t is not threading.current_thread()
              and t.name != "floats-figure-reaper"]  # (a reaper waits in waitpid, no lock)
    return (ENABLED and sys.platform.startswith("linux") and hasattr(os, "fork")
            and threading.current_thread() is threading.main_thread() and not others)


class WorkerEnded(Exception):
    """A figure worker process ended before it answered (killed, or out of memory)."""


class RemoteTraceback(Exception):
    """The traceback of an exception raised in a figure worker (its ``__cause__``)."""

    def __str__(self) -> str:
        return "\n" + str(self.args[0]) if self.args else ""


class ForkedWorker:
    """The main process's side of one forked worker: :meth:`submit` sends a task and returns a
    future, which a reader thread resolves when the worker answers (answers come in the order
    the tasks were sent)."""

    def __init__(self, sock: socket.socket, pid: int | None):
        self.pid = pid  # the process to reap (the first worker; None for those it forked)
        self._sock = sock
        self._conn = Connection(os.dup(sock.fileno()))
        self._pending: deque = deque()
        self._lock = threading.Lock()
        self._ended: BaseException | None = None
        self._reader = threading.Thread(target=self._read, daemon=True,
                                        name="floats-figure-worker")
        self._reader.start()

    def submit(self, fn, task) -> Future:
        """``fn(task)`` in the worker (``fn`` module-level, as for a process pool)."""
        fut: Future = Future()
        with self._lock:
            if self._ended is not None:
                fut.set_exception(self._ended)
                return fut
            try:
                self._conn.send((fn, task))  # (pickled whole before a byte is written)
            except (OSError, ValueError):  # the worker is gone: its reader says so
                fut.set_exception(WorkerEnded("a figure worker ended before it answered"))
                return fut
            fut.set_running_or_notify_cancel()
            self._pending.append(fut)
        return fut

    def _read(self) -> None:
        while True:
            try:
                ok, value, tb = self._conn.recv()
            except (EOFError, OSError) as exc:
                ended = WorkerEnded("a figure worker ended before it answered")
                ended.__cause__ = exc
                break
            except Exception as exc:  # noqa: BLE001 - an answer that cannot be read
                ok, value, tb = False, exc, None
            with self._lock:
                fut = self._pending.popleft() if self._pending else None
            if fut is None:  # pragma: no cover - an answer nobody asked for
                continue
            if ok:
                fut.set_result(value)
            else:
                if tb:
                    value.__cause__ = RemoteTraceback(tb)
                fut.set_exception(value)
        with self._lock:
            self._ended = ended
            pending, self._pending = list(self._pending), deque()
        for fut in pending:
            fut.set_exception(ended)

    def close_input(self) -> None:
        """No more tasks: the worker draws what it was sent, answers, and ends (what was sent
        is drawn, as a process pool's queued calls are)."""
        try:
            self._sock.shutdown(socket.SHUT_WR)
        except OSError:
            pass

    def join(self) -> None:
        """Wait for the worker's last answer (its socket's end of file); if it is this
        process's child, reap it once it has ended, in a thread (the first worker waits for
        those it forked; waiting here for both to end was a sixth of the report's tail: call
        this once every worker's input is closed)."""
        self._reader.join()
        self._conn.close()
        self._sock.close()
        if self.pid is not None:
            threading.Thread(target=_reap, args=(self.pid,), daemon=True,
                             name="floats-figure-reaper").start()


def _reap(pid: int) -> None:
    try:
        os.waitpid(pid, 0)
    except ChildProcessError:  # pragma: no cover - reaped already
        pass


def shutdown(workers: list[ForkedWorker]) -> None:
    """End ``workers`` (from one :func:`start`) once they have drawn what they were sent."""
    for w in workers:
        w.close_input()
    for w in reversed(workers):  # the first worker, who reaps the others, last
        w.join()


def start(n: int, warm, init) -> list[ForkedWorker]:
    """Fork ``n`` figure workers (:func:`can_fork` must hold): the first, forked from here,
    runs ``warm()`` (imports and warm-up), then forks the other ``n - 1`` from itself; each
    runs ``init()`` and then draws what it is sent."""
    pairs = [socket.socketpair() for _ in range(n)]
    blocked = {signal.SIGINT}
    was = signal.pthread_sigmask(signal.SIG_BLOCK, blocked)  # no Ctrl-C before SIG_IGN
    pid = -1
    try:
        pid = os.fork()
        if pid == 0:  # pragma: no cover - the first worker (its own process)
            _child([theirs for _, theirs in pairs], [ours for ours, _ in pairs], warm, init)
    except OSError:  # no fork (out of processes or memory): no socket left open
        for pair in pairs:
            for s in pair:
                s.close()
        raise
    finally:
        if pid != 0:
            signal.pthread_sigmask(signal.SIG_SETMASK, was)
    for _, theirs in pairs:
        theirs.close()
    return [ForkedWorker(ours, pid if i == 0 else None) for i, (ours, _) in enumerate(pairs)]


def _child(ends, main_ends, warm, init) -> None:  # pragma: no cover - in a forked process
    code = 0
    try:
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})
        for s in main_ends:
            s.close()
        _close_fds_but({0, 1, 2, *(s.fileno() for s in ends)})
        try:
            warm()
        except Exception:  # noqa: BLE001 - warming is an optimisation only
            pass
        kids = []
        for i in range(1, len(ends)):
            pid = os.fork()
            if pid == 0:
                for j, s in enumerate(ends):
                    if j != i:
                        s.close()
                _serve(ends[i], init)
                os._exit(0)
            kids.append(pid)
            ends[i].close()
        _serve(ends[0], init)
        for pid in kids:
            os.waitpid(pid, 0)
    except BaseException:  # noqa: BLE001 - never back into the main process's code
        code = 1
    finally:
        os._exit(code)


def _close_fds_but(keep: set[int]) -> None:  # pragma: no cover - in a forked process
    try:
        fds = [int(name) for name in os.listdir("/proc/self/fd")]
    except OSError:
        return
    for fd in fds:
        if fd not in keep:
            try:
                os.close(fd)
            except OSError:
                pass


def _serve(sock: socket.socket, init) -> None:  # pragma: no cover - in a forked process
    """Draw what comes through ``sock`` until its end of file; then close it (the main
    process's reader then ends, before this process does)."""
    init()
    conn = Connection(sock.detach())
    try:
        _answer(conn)
    finally:
        conn.close()


def _answer(conn: Connection) -> None:  # pragma: no cover - in a forked process
    while True:
        try:
            fn, task = conn.recv()
        except EOFError:
            return
        try:
            answer = (True, fn(task), None)
        except BaseException as exc:  # noqa: BLE001 - the main process re-raises it
            answer = (False, exc, traceback.format_exc())
        try:
            conn.send(answer)
        except (OSError, ValueError):  # the main process is gone
            return
        except Exception as exc:  # noqa: BLE001 - an answer that cannot be pickled
            conn.send((False, RuntimeError(f"a figure worker's answer: {exc!r}"),
                       traceback.format_exc()))
