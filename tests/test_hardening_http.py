"""The lobby's HTTP API against a real server: bodies JSON cannot echo (NaN, Infinity, 1e400, lone
surrogates) get a clear 422, oversized bodies a 413, and fields are strictly typed — never a 500, never
a traceback in the log."""

import http.client
import json

import pytest

from topowrestle.net.live import LiveServer

pytestmark = pytest.mark.process


@pytest.fixture(scope="module")
def server():
    with LiveServer() as live:
        yield live
        assert live.alive(), live.log()
        assert "Traceback" not in live.log(), live.log()


def post(server: LiveServer, path: str, body: bytes, headers: dict | None = None) -> tuple[int, dict]:
    """POST raw ``body`` bytes; (status, the JSON reply — which must parse as strict JSON)."""
    conn = http.client.HTTPConnection("127.0.0.1", server.port, timeout=30)
    try:
        conn.request("POST", path, body=body, headers={"content-type": "application/json", **(headers or {})})
        response = conn.getresponse()
        raw = response.read()
    finally:
        conn.close()

    def strict(constant: str) -> None:
        raise AssertionError(f"the reply holds {constant}, which is not JSON")

    return response.status, json.loads(raw, parse_constant=strict)


UNECHOABLE = [b'{"bot_seat": NaN}', b'{"bot": "idle", "bot_seat": 1e400}', b'{"bot_seat": -Infinity}',
              b'{"id": "\\ud800"}', b'{"\\ud800": 1}', b'{"bot": "\\udfff", "bot_seat": 0}',
              b'{"id": {"\\ud800": [NaN, Infinity]}}', b'[NaN]', b'"\\ud800"', b'NaN']


@pytest.mark.parametrize("body", UNECHOABLE, ids=lambda b: b.decode())
def test_bodies_json_cannot_echo_get_a_clear_422(server, body):
    status, reply = post(server, "/api/matches", body)
    assert status == 422, reply
    assert reply["detail"] and all("msg" in error for error in reply["detail"])


@pytest.mark.parametrize("body", [b'{"move": {"name": NaN}}', b'{"move": {"\\ud800": 1}}'])
def test_the_editor_answers_the_same_inputs_with_422(server, body):
    assert post(server, "/api/editor/moves", body)[0] == 422


@pytest.mark.parametrize("seat", ['"1"', "true", "1.0", "false"])
def test_bot_seat_is_a_strict_integer(server, seat):
    status, reply = post(server, "/api/matches", f'{{"bot": "idle", "bot_seat": {seat}}}'.encode())
    assert status == 422, reply


def test_a_body_over_16_kib_is_refused_with_413(server):
    body = json.dumps({"id": "x" * (16 * 1024)}).encode()
    status, reply = post(server, "/api/matches", body)
    assert status == 413 and reply["detail"]["code"] == "too_large"
    huge = b'{"id": "' + b"y" * (10 * 1024 * 1024) + b'"}'
    status, reply = post(server, "/api/matches", huge)
    assert status == 413 and reply["detail"]["code"] == "too_large"


def test_a_chunked_body_over_the_limit_is_refused_with_413(server):
    conn = http.client.HTTPConnection("127.0.0.1", server.port, timeout=30)
    try:
        chunks = iter([b'{"id": "'] + [b"z" * 4096] * 8 + [b'"}'])
        conn.request("POST", "/api/matches", body=chunks, headers={"content-type": "application/json"},
                     encode_chunked=True)
        response = conn.getresponse()
        assert response.status == 413, response.read()
        assert json.loads(response.read())["detail"]["code"] == "too_large"
    finally:
        conn.close()


def test_a_small_valid_body_still_creates_a_match(server):
    status, reply = post(server, "/api/matches", b'{"bot_seat": 0}')
    assert status == 201 and reply["id"]
    status, reply = post(server, "/api/matches", b"")
    assert status == 201 and reply["id"]
