"""The HTML report of an experiment: ``DIR/report/index.html`` with the setup, the sanity check,
the tables, the figures and a plain-language summary written from the numbers.

The page is self-contained: inline CSS, no script, no network; figures are PNG files referenced
by relative path (``figures/…``, each with its SVG beside it), tables are inline HTML with links
to their CSV / Markdown / LaTeX files (``tables/…``).

- :func:`build_report` -- from an experiment directory (reads it through
  ``floats.experiment.store``);
- :func:`write_report` -- from the data itself (runs columns, spec dict, a trace reader), so it
  works without a store;
- :func:`summary_text` -- the plain-language summary of an :class:`Analysis`;
- :func:`reproduce` -- run the ``paper`` preset (resumable) and build its report.
"""

from __future__ import annotations

import html
import json
import math
from collections.abc import Callable, Mapping
from pathlib import Path

import numpy as np

from floats.analysis.cells import TEST_NAMES, Analysis, AnalysisConfig, analyse, arm_label  # noqa: F401,E501
from floats.analysis.figures import (
    FigureFile,
    FigurePool,
    FigureTask,
    course_figure,
    membership_figure,
    rmse_by_wind_figure,
    rmse_diff_figure,
    rmse_vs_fou_figure,
)
from floats.analysis.page import (
    CSS,
    Report,
    figure_block,
    membership_task,
    page_footer,
    progress_bar,
    table_block,
)
from floats.analysis.tables import fmt_fou, study_tables, write_tables
from floats.errors import FloatsError

__all__ = ["Report", "ReportJob", "figure_tasks",
           "membership_task", "start_report", "summary_text", "write_report"]

TraceReader = Callable[[str], Mapping[str, np.ndarray] | None]


# ------------------------------------------------------------------------------------------


def write_report(
    runs: Mapping[str, np.ndarray],
    spec: Mapping,
    out_dir,
    *,
    config: AnalysisConfig | None = None,
    trace_reader: TraceReader | None = None,
    rudder_system=None,
    extra_notes: tuple[str, ...] = (),
    figures: bool = True,
    progress: bool | None = False,
    workers: int | None = None,
    pool: FigurePool | None = None,
    analysis: Analysis | None = None,
    svg: bool = False,
) -> Report:
    """Analyse ``runs`` and write the report into ``out_dir`` (``index.html``, ``tables/``,
    ``figures/``). ``trace_reader(key)`` returns a run's kept trace or None;
    ``rudder_system`` is the T1 system whose sets are plotted (default: the shipped one).
    Figures are drawn by ``workers`` processes (None: every core; 1: in this process), started
    before the statistics so that they overlap; ``progress`` shows a tqdm bar on stderr once
    the report takes over a second (None: when stderr is a terminal). ``pool``: a started
    :class:`FigurePool` to draw in (closed on return; its ``svg`` decides the formats).
    ``analysis``: ``analyse(runs, config)`` when the caller has it already (it is not computed
    again). ``svg`` (without ``pool``): every figure as SVG too."""
    own = pool is None and figures
    if own:
        from floats.analysis.cache import CachedFigurePool

        pool = CachedFigurePool(out_dir, workers, svg=svg).start()
    try:
        job = start_report(runs, spec, out_dir, config=config, trace_reader=trace_reader,
                           rudder_system=rudder_system, extra_notes=extra_notes,
                           pool=pool if figures else None, analysis=analysis)
        bar = progress_bar(job.n_steps, progress)
        try:
            return job.finish(bar)
        finally:
            bar.close()
    finally:
        if pool is not None:
            pool.close(cancel=True)


