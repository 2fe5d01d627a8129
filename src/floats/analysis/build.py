"""From an experiment directory to its report: reads the store, picks the page kind.

Contract: :func:`build_report` reads the runs and spec of ``DIR`` (through
``floats.experiment.store``), writes the classic report (:mod:`floats.analysis.report`) for an
experiment with one variant or the variants' overview (:mod:`floats.analysis.variants`) for
several, and prunes files an earlier report left (:func:`prune_report`); :class:`TrackReader`
reads stored traces lazily; :func:`reproduce` runs the ``paper`` preset (resumable) and builds
its report. The only module of ``floats.analysis`` that chooses between the two page kinds,
so that they do not import each other.
"""

from __future__ import annotations

import html
import os
import re
from collections.abc import Callable
from pathlib import Path

from floats.analysis.cells import TEST_NAMES, Analysis, AnalysisConfig, analyse, arm_label  # noqa: F401,E501
from floats.analysis.page import Report
from floats.analysis.report import write_report
from floats.errors import FloatsError

__all__ = ["build_report", "REPORT_SUFFIXES", "prune_report", "TrackReader", "reproduce"]


def build_report(exp_dir, *, fou: float | None = None, alpha: float = 0.0005,
                 test: str = "ranksum", dnf: str = "worst", figures: bool = True,
                 progress: bool | None = None, workers: int | None = None,
                 svg: bool = False, notify: Callable[[str], None] | None = None) -> Report:
    """Analyse the experiment in ``exp_dir`` and write ``exp_dir/report/index.html``.
    ``progress``: a tqdm bar on stderr once the report takes over a second (None: when stderr
    is a terminal); ``workers``: processes drawing figures (None: every core); ``svg``: every
    figure as SVG too (each figure is then drawn twice: about a third more drawing time);
    ``notify(line)``: told at once what the report does (writing k figures, or that the
    report of this store, with these options, is up to date: ``floats.analysis.cache``)."""
    from floats.experiment import store

    exp_dir = Path(exp_dir)
    if not exp_dir.is_dir():
        raise FloatsError(f"experiment: no such directory {str(exp_dir)!r}")
    store.refuse_links_under(exp_dir / "report")  # DIR is floats's own: links not followed
    config = AnalysisConfig(alpha=alpha, test=test, fou=fou, dnf=dnf)
    from floats.analysis import cache  # an unchanged store's report is not written again

    # the figure processes start first, their matplotlib import and warm-up overlapping the
    # key, the spec and the runs' read: at once when no saved report could be returned
    pool = None
    db = store.store_path(exp_dir)
    if (figures and not cache.saved_report_exists(exp_dir / "report")
            and db.is_file() and not db.is_symlink()):  # (else the store's error at once)
        pool = cache.CachedFigurePool(exp_dir / "report", workers, svg=svg).start()
    watch = cache.StoreWatch(exp_dir) if cache.enabled() else None  # (before the key)
    try:
        options = cache.report_options(fou=fou, alpha=alpha, test=test, dnf=dnf,
                                       figures=figures, svg=svg)
        key = cache.report_key(exp_dir, options)
        cached = cache.load_report(exp_dir / "report", key)
        if cached is not None:
            if notify is not None:
                notify(f"the report is up to date ({cache.cached_figures(exp_dir / 'report')} "
                       "figures)")
            return cached
        spec = store.read_spec(exp_dir)
        if fou is not None:  # a FOU the grid has not: that line alone, before any notice
            from floats.analysis.cells import check_fou_planned

            check_fou_planned(spec, fou)
        if notify is not None:
            notify(f"writing the report ({cache.expected_figures(spec) if figures else 0} "
                   "figures)…")
        if figures and pool is None:
            pool = cache.CachedFigurePool(exp_dir / "report", workers, svg=svg).start()
        # (the runs, and the planned count: every stored run is planned, or the read fails)
        runs, n_planned = store._read_runs(exp_dir)
        if runs["key"].size == 0:
            raise FloatsError(f"experiment: {str(exp_dir)!r} has no finished runs yet")
        # the report is saved under the key only if no run came before the runs were read
        # (when anything was committed since the key, the store's key again, now: while the
        # figure processes warm up, not after them)
        if (key is not None and not (watch is not None and watch.unchanged())
                and key != cache.report_key(exp_dir, options)):
            key = None
    except BaseException:
        if pool is not None:
            pool.close(cancel=True)
        raise
    finally:
        if watch is not None:
            watch.close()
    extra = []
    if n_planned > runs["key"].size:
        extra.append(f"{n_planned - runs['key'].size} of {n_planned} planned runs are not in "
                     "the store yet (the experiment is unfinished); the report covers the "
                     f"{runs['key'].size} stored runs.")
    from floats.analysis import variants

    found = variants.variants_of(runs)
    with TrackReader(exp_dir) as reader, cache.use(exp_dir / "report"):
        if len(found) > 1:  # every variant's page and the overview draw in this one pool
            rep = variants.write_variant_report(runs, spec, exp_dir / "report",
                                                config=config, trace_reader=reader,
                                                extra_notes=tuple(extra), figures=figures,
                                                pool=pool, progress=progress)
        else:
            system = variants._system_of(found[0]) if found else None
            rep = write_report(runs, spec, exp_dir / "report", config=config,
                               trace_reader=reader, rudder_system=system,
                               extra_notes=tuple(extra), figures=figures, progress=progress,
                               workers=workers, pool=pool)
    prune_report(exp_dir / "report")
    if key is not None:
        cache.save_report(exp_dir / "report", key, rep,
                          figures=pool.n_figures if pool is not None else 0)
    return rep


