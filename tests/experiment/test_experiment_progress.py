"""Progress output: plain lines when not on a terminal, a tqdm bar on one."""

from __future__ import annotations

import io

from floats.experiment.progress import ProgressReporter
from floats.experiment.runner import Progress


def test_plain_lines_rate_limited_with_counts_rate_and_eta():
    buf = io.StringIO()
    rep = ProgressReporter(buf, tty=False, interval_s=3600, compiling=False)
    rep(Progress(0, 100, 0, 0.0))
    rep(Progress(10, 100, 0, 1.0))   # within the interval: not printed
    rep(Progress(50, 100, 2, 5.0))   # not printed either
    rep(Progress(100, 100, 2, 10.0))  # the last one always
    lines = buf.getvalue().splitlines()
    assert lines[0] == "floats run: 0/100 runs (0.0%), 0 failed, ? runs/s, ETA ?"
    assert lines[-1] == "floats run: 100/100 runs (100.0%), 2 failed, 10.0 runs/s, ETA 0 s"
    assert len(lines) == 2


def test_stopping_is_announced_once_and_quiet_prints_nothing():
    buf = io.StringIO()
    rep = ProgressReporter(buf, tty=False, interval_s=0, compiling=False)
    rep(Progress(5, 100, 0, 1.0, stopping=True))
    rep(Progress(9, 100, 0, 2.0, stopping=True))
    assert buf.getvalue().count("stopping after the running batches") == 1
    quiet = io.StringIO()
    ProgressReporter(quiet, enabled=False)(Progress(1, 2, 0, 1.0))
    assert quiet.getvalue() == ""


def test_tty_uses_a_bar_with_eta():
    buf = io.StringIO()
    rep = ProgressReporter(buf, tty=True, compiling=False)
    rep(Progress(0, 40, 0, 0.0))
    rep(Progress(20, 40, 1, 2.0))
    rep(Progress(40, 40, 1, 4.0))
    out = buf.getvalue()
    assert "40/40" in out and "run" in out and "1 failed" in out


def test_compiling_is_said_once_before_the_first_batch():
    buf = io.StringIO()
    rep = ProgressReporter(buf, tty=False, interval_s=0, compiling=True)
    rep(Progress(0, 100, 0, 0.0))
    rep(Progress(50, 100, 0, 20.0, batch_wall_s=2.0))
    lines = buf.getvalue().splitlines()
    assert lines[0] == "floats run: compiling kernels (first run only)…"
    assert buf.getvalue().count("compiling") == 1
    # nothing to sail: nothing to compile for
    quiet = io.StringIO()
    ProgressReporter(quiet, tty=False, compiling=True)(Progress(0, 0, 0, 0.0))
    assert "compiling" not in quiet.getvalue()


def test_rate_and_eta_leave_the_warm_up_out():
    # 18 s of compilation, then batches of 50 runs taking about 2 s each on two workers
    buf = io.StringIO()
    rep = ProgressReporter(buf, tty=False, interval_s=0, compiling=False)
    rep(Progress(0, 1000, 0, 0.0))
    rep(Progress(50, 1000, 0, 20.0, batch_wall_s=2.0))   # sailing began at 18 s
    rep(Progress(100, 1000, 0, 20.1, batch_wall_s=2.1))
    rep(Progress(150, 1000, 0, 21.0, batch_wall_s=1.0))
    rep(Progress(200, 1000, 0, 21.5, batch_wall_s=1.4))  # the 4th batch: ETA from now on
    rep(Progress(500, 1000, 0, 28.0, batch_wall_s=2.0))
    lines = buf.getvalue().splitlines()
    assert all(line.endswith("? runs/s, ETA ?") for line in lines[:4])
    assert lines[4].endswith("57.1 runs/s, ETA 14 s")  # truth: 800 runs at 50/s = 16 s
    assert lines[5].endswith("50.0 runs/s, ETA 10 s")
    # the tty bar shows the same rate and ETA
    tty = io.StringIO()
    bar = ProgressReporter(tty, tty=True, compiling=False)
    bar(Progress(0, 1000, 0, 0.0))
    for done, t in ((50, 20.0), (100, 20.1), (150, 21.0)):
        bar(Progress(done, 1000, 0, t, batch_wall_s=2.0))
    assert "ETA ?" in tty.getvalue()
    bar(Progress(500, 1000, 0, 28.0, batch_wall_s=2.0))
    assert "50 runs/s, ETA 10 s" in tty.getvalue()
    bar.close()


