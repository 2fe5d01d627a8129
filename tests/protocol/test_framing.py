"""RequestFramer without sockets."""

from __future__ import annotations

import re

from hypothesis import given, settings
from hypothesis import strategies as st

from floats.protocol.framing import RequestFramer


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


def test_overlong_is_cut_at_255_bytes_as_tracksail_and_the_rest_discarded_to_its_end():
    f = RequestFramer(max_bytes=255)
    assert f.feed(b"x" * 256 + b"\nget a\n", 0.0) == [b"x" * 255, b"get a"]
    assert f.feed(b"get compass " + b"y" * 300, 1.0) == [(b"get compass " + b"y" * 300)[:255]]
    assert f.feed(b"y" * 3000, 1.1) == []  # the same overlong request, still arriving
    assert f.feed(b"yyy\nget b\n", 1.15) == [b"get b"]
    assert f.feed(b"z" * 200, 2.0) == []
    assert f.feed(b"z" * 100 + b"\n", 2.1) == [b"z" * 255]


def test_overlong_unterminated_input_never_deafens_a_raw_client():
    """A client that never sends terminators: after an overlong request, its next read (a new
    request, as Tracksail reads them) is heard at once, or after a pause of idle_s."""
    f = RequestFramer(max_bytes=255, idle_s=0.2)
    assert f.feed(b"A" * 300, 0.0) == [b"A" * 255]
    assert f.feed(b"get compass", 0.01) == [b"get compass"]  # looks like a request: resync
    assert f.feed(b"B" * 400, 1.0) == [b"B" * 255]
    assert f.feed(b"B" * 10, 1.05) == []                      # more of the same junk
    assert f.feed(b"\x01GET wind_dir", 1.06) == [b"\x01GET wind_dir"]
    assert f.feed(b"C" * 400, 2.0) == [b"C" * 255]
    assert f.feed(b"hello", 2.5) == [b"hello"]               # after a pause: a new request


def test_overlong_then_terminated_request_from_a_terminating_client():
    f = RequestFramer(max_bytes=255, idle_s=0.2)
    assert f.feed(b"get compass\n", 0.0) == [b"get compass"]
    assert f.feed(b"x" * 300, 1.0) == [b"x" * 255]
    assert f.feed(b"get wind_dir\n", 1.01) == [b"get wind_dir"]  # not swallowed


def test_per_read_takes_several_requests_in_one_read_as_one():
    f = RequestFramer(per_read=True)
    assert f.feed(b"get compass\nget wind_dir\n", 0.0) == [b"get compass\nget wind_dir\n"]
    assert f.feed(b"get compass\0get wind_dir", 1.0) == [b"get compass\0get wind_dir"]
    assert f.feed(b"get compass\r\n", 2.0) == [b"get compass"]
    assert f.feed(b"get compass\0", 3.0) == [b"get compass"]
    assert f.feed(b"get compass", 4.0) == [b"get compass"]


@given(st.binary(max_size=600), st.integers(1, 50))
@settings(max_examples=100, deadline=None)
def test_any_split_of_a_terminated_stream_gives_the_same_requests(data, cut):
    # (a piece that starts like a request, "get "/"set ", resynchronises an overlong request
    # early by design: excluded here)
    data = re.sub(rb"(?i)[gs]et ", b"", data) + b"\n"
    whole = RequestFramer()
    whole.seen_terminator = True
    expected = whole.feed(data, 0.0)
    parts = RequestFramer()
    parts.seen_terminator = True
    got = []
    for i in range(0, len(data), cut):
        got += parts.feed(data[i:i + cut], 0.0)
    assert got == expected
