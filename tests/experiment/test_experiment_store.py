"""The SQLite store: round trip, read API, spec identity, --add, one transaction per batch."""

from __future__ import annotations

import hashlib
import json
import sqlite3

import numpy as np
import pytest

from floats.errors import FloatsError
from floats.experiment.spec import parse_spec
from floats.experiment.store import (
    RUN_COLUMNS,
    VARIANT_COLUMNS,
    Store,
    read_runs,
    read_spec,
    read_trace,
    status,
    store_path,
)
from floats.experiment.traces import decode_trace, encode_trace

GRID = {
    "name": "st", "root_seed": 5, "replicates": 2, "courses": ["single-0", "double-50"],
    "winds": ["A", "I"], "controllers": [{"kind": "t1"}, {"kind": "it2", "fou": [10]}],
}


def _spec(**kw):
    return parse_spec(dict(GRID, **kw), check=False)


def _row(key, i, status="done"):
    if status == "failed":
        return {"key": key, "status": "failed", "wall_time_s": 0.5, "error": "ValueError: x\ntb"}
    return {"key": key, "status": "done", "rmse_deg": 1.0 + i, "finished": i % 3 != 0,
            "finish_time_s": None if i % 3 == 0 else 90.0 + i, "distance_m": 500.0 + i,
            "mean_cross_track_m": 0.5, "rudder_effort_deg": 2.0, "n_steps": 90 + i,
            "wall_time_s": 0.01}


