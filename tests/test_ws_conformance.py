"""The websocket layer against the RFC 6455 cases that matter to this server, with a raw frame writer
over a real socket (tests/rawws.py): fragmentation, control frames between fragments, malformed
control and close frames, the close handshake — and the match session behind it stays consistent."""

import socket
import struct
import time

import msgpack
import pytest

import rawws
from rawws import BINARY, CLOSE, CONT, PING, PONG, TEXT, close_frame, frame, handshake, message
from topowrestle.net.live import LiveServer

pytestmark = pytest.mark.process


@pytest.fixture(scope="module")
def server():
    with LiveServer({"keepalive_interval_s": 30, "keepalive_timeout_s": 30}) as live:
        yield live
        assert live.alive(), live.log()
        assert "Traceback" not in live.log(), live.log()


def join_payload(match_id: str, **extra) -> bytes:
    return msgpack.packb({"type": "join", "protocol": 1, "match": match_id, **extra})


def first_binary(sock: socket.socket) -> dict:
    """The next protocol message, answering nothing and skipping control frames."""
    while True:
        _, opcode, payload = rawws.read_frame(sock)
        if opcode == BINARY:
            return rawws.decoded([(opcode, payload)])[0]
        assert opcode in (PING, PONG), (opcode, payload)


def assert_closed(sock: socket.socket, code: int) -> None:
    """The server sends a close frame with ``code`` (after any frames already under way), then ends TCP."""
    _, got = rawws.read_until_close(sock)
    assert got == code
    sock.settimeout(5)
    try:
        rest = sock.recv(1 << 16)
        while rest:
            rest = sock.recv(1 << 16)
    except ConnectionResetError:
        pass


def joined(server: LiveServer) -> tuple[socket.socket, str]:
    mid = server.create_match()["id"]
    sock = handshake(server.port)
    sock.sendall(message({"type": "join", "protocol": 1, "match": mid, "role": "spectator"}))
    assert first_binary(sock)["type"] == "welcome"
    return sock, mid


def test_a_fragmented_message_is_reassembled(server):
    mid = server.create_match()["id"]
    sock = handshake(server.port)
    data = join_payload(mid, seat=0)
    sock.sendall(frame(BINARY, data[:5], fin=False) + frame(CONT, data[5:12], fin=False) + frame(CONT, data[12:]))
    welcome = first_binary(sock)
    assert welcome["type"] == "welcome" and welcome["seat"] == 0
    sock.close()


def test_a_ping_between_fragments_is_answered_and_the_message_still_arrives(server):
    mid = server.create_match()["id"]
    sock = handshake(server.port)
    data = join_payload(mid, role="spectator")
    sock.sendall(frame(BINARY, data[:7], fin=False) + frame(PING, b"between") + frame(CONT, data[7:]))
    seen = []
    while len(seen) < 2:
        _, opcode, payload = rawws.read_frame(sock)
        if opcode == PONG and payload == b"between":
            seen.append("pong")
        elif opcode == BINARY and rawws.decoded([(opcode, payload)])[0]["type"] == "welcome":
            seen.append("welcome")
    assert sorted(seen) == ["pong", "welcome"]
    sock.close()


def test_an_unsolicited_pong_is_ignored(server):
    sock, _ = joined(server)
    sock.sendall(frame(PONG, b"nobody asked") + message({"type": "ping", "id": 7}))
    while (reply := first_binary(sock))["type"] != "pong":
        pass
    assert reply["id"] == 7
    sock.close()


