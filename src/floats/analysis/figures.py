"""The study's figures, each written as PNG, and as SVG too on request (matplotlib, Agg, no
pyplot state).

- ``membership_functions``: the T1 rudder controller's input sets and the IT2 footprints at
  FOU 10 and 20 (``floats.control.default_rudder_system`` / ``floats.fuzzy.fou_shift``);
- ``rmse_vs_fou_<course>``: median RMSE against FOU size, one line per wind config;
- ``rmse_diff_<course>``: median RMSE difference (best IT2 - T1) per wind config; green circle =
  significant improvement, red cross = significant loss, black hash = no significant change;
- ``course_<course>``: one trajectory per wind config (replicate 0, from kept traces) over the
  waypoints, T1 and IT2 at the chosen FOU side by side;
- ``rmse_by_wind_fou<F>``: median RMSE per wind config for every course, T1 and IT2 at FOU F.

Rendering is a list of independent :class:`FigureTask` s (a module-level function and its
arguments, all picklable) that :func:`render_figures` draws in parallel worker processes and
returns in task order; a new figure is a new task. Figures use fixed margins in inches (no
layout engine: constrained layout doubled every figure's drawing time) so that each file is
drawn once per format. Each format is a whole second drawing of the figure (matplotlib draws
every artist again for each file), so SVG, a third of the drawing time, is written only when
asked for (``FigureTask.svg``, ``FigurePool(svg=True)``, ``floats report --svg``). Each
process keeps a figure per kind and reuses what does not change between figures: figure
legends as pixels, text layouts and glyph bitmaps; each axis draws its ticks by part
(:class:`_ticks_batched`) (matplotlib's pixels all the same; see :func:`_write_png` and
:func:`warm_figures`).

matplotlib is imported inside the functions (the analysis package imports without it).
"""

from __future__ import annotations

import contextvars
import os
import threading
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from floats.analysis.cells import TEST_NAMES, Analysis
from floats.analysis.tables import fmt_fou

__all__ = [
    "FigureFile",
    "FigureTask",
    "course_figure",
    "draw_membership",
    "membership_curves",
    "membership_figure",
    "render_figures",
    "rmse_by_wind_figure",
    "rmse_diff_figure",
    "rmse_vs_fou_figure",
]

DPI = 110
# Titles at the axes' top (matplotlib's default place), given explicitly: a title left to
# matplotlib is re-placed at every draw, measuring every tick label of its y axis to see
# whether an offset text is in its way (none is, in these figures); that was a seventh of
# the report's drawing time
TITLE_Y = 1.0


@dataclass(frozen=True)
class FigureFile:
    """A written figure: ``png`` and ``svg`` paths (``svg`` None when not asked for), and the
    caption the report shows."""

    name: str
    title: str
    caption: str
    png: Path
    svg: Path | None = None


# whether _save writes an SVG besides the PNG: set by FigureTask.run for the figure it draws
_WRITE_SVG: contextvars.ContextVar[bool] = contextvars.ContextVar("floats_figure_svg",
                                                                 default=False)


@dataclass(frozen=True)
class FigureTask:
    """One figure to draw: ``func(*args, **kwargs) -> FigureFile | None``. ``func`` must be a
    module-level function and the arguments picklable (tasks run in worker processes).
    ``svg``: write the SVG too (a :class:`FigurePool` sets it on what it is given)."""

    name: str
    func: Callable
    args: tuple = ()
    kwargs: Mapping = field(default_factory=dict)
    svg: bool = False

    def run(self) -> FigureFile | None:
        token = _WRITE_SVG.set(self.svg)
        try:
            return self.func(*self.args, **dict(self.kwargs))
        finally:
            _WRITE_SVG.reset(token)


# ---- parallel rendering ------------------------------------------------------------------------


def _import_for_drawing() -> None:
    """Import matplotlib's Agg backend and figure code in a process that only draws figures
    (the figure pool's forkserver and workers), without the property tables of its
    docstrings: as each Artist class is made (lines, texts, patches, axes...), matplotlib
    writes its ``set`` method's docstring, a table of every property read from every
    setter's docstring (``matplotlib.artist.kwdoc``), which was a third of its import (0.44
    -> 0.30 CPU-s measured, docs/report.md); no figure process shows a docstring. While this
    imports, ``kwdoc`` answers ``""``; it is put back after. A process that has matplotlib's
    figure code already (a figure drawn in the main process, where a user may ask for
    ``help``) is left as it is."""
    import sys

    import matplotlib

    matplotlib.use("Agg")
    if "matplotlib.figure" not in sys.modules:
        import matplotlib.artist as artist

        kwdoc = getattr(artist, "kwdoc", None)
        if kwdoc is not None:
            artist.kwdoc = lambda cls: ""
        try:
            import matplotlib.figure  # noqa: F401 - every Artist class made here
        finally:
            if kwdoc is not None:
                artist.kwdoc = kwdoc
    import matplotlib.backends.backend_agg  # noqa: F401 - loaded before the first task
    import matplotlib.backends.backend_svg  # noqa: F401


def _worker_init() -> None:
    import gc
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C reaches the main process only
    signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGTERM})  # blocked in the forkserver
    _import_for_drawing()
    gc.set_threshold(20_000, 20, 20)  # a figure's many short-lived objects: fewer collections


def _run_task(task: FigureTask) -> FigureFile | None:
    return task.run()


def warm_process() -> None:
    """Make this process ready to fork figure workers from (the forkserver's preload,
    :mod:`floats.analysis._figure_warm`, and the first forked worker, :mod:`._forked`):
    matplotlib imported (:func:`_import_for_drawing`), one small figure with text drawn to PNG
    (font files, glyph caches, mathtext's parser; not SVG, which only ``--svg`` reports write:
    its first use is each worker's), then one figure of every kind (:func:`warm_figures`);
    every worker forked from here then starts warm instead of paying that itself. The garbage
    collector is off meanwhile and then freezes what is there (``gc.freeze``, with no
    collection first: the imports left little garbage, and a pass over them was 0.05 of the
    ~1 CPU-s): the workers' collections never walk these objects, nor copy the pages they
    share with this process. Ctrl-C is ignored while warming. Best effort: a failure is
    ignored (workers then warm up on their first figure)."""
    import gc
    import signal

    gc.disable()
    try:
        old = signal.signal(signal.SIGINT, signal.SIG_IGN)
    except ValueError:  # not the main thread
        old = None
    try:
        import io
        import tempfile

        _import_for_drawing()  # matplotlib without its docstrings' property tables
        import floats.analysis.report  # noqa: F401 - what the tasks run
        import floats.analysis.variants  # noqa: F401

        fig = _new_figure(2.0, 1.5, left=0.5, bottom=0.4)
        ax = fig.add_subplot()
        ax.plot([0.0, 1.0], [0.0, 1.0], "o-", label="warm")
        ax.plot([0.5], [0.5], marker="$\\#$", ls="none")  # mathtext's parser
        ax.fill_between(np.array([0.0, 1.0]), 0.0, 0.5, alpha=0.25)
        ax.set_title("warm")
        ax.legend()
        ax.grid(alpha=0.3)
        fig.savefig(io.BytesIO(), format="png", dpi=110)
        with tempfile.TemporaryDirectory(prefix="floats-warm-") as tmp:
            warm_figures(tmp)  # a figure of each kind kept, legends and glyphs cached
    except Exception:  # noqa: BLE001 - warming is an optimisation only
        pass
    finally:
        if old is not None:
            signal.signal(signal.SIGINT, old)
    gc.enable()
    gc.freeze()


_PRELOAD = ["floats.analysis._figure_warm"]


def _mp_context():
    """``forkserver`` where available: a fresh process that imports matplotlib and floats'
    figure code and warms their caches once (:mod:`floats.analysis._figure_warm`), from which
    every worker is forked ready to draw (forked from this process, each worker would import
    matplotlib itself). When the forkserver already runs (the experiment rig started it, with
    its own preload), the workers fork from it and import matplotlib in their initializer.
    Else ``spawn``."""
    import multiprocessing as mp

    if "forkserver" not in mp.get_all_start_methods():  # pragma: no cover - not POSIX
        return mp.get_context("spawn")
    from multiprocessing import forkserver

    ctx = mp.get_context("forkserver")
    if getattr(forkserver._forkserver, "_forkserver_pid", None) is None:
        ctx.set_forkserver_preload(_PRELOAD)
    return ctx


def _ensure_forkserver() -> None:
    """Start the forkserver with SIGINT blocked (``floats._forkserver``): a Ctrl-C while it
    preloads is dropped there instead of printing a traceback from the forkserver. Best
    effort."""
    import multiprocessing as mp

    if "forkserver" not in mp.get_all_start_methods():  # pragma: no cover - not POSIX
        return
    from floats._forkserver import start_forkserver

    try:
        start_forkserver()
    except Exception:  # noqa: BLE001 - the pool starts it itself then
        pass


def default_figure_workers() -> int:
    """``FLOATS_REPORT_WORKERS`` if set, else the cores this process may use."""
    env = os.environ.get("FLOATS_REPORT_WORKERS", "").strip()
    if env.isdigit() and int(env) >= 1:
        return int(env)
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


