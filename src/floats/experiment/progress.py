"""Progress reporting for ``floats run``: a tqdm bar on a terminal, plain lines otherwise."""

from __future__ import annotations

import sys
import time
from typing import TextIO

from floats.experiment.runner import Progress

__all__ = ["ProgressReporter"]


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


class ProgressReporter:
    """Callable for ``run_experiment(progress=...)``. On a terminal: a tqdm bar (runs done,
    rate, ETA). Otherwise: one line per ``interval_s`` (and the last one), e.g.
    ``floats run: 1200/13230 runs (9.1%), 0 failed, 231.4 runs/s, ETA 52 s``."""

    def __init__(self, stream: TextIO | None = None, *, prog: str = "floats run",
                 interval_s: float = 5.0, tty: bool | None = None, enabled: bool = True):
        self.stream = stream if stream is not None else sys.stderr
        self.prog = prog
        self.interval_s = interval_s
        self.tty = self.stream.isatty() if tty is None else tty
        self.enabled = enabled
        self._bar = None
        self._last = -1e9
        self._said_stopping = False

    def __call__(self, p: Progress) -> None:
        if not self.enabled:
            return
        if p.stopping and not self._said_stopping:
            self._said_stopping = True
            self._write(f"{self.prog}: stopping after the running batches "
                        "(Ctrl-C again to stop now)")
        if self.tty:
            if self._bar is None:
                from tqdm import tqdm

                self._bar = tqdm(total=p.todo, unit="run", file=self.stream, dynamic_ncols=True,
                                 smoothing=0.1)
            self._bar.n = p.done
            self._bar.set_postfix_str(f"{p.failed} failed" if p.failed else "", refresh=False)
            self._bar.refresh()
            if p.done >= p.todo:
                self.close()
            return
        now = time.monotonic()
        if p.done < p.todo and p.done > 0 and now - self._last < self.interval_s:
            return
        if p.done == 0 and p.todo > 0 and self._last > 0:
            return
        self._last = now
        rate = p.done / p.elapsed_s if p.elapsed_s > 0 else float("nan")
        eta = (p.todo - p.done) / rate if rate and rate == rate and rate > 0 else float("nan")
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
