"""The application heartbeat (protocol.md §2): a pinging client gone silent is found within
heartbeat_timeout_s, its seat held and the match paused for both; a client that never pings is not
on the heartbeat."""

import asyncio
import time

import pytest

from topowrestle.bots import GameClient
from topowrestle.net.live import LiveServer

pytestmark = pytest.mark.process


@pytest.fixture(scope="module")
def server():
    with LiveServer({"countdown_s": "0.5", "heartbeat_timeout_s": "1.5"}) as live:
        yield live


async def started(server) -> tuple[GameClient, GameClient, str]:
    mid = server.create_match()["id"]
    a, b = await GameClient.join(server.ws_url, mid, seat=0), await GameClient.join(server.ws_url, mid, seat=1)
    await a.send("ready")
    await b.send("ready")
    await b.next_matching(lambda m: m["type"] == "event" and m["kind"] == "round_started", timeout=20)
    return a, b, mid


async def test_a_pinging_client_gone_silent_pauses_the_match_for_both_within_the_heartbeat(server):
    a, b, mid = await started(server)
    try:
        await a.send("ping", id=1)
        await a.next_matching(lambda m: m["type"] == "pong", timeout=5)
        silent_since = time.monotonic()  # from now on, a says nothing (a frozen or offline tab)
        away = await b.next_matching(lambda m: m["type"] == "event" and m["kind"] == "player_away", timeout=10)
        noticed = time.monotonic() - silent_since
        assert away["seat"] == 0
        print(f"the other player was told after {noticed:.2f} s of silence")
        assert noticed < 5  # heartbeat_timeout_s 1.5 s (+ the loop); far below TCP's or the keepalive's 10 s+
        paused = await b.next_matching(lambda m: m["type"] == "snapshot", timeout=5)
        clock = paused["clock"]
        await asyncio.sleep(1.0)
        assert server.status(mid)["paused"]
        later = await b.next_matching(lambda m: m["type"] == "snapshot", timeout=5)
        assert later["paused"] and later["clock"] == clock, "no clock runs while a player cannot move"
    finally:
        await a.close()
        await b.close()


async def test_a_client_that_never_pings_is_not_on_the_heartbeat(server):
    a, b, mid = await started(server)
    try:
        await asyncio.sleep(3.0)  # twice the heartbeat timeout without a word from either
        status = server.status(mid)
        assert status["players"][0]["connected"] and status["players"][1]["connected"] and not status["paused"]
    finally:
        await a.close()
        await b.close()
