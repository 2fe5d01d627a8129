"""The rig's second robustness probe (issue 24): what got through the first one, each pinned.

A closed stdout, SIGTERM, semaphores left in /dev/shm, ``export -o`` over something that is not
a regular file, sizes the docs did not bound, readers that trusted a tampered store, symlinks
followed by readers, and Dask runs whose workers die. The long trials (every kind of stop at
many moments, real `dask worker` processes killed) are in benchmarks/store_faults.py."""

from __future__ import annotations

import os
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import pytest
from _expfake import fake_simulate

from floats.cli import main
from floats.errors import FloatsError
from floats.experiment.runner import run_experiment
from floats.experiment.spec import parse_spec
from floats.experiment.store import read_runs, status, store_path

GRID = {
    "name": "probe", "root_seed": 3, "replicates": 3, "courses": ["single-0", "double-50"],
    "winds": ["A", "I"], "controllers": [{"kind": "t1"}, {"kind": "it2", "fou": [10]}],
    "keep_trace": "first",
}
REAL_GRID = ('name = "p"\nreplicates = 6\ncourses = ["single-0", "double-50"]\n'
             'winds = ["A", "I"]\ntime_limit_s = 300.0\n[[controllers]]\nkind = "t1"\n'
             '[[controllers]]\nkind = "it2"\nfou = [10]\n')
ENV = {**os.environ, "PYTHONPATH": str(Path(__file__).parent)}
LINUX = pytest.mark.skipif(not Path("/proc/self/maps").exists(), reason="needs Linux /proc")


def _spec(**kw):
    return parse_spec(dict(GRID, **kw), check=False)


def _sail(d, spec=None, **kw):
    return run_experiment(spec or _spec(), d, workers=1, simulate=fake_simulate, **kw)


def _cli(capsys, *argv) -> tuple[int, str, str]:
    try:
        rc = main([str(a) for a in argv])
    except SystemExit as exc:
        rc = exc.code
    out, err = capsys.readouterr()
    return rc, out, err


def _one_line(err: str, prog: str) -> str:
    """The one error line of ``err`` (``floats PROG: error: ...``, no traceback), after at
    most the command's notice of what it had started (``floats report: writing the report
    (k figures)…``, said before the store is read)."""
    lines = err.strip().splitlines()
    notices = [ln for ln in lines[:-1] if ln.startswith(f"floats {prog}: ")
               and ln.endswith("…") and ": error: " not in ln]
    assert len(notices) == len(lines) - 1 <= 1, err
    assert lines[-1].startswith(f"floats {prog}: error: "), err
    assert "Traceback" not in err
    return lines[-1]


# -- 5: a closed stdout is a broken pipe ---------------------------------------------------
def _closed_stdout(*argv, timeout: float = 120) -> subprocess.CompletedProcess:
    """`floats ARGV >&-`: the command started with descriptor 1 closed."""
    return subprocess.run(["sh", "-c", '"$0" -m floats.cli "$@" >&-', sys.executable,
                           *map(str, argv)], stderr=subprocess.PIPE, text=True, env=ENV,
                          timeout=timeout)


def test_a_closed_stdout_is_a_broken_pipe(tmp_path):
    d = tmp_path / "d"
    _sail(d)
    for argv in (["status", d], ["presets"], ["export", d, "-o", "-"]):
        r = _closed_stdout(*argv)
        assert (r.returncode, r.stderr) == (141, ""), (argv, r.stderr)
    cfg = tmp_path / "g.toml"
    cfg.write_text('replicates = 1\ncourses = ["single-0"]\nwinds = ["A"]\ntime_limit_s = 60\n'
                   '[[controllers]]\nkind = "t1"\n')
    out = tmp_path / "run"
    r = _closed_stdout("run", cfg, "--out", out, "--workers", "1", "--quiet")
    assert (r.returncode, r.stderr) == (141, ""), r.stderr  # the summary line had nowhere to go
    # the run itself is stored, and nothing printed went into a file that took descriptor 1
    assert status(out, check="full")["done"] == 1
    with sqlite3.connect(store_path(out)) as con:
        assert con.execute("PRAGMA integrity_check").fetchone()[0] == "ok"
    con.close()