class FigurePool:
    """Worker processes for figures, started early (``start()``) so that they are ready when
    the first figure can be drawn. ``workers <= 1`` draws in-process. Starting does not block:
    the workers are started by a thread (:class:`_Dispatcher`), and tasks submitted before they
    are up wait in a queue. ``svg``: every figure submitted is written as SVG too."""

    def __init__(self, workers: int | None = None, *, svg: bool = False):
        self.workers = default_figure_workers() if workers is None else max(1, int(workers))
        self.svg = bool(svg)
        self._pool = None

    def start(self) -> FigurePool:
        if self.workers > 1 and self._pool is None:
            forked = None
            from floats.analysis import _forked

            if _forked.can_fork():  # the workers forked from here, at once (no thread yet)
                try:
                    forked = _forked.start(self.workers, warm_process, _worker_init)
                except OSError:  # no fork now (out of processes or memory): the forkserver
                    forked = None
            self._pool = _Dispatcher(self.workers, forked)
        return self

    def submit(self, task: FigureTask):
        if task.svg != self.svg:
            from dataclasses import replace

            task = replace(task, svg=self.svg)
        if self._pool is None:
            from concurrent.futures import Future

            fut: Future = Future()
            try:
                fut.set_result(task.run())
            except BaseException as exc:  # noqa: BLE001 - re-raised by fut.result()
                fut.set_exception(exc)
            return fut
        return self._pool.submit(task)

    def close(self, cancel: bool = False) -> None:
        if self._pool is not None:
            self._pool.close(cancel)
            self._pool = None

    def __enter__(self) -> FigurePool:
        return self.start()

    def __exit__(self, exc_type, exc, tb) -> None:
        self.close(cancel=exc_type is not None)


def _task_kind(task: FigureTask) -> tuple:
    """What a task draws: its function (the figures of one function share a kept figure,
    text layouts, glyphs and legend pixels in the process that draws them)."""
    func = task.func
    return (getattr(func, "__module__", None), getattr(func, "__qualname__", repr(func)))


class _Lanes:
    """Which figure worker draws which task (bookkeeping only, no processes). Tasks of one
    kind (:func:`_task_kind`) go to one worker, so that what a process keeps per kind (its
    figure with its ticks, text layouts, glyphs, legend pixels) is made once, not in every
    worker (the paper report's figure workers: 3.49 CPU-s in all before, 3.42 since, means of
    4 alternating rounds; two processes drawing every other figure of it spent 3.57-3.60
    CPU-s, split by kind 3.22-3.43). A kind goes, when first seen, to the worker given the
    fewest tasks so far. Each worker has at most ``in_flight`` tasks at a time (the next is
    there when one ends); the others wait, in submission order per worker; a worker with
    none of its own waiting and nothing to draw takes the last waiting task of the worker
    with the most waiting, so that none idles while tasks wait. A worker that ended
    (:meth:`retire`) takes no more: what waited for it, and its kinds, go to another."""

    def __init__(self, workers: int, in_flight: int = 2):
        from collections import deque

        self.waiting = [deque() for _ in range(workers)]
        self.busy = [0] * workers
        self.in_flight = in_flight
        self._given = [0] * workers
        self._lane_of: dict = {}
        self._live = list(range(workers))

    def add(self, task: FigureTask, item) -> int | None:
        """Queue ``item`` (``task`` and what goes with it) and say for which worker (None:
        every worker has ended; nothing is queued)."""
        if not self._live:
            return None
        kind = _task_kind(task)
        lane = self._lane_of.get(kind)
        if lane is None:
            lane = self._lane_of[kind] = min(self._live, key=self._given.__getitem__)
        self._given[lane] += 1
        self.waiting[lane].append(item)
        return lane

    def ready(self) -> list[tuple[int, object]]:
        """``(worker, item)`` to start now (each counted busy until :meth:`done`)."""
        out = []
        for lane in self._live:  # each worker its own kinds' first
            queue = self.waiting[lane]
            while self.busy[lane] < self.in_flight and queue:
                self.busy[lane] += 1
                out.append((lane, queue.popleft()))
        for lane in self._live:  # then an idle one takes another's last
            if self.busy[lane] == 0 and not self.waiting[lane] and any(self.waiting):
                self.busy[lane] += 1
                out.append((lane, max(self.waiting, key=len).pop()))
        return out

    def done(self, lane: int) -> None:
        self.busy[lane] -= 1

    def retire(self, lane: int) -> list:
        """Worker ``lane`` has ended: its waiting items and kinds go to the live worker given
        the fewest; returned (no longer waiting) when no worker is left."""
        if lane not in self._live:
            return []
        self._live.remove(lane)
        items = list(self.waiting[lane])
        self.waiting[lane].clear()
        if not self._live:
            return items
        heir = min(self._live, key=self._given.__getitem__)
        for kind, at in self._lane_of.items():
            if at == lane:
                self._lane_of[kind] = heir
        self._given[heir] += len(items)
        self.waiting[heir].extend(items)
        return []

    def drain(self) -> list:
        """Every waiting item, no longer waiting."""
        out = [item for queue in self.waiting for item in queue]
        for queue in self.waiting:
            queue.clear()
        return out

    def idle(self) -> bool:
        return not any(self.waiting) and not any(self.busy)


class _Dispatcher:
    """The figure workers and a thread that hands them tasks (:class:`_Lanes` says which worker
    draws which). The workers are ``forked`` (:mod:`floats.analysis._forked`: forked from this
    process as the pool starts, warming while the main process reads the runs) or, when None,
    each a one-process pool forked from multiprocessing's forkserver, created by the thread:
    starting one waits until the forkserver has finished its preload (most of a second)."""

    def __init__(self, workers: int, forked: list | None = None):
        import queue

        self._events: queue.SimpleQueue = queue.SimpleQueue()
        self._cancel = False
        self.forked = forked is not None  # (which way the workers were started)
        self._thread = threading.Thread(target=self._run, args=(workers, forked), daemon=True,
                                        name="floats-figure-pool")
        self._thread.start()

    def submit(self, task: FigureTask):
        from concurrent.futures import Future

        fut: Future = Future()
        self._events.put(("task", task, fut))
        return fut

    def _run(self, workers: int, forked: list | None) -> None:
        from concurrent.futures import ProcessPoolExecutor

        pools: list = list(forked or ())  # (each with submit(fn, task) and shutdown)
        error = None
        try:
            if not forked:
                ctx = _mp_context()
                if ctx.get_start_method() == "forkserver":
                    _ensure_forkserver()
                for _ in range(workers):
                    pools.append(ProcessPoolExecutor(max_workers=1, mp_context=ctx,
                                                     initializer=_worker_init))
                    pools[-1].submit(os.getpid)  # start every worker now, not on demand
        except BaseException as exc:  # noqa: BLE001 - every task then fails with it
            error = exc
        lanes = _Lanes(max(1, len(pools)))
        from concurrent.futures.process import BrokenProcessPool

        from floats.analysis._forked import WorkerEnded

        ended = (BrokenProcessPool, WorkerEnded)  # a worker process is gone
        last_end: list = []

        def done(inner, outer, lane) -> None:  # (in the worker pool's own thread)
            _copy_result(inner, outer)
            gone = not inner.cancelled() and isinstance(inner.exception(), ended)
            self._events.put(("done", lane, inner.exception() if gone else None))

        def start(lane: int, task: FigureTask, fut) -> bool:
            if self._cancel or not fut.set_running_or_notify_cancel():
                fut.cancel()
                return False
            try:
                if error is not None:
                    raise error
                inner = pools[lane].submit(_run_task, task)
            except BaseException as exc:  # noqa: BLE001 - re-raised by fut.result()
                fut.set_exception(exc)
                if isinstance(exc, ended):
                    retire(lane, exc)
                return False
            inner.add_done_callback(lambda f, outer=fut, lane=lane: done(f, outer, lane))
            return True

        def retire(lane: int, exc: BaseException) -> None:
            last_end[:] = [exc]
            for _, fut in lanes.retire(lane):  # no worker left: what waited fails with it
                if fut.set_running_or_notify_cancel():
                    fut.set_exception(exc)

        closing = False
        try:
            while True:
                event = self._events.get()
                if event[0] == "task":
                    if lanes.add(event[1], event[1:]) is None:  # every worker has ended
                        if event[2].set_running_or_notify_cancel():
                            event[2].set_exception(last_end[0])
                elif event[0] == "done":
                    lanes.done(event[1])
                    if event[2] is not None:
                        retire(event[1], event[2])
                else:  # close
                    closing = True
                    if self._cancel:  # what has not started never will
                        for _, fut in lanes.drain():
                            fut.cancel()
                while batch := lanes.ready():
                    for lane, (task, fut) in batch:
                        if not start(lane, task, fut):
                            lanes.done(lane)
                if closing and lanes.idle():
                    break
        finally:
            for _, fut in lanes.drain():  # (only when the loop itself failed)
                fut.cancel()
            if forked:  # (every worker's input closed first: the first reaps the others)
                from floats.analysis import _forked

                _forked.shutdown(pools)
            else:
                for pool in pools:
                    pool.shutdown(wait=True, cancel_futures=self._cancel)

    def close(self, cancel: bool = False) -> None:
        self._cancel = cancel
        self._events.put(("close",))
        self._thread.join()


def _copy_result(inner, outer) -> None:
    from concurrent.futures import CancelledError

    if inner.cancelled():
        outer.set_exception(CancelledError())
    elif inner.exception() is not None:
        outer.set_exception(inner.exception())
    else:
        outer.set_result(inner.result())


