"""What a user and a machine can do to an experiment store, and the one line each gets back.

Half-created stores, two writers at once, tampered or damaged files, a lost write-ahead log, a
full disk, a read-only directory, symbolic links, broken pipes, huge configs, a Dask scheduler
that is unreachable or has no workers, and a SIGKILLed run's processes. The long cases (SIGKILL
at 20 moments of the paper grid, a store filled on a tiny tmpfs by real runs) are in
benchmarks/store_faults.py."""

from __future__ import annotations

import os
import random
import shutil
import signal
import socket
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from _expfake import fake_simulate

from floats.cli import main
from floats.errors import FloatsError
from floats.experiment import store as store_mod
from floats.experiment.runner import run_experiment
from floats.experiment.spec import parse_spec
from floats.experiment.store import Store, StoreError, read_runs, status, store_path

GRID = {
    "name": "faults", "root_seed": 3, "replicates": 3, "courses": ["single-0", "double-50"],
    "winds": ["A", "I"], "controllers": [{"kind": "t1"}, {"kind": "it2", "fou": [10]}],
    "keep_trace": "first",
}
METRICS = ("rmse_deg", "finished", "finish_time_s", "distance_m", "mean_cross_track_m",
           "rudder_effort_deg", "n_steps", "status")
ENV = {**os.environ, "PYTHONPATH": str(Path(__file__).parent)}


def _spec(**kw):
    return parse_spec(dict(GRID, **kw), check=False)


def _sail(d, spec=None, **kw):
    return run_experiment(spec or _spec(), d, workers=1, simulate=fake_simulate, **kw)


def _same(a, b) -> None:
    assert list(a["key"]) == list(b["key"])
    for m in METRICS:
        assert np.array_equal(a[m], b[m], equal_nan=a[m].dtype.kind == "f"), m


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    d = tmp_path_factory.mktemp("ref")
    _sail(d)
    return read_runs(d)


def _cli(capsys, *argv) -> tuple[int, str, str]:
    try:
        rc = main([str(a) for a in argv])
    except SystemExit as exc:  # argparse's usage errors
        rc = exc.code
    out, err = capsys.readouterr()
    return rc, out, err


def _one_line(err: str, prog: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"floats {prog}: error: "), err
    assert "Traceback" not in err
    return lines[0]


# -- creation ------------------------------------------------------------------------------
def test_a_half_created_store_is_started_fresh_with_a_note(tmp_path, capsys, reference):
    d = tmp_path / "d"
    d.mkdir()
    con = sqlite3.connect(store_path(d))  # what older floats left after a kill: WAL, no tables
    con.execute("PRAGMA journal_mode=WAL")
    con.close()
    rc, _, err = _cli(capsys, "status", d)
    assert rc == 1 and "half-created" in _one_line(err, "status")
    s = _sail(d)
    assert any("half-created" in n for n in s.notes) and s.written == s.total
    _same(read_runs(d), reference)


def test_a_creation_interrupted_midway_leaves_nothing_behind(tmp_path, monkeypatch, reference):
    d = tmp_path / "d"

    def boom(con, plans):
        raise KeyboardInterrupt  # a Ctrl-C (or a kill) while the plan is being written

    monkeypatch.setattr(store_mod, "_insert_plan", boom)
    with pytest.raises(KeyboardInterrupt):
        _sail(d)
    monkeypatch.undo()
    assert sorted(p.name for p in d.iterdir()) == ["floats.lock"]
    (d / ".floats.sqlite.creating-999").write_bytes(b"left by a SIGKILL")
    _sail(d)
    assert not list(d.glob(".floats.sqlite.creating*"))
    _same(read_runs(d), reference)


RACER = """
import sys, time
from floats.errors import FloatsError
from floats.experiment.spec import parse_spec
from floats.experiment.store import Store
spec = parse_spec({grid!r}, check=False)
time.sleep(max(0.0, float(sys.argv[2]) - time.time()))
try:
    s = Store.open(sys.argv[1], spec)
except FloatsError as exc:
    print("refused:", exc)
else:
    time.sleep(0.5)
    s.close()
    print("opened")
"""


