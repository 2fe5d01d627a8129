"""The report cache (floats.analysis.cache): an unchanged store's report is read back, a changed
store, option, file or code is written again, figures are drawn only when their inputs or
files changed, and `floats reproduce` on a complete store says so at once."""

import dataclasses
import pickle
import sqlite3

import pytest

from floats.analysis import cache
from floats.analysis import figures as figures_mod
from floats.analysis.build import build_report
from floats.cli import main
from floats.experiment.spec import load_preset
from floats.experiment.store import read_spec


@pytest.fixture(scope="module")
def smoke(tmp_path_factory):
    exp = tmp_path_factory.mktemp("cache") / "exp"
    assert main(["reproduce", "--preset", "smoke", "--out", str(exp), "--workers", "1",
                 "--quiet"]) == 0
    return exp


@pytest.fixture
def drawn(monkeypatch):
    """The names of the figures actually drawn (not found current in the cache)."""
    names = []
    real = figures_mod.FigurePool.submit

    def submit(self, task):
        names.append(task.name)
        return real(self, task)

    monkeypatch.setattr(figures_mod.FigurePool, "submit", submit)
    return names


def _files(root):
    return {p: p.stat().st_mtime_ns for p in root.rglob("*")
            if p.is_file() and cache.CACHE_DIR not in p.parts}


def test_an_unchanged_store_is_not_reported_again(smoke, drawn):
    first = build_report(smoke, workers=1)
    before = _files(smoke / "report")
    drawn.clear()
    again = build_report(smoke, workers=1)
    assert drawn == []  # no figure drawn, no file written
    assert _files(smoke / "report") == before
    assert again.index == first.index and again.summary == first.summary
    assert [t.name for t in again.tables] == [t.name for t in first.tables]
    assert again.tables[0].to_csv() == first.tables[0].to_csv()
    assert again.analysis.chosen_fou == first.analysis.chosen_fou


def test_a_deleted_figure_is_drawn_again_and_only_it(smoke, drawn):
    build_report(smoke, workers=1)
    victim = smoke / "report" / "figures" / "rmse_diff_double-50.png"
    data = victim.read_bytes()
    victim.unlink()
    drawn.clear()
    build_report(smoke, workers=1)
    assert drawn == ["rmse_diff_double-50"]
    assert victim.read_bytes() == data  # the same bytes as before


def test_other_options_write_the_report_again(smoke, drawn):
    build_report(smoke, workers=1)
    drawn.clear()
    rep = build_report(smoke, workers=1, test="signedrank")
    assert "signed-rank, paired by replicate" in rep.index.read_text()
    assert drawn  # the figures that show verdicts depend on the test
    assert "membership_functions" not in drawn  # ... the membership functions do not
    drawn.clear()
    rep = build_report(smoke, workers=1)  # back to the default: its figures are current again
    assert "signed-rank, paired by replicate; significant" not in rep.index.read_text()


def test_a_changed_run_writes_the_report_again(tmp_path, smoke, drawn):
    import shutil

    exp = tmp_path / "exp"
    shutil.copytree(smoke, exp)
    build_report(exp, workers=1)
    fp = cache.store_fingerprint(exp)
    with sqlite3.connect(exp / "floats.sqlite") as con:  # damage one stored value
        con.execute("UPDATE runs SET rmse_deg = rmse_deg + 1 WHERE rowid = 3")
    assert cache.store_fingerprint(exp) != fp
    from floats.experiment.store import StoreError

    with pytest.raises(StoreError, match="checksum"):  # not the cached report: the store's word
        build_report(exp, workers=1)


def test_the_cache_can_be_turned_off(smoke, drawn, monkeypatch):
    build_report(smoke, workers=1)
    monkeypatch.setenv("FLOATS_REPORT_CACHE", "0")
    drawn.clear()
    build_report(smoke, workers=1)
    assert len(drawn) == 8


def test_figure_keys_are_by_value(smoke):
    """An analysis read back from a pickle (as the analysis cache does) keys its figures as the
    one it was made from."""
    from floats.analysis.figures import FigureTask, rmse_vs_fou_figure

    a = build_report(smoke, workers=1).analysis
    b = pickle.loads(pickle.dumps(a))
    cells = {k: v.copy(order="F") for k, v in a.cells.items()}  # another memory layout
    c = dataclasses.replace(a, cells=cells)
    keys = {cache.figure_key(FigureTask("f", rmse_vs_fou_figure, (x, "double-50", "out")), False)
            for x in (a, b, c)}
    assert len(keys) == 1
    other = dataclasses.replace(a, chosen_fou=5.0)
    assert cache.figure_key(FigureTask("f", rmse_vs_fou_figure, (other, "double-50", "out")),
                            False) not in keys


def test_expected_figures_matches_the_report(smoke):
    build_report(smoke, workers=1)
    assert cache.expected_figures(read_spec(smoke)) == 8 == cache.cached_figures(smoke / "report")
    # the paper preset: 3 designs x (1 + 7 x 3 + 1) + the weaving trajectory figure
    paper = load_preset("paper", check=False)
    import json

    from floats.experiment.seeding import canonical_json

    assert cache.expected_figures(json.loads(canonical_json(paper.canonical()))) == 70


