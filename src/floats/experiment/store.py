"""The experiment store: one SQLite database per experiment directory (``DIR/floats.sqlite``).

Schema (``docs/experiment.md`` has the details)::

    meta(name TEXT PRIMARY KEY, value TEXT)      schema_version, spec (canonical JSON),
                                                 versions (JSON), created_utc
    specs(id, added_utc, mode, spec)             every spec the experiment was given (create, add)
    plan(key PRIMARY KEY, idx, label, controller, fou, type_reduction, system, course, wind,
         replicate)                              every run of the grid, in study order
    runs(key PRIMARY KEY, status, rmse_deg, finished, finish_time_s, distance_m,
         mean_cross_track_m, rudder_effort_deg, n_steps, wall_time_s, batch_id, session_id,
         finished_utc, error)                    one row per finished run (done or failed)
    traces(key PRIMARY KEY, npz BLOB)            kept traces: numpy.savez_compressed bytes
    sessions(id, started_utc, ended_utc, executor, workers, batch_size, runs_written,
             interrupted, versions)              one row per `floats run` on this directory

The database is in WAL mode with a single writer (the process running the experiment); readers
(``read_spec``, ``read_runs``, ``read_trace``, ``status``) open it read-only and may read while
it is being written. Each finished batch is written in one transaction, so a crash (even
SIGKILL) leaves whole batches only, and a run's key is the primary key of ``runs``: a run is
stored at most once.
"""

from __future__ import annotations

import functools
import hashlib
import io
import itertools
import json
import operator
import os
import platform
import sqlite3
import struct
import time
import zlib
from collections.abc import Iterable, Sequence
from pathlib import Path

import numpy as np

from floats import __version__
from floats.errors import FloatsError
from floats.experiment.seeding import canonical_json
from floats.experiment.spec import (
    ExperimentSpec,
    RunPlan,
    grid_identity,
    merge_specs,
    plan_runs,
    spec_from_canonical,
)
from floats.experiment.traces import decode_trace, encode_trace
from floats.labels import fou_number, fou_text

__all__ = ["DB_NAME",
    "SCHEMA_VERSION",
    "Store",
    "store_path",
    "has_store",
    "read_spec",
    "read_runs",
    "read_trace",
    "status",
    "encode_trace",
    "decode_trace",
    "versions",
    "RUN_COLUMNS",
    "StoreError",
    "CHECKS",
]

DB_NAME = "floats.sqlite"
SCHEMA_VERSION = 2  # what a new store is; 2: run checksums of format 2 (_row_digests)
SCHEMA_VERSIONS = (1, 2)  # what this floats reads and resumes (each store keeps its own)

METRIC_FLOATS = ("rmse_deg", "finish_time_s", "distance_m", "mean_cross_track_m",
                 "rudder_effort_deg")

# Columns of read_runs, with their numpy dtypes (the contract in docs/design.md, plus label,
# system and error at the end).
RUN_COLUMNS: dict[str, str] = {
    "key": "U",
    "controller": "U",
    "fou": "f8",
    "type_reduction": "U",
    "course": "U",
    "wind": "U",
    "replicate": "i8",
    "status": "U",
    "rmse_deg": "f8",
    "finished": "bool",
    "finish_time_s": "f8",
    "distance_m": "f8",
    "mean_cross_track_m": "f8",
    "rudder_effort_deg": "f8",
    "n_steps": "i8",
    "wall_time_s": "f8",
    "label": "U",
    "system": "U",
    "error": "U",
}

_SCHEMA = """
CREATE TABLE IF NOT EXISTS meta (name TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS specs (
    id INTEGER PRIMARY KEY, added_utc TEXT NOT NULL, mode TEXT NOT NULL, spec TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS plan (
    key TEXT PRIMARY KEY, idx INTEGER NOT NULL, label TEXT NOT NULL, controller TEXT NOT NULL,
    fou REAL NOT NULL, type_reduction TEXT NOT NULL, system TEXT, course TEXT NOT NULL,
    wind TEXT NOT NULL, replicate INTEGER NOT NULL);
CREATE TABLE IF NOT EXISTS runs (
    key TEXT PRIMARY KEY REFERENCES plan(key),
    status TEXT NOT NULL CHECK (status IN ('done', 'failed')),
    rmse_deg REAL, finished INTEGER, finish_time_s REAL, distance_m REAL,
    mean_cross_track_m REAL, rudder_effort_deg REAL, n_steps INTEGER,
    wall_time_s REAL, batch_id INTEGER, session_id INTEGER, finished_utc TEXT, error TEXT);
CREATE TABLE IF NOT EXISTS traces (key TEXT PRIMARY KEY REFERENCES runs(key), npz BLOB NOT NULL);
CREATE TABLE IF NOT EXISTS sessions (
    id INTEGER PRIMARY KEY, started_utc TEXT NOT NULL, ended_utc TEXT, executor TEXT,
    workers INTEGER, batch_size INTEGER, runs_written INTEGER NOT NULL DEFAULT 0,
    interrupted INTEGER NOT NULL DEFAULT 0, versions TEXT);
CREATE TABLE IF NOT EXISTS checks (key TEXT PRIMARY KEY, sha TEXT NOT NULL);
"""

# The columns of a runs row, in table order: what a row's checksum (table ``checks``) covers.
# SQLite checks the structure of its pages, not the values in them; the checksum catches a
# damaged value (a flipped byte inside a stored metric) that ``integrity_check`` cannot.
_RUN_FIELDS = ("key", "status", "rmse_deg", "finished", "finish_time_s", "distance_m",
               "mean_cross_track_m", "rudder_effort_deg", "n_steps", "wall_time_s", "batch_id",
               "session_id", "finished_utc", "error")


def _row_sha(row: Sequence) -> str:
    """A run row's checksum, format 1 (stores made before format 2): SHA-256 of the
    ``repr`` of its values."""
    return hashlib.sha256(repr(tuple(row)).encode("utf-8", "surrogatepass")).hexdigest()[:24]


# Checksum format 2 (stores of schema 2): the same columns, hashed from their values' bytes
# instead of their repr (writing out every float in shortest decimal form was most of the
# checksums' time: the paper grid's 39,690 runs 0.25 -> 0.12 CPU-s, measured). Schema 1
# stores keep format 1: each store is checked and written in the format of its schema.
CHECKSUM_FORMAT = 2
_TEXT_FIELDS = ("key", "status", "finished_utc", "error")
_INT_FIELDS = ("finished", "n_steps", "batch_id", "session_id")
_NUMBER_AT = tuple(i for i, f in enumerate(_RUN_FIELDS) if f not in _TEXT_FIELDS)
_TEXT_AT = tuple(i for i, f in enumerate(_RUN_FIELDS) if f in _TEXT_FIELDS)
_COLUMN_TYPES = tuple(frozenset({str if f in _TEXT_FIELDS else int if f in _INT_FIELDS
                                 else float, type(None)}) for f in _RUN_FIELDS)