def test_two_runs_started_at_the_same_instant_on_a_new_directory(tmp_path):
    d = tmp_path / "d"
    script = RACER.format(grid=GRID)
    for attempt in range(2):  # two races, each on a new directory
        target = d / str(attempt)
        start = time.time() + 2.0
        procs = [subprocess.Popen([sys.executable, "-c", script, str(target), str(start)],
                                  stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=ENV)
                 for _ in range(2)]
        outs = [p.communicate(timeout=60) for p in procs]
        said = sorted(o.decode().split(":")[0].strip() for o, _ in outs)
        assert all(p.returncode == 0 for p in procs), [e.decode() for _, e in outs]
        # one creates the store; the other is refused while it is written, or (when it came
        # after) opens the finished store: never a half-made one
        assert said in (["opened", "refused"], ["opened", "opened"]), outs
        assert all("being written" in o.decode() for o, _ in outs if o.startswith(b"refused"))
        assert status(target, check="full")["total"] == _spec().n_runs


# -- tampered and damaged stores -----------------------------------------------------------
TAMPER = {
    "spec not JSON": "UPDATE meta SET value = '{not json' WHERE name = 'spec'",
    "spec not an object": "UPDATE meta SET value = '[1, 2]' WHERE name = 'spec'",
    "schema_version abc": "UPDATE meta SET value = 'abc' WHERE name = 'schema_version'",
    "runs dropped": "DROP TABLE runs",
}


@pytest.mark.parametrize("case", list(TAMPER))
def test_a_tampered_store_is_one_line(tmp_path, capsys, case):
    d = tmp_path / "d"
    _sail(d)
    with sqlite3.connect(store_path(d)) as con:
        con.execute("PRAGMA foreign_keys=OFF")
        con.execute(TAMPER[case])
    con.close()
    for cmd in (["status", d], ["run", "--out", d, "--quiet"]):
        rc, _, err = _cli(capsys, *cmd)
        assert rc == 1 and "is damaged" in _one_line(err, cmd[0]), err
    with pytest.raises(StoreError):
        main(["--debug", "status", str(d)])  # --debug: the exception itself