REPORT_SUFFIXES = (".html", ".png", ".svg", ".csv", ".md", ".tex")


def prune_report(report_dir) -> list[Path]:
    """Remove what an earlier report left in ``report_dir`` that this one does not show: every
    figure, table or page (``.html .png .svg .csv .md .tex``) that no page reachable from
    ``index.html`` links (e.g. ``rmse_fou10_*`` after a report with ``--fou 5``, or the page of
    a variant no longer in the store). A report directory holds one report. Hidden files and
    folders are left alone. Returns the removed paths."""
    root = Path(report_dir).resolve()
    index = root / "index.html"
    if not index.is_file():
        return []
    resolve = _Resolver()
    keep, todo = {str(index)}, [index]
    while todo:  # the pages, from the index through their links
        page = todo.pop()
        for m in _LINK.finditer(page.read_text(encoding="utf-8")):
            target = resolve(os.path.join(page.parent, html.unescape(m.group(1))))
            if target in keep:
                continue
            keep.add(target)
            t = Path(target)
            if t.suffix == ".html" and t.is_file() and root in t.parents:
                todo.append(t)
    removed = []
    for path in sorted(root.rglob("*"), reverse=True):  # files first, then their folders
        rel = path.relative_to(root).parts
        if any(part.startswith(".") for part in rel):
            continue
        if path.is_file() and path.suffix in REPORT_SUFFIXES and resolve(str(path)) not in keep:
            path.unlink()
            removed.append(path)
        elif path.is_dir() and not path.is_symlink() and not any(path.iterdir()):
            path.rmdir()
    return removed


_LINK = re.compile(r'(?:href|src)="([^"#?:]+)"')


class _Resolver:
    """``str(Path(p).resolve())`` of many paths, each folder resolved once: the real path of
    ``dir/name`` is the real path of ``dir`` joined with ``name``, then followed if that is
    a link (os.path.realpath, which Path.resolve is, resolves left to right): one lstat per
    path instead of one per component of it."""

    def __init__(self):
        self._dirs: dict[str, str] = {}

    def __call__(self, path: str) -> str:
        head, name = os.path.split(os.path.join(os.getcwd(), path) if not os.path.isabs(path)
                                   else path)
        if not name or name in (".", ".."):
            return os.path.realpath(path)
        real = self._dirs.get(head)
        if real is None:
            real = self._dirs[head] = os.path.realpath(head)
        full = os.path.join(real, name)
        return os.path.realpath(full) if os.path.islink(full) else full


