"""A stored run's checksum, in both formats: format 2 (stores made now: the values' bytes) sees
every change of a value, a NULL for a value and a value of the wrong type, and gives the rows
SQLite hands back the checksums of the rows written; a store made with format 1 (the values'
repr) is still read, checked and written in format 1."""

import math
import sqlite3
import struct

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from test_experiment_store import _row, _spec  # (this folder is on the path: no package)

from floats.experiment import store as st_mod
from floats.experiment.store import (
    _RUN_FIELDS,
    Store,
    StoreError,
    _bad_rows,
    _row_digests,
    _row_sha,
    read_runs,
    store_path,
)

_TEXT = st.text(alphabet=st.characters(blacklist_categories=("Cs",)), max_size=12)
_FLOAT = st.floats(allow_nan=False)  # (SQLite stores no NaN: a NULL)
_INT = st.integers(-(2**40), 2**40)


def _row_values():
    parts = []
    for f in _RUN_FIELDS:
        kind = (_TEXT if f in st_mod._TEXT_FIELDS else _INT if f in st_mod._INT_FIELDS
                else _FLOAT)
        parts.append(kind if f in ("key", "status") else st.one_of(st.none(), kind))
    return st.tuples(*parts)


def _flip(v):
    """A different value of the same type (a float one unit in the last place away)."""
    if isinstance(v, float):
        bits = struct.unpack("<q", struct.pack("<d", v))[0]
        return struct.unpack("<d", struct.pack("<q", bits ^ 1))[0]
    if isinstance(v, int):
        return v + 1
    return v + "x"


@settings(max_examples=150, deadline=None)
@given(st.lists(_row_values(), min_size=1, max_size=6), st.data())
def test_format_2_sees_every_changed_value(rows, data):
    ref = _row_digests(rows, 2)
    assert all(len(d) == 24 for d in ref) and ref == [_row_digests([r], 2)[0] for r in rows]
    j = data.draw(st.integers(0, len(rows) - 1))
    i = data.draw(st.integers(0, len(_RUN_FIELDS) - 1))
    row = list(rows[j])
    v = row[i]
    row[i] = _flip(v) if v is not None else data.draw(
        {str: _TEXT, int: _INT, float: _FLOAT}[next(iter(st_mod._COLUMN_TYPES[i] - {type(None)}))])
    if row[i] == v and type(row[i]) is type(v):
        return  # (no change drawn)
    changed = _row_digests([*rows[:j], tuple(row), *rows[j + 1:]], 2)
    assert changed[j] != ref[j]
    assert changed[:j] == ref[:j] and changed[j + 1:] == ref[j + 1:]
    if v is not None and i not in (0, 1):
        row[i] = None  # a value gone
        assert _row_digests([tuple(row)], 2)[0] != ref[j]


def test_format_2_gives_a_mistyped_value_no_checksum():
    row = ("k", "done", 1.5, 1, 2.0, 3.0, 4.0, 5.0, 66, 0.1, 0, 1, "2026", None)
    good = _row_digests([row], 2)[0]
    for i, wrong in [(2, "1.5"), (8, 66.0), (0, b"k"), (13, 0)]:
        bad = list(row)
        bad[i] = wrong
        assert _row_digests([row, tuple(bad)], 2) == [good, ""]
    assert math.isnan(np.array([None], dtype=float)[0])


@settings(max_examples=60, deadline=None)
@given(st.lists(_row_values(), min_size=1, max_size=5, unique_by=lambda r: r[0]))
def test_format_2_of_rows_read_back_from_sqlite_is_that_of_the_rows_written(rows):
    con = sqlite3.connect(":memory:")
    con.execute("CREATE TABLE runs (key TEXT PRIMARY KEY, status TEXT, rmse_deg REAL, "
                "finished INTEGER, finish_time_s REAL, distance_m REAL, "
                "mean_cross_track_m REAL, rudder_effort_deg REAL, n_steps INTEGER, "
                "wall_time_s REAL, batch_id INTEGER, session_id INTEGER, finished_utc TEXT, "
                "error TEXT)")
    con.executemany(f"INSERT INTO runs VALUES ({', '.join('?' * len(_RUN_FIELDS))})", rows)
    back = con.execute(f"SELECT {', '.join(_RUN_FIELDS)} FROM runs ORDER BY rowid").fetchall()
    assert _row_digests(back, 2) == _row_digests(rows, 2)
    assert _row_digests(back, 1) == [_row_sha(r) for r in back]


def test_a_store_made_now_is_schema_2_with_format_2(tmp_path):
    with Store.open(tmp_path, _spec()) as store:
        todo = store.todo()
        store.write_batch([_row(p.key, i) for i, p in enumerate(todo[:4])], batch_id=0)
    with sqlite3.connect(store_path(tmp_path)) as con:
        assert st_mod._checksum_format(con) == 2 == st_mod.SCHEMA_VERSION
        cols = ", ".join(f"r.{c}" for c in _RUN_FIELDS)
        rows = con.execute(f"SELECT {cols}, c.sha FROM runs r JOIN checks c USING (key)"
                           ).fetchall()
    assert [r[-1] for r in rows] == _row_digests(rows, 2) != _row_digests(rows, 1)


def test_a_store_made_with_format_1_is_read_checked_and_written_in_it(tmp_path):
    spec = _spec()
    with Store.open(tmp_path, spec) as store:
        todo = store.todo()
        store.write_batch([_row(p.key, i) for i, p in enumerate(todo[:4])], batch_id=0)
    path = store_path(tmp_path)
    cols = ", ".join(_RUN_FIELDS)
    with sqlite3.connect(path) as con:  # as a store of the code before format 2 was
        con.execute("UPDATE meta SET value = '1' WHERE name = 'schema_version'")
        con.executemany("UPDATE checks SET sha = ? WHERE key = ?",
                        [(_row_sha(r), r[0]) for r in
                         con.execute(f"SELECT {cols} FROM runs").fetchall()])
    con.close()
    assert read_runs(tmp_path)["key"].size == 4
    with Store.open(tmp_path, spec) as store:  # a resume writes format 1 too
        store.write_batch([_row(p.key, i) for i, p in enumerate(todo[4:6])], batch_id=1)
    assert read_runs(tmp_path)["key"].size == 6
    with sqlite3.connect(path) as con:
        assert st_mod._checksum_format(con) == 1
        con.execute("UPDATE runs SET rmse_deg = rmse_deg + 1e-9 WHERE key = ?", (todo[5].key,))
        assert _bad_rows(con) == [todo[5].key]
    con.close()
    with pytest.raises(StoreError, match="1 stored runs no longer match their checksum"):
        read_runs(tmp_path)
