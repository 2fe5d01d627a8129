"""The report's speed-ups change nothing it writes: figures drawn in worker processes are the
files drawn in-process, the batched rank tests give the one-by-one p-values bit for bit, and
the store's trace reader decodes only what the course figures draw."""

import pickle
import sqlite3

import numpy as np
import pytest

from floats.analysis import stats
from floats.analysis.report import figure_tasks, write_report

from .synthetic import make_runs
from .test_report import COURSE_DEFS, SPEC, _reader


def _files(root):
    return {p.name: p.read_bytes() for p in sorted((root / "figures").iterdir())}


def test_figures_in_worker_processes_are_the_in_process_files(tmp_path):
    runs = make_runs(dnf_fraction=0.1, failed=1)
    one = write_report(runs, SPEC, tmp_path / "one", trace_reader=_reader(runs), workers=1,
                       svg=True)
    two = write_report(runs, SPEC, tmp_path / "two", trace_reader=_reader(runs), workers=2,
                       svg=True)
    a, b = _files(tmp_path / "one"), _files(tmp_path / "two")
    assert a.keys() == b.keys() and len(a) == 2 * len(one.figures) > 10
    assert [f.name for f in one.figures] == [f.name for f in two.figures]
    for name in a:
        assert a[name] == b[name], _which_differ(name, a[name], b[name])
    assert (tmp_path / "one" / "index.html").read_text() == \
        (tmp_path / "two" / "index.html").read_text().replace("/two/", "/one/")


def _which_differ(name: str, x: bytes, y: bytes) -> str:
    """What differs between two files of one figure: for a PNG, its pixels (where) or only
    its compressed bytes."""
    if not name.endswith(".png"):
        return name
    import io

    import PIL.Image

    px, py = (np.asarray(PIL.Image.open(io.BytesIO(d))) for d in (x, y))
    if px.shape != py.shape:
        return f"{name}: sizes {px.shape} and {py.shape}"
    rows, cols = np.nonzero((px != py).any(axis=-1))
    if rows.size == 0:
        return f"{name}: the same pixels, other bytes"
    return (f"{name}: {rows.size} pixels differ in rows {rows.min()}-{rows.max()}, "
            f"columns {cols.min()}-{cols.max()} of {px.shape}")


def test_figure_tasks_are_picklable_and_in_page_order(tmp_path):
    from floats.analysis.cells import analyse

    runs = make_runs()
    a = analyse(runs, course_defs=COURSE_DEFS)
    tasks, notes = figure_tasks(a, runs, COURSE_DEFS, tmp_path, _reader(runs))
    names = [t.name for t in tasks]
    assert names[0] == "membership_functions"
    assert len(set(names)) == len(names)
    assert {f"course_{c}" for c in a.courses} <= set(names)
    assert not notes
    clone = pickle.loads(pickle.dumps(tasks))
    f = clone[1].run()
    assert f.name == names[1] and f.png.is_file() and f.svg is None
    assert not (tmp_path / f"{names[1]}.svg").exists()
    from dataclasses import replace

    f = replace(clone[1], svg=True).run()  # on request, the SVG too
    assert f.png.is_file() and f.svg == tmp_path / f"{names[1]}.svg" and f.svg.is_file()



def _draw_all(runs, out, svg=True, only=None):
    from dataclasses import replace

    from floats.analysis.cells import analyse

    a = analyse(runs, course_defs=COURSE_DEFS)
    tasks, _ = figure_tasks(a, runs, COURSE_DEFS, out, _reader(runs))
    for t in tasks:  # only: a predicate on the figure's name
        if only is None or only(t.name):
            replace(t, svg=svg).run()
    return {p.name: p.read_bytes() for p in sorted(out.iterdir())}


