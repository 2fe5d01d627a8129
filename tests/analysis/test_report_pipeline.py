"""The report's pipeline: the figures that need no test are submitted from the cells, before
the tests run, with the FOU the full analysis then chooses (and replaced if it did not); every
figure is drawn once; an experiment with several variants draws every page's figures and the
overview's heatmaps in one pool, and every page links only files that exist."""

import numpy as np
import pytest

from floats.analysis import cells as cells_mod
from floats.analysis import figures as figures_mod
from floats.analysis.cells import AnalysisConfig, analyse
from floats.analysis.report import write_report

from .reportcheck import check_figure, check_page_refs, page_refs
from .synthetic import make_runs
from .test_report import COURSE_DEFS, SPEC, _reader, _two_type_reductions


def _cases():
    yield make_runs(), AnalysisConfig()
    yield make_runs(seed=3, dnf_fraction=0.2, failed=3), AnalysisConfig(dnf="rmse")
    yield make_runs(seed=5, ties=True, n_rep=8), AnalysisConfig(test="signedrank")
    yield make_runs(seed=9, fous=(0.0, 5.0, 10.0)), AnalysisConfig(fou=5.0)
    yield _two_type_reductions(), AnalysisConfig()
    t1_missing = make_runs(seed=11)
    keep = ~((t1_missing["controller"] == "t1") & (t1_missing["wind"] == "I"))
    yield {k: v[keep] for k, v in t1_missing.items()}, AnalysisConfig()


@pytest.mark.parametrize("case", range(6))
def test_the_early_analysis_has_the_final_cells_and_fou(case):
    runs, config = list(_cases())[case]
    seen = []
    a = analyse(runs, config, course_defs=COURSE_DEFS, early=seen.append)
    assert len(seen) == 1
    pre = seen[0]
    assert pre.chosen_fou == a.chosen_fou
    assert (pre.courses, pre.winds, pre.fous, pre.turn_courses) == \
        (a.courses, a.winds, a.fous, a.turn_courses)
    assert pre.cells.keys() == a.cells.keys()
    for k, v in a.cells.items():
        assert np.array_equal(pre.cells[k], v, equal_nan=v.dtype.kind == "f"), k
    assert pre.comparisons == {} and pre.best == {}
    best = cells_mod._best_from_cells(a.cells, a.courses, a.winds,
                                      sorted(set(a.best["type_reduction"].tolist())))
    assert best["course"].tolist() == a.best["course"].tolist()
    assert best["best_fou"].tolist() == a.best["best_fou"].tolist()


class _Recording(figures_mod.FigurePool):
    """An in-process pool that records what it is asked to draw."""

    def __init__(self):
        super().__init__(1)
        self.names = []

    def submit(self, task):
        self.names.append(task.name)
        return super().submit(task)


def test_every_figure_is_drawn_once_and_linked(tmp_path):
    runs = make_runs(dnf_fraction=0.1, failed=1)
    pool = _Recording()
    rep = write_report(runs, SPEC, tmp_path / "r", trace_reader=_reader(runs), pool=pool)
    assert sorted(pool.names) == sorted(f.name for f in rep.figures)
    assert len(set(pool.names)) == len(pool.names) > 10
    files = check_page_refs(rep.index)
    for f in rep.figures:
        assert f"figures/{f.name}.png" in files and f.svg is None
    assert not any(ref.endswith(".svg") for ref in files)
    on_disk = sorted(p.name for p in (tmp_path / "r" / "figures").iterdir())
    assert on_disk == sorted(f"{f.name}.png" for f in rep.figures)


def test_svgs_on_request_and_a_later_report_removes_them(tmp_path):
    runs = make_runs()
    out = tmp_path / "r"
    rep = write_report(runs, SPEC, out, trace_reader=_reader(runs), workers=1, svg=True)
    files = check_page_refs(rep.index)
    for f in rep.figures:
        assert f.svg == out / "figures" / f"{f.name}.svg"
        assert f"figures/{f.name}.svg" in files
        check_figure(f.png, f.svg)
    again = write_report(runs, SPEC, out, trace_reader=_reader(runs), workers=1)
    assert not list((out / "figures").glob("*.svg"))  # stale SVGs would show older data
    assert not any(ref.endswith(".svg") for ref in check_page_refs(again.index))
    assert sorted(f.name for f in again.figures) == sorted(f.name for f in rep.figures)