def test_kernels_cached_reads_the_cache_index_only():
    from floats.experiment.progress import kernels_cached

    assert kernels_cached() in (True, False, None)


def test_kernels_cached_tells_the_engines_variants_apart(monkeypatch):
    """The study's variant of the inference (general None) is what a first run compiles; a
    grid with another type-reduction needs the general one (general int64) too."""
    from numba import types

    from floats.experiment.progress import kernels_cached
    from floats.fuzzy import _kernels, _membership
    from floats.sim import _common, tracksail

    for disp in (tracksail.advance, _common.sense, _membership.trap_moved, _kernels.infer_slices):
        monkeypatch.setattr(disp._cache._cache_file, "_load_index", lambda: {"key": "file"})

    def infer_index(*variants):
        keys = {((types.float64,) * 4 + (g,), "magic", "hashes"): "file" for g in variants}
        monkeypatch.setattr(_kernels.infer._cache._cache_file, "_load_index", lambda: keys)

    infer_index(types.none)
    assert kernels_cached() is True
    assert kernels_cached(general=True) is False
    infer_index(types.none, types.int64)
    assert kernels_cached(general=True) is True
    infer_index(types.int64)  # only the general variant: a first run of the study compiles
    assert kernels_cached() is False
    monkeypatch.setattr(_kernels.infer_slices._cache._cache_file, "_load_index", lambda: {})
    infer_index(types.none)
    assert kernels_cached() is True
    assert kernels_cached(slices=True) is False


def test_engine_needs_from_the_grid():
    from floats.experiment.runner import engine_needs
    from floats.experiment.spec import load_preset, parse_spec

    assert engine_needs(load_preset("paper")) == (False, False)

    def grid(controllers):
        return parse_spec({"name": "g", "courses": ["single-0"], "winds": ["A"],
                           "replicates": 1, "controllers": controllers})

    assert engine_needs(grid([{"kind": "t1", "type_reduction": "km"}])) == (False, False)
    assert engine_needs(grid([{"kind": "t1", "type_reduction": "cos"}])) == (True, False)
    assert engine_needs(grid([{"kind": "it2", "fou": [5], "type_reduction": "km"}])) == (
        True, False)
    assert engine_needs(grid([{"kind": "gt2", "fou": [5], "zslices": 4}])) == (False, True)
    assert engine_needs(grid([{"kind": "pid"}])) == (False, False)


def test_eta_is_the_work_left_at_the_median_seconds_per_unit():
    """Big batches first, then small ones of kept traces that cost nearly as much each: the
    ETA counts the work left (not runs at the rate of the big batches), and a first batch
    slowed by compilation does not set it."""
    from floats.experiment.runner import batch_work
    from floats.sim import get_course

    single, double = get_course("single-25"), get_course("double-100")
    assert batch_work([double] * 63) > batch_work([single] * 63)
    big, small = batch_work([single] * 400), batch_work([single] * 50)
    assert small > big / 3  # the per-batch overhead: 50 runs cost more than an eighth of 400
    buf = io.StringIO()
    rep = ProgressReporter(buf, tty=False, interval_s=0, compiling=False)
    total = 4 * big + 4 * small  # 4 batches of 400 runs, then 4 of 50
    rep(Progress(0, 1800, 0, 0.0, work_todo=total, workers=1))
    done, t, work = 0, 0.0, 0.0
    unit = 1e-6  # seconds per unit of work, as sailed
    for i, (n, w) in enumerate([(400, big)] * 4):
        wall = w * unit * (5 if i == 0 else 1)  # the first batch compiled the kernels
        done, t, work = done + n, t + wall, work + w
        rep(Progress(done, 1800, 0, t, batch_wall_s=wall, work_done=work, work_todo=total,
                     batch_work=w, workers=1))
    left = 4 * small * unit
    assert abs(rep.eta_s(Progress(done, 1800, 0, t, work_done=work, work_todo=total,
                                  workers=1), float("nan")) - left) < 1e-9
    # the runs-rate estimate (what the bar showed before) was off by far more
    assert (1800 - done) / (done / t) < 0.5 * left
    assert buf.getvalue().splitlines()[-1].endswith(f"ETA {round(left)} s")