# -- 6: SIGTERM behaves like Ctrl-C; no semaphore is left in /dev/shm ----------------------
def _sem_inodes(pid: int) -> set[int]:
    """The inodes of the /dev/shm semaphores process ``pid`` has mapped (glibc maps each named
    semaphore under a temporary name, so the inode is what identifies it)."""
    try:
        maps = Path(f"/proc/{pid}/maps").read_text()
    except OSError:
        return set()
    return {int(ln.split()[4]) for ln in maps.splitlines() if "/dev/shm/sem." in ln}


def _left_in_shm(inodes: set[int]) -> list[str]:
    left = []
    for name in os.listdir("/dev/shm"):
        try:
            if os.stat(f"/dev/shm/{name}").st_ino in inodes:
                left.append(name)
        except OSError:
            pass
    return left


def _start_real(tmp_path) -> tuple[subprocess.Popen, Path]:
    cfg = tmp_path / "grid.toml"
    cfg.write_text(REAL_GRID)
    d = tmp_path / "d"
    p = subprocess.Popen([sys.executable, "-m", "floats.cli", "run", str(cfg), "--out", str(d),
                          "--workers", "2", "--batch-size", "2", "--quiet"],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=ENV,
                         start_new_session=True)
    return p, d


def _wait_for_runs(p, d, n: int) -> set[int]:
    deadline = time.monotonic() + 90
    inodes: set[int] = set()
    while time.monotonic() < deadline and p.poll() is None:
        inodes |= _sem_inodes(p.pid)
        try:
            if status(d)["done"] >= n:
                break
        except Exception:  # noqa: BLE001 - not created yet
            pass
        time.sleep(0.05)
    inodes |= _sem_inodes(p.pid)
    assert p.poll() is None, p.stderr.read().decode()
    return inodes


@LINUX
def test_sigterm_to_the_process_group_stops_after_the_running_batches(tmp_path):
    p, d = _start_real(tmp_path)
    inodes = _wait_for_runs(p, d, 2)
    assert len(inodes) >= 5  # the pool's queues: five named semaphores
    os.killpg(p.pid, signal.SIGTERM)  # what `kill -TERM -PGID` or a service manager does
    _, err = p.communicate(timeout=60)
    err = err.decode()
    total = parse_spec({**GRID, **{"replicates": 6}}, check=False).n_runs
    done = status(d, check="full")["done"]
    if p.returncode == 0:  # finished before the signal landed
        assert done == total
        return
    assert p.returncode == 143, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err and "leaked" not in err, err
    assert lines[0].startswith("floats run: terminated (SIGTERM); stopped after the running "
                               "batches;") and "rerun the same command to resume" in lines[0]
    assert 2 <= done < total  # the running batches were stored, not lost
    time.sleep(0.5)
    assert _left_in_shm(inodes) == []


@LINUX
@pytest.mark.parametrize("target", ["group", "main"])
def test_no_semaphore_is_left_after_a_sigkill(tmp_path, target):
    p, d = _start_real(tmp_path)
    inodes = _wait_for_runs(p, d, 2)
    assert len(inodes) >= 5
    if target == "group":
        os.killpg(p.pid, signal.SIGKILL)  # the resource tracker dies too: the janitor unlinks
    else:
        p.kill()  # the main process only: its resource tracker unlinks them
    p.wait(timeout=30)
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline and _left_in_shm(inodes):
        time.sleep(0.1)
    assert _left_in_shm(inodes) == []