def render_figures(tasks: Sequence[FigureTask], *, pool: FigurePool | None = None,
                   workers: int | None = None, on_done: Callable[[str], None] | None = None,
                   futures: Mapping | None = None, svg: bool = False,
                   ) -> list[FigureFile | None]:
    """Draw ``tasks`` (in parallel when ``pool``/``workers`` allow) and return their results in
    task order; ``on_done(name)`` is called as each finishes. ``futures`` maps task names to
    futures already submitted to ``pool`` (e.g. a figure that needs no statistics, started
    early). ``svg`` (without ``pool``): write SVGs too."""
    from concurrent.futures import as_completed

    own = pool is None
    pool = FigurePool(workers, svg=svg).start() if own else pool
    try:
        futs = {}
        for t in tasks:
            fut = (futures or {}).get(t.name) or pool.submit(t)
            futs[fut] = t.name
        results = {}
        for fut in as_completed(futs):
            results[futs[fut]] = fut.result()
            if on_done is not None:
                on_done(futs[fut])
        return [results[t.name] for t in tasks]
    finally:
        if own:
            pool.close()


# ---- drawing helpers -------------------------------------------------------------------------


def _new_figure(width_in: float, height_in: float, **margins):
    """A figure with fixed margins in inches (``left``, ``right``, ``bottom``, ``top``, and
    ``wspace`` / ``hspace`` as fractions), which draws in half the time of a layout engine;
    with no margins given, constrained layout (for figures not tuned to fixed margins)."""
    from matplotlib.figure import Figure

    if not margins:
        return Figure(figsize=(width_in, height_in), layout="constrained")
    m = {"left": 0.75, "right": 0.2, "bottom": 0.55, "top": 0.4, "wspace": 0.15,
         "hspace": 0.2, **margins}
    fig = Figure(figsize=(width_in, height_in))
    fig.subplots_adjust(left=m["left"] / width_in, right=1.0 - m["right"] / width_in,
                        bottom=m["bottom"] / height_in, top=1.0 - m["top"] / height_in,
                        wspace=m["wspace"], hspace=m["hspace"])
    return fig


# One figure per kind and size is kept per process and reused for the next figure of that kind
# (:func:`_figure`): its axes are cleared but keep their tick objects (creating ticks, each a
# few lines and texts, was a quarter of the drawing time), and its Agg canvas keeps its
# renderer, whose text metrics are then cached across figures. A reused figure writes the
# same bytes as a fresh one (tests/analysis/test_report_speed.py), provided that a figure
# function drawing on it sets the same properties on every figure of its kind (the reset,
# :func:`_clear_figure`, undoes what these functions add and change: artists, texts, data
# limits, limits, scales, colour cycles; not e.g. an aspect ratio). ``REUSE_FIGURES = False``
# draws every figure on a new one.
REUSE_FIGURES = True
_LOCAL = threading.local()  # the kept figures of this thread (a figure is not thread-safe)


def _kept() -> dict:
    kept = getattr(_LOCAL, "figures", None)
    if kept is None:
        kept = _LOCAL.figures = {}
    return kept


def _figure(width_in: float, height_in: float, margins: Mapping, *, grid: tuple | None = None,
            **subplots_kw):
    """``(fig, axes)``: a figure of fixed margins (:func:`_new_figure`) with one axes
    (``grid`` None) or ``fig.subplots(*grid, **subplots_kw)``; the kept figure of these
    arguments, cleared, when there is one (:data:`REUSE_FIGURES`)."""
    key = (width_in, height_in, tuple(sorted(margins.items())), grid,
           tuple(sorted(subplots_kw.items())))
    kept = _kept().get(key) if REUSE_FIGURES else None
    if kept is not None:
        fig, axes = kept
        _clear_figure(fig)
        return fig, axes
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    fig = _new_figure(width_in, height_in, **margins)
    FigureCanvasAgg(fig)  # its own canvas: the renderer (and its text cache) is kept
    axes = fig.add_subplot() if grid is None else fig.subplots(*grid, **subplots_kw)
    if REUSE_FIGURES:
        _kept()[key] = (fig, axes)
    return fig, axes


def _clear_figure(fig) -> None:
    """Back to the state of a new figure of the same layout, for the figure functions here
    (which set the same properties on every figure of a kind): figure legends and texts
    removed, and per axes what those functions add or change undone: its artists and legend
    removed, title and axis labels emptied, the data limits forgotten, both axes back to
    linear scale (new locators and formatters) and limits (0, 1) autoscaled, the colour
    cycles restarted. The axes keep their tick objects (making ticks was a quarter of the
    drawing time; each draw sets their positions and labels) and their patch, to which the
    ticks' gridlines clip (``cla`` would make all of these again, at a sixth of a figure's
    drawing time)."""
    from matplotlib.axes._base import _process_plot_var_args
    from matplotlib.transforms import Bbox

    for artist in [*fig.legends, *fig.texts]:
        artist.remove()
    fig._suptitle = None
    for ax in fig.axes:
        spares = ax.__dict__.setdefault("_floats_spare_lines", {})
        for artist in list(ax._children):
            artist.remove()
            key = artist.__dict__.get("_floats_plot_key")
            if key is not None:  # a line of :func:`_plot`, kept for the next of its kind
                spares.setdefault(key, []).append(artist)
        if ax.legend_ is not None:
            ax.legend_.remove()
        for text in (ax.title, ax._left_title, ax._right_title, ax.xaxis.label,
                     ax.yaxis.label):
            text.set_text("")
        ax.dataLim.set_points(Bbox.null().get_points())
        ax.ignore_existing_data_limits = True
        ax._get_lines = _process_plot_var_args()
        ax._get_patches_for_fill = _process_plot_var_args("Polygon")
        for axis in (ax.xaxis, ax.yaxis):
            axis._set_scale("linear")
    for ax in fig.axes:  # limits after every axes is reset (shared axes follow each other)
        ax.set_xlim(0, 1, auto=True)
        ax.set_ylim(0, 1, auto=True)
        ax._request_autoscale_view()


REUSE_LINES = True  # False: every line of _plot made anew by Axes.plot


def _plot(ax, x, y, fmt: str | None = None, **kwargs):
    """``ax.plot(x, y[, fmt], **kwargs)`` for one line of 1-D ``x`` and ``y``, returning it; on a
    kept figure (:func:`_figure`), a line an earlier figure of its kind drew with the same
    format and property names is set to these values and added again instead of a new one
    (making a line and adding it was a sixth of the report's drawing, most of it the
    ``Line2D`` constructor's setters and its clip path, which the reused line keeps: the
    axes' own patch). What ``Axes.plot`` sets on a new line is set on the reused one: the
    format's line style, marker and colour, then the keyword arguments (their names
    normalised), the label (None when not given: the axes then names it ``_childN``), the
    data; the rest of its properties are a new line's defaults, which no figure here
    changes after the line is made. ``color`` must be given (else ``Axes.plot`` would take
    the colour cycle's next: then it is called)."""
    from matplotlib import cbook
    from matplotlib import lines as mlines

    kwargs = cbook.normalize_kwargs(kwargs, mlines.Line2D)
    key = (fmt, tuple(sorted(kwargs)))
    spares = ax.__dict__.get("_floats_spare_lines", {}).get(key) if REUSE_LINES else None
    x, y = np.atleast_1d(x), np.atleast_1d(y)
    if not spares or "color" not in kwargs or x.ndim != 1 or y.shape != x.shape:
        line, = ax.plot(x, y, fmt, **kwargs) if fmt is not None else ax.plot(x, y, **kwargs)
        line._floats_plot_key = key
        return line
    from matplotlib.axes._base import _process_plot_format

    line = spares.pop()
    props = {}
    if fmt is not None:
        props.update((k, v) for k, v in zip(("linestyle", "marker", "color"),
                                            _process_plot_format(fmt)) if v is not None)
    props.update(kwargs)
    props["label"] = kwargs.get("label")
    ax.xaxis.update_units(x)
    ax.yaxis.update_units(y)
    line.set_data(x, y)
    line.set(**props)
    ax.add_line(line)
    ax._request_autoscale_view("x")
    ax._request_autoscale_view("y")
    return line


def _grid(ax, **kwargs) -> None:
    """``ax.grid(**kwargs)``, once per axes: a kept figure's axes keep their grid (the reset,
    :func:`_clear_figure`, leaves it, and new ticks take it from the axis), so setting it
    again for every figure of a kind (a pass over every tick object) changes nothing."""
    if ax.__dict__.get("_floats_grid") != kwargs:
        ax.grid(**kwargs)
        ax._floats_grid = dict(kwargs)


