"""What two reports of the same store share: the report cache.

A report is a pure function of the store's contents, the report's options and the code that
writes it. Three caches, all under ``REPORT_DIR/.floats-cache/``, use that:

- **the whole report** (:func:`load_report` / :func:`save_report`): keyed by
  :func:`report_key` (a SHA-256 of the store's contents, :func:`store_fingerprint`; the options;
  the code, :func:`code_fingerprint`), with the size and modification time of every file the
  report wrote. A report of an unchanged store whose files are all as they were written returns
  the stored :class:`~floats.analysis.page.Report` without reading the runs, importing
  scipy or matplotlib, or starting a process;
- **each figure** (:class:`CachedFigurePool`): keyed by what it is drawn from (its function,
  its pickled arguments: the numbers, traces and output path it draws; SVG or not; the code).
  A figure whose file exists as it was drawn from the same inputs is not drawn again; the
  pool's worker processes start only when a figure must be drawn;
- **each analysis** (:func:`analyse`): keyed by the runs' arrays, the analysis options and the
  course definitions, so a variant whose runs did not change is not analysed again (the rank
  tests and scipy's import are most of the statistics' time).

The keys cover the inputs, never timestamps alone: a changed run, a changed option, another
floats or library version, an edited or deleted report file each make the affected part be
computed and written again. ``FLOATS_REPORT_CACHE=0`` turns every cache off. The cache holds
pickles made by this floats; it is trusted like the report directory it lives in.
"""

from __future__ import annotations

import contextlib
import contextvars
import hashlib
import io
import json
import marshal
import os
import pickle
import sys
import threading
import types
from collections.abc import Mapping
from concurrent.futures import Future
from pathlib import Path

import numpy as np

from floats.analysis.figures import FigureFile, FigurePool, FigureTask

__all__ = ["CACHE_DIR", "CachedFigurePool", "analyse", "code_fingerprint", "enabled",
           "load_report", "report_key", "save_report", "store_fingerprint", "use"]

CACHE_DIR = ".floats-cache"
_MAX_ANALYSES = 16  # analysis pickles kept (the newest)

# the report directory whose cache :func:`analyse` uses (set by :func:`use`)
_ROOT: contextvars.ContextVar[Path | None] = contextvars.ContextVar("floats_report_cache",
                                                                   default=None)


def enabled() -> bool:
    """False when ``FLOATS_REPORT_CACHE`` is ``0`` / ``no`` / ``off``."""
    return os.environ.get("FLOATS_REPORT_CACHE", "1").strip().lower() not in ("0", "no", "off",
                                                                              "false")


_CODE_FP: str | None = None


def code_fingerprint() -> str:
    """SHA-256 of every source and data file of the floats package, its version and those of
    Python, numpy, scipy and matplotlib: what a report's bytes depend on besides the data."""
    global _CODE_FP
    if _CODE_FP is None:
        from importlib import metadata

        import floats

        h = hashlib.sha256()
        root = Path(floats.__file__).resolve().parent
        for f in sorted(root.rglob("*")):
            if f.suffix in (".py", ".toml", ".json", ".csv") and f.is_file():
                h.update(f.relative_to(root).as_posix().encode())
                h.update(b"\0")
                h.update(f.read_bytes())
        libs = []
        for lib in ("numpy", "scipy", "matplotlib"):
            try:
                libs.append(f"{lib}={metadata.version(lib)}")
            except metadata.PackageNotFoundError:  # pragma: no cover - all are dependencies
                libs.append(f"{lib}=?")
        h.update(f"{floats.__version__};{sys.version};{';'.join(libs)}".encode())
        _CODE_FP = h.hexdigest()
    return _CODE_FP