def _row_digests_v2(rows: Sequence[tuple]) -> list[str]:
    """The format-2 checksums of ``rows`` (each starting with the ``_RUN_FIELDS`` values): per
    row, SHA-256 of its numbers as little-endian float64 (NULL as NaN, which SQLite never
    stores in a REAL column; -0.0 as 0.0, which SQLite reads it back as; integers as floats:
    exact for these counters), a zero byte, then its texts in UTF-8 joined by zero bytes
    (NULL as the byte 0xFF, which UTF-8 never has); the first 24 hex digits. A value not of
    its column's type (a number read back as text, say) makes its row's checksum "", which
    no stored checksum is. Column by column in numpy and C-level maps, no Python loop per
    row."""
    if not rows:
        return []
    cols = list(zip(*rows))[:len(_RUN_FIELDS)]
    mistyped: set[int] = set()
    for i, allowed in enumerate(_COLUMN_TYPES):
        if not set(map(type, cols[i])) <= allowed:  # (damage only)
            wrong = {j for j, v in enumerate(cols[i]) if type(v) not in allowed}
            mistyped |= wrong
            cols[i] = tuple(None if j in wrong else v for j, v in enumerate(cols[i]))
    numbers = np.array([cols[i] for i in _NUMBER_AT], dtype="<f8")
    with np.errstate(invalid="ignore"):  # (a damaged value may be a signalling NaN)
        numbers += 0.0  # -0.0 is 0.0 (SQLite reads it back so)
    numbers[np.isnan(numbers)] = np.nan  # one NaN's bytes for every NULL (and any NaN)
    width = 8 * len(_NUMBER_AT)
    packed = np.ascontiguousarray(numbers.T).view(f"V{width}").ravel().tolist()  # bytes
    texts = []
    for i in _TEXT_AT:
        if None in cols[i]:
            texts.append([b"\xff" if v is None else v.encode("utf-8", "surrogatepass")
                          for v in cols[i]])
        else:
            texts.append(list(map(operator.methodcaller("encode", "utf-8", "surrogatepass"),
                                  cols[i])))
    joined = map(b"\x00".join, zip(*texts))
    data = map(bytes.__add__, map(bytes.__add__, packed, itertools.repeat(b"\x00")), joined)
    out = [d[:24] for d in map(operator.methodcaller("hexdigest"), map(hashlib.sha256, data))]
    for j in mistyped:
        out[j] = ""
    return out


def _row_digests(rows: Sequence[tuple], checksum_format: int) -> list[str]:
    """The checksums of ``rows`` (each starting with the ``_RUN_FIELDS`` values) in a store's
    format: 1, :func:`_row_sha` (one C-level ``map`` per step), or 2."""
    if checksum_format >= 2:
        return _row_digests_v2(rows)
    n = len(_RUN_FIELDS)
    fields = map(operator.itemgetter(slice(0, n)), rows)
    texts = map(functools.partial(str.encode, encoding="utf-8", errors="surrogatepass"),
                map(repr, fields))
    return [d[:24] for d in map(operator.methodcaller("hexdigest"), map(hashlib.sha256, texts))]


def _checks_state(con: sqlite3.Connection) -> tuple[bool, bool]:
    """(the store has a ``checks`` table, the store checksums every run)."""
    have = {n for (n,) in con.execute("SELECT name FROM sqlite_master WHERE type = 'table'")}
    every = con.execute("SELECT value FROM meta WHERE name = 'checksums'").fetchone() is not None
    return "checks" in have, every


def _checksum_format(con: sqlite3.Connection) -> int:
    """The checksum format of the store's schema: 1 for schema 1, else 2."""
    row = con.execute("SELECT value FROM meta WHERE name = 'schema_version'").fetchone()
    try:
        return 1 if int(row[0]) == 1 else CHECKSUM_FORMAT
    except (TypeError, ValueError):  # (no readable version: the store is refused elsewhere)
        return CHECKSUM_FORMAT


def _bad_of(rows: Sequence[tuple], every: bool, checksum_format: int = 1) -> list[str]:
    """The keys of ``rows`` that are damaged. Each row starts with the ``_RUN_FIELDS`` values,
    then its stored checksum (or None) and whether its key is planned (None when not)."""
    n = len(_RUN_FIELDS)
    digests = _row_digests(rows, checksum_format)
    return [row[0] for row, d in zip(rows, digests)
            if row[n + 1] is None or (row[n] is None and every)
            or (row[n] is not None and d != row[n])]


def _bad_rows(con: sqlite3.Connection) -> list[str]:
    """Keys (as stored) of the runs rows that are damaged: values that no longer match their
    checksum, a row whose checksum is missing (in a store that checksums every row), or a key
    that is not in the plan (a damaged key, which would silently drop the run from reads)."""
    has_checks, every = _checks_state(con)
    if not has_checks:
        # a store made before checksums has none; one that checksums every run lost the table
        # (dropped): none of its runs can be verified
        return [k for (k,) in con.execute("SELECT key FROM runs")] if every else []
    cols = ", ".join(f"r.{c}" for c in _RUN_FIELDS)
    return _bad_of(con.execute(f"SELECT {cols}, c.sha, p.key FROM runs r "
                               "LEFT JOIN checks c ON c.key = r.key "
                               "LEFT JOIN plan p ON p.key = r.key").fetchall(), every,
                   _checksum_format(con))


def _utc() -> str:
    return time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())


_CORE_PACKAGES = ("fuzzy", "sim", "control")


def core_fingerprint() -> str:
    """SHA-256 of the source and data files of floats.fuzzy, floats.sim and floats.control
    (what a run's result depends on): recorded with each session, so a resume on changed code
    can be flagged even when the version number did not change."""
    import hashlib

    root = Path(__file__).resolve().parent.parent
    h = hashlib.sha256()
    for pkg in _CORE_PACKAGES:
        for f in sorted((root / pkg).rglob("*")):
            if f.suffix in (".py", ".toml") and f.is_file():
                h.update(str(f.relative_to(root)).encode())
                h.update(b"\0")
                h.update(f.read_bytes())
                h.update(b"\0")
    return h.hexdigest()


def versions() -> dict:
    """Versions of what the results depend on (recorded with the experiment)."""
    import numba
    import scipy

    return {
        "floats": __version__,
        "core_sha256": core_fingerprint(),
        "numpy": np.__version__,
        "scipy": scipy.__version__,
        "numba": numba.__version__,
        "python": platform.python_version(),
        "sqlite": sqlite3.sqlite_version,
    }


def store_path(exp_dir: str | Path) -> Path:
    return Path(exp_dir) / DB_NAME


def has_store(exp_dir: str | Path) -> bool:
    return store_path(exp_dir).is_file()


# ------------------------------------------------------------------------------------------
# Errors, links, the lock file
# ------------------------------------------------------------------------------------------
class StoreError(FloatsError):
    """The store cannot be used as it is (damaged, read-only, disk full): a runtime failure
    (the CLI exits with code 1), not bad input. The message says what to do."""

    exit_code = 1


def _damaged(path: Path, detail: str) -> StoreError:
    return StoreError(
        f"{str(path)!r} is damaged ({detail}); move it away (mv {path} {path}.damaged) and rerun "
        "the same `floats run` to sail the grid again")


def _os_failure(where: str, path: Path, exc: OSError) -> FloatsError:
    """One line for an OSError met while opening or writing the store."""
    import errno

    why = exc.strerror or str(exc)
    if exc.errno == errno.ELOOP:
        return FloatsError(f"{where}: {str(path)!r} is a symbolic link; a store directory is "
                           "floats's own and floats does not follow links in it (remove it)")
    if exc.errno in (errno.EROFS, errno.EACCES, errno.EPERM):
        return StoreError(f"{where}: cannot write in {str(path.parent)!r} ({why}); give an --out "
                          "directory floats may write in")
    if exc.errno in (errno.ENOSPC, errno.EDQUOT):
        return StoreError(f"{where}: no space left for {str(path)!r}; free some space and rerun "
                          "the same command (what is stored is kept)")
    if exc.errno == errno.EISDIR:
        return StoreError(f"{where}: {str(path)!r} is a directory, not floats's file; remove it")
    return StoreError(f"{where}: cannot use {str(path)!r} ({why})")


