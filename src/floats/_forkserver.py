"""Starting multiprocessing's forkserver with SIGINT blocked: shared by the experiment rig's
process pool (``floats.experiment.executors``) and the report's figure pool
(``floats.analysis.figures``), with one BLAS thread in it (:data:`BLAS_ENV`). A leaf module:
it imports nothing of floats."""

from __future__ import annotations

import os

# floats does no linear algebra (no matrix product, no solver): OpenBLAS's thread pool, one
# thread per core started when numpy is imported and spinning a while for work that never
# comes, only costs CPU (0.07-0.15 CPU-s per process measured, on the cores the report's
# figure processes and the rig's workers need). The ``floats`` command and the forkserver it
# starts import numpy with one BLAS thread; a value the user set is kept.
BLAS_ENV = {"OPENBLAS_NUM_THREADS": "1"}


def one_blas_thread() -> None:
    """Set :data:`BLAS_ENV` in this process's environment where the user set nothing (before
    numpy is imported, for this process; for the processes it starts in any case)."""
    for name, value in BLAS_ENV.items():
        os.environ.setdefault(name, value)


def start_forkserver() -> None:
    """Start the forkserver (POSIX only; the caller checks) unless it runs, with SIGINT blocked.

    The mask survives exec, as for the resource tracker, so a Ctrl-C while the forkserver
    imports its preload stays pending there and is dropped once it ignores SIGINT, instead of
    printing a traceback from it; workers forked from it inherit the mask. The calling process
    only delays its own Ctrl-C for the few milliseconds of the spawn. The resource tracker is
    started first: it unblocks SIGINT when it starts.

    SIGTERM is blocked in the forkserver for good (it never unblocks it): a ``kill -TERM`` of
    the whole process group would otherwise end it, and a pool reads its workers' exits
    through the forkserver, so it would call every worker dead. Workers inherit the mask; the
    rig's workers read who sent a SIGTERM (``floats.experiment.executors``), others unblock
    it."""
    import signal
    from multiprocessing import forkserver, resource_tracker

    resource_tracker.ensure_running()
    can_mask = hasattr(signal, "pthread_sigmask")
    blocked = {signal.SIGINT, signal.SIGTERM}
    was = signal.pthread_sigmask(signal.SIG_BLOCK, blocked) if can_mask else set()
    unset = [name for name in BLAS_ENV if name not in os.environ]  # (a Python caller's)
    try:
        os.environ.update({name: BLAS_ENV[name] for name in unset})  # what it inherits
        forkserver.ensure_running()
    finally:
        for name in unset:
            os.environ.pop(name, None)
        if can_mask and blocked - set(was):
            signal.pthread_sigmask(signal.SIG_UNBLOCK, blocked - set(was))


# A process pool of the forkserver (or spawn) start method shares its queues' locks with its
# workers as *named* POSIX semaphores (``/dev/shm/sem.mp-*``). The main process unlinks them
# when the pool is collected, and multiprocessing's resource tracker when the main process
# dies; a SIGKILL of the whole process group (the tracker too) would leave them in /dev/shm.
# The janitor is a tiny process in its own session (a signal to the group does not reach it):
# it is told each name and, once the process that started it has ended (its stdin reaches end
# of file), unlinks those still there (after 2 s: when the tracker outlived the main process,
# it unlinks them itself).
_JANITOR_CODE = r"""
import sys, time
names = set()
for line in sys.stdin:  # until the process that started us ends
    op, name = line[:1], line[1:].strip()
    if name:
        (names.add if op == "+" else names.discard)(name)
time.sleep(2.0)  # a live resource tracker unlinks them first (no warning from it then)
import _multiprocessing
for name in names:
    try:
        _multiprocessing.sem_unlink(name)
    except OSError:
        pass
"""
_janitor = None


def _start_janitor():
    global _janitor
    if _janitor is not None and _janitor.poll() is None:
        return _janitor
    import subprocess
    import sys

    try:
        _janitor = subprocess.Popen([sys.executable, "-I", "-S", "-c", _JANITOR_CODE],
                                    stdin=subprocess.PIPE, stdout=subprocess.DEVNULL,
                                    stderr=subprocess.DEVNULL, start_new_session=True,
                                    close_fds=True)
    except OSError:  # pragma: no cover - best effort: the resource tracker remains
        _janitor = None
    return _janitor


def semaphore_names(pool) -> list[str]:
    """The named semaphores of a ``concurrent.futures.ProcessPoolExecutor``'s queues."""
    names = []
    for queue in (getattr(pool, "_call_queue", None), getattr(pool, "_result_queue", None)):
        for attr in ("_rlock", "_wlock", "_sem"):
            lock = getattr(queue, attr, None)
            name = getattr(getattr(lock, "_semlock", None), "name", None)
            if isinstance(name, str) and name:
                names.append(name)
    return names


def guard_semaphores(pool=None) -> None:
    """Have the janitor unlink ``pool``'s named semaphores once this process has ended, however
    it ends (``pool=None``: only start the janitor, ahead of the pool)."""
    janitor = _start_janitor()
    if janitor is None or pool is None:
        return
    try:
        janitor.stdin.write("".join(f"+{n}\n" for n in semaphore_names(pool)).encode())
        janitor.stdin.flush()
    except (OSError, ValueError):  # pragma: no cover - the janitor is gone: best effort
        pass