def _digest(path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def test_round_trip_and_read_api(tmp_path):
    spec = _spec()
    with Store.open(tmp_path, spec) as store:
        todo = store.todo()
        assert len(todo) == spec.n_runs == 16
        trace = {"time_s": np.arange(4.0), "x_m": np.array([0.0, 1.5, 2.5, np.nan])}
        store.write_batch([_row(p.key, i) for i, p in enumerate(todo[:5])],
                          {todo[0].key: encode_trace(trace)}, batch_id=0)
        store.write_batch([_row(todo[5].key, 5, "failed")], batch_id=1)
        assert len(store.todo()) == 10 and len(store.todo(retry_failed=True)) == 11
    runs = read_runs(tmp_path)
    assert list(runs) == list(RUN_COLUMNS) + list(VARIANT_COLUMNS)
    assert all(len(v) == 6 for v in runs.values())
    assert list(runs["key"]) == [p.key for p in todo[:6]]  # study order
    assert runs["status"].tolist() == ["done"] * 5 + ["failed"]
    assert runs["controller"][0] == "t1" and runs["fou"][0] == 0.0
    assert runs["replicate"].tolist() == [p.replicate for p in todo[:6]]
    assert runs["course"].tolist() == [p.course_name for p in todo[:6]]
    assert runs["rmse_deg"][:5].tolist() == [1.0, 2.0, 3.0, 4.0, 5.0]
    assert np.isnan(runs["rmse_deg"][5]) and np.isnan(runs["finish_time_s"][0])  # DNF
    assert runs["finished"].dtype == bool and runs["finished"][:5].tolist() == [
        False, True, True, False, True]
    assert runs["n_steps"].dtype == np.int64 and runs["error"][5].startswith("ValueError")
    got = read_trace(tmp_path, todo[0].key)
    assert set(got) == set(trace) and np.array_equal(got["x_m"], trace["x_m"], equal_nan=True)
    assert read_trace(tmp_path, todo[1].key) is None and read_trace(tmp_path, "nokey") is None
    spec_back = read_spec(tmp_path)
    assert spec_back["name"] == "st" and spec_back["replicates"] == 2
    assert spec_back["controllers"][1]["fou"] == 10.0
    assert spec_back["course_defs"]["double-50"]["waypoints"][1] == [50.0, 500.0]
    st = status(tmp_path)
    assert (st["total"], st["done"], st["failed"], st["missing"]) == (16, 5, 1, 10)
    assert st["by_controller"]["t1"] == {"total": 8, "done": 5, "failed": 1, "missing": 2}


def test_empty_store_reads_typed_empty_columns(tmp_path):
    Store.open(tmp_path, _spec()).close()
    runs = read_runs(tmp_path)
    assert runs["rmse_deg"].dtype == np.float64 and len(runs["key"]) == 0


def test_a_run_is_stored_once_and_a_failed_batch_leaves_nothing(tmp_path):
    with Store.open(tmp_path, _spec()) as store:
        todo = store.todo()
        store.write_batch([_row(todo[0].key, 0)])
        with pytest.raises(sqlite3.IntegrityError):
            store.write_batch([_row(todo[1].key, 1), _row(todo[0].key, 0)])
        assert store.stored_keys() == {todo[0].key}  # the whole second batch rolled back
        # a failed run may be replaced (--retry-failed), a done one never
        store.write_batch([_row(todo[2].key, 2, "failed")])
        store.write_batch([_row(todo[2].key, 2)])
        assert store.stored_keys("done") == {todo[0].key, todo[2].key}


def test_failed_runs_are_replaced_in_later_sessions_too(tmp_path):
    """write_batch looks failed rows up only while the store holds some: the count must follow
    reopening, replacing and failing again."""
    with Store.open(tmp_path, _spec()) as store:
        todo = store.todo()
        store.write_batch([_row(todo[0].key, 0, "failed"), _row(todo[1].key, 1, "failed")])
    with Store.open(tmp_path, _spec()) as store:  # a new session: counted from the file
        store.write_batch([_row(todo[0].key, 0)])  # replaced (the other failed one remains)
        store.write_batch([_row(todo[1].key, 1, "failed")])  # failed again: replaced too
    with Store.open(tmp_path, _spec()) as store:
        store.write_batch([_row(todo[1].key, 1), _row(todo[2].key, 2)])
        with pytest.raises(sqlite3.IntegrityError):  # done runs are never replaced
            store.write_batch([_row(todo[0].key, 0)])
    runs = read_runs(tmp_path)
    assert sorted(runs["key"]) == sorted(p.key for p in todo[:3])
    assert set(runs["status"]) == {"done"}
    st = status(tmp_path, check="full")
    assert (st["done"], st["failed"]) == (3, 0)


def test_different_spec_refused_and_store_untouched(tmp_path):
    with Store.open(tmp_path, _spec()) as store:
        store.write_batch([_row(store.todo()[0].key, 0)])
    before = _digest(store_path(tmp_path))
    with pytest.raises(FloatsError,
                       match=r"^--out: .* holds a different experiment .*'replicates'"):
        Store.open(tmp_path, _spec(replicates=3))
    assert _digest(store_path(tmp_path)) == before
    # name / batch size do not change the grid: accepted
    Store.open(tmp_path, _spec(name="renamed", batch_size=3)).close()
    assert read_spec(tmp_path)["name"] == "st"


def test_add_extends_the_grid_and_keeps_runs(tmp_path):
    with Store.open(tmp_path, _spec()) as store:
        first = store.todo()[0].key
        store.write_batch([_row(first, 0)])
    with Store.open(tmp_path, _spec(controllers=[{"kind": "pid"}], replicates=3),
                    add=True) as store:
        assert store.spec.n_runs == 3 * 2 * 2 * 3
        assert first not in {p.key for p in store.todo()}
    spec = read_spec(tmp_path)
    assert [c["kind"] for c in spec["controllers"]] == ["t1", "it2", "pid"]
    assert status(tmp_path)["total"] == 36 and status(tmp_path)["done"] == 1
    with sqlite3.connect(store_path(tmp_path)) as con:
        modes = [m for (m,) in con.execute("SELECT mode FROM specs ORDER BY id")]
    assert modes == ["create", "add"]
    # resuming without a config uses the stored (extended) spec
    with Store.open(tmp_path, None) as store:
        assert store.spec.n_runs == 36


def test_reading_missing_or_foreign_store(tmp_path):
    with pytest.raises(FloatsError, match=r"^experiment: no floats experiment"):
        read_runs(tmp_path)
    (tmp_path / "floats.sqlite").write_bytes(b"not a database at all" * 10)
    with pytest.raises(FloatsError, match=r"^experiment: .* is not a floats store"):
        read_spec(tmp_path)
    with pytest.raises(FloatsError, match=r"^--out: no floats experiment .* to resume"):
        Store.open(tmp_path / "nothing", None)


def test_trace_codec_round_trip():
    t = {"a": np.arange(5, dtype=np.int64), "b": np.linspace(0, 1, 7)}
    back = decode_trace(encode_trace(t))
    assert all(np.array_equal(back[k], t[k]) and back[k].dtype == t[k].dtype for k in t)


def test_trace_blob_is_a_standard_npz_and_old_blobs_still_decode():
    import io
    import zipfile

    rng = np.random.default_rng(4)
    t = {"time_s": np.arange(130) * 1.0, "x_m": rng.normal(size=130),
         "waypoint_index": rng.integers(0, 3, 130), "empty": np.zeros(0),
         "flag": rng.random(9) < 0.5, "f4": rng.random(3).astype(np.float32)}
    blob = encode_trace(t)
    with zipfile.ZipFile(io.BytesIO(blob)) as z:
        assert z.testzip() is None  # every member's CRC checks
        assert z.namelist() == [f"{k}.npy" for k in t]
        assert {i.compress_type for i in z.infolist()} == {zipfile.ZIP_DEFLATED}
    with np.load(io.BytesIO(blob), allow_pickle=False) as z:
        assert list(z.files) == list(t)
        for k, v in t.items():
            assert z[k].dtype == v.dtype and z[k].tobytes() == v.tobytes(), k
    assert encode_trace(t) == blob  # the same bytes whenever written
    old = io.BytesIO()
    np.savez_compressed(old, **t)  # what earlier floats stored
    back = decode_trace(old.getvalue())
    assert all(back[k].tobytes() == v.tobytes() for k, v in t.items())
    two_d = decode_trace(encode_trace({"m": np.eye(3)}))  # not 1-D: the general writer
    assert np.array_equal(two_d["m"], np.eye(3))


def test_versions_recorded(tmp_path):
    Store.open(tmp_path, _spec()).close()
    with sqlite3.connect(store_path(tmp_path)) as con:
        v = json.loads(con.execute("SELECT value FROM meta WHERE name='versions'").fetchone()[0])
        mode = con.execute("PRAGMA journal_mode").fetchone()[0]
    assert {"floats", "numpy", "python"} <= set(v) and mode == "wal"


def test_one_writer_at_a_time(tmp_path):
    spec = _spec()
    with Store.open(tmp_path, spec):
        with pytest.raises(FloatsError, match=r"^--out: .* is being written by another floats run"):
            Store.open(tmp_path, spec)
        assert status(tmp_path)["total"] == 16  # readers are not blocked
    Store.open(tmp_path, spec).close()  # released on close


def test_a_store_of_another_schema_is_not_written(tmp_path):
    Store.open(tmp_path, _spec()).close()
    with sqlite3.connect(store_path(tmp_path)) as con:
        con.execute("UPDATE meta SET value = '99' WHERE name = 'schema_version'")
    con.close()
    with pytest.raises(FloatsError, match=r"^--out: .* has store schema 99"):
        Store.open(tmp_path, _spec())
    assert status(tmp_path)["total"] == 16  # still readable


def test_reading_a_store_does_not_load_the_simulator(tmp_path):
    """read_runs / read_spec / status label runs without importing numba (the report's start)."""
    import subprocess
    import sys

    spec = _spec(controllers=[{"kind": "t1"}, {"kind": "it2", "fou": [{"e": 20, "de": 10}]}],
                 designs=["tuned", "weaving"])
    with Store.open(tmp_path, spec) as store:
        store.write_batch([_row(p.key, i) for i, p in enumerate(store.todo())])
    code = ("import sys; from floats.experiment.store import read_runs, read_spec, status; "
            f"r = read_runs({str(tmp_path)!r}); read_spec({str(tmp_path)!r}); "
            f"status({str(tmp_path)!r}); "
            "print(' '.join(sorted(set(r['fou_spec']) | set(r['design']))), "
            "'numba' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.split()
    assert out[-1] == "False", out
    assert out == ["0", "de=10,e=20", "tuned", "weaving", "False"], out


def test_the_quick_trace_check_finds_what_decoding_finds():
    """``_bad_traces`` checks each member's size and CRC-32 instead of building the arrays:
    every single flipped byte of a trace that decoding rejects, it rejects too."""
    import sqlite3

    import numpy as np

    from floats.experiment import store as st

    rng = np.random.default_rng(0)
    blob = st.encode_trace({"x_m": rng.normal(size=50), "y_m": rng.normal(size=50),
                            "steps": np.arange(50)})
    assert st._trace_intact(blob)
    con = sqlite3.connect(":memory:")
    con.execute("CREATE TABLE traces (key TEXT PRIMARY KEY, npz BLOB)")
    rows = []
    for i in range(0, len(blob), 7):
        bad = bytearray(blob)
        bad[i] ^= 0x5A
        rows.append((f"k{i}", bytes(bad)))
    con.executemany("INSERT INTO traces VALUES (?, ?)", rows)
    expect = []
    for key, b in rows:
        try:
            st.decode_trace(b)
        except Exception:  # noqa: BLE001
            expect.append(key)
    assert sorted(st._bad_traces(con)) == sorted(expect)
    assert len(expect) > len(rows) // 2


def test_the_one_query_read_checks_the_rows_it_returns(tmp_path):
    """read_runs selects each row once, with its checksum and plan: a value changed behind
    the store's back, a damaged key and a missing checksum are caught in that same read (as
    :func:`_bad_rows`, used by ``status --check``, finds them), and a store made before
    checksums reads its planned runs as it did."""
    from floats.experiment.store import StoreError, _bad_rows

    spec = _spec()
    with Store.open(tmp_path, spec) as store:
        todo = store.todo()
        store.write_batch([_row(p.key, i) for i, p in enumerate(todo[:6])], batch_id=0)
    good = read_runs(tmp_path)
    path = store_path(tmp_path)
    damages = [  # (what is changed, in which run, the key the damaged run is stored under)
        ("UPDATE runs SET rmse_deg = rmse_deg + 1e-9 WHERE key = ?", todo[2].key, todo[2].key),
        ("UPDATE runs SET key = 'X' || substr(key, 2) WHERE key = ?", todo[4].key,
         "X" + todo[4].key[1:]),
        ("DELETE FROM checks WHERE key = ?", todo[1].key, todo[1].key),
    ]
    for i, (sql, key, damaged) in enumerate(damages):
        copy = tmp_path / f"c{i}"
        copy.mkdir()
        with sqlite3.connect(path) as src, sqlite3.connect(store_path(copy)) as dst:
            src.backup(dst)
            dst.execute(sql, (key,))
        with sqlite3.connect(store_path(copy)) as con:
            assert _bad_rows(con) == [damaged]
        with pytest.raises(StoreError, match="1 stored runs no longer match their checksum"):
            read_runs(copy)
    old = tmp_path / "old"  # before checksums: no checks table, no 'checksums' mark
    old.mkdir()
    with sqlite3.connect(path) as src, sqlite3.connect(store_path(old)) as dst:
        src.backup(dst)
        dst.execute("DROP TABLE checks")
        dst.execute("DELETE FROM meta WHERE name = 'checksums'")
        dst.execute("UPDATE runs SET key = 'X' || substr(key, 2) WHERE key = ?", (todo[4].key,))
    runs = read_runs(old)  # the unplanned row is left out, the others read as they were
    keep = good["key"] != todo[4].key
    assert runs["key"].tolist() == good["key"][keep].tolist()
    for name in good:
        assert np.array_equal(runs[name], good[name][keep]) or name in ("rmse_deg",
                                                                           "finish_time_s")
    assert np.array_equal(runs["rmse_deg"], good["rmse_deg"][keep], equal_nan=True)
    assert np.array_equal(runs["finish_time_s"], good["finish_time_s"][keep], equal_nan=True)