def test_a_stale_early_fou_is_redrawn_and_its_files_removed(tmp_path, monkeypatch):
    runs = make_runs()
    final = analyse(runs, course_defs=COURSE_DEFS).chosen_fou
    wrong = next(f for f in (5.0, 10.0, 20.0) if f != final)

    def stale(cells, courses, winds, trs):  # the early guess picks another FOU everywhere
        return {"course": np.array(courses, dtype=str),
                "best_fou": np.full(len(courses), wrong)}

    monkeypatch.setattr(cells_mod, "_best_from_cells", stale)
    pool = _Recording()
    rep = write_report(runs, SPEC, tmp_path / "r", trace_reader=_reader(runs), pool=pool)
    assert rep.analysis.chosen_fou == final
    assert f"rmse_by_wind_fou{int(wrong)}" in pool.names  # drawn early, then dropped
    assert {f.name for f in rep.figures} >= {f"rmse_by_wind_fou{int(final)}"}
    figs = tmp_path / "r" / "figures"
    assert not (figs / f"rmse_by_wind_fou{int(wrong)}.png").exists()
    assert pool.names.count("course_double-50") == 2  # redrawn with the final FOU
    check_page_refs(rep.index)
    fresh = write_report(runs, SPEC, tmp_path / "fresh", trace_reader=_reader(runs), workers=1)
    for f in fresh.figures:  # the files are those of a report that guessed right
        assert (figs / f.png.name).read_bytes() == f.png.read_bytes(), f.name


def test_variant_pages_and_overview_share_one_pool(tmp_path, monkeypatch):
    from floats.cli import main

    cfg = tmp_path / "g.toml"
    cfg.write_text(
        'name = "g"\nreplicates = 2\ncourses = ["single-25", "double-25"]\nwinds = ["A"]\n'
        'designs = ["tuned"]\ngains = [0.5, 1]\nreadings = "tracksail"\n'
        '[[controllers]]\nkind = "t1"\n[[controllers]]\nkind = "it2"\nfou = [0, 10]\n')
    out = tmp_path / "exp"
    assert main(["run", str(cfg), "--out", str(out), "--workers", "1", "--quiet"]) == 0
    starts, names = [], []
    start, submit = figures_mod.FigurePool.start, figures_mod.FigurePool.submit

    def counting_start(self):
        if self._pool is None:
            starts.append(self.workers)
        return start(self)

    def recording_submit(self, task):
        names.append(task.name)
        return submit(self, task)

    monkeypatch.setattr(figures_mod.FigurePool, "start", counting_start)
    monkeypatch.setattr(figures_mod.FigurePool, "submit", recording_submit)
    assert main(["report", str(out), "--svg"]) == 0
    assert len(starts) == 1  # one pool for the overview and every variant page
    index = out / "report" / "index.html"
    refs = check_page_refs(index)
    heatmaps = [f"heatmap_tuned-error-tracksail-{c}" for c in ("single-25", "double-25")]
    for name in heatmaps:  # every course with turns, in the overview, drawn
        assert f"figures/{name}.png" in refs and f"figures/{name}.svg" in refs
        assert name in names
        check_figure(out / "report" / "figures" / f"{name}.png",
                     out / "report" / "figures" / f"{name}.svg")
    page = out / "report" / "variants" / "tuned-g1-de-error-tracksail" / "index.html"
    sub_refs = check_page_refs(page, out / "report")
    assert "figures/membership_functions.png" in sub_refs
    assert "figures/rmse_diff_double-25.svg" in sub_refs
    assert not (out / "report" / "variants" / "tuned-g0.5-de-error-tracksail").exists()
    assert page_refs(index)[0].count("variants/tuned-g1-de-error-tracksail/index.html") == 1


def test_the_pool_queues_tasks_until_its_workers_are_up_and_cancels_on_close():
    import math
    import operator
    import time

    from floats.analysis.figures import FigurePool, FigureTask

    pool = FigurePool(2).start()  # returns at once; the workers start in a thread
    try:
        futs = [pool.submit(FigureTask(f"t{i}", operator.mul, (i, 3))) for i in range(6)]
        bad = pool.submit(FigureTask("bad", math.sqrt, (-1.0,)))
        assert [f.result(timeout=120) for f in futs] == [0, 3, 6, 9, 12, 15]
        with pytest.raises(ValueError):
            bad.result(timeout=120)
    finally:
        pool.close()
    pool = FigurePool(2).start()
    slow = [pool.submit(FigureTask(f"s{i}", time.sleep, (0.3,))) for i in range(12)]
    pool.close(cancel=True)
    assert all(f.done() for f in slow)  # nobody waiting on them can hang

    def not_run(f):
        from concurrent.futures import CancelledError

        return f.cancelled() or isinstance(f.exception(), CancelledError)

    assert any(not_run(f) for f in slow)  # 12 x 0.3 s on 2 workers: most never start