class ReportJob:
    """A report whose tables are written and whose figures are being drawn (in ``pool``);
    :meth:`finish` waits for the figures and writes the page. Made by :func:`start_report`,
    so that several reports (the variant pages) can share one pool and draw at once."""

    def __init__(self, out: Path, spec, runs, analysis: Analysis, tables, table_files,
                 tasks, futures, notes, fig_notes):
        self.out, self.spec, self.runs, self.analysis = out, spec, runs, analysis
        self.tables, self.table_files = tables, table_files
        self.tasks, self.futures = tasks, futures
        self.notes, self.fig_notes = notes, fig_notes
        self.variant_label: str | None = None  # a page of one variant of several
        self.overview_href: str | None = None  # its link back to the overview

    @property
    def n_steps(self) -> int:
        """Progress steps: the tables, then each figure."""
        return len(self.tasks) + 1

    def finish(self, bar=None) -> Report:
        if bar is not None:
            bar.update(1)  # the tables are written
        figs: list[FigureFile] = []
        fig_notes = list(self.fig_notes)
        for task in self.tasks:
            try:
                f = self.futures[task.name].result()
            except (ImportError, FloatsError) as exc:  # e.g. no readable rudder system
                fig_notes.insert(0, f"Figure {task.name} skipped: {exc}.")
                f = None
            if bar is not None:
                bar.update(1)
            if f is not None:
                figs.append(f)
        notes = tuple(self.notes + fig_notes)
        a = self.analysis
        summary = summary_text(a, self.runs)
        index = self.out / "index.html"
        index.write_text(render_html(a, self.spec, summary, self.tables, figs, notes, self.out,
                                     runs=self.runs, variant_label=self.variant_label,
                                     overview_href=self.overview_href), encoding="utf-8")
        return Report(index, a, self.tables, self.table_files, tuple(figs), summary, notes)


def start_report(runs, spec: Mapping, out_dir, *, config: AnalysisConfig | None = None,
                 trace_reader: TraceReader | None = None, rudder_system=None,
                 extra_notes: tuple[str, ...] = (), pool: FigurePool | None = None,
                 analysis: Analysis | None = None, early: Mapping | None = None) -> ReportJob:
    """Analyse, submit every figure to ``pool`` (None: no figures), write the tables; the
    returned :class:`ReportJob` finishes the page. The figures that need no test (RMSE
    against FOU, the course plots, RMSE per wind) are submitted as soon as the cells are
    known, while the tests run; ``early`` maps task names to futures already submitted (the
    membership figure, which needs no statistics)."""
    config = config or AnalysisConfig()
    out = Path(out_dir)
    (out / "tables").mkdir(parents=True, exist_ok=True)
    (out / "figures").mkdir(parents=True, exist_ok=True)
    fig_dir = out / "figures"
    course_defs = dict(spec.get("course_defs") or {})
    futures = dict(early or {})
    pre: dict = {}  # name -> the task submitted from the partial analysis

    def _membership() -> None:  # its curves are computed here (a fraction of a second)
        if pool is not None and "membership_functions" not in futures:
            futures["membership_functions"] = pool.submit(membership_task(rudder_system,
                                                                          fig_dir))

    def _early(partial: Analysis) -> None:
        for t in _tasks_without_tests(partial, runs, course_defs, fig_dir, trace_reader, {})[0]:
            pre[t.name] = t
            futures[t.name] = pool.submit(t)
        _membership()  # after the cell figures: the workers start on those first

    if analysis is None:
        from floats.analysis import cache  # (the analysis as cached by a report before)

        analysis = cache.analyse(dict(runs), config, course_defs=course_defs,
                                 early=_early if pool is not None else None)
    notes = list(extra_notes) + list(analysis.notes)
    _membership()
    if pool is not None:
        tasks, fig_notes = figure_tasks(analysis, runs, course_defs, fig_dir, trace_reader,
                                        rudder_system, _reuse=pre)
        names = {t.name for t in tasks}
        for name in [n for n in pre if n not in names]:  # the early FOU was not the final one
            _drop(futures.pop(name), fig_dir, name)
        for t in tasks:
            if t.name in pre and pre[t.name] is not t:  # same file, drawn for another FOU
                _drop(futures.pop(t.name), None, t.name)
            if t.name not in futures:
                futures[t.name] = pool.submit(t)
    else:
        tasks, fig_notes = [], ["Figures not drawn (figures=False)."]
    from floats.analysis.page import wind_table

    tables = tuple(study_tables(analysis)) + (wind_table(spec, analysis.winds),)
    table_files = tuple(write_tables(tables, out / "tables"))
    return ReportJob(out, spec, runs, analysis, tables, table_files, tasks, futures, notes,
                     fig_notes)


def _membership_task(system, fig_dir) -> FigureFile:
    if system is None:
        from floats.control.designs import default_rudder_system

        system = default_rudder_system()
    return membership_figure(system, fig_dir)


