"""The objects one server process shares: settings, metrics, the match manager, the protocol, bots."""

from __future__ import annotations

import asyncio
import contextlib
import logging

from topowrestle.match.game import MatchLogic
from topowrestle.match.manager import MatchManager, build_logic
from topowrestle.match.metrics import Metrics
from topowrestle.match.settings import Settings
from topowrestle.net.protocol import Protocol

log = logging.getLogger("topowrestle.net")



class GameServer:
    """State of one server process (no globals: tests create as many as they like)."""

    def __init__(self, settings: Settings | None = None, logic: MatchLogic | None = None) -> None:
        self.settings = settings or Settings()
        self.metrics = Metrics()
        self.logic = logic or build_logic(self.settings)
        self.manager = MatchManager(self.settings, self.logic, self.metrics)
        self.protocol = Protocol(self.settings, self.logic.skeleton.n_segments, tuple(self.logic.moves))
        self.connections = 0
        self.bots: set[asyncio.Task] = set()

    async def start(self) -> None:
        await self.manager.start()

    async def stop(self) -> None:
        for task in list(self.bots):
            task.cancel()
        for task in list(self.bots):
            with contextlib.suppress(asyncio.CancelledError, Exception):
                await task
        await self.manager.stop()

    def spawn_bot(self, ws_url: str, match_id: str, seat: int, kind: str) -> None:
        """Run a bot of ``kind`` in ``seat`` of the match, connected over the websocket like any client.

        Raises ``RuntimeError`` at ``max_bots``."""
        if len(self.bots) >= self.settings.max_bots:
            raise RuntimeError(f"this server already hosts {len(self.bots)} bots")
        from topowrestle.bots import run_bot

        async def play() -> None:
            try:
                # Plays rematches for as long as its human stays; leaves when alone (so the match can go).
                await run_bot(ws_url, match_id, seat=seat, kind=kind, name=f"{kind} bot", rematches=1000,
                              alone_timeout=self.settings.empty_match_ttl_s)
            except Exception:
                log.exception("server-hosted %s bot in match %s stopped", kind, match_id)

        task = asyncio.get_running_loop().create_task(play(), name=f"bot-{match_id}-{seat}")
        self.bots.add(task)
        task.add_done_callback(self.bots.discard)