def test_the_pool_gives_a_kind_of_figure_to_one_worker():
    """Tasks of one function go to one worker process (what it keeps per kind is made once).
    ``os.getpid`` and ``threading.get_native_id`` (the main thread's id: the worker's pid)
    are two kinds that say where they ran; a worker holds two tasks at a time, so neither
    kind ever waits for the other worker to take it."""
    import os
    import threading

    from floats.analysis.figures import FigurePool, FigureTask

    pool = FigurePool(2).start()
    try:
        a = [pool.submit(FigureTask(f"a{i}", os.getpid)) for i in range(2)]
        b = [pool.submit(FigureTask(f"b{i}", threading.get_native_id)) for i in range(2)]
        pa, pb = ({f.result(timeout=120) for f in fs} for fs in (a, b))
        assert len(pa) == 1 and len(pb) == 1 and pa != pb and os.getpid() not in pa | pb
    finally:
        pool.close()


def test_the_lanes_keep_a_kind_on_one_worker_and_let_none_idle():
    import math
    import operator

    from floats.analysis.figures import FigureTask, _Lanes

    def task(func, i):
        return FigureTask(f"{func.__name__}{i}", func)

    lanes = _Lanes(2, in_flight=2)
    for i in range(4):
        assert lanes.add(task(math.sqrt, i), f"s{i}") == 0  # the first kind: worker 0
    assert lanes.add(task(operator.mul, 0), "m0") == 1  # the next: the one given fewer
    assert lanes.add(task(math.sqrt, 4), "s4") == 0  # a kind stays where it went
    assert lanes.ready() == [(0, "s0"), (0, "s1"), (1, "m0")]  # two at a time, own first
    assert lanes.ready() == []
    lanes.done(1)  # worker 1 idle, nothing of its own: it takes worker 0's last
    assert lanes.ready() == [(1, "s4")]
    lanes.done(0)
    assert lanes.ready() == [(0, "s2")]
    assert [item for item in lanes.drain()] == ["s3"] and not any(lanes.waiting)
    for lane in (0, 0, 1):
        lanes.done(lane)
    assert lanes.idle()


def test_the_lanes_give_an_ended_workers_tasks_and_kinds_to_another():
    import math
    import operator

    from floats.analysis.figures import FigureTask, _Lanes

    lanes = _Lanes(2, in_flight=1)
    assert lanes.add(FigureTask("s0", math.sqrt), "s0") == 0
    assert lanes.add(FigureTask("m0", operator.mul), "m0") == 1
    assert lanes.add(FigureTask("m1", operator.mul), "m1") == 1
    assert lanes.ready() == [(0, "s0"), (1, "m0")]
    lanes.done(1)
    assert lanes.retire(1) == []  # m1 waited for it: now worker 0's, and so is the kind
    assert lanes.add(FigureTask("m2", operator.mul), "m2") == 0
    lanes.done(0)
    assert lanes.ready() == [(0, "m1")]  # the ended worker takes nothing, not even a steal
    assert lanes.retire(0) == ["m2"]  # none left: what waited comes back, to be failed
    assert lanes.add(FigureTask("s1", math.sqrt), "s1") is None


def test_the_membership_figure_needs_no_compiled_code():
    """The report's main process builds the design's system and the membership curves without
    importing the simulator or numba (importing it and loading the kernels cost about a CPU
    second, a sixth of the whole report)."""
    import subprocess
    import sys

    code = ("import sys; from floats.analysis.variants import Variant, _system_of; "
            "from floats.analysis.figures import membership_curves; "
            "s = _system_of(Variant('weaving', 2.0, 'error_change', 'true')); "
            "c = membership_curves(s); "
            "print(len(c), s.output.universe, 'numba' in sys.modules, "
            "'floats.control.episode' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.split()
    assert out[-2:] == ["False", "False"], out
    assert out[0] == "3", out
