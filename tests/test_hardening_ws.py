"""Websocket hardening against a real server: bursts within the rate budget are served in full, floods
still get their errors and the abuse close, and a connection that is dropped is really gone (its seat
reported away, its spectator place freed) — never left half-alive. Also what shared/protocol.md promises
a client writer: player_back on every resume, loop figures in the open-match listing, names refused."""

import asyncio
import time

import msgpack
import pytest
from websockets.asyncio.client import connect
from websockets.exceptions import ConnectionClosed

import rawws
from topowrestle.bots import GameClient, ServerRefused
from topowrestle.net.live import LiveServer

pytestmark = pytest.mark.process

LIMITS = {"empty_match_ttl_s": 30, "countdown_s": 0.5, "seat_hold_s": 20, "max_spectators": 2,
          "send_stall_s": 1.0, "keepalive_interval_s": 30, "keepalive_timeout_s": 30}


@pytest.fixture(scope="module")
def server():
    with LiveServer(LIMITS) as live:
        yield live
        assert live.alive(), live.log()
        assert "Traceback" not in live.log(), live.log()


def event(kind: str):
    return lambda m: m["type"] == "event" and m["kind"] == kind


async def test_a_ping_burst_within_the_rate_budget_is_answered_in_full_and_the_connection_stays_served(server):
    mid = server.create_match()["id"]
    other = await GameClient.join(server.ws_url, mid, seat=0)
    client = await GameClient.join(server.ws_url, mid, seat=1)
    dropped = server.metrics().get('topowrestle_clients_dropped_total{reason="too_slow"}', 0)
    burst = 110  # more than outgoing_queue_len (64) replies, fewer than rate_burst (120) messages
    for k in range(burst):
        await client.send("ping", id=k)
    await client.send("ready")
    pongs = []
    async with asyncio.timeout(20):
        while True:
            message = await client.recv()
            if message["type"] == "pong":
                pongs.append(message["id"])
            elif message["type"] == "error":
                pytest.fail(f"unexpected error {message}")
            elif message["type"] == "event" and message["kind"] == "ready" and message["seat"] == 1:
                break
    assert pongs == list(range(burst))
    # The connection is still served: a ping after the burst is answered, and ready/leave take effect.
    await client.send("ping", id=999)
    assert (await client.next_matching(lambda m: m["type"] == "pong", timeout=10))["id"] == 999
    await other.send("ready")
    await other.next_matching(event("round_started"))
    await client.send("leave")
    left = await other.next_matching(lambda m: m["type"] == "event" and m["kind"] in ("player_left",
                                                                                       "player_away"))
    assert left["kind"] == "player_left" and left["seat"] == 1
    assert server.metrics().get('topowrestle_clients_dropped_total{reason="too_slow"}', 0) == dropped
    await other.close()


async def test_a_ping_flood_gets_its_rate_errors_and_the_abuse_close(server):
    mid = server.create_match()["id"]
    client = await GameClient.join(server.ws_url, mid, seat=0)
    for k in range(400):  # far past rate_burst: the surplus is refused, one error each, until abuse
        await client.send("ping", id=k)
    codes = []
    with pytest.raises(ConnectionClosed):
        async with asyncio.timeout(20):
            while True:
                message = await client.recv()
                if message["type"] == "error":
                    codes.append(message["code"])
    assert "rate_limited" in codes and codes[-1] == "abuse", codes
    assert client.ws.close_code == 1008


async def test_spectators_that_stop_reading_are_dropped_and_free_their_places(server):
    mid = server.create_match()["id"]
    player = await GameClient.join(server.ws_url, mid, seat=0)
    stalled = []
    for _ in range(2):  # max_spectators: both places taken by clients that never read
        ws = await connect(server.ws_url, max_queue=1, compression=None, close_timeout=1)
        ws.transport.set_write_buffer_limits(0)
        ws.transport.pause_reading()
        await ws.send(msgpack.packb({"type": "join", "protocol": 1, "match": mid, "role": "spectator"}))
        stalled.append(ws)
    await player.send("ready")  # something to send them: snapshots once the match runs idle
    started = time.monotonic()
    async with asyncio.timeout(60):
        while server.status(mid)["spectators"] > 0:
            await asyncio.sleep(0.2)
    assert time.monotonic() - started < 45
    watcher = await GameClient.join(server.ws_url, mid, role="spectator")
    assert watcher.seat is None
    for ws in stalled:
        ws.transport.abort()
    await watcher.close()
    await player.close()


async def test_a_player_that_stops_reading_is_dropped_within_seconds_and_reported_away(server):
    mid = server.create_match()["id"]
    other = await GameClient.join(server.ws_url, mid, seat=0)
    sock = rawws.handshake(server.port)  # a default socket: the kernel's receive buffer as any client has it
    sock.sendall(rawws.message({"type": "join", "protocol": 1, "match": mid, "seat": 1}))
    joined = await other.next_matching(lambda m: event("player_joined")(m) and m["seat"] == 1)
    dropped = server.metrics().get('topowrestle_clients_dropped_total{reason="too_slow"}', 0)
    away = await other.next_matching(event("player_away"), timeout=30)  # it never reads a byte
    waited = away["_received"] - joined["_received"]
    # send_stall_s is 1 s here: the time to fill the client's receive buffer (~128 KiB) with snapshots,
    # then 1 s without the peer taking any byte — not the 8 s or more of waiting for send() to block.
    assert away["seat"] == 1 and waited < 6.0, f"dropped after {waited:.1f} s"
    assert server.metrics()['topowrestle_clients_dropped_total{reason="too_slow"}'] == dropped + 1
    assert server.status(mid)["players"][1]["taken"]  # held for a resume
    sock.close()
    await other.close()


# ---------------------------------------------------------------- what protocol.md promises a client writer
async def test_resuming_over_an_open_connection_announces_player_back(server):
    mid = server.create_match()["id"]
    watcher = await GameClient.join(server.ws_url, mid, seat=0)
    first = await GameClient.join(server.ws_url, mid, seat=1)
    second = await GameClient.resume(server.ws_url, first.token)
    back = await watcher.next_matching(lambda m: m["type"] == "event" and m["kind"] in ("player_back",
                                                                                         "player_away"), timeout=15)
    assert (back["kind"], back["seat"]) == ("player_back", 1)
    assert second.seat == 1
    await second.close()
    await watcher.close()
    await first.close()


def test_open_matches_carry_their_loop_figures(server):
    mid = server.create_match()["id"]
    entries = {m["id"]: m for m in server.get("/api/matches")["matches"]}
    assert set(entries[mid]["loop"]) == set(server.status(mid)["loop"])


async def test_a_join_with_a_bidi_override_in_the_name_is_refused(server):
    mid = server.create_match()["id"]
    with pytest.raises(ServerRefused) as refused:
        await GameClient.join(server.ws_url, mid, name="admin\u202e")
    assert refused.value.code == "bad_field"