def figure_tasks(analysis: Analysis, runs, course_defs, fig_dir, trace_reader=None,
                 rudder_system=None, *, _reuse: Mapping | None = None
                 ) -> tuple[list[FigureTask], list[str]]:
    """The report's figures as independent tasks (in page order), and notes on figures left
    out. Each task is a picklable (function, arguments) pair, so they can be drawn in
    parallel processes; add a figure by appending a task here (and, if it needs no test, in
    :func:`_tasks_without_tests`)."""
    tasks = [FigureTask("membership_functions", _membership_task, (rudder_system, fig_dir))]
    pre, notes = _tasks_without_tests(analysis, runs, course_defs, fig_dir, trace_reader,
                                      _reuse or {})
    by_name = {t.name: t for t in pre}
    for course in analysis.courses:
        slug = _course_slug(course)
        tasks.append(by_name[f"rmse_vs_fou_{slug}"])
        tasks.append(FigureTask(f"rmse_diff_{slug}", rmse_diff_figure,
                                (analysis, course, fig_dir)))
    tasks += [t for t in pre if not t.name.startswith("rmse_vs_fou_")]
    return tasks, notes


def _cells_view(a: Analysis) -> Analysis:
    """What the figures without tests read (courses, winds, FOUs, cells): a smaller pickle."""
    import dataclasses

    return dataclasses.replace(a, comparisons={}, sanity={}, best={}, counts={}, notes=())


def _tasks_without_tests(a: Analysis, runs, course_defs, fig_dir, trace_reader,
                         reuse: Mapping) -> tuple[list[FigureTask], list[str]]:
    """The figures that read only the cells and the chosen FOU, in page order: RMSE against
    FOU per course, RMSE per wind at the chosen FOU, the course plots. A task in ``reuse``
    (by name) with the same FOU is kept as it is (its traces are not read again)."""
    view = _cells_view(a)

    def same(name: str):
        t = reuse.get(name)
        return t if t is not None and t.kwargs.get("fou_key") == a.chosen_fou else None

    tasks = []
    for course in a.courses:
        name = f"rmse_vs_fou_{_course_slug(course)}"
        tasks.append(reuse.get(name) or FigureTask(name, rmse_vs_fou_figure,
                                                   (view, course, fig_dir)))
    if a.chosen_fou is not None:
        name = f"rmse_by_wind_fou{fmt_fou(a.chosen_fou)}"
        tasks.append(same(name) or FigureTask(name, _by_wind_task, (view, a.chosen_fou,
                                                                    fig_dir),
                                              {"fou_key": a.chosen_fou}))
    notes: list[str] = []
    n_course_figs = 0
    cols: dict = {}  # the runs' columns _course_traces reads, converted once
    if trace_reader is not None:
        for course in a.courses:
            name = f"course_{_course_slug(course)}"
            t = same(name)
            if t is None:
                traces = _course_traces(runs, a, course, trace_reader, cols)
                if any(traces.values()):
                    t = FigureTask(name, _course_task, (course, course_defs.get(course), traces,
                                                        a.winds, fig_dir),
                                   {"fou_key": a.chosen_fou})
            if t is not None:
                tasks.append(t)
                n_course_figs += 1
    if n_course_figs < len(a.courses):
        notes.append(f"Course plots drawn for {n_course_figs} of {len(a.courses)} "
                     "courses: the others have no kept traces (keep_trace = \"first\" keeps "
                     "replicate 0 of every cell).")
    return tasks, notes


def _drop(future, fig_dir, name: str) -> None:
    """Wait for a figure that is not needed after all (so that it cannot overwrite its
    replacement), and remove its files when ``fig_dir`` is given."""
    try:
        future.result()
    except Exception:  # noqa: BLE001 - not shown anyway
        pass
    if fig_dir is not None:
        for ext in ("png", "svg"):
            (Path(fig_dir) / f"{name}.{ext}").unlink(missing_ok=True)


def _by_wind_task(a, fou, fig_dir, fou_key=None):
    return rmse_by_wind_figure(a, fou, fig_dir)


def _course_task(course, course_def, traces, winds, fig_dir, fou_key=None):
    return course_figure(course, course_def, traces, winds, fig_dir)