def _save(fig, out_dir: Path, name: str, title: str, caption: str) -> FigureFile:
    """Write ``name.png``, and ``name.svg`` when the task asks for it (else an SVG left by an
    earlier report is removed: it would show older data). A legend given to
    :func:`_figure_legend` is drawn in the PNG from its kept pixels (:func:`_write_png`)."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    png = out_dir / f"{name}.png"
    svg = out_dir / f"{name}.svg"
    write_svg = _WRITE_SVG.get()
    import matplotlib

    legend = fig.__dict__.pop("_floats_legend", None)
    if fig.get_layout_engine() is not None:  # a layout engine places the legend too
        _add_legend(fig, legend)
        legend = None
    # stable ids (same data, same SVG); SVG text as <text> (not one path per glyph) and light
    # PNG compression: together an eighth of the report's drawing time, files 10% larger
    with matplotlib.rc_context({"svg.hashsalt": "floats", "svg.fonttype": "none"}), \
            _ticks_once(fig), _layouts_kept(), _ticks_batched(fig):
        if FAST_PNG:
            drawn = _write_png(fig, png, legend)
        else:  # matplotlib's own way (the reference of the tests)
            _add_legend(fig, legend)
            drawn = True
            fig.savefig(png, dpi=DPI, metadata={"Software": None},
                        pil_kwargs={"compress_level": 1})
        if write_svg:
            _add_legend(fig, None if drawn else legend)
            fig.savefig(svg, metadata={"Date": None, "Creator": None})
    if not write_svg:
        svg.unlink(missing_ok=True)
    return FigureFile(name, title, caption, png, svg if write_svg else None)


TICKS_ONCE = True  # False: matplotlib computes every axis' ticks twice per draw, as it does


class _ticks_once:  # noqa: N801 - a context manager
    """While ``fig`` is drawn, each axis computes its ticks and their labels' boxes once per
    view interval (and renderer and axes position): matplotlib's ``Axis.draw`` does it, then
    again to place the axis label (``_get_tick_boxes_siblings``: the same ticks, the same
    boxes), a tenth of a figure's drawing time. Nothing drawn changes (the second computation
    sets every tick as the first did)."""

    def __init__(self, fig):
        # (not with a layout engine: it measures the ticks, then moves the axes)
        from matplotlib.axis import Axis

        known = all(hasattr(Axis, m) for m in ("_update_ticks", "_get_ticklabel_bboxes"))
        self.axes = [a for ax in fig.axes for a in (ax.xaxis, ax.yaxis)] \
            if TICKS_ONCE and known and fig.get_layout_engine() is None else []

    def __enter__(self):
        for axis in self.axes:
            axis._update_ticks, axis._get_ticklabel_bboxes = _once(axis)
        return self

    def __exit__(self, *exc):
        for axis in self.axes:
            axis.__dict__.pop("_update_ticks", None)
            axis.__dict__.pop("_get_ticklabel_bboxes", None)


def _once(axis):
    cls = type(axis)
    ticks_memo: dict = {}
    boxes_memo: dict = {}

    def update_ticks():
        key = tuple(axis.get_view_interval().tolist())
        if key not in ticks_memo:
            ticks_memo.clear()
            ticks_memo[key] = cls._update_ticks(axis)
        return ticks_memo[key]

    def ticklabel_bboxes(ticks, renderer):
        key = (tuple(axis.get_view_interval().tolist()), id(renderer),
               axis.axes.get_position().bounds, tuple(id(t) for t in ticks))
        if key not in boxes_memo:
            boxes_memo.clear()
            boxes_memo[key] = (ticks, cls._get_ticklabel_bboxes(axis, ticks, renderer))
        return boxes_memo[key][1]

    return update_ticks, ticklabel_bboxes


BATCH_TICKS = True  # False: every tick drawn by matplotlib's Tick.draw, as it does


class _ticks_batched:  # noqa: N801 - a context manager
    """While ``fig`` is drawn to PNG, each axis draws its ticks' parts by kind instead of tick
    by tick (:func:`_batched_draw`): the visible gridlines as one line (NaN-separated: one
    ``draw_path``), the tick marks as one line of markers per side (one ``draw_markers``),
    then the labels, each by its own ``Text.draw``. matplotlib's ``Tick.draw`` draws five
    artists per tick, each with its own graphics context, path and transform: with 1,516
    ticks in the report's figures, half of the axes' drawing time. The pixels are the same
    (tests: every figure kind against matplotlib's own drawing) as long as two ticks' parts
    do not overlap (ticks closer than two pixels), as they do not in a readable axis; an
    axis in a state this does not reproduce (another renderer, as for SVG, a transform that
    is not affine, units, dashed grid lines, parts whose styles differ between ticks, more
    than 40 ticks) is drawn by matplotlib."""

    def __init__(self, fig):
        self.axes = ([a for ax in fig.axes for a in (ax.xaxis, ax.yaxis)]
                     if BATCH_TICKS and _batchable() else [])

    def __enter__(self):
        for axis in self.axes:
            axis.draw = _batched_draw(axis)
        return self

    def __exit__(self, *exc):
        for axis in self.axes:
            axis.__dict__.pop("draw", None)


_BATCHABLE: list[bool] = []
# the matplotlib internals the batched drawing reads (matplotlib 3.11, which the tests draw
# with, has them all; an older one may not: its axes are drawn by matplotlib)
_LINE_ATTRS = ("_sketch", "_path_effects", "_rasterized", "_agg_filter", "_markevery",
               "_drawstyle", "_color", "_alpha", "_linewidth", "_linestyle", "_dash_pattern",
               "_gapcolor", "_marker", "_markersize", "_markeredgewidth", "_markeredgecolor",
               "_markerfacecolor", "_markerfacecoloralt", "_antialiased", "_dashcapstyle",
               "_dashjoinstyle", "_solidcapstyle", "_solidjoinstyle", "_snap", "_clipon",
               "clipbox", "_clippath", "_url", "_gid", "_transform", "_xorig", "_yorig")
_TEXT_ATTRS = ("_bbox_patch", "_x", "_y", "_url", "_antialiased", "_clipon", "clipbox",
               "_clippath", "_fontproperties", "_preprocess_math", "_get_layout",
               "_set_gc_clip")
_AXIS_ATTRS = ("_update_ticks", "_get_ticklabel_bboxes", "_update_label_position",
               "_update_offset_text_position", "get_converter")


def _batchable() -> bool:
    """Whether this matplotlib has every internal :func:`_batched_draw` reads (checked once
    per process): with another version's internals, every axis is drawn by matplotlib."""
    if not _BATCHABLE:
        from matplotlib.axis import Axis, Tick
        from matplotlib.lines import Line2D
        from matplotlib.text import Text

        try:
            line, text = Line2D([0], [0]), Text(0, 0, "0")
            tick = Tick.__init__.__code__.co_names
            ok = (all(hasattr(line, a) for a in _LINE_ATTRS)
                  and all(hasattr(text, a) for a in _TEXT_ATTRS)
                  and all(hasattr(Axis, a) for a in _AXIS_ATTRS)
                  and hasattr(line._marker, "get_marker") and "_loc" in tick)
        except Exception:  # noqa: BLE001 - any surprise: matplotlib draws
            ok = False
        _BATCHABLE.append(ok)
    return _BATCHABLE[0]


_MAX_BATCHED_TICKS = 40  # a longer NaN-separated line would be simplified by Agg (128 points)


def _line_style(line):
    """What a tick part's drawing depends on besides its data, or None (not reproduced)."""
    if (line._sketch is not None or line._path_effects or line._rasterized
            or line._agg_filter is not None or line._markevery is not None
            or line._drawstyle != "default"):
        return None
    return (line._color, line._alpha, line._linewidth, line._linestyle, line._dash_pattern,
            line._gapcolor, line._marker.get_marker(), line._marker.get_fillstyle(),
            line._markersize, line._markeredgewidth, line._markeredgecolor,
            line._markerfacecolor, line._markerfacecoloralt, line._antialiased,
            line._dashcapstyle, line._dashjoinstyle, line._solidcapstyle,
            line._solidjoinstyle, line._snap, line._clipon, id(line.clipbox),
            id(line._clippath), line._url, line._gid, id(line._transform))


def _redraw(first, name: str, locs, along, renderer, gap: bool) -> bool:
    """Draw ``first`` (a tick part of an axis ``name``, ``"x"`` or ``"y"``) with the data of
    every tick at ``locs``: ``along`` is the part's data in the other coordinate (a grid
    line's 0 and 1, a tick mark's 0 or 1; False, nothing drawn, when ``first``'s is not
    that), ``gap`` separates the ticks' pieces by NaN."""
    xo, yo = first._xorig, first._yorig
    other = yo if name == "x" else xo
    if len(other) != len(along) or any(float(a) != b for a, b in zip(other, along)):
        return False
    n = len(along) + gap
    pos = np.repeat(np.asarray(locs, float), n)
    cross = np.tile(np.r_[along, [np.nan]] if gap else np.asarray(along, float), len(locs))
    if gap:
        pos, cross = pos[:-1], cross[:-1]
    try:
        if name == "x":
            first.set_data(pos, cross)
        else:
            first.set_data(cross, pos)
        first.draw(renderer)
    finally:
        first.set_data(xo, yo)
    return True


def _batched_draw(axis):
    """``axis.draw`` for :class:`_ticks_batched`: matplotlib's ``Axis.draw`` with the ticks
    drawn by part."""
    from matplotlib.backends.backend_agg import RendererAgg

    cls_draw = type(axis).draw
    ax = axis.axes

    def draw(renderer):
        if (type(renderer) is not RendererAgg or type(axis).draw is not cls_draw
                or not axis.get_visible() or axis.get_rasterized()
                or axis.get_agg_filter() is not None or ax.name != "rectilinear"
                or ax.xaxis.get_converter() is not None
                or ax.yaxis.get_converter() is not None):
            return cls_draw(axis, renderer)
        renderer.open_group("matplotlib.axis", gid=axis.get_gid())
        ticks = axis._update_ticks()
        tlb1, tlb2 = axis._get_ticklabel_bboxes(ticks, renderer)
        _draw_ticks([t for t in ticks if t.get_visible()], axis.axis_name, renderer)
        axis._update_label_position(renderer)
        axis.label.draw(renderer)
        axis._update_offset_text_position(tlb1, tlb2)
        axis.offsetText.set_text(axis.major.formatter.get_offset())
        axis.offsetText.draw(renderer)
        renderer.close_group("matplotlib.axis")
        axis.stale = False

    return draw


def _draw_ticks(ticks, name: str, renderer) -> None:
    """The ticks' parts by kind (grid lines, tick marks on each side, labels on each side),
    or tick by tick (``Tick.draw``) when a kind cannot be drawn as one."""
    if not ticks:
        return
    if len(ticks) > _MAX_BATCHED_TICKS or name not in ("x", "y"):
        for tick in ticks:
            tick.draw(renderer)
        return
    locs = [t._loc for t in ticks]
    plans = []
    for part, along, gap in (("gridline", (0.0, 1.0), True), ("tick1line", (0.0,), False),
                             ("tick2line", (1.0,), False)):
        lines = [getattr(t, part) for t in ticks]
        shown = [i for i, line in enumerate(lines) if line.get_visible()]
        plans.append(([lines[i] for i in shown], [locs[i] for i in shown], along, gap))
    for lines, at, along, gap in plans:
        if lines and not _redraw_checked(lines, name, at, along, renderer, gap):
            for line in lines:
                line.draw(renderer)
    _draw_labels([t.label1 for t in ticks], renderer)
    _draw_labels([t.label2 for t in ticks], renderer)
    for tick in ticks:
        tick.stale = False


def _draw_labels(labels, renderer) -> None:
    """``label.draw(renderer)`` for each of ``labels`` (an axis' tick labels, in order), in
    ``Text.draw``'s steps for a plain text (its layout, its anchor through its transform, a
    graphics context of its colour, alpha, clip and snapping, one ``draw_text`` per line),
    with one graphics context for labels of one style; a label with a box, path effects,
    TeX, wrapping, rasterizing, a filter or a position that is not finite is drawn by
    ``Text.draw``."""
    from matplotlib import colors
    from matplotlib.text import Text

    gc = style = None
    canvash = renderer.get_canvas_width_height()[1]
    flip = renderer.flipy()
    try:
        for label in labels:
            if not label.get_visible() or label.get_text() == "":
                label._renderer = renderer
                continue
            if (type(label) is not Text or label._bbox_patch or label.get_path_effects()
                    or label.get_usetex() or label.get_wrap() or label.get_rasterized()
                    or label.get_agg_filter() is not None or np.ma.is_masked(label._x)
                    or np.ma.is_masked(label._y)):
                label.draw(renderer)
                continue
            posx = float(label.convert_xunits(label._x))
            posy = float(label.convert_yunits(label._y))
            posx, posy = label.get_transform().transform((posx, posy))
            if not (np.isfinite(posx) and np.isfinite(posy)):
                label.draw(renderer)  # (matplotlib's warning, or nothing)
                continue
            label._renderer = renderer
            _, info, _ = label._get_layout(renderer)
            key = (colors.to_rgba(label.get_color()), label.get_alpha(), label._url,
                   label._antialiased, label.get_snap(), label._clipon, id(label.clipbox),
                   id(label._clippath))
            if key != style:
                if gc is not None:
                    gc.restore()
                gc = renderer.new_gc()
                gc.set_foreground(key[0], isRGBA=True)
                gc.set_alpha(label.get_alpha())
                gc.set_url(label._url)
                gc.set_antialiased(label._antialiased)
                gc.set_snap(label.get_snap())
                label._set_gc_clip(gc)
                style = key
            angle = label.get_rotation()
            for line, _wad, (x, y) in info:
                x = x + posx
                y = y + posy
                if flip:
                    y = canvash - y
                clean_line, ismath = label._preprocess_math(line)
                renderer.draw_text(gc, x, y, clean_line, label._fontproperties, angle,
                                   ismath=ismath, mtext=label if len(info) == 1 else None)
            label.stale = False
    finally:
        if gc is not None:
            gc.restore()


def _redraw_checked(lines, name: str, locs, along, renderer, gap: bool) -> bool:
    """:func:`_redraw` of ``lines[0]`` if every line of ``lines`` has its style."""
    first = lines[0]
    try:
        style = _line_style(first)
        if style is None or any(_line_style(line) != style for line in lines[1:]):
            return False
    except (TypeError, ValueError):  # e.g. colours as arrays
        return False
    if not first.get_transform().is_affine:
        return False
    return _redraw(first, name, locs, along, renderer, gap)


# A text's layout (``Text._get_layout``: its lines' metrics, box and offsets from its anchor,
# in pixels, not depending on where the text is) is computed at every draw of every text, and
# twice for a tick label (its box places the axis label): a tenth of the drawing time. While
# :func:`_save` draws, the layouts are kept per process, by everything they are computed from
# (string, font, size, rotation, alignments, line spacing, dpi, renderer type, hinting), and
# a kept one is returned as a copy; wrapped, TeX and mathtext strings and texts whose transform
# rotates them are laid out by matplotlib every time. ``CACHE_LAYOUTS = False`` turns it off
# (the same bytes: tests).
CACHE_LAYOUTS = True
_LAYOUT_CACHE_MAX = 50_000


class _layouts_kept:  # noqa: N801 - a context manager
    """Text layouts kept while drawing (:data:`CACHE_LAYOUTS`), in this thread only."""

    def __enter__(self):
        self.before = getattr(_LOCAL, "layouts_on", None)
        if CACHE_LAYOUTS and _install_layout_memo():
            memo = getattr(_LOCAL, "layouts", None)
            if memo is None or len(memo) >= _LAYOUT_CACHE_MAX:
                memo = _LOCAL.layouts = {}
            _LOCAL.layouts_on = memo
        return self

    def __exit__(self, *exc):
        _LOCAL.layouts_on = self.before


def _install_layout_memo() -> bool:
    """Wrap ``matplotlib.text.Text._get_layout`` (once per process) with the memo of
    :class:`_layouts_kept`; inert outside it. False if this matplotlib has no such method."""
    from matplotlib.text import Text

    original = getattr(Text, "_get_layout", None)
    if original is None:
        return False
    if getattr(original, "_floats_memo", False):
        return True

    def _get_layout(self, renderer):
        memo = getattr(_LOCAL, "layouts_on", None)
        try:
            key = None if memo is None else _layout_key(self, renderer)
        except (AttributeError, TypeError):  # another matplotlib's internals: not kept
            key = None
        if key is None:
            return original(self, renderer)
        hit = memo.get(key)
        if hit is None:
            hit = memo[key] = original(self, renderer)
        bbox, info, descent = hit
        return bbox.frozen(), list(info), descent

    _get_layout._floats_memo = True
    _get_layout.__wrapped__ = original
    Text._get_layout = _get_layout
    return True


def _layout_key(text, renderer):
    """What ``text``'s layout is computed from, or None (laid out by matplotlib)."""
    import matplotlib

    s = text.get_text()
    if (text.get_wrap() or text.get_usetex() or text.get_transform_rotates_text()
            or (text.get_parse_math() and "$" in s)):
        return None
    prop = text.get_fontproperties()
    rc = matplotlib.rcParams
    return (s, type(renderer), getattr(renderer, "dpi", None),
            text.get_figure(root=True).dpi, tuple(prop.get_family()), prop.get_style(),
            prop.get_variant(), prop.get_weight(), prop.get_stretch(),
            prop.get_size_in_points(), prop.get_file(), prop.get_math_fontfamily(),
            text.get_rotation(), text.get_rotation_mode(), text.get_horizontalalignment(),
            text.get_verticalalignment(), text._get_multialignment(), text._linespacing,
            rc["text.hinting"], rc["text.kerning_factor"])


# ---- PNGs from the Agg buffer, figure legends from kept pixels ---------------------------------
#
# A figure legend outside the axes (on the figure's plain background) looks the same in every
# figure of a kind that has the same entries: its place depends only on the figure's size and
# its own. Its pixels are rendered once per process on an empty figure of the same size (the
# figure's background and the legend, nothing else) and kept; each figure is then drawn without
# the legend and the kept pixels are copied into its buffer, after checking that the figure
# drew nothing there (else the legend is drawn as an artist after all). Drawing the legend
# (layout and text of every entry) was a third of the drawing time of these figures.
# ``CACHE_LEGENDS = False`` draws every legend as an artist (the same bytes: tests).
CACHE_LEGENDS = True
# ``FAST_PNG = False``: PNGs by ``fig.savefig`` (no kept legends or text; the same bytes)
FAST_PNG = True


def _figure_legend(fig, handles, labels, **kwargs) -> None:
    """``fig.legend(handles, labels, **kwargs)``, deferred to :func:`_save`, which draws it
    from kept pixels when it can."""
    fig.__dict__["_floats_legend"] = (list(handles), list(labels), dict(kwargs))


def _add_legend(fig, legend) -> None:
    if legend is not None:
        handles, labels, kwargs = legend
        fig.legend(handles, labels, **kwargs)


_LINE_PROPS = ("get_color", "get_linestyle", "get_linewidth", "get_marker", "get_markersize",
               "get_markerfacecolor", "get_markeredgecolor", "get_markeredgewidth",
               "get_fillstyle", "get_drawstyle", "get_alpha", "get_dash_capstyle",
               "get_solid_capstyle", "get_dash_joinstyle", "get_solid_joinstyle",
               "get_antialiased", "get_visible")


def _legend_key(fig, legend):
    """What a figure legend's pixels depend on, or None (a handle other than a line)."""
    from matplotlib.lines import Line2D

    handles, labels, kwargs = legend
    if not all(type(h) is Line2D for h in handles):
        return None
    props = tuple((str(lab), tuple(repr(getattr(h, g)()) for g in _LINE_PROPS))
                  for h, lab in zip(handles, labels))
    return (tuple(fig.get_size_inches().tolist()), repr(fig.get_facecolor()), DPI, props,
            repr(sorted(kwargs.items())))


def _legend_pixels(fig, legend):
    """``(rows, cols, pixels, background)`` of the legend drawn alone on an empty figure of
    ``fig``'s size and colour, kept per process (None when it cannot be kept)."""
    key = _legend_key(fig, legend)
    if key is None:
        return None
    kept = getattr(_LOCAL, "legends", None)
    if kept is None:
        kept = _LOCAL.legends = {}
    if key not in kept:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure

        blank = Figure(figsize=fig.get_size_inches(), dpi=DPI, facecolor=fig.get_facecolor())
        canvas = FigureCanvasAgg(blank)
        _add_legend(blank, legend)
        canvas.draw()
        rgba = np.asarray(canvas.buffer_rgba())
        background = rgba[0, 0].copy()
        touched = (rgba != background).any(axis=2)
        rows, cols = np.flatnonzero(touched.any(axis=1)), np.flatnonzero(touched.any(axis=0))
        if not rows.size or touched[0, 0]:
            kept[key] = None
        else:
            rs = slice(max(rows[0] - 1, 0), rows[-1] + 2)
            cs = slice(max(cols[0] - 1, 0), cols[-1] + 2)
            kept[key] = (rs, cs, rgba[rs, cs].copy(), background)
    return kept[key]


# Text is matplotlib's largest cost after the axes (every tick label, title and annotation of
# every figure is laid out by FreeType and each glyph rendered). The Agg renderers of the kept
# figures draw plain text through :func:`_text_drawer`, which keeps per process what does not
# change between figures: a string's layout (by string, font and size) and each glyph's
# bitmap (by glyph, size and its position within a pixel, in FreeType's 1/64 pixel: a glyph
# one whole pixel further is the same bitmap one pixel further). The same calls and pixels as
# matplotlib 3.11's ``RendererAgg.draw_text``; other versions, mathtext and text not drawn by
# these renderers are left alone. ``CACHE_TEXT = False`` turns it off (the same bytes: tests).
CACHE_TEXT = True
_TEXT_CACHE_MAX = 200_000  # glyph bitmaps kept per process (small: ~100 bytes each)


def _text_caches() -> tuple[dict, dict]:
    """This process's (and thread's) text layouts and glyph bitmaps. A layout holds the
    FreeType fonts it was made with, which cannot be used in a forked process (matplotlib
    makes its fonts anew there): a process forked from one that kept layouts starts without
    them (the bitmaps, arrays keyed by the font's file and names, stay)."""
    kept = getattr(_LOCAL, "text", None)
    if kept is None or kept[0] != os.getpid():
        kept = _LOCAL.text = (os.getpid(), {}, kept[2] if kept is not None else {})
    return kept[1], kept[2]


def _forget_fonts() -> None:
    """In a forked process: drop what holds the parent's FreeType fonts, matplotlib's mathtext
    parses (its ``$\\#$`` markers) and this module's text layouts. A font reads its file through
    a descriptor the fork shares: two figure workers reading one font with it at once read
    each other's offsets ("FT_Load_Glyph ... invalid outline"). matplotlib empties its own font
    cache at a fork in the same way."""
    import sys

    kept = getattr(_LOCAL, "text", None)
    if kept is not None:
        kept[1].clear()
    mathtext = sys.modules.get("matplotlib.mathtext")
    cached = getattr(getattr(mathtext, "MathTextParser", None), "_parse_cached", None)
    if cached is not None and hasattr(cached, "cache_clear"):
        cached.cache_clear()


if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=_forget_fonts)