# -- 1: `export -o` never replaces what is not a regular file ------------------------------
def test_export_writes_into_a_fifo_or_device_and_never_replaces_it(tmp_path, capsys):
    import stat
    import threading

    d = tmp_path / "d"
    _sail(d)
    rc, want, _ = _cli(capsys, "export", d, "-o", "-")
    assert rc == 0
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    got = []
    reader = threading.Thread(target=lambda: got.append(fifo.read_text()), daemon=True)
    reader.start()
    rc, out, err = _cli(capsys, "export", d, "-o", fifo)
    reader.join(timeout=10)
    assert rc == 0 and err == "" and got == [want]
    assert stat.S_ISFIFO(os.stat(fifo).st_mode)  # still a FIFO, not a plain file
    rc, _, err = _cli(capsys, "export", d, "-o", tmp_path)
    assert rc == 2 and "is a directory" in _one_line(err, "export")
    if os.geteuid() == 0:  # device nodes of our own, in tmp_path (never the real /dev ones)
        full = tmp_path / "full"
        os.mknod(full, stat.S_IFCHR | 0o666, os.makedev(1, 7))  # /dev/full's numbers
        rc, _, err = _cli(capsys, "export", d, "-o", full)
        assert rc == 1 and "No space left" in _one_line(err, "export")
        assert stat.S_ISCHR(os.stat(full).st_mode)
        null = tmp_path / "null"
        os.mknod(null, stat.S_IFCHR | 0o666, os.makedev(1, 3))
        assert _cli(capsys, "export", d, "--format", "parquet", "-o", null)[0] == 0
        assert stat.S_ISCHR(os.stat(null).st_mode)
        blk = tmp_path / "blk"
        os.mknod(blk, stat.S_IFBLK | 0o600, os.makedev(7, 200))  # a loop device number
        rc, _, err = _cli(capsys, "export", d, "-o", blk)
        assert rc == 2 and "block device" in _one_line(err, "export")
        assert stat.S_ISBLK(os.stat(blk).st_mode)


# -- 4: readers check what they read ------------------------------------------------------
def _tamper(d, sql: str) -> None:
    with sqlite3.connect(store_path(d)) as con:
        con.execute(sql)
    con.close()


@pytest.mark.parametrize("sql", [
    "DROP TABLE checks",
    "UPDATE meta SET value = '{\"x\": 1}' WHERE name = 'spec'",
    "UPDATE meta SET value = json_set(value, '$.replicates', 2) WHERE name = 'spec'",
    "UPDATE meta SET value = json_set(value, '$.root_seed', 4) WHERE name = 'spec'",
])
def test_readers_refuse_a_tampered_store(tmp_path, capsys, sql):
    d = tmp_path / "d"
    _sail(d)
    _tamper(d, sql)
    seed_only = "root_seed" in sql  # same shape, other keys: only the full check sees it
    for argv in (["status", d, "--check"], ["export", d, "-o", "-"], ["report", d]):
        if seed_only and argv[0] != "status":
            continue
        rc, out, err = _cli(capsys, *argv)
        line = _one_line(err, argv[0])
        assert rc == 1 and ("damaged" in line or "checksum" in line), (argv, line)
    rc, _, err = _cli(capsys, "run", "--out", d, "--quiet")
    if "checks" in sql:  # no run can be verified: every run is sailed again, with a note
        assert rc == 0 and "no longer match their checksum" in err
        assert _cli(capsys, "status", d, "--check")[0] == 0
    else:
        assert rc == 1 and "is damaged" in _one_line(err, "run")
    if "x" in sql:  # with the config: damage, not "a different experiment (None)"
        rc, _, err = _cli(capsys, "run", "--preset", "smoke", "--out", d, "--quiet")
        assert rc == 1 and "not a floats spec" in _one_line(err, "run")


def test_status_check_says_what_it_checked(tmp_path, capsys):
    d = tmp_path / "d"
    _sail(d)
    rc, out, _ = _cli(capsys, "status", d, "--check")
    n = _spec().n_runs
    assert rc == 0 and out.strip().splitlines()[-1] == (
        f"  integrity: ok (SQLite integrity_check; {n} run checksums, 8 traces decoded, the "
        f"plan of {n} runs against the spec)")


def test_readers_never_follow_links_in_the_store_directory(tmp_path, capsys):
    d = tmp_path / "d"
    _sail(d)
    real = tmp_path / "elsewhere.sqlite"
    os.replace(store_path(d), real)
    store_path(d).symlink_to(real)
    for argv in (["status", d], ["export", d, "-o", "-"], ["report", d]):
        rc, out, err = _cli(capsys, *argv)
        assert rc == 2 and "symbolic link" in _one_line(err, argv[0]) and out == "", argv
    store_path(d).unlink()
    os.replace(real, store_path(d))
    victim = tmp_path / "victim"
    victim.mkdir()
    (d / "report").symlink_to(victim)
    rc, _, err = _cli(capsys, "report", d)
    assert rc == 2 and "symbolic link" in _one_line(err, "report")
    assert list(victim.iterdir()) == []  # nothing written through the link
    (d / "report").unlink()
    (d / "report").mkdir()
    (d / "report" / "tables").symlink_to(victim)
    rc, _, err = _cli(capsys, "report", d)
    assert rc == 2 and "symbolic link" in _one_line(err, "report")
    assert list(victim.iterdir()) == []


