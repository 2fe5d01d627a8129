"""The figure pool's workers forked from the report's own process (``floats.analysis._forked``)
and, for the same behaviour, those of multiprocessing's forkserver: tasks answered in order,
exceptions with the worker's traceback, a killed worker failing only its own tasks, no
worker left behind, none holding the main process's files, Ctrl-C left to the main process;
and a report drawn either way writes the same bytes."""

import math
import operator
import os
import signal
import sys
import threading
import time

import pytest

from floats.analysis import _forked
from floats.analysis import figures as figures_mod
from floats.analysis.figures import FigurePool, FigureTask

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"),
                                reason="workers are forked on Linux only")


@pytest.fixture(params=[True, False], ids=["forked", "forkserver"])
def forked(request, monkeypatch):
    """Each way of starting the workers. Forked even if an earlier test of this pytest
    process left an idle thread (dask's offload thread): the report's own process has none
    (``_forked.can_fork``, tested alone below)."""
    if request.param:
        monkeypatch.setattr(_forked, "can_fork", lambda: True)
    else:
        monkeypatch.setattr(_forked, "ENABLED", False)
    return request.param


def _children() -> set[int]:
    """This process's live (not yet reaped) children."""
    me = str(os.getpid())
    kids = set()
    for name in os.listdir("/proc"):
        if name.isdigit():
            try:
                with open(f"/proc/{name}/stat") as f:
                    fields = f.read().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if fields[1] == me and fields[0] != "Z":
                kids.add(int(name))
    return kids


def test_the_pool_starts_its_workers_the_way_asked(forked):
    pool = FigurePool(2).start()
    try:
        assert pool._pool.forked is forked
        futs = [pool.submit(FigureTask(f"m{i}", operator.mul, (i, 7))) for i in range(9)]
        assert [f.result(timeout=120) for f in futs] == [7 * i for i in range(9)]
    finally:
        pool.close()


def test_no_fork_while_another_thread_runs(monkeypatch):
    monkeypatch.setattr(_forked, "ENABLED", True)
    alone = all(t is threading.current_thread() or t.name == "floats-figure-reaper"
                for t in threading.enumerate())
    assert _forked.can_fork() is alone
    stop = threading.Event()
    other = threading.Thread(target=stop.wait)
    other.start()
    try:
        assert not _forked.can_fork()  # (it would copy that thread's locks, held or not)
    finally:
        stop.set()
        other.join()


def test_a_workers_exception_comes_back_with_its_traceback(forked):
    pool = FigurePool(2).start()
    try:
        bad = pool.submit(FigureTask("bad", math.sqrt, (-1.0,)))
        with pytest.raises(ValueError, match="math domain error") as info:
            bad.result(timeout=120)
        assert type(info.value.__cause__).__name__ in ("RemoteTraceback", "_RemoteTraceback")
        remote = str(info.value.__cause__)
        assert "in run" in remote and "ValueError: math domain error" in remote
        good = pool.submit(FigureTask("good", operator.add, (2, 3)))
        assert good.result(timeout=120) == 5  # the worker goes on
    finally:
        pool.close()


def test_a_killed_worker_fails_its_own_tasks_and_none_is_left_behind(forked):
    before = _children()
    pool = FigurePool(2).start()
    try:
        first = pool.submit(FigureTask("pid", os.getpid))  # kind 1: the first worker
        killer = pool.submit(FigureTask("exit", os._exit, (3,)))  # kind 2: the other
        assert first.result(timeout=120) != os.getpid()
        with pytest.raises(Exception) as info:
            killer.result(timeout=120)
        assert type(info.value).__name__ in ("WorkerEnded", "BrokenProcessPool")
        again = [pool.submit(FigureTask(f"pid{i}", os.getpid)) for i in range(3)]
        assert {f.result(timeout=120) for f in again} == {first.result()}
    finally:
        pool.close()
    if forked:  # the first worker (this process's child) reaped, and the one it forked
        for _ in range(100):  # (reaped by a thread once it has ended)
            if _children() <= before:
                break
            time.sleep(0.05)
        assert _children() <= before


def test_workers_keep_none_of_the_main_processs_files(tmp_path, forked):
    held = open(tmp_path / "store.lock", "w")  # e.g. a store's lock or database
    pool = FigurePool(2).start()
    try:
        fut = pool.submit(FigureTask("fds", os.listdir, ("/proc/self/fd",)))
        fds = [int(n) for n in fut.result(timeout=120)]
        links = [pool.submit(FigureTask(f"l{fd}", _link, (fd,))) for fd in fds]
        assert str(tmp_path / "store.lock") not in {f.result(timeout=120) for f in links}
    finally:
        pool.close()
        held.close()


def _link(fd: int) -> str:
    try:
        return os.readlink(f"/proc/self/fd/{fd}")
    except OSError:
        return ""


def test_ctrl_c_is_the_main_processs(forked):
    pool = FigurePool(2).start()
    try:
        fut = pool.submit(FigureTask("sigint", signal.getsignal, (signal.SIGINT,)))
        assert fut.result(timeout=120) == signal.SIG_IGN
    finally:
        pool.close()


def test_a_report_drawn_by_forked_or_forkserver_workers_is_the_same(tmp_path, monkeypatch):
    from floats.analysis.report import write_report

    from .synthetic import make_runs
    from .test_report import SPEC, _reader

    runs = make_runs()
    out = {}
    can_fork = _forked.can_fork
    for way in (True, False):
        monkeypatch.setattr(_forked, "can_fork", (lambda: True) if way else can_fork)
        monkeypatch.setattr(_forked, "ENABLED", way)
        d = tmp_path / f"r-{way}"
        with FigurePool(2) as pool:
            assert pool._pool.forked is way
            write_report(runs, SPEC, d, trace_reader=_reader(runs), pool=pool)
        out[way] = {p.relative_to(d): p.read_bytes() for p in sorted(d.rglob("*.png"))}
    assert len(out[True]) > 10 and out[True] == out[False]


def test_warm_process_warms_without_failing():
    """What the first forked worker runs before it forks the others (and the forkserver's
    preload): run here, it leaves matplotlib imported and a figure of each kind kept."""
    r, w = os.pipe()
    pid = os.fork()
    if pid == 0:  # pragma: no cover - the child
        try:
            figures_mod.warm_process()
            ok = "matplotlib.figure" in sys.modules and len(figures_mod._kept()) >= 4
            os.write(w, b"1" if ok else b"0")
        finally:
            os._exit(0)
    os.waitpid(pid, 0)
    assert os.read(r, 1) == b"1"


def test_no_fork_leaves_the_forkserver_to_start_the_workers(monkeypatch):
    """A fork that fails (out of processes or memory) closes its sockets and the pool starts
    its workers from the forkserver instead."""
    def no_fork():
        raise BlockingIOError(11, "Resource temporarily unavailable")

    monkeypatch.setattr(_forked, "can_fork", lambda: True)
    monkeypatch.setattr(os, "fork", no_fork)
    fds = len(os.listdir("/proc/self/fd"))
    pool = FigurePool(2).start()
    try:
        assert not pool._pool.forked
        assert pool.submit(FigureTask("m", operator.mul, (6, 7))).result(timeout=120) == 42
    finally:
        pool.close()
    assert len(os.listdir("/proc/self/fd")) <= fds + 2  # (the forkserver's own pipes at most)