def _text_drawer(renderer):
    """A ``draw_text`` for ``renderer`` (a ``RendererAgg``) that reuses layouts and glyph
    bitmaps (:data:`CACHE_TEXT`), or None when this matplotlib's renderer is not the one it
    reproduces."""
    import math

    import matplotlib
    from matplotlib.backends import backend_agg

    if not (matplotlib.__version__.startswith("3.11.")
            and hasattr(backend_agg.RendererAgg, "_draw_text_glyphs_and_boxes")):
        return None
    original = renderer.draw_text
    from matplotlib.ft2font import RenderMode

    def draw_text(gc, x, y, s, prop, angle, ismath=False, mtext=None):
        if ismath:
            return original(gc, x, y, s, prop, angle, ismath=ismath, mtext=mtext)
        layouts, glyphs = _text_caches()
        flags = backend_agg.get_hinting_flag()
        features = mtext.get_fontfeatures() if mtext is not None else None
        language = mtext.get_language() if mtext is not None else None
        dpi = renderer.dpi
        size = prop.get_size_in_points()
        key = (s, tuple(prop.get_family()), prop.get_style(), prop.get_variant(),
               prop.get_weight(), prop.get_stretch(), size, prop.get_file(),
               prop.get_math_fontfamily(), dpi, flags,
               None if features is None else tuple(features), language)
        items = layouts.get(key)
        if items is None:
            font = renderer._prepare_font(prop)
            items = layouts[key] = [(i.ft_object, i.glyph_index, i.x, i.y) for i in
                                    font._layout(s, flags=flags, features=features,
                                                 language=language)]
        cos, sin = math.cos(math.radians(angle)), math.sin(math.radians(angle))
        matrix = None
        height = renderer.height
        aa = gc.get_antialiased()
        draw = renderer._renderer.draw_text_image
        for font, glyph, dx, dy in items:
            px = round(0x40 * (x + dx * cos - dy * sin))
            py = round(0x40 * (height - y + dx * sin + dy * cos))
            gkey = (font.fname, font.postscript_name, font.style_name, size, dpi, glyph,
                    angle, px & 63, py & 63, aa, flags)
            hit = glyphs.get(gkey)
            if hit is None:
                if matrix is None:
                    matrix = (0x10000 * np.array([[cos, -sin], [sin, cos]])
                              @ [[1, 0], [0, 1]]).round().astype(int)
                font.set_size(size, dpi)
                font._set_transform(matrix, [px, py])
                bitmap = font._render_glyph(glyph, flags,
                                            RenderMode.NORMAL if aa else RenderMode.MONO)
                buffer = np.array(bitmap.buffer)
                if not aa:
                    buffer *= 0xff
                if len(glyphs) >= _TEXT_CACHE_MAX:
                    glyphs.clear()
                hit = glyphs[gkey] = (buffer, bitmap.left - (px >> 6), bitmap.top - (py >> 6))
            buffer, left, top = hit
            draw(buffer, left + (px >> 6), int(height) - (top + (py >> 6)) + buffer.shape[0],
                 0, gc)

    return draw_text