def _course_traces(runs, a: Analysis, course: str, reader: TraceReader,
                   cols: dict | None = None) -> dict:
    """``{panel label: {wind: trace}}`` for T1 and IT2 at the chosen FOU, lowest replicate.
    ``cols``: a dict kept between the calls for one ``runs`` (its converted columns)."""
    cols = {} if cols is None else cols
    if not cols:  # the done runs grouped by (controller, course, wind, FOU), once
        from floats.analysis.cells import _group

        done = np.flatnonzero(np.asarray(runs["status"]).astype(str) == "done")
        groups = _group(*(np.asarray(runs[k]).astype(str)[done] for k in ("controller",
                                                                        "course", "wind")),
                        np.asarray(runs["fou"], dtype=float)[done]) if done.size else {}
        t1: dict[tuple, list] = {}
        for (c, crs_, w, _f), idx in groups.items():
            if c == "t1":  # T1 whatever its FOU
                t1.setdefault((crs_, w), []).append(done[idx])
        cols.update(groups={k: done[v] for k, v in groups.items()},
                    t1={k: np.sort(np.concatenate(v)) for k, v in t1.items()},
                    rep=np.asarray(runs["replicate"]), keys=np.asarray(runs["key"]).astype(str))
    rep, keys, groups = cols["rep"], cols["keys"], cols["groups"]
    panels = {"T1": lambda wind: cols["t1"].get((course, wind))}
    if a.chosen_fou is not None:
        panels[arm_label("it2", a.chosen_fou)] = lambda wind: groups.get(
            ("it2", course, wind, float(a.chosen_fou)))
    out: dict[str, dict] = {}
    for label, arm in panels.items():
        by_wind = {}
        for wind in a.winds:
            idx = arm(wind)  # the arm's done runs here, in run order
            if idx is None or idx.size == 0:
                continue
            for i in idx[np.argsort(rep[idx], kind="stable")][:1]:
                tr = reader(str(keys[i]))
                if tr is not None and "x_m" in tr and "y_m" in tr:
                    by_wind[wind] = {"x_m": tr["x_m"], "y_m": tr["y_m"]}
        if by_wind:
            out[label] = by_wind
    return out


# ------------------------------------------------------------------------------------------
# the summary, from the numbers


def _fou_list(fous) -> str:
    return ", ".join(fmt_fou(f) for f in fous)


def _plural(n: int, word: str, plural: str | None = None) -> str:
    return f"{n} {word if n == 1 else (plural or word + 's')}"