def test_kept_figures_draw_the_bytes_of_new_figures(tmp_path, monkeypatch):
    """A figure drawn on the kept figure of its kind (cleared, ticks kept, its lines set to
    the new data: ``figures._plot``) writes the bytes a new figure writes, after a figure of
    other data (other courses, winds, FOUs: other numbers of lines, ticks and legend entries)
    was drawn on it."""
    from floats.analysis import figures

    one = make_runs(seed=0, courses=("single-0", "double-50"), dnf_fraction=0.1, n_rep=12)
    other = make_runs(seed=3, courses=("single-50",), winds=("A", "I", "D", "E"),
                      fous=(0.0, 10.0, 20.0), n_rep=12)
    cells = lambda name: name != "membership_functions"  # noqa: E731 - (drawn below)
    figures._kept().clear()
    monkeypatch.setattr(figures, "REUSE_FIGURES", False)
    new_one = _draw_all(one, tmp_path / "new-one")
    new_other = _draw_all(other, tmp_path / "new-other", svg=False, only=cells)
    assert not figures._kept()
    monkeypatch.setattr(figures, "REUSE_FIGURES", True)
    _draw_all(other, tmp_path / "first", svg=False, only=cells)  # kept, with the other data
    assert len(figures._kept()) >= 4
    lines = lambda: {id(ln) for fig, _ in figures._kept().values()  # noqa: E731
                     for ax in fig.axes for ln in ax.lines}
    before = lines()
    assert _draw_all(one, tmp_path / "kept-one") == new_one  # PNG and SVG
    assert len(before & lines()) >= 10  # lines of the other data's figures, set and drawn again
    kept = dict(figures._kept())
    assert _draw_all(other, tmp_path / "kept-other", svg=False, only=cells) == new_other
    mf = {k: v for k, v in new_one.items() if k.startswith("membership_functions")}
    assert _draw_all(one, tmp_path / "kept-mf", only=lambda n: not cells(n)) == mf  # again
    assert all(figures._kept()[k] is kept[k] for k in kept)  # drawn on the same figures
    import threading

    seen = []
    thread = threading.Thread(target=lambda: seen.append(dict(figures._kept())))
    thread.start()
    thread.join()
    assert seen == [{}]  # another thread draws on figures of its own
    assert len(new_one) > 14 and any(n.endswith(".svg") for n in new_one)

