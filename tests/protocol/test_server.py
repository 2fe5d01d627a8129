"""The server over real loopback sockets, with a fake boat."""

from __future__ import annotations

import socket
import time

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from floats.protocol import commands as c

from .conftest import ask, connect, read_reply

ALL_GETS = [
    ("get compass", "5"), ("get wind_dir", "175"), ("get waypointdir", "357"),
    ("get waypointdist", "150"), ("get waypointnum", "0"), ("get numofwaypoints", "2"),
    ("get northing", "52.40123456"), ("get easting", "-4.0998765"),
    ("get waypointnorthing 1", "500"), ("get waypointeasting 1", "25"),
    ("get lastwaypointnorthing", "0"), ("get lastwaypointeasting", "0"), ("get sail", "60"),
    ("get wind_speed", "7"), ("get speed", "3.25"), ("get time", "12.3"),
    ("get rudder", "340"), ("get status", "sailing"),
]


def test_every_get_over_the_wire(server):
    with connect(server) as s:
        for req, reply in ALL_GETS:
            assert ask(s, req) == reply, req


def test_every_set_and_error_over_the_wire(server, fake_boat):
    with connect(server) as s:
        assert ask(s, "set rudder 300") == "OK"
        assert ask(s, "set sail 20") == "OK"
        assert ask(s, "set waypoint 1") == "OK"
        assert fake_boat.rudder_cmds == [-60.0] and fake_boat.sheet_cmds == [20.0]
        assert fake_boat.skips == 1
        assert ask(s, "set rudder 361") == c.ERR_RANGE
        assert ask(s, "set foo 1") == c.ERR_SET_COMMAND
        assert ask(s, "get foo") == c.ERR_COMMAND
        assert ask(s, "jump") == c.ERR_MODE
        assert ask(s, "set unwind") == c.ERR_SET_COMMAND
        assert ask(s, "get compass") == "5"  # still served after every error


@pytest.mark.parametrize("terminator", [b"\0", b"\n", b"\r\n", b"\r", b"\n\0", b""])
def test_each_terminator(server, terminator):
    with connect(server) as s:
        for _ in range(3):
            assert ask(s, "get compass", terminator) == "5"
            assert ask(s, "set rudder 10", terminator) == "OK"
        s.settimeout(0.3)
        with pytest.raises(TimeoutError):  # exactly one reply per request, nothing extra
            s.recv(1)


def test_unterminated_prefix_waits_then_answers(server):
    with connect(server) as s:
        s.sendall(b"get comp")
        time.sleep(0.05)
        s.sendall(b"ass")
        assert read_reply(s) == b"5\0"
        t0 = time.monotonic()
        s.sendall(b"get wind")  # a prefix of wind_dir and wind_speed: answered after idle_s
        assert read_reply(s) == c.ERR_COMMAND.encode() + b"\0"
        assert time.monotonic() - t0 >= 0.1


def test_terminated_client_split_across_writes(server):
    with connect(server) as s:
        assert ask(s, "get compass") == "5"       # the client uses terminators
        s.sendall(b"set rud")
        time.sleep(0.03)
        s.sendall(b"der 9")
        time.sleep(0.03)
        s.sendall(b"0\n")
        assert read_reply(s) == b"OK\0"


def test_pipelined_requests_answered_in_order(server):
    with connect(server) as s:
        s.sendall(b"get compass\nget waypointnum\0get status\r\nget numofwaypoints\n")
        replies = [read_reply(s) for _ in range(4)]
        assert replies == [b"5\0", b"0\0", b"sailing\0", b"2\0"]


def test_two_clients_at_once(server):
    a, b = connect(server), connect(server)
    with a, b:
        for i in range(50):
            a.sendall(b"get compass\n")
            b.sendall(b"set rudder %d\n" % (i % 90))
            assert read_reply(b) == b"OK\0"
            assert read_reply(a) == b"5\0"
        assert server.n_clients == 2


def test_client_disconnecting_mid_request(server):
    s = connect(server)
    s.sendall(b"get comp")
    s.close()
    s2 = connect(server)
    s2.sendall(b"set rudder 4")
    s2.shutdown(socket.SHUT_RDWR)
    s2.close()
    with connect(server) as other:
        assert ask(other, "get compass") == "5"
    deadline = time.monotonic() + 2
    while server.n_clients > 0 and time.monotonic() < deadline:
        time.sleep(0.01)
    assert server.n_clients == 0


def test_overlong_lines(server):
    with connect(server) as s:
        # Tracksail's 255-byte read: the first 255 bytes are the request, the rest dropped
        assert ask(s, b"get compass " + b"x" * 300) == "5"
        assert ask(s, b"x" * 300) == c.ERR_MODE
        s.sendall(b"y" * 1000)  # no terminator: one reply, then the rest is discarded ...
        assert read_reply(s) == c.ERR_MODE.encode() + b"\0"
        s.sendall(b"z" * 5000 + b"\n")  # ... up to its terminator
        assert ask(s, "get compass") == "5"
        s.settimeout(0.3)
        with pytest.raises(TimeoutError):
            s.recv(1)