def _write_png(fig, png: Path, legend) -> bool:
    """``fig.savefig(png, dpi=DPI)``'s pixels, from the Agg buffer (:func:`_png_bytes`), with
    ``legend`` (:func:`_figure_legend`) pasted from its kept pixels when the figure left
    their place empty, else drawn (then True: the legend is on the figure)."""
    from matplotlib import cbook
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    canvas = fig.canvas if isinstance(fig.canvas, FigureCanvasAgg) else FigureCanvasAgg(fig)
    kept = _legend_pixels(fig, legend) if (CACHE_LEGENDS and legend is not None) else None
    drawn = kept is None and legend is not None
    if drawn:
        _add_legend(fig, legend)
    with cbook._setattr_cm(fig, dpi=DPI), cbook._setattr_cm(canvas, _is_saving=True):
        renderer = canvas.get_renderer()
        if CACHE_TEXT and "draw_text" not in renderer.__dict__:
            drawer = _text_drawer(renderer)
            if drawer is not None:
                renderer.draw_text = drawer
        elif not CACHE_TEXT:
            renderer.__dict__.pop("draw_text", None)
        canvas.draw()
        rgba = np.asarray(canvas.buffer_rgba())
        if kept is not None:
            rs, cs, pixels, background = kept
            if (rgba[rs, cs] == background).all():
                rgba[rs, cs] = pixels  # (into the canvas's buffer: the next draw clears it)
            else:  # the figure drew where the legend goes: draw it as an artist
                _add_legend(fig, legend)
                drawn = True
                canvas.draw()
                rgba = np.asarray(canvas.buffer_rgba())
        Path(png).write_bytes(_png_bytes(rgba, DPI))
    return drawn


def _png_bytes(rgba: np.ndarray, dpi: float) -> bytes:
    """An RGBA image (rows top down) as a PNG: 8-bit RGBA, every row unfiltered, zlib level 1,
    its resolution (``pHYs``, as Pillow writes it) and no text. The pixels ``savefig`` would
    write, in a slightly larger file (about a sixth) written in a third of Pillow's time
    (Pillow tries every row filter; the encoder was a quarter of a course plot's time)."""
    import struct
    import zlib

    h, w = rgba.shape[:2]
    raw = np.empty((h, 4 * w + 1), np.uint8)
    raw[:, 0] = 0  # filter type None
    raw[:, 1:] = np.asarray(rgba, np.uint8).reshape(h, 4 * w)

    def chunk(kind: bytes, data: bytes) -> bytes:
        return (struct.pack(">I", len(data)) + kind + data
                + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF))

    ppm = int(dpi / 0.0254 + 0.5)  # pixels per metre
    return b"".join([b"\x89PNG\r\n\x1a\n",
                     chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 6, 0, 0, 0)),
                     chunk(b"pHYs", struct.pack(">IIB", ppm, ppm, 1)),
                     chunk(b"IDAT", zlib.compress(raw, 1)),  # (the buffer itself: no copy)
                     chunk(b"IEND", b"")])


