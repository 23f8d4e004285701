"""The server for real: ``topowrestle serve`` on an ephemeral loopback port, websocket clients and bots
speaking the documented protocol. Rules are shortened (countdown, hold) so a match takes seconds;
assertions are about behaviour, never speed (speed is the load benchmark's job)."""

import asyncio
import time

import msgpack
import pytest
from websockets.asyncio.client import connect
from websockets.exceptions import ConnectionClosed

from topowrestle.bots import BotReport, GameClient, ServerRefused, make_brain, play, run_bot
from topowrestle.net.live import LiveServer

pytestmark = pytest.mark.process

RULES = {"countdown_s": 0.5, "intermission_s": 0.5, "lock_hold_s": 1.5, "points_to_win": 1, "max_rounds": 1,
         "round_s": 60, "attack_stall_s": 4, "hello_timeout_s": 2}
MATCH_DEADLINE_S = 120  # generous: a match with these rules takes ~10 s here


@pytest.fixture(scope="module")
def server():
    with LiveServer(RULES) as live:
        yield live
        assert live.alive(), live.log()


async def raw(server: LiveServer):
    return await connect(server.ws_url, compression=None, open_timeout=10)


async def send(ws, message: dict) -> None:
    await ws.send(msgpack.packb(message))


async def until_closed(ws, timeout: float = 15.0) -> tuple[list[dict], int | None]:
    """Every message until the server closes the connection, and its close code."""
    messages = []
    try:
        async with asyncio.timeout(timeout):
            while True:
                messages.append(msgpack.unpackb(await ws.recv()))
    except ConnectionClosed:
        pass
    return messages, ws.close_code


def deadline(seconds: float = MATCH_DEADLINE_S) -> float:
    return time.monotonic() + seconds


# ---------------------------------------------------------------- HTTP API
def test_create_a_match_and_get_its_links_status_and_listing(server):
    created = server.create_match()
    mid = created["id"]
    assert created["ws"] == "/ws" and created["bot"] is None
    assert created["links"] == {"seat0": f"/?match={mid}&seat=0", "seat1": f"/?match={mid}&seat=1",
                                "spectate": f"/?match={mid}&spectate=1"}
    status = server.status(mid)
    assert status["phase"] == "waiting" and status["open"] and status["loop"]["ticks"] >= 0
    assert mid in [m["id"] for m in server.get("/api/matches")["matches"]]
    assert server.request("GET", "/api/matches/nope")[0] == 404
    assert server.request("GET", "/api/matches/nope")[1]["detail"]["code"] == "match_not_found"
    assert server.request("POST", "/api/matches", {"bot": "wizard"})[0] == 422


def test_health_moves_skeleton_and_metrics(server):
    assert server.get("/healthz")["status"] == "ok" and server.get("/healthz")["fsm"] is True
    moves = server.get("/api/moves")["moves"]
    assert {"name", "display_name", "relation", "distance", "counter"} <= set(moves[0])
    assert len(server.get("/api/skeleton")["segments"]) == 20
    metrics = server.metrics()
    for name in ("topowrestle_ticks_total", "topowrestle_tick_duration_seconds_count",
                 "topowrestle_tick_overruns_total", "topowrestle_matches_created_total"):
        assert name in metrics


async def test_play_against_a_server_hosted_bot(server):
    created = server.create_match(bot="idle", bot_seat=1, bot_level="easy")
    assert list(created["links"]) == ["seat0", "spectate"]
    assert created["bot"] == {"kind": "idle", "seat": 1, "move": None, "level": "easy"}
    me = await GameClient.join(server.ws_url, created["id"], seat=0)
    try:
        await me.send("ready")
        started = await me.next_matching(lambda m: m["type"] == "event" and m["kind"] == "match_started")
        assert started["tick"] > 0
        assert server.status(created["id"])["players"][1]["name"] == "idle bot"
        await me.send("leave")
        await until_closed(me.ws)
    finally:
        await me.close()
    # Alone, the bot leaves too, so the match can be disposed.
    async with asyncio.timeout(20):
        while server.status(created["id"])["players"][1]["taken"]:
            await asyncio.sleep(0.1)