def summary_text(a: Analysis, runs: Mapping[str, np.ndarray]) -> str:
    """A short plain-language summary of what the numbers say: paragraphs (runs and the sanity
    check; the counts; the best FOU) separated by blank lines."""
    cfg = a.config
    c, s, b, k = a.cells, a.sanity, a.best, a.counts
    parts: list[str] = []
    n_runs = int(c["n_runs"].sum())
    n_failed = int(c["n_failed"].sum())
    dnf_t1 = int(c["dnf"][c["controller"] == "t1"].sum())
    dnf_it2 = int(c["dnf"][c["controller"] == "it2"].sum())
    parts.append(
        f"{n_runs} runs: T1 and IT2 at FOU {_fou_list(a.fous) or '–'} on "
        f"{_plural(len(a.courses), 'course')} × {_plural(len(a.winds), 'wind config')}. "
        + (f"{n_failed} runs failed (no metrics). " if n_failed else "")
        + (f"{_plural(dnf_t1 + dnf_it2, 'run')} did not finish in time (T1 {dnf_t1}, IT2 "
           f"{dnf_it2}); they are counted and rank worst in the tests."
           if dnf_t1 + dnf_it2 and cfg.dnf == "worst" else
           f"{_plural(dnf_t1 + dnf_it2, 'run')} did not finish in time (T1 {dnf_t1}, IT2 "
           f"{dnf_it2})." if dnf_t1 + dnf_it2 else "Every run finished.")
    )
    # sanity
    ran = s["verdict"] != "not run"
    n_ok = int((s["verdict"][ran] == "identical").sum())
    if ran.any():
        if n_ok == int(ran.sum()):
            parts.append(f"Sanity check passed: T1 and IT2 FOU 0 gave identical results in all "
                         f"{n_ok} (course, wind) cells.")
        else:
            bad = [f"{cc}/{w}" for cc, w, v in zip(s["course"], s["wind"], s["verdict"])
                   if v.startswith("differs")]
            parts.append(f"Sanity check FAILED: T1 and IT2 FOU 0 differ in {len(bad)} of "
                         f"{int(ran.sum())} cells ({', '.join(bad[:6])}"
                         f"{', …' if len(bad) > 6 else ''}); the comparisons below are suspect.")
    else:
        parts.append("No IT2 FOU 0 runs, so the sanity check could not be made.")
    parts.append("\n\n")
    # counts
    tot = (k["test"] == cfg.test) & (k["course"] == "all courses with turns")
    if tot.any() and int(k["n_comparisons"][tot][0]):
        i = int(np.flatnonzero(tot)[0])
        parts.append(
            f"On the courses with turns ({', '.join(a.turn_courses)}), IT2 was significantly "
            f"better than T1 in {int(k['better'][i])} and significantly worse in "
            f"{int(k['worse'][i])} of {int(k['n_comparisons'][i])} cells (wind × FOU; "
            f"{TEST_NAMES[cfg.test]}, p < {cfg.alpha:g}); after Holm adjustment "
            f"{int(k['better_holm'][i])} better / {int(k['worse_holm'][i])} worse, after "
            f"Benjamini-Hochberg {int(k['better_bh'][i])} / {int(k['worse_bh'][i])}."
        )
        other = "signedrank" if cfg.test == "ranksum" else "ranksum"
        j = np.flatnonzero((k["test"] == other) & (k["course"] == "all courses with turns"))
        if j.size:
            j = int(j[0])
            parts.append(f"The {'paired signed-rank' if other == 'signedrank' else 'rank-sum'} "
                         f"test gives {int(k['better'][j])} better / {int(k['worse'][j])} worse.")
    elif a.fous:
        parts.append("No course with turns has T1-vs-IT2 comparisons, so nothing is counted.")
    parts.append("\n\n")
    # best FOU
    if b["course"].size:
        turn = np.isin(b["course"], list(a.turn_courses))
        sel = turn if turn.any() else np.ones(b["course"].size, bool)
        vals, cnt = np.unique(b["best_fou"][sel], return_counts=True)
        order = np.argsort(-cnt, kind="stable")
        ranking = ", ".join(f"FOU {fmt_fou(vals[i])} in {cnt[i]}" for i in order)
        if len(vals) == 1:
            ranking = f"FOU {fmt_fou(vals[0])} in all {cnt[0]}"
        parts.append(f"The best FOU (lowest median RMSE among FOU > 0) of the "
                     f"{int(sel.sum())} (course, wind) cells{' with turns' if turn.any() else ''}"
                     f" was {ranking}.")
        n_sel = int(sel.sum())
        nb = int((b["verdict"][sel] == "better").sum())
        nw = int((b["verdict"][sel] == "worse").sum())
        parts.append(f"With its best FOU, IT2 was significantly better than T1 in {nb} and "
                     f"significantly worse in {nw} of these {n_sel} cells.")
        by_wind = []
        for wind in a.winds:
            m = sel & (b["wind"] == wind)
            if not m.any():
                continue
            wb = int((b["verdict"][m] == "better").sum())
            ww = int((b["verdict"][m] == "worse").sum())
            fs, fc = np.unique(b["best_fou"][m], return_counts=True)
            common = "" if len(vals) == 1 else f", best FOU mostly {fmt_fou(fs[np.argmax(fc)])}"
            by_wind.append(f"{wind} {wb}/{ww}{common}")
        if by_wind:
            parts.append(f"Per wind config (better/worse of {len(set(b['course'][sel]))} "
                         "courses): " + "; ".join(by_wind) + ".")
        straight = [c for c in a.courses if c not in a.turn_courses]
        for course in straight if turn.any() else []:
            m = b["course"] == course
            if m.any():
                sb = [str(w) for w in b["wind"][m & (b["verdict"] == "better")]]
                sw = [str(w) for w in b["wind"][m & (b["verdict"] == "worse")]]
                parts.append(
                    f"On {course} (no turns, not counted) the best IT2 was significantly better "
                    f"in {len(sb)}{' (' + ', '.join(sb) + ')' if sb else ''} and worse in "
                    f"{len(sw)}{' (' + ', '.join(sw) + ')' if sw else ''} of "
                    f"{int(m.sum())} wind configs.")
        d = b["diff_median_rmse_deg"]
        if np.isfinite(d[sel]).any():
            i = int(np.flatnonzero(sel)[np.nanargmin(d[sel])])
            if d[i] < 0:
                sig = "" if b["verdict"][i] == "better" else ", not significant"
                parts.append(
                    f"Largest improvement of the median (courses with turns{sig}): "
                    f"{b['course'][i]}, wind {b['wind'][i]}, FOU "
                    f"{fmt_fou(b['best_fou'][i])}: median RMSE {b['median_rmse_t1_deg'][i]:.2f}° "
                    f"(T1) → {b['median_rmse_best_deg'][i]:.2f}° (IT2), p = "
                    f"{_p(b[f'p_{cfg.test}_better'][i])}.")
            j = int(np.flatnonzero(sel)[np.nanargmax(d[sel])])
            if d[j] > 0:
                parts.append(
                    "Largest loss even at the best FOU: "
                    f"{b['course'][j]}, wind "
                    f"{b['wind'][j]}: {b['median_rmse_t1_deg'][j]:.2f}° (T1) vs "
                    f"{b['median_rmse_best_deg'][j]:.2f}° (IT2 FOU {fmt_fou(b['best_fou'][j])}).")
    text = " ".join(parts)
    return "\n\n".join(p.strip() for p in text.split("\n\n") if p.strip())