def test_unterminated_overlong_never_deafens_a_raw_client(server):
    """The issue's case: after an overlong request with no terminator, a client that never
    sends terminators is still answered (its next read is its next request)."""
    with connect(server) as s:
        for _ in range(3):
            s.sendall(b"Q" * 600)
            assert read_reply(s) == c.ERR_MODE.encode() + b"\0"
            s.sendall(b"get compass")
            assert read_reply(s) == b"5\0"


def test_binary_garbage(server):
    with connect(server) as s:
        s.sendall(bytes(range(1, 256)) + b"\n")  # includes \r and \n: several requests
        s.settimeout(0.5)
        got = b""
        try:
            while True:
                chunk = s.recv(4096)
                if not chunk:
                    break
                got += chunk
        except TimeoutError:
            pass
        for reply in got.split(b"\0")[:-1]:
            assert reply.decode("ascii") in c.ERRORS
        s.settimeout(5)
        assert ask(s, "get compass") == "5"


def test_silent_client_that_never_reads_does_not_stall_others(server):
    hog = connect(server)
    hog.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
    try:
        payload = b"get northing\n" * 2000
        try:
            for _ in range(40):  # far more replies than the backlog: the hog is dropped
                hog.sendall(payload)
        except OSError:
            pass
        with connect(server) as other:
            t0 = time.monotonic()
            for _ in range(20):
                assert ask(other, "get compass") == "5"
            assert time.monotonic() - t0 < 5
    finally:
        hog.close()


@given(st.lists(st.binary(min_size=0, max_size=400), min_size=1, max_size=4))
@settings(max_examples=40, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
def test_fuzzed_requests(server, chunks):
    s = connect(server, timeout=2)
    try:
        for chunk in chunks:
            s.sendall(chunk + b"\n")
        s.sendall(b"\nget time\n")  # a sentinel: replies come in order, so it is the last
        got = b""
        try:
            while not got.endswith(b"\x0012.3\0") and got != b"12.3\0":
                data = s.recv(4096)
                if not data:
                    break  # dropped: allowed, as long as the others are served
                got += data
        except ConnectionResetError:
            pass
        for reply in got.split(b"\0")[:-1]:
            assert reply.isascii() and len(reply) < 64
    finally:
        s.close()
    with connect(server) as other:
        assert ask(other, "get compass") == "5"


def test_stop_closes_connections(fake_boat):
    from floats.protocol.server import TracksailServer

    srv = TracksailServer(fake_boat, "127.0.0.1", 0).start()
    s = connect(srv)
    assert ask(s, "get compass") == "5"
    srv.stop()
    s.settimeout(2)
    assert s.recv(10) == b""
    s.close()


def test_stop_refuses_new_connections_before_closing_any(fake_boat):
    """A client that sees stop() close its connection and reconnects at once is refused, as
    by an exited Tracksail (the listener had outlived the clients: the reconnect was queued
    in its backlog and then reset; CI saw it in the Tracksail-only probe)."""
    from floats.protocol.server import TracksailServer

    srv = TracksailServer(fake_boat, "127.0.0.1", 0).start()
    s = connect(srv)
    assert ask(s, "get compass") == "5"
    address, drop, seen = srv.address, srv._drop, []

    def drop_and_reconnect(client):
        try:
            socket.create_connection(address, timeout=1).close()
            seen.append("accepted")
        except ConnectionRefusedError:
            seen.append("refused")
        drop(client)

    srv._drop = drop_and_reconnect
    srv.stop()
    s.close()
    assert seen == ["refused"]


def test_port_in_use_is_a_floats_error(server, fake_boat):
    from floats.errors import FloatsError
    from floats.protocol.server import TracksailServer

    with pytest.raises(FloatsError, match="--host/--port"):
        TracksailServer(fake_boat, "127.0.0.1", server.address[1])


def test_a_failing_boat_never_takes_the_server_down():
    from floats.protocol.server import TracksailServer

    class BrokenBoat:
        def state(self):
            raise RuntimeError("sensor on fire")

        def set_rudder(self, r):
            raise RuntimeError("rudder jammed")

        def set_sheet(self, s):
            pass

        def skip_waypoint(self):
            pass

    def bad_callback(n):
        raise RuntimeError("callback bug")

    with TracksailServer(BrokenBoat(), "127.0.0.1", 0, on_connect=bad_callback,
                         on_disconnect=bad_callback) as srv:
        for _ in range(2):
            with connect(srv) as s:
                assert ask(s, "get compass") == c.ERR_COMMAND
                assert ask(s, "set rudder 5") == c.ERR_COMMAND
                assert ask(s, "set sail 5") == "OK"
                assert ask(s, "jump") == c.ERR_MODE