class TrackReader:
    """Reads kept traces from the store over one connection; each array of a trace (a
    compressed npz, one member per array) is inflated only when read
    (``floats.experiment.traces.open_trace``). A trace whose archive does not open goes
    through ``store.read_trace`` (which says what is damaged)."""

    def __init__(self, exp_dir):
        self.exp_dir = exp_dir
        self._reader = None
        self._con = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        if self._reader is not None:
            self._reader.__exit__(None, None, None)
            self._reader = self._con = None

    def __call__(self, key: str):
        from floats.experiment import store
        from floats.experiment.traces import open_trace

        if self._con is None:
            self._reader = store._Reader(self.exp_dir)
            self._con = self._reader.__enter__()
        row = self._con.execute("SELECT npz FROM traces WHERE key = ?", (str(key),)).fetchone()
        if row is None:
            return None
        try:
            return open_trace(row[0])
        except Exception:  # noqa: BLE001 - let the store name the damage
            return store.read_trace(self.exp_dir, key)


def reproduce(out_dir="floats-paper", *, preset: str = "paper", executor: str = "local",
              workers: int | None = None, scheduler: str | None = None, progress=None,
              fou: float | None = None, alpha: float = 0.0005, test: str = "ranksum",
              dnf: str = "worst", svg: bool = False,
              notify: Callable[[str], None] | None = None):
    """Run (or resume) a preset grid (the study's ``paper`` by default) into ``out_dir`` through
    the experiment rig, then build its report. Returns ``(run_summary, report)``; ``report`` is
    None when the run was interrupted (rerun to resume: finished runs are kept).

    When the store already holds every run of the grid, nothing is opened for writing (no
    session, no check: the report's reading checks every run) and ``notify(line)`` hears at
    once ``all N runs stored; writing the report (k figures)…``, or ``…; the report is up to
    date (k figures)`` when the store, the options and the code are those of the last report
    (which is then kept as it is, ``floats.analysis.cache``)."""
    from floats.analysis import cache
    from floats.experiment.spec import load_preset

    AnalysisConfig(alpha=alpha, test=test, fou=fou, dnf=dnf)  # bad options fail before sailing
    grid = load_preset(preset, check=False)
    if fou is not None:  # a FOU the preset's grid has not: before sailing, too
        from floats.analysis.cells import check_fou_planned

        check_fou_planned(grid.canonical(), fou)  # (plain JSON-ready data already)
    say = notify or (lambda line: None)
    n = cache.all_stored(out_dir, grid)
    if n is not None:  # nothing to sail: say so at once; an unchanged store's report is kept
        rep = build_report(out_dir, fou=fou, alpha=alpha, test=test, dnf=dnf, svg=svg,
                           progress=False if notify is None else None,
                           notify=lambda line: say(f"all {n} runs stored; {line}"))
        return _all_stored(out_dir, n, executor), rep
    from floats.experiment import run_experiment

    summary = run_experiment(load_preset(preset), out_dir, executor=executor, workers=workers,
                             scheduler=scheduler, progress=progress)
    if summary.interrupted:
        return summary, None
    show = getattr(progress, "enabled", None) if progress is not None else False
    return summary, build_report(out_dir, fou=fou, alpha=alpha, test=test, dnf=dnf,
                                 progress=None if show else False, svg=svg, notify=notify)


def _all_stored(out_dir, n: int, executor: str):
    """The summary of a resume that found every run stored (nothing opened for writing)."""
    from floats.experiment.runner import RunSummary
    from floats.experiment.store import read_spec

    return RunSummary(exp_dir=str(out_dir), name=str(read_spec(out_dir).get("name", "")),
                      total=n, already=n, todo=0, written=0, failed=0, batches=0,
                      batch_size=0, workers=0, executor=executor, wall_time_s=0.0,
                      simulated_s=0.0, interrupted=False)
