"""Progress output: plain lines when not on a terminal, a tqdm bar on one."""

from __future__ import annotations

import io

from floats.experiment.progress import ProgressReporter
from floats.experiment.runner import Progress


def test_plain_lines_rate_limited_with_counts_rate_and_eta():
    buf = io.StringIO()
    rep = ProgressReporter(buf, tty=False, interval_s=3600)
    rep(Progress(0, 100, 0, 0.0))
    rep(Progress(10, 100, 0, 1.0))   # within the interval: not printed
    rep(Progress(50, 100, 2, 5.0))   # not printed either
    rep(Progress(100, 100, 2, 10.0))  # the last one always
    lines = buf.getvalue().splitlines()
    assert lines[0] == "floats run: 0/100 runs (0.0%), 0 failed, nan runs/s, ETA ?"
    assert lines[-1] == "floats run: 100/100 runs (100.0%), 2 failed, 10.0 runs/s, ETA 0 s"
    assert len(lines) == 2


def test_stopping_is_announced_once_and_quiet_prints_nothing():
    buf = io.StringIO()
    rep = ProgressReporter(buf, tty=False, interval_s=0)
    rep(Progress(5, 100, 0, 1.0, stopping=True))
    rep(Progress(9, 100, 0, 2.0, stopping=True))
    assert buf.getvalue().count("stopping after the running batches") == 1
    quiet = io.StringIO()
    ProgressReporter(quiet, enabled=False)(Progress(1, 2, 0, 1.0))
    assert quiet.getvalue() == ""


def test_tty_uses_a_bar_with_eta():
    buf = io.StringIO()
    rep = ProgressReporter(buf, tty=True)
    rep(Progress(0, 40, 0, 0.0))
    rep(Progress(20, 40, 1, 2.0))
    rep(Progress(40, 40, 1, 4.0))
    out = buf.getvalue()
    assert "40/40" in out and "run" in out and "1 failed" in out