def test_random_bytes_in_the_database_are_detected(tmp_path, capsys):
    d = tmp_path / "d"
    _sail(d, _spec(replicates=40))
    path = store_path(d)
    size = path.stat().st_size
    rng = random.Random(5)
    with open(path, "r+b") as fh:  # whole pages of noise in the middle (page 1 kept)
        fh.seek((size // 4096 // 2) * 4096)
        fh.write(bytes(rng.randrange(256) for _ in range(3 * 4096)))
    before = path.read_bytes()
    rc, out, err = _cli(capsys, "run", "--out", d, "--quiet")
    assert rc == 1 and "is damaged" in _one_line(err, "run") and "stored" not in out
    for cmd in (["status", d], ["export", d, "-o", "-"]):
        rc, out, err = _cli(capsys, *cmd)
        assert rc == 1 and "is damaged" in _one_line(err, cmd[0]) and out == ""
    assert path.read_bytes() == before  # nothing written to a damaged store


def test_an_undecodable_trace_is_reported_and_sailed_again(tmp_path, capsys, reference):
    d = tmp_path / "d"
    _sail(d)
    with sqlite3.connect(store_path(d)) as con:
        (key,) = con.execute("SELECT key FROM traces LIMIT 1").fetchone()
        con.execute("UPDATE traces SET npz = ? WHERE key = ?", (b"PK\x03\x04" + b"\0" * 64, key))
    con.close()
    rc, _, err = _cli(capsys, "status", d)
    assert rc == 1 and "1 stored traces do not decode" in err
    s = _sail(d)
    assert s.written == 1 and any("do not decode" in n for n in s.notes)
    assert _cli(capsys, "status", d)[0] == 0
    _same(read_runs(d), reference)


def test_a_damaged_value_is_caught_by_its_checksum_and_sailed_again(tmp_path, capsys,
                                                                     reference):
    d = tmp_path / "d"
    _sail(d)
    with sqlite3.connect(store_path(d)) as con:  # a flipped byte SQLite cannot see
        con.execute("UPDATE runs SET rmse_deg = rmse_deg + 1e-9 WHERE rowid = 3")
    con.close()
    rc, _, err = _cli(capsys, "status", d)
    assert rc == 1 and "1 stored runs no longer match their checksum" in err
    with pytest.raises(StoreError, match="no longer match their checksum"):
        read_runs(d)  # no damaged value handed to the analysis
    s = _sail(d)
    assert s.written == 1 and any("checksum" in n for n in s.notes)
    _same(read_runs(d), reference)
    with sqlite3.connect(store_path(d)) as con:  # a damaged key: the run would vanish from reads
        con.execute("UPDATE runs SET key = 'X' || substr(key, 2) WHERE rowid = 5")
    con.close()
    rc, _, err = _cli(capsys, "status", d)
    assert rc == 1 and "1 stored runs no longer match their checksum or plan" in err
    s = _sail(d)
    assert s.written == 1 and any("checksum or plan" in n for n in s.notes)
    _same(read_runs(d), reference)
    with sqlite3.connect(store_path(d)) as con:  # a plan row filed under another controller
        con.execute("UPDATE plan SET label = 'pid' WHERE idx = 0")
    con.close()
    rc, _, err = _cli(capsys, "run", "--out", d, "--quiet")
    assert rc == 1 and "plan table does not match" in _one_line(err, "run")


@pytest.mark.parametrize("damage", ["deleted", "random bytes"])
def test_runs_a_lost_wal_dropped_are_reported_and_sailed_again(tmp_path, capsys, damage,
                                                                reference):
    d, crash = tmp_path / "d", tmp_path / "crash"
    store = Store.open(d, _spec())
    todo = store.todo()
    store.begin_session("local", 1, 4)
    for i in range(0, len(todo), 4):  # batches committed to the WAL, not yet checkpointed
        rows = [{"key": p.key, "status": "failed", "wall_time_s": 0.0, "error": "x"}
                for p in todo[i:i + 4]]
        store.write_batch(rows)
    shutil.copytree(d, crash)  # the directory as a crash would leave it (WAL not checkpointed)
    store.close()
    wal = crash / "floats.sqlite-wal"
    assert wal.stat().st_size > 0
    if damage == "deleted":
        wal.unlink()
        (crash / "floats.sqlite-shm").unlink()
    else:
        with open(wal, "r+b") as fh:  # noise over the first frame: every frame after is dropped
            fh.seek(40)
            fh.write(os.urandom(200))
    rc, _, err = _cli(capsys, "status", crash)
    assert rc == 1 and "write-ahead log" in err
    s = _sail(crash, retry_failed=True)
    assert any("write-ahead log was damaged or deleted" in n for n in s.notes), s.notes
    assert _cli(capsys, "status", crash)[0] == 0
    _same(read_runs(crash), reference)


# -- links, directories, read-only and full disks ------------------------------------------
def test_links_in_a_store_directory_are_refused(tmp_path, capsys):
    d = tmp_path / "d"
    _sail(d)
    victim = tmp_path / "victim.txt"
    victim.write_text("precious\n")
    (d / "floats.lock").unlink()
    (d / "floats.lock").symlink_to(victim)
    rc, _, err = _cli(capsys, "run", "--out", d, "--quiet")
    assert rc == 2 and "symbolic link" in _one_line(err, "run")
    (d / "runs.csv").symlink_to(victim)
    rc, _, err = _cli(capsys, "export", d)
    assert rc == 2 and "symbolic link" in _one_line(err, "export")
    assert victim.read_text() == "precious\n"
    (d / "floats.lock").unlink()
    (d / "floats.lock").mkdir()
    rc, _, err = _cli(capsys, "run", "--out", d, "--quiet")
    assert rc == 1 and "is a directory" in _one_line(err, "run")


def _can_mount() -> bool:
    return hasattr(os, "geteuid") and os.geteuid() == 0 and shutil.which("mount") is not None


def _mount(args: list[str]) -> bool:
    return subprocess.run(["mount", *args], capture_output=True).returncode == 0


@pytest.fixture
def tiny_disk(tmp_path):
    if not _can_mount():
        pytest.skip("needs root to mount a tmpfs")
    where = tmp_path / "disk"
    where.mkdir()
    if not _mount(["-t", "tmpfs", "-o", "size=1m", "tmpfs", str(where)]):
        pytest.skip("cannot mount a tmpfs here")
    yield where
    subprocess.run(["umount", "-l", str(where)], capture_output=True)


def _fill(disk: Path, leave: int = 0) -> Path:
    filler = disk / "filler"
    with open(filler, "wb", buffering=0) as fh:
        try:
            while True:
                fh.write(b"\0" * 4096)
        except OSError:
            pass
    if leave:
        os.truncate(filler, max(0, filler.stat().st_size - leave))
    return filler


def test_a_full_disk_during_creation_and_mid_run_resumes(tiny_disk, capsys, reference):
    d = tiny_disk / "d"
    filler = _fill(tiny_disk, leave=8192)
    rc, _, err = _cli(capsys, "run", "--preset", "smoke", "--out", d, "--quiet")
    assert rc == 1 and "disk full while creating" in _one_line(err, "run")
    assert not store_path(d).exists() and not list(d.glob(".floats.sqlite*"))
    filler.unlink()

    fill_after_first = []

    def progress(p):
        if p.done and not fill_after_first:
            fill_after_first.append(_fill(tiny_disk))

    with pytest.raises(StoreError, match="disk full while writing"):
        _sail(d, progress=progress, batch_size=2)
    fill_after_first[0].unlink()
    st = status(d, check="full")
    assert 0 < st["done"] < st["total"]
    _sail(d)
    _same(read_runs(d), reference)


def test_a_read_only_store_directory_is_one_line(tmp_path, capsys):
    if not _can_mount():
        pytest.skip("needs root for a read-only bind mount")
    d, ro = tmp_path / "d", tmp_path / "ro"
    _sail(d)
    ro.mkdir()
    if not (_mount(["--bind", str(d), str(ro)])
            and _mount(["-o", "remount,ro,bind", str(ro)])):
        subprocess.run(["umount", str(ro)], capture_output=True)
        pytest.skip("cannot make a read-only bind mount here")
    try:
        rc, out, _ = _cli(capsys, "status", ro)
        assert rc == 0 and "done" in out  # reading works on a read-only mount
        rc, _, err = _cli(capsys, "run", "--out", ro, "--quiet")
        assert rc == 1 and "cannot write in" in _one_line(err, "run")
        rc, _, err = _cli(capsys, "export", ro)
        assert rc == 1 and "cannot write" in _one_line(err, "export")
        rc, out, _ = _cli(capsys, "export", ro, "-o", "-")
        assert rc == 0 and out.startswith("key,")
    finally:
        subprocess.run(["umount", "-l", str(ro)], capture_output=True)


# -- the CLI as a pipe ---------------------------------------------------------------------
def _floats(*argv, **kw) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "floats.cli", *map(str, argv)], env=ENV,
                            stderr=subprocess.PIPE, **kw)


