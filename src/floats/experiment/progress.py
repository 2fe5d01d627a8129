"""Progress reporting for ``floats run``: a tqdm bar on a terminal, plain lines otherwise.

Two things make the first seconds of a run honest:

- when the numba kernels the run needs are not in numba's on-disk cache yet (a fresh install,
  or the kernels' source changed), the first line says ``compiling kernels (first run
  only)…``: the workers compile them once before the first batch can finish;
- the rate leaves the warm-up out: it counts from the moment the workers started sailing (the
  earliest stored batch's end minus its own wall time), not from the start of the command;
- the ETA is the work actually left (each batch's longest course times its boats plus a fixed
  per-batch overhead, ``floats.experiment.runner.batch_work``: the study's small batches of
  kept traces, sailed last, cost as much as big ones) times the seconds per unit of work, the
  median over the stored batches of their wall time over their work (a batch that compiled
  the kernels does not set it), shared by the workers. Rate and ETA are shown once
  :data:`MIN_BATCHES` batches are stored.
"""

from __future__ import annotations

import sys
import time
from typing import TextIO

from floats.experiment.runner import Progress

__all__ = ["ProgressReporter", "kernels_cached"]

COMPILING = "compiling kernels (first run only)…"
MIN_BATCHES = 4  # stored batches before a rate / ETA is shown


def _eta(seconds: float) -> str:
    if seconds != seconds or seconds == float("inf"):
        return "?"
    seconds = int(round(seconds))
    if seconds < 60:
        return f"{seconds} s"
    m, s = divmod(seconds, 60)
    if m < 60:
        return f"{m}:{s:02d}"
    h, m = divmod(m, 60)
    return f"{h}:{m:02d}:{s:02d}"


def kernels_cached(general: bool = False, slices: bool = False) -> bool | None:
    """True if numba's on-disk cache holds current machine code for the kernels a run sails
    with (simulator step and readings, fuzzy inference), False if some must be compiled,
    None if that cannot be told. Reads the cache index only: compiles and loads nothing.

    The engine's inference is cached per compiled variant: the study's (centroid form, exact
    type-reduction) always counts; ``general`` (another type-reduction or centre of sets) and
    ``slices`` (general type-2) add the kernels those runs need, which the forkserver's warm-up
    does not compile (the workers do, in their first batch)."""
    try:
        from floats.fuzzy import _kernels, _membership
        from floats.sim import _common, tracksail

        def index(disp):
            cache = getattr(disp, "_cache", None)
            load = getattr(getattr(cache, "_cache_file", None), "_load_index", None)
            return None if load is None else load()

        for disp in (tracksail.advance, _common.sense, _membership.trap_moved) + (
                (_kernels.infer_slices,) if slices else ()):
            idx = index(disp)
            if idx is None:
                return None
            if not idx:  # no index, or one written for another version of the source
                return False
        idx = index(_kernels.infer)
        if idx is None:
            return None
        # an entry's key starts with the signature; infer's 5th argument is `general`
        variants = {str(key[0][4]) for key in idx}
        return "none" in variants and (not general or "int64" in variants)
    except Exception:  # noqa: BLE001 - informative only (numba internals may change)
        return None


