"""`floats fis eval` and `floats fis plot`."""

import csv

import numpy as np
import pytest

from floats.cli import main
from floats.fuzzy import fou_shift

from .conftest import DATA

REF = str(DATA / "reference_pd.toml")


def _run(capsys, *argv):
    rc = main(list(argv))
    out, err = capsys.readouterr()
    return rc, out, err


def test_eval_one_row(capsys, reference_system):
    rc, out, err = _run(capsys, "fis", "eval", REF, "--input", "e=10,de=-2")
    assert rc == 0 and err == ""
    vals = dict(line.split(" = ") for line in out.strip().splitlines())
    y = reference_system.evaluate([10.0, -2.0]).y[0]
    assert float(vals["u"]) == y and float(vals["yl"]) == y and float(vals["yr"]) == y


def test_eval_fou_and_type_reduction(capsys, reference_system):
    rc, out, _ = _run(capsys, "fis", "eval", REF, "--input", "de=-2, e=10", "--fou", "10",
                      "--type-reduction", "cos:km")
    assert rc == 0
    vals = dict(line.split(" = ") for line in out.strip().splitlines())
    r = fou_shift(reference_system, 10).evaluate([10.0, -2.0], "centre_of_sets:km")
    assert [float(vals[k]) for k in ("u", "yl", "yr")] == [r.y[0], r.yl[0], r.yr[0]]


def test_eval_csv(capsys, tmp_path, reference_system):
    src = tmp_path / "in.csv"
    src.write_text("tag,de,e\nA,-2,10\nB,5,-30\n\nC,90,180\n")
    rc, out, _ = _run(capsys, "fis", "eval", REF, "--csv", str(src))
    assert rc == 0
    rows = list(csv.DictReader(out.splitlines()))
    assert [r["tag"] for r in rows] == ["A", "B", "C"]
    y = reference_system.evaluate([[10, -2], [-30, 5], [180, 90]]).y
    assert np.array_equal([float(r["y"]) for r in rows], y)
    dst = tmp_path / "out.csv"
    rc, out, err = _run(capsys, "fis", "eval", REF, "--csv", str(src), "--out", str(dst))
    assert rc == 0 and out == "" and "3 rows" in err
    assert list(csv.DictReader(dst.read_text().splitlines()))[2]["y"] == rows[2]["y"]


@pytest.mark.parametrize("argv, match", [
    (["--input", "e=10"], "--input: missing de"),
    (["--input", "e=10,de=nan"], "NaN"),
    (["--input", "e=ten,de=1"], "not a number: 'ten'"),
    (["--input", "e=1,de=1,x=2"], "unknown input 'x'"),
    (["--input", "e=1,de=1", "--type-reduction", "kmx"], "unknown algorithm 'kmx'"),
    (["--input", "e=1,de=1", "--fou", "-1"], "fou"),
    (["--input", "e=1,de=1", "--out", "x.csv"], "--out: only with --csv"),
])
def test_eval_bad_input_one_line_exit_2(capsys, argv, match):
    rc, out, err = _run(capsys, "fis", "eval", REF, *argv)
    assert rc == 2 and out == ""
    assert err.count("\n") == 1 and err.startswith("floats fis: error: ") and match in err


def test_eval_bad_csv_and_files(capsys, tmp_path):
    bad = tmp_path / "bad.csv"
    for text, match in (("e,x\n1,2\n", "missing column 'de'"),
                        ("e,de\n1,abc\n", "line 2, column 'de': not a number"),
                        ("e,de\n1\n", "line 2: 1 fields"),
                        ("e,de,y\n1,2,3\n", "already has a column 'y'"),
                        ("", "empty file")):
        bad.write_text(text)
        rc, _, err = _run(capsys, "fis", "eval", REF, "--csv", str(bad))
        assert rc == 2 and match in err and err.count("\n") == 1, text
    rc, _, err = _run(capsys, "fis", "eval", str(tmp_path / "none.toml"), "--input", "e=1")
    assert rc == 2 and "no such file" in err
    broken = tmp_path / "broken.toml"
    broken.write_text("[[inputs]\n")
    rc, _, err = _run(capsys, "fis", "eval", str(broken), "--input", "e=1")
    assert rc == 2 and "invalid TOML" in err and err.count("\n") == 1
    rc, _, err = _run(capsys, "fis", "eval", REF, "--csv", str(tmp_path / "nope.csv"))
    assert rc == 2 and "no such file" in err


def test_argparse_errors_exit_2(capsys):
    with pytest.raises(SystemExit) as ei:
        main(["fis", "eval", REF])
    assert ei.value.code == 2
    assert main(["fis"]) == 2


def test_plot(capsys, tmp_path):
    rc, out, _ = _run(capsys, "fis", "plot", REF, "--fou", "10", "--out", str(tmp_path / "p"))
    assert rc == 0
    names = sorted(p.rsplit("/", 1)[1] for p in out.split())
    assert names == ["sets_de.png", "sets_e.png", "sets_u.png", "surface.png"]
    for n in names:
        data = (tmp_path / "p" / n).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 5000
