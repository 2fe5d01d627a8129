"""The report of the real `smoke` preset (simulator, controllers, rig, store), built through the
CLI (`floats reproduce --preset smoke`, then `floats report`): every figure and table, only
existing files referenced, and a clean render in headless chromium."""

import pytest

from floats.cli import main
from floats.experiment.store import read_runs

from .reportcheck import (
    CHROMIUM_MISSING,
    check_figure,
    check_page_refs,
    check_table,
    chromium,
    render_in_chromium,
)


@pytest.fixture(scope="module")
def smoke(tmp_path_factory):
    exp = tmp_path_factory.mktemp("smoke") / "exp"
    rc = main(["reproduce", "--preset", "smoke", "--out", str(exp), "--workers", "1",
               "--quiet"])
    assert rc == 0
    return exp


def test_reproduce_writes_the_report(smoke, capsys):
    index = smoke / "report" / "index.html"
    assert index.is_file()
    # Rerunning resumes (nothing left to sail) and rebuilds the report.
    assert main(["reproduce", "--preset", "smoke", "--out", str(smoke), "--quiet"]) == 0
    out = capsys.readouterr().out
    assert f"report: {index}" in out
    assert "36/36 runs stored" in out


def test_smoke_report_has_every_figure(smoke):
    figs = smoke / "report" / "figures"
    runs = read_runs(smoke)
    courses = sorted(set(runs["course"]))
    names = ["membership_functions", "rmse_by_wind_fou10"]
    names += [f"{k}_{c}" for c in courses for k in ("rmse_vs_fou", "rmse_diff", "course")]
    for name in names:
        check_figure(figs / f"{name}.png")
    # SVGs only on request (--svg): none written, none linked
    assert not list(figs.glob("*.svg"))
    assert ".svg" not in (smoke / "report" / "index.html").read_text()


def test_smoke_report_has_every_table(smoke):
    tables = smoke / "report" / "tables"
    runs = read_runs(smoke)
    for name in ["sanity_check", "significance_counts", "cells", "comparisons"] + [
        f"{k}_{c}" for c in sorted(set(runs["course"])) for k in ("rmse_fou10", "best_fou")
    ]:
        assert check_table(tables, name), name
    sanity = check_table(tables, "sanity_check")
    assert len(sanity) == 4
    assert {r["verdict"] for r in sanity} == {"identical"}  # FOU 0 reproduces T1 exactly
    cells = check_table(tables, "cells")
    assert sum(int(r["n_done"]) for r in cells) == runs["key"].size
    counts = check_table(tables, "significance_counts")
    assert {r["course"] for r in counts} == {"double-50", "all courses with turns"}


def test_smoke_page_references_only_existing_files(smoke):
    files = check_page_refs(smoke / "report" / "index.html")
    assert sum(f.endswith(".png") for f in files) == 8  # MF, by-wind, 2 courses x 3


@pytest.mark.skipif(chromium() is None,
                    reason=CHROMIUM_MISSING)
def test_smoke_page_renders_in_headless_chromium(smoke):
    console, dom = render_in_chromium(smoke / "report" / "index.html")
    errors = [ln for ln in console if "floats-probe-done" not in ln]
    assert not errors, errors
    assert any("images=8 bad=0" in ln for ln in console), console
    assert "Sanity check passed" in dom


def test_report_options_through_the_cli(smoke, capsys):
    assert main(["report", str(smoke), "--test", "signedrank", "--alpha", "0.3",
                 "--fou", "10", "--dnf", "rmse"]) == 0
    assert capsys.readouterr().out.strip() == f"report: {smoke / 'report' / 'index.html'}"
    html = (smoke / "report" / "index.html").read_text()
    assert "signed-rank, paired by replicate; significant at p &lt; 0.3" in html
    assert "DNF in tests</dt><dd>RMSE of the sailed part" in html


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["report", "{missing}"], "experiment: no such directory"),
        (["report", "{empty}"], "no floats experiment"),
        (["report", "{smoke}", "--alpha", "2"], "alpha: must be a number in (0, 1)"),
        (["report", "{smoke}", "--fou", "7"], "fou: no IT2 runs with FOU 7"),
        (["reproduce", "--preset", "nope", "--out", "{missing}"], "nope"),
        (["reproduce", "--out", "{missing}", "--alpha", "0"], "alpha"),
        (["reproduce", "--preset", "smoke", "--out", "{missing}", "--fou", "7"],
         "fou: no IT2 runs with FOU 7"),
    ],
)
def test_cli_bad_input_is_one_line_exit_2(smoke, tmp_path, capsys, argv, message):
    (tmp_path / "empty").mkdir()
    fill = {"missing": str(tmp_path / "missing"), "empty": str(tmp_path / "empty"),
            "smoke": str(smoke)}
    rc = main([a.format(**fill) for a in argv])
    err = capsys.readouterr().err
    assert rc == 2
    assert message in err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert not (tmp_path / "missing").exists()  # nothing sailed for bad options


def test_cli_bad_test_name_is_argparse_exit_2(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["report", "x", "--test", "ttest"])
    assert exc.value.code == 2
    assert "invalid choice" in capsys.readouterr().err


def test_unfinished_experiment_is_said_so(smoke, monkeypatch):
    from floats.analysis.build import build_report
    from floats.experiment import store

    real = store._read_runs  # (the runs, and the planned count the note is made from)
    monkeypatch.setattr(store, "_read_runs", lambda d: (lambda r, n: (r, n + 5))(*real(d)))
    rep = build_report(smoke, figures=False)
    assert any("5 of 41 planned runs are not in the store" in n for n in rep.notes)
    assert "5 of 41 planned runs" in rep.index.read_text()


def test_report_of_an_experiment_with_no_runs_yet(tmp_path, capsys):
    from floats.experiment.spec import load_preset
    from floats.experiment.store import Store

    Store.open(tmp_path / "exp", load_preset("smoke")).close()
    assert main(["report", str(tmp_path / "exp")]) == 2
    assert "has no finished runs yet" in capsys.readouterr().err