# -- 2: every size is bounded, refused in one line before anything is allocated -------------
def test_sizes_are_refused_before_anything_is_allocated(tmp_path, capsys):
    rudder = Path(__file__).parents[2] / "src/floats/control/data/rudder_t1.toml"
    base = 'replicates = 1\ncourses = ["single-0"]\nwinds = ["A"]\n'
    zs = tmp_path / "zs.toml"
    zs.write_text(base + '[[controllers]]\nkind = "gt2"\nfou = 10\nzslices = 1000000000\n')
    zl = tmp_path / "zl.toml"
    zl.write_text(base + '[[controllers]]\nkind = "gt2"\nfou = 10\nzslices = [2, 101]\n')
    bs = tmp_path / "bs.toml"
    bs.write_text(base + 'batch_size = 1000000\n[[controllers]]\nkind = "t1"\n')
    out = tmp_path / "out"
    cases = {
        "grid zslices": (["run", zs, "--out", out], "controllers[0].zslices: 1,000,000,000 is "
                                                    "more than the 100 allowed"),
        "grid zslices list": (["run", zl, "--out", out], "zslices[1]: 101 is more than"),
        "grid batch_size": (["run", bs, "--out", out], "batch_size: 1,000,000 is more than"),
        "sail zslices": (["sail", "--controller", "gt2", "--fou", "10", "--zslices", "10000"],
                         "--zslices: 10,000 is more than the 100 allowed"),
        "fis zslices": (["fis", "eval", rudder, "--fou", "10", "--zslices", "100000", "--input",
                         "e=1,de=0"], "zslices: 100,000 is more than the 100 allowed"),
        "--batch-size": (["run", "--preset", "smoke", "--out", out, "--batch-size", "100000"],
                         "--batch-size: at most 10,000"),
        "--workers": (["run", "--preset", "smoke", "--out", out, "--workers", "100000"],
                      "--workers: at most 256"),
        "reproduce --workers": (["reproduce", "--out", out, "--workers", "1000"],
                                "--workers: at most 256"),
        "--worker-timeout": (["run", "--preset", "smoke", "--out", out, "--worker-timeout",
                              "inf"], "--worker-timeout: must be a finite number"),
    }
    before = sorted(p.name for p in tmp_path.iterdir())
    for name, (argv, want) in cases.items():
        t0 = time.perf_counter()
        rc, _, err = _cli(capsys, *argv)
        took = time.perf_counter() - t0
        line = _one_line(err, argv[0])
        assert rc == 2 and want in line, (name, line)
        assert took < 5.0, (name, took)
        assert sorted(p.name for p in tmp_path.iterdir()) == before, name  # nothing written
    from floats.fuzzy import fou_shift, load_system
    from floats.fuzzy.sets import Triangle, ZSlices

    with pytest.raises(FloatsError, match="zslices: 1,000 is more than the 100 allowed"):
        fou_shift(load_system(rudder), 10.0, zslices=1000)  # the Python API, same bound
    with pytest.raises(FloatsError, match="more than the 100 allowed"):
        ZSlices.from_fou(Triangle(-1.0, 0.0, 1.0), 0.5, 10**9)
    with pytest.raises(FloatsError, match="--batch-size: must be between 0"):
        _sail(tmp_path / "x", batch_size=10**6)
    assert not (tmp_path / "x").exists()