def store_fingerprint(exp_dir) -> str:
    """SHA-256 of an experiment store's contents: the stored spec; every stored run's key and
    checksum (the SHA the store writes with each row, of all its values) and, so that a value
    changed behind the store's back counts too, the sums of every column of the runs; the
    plan's size; the kept traces' keys and sizes (a trace is written once, with its run's row).
    A few aggregate queries, no Python loop over the runs (a store without checksums: every
    value as SQLite quotes it). Raises what the store's reader raises (no store, a damaged
    file)."""
    from floats.experiment import store

    h = hashlib.sha256()
    with store._Reader(exp_dir) as con:
        def one(sql: str) -> None:
            h.update(repr(con.execute(sql).fetchone()).encode())
            h.update(b"\0")

        one("SELECT value FROM meta WHERE name = 'spec'")
        cols = [r[1] for r in con.execute("PRAGMA table_info(runs)")]
        sums = ", ".join(f"total(length({c})), total(typeof({c}) = 'null')" if c in (
            "key", "status", "finished_utc", "error") else f"total({c})" for c in cols)
        one(f"SELECT count(*), {sums}, max(finished_utc), group_concat(DISTINCT status) "
            "FROM runs")
        have = {n for (n,) in con.execute("SELECT name FROM sqlite_master WHERE type='table'")}
        if "checks" in have and con.execute("SELECT value FROM meta WHERE name = "
                                            "'checksums'").fetchone() is not None:
            one("SELECT count(*), group_concat(key || ':' || sha, char(10)) FROM checks")
        else:
            expr = " || ',' || ".join(f"quote({c})" for c in cols)
            one(f"SELECT count(*), group_concat(x, char(10)) FROM (SELECT {expr} AS x "
                "FROM runs ORDER BY key)")
        one("SELECT count(*), total(idx), total(replicate), total(fou), "
            "group_concat(DISTINCT label) FROM plan")
        one("SELECT count(*), group_concat(x, char(10)) FROM (SELECT key || ':' || "
            "length(npz) AS x FROM traces ORDER BY key)")
    return h.hexdigest()


def report_key(exp_dir, options: Mapping) -> str | None:
    """The key of the report of ``exp_dir`` with ``options`` (the report's keyword arguments
    that change its files), or None when the store cannot be read (the report then says why)
    or caching is off."""
    if not enabled():
        return None
    try:
        fp = store_fingerprint(exp_dir)
    except Exception:  # noqa: BLE001 - the report itself names what is wrong with the store
        return None
    opts = json.dumps({k: options[k] for k in sorted(options)}, sort_keys=True, default=repr)
    return hashlib.sha256(f"{fp}\0{opts}\0{code_fingerprint()}".encode()).hexdigest()


class StoreWatch:
    """Whether anything was committed to a store since this was made: SQLite's
    ``PRAGMA data_version`` on one read-only connection kept open, which changes when any other
    connection (of any process) commits. The report takes it before its key and asks after
    reading the runs: unchanged, the key is the runs' (computing the key a second time to
    check was 0.09 CPU-s of the first report's main process for the paper grid); else the key
    is computed again. A store it cannot open is never "unchanged"."""

    def __init__(self, exp_dir):
        from floats.experiment import store

        self._con = None
        path = store.store_path(exp_dir)
        if any(os.path.islink(f) for f in store._db_files(path)):
            return  # (the store's files are never opened through a link: the read says so)
        try:
            self._con = store._open_ro(path)
            self._con.execute("SELECT count(*) FROM meta").fetchone()
            self._mark = self._con.execute("PRAGMA data_version").fetchone()[0]
        except Exception:  # noqa: BLE001 - the report itself says what is wrong
            self.close()

    def unchanged(self) -> bool:
        if self._con is None:
            return False
        try:
            return self._con.execute("PRAGMA data_version").fetchone()[0] == self._mark
        except Exception:  # noqa: BLE001 - then it may have changed
            return False

    def close(self) -> None:
        con, self._con = self._con, None
        if con is not None:
            con.close()


def saved_report_exists(out_dir) -> bool:
    """Whether ``out_dir`` holds a saved report that :func:`load_report` could return (caching
    on and its record there): when not, the report is written whatever its key, so its figure
    processes can start before the key is computed."""
    return enabled() and (Path(out_dir) / CACHE_DIR / "report.json").is_file()


# ---- file states ------------------------------------------------------------------------


def _sha(path) -> str | None:
    try:
        return hashlib.sha256(Path(path).read_bytes()).hexdigest()
    except OSError:
        return None