@pytest.mark.parametrize("cmd", [["status"], ["export", "-o", "-"]])
def test_a_closed_pipe_is_quiet(tmp_path, cmd):
    d = tmp_path / "d"
    _sail(d, _spec(replicates=300))  # a CSV larger than a pipe's buffer
    p = _floats(cmd[0], d, *cmd[1:], stdout=subprocess.PIPE)
    if cmd[0] == "export":
        p.stdout.readline()  # `| head -1` on a long output
    p.stdout.close()  # `| head -1` (for status: gone before it prints)
    err = p.stderr.read().decode()
    assert p.wait(timeout=60) == 141 and err == ""


# -- bounds: every command with a bounded-but-huge input -----------------------------------
def _huge_inputs(tmp: Path) -> dict[str, list]:
    rudder = Path(__file__).parents[2] / "src/floats/control/data/rudder_t1.toml"
    lines = [ln for ln in rudder.read_text().splitlines()
             if not ln.startswith(("n_points", "set_centroid_points"))]
    big_sys = tmp / "big_system.toml"
    big_sys.write_text("n_points = 1000000000\n" + "\n".join(lines) + "\n")
    grid = ('courses = ["single-0"]\nwinds = ["A"]\n[[controllers]]\nkind = "t1"\n')
    big_grid = tmp / "big_grid.toml"
    big_grid.write_text(f"replicates = {2**70}\n" + grid)
    long_grid = tmp / "long_grid.toml"
    long_grid.write_text("replicates = 1\ntime_limit_s = 1e308\n" + grid)
    deep = tmp / "deep.toml"
    deep.write_text("x = " + "[" * 5000 + "]" * 5000 + "\n")
    out = tmp / "out"
    return {
        "fis eval": ["fis", "eval", big_sys, "--input", "e=1,de=0"],
        "fis plot": ["fis", "plot", big_sys, "--out", out],
        "fis deep": ["fis", "eval", deep, "--input", "e=1"],
        "sail system": ["sail", "--controller", big_sys],
        "sail time": ["sail", "--time-limit", "1e308"],
        "sail course": ["sail", "--course", deep],
        "run replicates": ["run", big_grid, "--out", out],
        "run steps": ["run", long_grid, "--out", out],
        "run deep": ["run", deep, "--out", out],
        "serve": ["serve", "--time-limit", "1e308", "--port", "0"],
        "control": ["control", "--controller", big_sys, "--port", "1"],
    }