def test_trace_batches_are_cut_to_bound_their_memory(tmp_path):
    from floats.experiment.runner import MAX_TRACE_ROWS, make_batches
    from floats.experiment.spec import plan_runs

    spec = _spec(replicates=40, keep_trace="all")
    plans = plan_runs(spec)
    batches = make_batches(plans, 512, 7)
    assert all(len(b) <= 7 for b in batches)
    assert sorted(p.key for b in batches for p in b) == sorted(p.key for p in plans)
    notrace = make_batches(plan_runs(_spec(replicates=40, keep_trace="none")), 512, 7)
    assert max(len(b) for b in notrace) > 7  # only batches that keep traces are cut
    # a grid whose runs may last 10^6 control steps: trace batches of 2 runs, same results
    long = _spec(replicates=2, keep_trace="all", time_limit_s=100_000.0, rate_hz=10.0)
    s = _sail(tmp_path / "long", long, batch_size=512)
    steps = 100_000 * 10 + 1
    assert MAX_TRACE_ROWS // steps == 1
    assert s.batches == long.n_runs  # one run per batch
    ref = _sail(tmp_path / "ref", _spec(replicates=2, keep_trace="none", time_limit_s=100_000.0,
                                        rate_hz=10.0), batch_size=512)
    assert ref.batches < s.batches
    a, b = read_runs(tmp_path / "long"), read_runs(tmp_path / "ref")
    assert list(a["rmse_deg"]) == list(b["rmse_deg"])


# -- 3 and 7: Dask workers that die -------------------------------------------------------
def _dask_workers(addr: str, n: int) -> list[subprocess.Popen]:
    """``n`` real ``dask worker`` processes (no nanny: a killed one stays dead) on 127.0.0.1."""
    exe = Path(sys.executable).with_name("dask")
    if not exe.exists():
        pytest.skip("no dask command in this environment")
    return [subprocess.Popen([str(exe), "worker", addr, "--nthreads", "1", "--no-nanny",
                              "--no-dashboard", "--host", "127.0.0.1"], env=ENV,
                             stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                             start_new_session=True) for _ in range(n)]


def test_a_dask_run_whose_workers_all_die_ends_in_bounded_time(tmp_path):
    distributed = pytest.importorskip("distributed")
    from _expfake import slow_simulate

    from floats.experiment.executors import ExecutorError

    d = tmp_path / "d"
    spec = _spec(replicates=12)
    with distributed.LocalCluster(n_workers=0, processes=False, protocol="tcp",
                                  host="127.0.0.1", dashboard_address=":0") as cluster:
        addr = cluster.scheduler_address
        workers = _dask_workers(addr, 2)
        try:
            with distributed.Client(addr) as c:
                c.wait_for_workers(2, timeout=60)
            stored = []

            def progress(p):
                if p.done and not stored:
                    stored.append(p.done)
                    time.sleep(0.6)  # the batches in flight finish: results held by workers
                    for w in workers:
                        os.killpg(w.pid, signal.SIGKILL)

            t0 = time.monotonic()
            with pytest.raises(ExecutorError, match=r"no live Dask worker for 2 s") as err:
                run_experiment(spec, d, executor="dask", scheduler=addr, batch_size=2,
                               simulate=slow_simulate, worker_timeout_s=2.0, progress=progress)
            assert time.monotonic() - t0 < 40  # it hung for minutes before
            assert "\n" not in str(err.value) and "rerun the same command" in str(err.value)
        finally:
            for w in workers:
                try:
                    os.killpg(w.pid, signal.SIGKILL)
                except ProcessLookupError:
                    pass
                w.wait(timeout=30)
    assert 0 < status(d, check="full")["done"] < spec.n_runs
    _sail(d, spec)  # resumable
    assert status(d)["missing"] == 0


def test_a_batch_that_keeps_killing_its_dask_worker_is_one_line(tmp_path, capsys):
    distributed = pytest.importorskip("distributed")
    import dask
    from _expfake import dying_simulate

    from floats.experiment.executors import ExecutorError

    d = tmp_path / "d"
    with dask.config.set({"distributed.scheduler.allowed-failures": 1}):
        with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=True,
                                      host="127.0.0.1", dashboard_address=":0") as cluster:
            t0 = time.monotonic()
            with pytest.raises(ExecutorError) as err:
                run_experiment(_spec(), d, executor="dask", scheduler=cluster.scheduler_address,
                               batch_size=2, simulate=dying_simulate, worker_timeout_s=30.0)
            assert time.monotonic() - t0 < 60
    msg = str(err.value)
    assert msg.startswith("--executor dask: the Dask workers sailing one batch died 2 times "
                          "(killed, or out of memory)"), msg
    assert "\n" not in msg and "rerun the same command to resume" in msg
    assert "KilledWorker" not in msg
    assert status(d, check="full")["done"] < _spec().n_runs  # what finished is kept
