"""Cluster mode for real: a ``redis-server`` on a free loopback port and three ``topowrestle serve
--redis … --public-url …`` processes, driven over HTTP and with the bots' websocket client.

The tests share one cluster and run in file order: the later ones stop Redis for a while, drain one
process (SIGTERM) and kill another (kill -9). Heartbeat and TTL are shortened by settings; assertions
are about behaviour (where matches go, what the directory says, that ticks go on), never speed.
"""

import asyncio
import contextlib
import signal
import socket
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor

import pytest

from browser.harness import CHROMIUM, CHROMIUM_ARGS, joined, new_tab
from topowrestle.bots import GameClient
from topowrestle.cluster.node import http_origin, public_websocket_url
from topowrestle.cluster.options import ClusterOptions
from topowrestle.cluster.redis_server import RedisServer, redis_server_binary
from topowrestle.net.live import LiveServer, free_port

pytestmark = pytest.mark.process

TTL_S = 1.5
RULES = {"cluster_heartbeat_s": 0.25, "cluster_ttl_s": TTL_S, "countdown_s": 0.3, "intermission_s": 0.3,
         "round_s": 10, "max_rounds": 1, "drain_timeout_s": 40, "hello_timeout_s": 5}


@pytest.fixture(scope="module")
def redis():
    if redis_server_binary() is None:
        pytest.skip("redis-server is not installed (scripts/install-system-packages.sh installs it: "
                    "apt-get install redis-server)")
    with RedisServer() as server:
        yield server


@pytest.fixture(scope="module")
def cluster(redis):
    ports = [free_port() for _ in range(3)]
    servers = [LiveServer(RULES, args=["--redis", redis.url, "--public-url", f"ws://127.0.0.1:{p}"], port=p)
               for p in ports]
    with ThreadPoolExecutor(3) as pool:
        list(pool.map(LiveServer.__enter__, servers))
    try:
        until(lambda: len(servers[0].get("/api/cluster")["processes"]) == 3, "all three processes registered")
        yield servers
    finally:
        for server in servers:
            server.__exit__(None, None, None)


def until(predicate, what: str, timeout: float = 20.0, every: float = 0.05) -> float:
    """Wait for ``predicate()`` (exceptions count as false); the seconds it took."""
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        with contextlib.suppress(Exception):
            if predicate():
                return time.monotonic() - t0
        time.sleep(every)
    raise AssertionError(f"timed out waiting for: {what}")


def processes(server: LiveServer) -> dict[str, dict]:
    """ws URL → that process's record, as ``server`` sees the cluster."""
    return {p["ws"]: p for p in server.get("/api/cluster")["processes"]}


def create_here(server: LiveServer) -> dict:
    status, reply = server.request("POST", "/api/cluster/matches", {})
    assert status == 201, reply
    return reply


class Match:
    """Two players seated and ready in a match, reading their messages in the background."""

    def __init__(self, ws_url: str, match_id: str) -> None:
        self.ws_url, self.id = ws_url, match_id
        self.players: list[GameClient] = []
        self.messages: list[dict] = []
        self.closed: list[int | None] = []
        self._readers: list[asyncio.Task] = []

    async def start(self) -> "Match":
        for seat in (0, 1):
            self.players.append(await GameClient.join(self.ws_url, self.id, seat=seat, name=f"p{seat}"))
        for player in self.players:
            await player.send("ready")
        await self.players[0].next_matching(lambda m: m["type"] == "event" and m["kind"] == "match_started")
        self._readers = [asyncio.create_task(self._read(p, k == 0)) for k, p in enumerate(self.players)]
        return self

    async def _read(self, player: GameClient, keep: bool) -> None:
        try:
            while True:
                message = await player.recv()
                if keep:
                    self.messages.append(message)
        except Exception:
            self.closed.append(player.ws.close_code)

    async def ticks_for(self, seconds: float) -> list[int]:
        start = len(self.messages)
        await asyncio.sleep(seconds)
        return [m["tick"] for m in self.messages[start:] if m["type"] == "snapshot"]

    async def stop(self) -> None:
        for task in self._readers:
            task.cancel()
        for player in self.players:
            with contextlib.suppress(Exception):
                await player.close()