def _stat(path: Path) -> list[int] | None:
    try:
        st = path.stat()
    except OSError:
        return None
    return [st.st_size, st.st_mtime_ns]


def _tree(root: Path) -> dict[str, list[int]]:
    """``{relative path: [size, mtime_ns]}`` of every file under ``root`` but the cache."""
    out = {}
    for dirpath, dirnames, filenames in os.walk(root):
        if Path(dirpath) == root and CACHE_DIR in dirnames:
            dirnames.remove(CACHE_DIR)
        for name in filenames:
            p = Path(dirpath) / name
            s = _stat(p)
            if s is not None:
                out[p.relative_to(root).as_posix()] = s
    return out


def _write_atomic(path: Path, data: bytes) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_bytes(data)
    os.replace(tmp, path)


# ---- pickling the report (its tables may format with lambdas) ----------------------------


def _make_function(code: bytes, module: str, name: str):
    mod = sys.modules.get(module)
    if mod is None:
        import importlib

        mod = importlib.import_module(module)
    return types.FunctionType(marshal.loads(code), mod.__dict__, name)


class _Pickler(pickle.Pickler):
    """Pickles a function that pickle cannot find by name (a lambda formatting a table column)
    by its code, when it has no closure (the cache key includes Python's version)."""

    def reducer_override(self, obj):
        if isinstance(obj, types.FunctionType) and "<" in obj.__qualname__:
            if obj.__closure__:
                raise pickle.PicklingError(f"cannot cache {obj.__qualname__}: a closure")
            return _make_function, (marshal.dumps(obj.__code__), obj.__module__, obj.__name__)
        return NotImplemented


def _dumps(obj) -> bytes:
    buf = io.BytesIO()
    _Pickler(buf, protocol=pickle.HIGHEST_PROTOCOL).dump(obj)
    return buf.getvalue()


# ---- the whole report -------------------------------------------------------------------


def cached_figures(out_dir) -> int:
    """The figures of the report recorded in ``out_dir``'s cache (0: none)."""
    try:
        meta = json.loads((Path(out_dir) / CACHE_DIR / "report.json").read_text("utf-8"))
        return int(meta.get("figures", 0))
    except Exception:  # noqa: BLE001
        return 0


def load_report(out_dir, key: str | None):
    """The cached :class:`~floats.analysis.page.Report` of ``out_dir`` if it was written
    under ``key`` and every file of the report is as it was written (none missing, changed
    or added), else None."""
    if key is None:
        return None
    out = Path(out_dir)
    cache = out / CACHE_DIR
    try:
        meta = json.loads((cache / "report.json").read_text(encoding="utf-8"))
        if meta.get("key") != key or meta.get("files") != _tree(out):
            return None
        report = pickle.loads((cache / "report.pickle").read_bytes())
        return _rebase(report, Path(meta.get("root", str(out))), out)
    except Exception:  # noqa: BLE001 - no cache, or an unreadable one: write the report
        return None


def _rebase(report, old: Path, new: Path):
    """``report`` with its paths under ``old`` (the directory as it was named when it was
    written, e.g. relative to another working directory) moved under ``new``."""
    import dataclasses

    if old == new:
        return report

    def move(p):
        if p is None:
            return None
        try:
            return new / Path(p).relative_to(old)
        except ValueError:
            return p

    figs = tuple(dataclasses.replace(f, png=move(f.png), svg=move(f.svg))
                 for f in report.figures)
    return dataclasses.replace(report, index=move(report.index),
                               table_files=tuple(move(p) for p in report.table_files),
                               figures=figs)


def save_report(out_dir, key: str | None, report, figures: int = 0) -> bool:
    """Remember ``report`` (just written into ``out_dir``, with ``figures`` figures on all its
    pages) under ``key``. Best effort: False when it cannot be pickled or written (the report
    itself is complete either way)."""
    if key is None:
        return False
    out = Path(out_dir)
    cache = out / CACHE_DIR
    try:
        data = _dumps(report)
        (cache / "report.json").unlink(missing_ok=True)  # no stale key while it is replaced
        _write_atomic(cache / "report.pickle", data)
        meta = {"key": key, "files": _tree(out), "figures": int(figures), "root": str(out)}
        _write_atomic(cache / "report.json", json.dumps(meta, sort_keys=True).encode())
        return True
    except Exception:  # noqa: BLE001 - caching is an optimisation only
        return False