# ---------------------------------------------------------------- bots play
async def test_two_bots_play_a_match_the_attacker_locks_and_a_spectator_sees_the_same_snapshots(server):
    mid = server.create_match()["id"]
    watcher = await GameClient.join(server.ws_url, mid, role="spectator")
    seen: dict[str, dict[int, tuple]] = {"player": {}, "spectator": {}}

    def recorder(who):
        def record(message):
            if message["type"] == "snapshot":
                seen[who][message["tick"]] = (message["phase"], message["segments"], message["q"],
                                              message["progress"], message["score"], message["attacker"])
        return record

    attacker, idle, spectator = await asyncio.gather(
        run_bot(server.ws_url, mid, seat=0, kind="attacker", deadline=deadline(), on_message=recorder("player")),
        run_bot(server.ws_url, mid, seat=1, kind="idle", deadline=deadline()),
        play(watcher, None, BotReport(None, "spectator"), deadline=deadline(), on_message=recorder("spectator")))
    await watcher.close()
    assert attacker.result == {"winner": 0, "reason": "points", "score": [1, 0]}, attacker.kinds()
    assert "move_started" in attacker.kinds() and "lock" in attacker.kinds()
    assert idle.result == attacker.result == spectator.result
    assert not attacker.errors and not idle.errors
    common = seen["player"].keys() & seen["spectator"].keys()
    assert len(common) >= 0.9 * len(seen["spectator"]) and len(common) > 100
    assert all(seen["player"][t] == seen["spectator"][t] for t in common)
    assert any(v[0] == "attack" for v in seen["spectator"].values())


async def test_against_the_escaping_bot_escapes_happen(server):
    mid = server.create_match()["id"]
    escapes = []

    def second_escape(message) -> bool:
        if message["type"] == "event" and message["kind"] == "escape":
            escapes.append(message)
        return len(escapes) >= 2

    # Rematches: a hold the kneel cannot undo is locked now and then (bodies no longer pass through
    # themselves, so e.g. the arm drag is not escaped by kneeling); the match goes on until two escapes.
    escaper = asyncio.create_task(run_bot(server.ws_url, mid, seat=1, kind="escaper", deadline=deadline(),
                                          rematches=5))
    attacker = await run_bot(server.ws_url, mid, seat=0, kind="attacker", deadline=deadline(), until=second_escape,
                             rematches=5)
    escaper.cancel()
    assert len(escapes) == 2, attacker.kinds()
    assert all(e["seat"] == 1 and e["reason"] in ("untangled", "stalled") for e in escapes)
    assert attacker.kinds().count("move_started") >= 2


# ---------------------------------------------------------------- seats
async def test_a_player_dropped_mid_attack_resumes_and_the_match_continues_from_where_it_was(server):
    mid = server.create_match()["id"]
    attacker_task = asyncio.create_task(run_bot(server.ws_url, mid, seat=0, kind="attacker", deadline=deadline()))
    defender = await GameClient.join(server.ws_url, mid, seat=1)
    token = defender.token
    await defender.send("ready")
    before = await defender.next_matching(lambda m: m["type"] == "snapshot" and m["phase"] == "attack"
                           and (m["progress"] or 0) >= 0.2, timeout=MATCH_DEADLINE_S)
    defender.ws.transport.abort()  # the network goes away: no close frame

    watcher = await GameClient.join(server.ws_url, mid, role="spectator")
    paused = await watcher.next_matching(lambda m: m["type"] == "snapshot" and m["paused"])
    held = await watcher.next_matching(lambda m: m["type"] == "snapshot" and m["tick"] > paused["tick"] + 30)
    assert held["paused"] and held["clock"] == paused["clock"] and held["q"] == paused["q"]
    assert held["phase"] == "attack" and held["progress"] == paused["progress"]
    assert 0 < held["players"][1]["forfeit_in"] <= 30 and not held["players"][1]["connected"]
    assert held["clock"] - before["clock"] < 0.5  # paused within a few ticks of the drop

    await watcher.close()
    resumed = await GameClient.resume(server.ws_url, token)
    assert resumed.seat == 1 and resumed.welcome["token"] is None and resumed.welcome["state"]["phase"] == "attack"
    after = await resumed.next_matching(lambda m: m["type"] == "snapshot" and not m["paused"])
    assert after["phase"] in ("attack", "round_over", "over") and after["clock"] >= held["clock"]
    assert after["clock"] - held["clock"] < 0.5
    rest = await play(resumed, make_brain("idle", 1, resumed.welcome), BotReport(1, "idle"), deadline=deadline())
    await resumed.close()
    result = await attacker_task
    assert "player_away" in result.kinds() and "player_back" in result.kinds()
    assert result.result is not None and result.result["reason"] == "points" and rest.result == result.result


