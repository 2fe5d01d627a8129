"""Progress reporting for ``floats run``: a tqdm bar on a terminal, plain lines otherwise.

Two things make the first seconds of a run honest:

- when the numba kernels the run needs are not in numba's on-disk cache yet (a fresh install,
  or the kernels' source changed), the first line says ``compiling kernels (first run
  only)…``: the workers compile them once before the first batch can finish;
- the rate and the ETA leave the warm-up out: they count from the moment the workers started
  sailing (the first finished batch's end minus its own wall time), not from the start of the
  command, so neither compilation nor process start-up makes the first ETA minutes long.
"""

from __future__ import annotations

import sys
import time
from typing import TextIO

from floats.experiment.runner import Progress

__all__ = ["ProgressReporter", "kernels_cached"]

COMPILING = "compiling kernels (first run only)…"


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


def kernels_cached() -> bool | None:
    """True if numba's on-disk cache holds current machine code for the kernels a run sails
    with (simulator step and readings, fuzzy inference), False if some must be compiled,
    None if that cannot be told. Reads the cache index only: compiles and loads nothing."""
    try:
        from floats.fuzzy import _kernels
        from floats.sim import _common, tracksail

        for disp in (tracksail.advance, _common.sense, _kernels.infer, _kernels.mf_values):
            cache = getattr(disp, "_cache", None)
            load = getattr(getattr(cache, "_cache_file", None), "_load_index", None)
            if load is None:
                return None
            if not load():  # no index, or one written for another version of the source
                return False
        return True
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

    def _rate(self, p: Progress) -> float:
        """Runs per second since the workers started sailing (warm-up excluded)."""
        if p.done > 0 and self._sail0 is None:
            # the first stored batch: sailing began when it began (its own wall time ago)
            self._sail0 = max(0.0, p.elapsed_s - p.batch_wall_s) if p.batch_wall_s > 0 else 0.0
        t = p.elapsed_s - (self._sail0 or 0.0)
        return p.done / t if p.done > 0 and t > 0 else float("nan")

    def __call__(self, p: Progress) -> None:
        if not self.enabled:
            return
        if not self._started:
            self._started = True
            compiling = kernels_cached() is False if self.compiling is None else self.compiling
            if compiling and p.todo > p.done:
                self._write(f"{self.prog}: {COMPILING}")
        if p.stopping and not self._said_stopping:
            self._said_stopping = True
            self._write(f"{self.prog}: stopping after the running batches "
                        "(Ctrl-C again to stop now)")
        rate = self._rate(p)
        if self.tty:
            if self._bar is None:
                from tqdm import tqdm

                self._bar = tqdm(total=p.todo, unit="run", file=self.stream, dynamic_ncols=True,
                                 smoothing=0.1)
            bar = self._bar
            if p.done > 0 and self._sail0 is not None:
                # tqdm's rate is n / (now - start_t) (we set n, so its moving average stays
                # empty): start the clock when sailing started
                bar.start_t = bar._time() - (p.elapsed_s - self._sail0)
            bar.n = p.done
            bar.set_postfix_str(f"{p.failed} failed" if p.failed else "", refresh=False)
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
        eta = (p.todo - p.done) / rate if rate == rate and rate > 0 else float("nan")
        pct = 100.0 * p.done / p.todo if p.todo else 100.0
        self._write(f"{self.prog}: {p.done}/{p.todo} runs ({pct:.1f}%), {p.failed} failed, "
                    f"{rate:.1f} runs/s, ETA {_eta(eta)}")

    def _write(self, line: str) -> None:
        if self._bar is not None:
            self._bar.write(line, file=self.stream)
        else:
            print(line, file=self.stream, flush=True)

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()
            self._bar = None