def _p(v) -> str:
    v = float(v)
    return f"{v:.1e}" if v < 0.001 else f"{v:.3f}"


def controllers_text(spec: Mapping, runs: Mapping | None = None) -> list[str]:
    """The spec's controllers in a few lines, one per T1 design variant (and one per other
    controller): ``T1; IT2 at FOU 0, 5, 10 (exact type-reduction): design weaving (SHA-256
    9e84cbdd…), tracksail readings``. With ``runs``, only the controllers that have runs in
    it (a variant's page lists its own). The full entries are in the canonical spec."""
    entries = [c for c in (spec.get("controllers") or []) if isinstance(c, Mapping)]
    if runs is not None and len(runs.get("key", ())):
        n = len(runs["key"])
        raw = set(zip(*(np.asarray(runs.get(k, [v] * n)).tolist() for k, v in (
            ("controller", None), ("design", ""), ("gain", 1.0), ("de", "error"),
            ("readings", "exact")))))  # a few distinct tuples of plain values
        have = {(str(c), str(d or "tuned"), float(g), str(e), str(r)) for c, d, g, e, r in raw}
        kinds = {h[0] for h in have}

        def ran(c):
            kind = str(c.get("kind"))
            if kind not in ("t1", "it2"):
                return kind in kinds
            return (kind, str(c.get("design") or "tuned"), float(c.get("gain", 1.0)),
                    str(c.get("de", "error")), str(c.get("readings", "exact"))) in have
        entries = [c for c in entries if ran(c)]
    groups: dict[tuple, dict] = {}
    for c in entries:
        kind = str(c.get("kind"))
        design = str(c.get("design") or ("" if kind not in ("t1", "it2", "gt2") else "tuned"))
        key = (design, c.get("design_sha256"), c.get("system"), c.get("system_sha256"),
               float(c.get("gain", 1.0)), str(c.get("de", "error")),
               str(c.get("readings", "exact")), kind if kind not in ("t1", "it2") else "fuzzy")
        g = groups.setdefault(key, {"kinds": {}, "other": set()})
        fous = c.get("fou")
        fous = fous if isinstance(fous, list | tuple) else [fous]
        arm = kind.upper() if kind in ("t1", "it2", "gt2") else kind
        if kind in ("it2", "gt2"):
            arm += f" ({c.get('type_reduction', 'exact')} type-reduction"
            arm += f", {c['zslices']} zSlices" if c.get("zslices") else ""
            arm += (f", output sets moved by {c['consequent_fou']:g}"
                    if c.get("consequent_fou") else "") + ")"
        g["kinds"].setdefault(arm, [])
        for f in fous:
            if f is None or kind not in ("it2", "gt2"):
                continue
            if isinstance(f, Mapping):  # a size per input
                f = ",".join(f"{k}={v if isinstance(v, str) else fmt_fou(float(v))}"
                             for k, v in f.items())
            g["kinds"][arm].append(f if isinstance(f, str) else fmt_fou(float(f)))
    lines = []
    for (design, dsha, system, ssha, gain, de, readings, _), g in groups.items():
        arms = "; ".join(f"{arm} at FOU {', '.join(dict.fromkeys(f))}" if f else arm
                         for arm, f in g["kinds"].items())
        where = []
        if design:
            where.append(f"design {Path(design).stem if '/' in design else design}"
                         + (f" (SHA-256 {str(dsha)[:12]}…)" if dsha else ""))
        if system:
            where.append(f"system {Path(str(system)).name}"
                         + (f" (SHA-256 {str(ssha)[:12]}…)" if ssha else ""))
        if gain != 1.0:
            where.append(f"gain {gain:g}")
        where.append(f"de = {de}")
        where.append(f"{readings} readings")
        lines.append(f"{arms}: {', '.join(where)}")
    return lines