def test_every_command_refuses_a_huge_input_in_one_line_fast(tmp_path, capsys):
    cases = _huge_inputs(tmp_path)
    before = sorted(p.name for p in tmp_path.iterdir())
    for name, argv in cases.items():
        t0 = time.perf_counter()
        rc, out, err = _cli(capsys, *argv)
        took = time.perf_counter() - t0
        line = _one_line(err, argv[0])
        assert rc == 2, (name, line)
        assert took < 2.0, (name, took)
        assert sorted(p.name for p in tmp_path.iterdir()) == before, name  # nothing written


# -- Dask ----------------------------------------------------------------------------------
def test_an_unreachable_scheduler_is_refused_before_anything_is_written(tmp_path, capsys):
    pytest.importorskip("distributed")
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]  # closed when the block ends: nothing listens there
    d = tmp_path / "d"
    rc, _, err = _cli(capsys, "run", "--preset", "smoke", "--out", d, "--executor", "dask",
                      "--scheduler", f"tcp://127.0.0.1:{port}", "--quiet")
    assert rc == 1 and "cannot reach a Dask scheduler" in _one_line(err, "run")
    assert not d.exists()


def test_a_dask_run_without_live_workers_stops_and_resumes(tmp_path, reference):
    distributed = pytest.importorskip("distributed")
    from floats.experiment.executors import ExecutorError

    d = tmp_path / "d"
    with distributed.LocalCluster(n_workers=0, processes=False, protocol="tcp", host="127.0.0.1",
                                  dashboard_address=":0") as cluster:
        t0 = time.monotonic()
        with pytest.raises(ExecutorError, match=r"no live Dask worker for 1 s"):
            run_experiment(_spec(), d, executor="dask", scheduler=cluster.scheduler_address,
                           simulate=fake_simulate, worker_timeout_s=1.0)
        assert time.monotonic() - t0 < 30
    assert status(d)["done"] == 0
    _sail(d)  # resumable
    _same(read_runs(d), reference)


# -- processes -----------------------------------------------------------------------------
def _descendants(pid: int) -> set[int]:
    out: set[int] = set()
    todo = [pid]
    while todo:
        p = todo.pop()
        try:
            kids = Path(f"/proc/{p}/task/{p}/children").read_text().split()
        except OSError:
            continue
        for k in map(int, kids):
            if k not in out:
                out.add(k)
                todo.append(k)
    return out


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


@pytest.mark.skipif(not Path("/proc/self/task").exists(), reason="needs Linux /proc")
def test_a_sigkilled_run_leaves_no_process_behind(tmp_path):
    cfg = tmp_path / "grid.toml"
    cfg.write_text('name = "k"\nreplicates = 6\ncourses = ["single-0", "double-50"]\n'
                   'winds = ["A", "I"]\ntime_limit_s = 300.0\n[[controllers]]\nkind = "t1"\n'
                   '[[controllers]]\nkind = "it2"\nfou = [10]\n')
    d = tmp_path / "d"
    p = _floats("run", cfg, "--out", d, "--workers", "2", "--batch-size", "2", "--quiet",
                stdout=subprocess.DEVNULL)
    deadline = time.monotonic() + 90
    kids: set[int] = set()
    while time.monotonic() < deadline and p.poll() is None:
        kids |= _descendants(p.pid)
        try:
            if status(d)["done"] >= 2:
                break
        except FloatsError:
            pass
        time.sleep(0.05)
    kids |= _descendants(p.pid)
    assert p.poll() is None, p.stderr.read().decode()
    assert len(kids) >= 3  # forkserver (+ resource tracker) and the workers
    p.send_signal(signal.SIGKILL)  # the run only, not its process group
    p.wait(timeout=30)
    deadline = time.monotonic() + 20
    while time.monotonic() < deadline and any(_alive(k) for k in kids):
        time.sleep(0.1)
    assert not [k for k in kids if _alive(k)]