# ---- figures ----------------------------------------------------------------------------


def _digest(obj, h) -> None:
    """Feed ``obj`` to ``h`` by value, the same for equal values however they were made (a
    pickle is not: it records which objects are shared and how an array lies in memory)."""
    import dataclasses

    if obj is None or isinstance(obj, bool | int | float | complex | str | bytes):
        h.update(f"{type(obj).__name__}:{obj!r};".encode())
    elif isinstance(obj, np.ndarray | np.generic):
        a = np.asarray(obj)
        h.update(f"nd:{a.dtype.str}:{a.shape};".encode())
        if a.dtype.hasobject:
            _digest(a.tolist(), h)
        else:
            h.update(np.ascontiguousarray(a).tobytes())
    elif isinstance(obj, Path):
        h.update(f"path:{obj.as_posix()};".encode())
    elif isinstance(obj, Mapping):
        h.update(f"map:{len(obj)}:".encode())
        for k in sorted(obj, key=repr):
            _digest(k, h)
            _digest(obj[k], h)
    elif isinstance(obj, list | tuple | set | frozenset):
        items = sorted(obj, key=repr) if isinstance(obj, set | frozenset) else obj
        h.update(f"{type(obj).__name__}:{len(items)}:".encode())
        for x in items:
            _digest(x, h)
    elif dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        h.update(f"dc:{type(obj).__module__}.{type(obj).__qualname__}:".encode())
        for f in dataclasses.fields(obj):
            h.update(f.name.encode())
            _digest(getattr(obj, f.name), h)
    elif isinstance(obj, types.FunctionType | type):
        h.update(f"fn:{obj.__module__}.{obj.__qualname__};".encode())
    else:
        h.update(f"obj:{type(obj).__module__}.{type(obj).__qualname__}:".encode())
        h.update(_dumps(obj))  # e.g. an exception; raises when it does not pickle


def figure_key(task: FigureTask, svg: bool) -> str | None:
    """What a figure is drawn from: its function, its arguments (by value), the format, the
    code; None when an argument cannot be hashed (such a figure is always drawn)."""
    h = hashlib.sha256()
    try:
        _digest((task.func, task.name, task.args, dict(task.kwargs), bool(svg)), h)
    except Exception:  # noqa: BLE001 - not cacheable
        return None
    h.update(code_fingerprint().encode())
    return h.hexdigest()


def _file_paths(f: FigureFile) -> list[Path]:
    return [Path(f.png)] + ([Path(f.svg)] if f.svg is not None else [])


def _current(entry: dict) -> bool:
    try:
        paths = [entry["png"]] + ([entry["svg"]] if entry.get("svg") else [])
        shas = entry.get("sha") or []
        return len(paths) == len(shas) and all(_sha(p) == s for p, s in zip(paths, shas))
    except (KeyError, TypeError):
        return False