def _space_left(path: Path) -> int | None:
    try:
        st = os.statvfs(path.parent if not path.is_dir() else path)
    except OSError:
        return None
    return st.f_bavail * st.f_frsize


def _db_failure(path: Path, exc: sqlite3.Error, when: str) -> StoreError:
    """One line for an SQLite error, by its kind."""
    msg = str(exc)
    low = msg.lower()
    left = _space_left(path)
    kept = "nothing was stored yet" if when == "creating" else "every batch already stored is kept"
    if "full" in low or ("i/o error" in low and left is not None and left < 2**20):
        return StoreError(f"disk full while {when} {str(path)!r}; free some space and rerun the "
                          f"same command to resume ({kept})")
    if "i/o error" in low:
        return StoreError(f"I/O error while {when} {str(path)!r} ({msg}: a failing disk or file "
                          f"system); fix it and rerun the same command to resume ({kept})")
    if "readonly" in low or "read-only" in low or "unable to open" in low:
        return StoreError(f"cannot write {str(path)!r} while {when} ({msg}); give an --out "
                          "directory floats may write in")
    if "locked" in low or "busy" in low:
        return StoreError(f"{str(path)!r} is locked by another process ({msg}); wait for it")
    return _damaged(path, msg)


def _refuse_link(path: Path, where: str = "--out") -> None:
    if path.is_symlink():
        raise FloatsError(f"{where}: {str(path)!r} is a symbolic link; a store directory is "
                          "floats's own and floats does not follow links in it (remove it)")


def refuse_links_under(path: Path, where: str = "experiment") -> None:
    """Refuse (one FloatsError line) a symbolic link at ``path`` or anywhere below it (what
    floats writes into inside a store directory, e.g. ``DIR/report``): never followed."""
    _refuse_link(path, where)
    if path.is_dir():
        for root, dirs, files in os.walk(path):
            for name in dirs + files:
                _refuse_link(Path(root) / name, where)


LOCK_NAME = "floats.lock"
_LOCK_RECORD = 96  # bytes: the lock file is rewritten in place, never grown (a full disk)


class _Lock:
    """The writer's exclusive ``flock`` on ``DIR/floats.lock`` (one writer per experiment; the
    OS releases it when the process ends, even by SIGKILL). The file also records the pid and
    how many runs the writer has committed: when the database later holds fewer, its
    write-ahead log lost them (a damaged or deleted WAL), and the run says so."""

    def __init__(self, fd: int | None, recorded_runs: int | None):
        self.fd = fd
        self.recorded_runs = recorded_runs

    def record(self, runs: int) -> None:
        if self.fd is None:
            return
        text = f"pid {os.getpid()} runs {int(runs)}\n".encode().ljust(_LOCK_RECORD)
        try:
            os.pwrite(self.fd, text, 0)
        except OSError:  # best effort (e.g. a full disk): only the WAL-loss note depends on it
            pass

    def close(self) -> None:
        fd, self.fd = self.fd, None
        if fd is not None:
            os.close(fd)  # releases the flock


def _parse_lock(text: str) -> tuple[str, int | None]:
    words = text.split()
    pid = words[1] if len(words) >= 2 and words[0] == "pid" else (words[0] if words else "?")
    runs = None
    if len(words) >= 4 and words[2] == "runs" and words[3].isdigit():
        runs = int(words[3])
    return pid, runs


def _recorded_runs(exp_dir: Path) -> int | None:
    """The runs the last writer recorded as committed, read from the lock file (None when a
    writer is at work now, or nothing is recorded)."""
    try:
        import fcntl
    except ImportError:  # pragma: no cover - not POSIX
        return None
    try:
        fd = os.open(exp_dir / LOCK_NAME, os.O_RDONLY | getattr(os, "O_NOFOLLOW", 0))
    except OSError:
        return None
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
        except OSError:
            return None  # being written: the count may be ahead of this reader's snapshot
        return _parse_lock(os.pread(fd, _LOCK_RECORD, 0).decode("ascii", "replace"))[1]
    finally:
        os.close(fd)


def _acquire_writer_lock(exp_dir: Path) -> _Lock:
    path = exp_dir / LOCK_NAME
    try:
        import fcntl
    except ImportError:  # pragma: no cover - not POSIX: no lock
        return _Lock(None, None)
    flags = os.O_RDWR | os.O_CREAT | getattr(os, "O_NOFOLLOW", 0) | getattr(os, "O_CLOEXEC", 0)
    try:
        fd = os.open(path, flags, 0o644)
    except OSError as exc:
        raise _os_failure("--out", path, exc) from None
    try:
        import stat

        if not stat.S_ISREG(os.fstat(fd).st_mode):
            raise StoreError(f"--out: {str(path)!r} is not a regular file; remove it")
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            who, _ = _parse_lock(os.pread(fd, _LOCK_RECORD, 0).decode("ascii", "replace"))
            raise FloatsError(f"--out: {str(exp_dir)!r} is being written by another floats run "
                              f"(pid {who}); wait for it or stop it first") from None
        _, runs = _parse_lock(os.pread(fd, _LOCK_RECORD, 0).decode("ascii", "replace"))
    except BaseException:
        os.close(fd)
        raise
    lock = _Lock(fd, runs)
    lock.record(runs or 0)
    return lock


# ------------------------------------------------------------------------------------------
# Read side (the contract used by floats.analysis)
# ------------------------------------------------------------------------------------------
def _open_ro(path: Path) -> sqlite3.Connection:
    """A read-only connection. In a directory floats may not write in (a read-only mount),
    SQLite cannot make the WAL index, so the database is opened ``immutable`` there: no writer
    can be at work in such a directory."""
    uri = path.resolve().as_uri()
    try:
        con = sqlite3.connect(f"{uri}?mode=ro", uri=True, timeout=30.0)
        con.execute("SELECT COUNT(*) FROM sqlite_master").fetchone()
        return con
    except sqlite3.OperationalError:
        if os.access(path.parent, os.W_OK):
            raise
    con = sqlite3.connect(f"{uri}?mode=ro&immutable=1", uri=True, timeout=30.0)
    con.execute("SELECT COUNT(*) FROM sqlite_master").fetchone()
    return con


def _meta(con: sqlite3.Connection, path: Path) -> tuple[int, dict]:
    """(schema version, stored spec) of an open store; StoreError when either is damaged."""
    rows = dict(con.execute("SELECT name, value FROM meta WHERE name IN "
                            "('schema_version', 'spec')").fetchall())
    if "spec" not in rows or "schema_version" not in rows:
        missing = "spec" if "spec" not in rows else "schema_version"
        raise _damaged(path, f"meta has no {missing}")
    try:
        version = int(rows["schema_version"])
    except (TypeError, ValueError):
        raise _damaged(path, f"meta.schema_version {rows['schema_version']!r} is not a "
                             "number") from None
    try:
        spec = json.loads(rows["spec"])
    except (TypeError, ValueError):
        raise _damaged(path, "meta.spec is not JSON") from None
    if not isinstance(spec, dict):
        raise _damaged(path, "meta.spec is not a JSON object")
    return version, spec