def _samples():
    rng = np.random.default_rng(7)
    cands, bases = [], []
    for k in range(60):
        n = (30, 30, 12, 6, 9)[k % 5]
        b = np.round(rng.normal(10, 2, n), 1 if k % 3 == 0 else 8)
        c = np.round(b + rng.normal(0.2, 0.6, n), 1 if k % 3 == 0 else 8)
        if k % 7 == 0:
            c[: n // 3] = b[: n // 3]  # zero differences
        if k % 11 == 0:
            c = b.copy()  # identical
        cands.append(c)
        bases.append(b)
    cands.append(np.array([1.0, 2.0, 3.0, 4.0]))  # exact rank-sum, unequal sizes
    bases.append(np.array([5.0, 6.0, 7.0, 8.0, 9.0]))
    return cands, bases


def test_batched_rank_sum_is_one_by_one_bit_for_bit():
    cands, bases = _samples()
    assert stats.rank_sum_many(cands, bases) == [stats.rank_sum(c, b)
                                                 for c, b in zip(cands, bases)]


def test_batched_signed_rank_is_one_by_one_bit_for_bit():
    cands, bases = _samples()
    cands, bases = cands[:-1], bases[:-1]  # paired samples only
    assert stats.signed_rank_many(cands, bases) == [stats.signed_rank(c, b)
                                                    for c, b in zip(cands, bases)]
    with pytest.raises(Exception, match="pair them"):
        stats.signed_rank_many([np.ones(3)], [np.ones(4)])



def _more_samples():
    """What scipy's automatic choices meet: sizes around 8, 13 and 50, ties in few or many
    values, constant samples (a wind without noise), unequal sizes."""
    rng = np.random.default_rng(11)
    cands, bases = [], []
    for k in range(120):
        n = (11, 12, 13, 24, 30, 30, 50, 51, 64, 30)[k % 10]
        # (no ties up to 13 values: scipy runs a slow permutation test there, as before)
        digits = (1, 2, 8)[k % 3] if n > 13 else 8
        b = np.round(rng.normal(10, 2, n), digits)
        c = np.round(b + rng.normal((-0.5, 0.0, 0.4)[k % 3], 0.7, n), digits)
        if k % 13 == 0 and n > 13:
            b, c = np.full(n, 4.25), np.full(n, 4.5)  # both constant
        if k % 17 == 0:
            c = c[: n - 2]  # unequal sizes (rank-sum only)
        cands.append(c)
        bases.append(b)
    return cands, bases


def test_rank_tests_in_numpy_are_scipys_bit_for_bit():
    """rank_sum_many / signed_rank_many compute scipy's p-values with scipy's formulas in
    numpy: equal to scipy.stats' to the last bit, over every path they take."""
    cands, bases = _more_samples()
    assert stats.rank_sum_many(cands, bases) == [stats.rank_sum(c, b)
                                                 for c, b in zip(cands, bases)]
    paired = [(c, b) for c, b in zip(cands, bases) if c.size == b.size]
    assert len(paired) > 100
    got = stats.signed_rank_many([c for c, _ in paired], [b for _, b in paired])
    assert got == [stats.signed_rank(c, b) for c, b in paired]
    assert {r.n_nonzero for r in got} >= {11, 12, 13, 30, 50, 51, 64}


def test_the_analysis_of_30_replicates_does_not_import_scipy_stats():
    import subprocess
    import sys

    code = ("import sys; sys.path.insert(0, 'tests'); from analysis.synthetic import make_runs;"
            "from floats.analysis.cells import analyse; a = analyse(make_runs());"
            "assert a.comparisons['p_signedrank_better'].size and "
            "'scipy.stats' not in sys.modules, sorted(m for m in sys.modules if 'scipy' in m)")
    from pathlib import Path

    root = Path(__file__).resolve().parents[2]
    subprocess.run([sys.executable, "-c", code], check=True, cwd=root)

def test_store_trace_reader_inflates_only_what_is_read(tmp_path):
    from floats.analysis.build import TrackReader
    from floats.experiment.traces import encode_trace

    db = tmp_path / "floats.sqlite"
    con = sqlite3.connect(db)
    con.execute("CREATE TABLE meta(name TEXT PRIMARY KEY, value TEXT)")
    con.execute("INSERT INTO meta VALUES ('schema_version', '1')")
    con.execute("CREATE TABLE traces(key TEXT PRIMARY KEY, npz BLOB)")
    trace = {"x_m": np.arange(5.0), "y_m": np.arange(5.0) * 2, "rudder_deg": np.ones(5)}
    con.execute("INSERT INTO traces VALUES (?, ?)", ("k", encode_trace(trace)))
    con.commit()
    con.close()
    with TrackReader(tmp_path) as read:
        got = read("k")
        assert read("missing") is None
        assert set(got) == set(trace) and "x_m" in got and "time_s" not in got
        assert np.array_equal(got["y_m"], trace["y_m"])
        assert set(got._arrays) == {"y_m"}  # nothing else inflated
        with pytest.raises(KeyError):
            got["time_s"]


def test_prune_resolver_is_path_resolve(tmp_path):
    """prune_report resolves each folder once: the same real paths as Path.resolve, through
    links to files and folders, '..' and missing files."""
    import os
    from pathlib import Path

    from floats.analysis.build import _Resolver

    (tmp_path / "a" / "b").mkdir(parents=True)
    (tmp_path / "a" / "b" / "f.csv").write_text("x")
    (tmp_path / "real").mkdir()
    (tmp_path / "real" / "g.png").write_text("y")
    os.symlink(tmp_path / "real", tmp_path / "a" / "dirlink")
    os.symlink(tmp_path / "a" / "b" / "f.csv", tmp_path / "a" / "filelink.csv")
    resolve = _Resolver()
    for rel in ("a/b/f.csv", "a/b/../b/f.csv", "a/dirlink/g.png", "a/filelink.csv",
                "a/missing.html", "a/dirlink/../b/f.csv", "a/b/..", "a/b/", "a/./b/f.csv"):
        for p in (str(tmp_path / rel), os.path.relpath(tmp_path / rel)):
            assert resolve(p) == str(Path(p).resolve()), rel