def test_reproduce_on_a_complete_store_says_so_at_once(smoke, capsys):
    build_report(smoke, figures=False)  # the cached report is of other options now
    assert main(["reproduce", "--preset", "smoke", "--out", str(smoke), "--workers", "1"]) == 0
    err = capsys.readouterr().err
    assert "floats reproduce: all 36 runs stored; writing the report (8 figures)…" in err
    assert main(["reproduce", "--preset", "smoke", "--out", str(smoke), "--workers", "1"]) == 0
    captured = capsys.readouterr()
    assert captured.err.strip() == ("floats reproduce: all 36 runs stored; the report is up "
                                    "to date (8 figures)")
    assert "36/36 runs stored" in captured.out
    assert cache.all_stored(smoke, load_preset("smoke", check=False)) == 36
    assert cache.all_stored(smoke, load_preset("paper", check=False)) is None  # another grid


def test_report_says_what_it_does_at_once(smoke, capsys, monkeypatch):
    """``floats report`` names its work on stderr before doing it (piped too), ``--quiet``
    does not; stdout is the report's path either way."""
    monkeypatch.setenv("FLOATS_REPORT_WORKERS", "1")
    assert main(["report", "--fou", "10", str(smoke)]) == 0  # other options: written again
    captured = capsys.readouterr()
    assert captured.err.strip() == "floats report: writing the report (8 figures)…"
    assert captured.out.strip() == f"report: {smoke / 'report' / 'index.html'}"
    assert main(["report", "--fou", "10", str(smoke)]) == 0
    assert capsys.readouterr().err.strip() == ("floats report: the report is up to date "
                                               "(8 figures)")
    assert main(["report", "--quiet", str(smoke)]) == 0
    captured = capsys.readouterr()
    assert captured.err == ""
    assert captured.out.strip() == f"report: {smoke / 'report' / 'index.html'}"


def test_build_report_says_what_it_does(smoke):
    """The Python side of reproduce's first line (docs/report.md, Library API)."""
    lines = []
    build_report(smoke, workers=1, notify=lines.append)
    lines.clear()
    build_report(smoke, workers=1, notify=lines.append)
    assert lines == ["the report is up to date (8 figures)"]
    lines.clear()
    build_report(smoke, workers=1, fou=10.0, test="signedrank", notify=lines.append)
    assert lines == ["writing the report (8 figures)…"]


def test_a_cached_report_names_its_files_as_asked(smoke, monkeypatch, drawn):
    """The same directory named another way (another working directory): the cached report's
    paths are under the name given now."""
    first = build_report(smoke, workers=1)
    monkeypatch.chdir(smoke.parent)
    drawn.clear()
    again = build_report(smoke.name, workers=1)
    assert drawn == []  # read back from the cache
    assert str(again.index) == f"{smoke.name}/report/index.html"
    assert again.index.resolve() == first.index.resolve()
    assert all(f.png.resolve().is_file() for f in again.figures)
    assert all(p.resolve().is_file() for p in again.table_files)


def test_a_run_stored_before_the_runs_are_read_leaves_no_saved_report(tmp_path, smoke,
                                                                        monkeypatch):
    """The key is of the store as it was when the report began: when a commit changes the
    store before its runs are read (the report may show another store than the key's), the
    report is not saved under that key, and the next report writes it again; unchanged, it
    is saved. The figure processes of a report with nothing saved start before the key."""
    import shutil

    from floats.experiment import store

    started = []
    real_start = cache.CachedFigurePool.start
    monkeypatch.setattr(cache.CachedFigurePool, "start",
                        lambda self: started.append(len(keys)) or real_start(self))
    keys = []
    real_key = cache.report_key
    monkeypatch.setattr(cache, "report_key", lambda *a, **k: keys.append(1) or real_key(*a, **k))
    real = store._read_runs
    for changed in (True, False):
        exp = tmp_path / f"exp-{changed}"
        shutil.copytree(smoke, exp)
        shutil.rmtree(exp / "report", ignore_errors=True)

        def commit_then_read(d, exp=exp, changed=changed):
            if changed:
                with sqlite3.connect(exp / "floats.sqlite") as con:  # a run sailed again
                    con.execute("UPDATE runs SET wall_time_s = wall_time_s + 1 "
                                "WHERE rowid = 1")
                    row = con.execute(f"SELECT {', '.join(store._RUN_FIELDS)} FROM runs "
                                      "WHERE rowid = 1").fetchone()
                    con.execute("UPDATE checks SET sha = ? WHERE key = ?",
                                (store._row_digests([row], 2)[0], row[0]))
            return real(d)

        monkeypatch.setattr(store, "_read_runs", commit_then_read)
        keys.clear()
        started.clear()
        build_report(exp, workers=1)
        monkeypatch.setattr(store, "_read_runs", real)
        assert started == [0]  # before the key
        # once as the report began; again once its runs are read if anything was committed
        assert len(keys) == (2 if changed else 1)
        assert cache.saved_report_exists(exp / "report") is not changed


def test_the_store_watch_sees_a_commit_of_any_other_connection(tmp_path, smoke):
    import shutil

    exp = tmp_path / "exp"
    shutil.copytree(smoke, exp)
    watch = cache.StoreWatch(exp)
    try:
        assert watch.unchanged()
        with sqlite3.connect(exp / "floats.sqlite") as con:
            con.execute("SELECT count(*) FROM runs").fetchone()  # a read commits nothing
        assert watch.unchanged()
        with sqlite3.connect(exp / "floats.sqlite") as con:
            con.execute("UPDATE runs SET wall_time_s = wall_time_s + 1 WHERE rowid = 1")
        assert not watch.unchanged()
    finally:
        watch.close()
    assert not cache.StoreWatch(tmp_path / "none").unchanged()  # no store: never unchanged