def _spec_of(stored: dict, path: Path) -> ExperimentSpec:
    """The stored canonical spec rebuilt (files not read); StoreError when it is not a floats
    spec (tampered, or damaged in a way JSON still parses)."""
    try:
        return spec_from_canonical(stored, check_files=False)
    except (FloatsError, KeyError, TypeError, ValueError, AttributeError) as exc:
        detail = " ".join(str(exc).split())[:80] or type(exc).__name__
        raise _damaged(path, f"meta.spec is not a floats spec ({type(exc).__name__}: "
                             f"{detail})") from None


def _check_plan_shape(con: sqlite3.Connection, path: Path, spec: ExperimentSpec) -> None:
    """The cheap check of the plan table against the spec (every reader): as many runs, and
    the same controller labels. ``status --check`` and ``floats run`` compare every run's key
    and position too (:func:`_check_plan_keys`)."""
    n, = con.execute("SELECT COUNT(*) FROM plan").fetchone()
    labels = {lab for (lab,) in con.execute("SELECT DISTINCT label FROM plan")}
    if n != spec.n_runs or labels != {c.label for c in spec.controllers}:
        raise _damaged(path, f"the plan table ({n} runs) does not match the stored spec "
                             f"({spec.n_runs} runs)")


def _check_plan_keys(con: sqlite3.Connection, path: Path, spec: ExperimentSpec) -> int:
    """Every planned run's key, position and label against the spec; the runs checked."""
    stored = {k: (i, lab) for k, i, lab in con.execute("SELECT key, idx, label FROM plan")}
    planned = {p.key: (p.index, p.controller.label) for p in plan_runs(spec)}
    if stored != planned:
        i = next((stored[k][0] for k in stored if stored[k] != planned.get(k)), len(stored))
        raise _damaged(path, f"the plan table does not match the stored spec (run {i})")
    return len(planned)


class _Reader:
    """``with _Reader(dir) as con``: a read-only connection whose every SQLite error (a damaged
    or foreign file, a dropped table) becomes one StoreError line."""

    def __init__(self, exp_dir: str | Path):
        self.exp_dir = exp_dir
        self.path = store_path(exp_dir)
        self.con: sqlite3.Connection | None = None

    def __enter__(self) -> sqlite3.Connection:
        path = self.path
        for f in _db_files(path):  # the store directory is floats's own: links are refused
            _refuse_link(f, "experiment")
        if not path.is_file():
            raise FloatsError(f"experiment: no floats experiment in {str(self.exp_dir)!r} "
                              f"(no {DB_NAME}; run `floats run ... --out {self.exp_dir}` first)")
        try:
            self.con = _open_ro(path)
            tables = {n for (n,) in self.con.execute(
                "SELECT name FROM sqlite_master WHERE type = 'table'")}
        except sqlite3.DatabaseError as exc:
            self.__exit__(None, None, None)
            raise StoreError(f"experiment: {str(path)!r} is not a floats store ({exc}); move it "
                             "away (or choose another directory) and rerun") from None
        if not tables:
            self.__exit__(None, None, None)
            raise StoreError(f"experiment: {str(path)!r} was left half-created by an interrupted "
                             f"run (no tables); rerun `floats run ... --out {self.exp_dir}` to "
                             "start it fresh")
        return self.con

    def __exit__(self, et, ev, tb):
        con, self.con = self.con, None
        if con is not None:
            con.close()
        if et is not None and issubclass(et, sqlite3.DatabaseError):
            raise _db_failure(self.path, ev, "reading") from None
        return False


def read_spec(exp_dir: str | Path) -> dict:
    """The experiment's canonical spec (a plain dict; see ``ExperimentSpec.canonical``).
    StoreError when it is not a floats spec or does not match the stored plan."""
    r = _Reader(exp_dir)
    with r as con:
        stored = _meta(con, r.path)[1]
        _check_plan_shape(con, r.path, _spec_of(stored, r.path))
        return stored


# What read_runs selects, in one query: the runs row as its checksum covers it
# (``_RUN_FIELDS``), the stored checksum, whether the key is planned, then the plan's columns.
_PLAN_FIELDS = ("controller", "fou", "type_reduction", "course", "wind", "replicate", "label",
                "system")
_READ_SQL = ("SELECT " + ", ".join(f"r.{c}" for c in _RUN_FIELDS) + ", {sha}, "
             "p.key IS NOT NULL OR NULL, "  # 1 or None (not the key: one str fewer per row)
             + ", ".join(f"p.{c}" for c in _PLAN_FIELDS) + " FROM runs r {join}"
             "LEFT JOIN plan p ON p.key = r.key ORDER BY p.idx")
# where each of RUN_COLUMNS is in a row of _READ_SQL
_READ_AT = {name: (_RUN_FIELDS.index(name) if name in _RUN_FIELDS
                   else len(_RUN_FIELDS) + 2 + _PLAN_FIELDS.index(name)) for name in RUN_COLUMNS}


def _columns(rows: Sequence[tuple]) -> dict[str, np.ndarray]:
    """The RUN_COLUMNS arrays of the rows of ``_READ_SQL`` (one transposition, one numpy
    conversion per column; None becomes NaN, 0, False or "")."""
    cols = list(zip(*rows)) if rows else [()] * (len(_RUN_FIELDS) + 2 + len(_PLAN_FIELDS))
    out: dict[str, np.ndarray] = {}
    for name, kind in RUN_COLUMNS.items():
        vals = cols[_READ_AT[name]]
        if kind == "f8":  # numpy makes None NaN
            out[name] = np.array(vals, dtype=np.float64)
        elif kind == "i8":
            out[name] = np.array([0 if v is None else v for v in vals] if None in vals
                                 else vals, dtype=np.int64)
        elif kind == "bool":
            out[name] = np.array(list(map(bool, vals)), dtype=bool)
        else:
            out[name] = _str_column(vals)
    return out


def _str_column(vals: Sequence) -> np.ndarray:
    """A str array of ``vals`` (None becomes ""); a column of few distinct values (a course,
    a wind, a label per run) is converted once per value, then indexed."""
    uniq = list(dict.fromkeys(vals))
    if 8 * len(uniq) > len(vals):
        return np.array(["" if v is None else str(v) for v in vals], dtype=str)
    at = dict(zip(uniq, range(len(uniq))))
    codes = np.fromiter(map(at.__getitem__, vals), np.int64, len(vals))
    return np.array(["" if v is None else str(v) for v in uniq], dtype=str)[codes]


# Columns read_runs derives from the stored spec (by controller label), after RUN_COLUMNS.
VARIANT_COLUMNS = ("design", "gain", "de", "readings", "fou_spec")