@pytest.mark.parametrize("bad", [
    pytest.param(frame(PING, b"x", fin=False), id="fragmented-control-frame"),
    pytest.param(frame(PING, b"p" * 126), id="control-frame-over-125-bytes"),
    pytest.param(frame(CONT, b"orphan"), id="continuation-without-a-message"),
    pytest.param(frame(BINARY, b"\x81", fin=False) + frame(BINARY, b"\x81"), id="new-message-inside-a-fragmented-one"),
    pytest.param(frame(BINARY, b"\x80", rsv=4), id="rsv1-without-an-extension"),
    pytest.param(frame(BINARY, b"\x80", mask=False), id="unmasked-client-frame"),
    pytest.param(frame(0x3, b""), id="reserved-data-opcode"),
    pytest.param(frame(0xB, b""), id="reserved-control-opcode"),
    pytest.param(frame(CLOSE, b"\x03"), id="one-byte-close-payload"),
    pytest.param(close_frame(999), id="close-code-below-1000"),
    pytest.param(close_frame(1005), id="close-code-1005-never-on-the-wire"),
    pytest.param(close_frame(1006), id="close-code-1006-never-on-the-wire"),
    pytest.param(close_frame(1016), id="close-code-unassigned"),
])
def test_protocol_errors_close_with_1002(server, bad):
    sock, _ = joined(server)
    sock.sendall(bad)
    assert_closed(sock, 1002)


@pytest.mark.parametrize("bad", [
    pytest.param(close_frame(1000, b"\xff\xfe bad"), id="invalid-utf8-close-reason"),
    pytest.param(close_frame(1000, b"\xed\xa0\x80"), id="surrogate-in-close-reason"),
    pytest.param(frame(TEXT, b"\xc3\x28"), id="invalid-utf8-text-frame"),
    pytest.param(frame(TEXT, b"\xce\xba\xe1", fin=False) + frame(CONT, b"\xbd\xff"),
                 id="invalid-utf8-across-fragments"),
])
def test_invalid_utf8_closes_with_1007(server, bad):
    sock, _ = joined(server)
    sock.sendall(bad)
    assert_closed(sock, 1007)


@pytest.mark.parametrize("code", [1000, 1001, 3000, 4999])
def test_a_client_close_is_echoed_and_the_connection_ends(server, code):
    sock, mid = joined(server)
    sock.sendall(close_frame(code, "bye ✓".encode()))
    assert_closed(sock, code)
    deadline = time.monotonic() + 10
    while server.status(mid)["spectators"] and time.monotonic() < deadline:
        time.sleep(0.05)
    assert server.status(mid)["spectators"] == 0  # the session behind it is gone


def test_an_empty_close_is_answered_with_an_empty_close(server):
    sock, _ = joined(server)
    sock.sendall(frame(CLOSE, b""))
    _, code = rawws.read_until_close(sock)
    assert code is None


def test_the_server_initiated_close_completes_when_the_client_answers(server):
    mid = server.create_match()["id"]
    sock = handshake(server.port)
    sock.sendall(message({"type": "join", "protocol": 1, "match": mid, "seat": 0}))
    assert first_binary(sock)["type"] == "welcome"
    sock.sendall(message({"type": "leave"}))
    _, code = rawws.read_until_close(sock)
    assert code == 1000
    sock.sendall(close_frame(1000))
    sock.settimeout(5)
    assert sock.recv(1 << 16) == b""  # the close handshake is complete: the server ends TCP
    assert not server.status(mid)["players"][0]["taken"]


def test_a_player_whose_connection_breaks_the_protocol_is_reported_away(server):
    mid = server.create_match()["id"]
    sock = handshake(server.port)
    sock.sendall(message({"type": "join", "protocol": 1, "match": mid, "seat": 0}))
    assert first_binary(sock)["type"] == "welcome"
    sock.sendall(frame(CONT, b"orphan"))
    assert_closed(sock, 1002)
    deadline = time.monotonic() + 10
    while server.status(mid)["players"][0]["connected"] and time.monotonic() < deadline:
        time.sleep(0.05)
    player = server.status(mid)["players"][0]
    assert player["taken"] and not player["connected"]  # held for a resume, as any dropped connection


def test_a_close_frame_payload_is_at_most_125_bytes(server):
    sock, _ = joined(server)
    sock.sendall(frame(CLOSE, struct.pack("!H", 1000) + b"r" * 124))
    assert_closed(sock, 1002)