async def test_a_match_created_through_one_process_is_played_through_another(cluster):
    a = cluster[0]
    created = [a.create_match() for _ in range(3)]
    elsewhere = [m for m in created if m["ws"] != a.ws_url]
    assert elsewhere, "with equal load the three matches spread over the processes"
    assert all(m["ws"] in {s.ws_url for s in cluster} for m in created)
    match = elsewhere[0]
    host = next(s for s in cluster if s.ws_url == match["ws"])
    third = next(s for s in cluster if s not in (a, host))
    assert match["process"] == processes(a)[host.ws_url]["id"] and match["links"]["seat0"].startswith("/?match=")

    # Any process finds it, with the websocket URL of the one running it.
    found = third.status(match["id"])
    assert found["id"] == match["id"] and found["ws"] == host.ws_url and "loop" in found
    assert match["id"] in {m["id"] for m in third.get("/api/matches")["matches"]}

    game = await Match(found["ws"], match["id"]).start()
    try:
        assert host.status(match["id"])["phase"] in ("countdown", "free", "engaged")
        # Resume works as before: the token lives with the match, on its process.
        token = game.players[1].token
        await game.players[1].close()
        resumed = await GameClient.resume(found["ws"], token)
        assert resumed.seat == 1 and resumed.welcome["state"]["id"] == match["id"]
        await resumed.close()
        # The other processes do not have it: a join there is refused as before.
        with pytest.raises(Exception, match="match_not_found"):
            await GameClient.join(third.ws_url, match["id"], seat=0)
    finally:
        await game.stop()


def test_a_link_opened_on_another_processs_page_plays_on_the_process_that_has_the_match(cluster):
    """Chromium opens a seat link on a's page for a match that b runs, and plays it on b."""
    from playwright.sync_api import sync_playwright

    if not CHROMIUM.is_file():
        pytest.fail(f"{CHROMIUM} is missing: run scripts/install-system-packages.sh (make test does)")
    a, b = cluster[0], cluster[1]
    match_id = create_here(b)["id"]
    # Its own Playwright, closed before the next test: the module's async tests need the event loop.
    with sync_playwright() as playwright:
        chromium = playwright.chromium.launch(executable_path=str(CHROMIUM), headless=True, args=CHROMIUM_ARGS)
        try:
            tab = new_tab(chromium, [])
            tab.page.goto(f"{a.base_url}/?match={match_id}&seat=0")  # a's page, b's match
            joined(tab)
            assert tab.match("m.connection.url") == b.ws_url and tab.match("m.seat") == 0
            assert b.status(match_id)["players"][0]["connected"] and not tab.errors
        finally:
            chromium.close()


async def test_placement_follows_the_measured_load(cluster):
    a, b, c = cluster
    loaded = [await Match(b.ws_url, create_here(b)["id"]).start() for _ in range(2)]
    try:
        await asyncio.to_thread(until, lambda: processes(a)[b.ws_url]["load"]["busy"] > 0.02,
                                "b's measured load shows its two matches")
        record = processes(a)[b.ws_url]["load"]
        assert record["matches"] >= 2 and record["playing"] >= 1 and record["tick_cpu_ms_p50"] > 0
        placed = [a.create_match()["ws"] for _ in range(6)]
        on = {s.ws_url: placed.count(s.ws_url) for s in cluster}
        assert on[b.ws_url] < on[a.ws_url] and on[b.ws_url] < on[c.ws_url], on
    finally:
        for match in loaded:
            await match.stop()


async def test_with_redis_down_matches_go_on_creation_answers_503_and_processes_come_back(cluster, redis):
    a, b, c = cluster
    game = await Match(a.ws_url, create_here(a)["id"]).start()
    try:
        redis.stop()
        status, reply = a.request("POST", "/api/matches", {})
        assert status == 503 and reply["detail"]["code"] == "cluster_unavailable", reply
        assert b.request("GET", "/api/cluster")[0] == 503
        ticks = await game.ticks_for(1.5)
        assert len(ticks) > 10 and ticks == sorted(ticks) and ticks[-1] > ticks[0]  # it keeps ticking
        assert a.status(game.id)["id"] == game.id  # its own process still answers for it
        redis.start()  # an empty Redis (no persistence): everything must be re-registered
        until(lambda: len(processes(b)) == 3, "the processes re-registered")
        until(lambda: c.status(game.id)["ws"] == a.ws_url, "the match listed again")
        assert a.request("POST", "/api/matches", {})[0] == 201
        assert (await game.ticks_for(0.5))[-1] > ticks[-1]  # and still does
    finally:
        await game.stop()