def _variant_columns(spec: ExperimentSpec | None, labels: np.ndarray) -> dict[str, np.ndarray]:
    """design, gain, de, readings and fou_spec (``10`` or ``de=10,e=20``) of every run, from the
    spec's controller entries matched by label (defaults for labels the spec does not know)."""
    by_label = {c.label: c for c in spec.controllers} if spec is not None else {}
    uniq, inv = np.unique(labels, return_inverse=True) if labels.size else (labels, labels)
    cols = {name: [] for name in VARIANT_COLUMNS}
    for label in uniq:
        c = by_label.get(str(label))
        if c is None:
            vals = ("tuned", 1.0, "error", "exact", "")
        else:
            design = c.design if c.kind in ("t1", "it2", "gt2") and c.system is None else ""
            vals = (design, float(c.gain), c.de, c.readings, fou_text(c.fou))
        for name, v in zip(VARIANT_COLUMNS, vals):
            cols[name].append(v)
    out = {}
    for name in VARIANT_COLUMNS:
        arr = np.array(cols[name], dtype=np.float64 if name == "gain" else str)
        out[name] = arr[inv] if labels.size else arr
    return out


def read_runs(exp_dir: str | Path) -> dict[str, np.ndarray]:
    """Every stored run (done or failed), one array per column, in study order (controller,
    course, wind, replicate as the spec lists them). Float metrics of a failed run (and the
    finish time of a DNF) are NaN; ``fou`` is 0.0 for controllers without one (the largest size
    of a per-input FOU). The columns ``design``, ``gain``, ``de``, ``readings`` and
    ``fou_spec`` (the FOU as text) follow the stored ones. The database's structure and every
    run's checksum are checked first: a damaged store raises StoreError rather than return
    values read from damaged pages."""
    return _read_runs(exp_dir)[0]


def _read_runs(exp_dir: str | Path) -> tuple[dict[str, np.ndarray], int]:
    """:func:`read_runs`, and the number of planned runs. One connection, one parse of the
    spec, one query: the rows that are checked against their checksums are the rows that
    are returned (they are not selected a second time)."""
    r = _Reader(exp_dir)
    with r as con:
        _check_db(con, r.path, "quick")  # never hand out values read from a damaged file
        stored = _meta(con, r.path)[1]
        spec = _spec_of(stored, r.path)
        _check_plan_shape(con, r.path, spec)
        has_checks, every = _checks_state(con)
        if has_checks:
            sql = _READ_SQL.format(sha="c.sha", join="LEFT JOIN checks c ON c.key = r.key ")
        else:
            sql = _READ_SQL.format(sha="NULL", join="")
        # the join looks every run up in checks and plan by key: with SQLite's default 2 MB
        # page cache it re-reads pages (0.24 s of CPU for the paper grid's 39,690 runs,
        # 0.14 s with the cache; only the pages read are held)
        con.execute("PRAGMA cache_size = -131072")
        rows = con.execute(sql).fetchall()
        planned = len(_RUN_FIELDS) + 1  # where a row says whether its key is planned
        if has_checks:
            bad = _bad_of(rows, every, _checksum_format(con))
        elif every:  # a store that checksums every run lost the table: none can be verified
            bad = [row[0] for row in rows]
        else:  # a store made before checksums: its unplanned rows are not read (as before)
            bad, rows = [], [row for row in rows if row[planned] is not None]
        if bad:
            raise _damaged(r.path, f"{len(bad)} stored runs no longer match their checksum or "
                                   "plan; `floats run` on it sails them again")
    try:
        out = _columns(rows)
    except (TypeError, ValueError) as exc:
        raise _damaged(r.path, f"a value of the runs table is not of its type: {exc}") from None
    out.update(_variant_columns(spec, out["label"]))
    return out, spec.n_runs


def read_trace(exp_dir: str | Path, key: str) -> dict[str, np.ndarray] | None:
    """The kept trace of run ``key`` (dict of 1-D arrays per control step), or None when the
    run kept no trace (or is not in the store). StoreError when the stored trace is damaged."""
    r = _Reader(exp_dir)
    with r as con:
        row = con.execute("SELECT npz FROM traces WHERE key = ?", (str(key),)).fetchone()
    if row is None:
        return None
    try:
        return decode_trace(row[0])
    except Exception as exc:  # noqa: BLE001 - any decoding failure is damage
        raise _damaged(r.path, f"the trace of run {key} does not decode: "
                               f"{type(exc).__name__}") from None


def _trace_intact(blob: bytes) -> bool:
    """Whether every member of a stored trace inflates to its recorded size and CRC-32 and
    is an .npy array: what decoding it would find damaged, at a tenth of the time (no array
    headers parsed, no arrays built; 0.4 s instead of 4 s for the 882 traces of the paper
    grid, measured under load). Raises on a blob that is not a zip archive at all."""
    import zipfile

    with zipfile.ZipFile(io.BytesIO(blob)) as z:
        infos = z.infolist()
    if not infos:
        return False
    for i in infos:
        head = blob[i.header_offset:i.header_offset + 30]
        if len(head) != 30 or head[:4] != b"PK\x03\x04":
            return False
        flags = struct.unpack("<H", head[6:8])[0]
        n, e = struct.unpack("<HH", head[26:30])
        enc = "utf-8" if i.flag_bits & 0x800 else "cp437"
        if ((flags | i.flag_bits) & 0x61  # encrypted or patched: not what floats writes
                or blob[i.header_offset + 30:i.header_offset + 30 + n]
                != i.orig_filename.encode(enc)):
            return False
        start = i.header_offset + 30 + n + e
        data = blob[start:start + i.compress_size]
        if i.compress_type == zipfile.ZIP_DEFLATED:
            raw = zlib.decompress(data, -15)
        elif i.compress_type == zipfile.ZIP_STORED:
            raw = data
        else:
            return False
        if (len(raw) != i.file_size or zlib.crc32(raw) != i.CRC
                or not raw.startswith(b"\x93NUMPY")):
            return False
    return True


def _bad_traces(con: sqlite3.Connection) -> list[str]:
    """Keys of the stored traces that do not decode (damaged pages inside a blob)."""
    bad = []
    for key, blob in con.execute("SELECT key, npz FROM traces"):
        try:
            if _trace_intact(blob):
                continue
        except Exception:  # noqa: BLE001 - decoded below, which says
            pass
        try:
            decode_trace(blob)  # (what the quick look does not know is decoded in full)
        except Exception:  # noqa: BLE001 - any decoding failure is damage
            bad.append(key)
    return bad


def count_missing(exp_dir: str | Path) -> int | None:
    """Runs of the stored plan not yet stored (None when there is no readable store): a cheap
    look before a run decides whether to start its worker pool early."""
    try:
        with _Reader(exp_dir) as con:
            return int(con.execute("SELECT (SELECT COUNT(*) FROM plan) - "
                                   "(SELECT COUNT(*) FROM runs)").fetchone()[0])
    except (FloatsError, sqlite3.Error):
        return None


CHECKS = ("none", "quick", "full")


def _check_db(con: sqlite3.Connection, path: Path, check: str) -> None:
    if check == "none":
        return
    pragma = "integrity_check" if check == "full" else "quick_check"
    rows = [r[0] for r in con.execute(f"PRAGMA {pragma}(5)").fetchall()]
    if rows != ["ok"]:
        detail = " ".join(str(rows[0]).replace("*** in database main ***", "").split())
        raise _damaged(path, f"{pragma}: {detail[:100]}")