def _setup_block(spec: Mapping, a: Analysis, runs: Mapping | None = None) -> str:
    rows = []
    for key, label in (("name", "Experiment"), ("description", "Description"),
                       ("model", "Boat model"), ("rate_hz", "Control rate (Hz)"),
                       ("time_limit_s", "Time limit (s)"), ("dt_s", "Integration step (s)"),
                       ("replicates", "Replicates per cell"), ("root_seed", "Root seed"),
                       ("floats_version", "floats version")):
        if key in spec:
            rows.append((label, str(spec[key])))
    ctl = controllers_text(spec, runs)
    if ctl:
        rows.append(("Controllers", "\n".join(ctl)))
    rows.append(("Courses", ", ".join(a.courses) + f" (with turns: "
                 f"{', '.join(a.turn_courses) or 'none'})"))
    rows.append(("Wind configs", ", ".join(a.winds)))
    rows.append(("Test", f"{TEST_NAMES[a.config.test]}; significant at p < {a.config.alpha:g}"))
    rows.append(("Fixed FOU for tables", "–" if a.chosen_fou is None else fmt_fou(a.chosen_fou)
                 + ("" if a.config.fou is not None else " (the FOU best in most cells)")))
    rows.append(("DNF in tests", "rank worst" if a.config.dnf == "worst"
                 else "RMSE of the sailed part"))
    dl = "".join(f"<dt>{html.escape(k)}</dt><dd>{html.escape(v).replace(chr(10), '<br>')}</dd>"
                 for k, v in rows)
    full = html.escape(json.dumps(_jsonable(spec), indent=2, sort_keys=True))
    return (f'<dl class="setup">{dl}</dl><details><summary>The full experiment spec '
            f"(canonical JSON)</summary><pre>{full}</pre></details>")


def _jsonable(obj):
    if isinstance(obj, Mapping):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, float) and not math.isfinite(obj):
        return str(obj)
    return obj


def render_html(a: Analysis, spec: Mapping, summary: str, tables, figures, notes,
                root: Path, *, runs: Mapping | None = None, variant_label: str | None = None,
                overview_href: str | None = None) -> str:
    """The page. ``variant_label``: this page is one variant of several (its title says
    which); ``overview_href``: the link back to the overview; ``runs``: the page's runs (the
    setup lists only their controllers)."""
    root = Path(root)
    by_name = {t.name: t for t in tables}
    fig_by = {f.name: f for f in figures}
    sec: list[tuple[str, str, str]] = []  # (id, title, body)

    body = '<div class="summary">' + "".join(
        f"<p>{html.escape(p)}</p>" for p in summary.split("\n\n")) + "</div>"
    if notes:
        body += "<ul>" + "".join(f'<li class="note">{html.escape(n)}</li>' for n in notes) + "</ul>"
    sec.append(("summary", "Summary", body))
    sec.append(("setup", "Setup", _setup_block(spec, a, runs)))
    winds = by_name.get("wind_configs")
    if winds:
        sec.append(("winds", "Wind configurations", table_block(winds, root)))
    sanity = by_name.get("sanity_check")
    body = table_block(sanity, root) if sanity else ""
    if sanity is not None and any(v.startswith("differs") for v in a.sanity["verdict"]):
        body = '<p class="warn">Some cells differ between T1 and IT2 FOU 0.</p>' + body
    sec.append(("sanity", "Sanity check: T1 vs IT2 FOU 0", body))
    counts = by_name.get("significance_counts")
    if counts:
        sec.append(("counts", "Count of significant cells", table_block(counts, root)))

    mf = fig_by.get("membership_functions")
    if mf:
        sec.append(("membership", "Membership functions", figure_block(mf, root)))
    fw = [f for n, f in fig_by.items() if n.startswith("rmse_by_wind_fou")]
    if fw:
        sec.append(("by-wind", "RMSE per wind config at a fixed FOU",
                    "".join(figure_block(f, root) for f in fw)))

    for course in a.courses:
        slug = _course_slug(course)
        parts = []
        for name in (f"rmse_vs_fou_{slug}", f"rmse_diff_{slug}"):
            if name in fig_by:
                parts.append(figure_block(fig_by[name], root))
        for t in tables:
            if t.name.endswith(f"_{slug}") and (t.name.startswith("rmse_fou")
                                                or t.name.startswith("best_fou")):
                parts.append(table_block(t, root))
        if f"course_{slug}" in fig_by:
            parts.append(figure_block(fig_by[f"course_{slug}"], root))
        turns = "" if course in a.turn_courses else " (no turns: not counted)"
        sec.append((f"course-{slug}", f"Course {course}{turns}", "".join(parts)))

    for name, title in (("cells", "All cells"), ("comparisons", "All comparisons")):
        if name in by_name:
            t = by_name[name]
            sec.append((name, title, f"<details><summary>{t.n_rows} rows (show)</summary>"
                                     f"{table_block(t, root)}</details>"))
    sec.append(("method", "Method", _method_html(a)))

    nav = "".join(f'<li><a href="#{i}">{html.escape(t)}</a></li>' for i, t, _ in sec)
    sections = "".join(f'<section id="{i}"><h2>{html.escape(t)}</h2>{b}</section>'
                       for i, t, b in sec)
    title = f"floats report: {spec.get('name', 'experiment')}"
    if variant_label:
        title += f" — {variant_label}"
    back = (f'<p class="back"><a href="{html.escape(overview_href)}">← The overview: every '
            "design variant side by side</a></p>" if overview_href else "")
    return (
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
        "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">"
        f"<title>{html.escape(title)}</title><link rel=\"icon\" href=\"data:,\">"
        f"<style>{CSS}</style></head><body><main>{back}"
        f"<h1>{html.escape(title)}</h1>"
        "<p class=\"note\">When does an interval type-2 fuzzy controller beat a type-1 "
        "controller on an autonomous sailing boat in noisy wind, and how does FOU size interact "
        "with noise?</p>"
        f"<nav><ul>{nav}</ul></nav>{sections}{page_footer()}</main></body></html>\n"
    )


