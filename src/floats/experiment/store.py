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

import io
import json
import os
import platform
import sqlite3
import time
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

__all__ = [
    "DB_NAME",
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
]

DB_NAME = "floats.sqlite"
SCHEMA_VERSION = 1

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
"""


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


def encode_trace(trace: dict) -> bytes:
    """A trace (dict of 1-D arrays) as ``numpy.savez_compressed`` bytes."""
    buf = io.BytesIO()
    np.savez_compressed(buf, **{k: np.asarray(v) for k, v in trace.items()})
    return buf.getvalue()


def decode_trace(blob: bytes) -> dict[str, np.ndarray]:
    with np.load(io.BytesIO(blob), allow_pickle=False) as z:
        return {k: z[k] for k in z.files}


# ------------------------------------------------------------------------------------------
# Read side (the contract used by floats.analysis)
# ------------------------------------------------------------------------------------------
def _connect_ro(exp_dir: str | Path) -> sqlite3.Connection:
    path = store_path(exp_dir)
    if not path.is_file():
        raise FloatsError(f"experiment: no floats experiment in {str(exp_dir)!r} "
                          f"(no {DB_NAME}; run `floats run ... --out {exp_dir}` first)")
    try:
        con = sqlite3.connect(f"{path.resolve().as_uri()}?mode=ro", uri=True, timeout=30.0)
        con.execute("SELECT value FROM meta WHERE name = 'schema_version'").fetchone()
    except sqlite3.DatabaseError as exc:
        raise FloatsError(f"experiment: {str(path)!r} is not a floats store ({exc})") from None
    return con


def read_spec(exp_dir: str | Path) -> dict:
    """The experiment's canonical spec (a plain dict; see ``ExperimentSpec.canonical``)."""
    con = _connect_ro(exp_dir)
    try:
        row = con.execute("SELECT value FROM meta WHERE name = 'spec'").fetchone()
    finally:
        con.close()
    if row is None:
        raise FloatsError(f"experiment: {str(exp_dir)!r} has no spec (damaged store)")
    return json.loads(row[0])


_READ_SQL = """
SELECT p.key, p.controller, p.fou, p.type_reduction, p.course, p.wind, p.replicate, r.status,
       r.rmse_deg, r.finished, r.finish_time_s, r.distance_m, r.mean_cross_track_m,
       r.rudder_effort_deg, r.n_steps, r.wall_time_s, p.label, p.system, r.error
FROM runs r JOIN plan p ON p.key = r.key
ORDER BY p.idx
"""


def _columns(rows: Sequence[tuple]) -> dict[str, np.ndarray]:
    out: dict[str, np.ndarray] = {}
    for j, (name, kind) in enumerate(RUN_COLUMNS.items()):
        vals = [row[j] for row in rows]
        if kind == "f8":
            out[name] = np.array([np.nan if v is None else v for v in vals], dtype=np.float64)
        elif kind == "i8":
            out[name] = np.array([0 if v is None else v for v in vals], dtype=np.int64)
        elif kind == "bool":
            out[name] = np.array([bool(v) for v in vals], dtype=bool)
        else:
            out[name] = np.array(["" if v is None else str(v) for v in vals], dtype=str)
    return out


def fou_number(fou) -> float:
    """The number stored in the plan's ``fou`` column: the size, or for a per-input FOU the
    largest of its sizes (the whole per-input FOU is in the ``fou_spec`` column of read_runs)."""
    return max(v for _, v in fou) if isinstance(fou, tuple) else float(fou)


# Columns read_runs derives from the stored spec (by controller label), after RUN_COLUMNS.
VARIANT_COLUMNS = ("design", "gain", "de", "readings", "fou_spec")


