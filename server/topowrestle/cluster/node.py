"""One process's part in the cluster: registration and heartbeat, placement, drain.

``ClusterNode`` publishes the process (its record: public websocket URL, HTTP URL, capacity, measured
load, draining) and its matches to the directory every ``cluster_heartbeat_s`` under a TTL of
``cluster_ttl_s``, and right after it creates a match. While Redis is down the heartbeat keeps trying
(the matches here run on regardless); the first publish that succeeds re-registers the process.

``place`` is the cluster's ``POST /api/matches``: the least-loaded live process (``load.choose``)
creates the match — this one directly, another through its ``POST /api/cluster/matches`` — and the
answer carries that process's absolute websocket URL. ``drain`` (on ``SIGTERM``, via
``DrainingServer``) stops new matches here and waits, at most ``drain_timeout_s``, for the running
ones to end.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import signal
import time
from collections.abc import Awaitable, Callable
from types import FrameType
from typing import Any
from urllib.parse import urlsplit, urlunsplit

import httpx
import uvicorn

from topowrestle import __version__
from topowrestle.cluster.directory import Directory, DirectoryUnavailableError, Lookup
from topowrestle.cluster.load import choose, measure
from topowrestle.cluster.options import ClusterOptions
from topowrestle.match.game import RUNNING
from topowrestle.net.server import GameServer

log = logging.getLogger("topowrestle.cluster")

#: The game websocket's path (net.app's WS_PATH), appended to a public URL given without a path.
WS_PATH = "/ws"
#: How long a placement waits for the chosen process to create the match (seconds).
PEER_TIMEOUT_S = 5.0


class PlacementError(Exception):
    """No match was placed: ``status`` and ``detail`` are the HTTP answer (``code``, ``message``)."""

    def __init__(self, status: int, code: str, message: str, **extra: Any) -> None:
        super().__init__(message)
        self.status = status
        self.detail = {"code": code, "message": message, **extra}


def public_websocket_url(public_url: str) -> str:
    """``ws://host:port`` → ``ws://host:port/ws`` (a URL with a path is kept). Raises ``ValueError``."""
    parts = urlsplit(public_url)
    if parts.scheme not in ("ws", "wss") or not parts.netloc:
        raise ValueError(f"the public URL must be ws://HOST:PORT or wss://HOST[:PORT], got {public_url!r}")
    return urlunsplit((parts.scheme, parts.netloc, parts.path if parts.path not in ("", "/") else WS_PATH, "", ""))


def http_origin(ws_url: str) -> str:
    """The HTTP origin of the process behind a websocket URL (ws → http, wss → https)."""
    parts = urlsplit(ws_url)
    return urlunsplit(("https" if parts.scheme == "wss" else "http", parts.netloc, "", "", ""))