class CachedFigurePool(FigurePool):
    """A :class:`~floats.analysis.figures.FigurePool` that skips a figure whose files exist as
    they were drawn, from the same inputs, by an earlier report under ``root`` (the record is
    ``root/.floats-cache/figures.json``, with the SHA-256 of each file). Its worker processes
    start with the first figure that must be drawn (at once, as before, when nothing is
    recorded yet)."""

    def __init__(self, root, workers: int | None = None, *, svg: bool = False):
        super().__init__(workers, svg=svg)
        self.root = Path(root)
        self._file = self.root / CACHE_DIR / "figures.json"
        self._lock = threading.Lock()
        self._entries: dict[str, dict] = {}
        if enabled():
            try:
                data = json.loads(self._file.read_text(encoding="utf-8"))
                self._entries = dict(data.get("figures", {}))
            except Exception:  # noqa: BLE001 - none yet, or unreadable: draw everything
                self._entries = {}
        self._lazy = bool(self._entries)
        self.hits = 0
        self.drawn = 0
        self._pngs: set[str] = set()  # every figure file this pool drew or found current

    def start(self) -> CachedFigurePool:
        if not self._lazy:
            super().start()
        return self

    def _hit(self, key: str) -> FigureFile | None:
        """The recorded figure if its files hold what was drawn (by content: a file written
        again with the same bytes, by a report with other options, is current)."""
        e = self._entries.get(key)
        if not isinstance(e, dict) or not _current(e):
            return None
        f = FigureFile(e["name"], e["title"], e["caption"], Path(e["png"]),
                       Path(e["svg"]) if e.get("svg") else None)
        if f.svg is None:  # as _save does: an SVG left by an earlier --svg report goes
            Path(f.png).with_suffix(".svg").unlink(missing_ok=True)
        return f

    def _record(self, key: str | None, fut: Future) -> None:
        if fut.cancelled() or fut.exception() is not None:
            return
        f = fut.result()
        if not isinstance(f, FigureFile):
            return
        entry = {"name": f.name, "title": f.title, "caption": f.caption, "png": str(f.png),
                 "svg": str(f.svg) if f.svg is not None else None,
                 "sha": [_sha(p) for p in _file_paths(f)]}
        with self._lock:
            self._pngs.add(str(f.png))
            if key is not None:
                self._entries[key] = entry

    def submit(self, task: FigureTask):
        key = figure_key(task, self.svg) if enabled() else None
        if key is not None:
            with self._lock:
                hit = self._hit(key)
            if hit is not None:
                self.hits += 1
                self._pngs.add(str(hit.png))
                fut: Future = Future()
                fut.set_result(hit)
                return fut
        if self._lazy:
            self._lazy = False
            super().start()
        self.drawn += 1
        fut = super().submit(task)
        fut.add_done_callback(lambda f, k=key: self._record(k, f))
        return fut

    @property
    def n_figures(self) -> int:
        """Figures on disk that this pool drew or found current (a figure drawn for an early
        FOU the analysis did not choose is removed, and not counted)."""
        with self._lock:
            return sum(1 for p in self._pngs if Path(p).is_file())

    def close(self, cancel: bool = False) -> None:
        super().close(cancel)
        if not enabled():
            return
        with self._lock:  # only what is still on disk as recorded
            keep = {k: e for k, e in self._entries.items()
                    if isinstance(e, dict) and _current(e)}
        if not keep and not self._file.exists():  # nothing drawn, nothing recorded: no file
            return  # (a report that failed first creates no report directory)
        try:
            _write_atomic(self._file, json.dumps({"figures": keep}, sort_keys=True).encode())
        except OSError:  # best effort
            pass


# ---- analyses ---------------------------------------------------------------------------


@contextlib.contextmanager
def use(root):
    """Within this block, :func:`analyse` keeps its results under ``root/.floats-cache``."""
    token = _ROOT.set(Path(root) if enabled() else None)
    try:
        yield
    finally:
        _ROOT.reset(token)


def _runs_key(runs: Mapping, config, course_defs) -> str:
    h = hashlib.sha256()
    for name in sorted(runs):
        a = np.ascontiguousarray(np.asarray(runs[name]))
        h.update(f"{name}:{a.dtype.str}:{a.shape}".encode())
        h.update(a.tobytes() if a.dtype != object else repr(a.tolist()).encode())
    h.update(repr(config).encode())
    h.update(json.dumps(course_defs or {}, sort_keys=True, default=repr).encode())
    h.update(code_fingerprint().encode())
    return h.hexdigest()