class ProgressReporter:
    """Callable for ``run_experiment(progress=...)``. On a terminal: a tqdm bar (runs done,
    rate, ETA). Otherwise: one line per ``interval_s`` (and the last one), e.g.
    ``floats run: 1200/13230 runs (9.1%), 0 failed, 231.4 runs/s, ETA 52 s``.

    ``compiling``: whether to say that kernels are being compiled (None: ask numba's cache,
    :func:`kernels_cached`)."""

    def __init__(self, stream: TextIO | None = None, *, prog: str = "floats run",
                 interval_s: float = 5.0, tty: bool | None = None, enabled: bool = True,
                 compiling: bool | None = None):
        self.stream = stream if stream is not None else sys.stderr
        self.prog = prog
        self.interval_s = interval_s
        self.tty = self.stream.isatty() if tty is None else tty
        self.enabled = enabled
        self.compiling = compiling
        self._bar = None
        self._last = -1e9
        self._said_stopping = False
        self._started = False
        self._sail0: float | None = None  # elapsed time at which sailing started (warm)
        self._done = 0
        self._batches = 0
        self._unit_s: list[float] = []  # wall seconds per unit of work, per stored batch

    def _rate(self, p: Progress) -> float:
        """Runs per second since the workers started sailing (warm-up excluded)."""
        if p.done > self._done:
            self._done = p.done
            self._batches += 1
            if p.batch_wall_s > 0:  # this batch started sailing batch_wall_s ago
                start = max(0.0, p.elapsed_s - p.batch_wall_s)
                self._sail0 = start if self._sail0 is None else min(self._sail0, start)
                if p.batch_work > 0:
                    self._unit_s.append(p.batch_wall_s / p.batch_work)
        t = p.elapsed_s - (self._sail0 or 0.0)
        return p.done / t if p.done > 0 and t > 0 else float("nan")

    def eta_s(self, p: Progress, rate: float) -> float:
        """Seconds left: the work left times the median seconds per unit of work of the stored
        batches, over the workers; from the rate in runs when the work is not known."""
        if p.done >= p.todo:
            return 0.0
        if p.work_todo > 0 and self._unit_s:
            import statistics

            return ((p.work_todo - p.work_done) * statistics.median(self._unit_s)
                    / max(1, p.workers or 1))
        return (p.todo - p.done) / rate if rate == rate and rate > 0 else float("nan")

    def _eta_known(self, p: Progress) -> bool:
        # the first batches to finish say little: the runs still in flight (up to two batches
        # per worker) are not counted yet, so the ETA waits for MIN_BATCHES stored batches
        return p.done >= p.todo or self._batches >= MIN_BATCHES or self._sail0 is None

    def __call__(self, p: Progress) -> None:
        if not self.enabled:
            return
        if not self._started:
            self._started = True
            compiling = (kernels_cached(p.general_engine, p.slices_engine) is False
                         if self.compiling is None else self.compiling)
            if compiling and p.todo > p.done:
                self._write(f"{self.prog}: {COMPILING}")
        if p.stopping and not self._said_stopping:
            self._said_stopping = True
            self._write(f"{self.prog}: stopping after the running batches "
                        "(Ctrl-C again to stop now)")
        rate = self._rate(p)
        known = self._eta_known(p)
        eta = self.eta_s(p, rate) if known else float("nan")
        if not known:
            rate = float("nan")
        if self.tty:
            if self._bar is None:
                from tqdm import tqdm

                # rate and ETA are ours (warm-up left out), in the postfix
                self._bar = tqdm(total=p.todo, unit="run", file=self.stream, dynamic_ncols=True,
                                 bar_format="{l_bar}{bar}| {n_fmt}/{total_fmt} "
                                            "[{elapsed}{postfix}]")
            bar = self._bar
            bar.n = p.done
            info = [f"{rate:.0f} runs/s" if rate == rate else "? runs/s", f"ETA {_eta(eta)}"]
            if p.failed:
                info.append(f"{p.failed} failed")
            bar.set_postfix_str(", ".join(info), refresh=False)
            bar.refresh()
            if p.done >= p.todo:
                self.close()
            return
        now = time.monotonic()
        if p.done < p.todo and p.done > 0 and now - self._last < self.interval_s:
            return
        if p.done == 0 and p.todo > 0 and self._last > 0:
            return
        self._last = now
        pct = 100.0 * p.done / p.todo if p.todo else 100.0
        speed = f"{rate:.1f} runs/s" if rate == rate else "? runs/s"  # nan: not known yet
        self._write(f"{self.prog}: {p.done}/{p.todo} runs ({pct:.1f}%), {p.failed} failed, "
                    f"{speed}, ETA {_eta(eta)}")

    def _write(self, line: str) -> None:
        if self._bar is not None:
            self._bar.write(line, file=self.stream)
        else:
            print(line, file=self.stream, flush=True)

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()
            self._bar = None