def status(exp_dir: str | Path, *, check: str = "none") -> dict:
    """Counts of the experiment's runs: ``total``, ``done``, ``failed``, ``missing``, ``traces``,
    the same per controller label under ``by_controller``, and ``first_error`` (the first line
    of the first failed run's error, or None).

    ``check="quick"`` first runs SQLite's ``quick_check`` and decodes every trace (``traces``
    then counts the readable ones and ``bad_traces`` the others) and compares the runs stored
    with those the last writer recorded in ``floats.lock`` (``lost_runs``: runs a damaged or
    deleted write-ahead log lost); ``"full"`` runs the slower ``integrity_check`` instead. A
    damaged database raises StoreError."""
    if check not in CHECKS:
        raise FloatsError(f"check: must be one of {' | '.join(CHECKS)}, not {check!r}")
    r = _Reader(exp_dir)
    with r as con:
        _check_db(con, r.path, check)
        _, spec = _meta(con, r.path)
        built = _spec_of(spec, r.path)
        _check_plan_shape(con, r.path, built)
        planned = _check_plan_keys(con, r.path, built) if check == "full" else 0
        rows = con.execute(
            "SELECT p.label, COUNT(*), SUM(r.status = 'done'), SUM(r.status = 'failed') "
            "FROM plan p LEFT JOIN runs r ON r.key = p.key GROUP BY p.label "
            "ORDER BY MIN(p.idx)").fetchall()
        traces = con.execute("SELECT COUNT(*) FROM traces").fetchone()[0]
        bad = _bad_traces(con) if check != "none" else []
        bad_rows = _bad_rows(con) if check != "none" else []
        n_stored = con.execute("SELECT COUNT(*) FROM runs").fetchone()[0]
        err = con.execute("SELECT r.error FROM runs r JOIN plan p ON p.key = r.key "
                          "WHERE r.status = 'failed' ORDER BY p.idx LIMIT 1").fetchone()
    by = {}
    for label, n, done, failed in rows:
        done, failed = int(done or 0), int(failed or 0)
        by[label] = {"total": n, "done": done, "failed": failed, "missing": n - done - failed}
    total = sum(v["total"] for v in by.values())
    done = sum(v["done"] for v in by.values())
    failed = sum(v["failed"] for v in by.values())
    recorded = _recorded_runs(Path(exp_dir)) if check != "none" else None
    return {
        "experiment": spec.get("name"),
        "total": total, "done": done, "failed": failed, "missing": total - done - failed,
        "traces": int(traces) - len(bad), "bad_traces": len(bad), "bad_runs": len(bad_rows),
        "lost_runs": max(0, (recorded or 0) - int(n_stored)), "by_controller": by,
        "first_error": (str(err[0] or "")).split("\n", 1)[0] if err else None,
        # what was checked (and passed: a failed check raises StoreError, or is counted above)
        "checked": {"check": check, "sqlite": {"quick": "quick_check", "full":
                                                "integrity_check"}.get(check),
                    "run_checksums": int(n_stored) if check != "none" else 0,
                    "traces_decoded": int(traces) if check != "none" else 0,
                    "plan_runs_against_spec": planned},
    }


# ------------------------------------------------------------------------------------------
# Write side (the single writer)
# ------------------------------------------------------------------------------------------
def _first_difference(a: dict, b: dict) -> str:
    for k in sorted(set(a) | set(b)):
        if a.get(k) != b.get(k):
            return k
    return "?"


_CREATING = ".floats.sqlite.creating"


def _remove(path: Path) -> None:
    try:
        path.unlink()
    except FileNotFoundError:
        pass


def _db_files(path: Path) -> list[Path]:
    return [path, path.with_name(path.name + "-wal"), path.with_name(path.name + "-shm"),
            path.with_name(path.name + "-journal")]


def _tables(path: Path) -> set[str] | None:
    """The tables of the database at ``path`` (None when there is no file). A file SQLite
    cannot read raises StoreError (damaged)."""
    if not path.exists():
        return None
    try:
        con = sqlite3.connect(str(path), timeout=30.0)
        try:
            return {n for (n,) in con.execute(
                "SELECT name FROM sqlite_master WHERE type = 'table'")}
        finally:
            con.close()
    except sqlite3.DatabaseError as exc:
        raise _db_failure(path, exc, "opening") from None


def _insert_plan(con: sqlite3.Connection, plans: Sequence[RunPlan]) -> None:
    cols: dict[int, tuple] = {}  # the controller's columns, once per controller

    def ctrl(c) -> tuple:
        t = cols.get(id(c))
        if t is None:
            t = cols[id(c)] = (c.label, c.kind, fou_number(c.fou), c.type_reduction, c.system)
        return t

    con.executemany(  # new runs inserted; existing ones get their new position
        "INSERT INTO plan VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?) "
        "ON CONFLICT(key) DO UPDATE SET idx = excluded.idx",
        [(p.key, p.index, *ctrl(p.controller), p.course_name, p.wind_name, p.replicate)
         for p in plans])


def _fsync(path: Path, directory: bool = False) -> None:
    try:
        fd = os.open(path, os.O_RDONLY | (getattr(os, "O_DIRECTORY", 0) if directory else 0))
    except OSError:  # pragma: no cover - best effort
        return
    try:
        os.fsync(fd)
    except OSError:  # pragma: no cover - best effort
        pass
    finally:
        os.close(fd)


def _create_store(exp_dir: Path, spec: ExperimentSpec, plans: Sequence[RunPlan]) -> None:
    """Write a complete new store next to its final name and rename it into place, so that
    ``DIR/floats.sqlite`` exists only whole: a kill or a full disk at any moment of the
    creation leaves at most a temporary file, which the next run removes."""
    path = store_path(exp_dir)
    tmp = exp_dir / f"{_CREATING}-{os.getpid()}"
    for f in _db_files(tmp):
        _remove(f)
    canon = canonical_json(spec.canonical())
    try:
        con = sqlite3.connect(str(tmp), timeout=30.0, isolation_level=None)
        try:
            con.execute("PRAGMA synchronous=FULL")
            con.execute("BEGIN IMMEDIATE")
            for stmt in _SCHEMA.strip().split(";"):
                if stmt.strip():
                    con.execute(stmt)
            con.executemany("INSERT INTO meta VALUES (?, ?)", [
                ("schema_version", str(SCHEMA_VERSION)), ("created_utc", _utc()),
                ("checksums", "every run"),
                ("versions", json.dumps(versions(), sort_keys=True)), ("spec", canon)])
            con.execute("INSERT INTO specs (added_utc, mode, spec) VALUES (?, ?, ?)",
                        (_utc(), "create", canon))
            _insert_plan(con, plans)
            con.execute("COMMIT")
            con.execute("PRAGMA journal_mode=WAL")  # recorded in the file's header
        finally:
            con.close()
        _fsync(tmp)
        os.replace(tmp, path)
        _fsync(exp_dir, directory=True)
    except sqlite3.Error as exc:
        for f in _db_files(tmp):
            _remove(f)
        raise _db_failure(path, exc, "creating") from None
    except OSError as exc:
        for f in _db_files(tmp):
            _remove(f)
        raise _os_failure("--out", path, exc) from None
    except BaseException:
        for f in _db_files(tmp):
            _remove(f)
        raise