def analyse(runs, config=None, *, course_defs=None, early=None):
    """:func:`floats.analysis.cells.analyse`, from the cache of the report directory set by
    :func:`use` when the same runs were analysed the same way before (``early`` is then
    called with the full analysis, whose chosen FOU is the one it would have been given)."""
    from floats.analysis.cells import AnalysisConfig
    from floats.analysis.cells import analyse as _analyse

    root = _ROOT.get()
    if root is None:
        return _analyse(runs, config, course_defs=course_defs, early=early)
    config = config or AnalysisConfig()
    key = _runs_key(runs, config, course_defs)
    path = root / CACHE_DIR / "analysis" / f"{key}.pickle"
    try:
        a = pickle.loads(path.read_bytes())
    except Exception:  # noqa: BLE001 - not cached (or unreadable): analyse
        a = None
    if a is not None:
        with contextlib.suppress(OSError):
            os.utime(path)  # recently used: kept when old ones are pruned
        if early is not None:
            early(a)
        return a
    a = _analyse(runs, config, course_defs=course_defs, early=early)
    try:
        _write_atomic(path, _dumps(a))
        old = sorted(path.parent.glob("*.pickle"), key=lambda p: p.stat().st_mtime_ns)
        for p in old[:-_MAX_ANALYSES]:
            p.unlink(missing_ok=True)
    except Exception:  # noqa: BLE001 - best effort
        pass
    return a


# ---- a resume with nothing to sail ------------------------------------------------------


def report_options(*, fou=None, alpha=0.0005, test="ranksum", dnf="worst", figures=True,
                   svg=False) -> dict:
    """The options a report's files depend on (what :func:`report_key` is given)."""
    return {"fou": fou, "alpha": alpha, "test": test, "dnf": dnf, "figures": figures,
            "svg": svg}


def all_stored(exp_dir, spec) -> int | None:
    """The number of runs when the store in ``exp_dir`` is of ``spec``'s grid and holds every
    one of its runs (done or failed), else None (no store, another grid, runs missing). Two
    small queries: no plan is built, nothing is checked or written."""
    from floats.experiment import store
    from floats.experiment.seeding import canonical_json
    from floats.experiment.spec import grid_identity

    try:
        if store.count_missing(exp_dir) != 0:
            return None
        stored = store.read_spec(exp_dir)
        new = json.loads(canonical_json(spec.canonical()))
        if grid_identity(new) != grid_identity(stored):
            return None
        with store._Reader(exp_dir) as con:
            return int(con.execute("SELECT COUNT(*) FROM runs").fetchone()[0])
    except Exception:  # noqa: BLE001 - the run then opens the store and says what is wrong
        return None


def expected_figures(spec: Mapping) -> int:
    """How many figures the report of a (complete) experiment with canonical ``spec`` draws:
    per full variant page the membership functions, RMSE against FOU and the RMSE difference
    per course, RMSE per wind at the chosen FOU, a course plot per course when traces are
    kept; on the overview of several variants a heatmap per course with turns and per
    (design, de, readings) swept over two or more gains, and the weaving trajectory figure.
    For the line a report prints before it starts (the report counts its own)."""
    from floats.analysis.cells import course_has_turns

    ctl = [c for c in spec.get("controllers") or () if c.get("kind") in ("t1", "it2")]
    variants: dict[tuple, set] = {}
    for c in ctl:
        design = (c.get("design") or "tuned") if c.get("system") is None else "tuned"
        v = (design, float(c.get("gain", 1.0)), c.get("de", "error"),
             c.get("readings", "exact"))
        fou = c.get("fou", 0.0)
        big = (max(fou.values()) if isinstance(fou, Mapping) else float(fou or 0.0)) > 0
        variants.setdefault(v, set()).add(c.get("kind") == "it2" and big)
    courses = list(spec.get("courses") or ())
    defs = dict(spec.get("course_defs") or {})
    turns = [c for c in courses if course_has_turns(c, defs.get(c))]
    traces = spec.get("keep_trace", "first") != "none"
    swept = len({v[1] for v in variants}) > 1
    full = [v for v in variants if v[1] == 1.0] if swept else list(variants)
    n = 0
    for v in full:
        n += 1 + 2 * len(courses) + (1 if True in variants[v] else 0)
        n += len(courses) if traces else 0
    if len(variants) > 1:
        groups: dict[tuple, int] = {}
        for v in variants:
            groups[(v[0], v[2], v[3])] = groups.get((v[0], v[2], v[3]), 0) + 1
        n += sum(len(turns) for k in groups.values() if k >= 2)
        if traces and "single-25" in courses and any(
                v[0] == "weaving" and v[1] == 1.0 and v[2] == "error" for v in variants):
            n += 1
    return n
