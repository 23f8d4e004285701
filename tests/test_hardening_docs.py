"""What shared/protocol.md promises a client writer, checked on a real server: resuming over an open
connection announces player_back, and the open-match listing carries each match's loop figures."""

import pytest

from topowrestle.bots import GameClient
from topowrestle.net.live import LiveServer


@pytest.fixture(scope="module")
def server():
    with LiveServer() as live:
        yield live
        assert live.alive(), live.log()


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