async def test_sigterm_drains_new_matches_go_elsewhere_the_running_one_plays_to_its_end(cluster):
    a, c = cluster[0], cluster[2]
    game = await Match(c.ws_url, create_here(c)["id"]).start()
    try:
        c.proc.send_signal(signal.SIGTERM)
        until(lambda: processes(a)[c.ws_url]["draining"], "c draining in the directory")
        assert c.request("POST", "/api/cluster/matches", {})[1]["detail"]["code"] == "draining"
        assert all(a.create_match()["ws"] != c.ws_url for _ in range(3))
        assert c.alive() and c.status(game.id)["phase"] in ("countdown", "free", "engaged", "round_over")
        await asyncio.to_thread(until, lambda: not c.alive(), "c exits after its match", 40)
        assert c.proc.returncode == 0, c.log()
        kinds = [m["kind"] for m in game.messages if m["type"] == "event"]
        assert "match_over" in kinds  # the match ended by its rules before the process went
        until(lambda: c.ws_url not in processes(a), "c withdrawn from the directory")
    finally:
        await game.stop()


def test_a_killed_process_leaves_the_directory_within_its_ttl_and_new_matches_go_elsewhere(cluster):
    a, b, _ = cluster
    doomed = create_here(b)["id"]
    assert a.status(doomed)["ws"] == b.ws_url
    b.proc.kill()  # kill -9: no goodbye
    gone_after = until(lambda: b.ws_url not in processes(a), "b left the directory", timeout=10)
    assert gone_after <= TTL_S + 1.0  # the TTL, plus a heartbeat's and a poll's slack
    status, reply = a.request("GET", f"/api/matches/{doomed}")
    assert status == 404 and reply["detail"]["code"] == "match_not_found"
    assert reply["detail"]["reason"] == "process_gone" and "left the cluster" in reply["detail"]["message"]
    assert all(a.create_match()["ws"] == a.ws_url for _ in range(3))  # the only live process left
    assert doomed not in {m["id"] for m in a.get("/api/matches")["matches"]}


def test_topowrestle_cluster_starts_redis_and_n_processes_on_consecutive_ports_and_drains_them(redis):
    while True:  # two free consecutive ports
        port = free_port()
        with contextlib.suppress(OSError), socket.socket() as probe:
            probe.bind(("127.0.0.1", port + 1))
            break
    argv = [sys.executable, "-m", "topowrestle", "cluster", "--workers", "2", "--port", str(port),
            "--set", "cluster_heartbeat_s=0.25", "--set", "cluster_ttl_s=1.5"]
    with tempfile.TemporaryFile(mode="w+") as log:
        launcher = subprocess.Popen(argv, stdout=log, stderr=subprocess.STDOUT)
        try:
            second = LiveServer()  # (only its HTTP helpers: the launcher started the process)
            second.port = port + 1
            until(lambda: len(second.get("/api/cluster")["processes"]) == 2, "both processes registered", 60)
            assert sorted(p["ws"] for p in second.get("/api/cluster")["processes"]) == [
                f"ws://127.0.0.1:{port}/ws", f"ws://127.0.0.1:{port + 1}/ws"]
            log.seek(0)
            assert f"lobby: http://127.0.0.1:{port}" in log.read()
            launcher.send_signal(signal.SIGTERM)
            assert launcher.wait(timeout=30) == 0
        finally:
            if launcher.poll() is None:  # stop it the way that also stops its processes and Redis
                launcher.send_signal(signal.SIGTERM)
                launcher.wait(timeout=30)
    for p in (port, port + 1):  # its processes are gone
        with pytest.raises(OSError), socket.create_connection(("127.0.0.1", p), timeout=1):
            pass


def test_public_urls():
    assert public_websocket_url("ws://10.0.0.7:8002") == "ws://10.0.0.7:8002/ws"
    assert public_websocket_url("wss://game-3.example.org/p/3/ws") == "wss://game-3.example.org/p/3/ws"
    assert http_origin("wss://game-3.example.org/p/3/ws") == "https://game-3.example.org"
    assert ClusterOptions("r", "ws://localhost:0").on_port(8123).public_url == "ws://localhost:8123"
    assert ClusterOptions("r", "ws://localhost:8000").on_port(8123).public_url == "ws://localhost:8000"
    for bad in ("http://x:1", "ws://", "localhost:8000"):
        with pytest.raises(ValueError, match="public URL"):
            public_websocket_url(bad)