async def test_resuming_from_a_second_connection_replaces_the_first(server):
    mid = server.create_match()["id"]
    first = await GameClient.join(server.ws_url, mid)
    second = await GameClient.resume(server.ws_url, first.token)
    messages, code = await until_closed(first.ws)
    assert code == 4011 and any(m.get("code") == "replaced" for m in messages)
    assert second.seat == first.seat
    await second.close()


@pytest.mark.parametrize("hello, code, error", [
    ({"type": "join", "protocol": 1, "match": "no-such-match"}, 4004, "match_not_found"),
    ({"type": "resume", "protocol": 1, "token": "A" * 32}, 4010, "bad_token"),
    ({"type": "join", "protocol": 2, "match": "whatever"}, 4001, "bad_protocol"),
    ({"type": "walk", "forward": 0.0, "left": 0.0, "turn": 0.0}, 4001, "not_joined"),
    ({"type": "join", "protocol": 1, "match": "m", "seat": 0, "wrestler": 1}, 4001, "bad_field"),
])
async def test_bad_hellos_get_an_error_and_the_documented_close_code(server, hello, code, error):
    ws = await raw(server)
    await send(ws, hello)
    messages, close_code = await until_closed(ws)
    assert close_code == code and [m["code"] for m in messages] == [error]


async def test_a_taken_seat_is_refused(server):
    mid = server.create_match()["id"]
    first = await GameClient.join(server.ws_url, mid, seat=0)
    with pytest.raises(ServerRefused) as refused:
        await GameClient.join(server.ws_url, mid, seat=0)
    assert refused.value.code == "seat_taken"
    await first.close()


async def test_silence_after_connecting_is_closed_after_the_hello_timeout(server):
    ws = await raw(server)
    messages, code = await until_closed(ws, timeout=10)
    assert code == 4000 and messages[0]["code"] == "join_timeout"


async def test_a_text_frame_or_a_huge_frame_is_refused(server):
    ws = await raw(server)
    await ws.send('{"type": "join"}')
    assert (await until_closed(ws))[1] == 4001
    mid = server.create_match()["id"]
    client = await GameClient.join(server.ws_url, mid)
    await client.ws.send(b"\x00" * 70_000)  # above max_frame_bytes: the websocket layer closes
    assert (await until_closed(client.ws))[1] == 1009


async def test_spectators_are_read_only_and_ping_is_answered(server):
    mid = server.create_match()["id"]
    watcher = await GameClient.join(server.ws_url, mid, role="spectator")
    await watcher.send("walk", forward=0.5, left=0.0, turn=0.0)
    error = await watcher.next_matching(lambda m: m["type"] == "error")
    assert error["code"] == "read_only" and error["ref"] == "walk"
    await watcher.send("ping", id=7)
    pong = await watcher.next_matching(lambda m: m["type"] == "pong")
    assert pong["id"] == 7 and pong["time"] > 0
    await watcher.close()


async def test_persistent_violations_close_with_1008_while_the_match_goes_on(server):
    mid = server.create_match()["id"]
    good = await GameClient.join(server.ws_url, mid, seat=0)
    bad = await GameClient.join(server.ws_url, mid, seat=1)
    for _ in range(40):
        try:
            await bad.ws.send(msgpack.packb({"type": "walk", "forward": float("nan"), "left": 0, "turn": 0}))
        except ConnectionClosed:
            break
    messages, code = await until_closed(bad.ws)
    assert code == 1008
    codes = [m["code"] for m in messages if m["type"] == "error"]
    assert codes.count("bad_field") >= 15 and codes[-1] == "abuse"
    joined_at = bad.welcome["state"]["tick"]  # (snapshots from before seat 1 was taken show it free)
    snap = await good.next_matching(lambda m: m["type"] == "snapshot" and m["tick"] > joined_at
                                    and not m["players"][1]["connected"])
    assert snap["players"][1]["taken"]  # the offender's seat is held like any dropped seat
    assert not [m for m in [await good.recv() for _ in range(5)] if m["type"] == "error"]
    await good.close()


async def test_leave_releases_the_seat_and_closes_normally(server):
    mid = server.create_match()["id"]
    client = await GameClient.join(server.ws_url, mid, seat=1)
    await client.send("leave")
    _, code = await until_closed(client.ws)
    assert code == 1000
    assert not server.status(mid)["players"][1]["taken"]