class Store:
    """The writer's handle on an experiment directory. Open with :meth:`open`."""

    def __init__(self, con: sqlite3.Connection, exp_dir: Path, spec: ExperimentSpec):
        self.con = con
        self.exp_dir = exp_dir
        self.spec = spec
        self.session_id: int | None = None
        self._plans: list[RunPlan] | None = None
        self._lock: _Lock | None = None
        self._runs = 0
        self._failed = 0  # failed runs stored (write_batch replaces them; none: nothing to look up)
        self._checksum_format: int | None = None  # the store's own (read on the first write)
        self.warnings: list[str] = []
        self.notes: list[str] = []

    @property
    def path(self) -> Path:
        return store_path(self.exp_dir)

    @property
    def plans(self) -> list[RunPlan]:
        """Every run of the grid (computed once)."""
        if self._plans is None:
            self._plans = plan_runs(self.spec)
        return self._plans

    # -- opening ---------------------------------------------------------------------------
    @classmethod
    def open(cls, exp_dir: str | Path, spec: ExperimentSpec | None, *, add: bool = False,
             check: str = "full") -> Store:
        """Open (or create) the store in ``exp_dir`` for ``spec``.

        New directory: created with ``spec``. Existing store: ``spec`` must describe the same
        grid (name, description and batch size may differ), else FloatsError, store untouched;
        with ``add=True`` the grid becomes the union (:func:`merge_specs`). ``spec=None``
        resumes the stored spec.

        Create-or-resume is decided under the writer lock. A store left half-created by an
        older floats (a file with no tables) is started fresh, with a note in ``notes``.
        ``check="full"`` runs SQLite's ``integrity_check`` (``"quick"``: ``quick_check``),
        verifies each run's checksum and decodes every trace (a run whose values or trace are
        damaged is removed, so it is sailed again), and checks the stored plan against the
        spec. A damaged store raises StoreError; nothing is written then."""
        exp_dir = Path(exp_dir)
        path = store_path(exp_dir)
        if exp_dir.exists() and not exp_dir.is_dir():
            raise FloatsError(f"--out: {str(exp_dir)!r} exists and is not a directory")
        if spec is None and not path.is_file():
            raise FloatsError(f"--out: no floats experiment in {str(exp_dir)!r} to resume; "
                              "give a CONFIG.toml or --preset")
        try:
            exp_dir.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise _os_failure("--out", exp_dir / DB_NAME, exc) from None
        lock = _acquire_writer_lock(exp_dir)
        con = None
        try:
            for f in _db_files(path):
                _refuse_link(f)
            for stale in exp_dir.glob(f"{_CREATING}-*"):  # a creation killed midway
                _remove(stale)
            notes: list[str] = []
            tables = _tables(path)
            if tables is not None and not tables:
                if spec is None:
                    raise FloatsError(
                        f"--out: {str(path)!r} was left half-created by an interrupted run; "
                        "give the CONFIG.toml or --preset to start it fresh")
                for f in _db_files(path):
                    _remove(f)
                notes.append(f"{path} was left half-created by an interrupted run (no tables); "
                             "starting it fresh")
                tables = None
            created = tables is None
            effective, mode = spec, None
            plans = None
            if created:
                plans = plan_runs(spec)
                _create_store(exp_dir, spec, plans)
                lock.recorded_runs = 0
            try:
                con = sqlite3.connect(str(path), timeout=30.0, isolation_level=None)
                con.execute("PRAGMA journal_mode=WAL")
                con.execute("PRAGMA synchronous=FULL")
                con.execute("PRAGMA foreign_keys=ON")
                _check_db(con, path, check)
                version, stored = _meta(con, path)
            except sqlite3.DatabaseError as exc:
                raise _db_failure(path, exc, "opening") from None
            if version not in SCHEMA_VERSIONS:
                raise FloatsError(
                    f"--out: {str(exp_dir)!r} has store schema {version}, this floats writes "
                    f"schemas {' and '.join(map(str, SCHEMA_VERSIONS))}; use the floats that "
                    "made it or a new --out")
            if not created:
                _spec_of(stored, path)  # a tampered spec is damage, not "a different grid"
                if spec is None:
                    try:
                        effective = spec_from_canonical(stored)
                    except FloatsError:
                        raise  # e.g. a system file changed since: the user's to fix
                    except (KeyError, TypeError, ValueError) as exc:
                        raise _damaged(path, f"meta.spec is not a floats spec ({exc!r})"
                                       ) from None
                else:
                    new = json.loads(canonical_json(spec.canonical()))
                    if grid_identity(new) != grid_identity(stored):
                        if not add:
                            field = _first_difference(grid_identity(new), grid_identity(stored))
                            raise FloatsError(
                                f"--out: {str(exp_dir)!r} holds a different experiment "
                                f"({stored.get('name')!r}; '{field}' differs); rerun with its "
                                "own config, extend it with --add, or choose another --out")
                        effective, mode = merge_specs(spec_from_canonical(stored), spec), "add"
            store = cls(con, exp_dir, effective)
            store._lock = lock
            store._plans = plans
            store.notes = notes
            try:
                if not created:
                    con.execute("CREATE TABLE IF NOT EXISTS checks (key TEXT PRIMARY KEY, "
                                "sha TEXT NOT NULL)")  # a store made before checksums
                    store.warnings = store._code_warnings()
                    store._heal(check, strict=mode is None)
                if mode is not None:
                    store._write_spec(effective, mode)
            except sqlite3.DatabaseError as exc:
                raise _db_failure(path, exc, "opening") from None
            store._runs = store._count_runs()
            store._failed = int(con.execute(
                "SELECT COUNT(*) FROM runs WHERE status = 'failed'").fetchone()[0])
            lock.record(store._runs)
        except BaseException:
            if con is not None:
                con.close()
            lock.close()
            raise
        return store

    def _count_runs(self) -> int:
        return int(self.con.execute("SELECT COUNT(*) FROM runs").fetchone()[0])

    def _heal(self, check: str, strict: bool = True) -> None:
        """Notes (and repairs) for what a crash or damage did to the stored runs."""
        n = self._count_runs()
        lost = (self._lock.recorded_runs or 0) - n if self._lock is not None else 0
        if lost > 0:
            self.notes.append(
                f"{lost} runs recorded as stored are missing from {self.path} (its write-ahead "
                "log was damaged or deleted); they will be sailed again")
        if check == "none":
            return
        bad = _bad_traces(self.con)
        if bad:
            self._delete_runs(bad)
            self.notes.append(f"{len(bad)} stored traces of {self.path} do not decode (damaged "
                              "pages); their runs will be sailed again")
        bad = _bad_rows(self.con)
        if bad:
            self._delete_runs(bad)
            self.notes.append(f"{len(bad)} stored runs of {self.path} no longer match their "
                              "checksum or plan (damaged pages); they will be sailed again")
        self._check_plan(strict)

    def _delete_runs(self, keys: Sequence[str]) -> None:
        con = self.con
        con.execute("BEGIN IMMEDIATE")
        try:
            con.executemany("DELETE FROM traces WHERE key = ?", [(k,) for k in keys])
            con.executemany("DELETE FROM runs WHERE key = ?", [(k,) for k in keys])
            con.executemany("DELETE FROM checks WHERE key = ?", [(k,) for k in keys])
            con.execute("COMMIT")
        except BaseException:
            self._rollback()
            raise

    def _check_plan(self, strict: bool) -> None:
        """The stored plan must be the one the spec implies (a damaged spec or plan row would
        otherwise file results under the wrong run). ``strict=False`` (--add: the grid grows)
        only asks that every stored run is in the new plan, under the same label."""
        stored = {k: (i, lab) for k, i, lab in self.con.execute(
            "SELECT key, idx, label FROM plan")}
        planned = {p.key: (p.index, p.controller.label) for p in self.plans}
        for k, (i, lab) in stored.items():
            want = planned.get(k)
            if want is None or want[1] != lab or (strict and want[0] != i):
                raise _damaged(self.path, f"the plan table does not match the stored spec "
                                          f"(run {i})")
        if strict and len(stored) != len(planned):
            raise _damaged(self.path, "the plan table misses runs of the stored spec")

    def _rollback(self) -> None:
        try:
            if self.con.in_transaction:
                self.con.execute("ROLLBACK")
        except sqlite3.Error:  # SQLite may have rolled back already (e.g. a full disk)
            pass

    def _write_spec(self, spec: ExperimentSpec, mode: str) -> None:
        canon = canonical_json(spec.canonical())
        plans = self.plans
        con = self.con
        con.execute("BEGIN IMMEDIATE")
        try:
            con.execute("INSERT OR REPLACE INTO meta VALUES ('spec', ?)", (canon,))
            con.execute("INSERT INTO specs (added_utc, mode, spec) VALUES (?, ?, ?)",
                        (_utc(), mode, canon))
            old = {k for (k,) in con.execute("SELECT key FROM plan")}
            new_keys = {p.key for p in plans}
            if not old <= new_keys:  # pragma: no cover - merge_specs keeps every old run
                raise FloatsError("--add: the extended grid lost runs of the experiment")
            _insert_plan(con, plans)
            con.execute("COMMIT")
        except BaseException:
            self._rollback()
            raise

    def _code_warnings(self) -> list[str]:
        """A warning when the stored runs were sailed by other code or library versions."""
        rows = self.con.execute("SELECT versions FROM sessions WHERE runs_written > 0 "
                                "OR ended_utc IS NULL").fetchall()
        if not rows:
            return []
        now = versions()
        seen = []
        for (v,) in rows:
            try:
                d = json.loads(v) if v else None
            except ValueError:
                d = None
            if isinstance(d, dict):
                seen.append(d)
        out = []
        for field in ("core_sha256", "floats", "numpy", "numba"):
            old = {v.get(field) for v in seen}
            if old and old != {now[field]}:
                what = "the simulator/controller/engine code" if field == "core_sha256" else field
                out.append(f"{what} changed since runs in this store were sailed; the new runs may "
                           "not be comparable (use a new --out to keep one code version)")
        return out

    # -- state -----------------------------------------------------------------------------
    def stored_keys(self, status: str | None = None) -> set[str]:
        if status is None:
            return {k for (k,) in self.con.execute("SELECT key FROM runs")}
        return {k for (k,) in self.con.execute("SELECT key FROM runs WHERE status = ?",
                                               (status,))}

    def todo(self, *, retry_failed: bool = False) -> list[RunPlan]:
        """The runs still to sail, in study order (failed ones too with ``retry_failed``)."""
        have = self.stored_keys("done") if retry_failed else self.stored_keys()
        return [p for p in self.plans if p.key not in have]

    # -- sessions --------------------------------------------------------------------------
    def begin_session(self, executor: str, workers: int, batch_size: int) -> int:
        try:
            cur = self.con.execute(
                "INSERT INTO sessions (started_utc, executor, workers, batch_size, versions) "
                "VALUES (?, ?, ?, ?, ?)",
                (_utc(), executor, int(workers), int(batch_size), json.dumps(versions())))
        except sqlite3.DatabaseError as exc:
            raise _db_failure(self.path, exc, "writing") from None
        self.session_id = int(cur.lastrowid)
        return self.session_id

    def end_session(self, runs_written: int, interrupted: bool) -> None:
        """Record the session's end (best effort: a full disk must not hide the real error)."""
        if self.session_id is None:
            return
        try:
            self.con.execute(
                "UPDATE sessions SET ended_utc = ?, runs_written = ?, interrupted = ? "
                "WHERE id = ?",
                (_utc(), int(runs_written), int(bool(interrupted)), self.session_id))
        except sqlite3.DatabaseError:
            pass

    # -- writing ---------------------------------------------------------------------------
    def write_batch(self, rows: Iterable[dict], traces: dict[str, bytes] | None = None,
                    *, batch_id: int | None = None) -> int:
        """Write the rows of one finished batch (and their traces) in one transaction.

        A row is a dict with ``key``, ``status`` ('done' | 'failed'), the metrics, ``wall_time_s``
        and ``error``. A failed row already stored is replaced (``--retry-failed``); a run
        already stored as done is an error (a run is stored exactly once). A full disk or a
        damaged file raises StoreError (the batch is not stored; the store stays whole)."""
        rows = list(rows)
        now = _utc()
        con = self.con
        try:
            con.execute("BEGIN IMMEDIATE")
            keys = [r["key"] for r in rows]
            replaced = 0
            if self._failed and keys:  # a failed run sailed again replaces its row
                con.executemany("DELETE FROM traces WHERE key = ? AND key IN "
                                "(SELECT key FROM runs WHERE status = 'failed')",
                                [(k,) for k in keys])
                replaced = con.execute(
                    f"SELECT COUNT(*) FROM runs WHERE status = 'failed' AND key IN "
                    f"({','.join('?' * len(keys))})", keys).fetchone()[0]
                con.executemany("DELETE FROM runs WHERE key = ? AND status = 'failed'",
                                [(k,) for k in keys])
            values = [
                (r["key"], r["status"],
                 *(_num(r.get(m)) for m in ("rmse_deg",)),
                 None if r.get("finished") is None else int(bool(r["finished"])),
                 *(_num(r.get(m)) for m in METRIC_FLOATS[1:]),
                 None if r.get("n_steps") is None else int(r["n_steps"]),
                 _num(r.get("wall_time_s")), batch_id, self.session_id, now, r.get("error"))
                for r in rows]
            con.executemany(
                f"INSERT INTO runs ({', '.join(_RUN_FIELDS)}) "
                f"VALUES ({', '.join('?' * len(_RUN_FIELDS))})", values)
            if self._checksum_format is None:
                self._checksum_format = _checksum_format(con)
            con.executemany("INSERT OR REPLACE INTO checks VALUES (?, ?)",
                            zip((v[0] for v in values),
                                _row_digests(values, self._checksum_format)))
            if traces:
                con.executemany("INSERT INTO traces VALUES (?, ?)",
                                [(k, sqlite3.Binary(v)) for k, v in traces.items()])
            con.execute("COMMIT")
        except sqlite3.IntegrityError:
            self._rollback()
            raise
        except sqlite3.DatabaseError as exc:
            self._rollback()
            raise _db_failure(self.path, exc, "writing") from None
        except BaseException:
            self._rollback()
            raise
        self._runs += len(rows) - int(replaced)
        self._failed += sum(r["status"] == "failed" for r in rows) - int(replaced)
        if self._lock is not None:
            self._lock.record(self._runs)
        return len(rows)

    def close(self) -> None:
        try:
            self.con.execute("PRAGMA wal_checkpoint(TRUNCATE)")
        except sqlite3.DatabaseError:  # best effort (a full disk, a damaged file)
            pass
        try:
            self.con.close()
        finally:
            lock, self._lock = self._lock, None
            if lock is not None:
                lock.close()  # releases the flock

    def __enter__(self) -> Store:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _num(value) -> float | None:
    if value is None:
        return None
    v = float(value)
    return None if v != v else v
