"""open_trace: a stored trace read lazily, straight from the layout encode_trace writes, with
numpy.load's answers (the same arrays, dtypes and bytes; damage found when a member is read)."""

from __future__ import annotations

import io
import struct
import zlib

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from floats.experiment.traces import decode_trace, encode_trace, open_trace

_DTYPES = ["<f8", "<f4", "<i8", "<i4", "|b1", "|u1", ">f8"]


@settings(max_examples=60, deadline=None)
@given(st.dictionaries(st.from_regex(r"[a-z_]{1,12}", fullmatch=True),
                       st.tuples(st.sampled_from(_DTYPES), st.integers(0, 300)),
                       min_size=1, max_size=6),
       st.integers(0, 2**32 - 1))
def test_open_trace_reads_what_numpy_load_reads(fields, seed):
    rng = np.random.default_rng(seed)
    trace = {k: (rng.normal(size=n) * 1e3).astype(dt) for k, (dt, n) in fields.items()}
    blob = encode_trace(trace)
    got = open_trace(blob)
    assert type(got).__name__ == "_Members"  # the direct path, not numpy.load's
    with np.load(io.BytesIO(blob), allow_pickle=False) as z:
        assert list(got) == list(z.files) == list(trace)
        for k in trace:
            a = got[k]
            assert a.dtype == z[k].dtype and a.shape == z[k].shape
            assert a.tobytes() == z[k].tobytes() and a.flags.writeable
    assert decode_trace(blob).keys() == trace.keys()


def test_open_trace_inflates_only_what_is_read():
    trace = {"x_m": np.arange(5.0), "y_m": np.arange(5.0) * 2, "rudder_deg": np.ones(5)}
    got = open_trace(encode_trace(trace))
    assert len(got) == 3 and "x_m" in got and "time_s" not in got
    assert np.array_equal(got["y_m"], trace["y_m"])
    assert set(got._arrays) == {"y_m"}
    with pytest.raises(KeyError):
        got["time_s"]


def test_other_archives_go_through_numpy_load():
    trace = {"t": np.arange(4.0), "m": np.eye(3)}
    buf = io.BytesIO()
    np.savez_compressed(buf, **trace)  # zip64 extras: not encode_trace's layout
    for blob in (buf.getvalue(), encode_trace(trace)):  # (2-D: the general writer)
        got = open_trace(blob)
        assert type(got).__name__ == "_NpzMembers"
        assert all(np.array_equal(got[k], v) for k, v in trace.items())
    with pytest.raises(Exception):  # noqa: B017, PT011 - numpy's own error for garbage
        open_trace(b"not a zip archive at all")
    npy = io.BytesIO()
    np.save(npy, np.arange(3.0))
    with pytest.raises(ValueError, match="archive"):
        open_trace(npy.getvalue())


def _flip(blob: bytes, at: int) -> bytes:
    b = bytearray(blob)
    b[at] ^= 0x01
    return bytes(b)


def test_a_damaged_member_raises_when_read_and_only_then():
    trace = {"x_m": np.linspace(0.0, 1.0, 200), "y_m": np.linspace(5.0, 9.0, 200)}
    blob = encode_trace(trace)
    # the first member's deflated data starts after its 30-byte local header and its name
    n_name = struct.unpack_from("<H", blob, 26)[0]
    start = 30 + n_name
    bad = _flip(blob, start + 20)
    got = open_trace(bad)
    assert np.array_equal(got["y_m"], trace["y_m"])  # the other member is intact
    with pytest.raises((ValueError, zlib.error)):
        got["x_m"]
    with pytest.raises((ValueError, zlib.error)):
        decode_trace(bad)


def test_a_header_that_lies_about_its_size_is_damage():
    """A member whose .npy header names more elements than its bytes hold (its CRC rewritten
    to match, as a bug could write it) is not read as an array."""
    raw = (b"\x93NUMPY\x01\x00" + struct.pack("<H", 118)
           + (b"{'descr': '<f8', 'fortran_order': False, 'shape': (9,), }".ljust(117) + b"\n")
           + np.arange(3.0).tobytes())
    comp = zlib.compress(raw, 1, -15)
    crc = zlib.crc32(raw)
    name = b"x_m.npy"
    local = struct.pack("<IHHHHHIIIHH", 0x04034B50, 20, 0, 8, 0, 33, crc, len(comp), len(raw),
                        len(name), 0) + name + comp
    central = struct.pack("<IHHHHHHIIIHHHHHII", 0x02014B50, 20, 20, 0, 8, 0, 33, crc,
                          len(comp), len(raw), len(name), 0, 0, 0, 0, 0, 0) + name
    end = struct.pack("<IHHHHIIH", 0x06054B50, 0, 0, 1, 1, len(central), len(local), 0)
    got = open_trace(local + central + end)
    assert type(got).__name__ == "_Members"
    with pytest.raises(ValueError, match="header"):
        got["x_m"]
