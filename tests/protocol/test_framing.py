"""RequestFramer without sockets."""

from __future__ import annotations

from hypothesis import given, settings
from hypothesis import strategies as st

from floats.protocol.framing import OVERLONG, RequestFramer


def test_terminators_and_empty_requests():
    f = RequestFramer()
    assert f.feed(b"get a\0get b\nget c\r\nget d\r\n\0\n", 0.0) == [
        b"get a", b"get b", b"get c", b"get d"]
    assert f.pending == 0


def test_raw_client_requests_answered_per_read_unless_incomplete():
    f = RequestFramer(idle_s=0.2)
    assert f.feed(b"get compass", 0.0) == [b"get compass"]
    assert f.feed(b"set rud", 1.0) == []
    assert f.deadline() == 1.2
    assert f.feed(b"der 5", 1.1) == [b"set rudder 5"]
    assert f.feed(b"get wind", 2.0) == []
    assert f.flush_due(2.1) == []
    assert f.flush_due(2.25) == [b"get wind"]


def test_terminated_client_waits_for_terminator_or_idle():
    f = RequestFramer(idle_s=0.2)
    assert f.feed(b"get compass\n", 0.0) == [b"get compass"]
    assert f.feed(b"get compass", 1.0) == []  # this client uses terminators: wait for one
    assert f.feed(b"\n", 1.05) == [b"get compass"]
    assert f.feed(b"get time", 2.0) == []
    assert f.flush_due(2.3) == [b"get time"]


def test_overlong_is_reported_once_and_discarded_to_its_end():
    f = RequestFramer(max_bytes=255)
    assert f.feed(b"x" * 256 + b"\nget a\n", 0.0) == [OVERLONG, b"get a"]
    assert f.feed(b"y" * 300, 1.0) == [OVERLONG]
    assert f.feed(b"y" * 3000, 1.1) == []
    assert f.feed(b"yyy\nget b\n", 1.2) == [b"get b"]
    assert f.feed(b"z" * 200, 2.0) == []
    assert f.feed(b"z" * 100 + b"\n", 2.1) == [OVERLONG]


@given(st.binary(max_size=600), st.integers(1, 50))
@settings(max_examples=100, deadline=None)
def test_any_split_of_a_terminated_stream_gives_the_same_requests(data, cut):
    data = data + b"\n"
    whole = RequestFramer()
    whole.seen_terminator = True
    expected = whole.feed(data, 0.0)
    parts = RequestFramer()
    parts.seen_terminator = True
    got = []
    for i in range(0, len(data), cut):
        got += parts.feed(data[i:i + cut], 0.0)
    assert got == expected