def _wind_colours(winds: Sequence[str]) -> dict[str, tuple]:
    from matplotlib import colormaps

    cmap = colormaps["tab10"]
    return {w: cmap(i % 10) for i, w in enumerate(winds)}


def _slug(name: str) -> str:
    import re

    return re.sub(r"[^A-Za-z0-9]+", "-", name).strip("-")


# ------------------------------------------------------------------------------------------


def rmse_vs_fou_figure(a: Analysis, course: str, out_dir) -> FigureFile | None:
    """Median RMSE against FOU size for one course, a line per wind config."""
    c = a.cells
    in_course = c["course"] == course
    if not in_course.any() or not a.fous:
        return None
    fig, ax = _figure(7.0, 4.2, {"right": 1.0})
    colours = _wind_colours(a.winds)
    trs = sorted(set(c["type_reduction"][in_course & (c["controller"] == "it2")].tolist()))
    styles = ["-", "--", ":", "-."]
    for wind in a.winds:
        m = in_course & (c["wind"] == wind)
        t1 = m & (c["controller"] == "t1")
        for j, tr in enumerate(trs):
            it2 = m & (c["controller"] == "it2") & (c["type_reduction"] == tr)
            if it2.any():
                order = np.argsort(c["fou"][it2])
                label = wind if j == 0 else None
                _plot(ax, c["fou"][it2][order], c["median_rmse_deg"][it2][order],
                      styles[j % 4], marker="o", ms=4, color=colours[wind], label=label)
        if t1.any():
            _plot(ax, np.zeros(int(t1.sum())), c["median_rmse_deg"][t1], "s", ms=9,
                  mfc="none", color=colours[wind])
    ax.set_xlabel("FOU size (input units)")
    ax.set_ylabel("median RMSE of heading error (deg)")
    ax.set_xticks(list(a.fous))
    ax.set_title(f"{course}: RMSE against FOU size", y=TITLE_Y)
    _grid(ax, alpha=0.3)
    _figure_legend(fig, *ax.get_legend_handles_labels(), title="wind", loc="upper right",
                   bbox_to_anchor=(1.0 - 0.05 / 7.0, 1 - 0.4 / 4.2), fontsize=8,
                   title_fontsize=8)
    caption = ("Median RMSE over runs for IT2 at each FOU size, one line per wind config; the "
               "open squares at FOU 0 are T1 (which FOU 0 reproduces).")
    if len(trs) > 1:
        caption += f" Line styles: type reductions {', '.join(trs)}."
    return _save(fig, out_dir, f"rmse_vs_fou_{_slug(course)}",
                 f"{course}: RMSE against FOU size", caption)


def rmse_diff_figure(a: Analysis, course: str, out_dir) -> FigureFile | None:
    """Median RMSE difference (best IT2 - T1) per wind config, marked by significance."""
    b = a.best
    m = b["course"] == course
    if not m.any():
        return None
    # the legend below the axes (a figure legend: drawn from kept pixels, frees the data)
    fig, ax = _figure(6.4, 4.35, {"left": 0.75, "bottom": 0.9})
    pos = {w: i for i, w in enumerate(a.winds)}
    trs = sorted(set(b["type_reduction"][m].tolist()))
    shift = {tr: 0.18 * (j - (len(trs) - 1) / 2) for j, tr in enumerate(trs)}
    x = np.array([pos[w] + shift[tr] for w, tr in zip(b["wind"][m], b["type_reduction"][m])])
    y = b["diff_median_rmse_deg"][m]
    verdict = b["verdict"][m]
    ax.axhline(0.0, color="0.5", lw=0.8)
    styles = {
        "better": dict(marker="o", color="green", mfc="green", ms=8, ls="none",
                       label="significant improvement"),
        "worse": dict(marker="x", color="red", ms=9, mew=2, ls="none",
                      label="significant loss"),
        "no change": dict(marker="$\\#$", color="black", ms=10, ls="none",
                          label="no significant change"),
    }
    for v, style in styles.items():
        sel = verdict == v
        _plot(ax, x[sel], y[sel], **style) if sel.any() else ax.plot([], [], **style)
    span = float(np.nanmax(np.abs(y))) if np.isfinite(y).any() else 1.0
    span = span or 1.0
    for xi, yi, f, tr in zip(x, y, b["best_fou"][m], b["type_reduction"][m]):
        if np.isfinite(yi):
            label = f"FOU {fmt_fou(f)}" + (f"\n{tr}" if len(trs) > 1 else "")
            ax.annotate(label, (xi, yi), textcoords="offset points",
                        xytext=(0, 9), ha="center", fontsize=7, color="0.3")
    ax.set_ylim(-1.35 * span, 1.35 * span)
    ax.set_xticks(range(len(a.winds)), a.winds)
    ax.set_xlim(-0.6, len(a.winds) - 0.4)
    ax.set_xlabel("wind config")
    ax.set_ylabel("median RMSE, best IT2 − T1 (deg)")
    ax.set_title(f"{course}: best IT2 against T1", y=TITLE_Y)
    _grid(ax, alpha=0.3)
    _figure_legend(fig, *ax.get_legend_handles_labels(), fontsize=8, loc="lower center",
                   ncols=3, bbox_to_anchor=((0.75 + 6.2) / 2 / 6.4, 0.05 / 4.35))
    caption = (f"Difference of median RMSE between the best IT2 FOU (labelled) and T1 per wind "
               f"config; below zero IT2 is better. Marker: {TEST_NAMES[a.config.test]}, one-"
               f"sided p < {a.config.alpha:g} (raw p).")
    return _save(fig, out_dir, f"rmse_diff_{_slug(course)}",
                 f"{course}: best IT2 − T1", caption)


def rmse_by_wind_figure(a: Analysis, fou: float, out_dir) -> FigureFile | None:
    """Median RMSE per wind config for every course: T1 (left) and IT2 at ``fou`` (right)."""
    c = a.cells
    fig, axes = _figure(11.0, 4.2, {"right": 1.45, "wspace": 0.06}, grid=(1, 2), sharey=True)
    from matplotlib import colormaps

    cmap = colormaps["tab10"]
    pos = {w: i for i, w in enumerate(a.winds)}
    drawn = False
    for ax, (ctl, title) in zip(axes, (("t1", "T1"), ("it2", f"IT2 FOU {fmt_fou(fou)}"))):
        for i, course in enumerate(a.courses):
            m = (c["course"] == course) & (c["controller"] == ctl)
            if ctl == "it2":
                m &= c["fou"] == fou
            if not m.any():
                continue
            xs = np.array([pos[w] for w in c["wind"][m]])
            order = np.argsort(xs, kind="stable")
            _plot(ax, xs[order], c["median_rmse_deg"][m][order], "-o", ms=4,
                  color=cmap(i % 10), label=course)
            drawn = True
        ax.set_xticks(range(len(a.winds)), a.winds)
        ax.set_xlabel("wind config")
        ax.set_title(title, y=TITLE_Y)
        _grid(ax, alpha=0.3)
    if not drawn:
        return None
    axes[0].set_ylabel("median RMSE of heading error (deg)")
    _figure_legend(fig, *axes[0].get_legend_handles_labels() if axes[0].lines else
                   axes[1].get_legend_handles_labels(), title="course", loc="upper right",
                   bbox_to_anchor=(1.0 - 0.05 / 11.0, 1 - 0.4 / 4.2), fontsize=8,
                   title_fontsize=8)
    return _save(fig, out_dir, f"rmse_by_wind_fou{fmt_fou(fou)}",
                 f"RMSE per wind config at FOU {fmt_fou(fou)}",
                 f"Median RMSE per wind config for every course: T1 (left) and IT2 at FOU "
                 f"{fmt_fou(fou)} (right).")


