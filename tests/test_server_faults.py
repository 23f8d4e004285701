"""Faults against a real server: a seat not resumed in time is forfeited, and a client that stops
reading is dropped without the other player's snapshots slowing down. Short hold and stall limits."""

import asyncio
import itertools
import socket
import time

import msgpack
import pytest
from websockets.asyncio.client import connect

from topowrestle.bots import GameClient, ServerRefused
from topowrestle.net.live import LiveServer

pytestmark = pytest.mark.process

HOLD_S = 2.0
SEND_STALL_S = 1.0
LIMITS = {"seat_hold_s": HOLD_S, "send_stall_s": SEND_STALL_S, "empty_match_ttl_s": 10, "countdown_s": 0.5,
          "keepalive_interval_s": 30, "keepalive_timeout_s": 30}  # keepalive out of the way: the stall drops


@pytest.fixture(scope="module")
def server():
    with LiveServer(LIMITS) as live:
        yield live
        assert live.alive(), live.log()


async def test_a_seat_not_resumed_within_the_hold_is_forfeited(server):
    mid = server.create_match()["id"]
    stays = await GameClient.join(server.ws_url, mid, seat=0)
    goes = await GameClient.join(server.ws_url, mid, seat=1)
    await stays.send("ready")
    await goes.send("ready")
    await stays.next_matching(lambda m: m["type"] == "event" and m["kind"] == "round_started")
    goes.ws.transport.abort()
    away = await stays.next_matching(lambda m: m["type"] == "event" and m["kind"] == "player_away")
    assert away["seat"] == 1 and away["hold_s"] == HOLD_S
    dropped_at = time.monotonic()
    over = await stays.next_matching(lambda m: m["type"] == "event" and m["kind"] == "match_over")
    assert time.monotonic() - dropped_at >= HOLD_S - 0.2
    assert (over["winner"], over["reason"]) == (0, "forfeit")
    with pytest.raises(ServerRefused) as refused:
        await GameClient.resume(server.ws_url, goes.token)
    assert refused.value.code == "bad_token"
    assert not server.status(mid)["players"][1]["taken"]
    await stays.close()


async def test_a_client_that_stops_reading_is_dropped_and_the_other_keeps_its_snapshot_rate(server):
    mid = server.create_match()["id"]
    reader = await GameClient.join(server.ws_url, mid, seat=0)
    # The stalled client: a tiny receive buffer and a one-frame client queue, and it never reads.
    sock = socket.socket()
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
    sock.connect(("127.0.0.1", server.port))
    stalled = await connect(server.ws_url, sock=sock, max_queue=1, compression=None, close_timeout=1)
    await stalled.send(msgpack.packb({"type": "join", "protocol": 1, "match": mid, "seat": 1}))
    dropped_before = server.metrics().get('topowrestle_clients_dropped_total{reason="too_slow"}', 0)

    started, ticks, dropped_tick = time.monotonic(), [], None
    async with asyncio.timeout(60):
        while dropped_tick is None or len(ticks) < 60:
            message = await reader.recv()
            if message["type"] == "snapshot":
                ticks.append((message["_received"], message["tick"]))
                if dropped_tick is None and not message["players"][1]["connected"] and message["players"][1]["taken"]:
                    dropped_tick = len(ticks)
    elapsed = ticks[-1][0] - ticks[0][0]
    # The rate itself is a `make bench` figure (this machine is shared); what must hold anywhere: the
    # reader's snapshots never waited on the stalled client, whose sends block for send_stall_s.
    print(f"{(len(ticks) - 1) / elapsed:.1f} snapshots/s while the other client stalled")
    gaps = [b[0] - a[0] for a, b in itertools.pairwise(ticks)]
    assert max(gaps) < SEND_STALL_S, "the reader's snapshots stalled with the other client"
    assert time.monotonic() - started < 45
    assert server.metrics()['topowrestle_clients_dropped_total{reason="too_slow"}'] == dropped_before + 1
    assert server.status(mid)["players"][1]["taken"]  # held, as for any dropped connection
    stalled.transport.abort()
    await reader.close()