class ClusterNode:
    """This process in the cluster. ``await start()`` after the game server's start, ``await stop()``
    before its stop."""

    def __init__(self, game: GameServer, options: ClusterOptions) -> None:
        self.game = game
        self.settings = game.settings
        self.id = game.metrics.process
        self.ws_url = public_websocket_url(options.public_url)
        self.http_url = http_origin(self.ws_url)
        self.directory = Directory(options.redis_url)
        self.draining = False
        self.registered = False
        self.started = time.time()
        self._published: set[str] = set()
        self._wake = asyncio.Event()
        self._task: asyncio.Task | None = None
        self._http: httpx.AsyncClient | None = None

    # ------------------------------------------------------------------ lifecycle
    async def start(self) -> None:
        self._http = httpx.AsyncClient(timeout=PEER_TIMEOUT_S)
        self._task = asyncio.get_running_loop().create_task(self._beat_forever(), name="cluster-heartbeat")

    async def stop(self) -> None:
        if self._task is not None:
            self._task.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await self._task
        try:
            await self.directory.withdraw(self.id, self._published)
        except DirectoryUnavailableError as exc:
            log.warning("could not withdraw from the directory (%s): the record expires by itself", exc)
        await self.directory.close()
        if self._http is not None:
            await self._http.aclose()

    # ------------------------------------------------------------------ the record and the heartbeat
    def record(self) -> dict[str, Any]:
        """What the directory says about this process (``GET /api/cluster`` shows it)."""
        game = self.game
        load = measure(game.manager.matches.values(), game.connections.open, self.settings.max_matches)
        return {"ws": self.ws_url, "http": self.http_url, "draining": self.draining, "version": __version__,
                "started": round(self.started, 3), "at": round(time.time(), 3), "load": load.as_dict()}

    def summaries(self) -> dict[str, dict[str, Any]]:
        now = time.monotonic()
        return {mid: {**r.logic.summary(r.state, now), "ws": self.ws_url, "process": self.id}
                for mid, r in self.game.manager.matches.items() if not r.state.disposed}

    async def publish(self) -> None:
        """Write the record and matches now. Raises ``DirectoryUnavailableError``."""
        matches = self.summaries()
        ended = self._published - set(matches)
        await self.directory.publish(self.id, self.record(), matches, ended, self.settings.cluster_ttl_s)
        self._published = set(matches)

    def poke(self) -> None:
        """Publish at once (a match was created here, or the process started draining)."""
        self._wake.set()

    async def _beat_forever(self) -> None:
        first = True
        while True:
            try:
                await self.publish()
                if not self.registered:
                    (log.info if first else log.warning)("%s %s the cluster directory as %s (%s)", self.id,
                                "joined" if first else "re-registered in", self.ws_url, self.directory.url)
                self.registered = True
            except DirectoryUnavailableError as exc:
                if self.registered or first:
                    log.warning("the cluster directory is unreachable (%s): matches here go on, new ones "
                                "cannot be placed; retrying every %g s", exc, self.settings.cluster_heartbeat_s)
                self.registered = False
            first = False
            with contextlib.suppress(TimeoutError):
                await asyncio.wait_for(self._wake.wait(), self.settings.cluster_heartbeat_s)
            self._wake.clear()

    # ------------------------------------------------------------------ placement and lookup
    async def local_answer(self, answer: dict[str, Any]) -> dict[str, Any]:
        """A create answer of this process, with its absolute websocket URL and id. The match is in the
        directory before the answer leaves (any process finds it at once), unless Redis just went away:
        then the next heartbeat lists it."""
        try:
            await self.publish()
        except DirectoryUnavailableError:
            self.poke()
        return {**answer, "ws": self.ws_url, "process": self.id}

    async def place(self, body: dict[str, Any], here: Callable[[], Awaitable[dict[str, Any]]]) -> dict[str, Any]:
        """Create the match ``body`` asks for on the least-loaded live process; ``here`` creates it on
        this one. Raises ``PlacementError`` (503 ``cluster_unavailable`` while Redis is down, 503
        ``cluster_full`` when no process can take it, 409 ``match_exists``, or a peer's refusal)."""
        assert self._http is not None, "start() first"
        try:
            records = await self.directory.processes()
            if body.get("id") is not None and (await self.directory.find(body["id"])).process is not None:
                raise PlacementError(409, "match_exists", f"there already is a match {body['id']!r}")
        except DirectoryUnavailableError as exc:
            raise PlacementError(503, "cluster_unavailable",
                                 f"the match directory cannot be reached, so no match can be placed ({exc})") from None
        tried: set[str] = set()
        while (target := choose(records, tried)) is not None:
            tried.add(target["id"])
            if target["id"] == self.id:
                if self.draining:
                    continue
                return await here()
            try:
                reply = await self._http.post(target["http"] + "/api/cluster/matches", json=body)
            except httpx.HTTPError as exc:
                log.warning("placing a match on %s failed (%s); trying another process", target["id"], exc)
                continue
            if reply.status_code == 201:
                return reply.json()
            if reply.status_code != 503:  # the body was refused (e.g. 422 unknown_move): say why
                try:
                    detail = reply.json().get("detail")
                except ValueError:
                    detail = None
                detail = detail if isinstance(detail, dict) else {}
                raise PlacementError(reply.status_code, detail.get("code", "http_error"),
                                     detail.get("message", f"{target['id']} answered {reply.status_code}"))
        raise PlacementError(503, "cluster_full", f"no live process can take a match ({len(records)} in the "
                                                  "directory, all full, draining or unreachable)")

    async def find(self, match_id: str) -> Lookup:
        """Where ``match_id`` runs, by the directory. Raises ``DirectoryUnavailableError``."""
        return await self.directory.find(match_id)

    async def peer_status(self, lookup: Lookup) -> dict[str, Any] | None:
        """The match's full status from the process running it (None: that process did not answer)."""
        assert self._http is not None and lookup.process is not None
        try:
            reply = await self._http.get(f"{lookup.process['http']}/api/matches/{lookup.match_id}")
        except httpx.HTTPError:
            return None
        return reply.json() if reply.status_code == 200 else None

    async def overview(self) -> dict[str, Any]:
        """``GET /api/cluster``: every live process with its load and matches. Raises
        ``DirectoryUnavailableError``."""
        records = await self.directory.processes()
        matches = await self.directory.matches([r["id"] for r in records])
        return {"self": self.id, "registered": self.registered, "draining": self.draining,
                "processes": [{**r, "matches": sorted(m["id"] for m in matches[r["id"]])} for r in records]}

    async def open_matches(self) -> list[dict[str, Any]]:
        """Open matches on every live process. Raises ``DirectoryUnavailableError``."""
        records = await self.directory.processes()
        matches = await self.directory.matches([r["id"] for r in records])
        return [m for r in records for m in matches[r["id"]] if m["open"]]

    # ------------------------------------------------------------------ drain
    async def drain(self) -> None:
        """Take no new matches; return when no match here is in a running phase, or after
        ``drain_timeout_s``."""
        self.draining = True
        self.poke()
        matches = self.game.manager.matches
        deadline = time.monotonic() + self.settings.drain_timeout_s
        log.warning("draining: no new matches here; waiting up to %g s for %d running matches",
                    self.settings.drain_timeout_s, sum(r.state.phase in RUNNING for r in matches.values()))
        while any(r.state.phase in RUNNING for r in matches.values()) and time.monotonic() < deadline:
            await asyncio.sleep(0.1)
        log.warning("drained: exiting")


class DrainingServer(uvicorn.Server):
    """uvicorn, except that the first ``SIGTERM`` drains the node before the usual shutdown (a second
    signal, or ``SIGINT``, shuts down at once). Exits 0 after a drain."""

    def __init__(self, config: uvicorn.Config, node: ClusterNode) -> None:
        super().__init__(config)
        self.node = node
        self.drain_task: asyncio.Task | None = None

    def handle_exit(self, sig: int, frame: FrameType | None) -> None:
        if sig == signal.SIGTERM and self.drain_task is None and not self.should_exit:
            loop = asyncio.get_running_loop()  # the handler runs on the main thread, inside the loop
            self.drain_task = loop.create_task(self.node.drain(), name="drain")
            self.drain_task.add_done_callback(lambda _: setattr(self, "should_exit", True))
            return
        super().handle_exit(sig, frame)