def course_figure(
    course: str,
    course_def: Mapping | None,
    traces: Mapping[str, Mapping[str, Mapping[str, np.ndarray]]],
    winds: Sequence[str],
    out_dir,
) -> FigureFile | None:
    """Trajectories over a course's waypoints: ``traces[panel][wind]`` is a trace dict (with
    ``x_m``, ``y_m``); one panel per key of ``traces`` (e.g. ``"T1"``, ``"IT2 FOU 10"``)."""
    panels = [(k, v) for k, v in traces.items() if v]
    if not panels:
        return None
    from matplotlib.patches import Ellipse

    # the legend right of the panels (a figure legend: drawn from kept pixels, frees the data)
    width = 3.4 * len(panels) + 1.9
    fig, axes = _figure(width, 6.0, {"left": 0.8, "top": 0.7, "right": 0.9, "wspace": 0.08},
                        grid=(1, len(panels)), sharex=True, sharey=True)
    axes = np.atleast_1d(axes)
    colours = _wind_colours(winds)
    wps = np.array((course_def or {}).get("waypoints", ()), dtype=float).reshape(-1, 2)
    start = np.array((course_def or {}).get("start_xy", (0.0, 0.0)), dtype=float)
    radius = float((course_def or {}).get("radius_m", 15.0))
    xs = [wps[:, 0], [start[0]]]
    for ax, (label, by_wind) in zip(axes, panels):
        for wind in winds:
            tr = by_wind.get(wind)
            if tr is None:
                continue
            x, y = np.asarray(tr["x_m"], float), np.asarray(tr["y_m"], float)
            _plot(ax, x, y, lw=1.0, color=colours[wind], label=wind)
            xs.append(x)
        if wps.size:
            _plot(ax, np.r_[start[0], wps[:, 0]], np.r_[start[1], wps[:, 1]], ":",
                  color="0.4", lw=0.8)
        _plot(ax, *start, marker="^", color="k", ms=7, ls="none")
        ax.set_title(label, y=TITLE_Y)
        ax.set_xlabel("x, east (m)")
        _grid(ax, alpha=0.3)
    allx = np.concatenate([np.asarray(v, float).ravel() for v in xs])
    allx = allx[np.isfinite(allx)]
    lo, hi = (allx.min(), allx.max()) if allx.size else (-50.0, 50.0)
    pad = max(0.15 * (hi - lo), 2.5 * radius)
    for ax in axes:
        ax.set_xlim(lo - pad, hi + pad)
        for i, (wx, wy) in enumerate(wps):
            # a circle in metres (an ellipse on screen when the axes are stretched); its data
            # limits are its bounding box, set directly (add_patch computes them from the
            # circle's Bézier curves: the same box, an eighth of a course plot's time)
            ax.add_artist(Ellipse((wx, wy), 2 * radius, 2 * radius, fill=False, color="k",
                                  lw=1.0))
            ax.update_datalim([(wx - radius, wy - radius), (wx + radius, wy + radius)])
            ax.annotate(f"WP{i}", (wx, wy), textcoords="offset points", xytext=(8, -3),
                        fontsize=7)
    axes[0].set_ylabel("y, north (m)")
    _figure_legend(fig, *axes[-1].get_legend_handles_labels(), title="wind", fontsize=7,
                   title_fontsize=7, loc="upper right",
                   bbox_to_anchor=(1.0 - 0.05 / width, 1.0 - 0.7 / 6.0))
    fig.suptitle(f"{course}: trajectories (replicate 0)")
    return _save(fig, out_dir, f"course_{_slug(course)}", f"{course}: trajectories",
                 f"One trajectory per wind config (replicate 0: the same wind series for every "
                 f"controller) over the waypoints (circles of {radius:g} m, the reach radius); "
                 f"start at the triangle. The x axis is stretched.")


def membership_figure(system, out_dir, fous: Sequence[float] = (10.0, 20.0)) -> FigureFile:
    """The T1 rudder system's input sets, and the IT2 systems' at each FOU with the
    footprint (between lower and upper MF) shaded."""
    return draw_membership(membership_curves(system, fous), out_dir, fous)


def membership_curves(system, fous: Sequence[float] = (10.0, 20.0)) -> list:
    """What :func:`membership_figure` draws, the engine's membership values
    (``floats.fuzzy.upper_lower``: for triangles and trapezoids, the kernel's arithmetic in
    numpy, with no compiled code loaded): for T1 and the IT2 system at each FOU
    (``floats.fuzzy.fou_shift``), per input ``(name, lo, hi, x, [(set label, lower, upper),
    ...])``. The report computes these in its main process and sends them to a figure
    process."""
    from floats.fuzzy import fou_shift

    systems = [("T1", system)] + [(f"IT2 FOU {fmt_fou(f)}", fou_shift(system, f)) for f in fous]
    out = []
    for label, sys_ in systems:
        rows = []
        for var in _input_variables(sys_):
            lo, hi = _universe(var)
            x = np.linspace(lo, hi, 1201)
            rows.append((_var_name(var), lo, hi, x, list(_set_curves(var, x))))
        out.append((label, rows))
    return out


def draw_membership(curves: list, out_dir, fous: Sequence[float] = (10.0, 20.0)) -> FigureFile:
    """The membership figure from :func:`membership_curves`."""
    n_inputs = len(curves[0][1])
    fig, axes = _figure(4.0 * len(curves), 2.6 * n_inputs,
                        {"left": 0.65, "bottom": 0.5, "top": 0.3, "wspace": 0.06,
                         "hspace": 0.45}, grid=(n_inputs, len(curves)), sharey=True,
                        squeeze=False)
    axes = np.atleast_2d(axes)
    from matplotlib import colormaps

    cmap = colormaps["tab10"]
    for col, (label, rows) in enumerate(curves):
        for row, (name, lo, hi, x, sets) in enumerate(rows):
            ax = axes[row, col]
            for k, (set_label, lower, upper) in enumerate(sets):
                colour = cmap(k % 10)
                _plot(ax, x, upper, color=colour, lw=1.2, label=set_label)
                if not np.array_equal(lower, upper):
                    _plot(ax, x, lower, color=colour, lw=0.8, ls="--")
                    ax.fill_between(x, lower, upper, color=colour, alpha=0.25, lw=0)
            ax.set_xlim(lo, hi)
            ax.set_ylim(0, 1.05)
            ax.set_title(f"{label}: {name}", fontsize=9, y=TITLE_Y)
            _grid(ax, alpha=0.3)
            if col == 0:
                ax.set_ylabel("membership")
            ax.set_xlabel(_INPUT_LABELS.get(name, name), fontsize=8)
            if col == len(curves) - 1:
                ax.legend(fontsize=6, loc="upper right")
    return _save(fig, out_dir, "membership_functions", "Membership functions",
                 "The rudder controller's input sets: T1 (left) and IT2 made by shifting each "
                 f"set's centre by up to ± the FOU size ({', '.join(fmt_fou(f) for f in fous)}); "
                 "solid = upper MF, dashed = lower MF, shaded = footprint of uncertainty.")


# ---- the fuzzy engine's variables (floats.fuzzy: Variable.universe / .terms, upper_lower) ----


_INPUT_LABELS = {
    "e": "heading error e (deg)",
    "de": "change of heading error de (deg per control step)",
}


def _input_variables(system):
    return tuple(system.inputs)


def _var_name(var) -> str:
    return str(var.name)


def _universe(var) -> tuple[float, float]:
    return float(var.universe[0]), float(var.universe[1])


def _set_curves(var, x: np.ndarray):
    from floats.fuzzy import upper_lower

    for term in var.terms:
        upper, lower = upper_lower(term.mf, x)
        yield str(term.label), np.asarray(lower, float), np.asarray(upper, float)


# ---- warming a figure process ---------------------------------------------------------------


class _Study:
    """What the cell figures read of an :class:`~floats.analysis.cells.Analysis`."""

    def __init__(self, cells, best, winds, fous, courses):
        from types import SimpleNamespace

        self.cells, self.best, self.winds, self.fous, self.courses = (cells, best, winds, fous,
                                                                      courses)
        self.config = SimpleNamespace(test="ranksum", alpha=0.0005)


def warm_figures(out_dir) -> None:
    """Draw one figure of every kind of a variant's cells and courses, of the study's shape
    (winds A-I, FOUs 0-25, the seven courses, two course panels) and made-up numbers, into
    ``out_dir``: the process then keeps a figure of each kind with its ticks made, the legends
    of those winds and courses as pixels, and the glyphs of digits and labels
    (:mod:`floats.analysis._figure_warm` does this in the forkserver, from which every figure
    worker is forked). Not the membership figure: a made-up one cost the forkserver 0.3-0.5 s,
    on the first report's critical path (the forkserver's preload ended after the main
    process's last figure task), while a worker that draws the real ones without it pays about
    0.2 s more beside the main process (docs/report.md). What a later figure draws does not
    depend on it (tests)."""
    rng = np.random.default_rng(0)
    winds = list("ABCDEFGHI")
    fous = (0.0, 5.0, 10.0, 15.0, 20.0, 25.0)
    courses = ("single-0", "single-25", "single-50", "single-100", "double-25", "double-50",
               "double-100")
    rows = [(c, w, ctl, f) for c in courses for w in winds
            for ctl, f in [("t1", 0.0)] + [("it2", f) for f in fous]]
    cells = {"course": np.array([r[0] for r in rows]), "wind": np.array([r[1] for r in rows]),
             "controller": np.array([r[2] for r in rows]),
             "type_reduction": np.array(["km" if r[2] == "it2" else "" for r in rows]),
             "fou": np.array([r[3] for r in rows]),
             "median_rmse_deg": rng.uniform(2.0, 9.0, len(rows))}
    n = len(courses) * len(winds)
    best = {"course": np.repeat(courses, len(winds)), "wind": np.tile(winds, len(courses)),
            "type_reduction": np.full(n, "km"), "best_fou": np.full(n, 20.0),
            "diff_median_rmse_deg": rng.uniform(-1.5, 1.0, n),
            "verdict": np.array(["better", "worse", "no change"] * (n // 3 + 1))[:n]}
    study = _Study(cells, best, winds, fous, courses)
    rmse_vs_fou_figure(study, courses[-1], out_dir)
    rmse_diff_figure(study, courses[-1], out_dir)
    rmse_by_wind_figure(study, 20.0, out_dir)
    t = np.linspace(0.0, 1.0, 600)
    track = {w: {"x_m": 100.0 * np.sin(np.pi * t) + i, "y_m": 750.0 * t} for i, w in
             enumerate(winds)}
    course_figure(courses[-1], {"waypoints": [(0.0, 250.0), (100.0, 500.0), (0.0, 750.0)]},
                  {"T1": track, "IT2 FOU 20": track}, winds, out_dir)