def _variant_columns(exp_dir, labels: np.ndarray) -> dict[str, np.ndarray]:
    """design, gain, de, readings and fou_spec (``10`` or ``de=10,e=20``) of every run, from the
    spec's controller entries matched by label (defaults for labels the spec does not know)."""
    from floats.control.episode import fou_text
    from floats.experiment.spec import spec_from_canonical

    by_label = {}
    try:
        spec = spec_from_canonical(read_spec(exp_dir), check_files=False)
        by_label = {c.label: c for c in spec.controllers}
    except (FloatsError, KeyError, TypeError, ValueError):
        pass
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
    ``fou_spec`` (the FOU as text) follow the stored ones."""
    con = _connect_ro(exp_dir)
    try:
        rows = con.execute(_READ_SQL).fetchall()
    finally:
        con.close()
    out = _columns(rows)
    out.update(_variant_columns(exp_dir, out["label"]))
    return out


def read_trace(exp_dir: str | Path, key: str) -> dict[str, np.ndarray] | None:
    """The kept trace of run ``key`` (dict of 1-D arrays per control step), or None when the
    run kept no trace (or is not in the store)."""
    con = _connect_ro(exp_dir)
    try:
        row = con.execute("SELECT npz FROM traces WHERE key = ?", (str(key),)).fetchone()
    finally:
        con.close()
    return None if row is None else decode_trace(row[0])


def status(exp_dir: str | Path) -> dict:
    """Counts of the experiment's runs: ``total``, ``done``, ``failed``, ``missing``, ``traces``,
    the same per controller label under ``by_controller``, and ``first_error`` (the first line
    of the first failed run's error, or None)."""
    con = _connect_ro(exp_dir)
    try:
        name = con.execute("SELECT value FROM meta WHERE name = 'spec'").fetchone()
        rows = con.execute(
            "SELECT p.label, COUNT(*), SUM(r.status = 'done'), SUM(r.status = 'failed') "
            "FROM plan p LEFT JOIN runs r ON r.key = p.key GROUP BY p.label "
            "ORDER BY MIN(p.idx)").fetchall()
        traces = con.execute("SELECT COUNT(*) FROM traces").fetchone()[0]
        err = con.execute("SELECT r.error FROM runs r JOIN plan p ON p.key = r.key "
                          "WHERE r.status = 'failed' ORDER BY p.idx LIMIT 1").fetchone()
    finally:
        con.close()
    by = {}
    for label, n, done, failed in rows:
        done, failed = int(done or 0), int(failed or 0)
        by[label] = {"total": n, "done": done, "failed": failed, "missing": n - done - failed}
    total = sum(v["total"] for v in by.values())
    done = sum(v["done"] for v in by.values())
    failed = sum(v["failed"] for v in by.values())
    return {
        "experiment": json.loads(name[0]).get("name") if name else None,
        "total": total, "done": done, "failed": failed, "missing": total - done - failed,
        "traces": int(traces), "by_controller": by,
        "first_error": (err[0] or "").split("\n", 1)[0] if err else None,
    }


# ------------------------------------------------------------------------------------------
# Write side (the single writer)
# ------------------------------------------------------------------------------------------
def _check_schema(exp_dir: Path) -> None:
    con = _connect_ro(exp_dir)
    try:
        row = con.execute("SELECT value FROM meta WHERE name = 'schema_version'").fetchone()
    finally:
        con.close()
    found = int(row[0]) if row else None
    if found != SCHEMA_VERSION:
        raise FloatsError(f"--out: {str(exp_dir)!r} has store schema {found}, this floats writes "
                          f"schema {SCHEMA_VERSION}; use the floats that made it or a new --out")


LOCK_NAME = "floats.lock"


def _acquire_writer_lock(exp_dir: Path):
    """Hold an exclusive ``flock`` on ``DIR/floats.lock`` while writing (one writer per
    experiment). The OS releases it when the process ends, even by SIGKILL."""
    try:
        import fcntl
    except ImportError:  # pragma: no cover - not POSIX: no lock
        return None
    fh = open(exp_dir / LOCK_NAME, "a+")  # kept open while the store is open
    try:
        fcntl.flock(fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        fh.seek(0)
        who = fh.read().strip() or "?"
        fh.close()
        raise FloatsError(f"--out: {str(exp_dir)!r} is being written by another floats run "
                          f"(pid {who}); wait for it or stop it first") from None
    fh.seek(0)
    fh.truncate()
    fh.write(str(os.getpid()))
    fh.flush()
    return fh


def _first_difference(a: dict, b: dict) -> str:
    for k in sorted(set(a) | set(b)):
        if a.get(k) != b.get(k):
            return k
    return "?"


class Store:
    """The writer's handle on an experiment directory. Open with :meth:`open`."""

    def __init__(self, con: sqlite3.Connection, exp_dir: Path, spec: ExperimentSpec):
        self.con = con
        self.exp_dir = exp_dir
        self.spec = spec
        self.session_id: int | None = None
        self._plans: list[RunPlan] | None = None
        self.warnings: list[str] = []

    @property
    def plans(self) -> list[RunPlan]:
        """Every run of the grid (computed once)."""
        if self._plans is None:
            self._plans = plan_runs(self.spec)
        return self._plans

    # -- opening ---------------------------------------------------------------------------
    @classmethod
    def open(cls, exp_dir: str | Path, spec: ExperimentSpec | None, *, add: bool = False
             ) -> Store:
        """Open (or create) the store in ``exp_dir`` for ``spec``.

        New directory: created with ``spec``. Existing store: ``spec`` must describe the same
        grid (name, description and batch size may differ), else FloatsError, store untouched;
        with ``add=True`` the grid becomes the union (:func:`merge_specs`). ``spec=None``
        resumes the stored spec."""
        exp_dir = Path(exp_dir)
        path = store_path(exp_dir)
        exists = path.is_file()
        if not exists and spec is None:
            raise FloatsError(f"--out: no floats experiment in {str(exp_dir)!r} to resume; "
                              "give a CONFIG.toml or --preset")
        if exists:
            stored = read_spec(exp_dir)  # read-only first: refuse before opening for writing
            _check_schema(exp_dir)
            if spec is None:
                effective, mode = spec_from_canonical(stored), None
            else:
                new = json.loads(canonical_json(spec.canonical()))
                if grid_identity(new) == grid_identity(stored):
                    effective, mode = spec, None
                elif not add:
                    field = _first_difference(grid_identity(new), grid_identity(stored))
                    raise FloatsError(
                        f"--out: {str(exp_dir)!r} holds a different experiment "
                        f"({stored.get('name')!r}; '{field}' differs); rerun with its own config,"
                        " extend it with --add, or choose another --out")
                else:
                    effective, mode = merge_specs(spec_from_canonical(stored), spec), "add"
        else:
            if exp_dir.exists() and not exp_dir.is_dir():
                raise FloatsError(f"--out: {str(exp_dir)!r} exists and is not a directory")
            effective, mode = spec, "create"
        exp_dir.mkdir(parents=True, exist_ok=True)
        lock = _acquire_writer_lock(exp_dir)
        con = sqlite3.connect(str(path), timeout=30.0, isolation_level=None)
        con.execute("PRAGMA journal_mode=WAL")
        con.execute("PRAGMA synchronous=FULL")
        con.execute("PRAGMA foreign_keys=ON")
        store = cls(con, exp_dir, effective)
        store._lock = lock
        if exists:
            store.warnings = store._code_warnings()
        try:
            if mode is not None:
                store._write_spec(effective, mode)
        except BaseException:
            store.close()
            raise
        return store

    def _write_spec(self, spec: ExperimentSpec, mode: str) -> None:
        canon = canonical_json(spec.canonical())
        plans = self.plans
        con = self.con
        con.execute("BEGIN IMMEDIATE")
        try:
            for stmt in _SCHEMA.strip().split(";"):
                if stmt.strip():
                    con.execute(stmt)
            if mode == "create":
                con.execute("INSERT OR REPLACE INTO meta VALUES ('schema_version', ?)",
                            (str(SCHEMA_VERSION),))
                con.execute("INSERT OR REPLACE INTO meta VALUES ('created_utc', ?)", (_utc(),))
                con.execute("INSERT OR REPLACE INTO meta VALUES ('versions', ?)",
                            (json.dumps(versions(), sort_keys=True),))
            con.execute("INSERT OR REPLACE INTO meta VALUES ('spec', ?)", (canon,))
            con.execute("INSERT INTO specs (added_utc, mode, spec) VALUES (?, ?, ?)",
                        (_utc(), mode, canon))
            old = {k for (k,) in con.execute("SELECT key FROM plan")}
            new_keys = {p.key for p in plans}
            if not old <= new_keys:  # pragma: no cover - merge_specs keeps every old run
                raise FloatsError("--add: the extended grid lost runs of the experiment")
            con.executemany(  # new runs inserted; existing ones get their new position
                "INSERT INTO plan VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?) "
                "ON CONFLICT(key) DO UPDATE SET idx = excluded.idx",
                [(p.key, p.index, p.controller.label, p.controller.kind,
                  fou_number(p.controller.fou), p.controller.type_reduction,
                  p.controller.system, p.course_name, p.wind_name, p.replicate)
                 for p in plans])
            con.execute("COMMIT")
        except BaseException:
            con.execute("ROLLBACK")
            raise

    def _code_warnings(self) -> list[str]:
        """A warning when the stored runs were sailed by other code or library versions."""
        rows = self.con.execute("SELECT versions FROM sessions WHERE runs_written > 0 "
                                "OR ended_utc IS NULL").fetchall()
        if not rows:
            return []
        now = versions()
        seen = [json.loads(v) for (v,) in rows if v]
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
        cur = self.con.execute(
            "INSERT INTO sessions (started_utc, executor, workers, batch_size, versions) "
            "VALUES (?, ?, ?, ?, ?)",
            (_utc(), executor, int(workers), int(batch_size), json.dumps(versions())))
        self.session_id = int(cur.lastrowid)
        return self.session_id

    def end_session(self, runs_written: int, interrupted: bool) -> None:
        if self.session_id is None:
            return
        self.con.execute(
            "UPDATE sessions SET ended_utc = ?, runs_written = ?, interrupted = ? WHERE id = ?",
            (_utc(), int(runs_written), int(bool(interrupted)), self.session_id))

    # -- writing ---------------------------------------------------------------------------
    def write_batch(self, rows: Iterable[dict], traces: dict[str, bytes] | None = None,
                    *, batch_id: int | None = None) -> int:
        """Write the rows of one finished batch (and their traces) in one transaction.

        A row is a dict with ``key``, ``status`` ('done' | 'failed'), the metrics, ``wall_time_s``
        and ``error``. A failed row already stored is replaced (``--retry-failed``); a run
        already stored as done is an error (a run is stored exactly once)."""
        rows = list(rows)
        now = _utc()
        con = self.con
        con.execute("BEGIN IMMEDIATE")
        try:
            keys = [r["key"] for r in rows]
            con.executemany("DELETE FROM traces WHERE key = ? AND key IN "
                            "(SELECT key FROM runs WHERE status = 'failed')",
                            [(k,) for k in keys])
            con.executemany("DELETE FROM runs WHERE key = ? AND status = 'failed'",
                            [(k,) for k in keys])
            con.executemany(
                "INSERT INTO runs VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
                [(r["key"], r["status"],
                  *(_num(r.get(m)) for m in ("rmse_deg",)),
                  None if r.get("finished") is None else int(bool(r["finished"])),
                  *(_num(r.get(m)) for m in METRIC_FLOATS[1:]),
                  None if r.get("n_steps") is None else int(r["n_steps"]),
                  _num(r.get("wall_time_s")), batch_id, self.session_id, now, r.get("error"))
                 for r in rows])
            if traces:
                con.executemany("INSERT INTO traces VALUES (?, ?)",
                                [(k, sqlite3.Binary(v)) for k, v in traces.items()])
            con.execute("COMMIT")
        except BaseException:
            con.execute("ROLLBACK")
            raise
        return len(rows)

    def close(self) -> None:
        try:
            self.con.execute("PRAGMA wal_checkpoint(TRUNCATE)")
        except sqlite3.DatabaseError:  # pragma: no cover - best effort
            pass
        self.con.close()
        lock, self._lock = getattr(self, "_lock", None), None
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