def _course_slug(course: str) -> str:
    import re

    return re.sub(r"[^A-Za-z0-9]+", "-", course).strip("-")


def _method_html(a: Analysis) -> str:
    cfg = a.config
    items = [
        "Metric: RMSE of the heading error e = desired − heading (wrapped to ±180°), sampled at "
        "every control step from start to finish (degrees); lower is better.",
        "Cell = course × wind config × controller (T1, or IT2 at one FOU size). Replicate k of "
        "a (course, wind) uses the same wind series for every controller (common random "
        "numbers), so T1 and IT2 runs pair by replicate.",
        "Rank-sum: one-sided Mann-Whitney U (Wilcoxon rank-sum), independent samples. "
        "Signed-rank: one-sided Wilcoxon signed-rank on paired differences IT2 − T1; zero "
        "differences are dropped (Wilcoxon's treatment); all-zero differences = identical "
        "samples, reported as p = 1. Both directions (IT2 better, IT2 worse) are tested. "
        "p-values from scipy (exact for small samples without ties, else the normal "
        "approximation with tie and continuity correction).",
        f"These pages use the {TEST_NAMES[cfg.test]}; significant = p < {cfg.alpha:g} on the "
        "raw p-value, as in the study. Holm (family-wise) and Benjamini-Hochberg (false "
        "discovery rate) adjusted p-values, over every T1-vs-IT2 comparison of the experiment "
        "separately per test and direction, are given beside the raw ones and in the counts.",
        "A12 (Vargha-Delaney) = P(IT2 RMSE < T1 RMSE) + ½ P(equal); 0.5 = no effect; "
        "|A12 − 0.5| < 0.06 negligible, < 0.14 small, < 0.21 medium, else large.",
        "Best FOU per (course, wind) = the IT2 FOU size > 0 with the lowest median RMSE (ties: "
        "fewer DNFs, then the smaller FOU); FOU 0 is the sanity check, not a candidate. Its "
        "p-value is that of the one comparison, not corrected for picking the best.",
        "DNF (did not finish by the time limit) runs are counted and shown. Their RMSE over the "
        "sailed part enters the medians; "
        + ("in the tests a DNF ranks worse than every finished run (RMSE + 1000°)."
           if cfg.dnf == "worst" else "the tests use that RMSE too.")
        + " Failed runs (the simulation raised) have no metrics, are counted and left out.",
        "Counted cells: wind × FOU (> 0) on the courses with turns "
        f"({', '.join(a.turn_courses) or 'none'}).",
    ]
    return "<ul>" + "".join(f"<li>{html.escape(x)}</li>" for x in items) + "</ul>"
