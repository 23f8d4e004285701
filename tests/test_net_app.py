"""The app in-process (Starlette's test client): capacity limits answer as documented."""

import msgpack
import pytest
from fastapi.testclient import TestClient
from starlette.websockets import WebSocketDisconnect

from topowrestle.match import Settings
from topowrestle.net.app import create_app

pytestmark = pytest.mark.unit


def test_creating_more_matches_than_max_matches_answers_503():
    with TestClient(create_app(Settings(max_matches=1))) as client:
        assert client.post("/api/matches").status_code == 201
        refused = client.post("/api/matches")
        assert refused.status_code == 503 and refused.json()["detail"]["code"] == "server_full"
        assert client.post("/api/matches", json={"bot_seat": 3}).status_code == 422


def test_a_bot_move_must_come_with_a_bot_and_be_in_the_catalogue():
    with TestClient(create_app(Settings(max_bots=0))) as client:
        for body in ({"bot_move": "rear_choke"}, {"bot": "attacker", "bot_move": "no_such_move"},
                     {"bot": "attacker", "bot_move": "../rear_choke"}):
            refused = client.post("/api/matches", json=body)
            assert refused.status_code == 422 and refused.json()["detail"]["code"] == "unknown_move", body
        assert client.post("/api/matches", json={"bot": "attacker", "bot_move": 7}).status_code == 422
        assert client.post("/api/matches", json={"bot": "attacker", "bot_level": "godlike"}).status_code == 422
        assert client.get("/api/matches").json()["matches"] == [], "a refused request creates no match"


def test_connections_beyond_max_connections_are_closed_with_1013():
    with (TestClient(create_app(Settings(max_connections=1))) as client, client.websocket_connect("/ws"),
          client.websocket_connect("/ws") as second):
        assert msgpack.unpackb(second.receive_bytes())["code"] == "server_full"
        try:
            second.receive_bytes()
        except WebSocketDisconnect as closed:
            assert closed.code == 1013
        else:
            raise AssertionError("the connection over the limit stayed open")


def test_a_joined_player_gets_welcome_then_snapshots_with_float32_poses():
    with TestClient(create_app(Settings())) as client:
        match_id = client.post("/api/matches").json()["id"]
        with client.websocket_connect("/ws") as ws:
            ws.send_bytes(msgpack.packb({"type": "join", "protocol": 1, "match": match_id}))
            welcome = msgpack.unpackb(ws.receive_bytes())
            assert welcome["type"] == "welcome" and welcome["seat"] == 0 and len(welcome["token"]) == 32
            while (message := msgpack.unpackb(ws.receive_bytes()))["type"] != "snapshot":
                pass
            assert len(message["segments"]) == 2 * 20 * 2 * 3 * 4 and len(message["q"]) == 2 * 42 * 4
