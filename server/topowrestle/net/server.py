"""The objects one server process shares: settings, metrics, the match manager, the protocol, bots,
the move library, FSM rebuilds and the posture-editor sessions."""

from __future__ import annotations

import asyncio
import contextlib
import functools
import logging
import os
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from topowrestle.editor import MoveLibrary, Rebuilder
from topowrestle.match.game import MatchLogic
from topowrestle.match.manager import MatchManager, build_logic, load_logic
from topowrestle.match.metrics import Metrics
from topowrestle.match.runner import taking_turns
from topowrestle.match.settings import Settings
from topowrestle.match.views import RULES
from topowrestle.net.base import Slots
from topowrestle.net.editor import EditorServices, editor_messages
from topowrestle.net.protocol import Protocol
from topowrestle.replay import ReplayStore, ReplayWriter, Retention, StoreError
from topowrestle.replay.thumbnail import Thumbnailer

log = logging.getLogger("topowrestle.net")


class GameServer:
    """State of one server process (no globals: tests create as many as they like)."""

    def __init__(self, settings: Settings | None = None, logic: MatchLogic | None = None) -> None:
        self.settings = settings or Settings()
        self.metrics = Metrics()
        self.manager = MatchManager(self.settings, logic or build_logic(self.settings), self.metrics)
        self.protocol = Protocol(self.settings, self.logic.skeleton.n_segments, tuple(self.logic.moves))
        self.connections = Slots(self.settings.max_connections)  # game websockets
        self.bots: set[asyncio.Task] = set()
        self.library = MoveLibrary(self.logic.skeleton, self.settings.user_moves_dir,
                                   max_user_moves=self.settings.max_user_moves)
        self.rebuilder = Rebuilder(self.settings, self.library, self.install_fsm)
        self.editor_sessions = Slots(self.settings.max_editor_sessions)
        # Editor solves run in their own threads, off the event loop; one per session at most (each is
        # sequential); each solver tick takes its turn at the matches' tick gate.
        self.editor_executor = ThreadPoolExecutor(max(1, self.settings.max_editor_sessions),
                                                  thread_name_prefix="editor")
        # Replays: the store the API reads, the writer thread the matches' recorders feed (docs/replays.md).
        self.replays: ReplayStore | None = None
        self.replay_writer: ReplayWriter | None = None
        self.thumbnails: Thumbnailer | None = None
        if self.settings.replay_enabled:
            try:
                self.replays = ReplayStore(self.settings.replay_db)
            except StoreError as exc:  # the game goes on without recording; the replay routes say so
                log.error("replays are not recorded: %s", exc)
        if self.replays is not None:
            self.thumbnails = Thumbnailer(self.replays, self.logic.skeleton)
            self.replay_writer = ReplayWriter(
                self.replays, self.logic.skeleton.dof_names, self.settings.tick_hz, self.settings.snapshot_hz,
                Retention(self.settings.replay_keep, self.settings.replay_max_age_days * 86400.0), self.metrics,
                flush_s=self.settings.replay_flush_s, buffer_frames=self.settings.replay_buffer_frames,
                rules={k: getattr(self.settings, k) for k in RULES})
            self.manager.observer_for = self.replay_writer.recorder
        self.editor = EditorServices(
            self.logic.skeleton, Protocol(self.settings, specs=editor_messages(self.logic.skeleton, self.settings)),
            self.editor_executor,
            functools.partial(taking_turns, self.manager.tick_gate, self.settings.tick_gate_wait_s))

    async def start(self) -> None:
        if self.replay_writer is not None:
            await asyncio.to_thread(self.replay_writer.start)
        await self.manager.start()

    async def stop(self) -> None:
        await self.rebuilder.stop()
        for task in list(self.bots):
            task.cancel()
        for task in list(self.bots):
            with contextlib.suppress(asyncio.CancelledError, Exception):
                await task
        await self.manager.stop()
        if self.replay_writer is not None:  # after the matches: their recordings end and are flushed
            await asyncio.to_thread(self.replay_writer.stop)
        if self.thumbnails is not None:
            self.thumbnails.close()
        self.editor_executor.shutdown(wait=False, cancel_futures=True)

    # ------------------------------------------------------------------ the FSM in service
    @property
    def logic(self) -> MatchLogic:
        """The rules, catalogue and FSM that new matches get (the manager's)."""
        return self.manager.logic

    def install_logic(self, logic: MatchLogic) -> None:
        """Serve ``logic`` (catalogue + FSM) to matches created from now on. Running matches keep the
        logic they were created with; their clients may name the new moves (the protocol knows them),
        which those matches refuse as ``not_available`` like any move they do not offer."""
        self.manager.logic = logic
        self.protocol = Protocol(self.settings, logic.skeleton.n_segments, tuple(logic.moves))

    async def install_fsm(self, built: Path, dirs: tuple[Path, ...]) -> list[str]:
        """Load the rebuilt FSM file ``built`` (fresh with respect to ``dirs``), make it the user FSM file
        and serve it to new matches; the move names it offers. Raises (keeping the FSM in use) if it does
        not load."""
        logic = await asyncio.to_thread(load_logic, self.settings, self.logic.skeleton, built, dirs)
        os.replace(built, self.settings.user_fsm_path)
        self.install_logic(logic)
        log.info("FSM rebuilt: %d moves offered in new matches", len(logic.moves))
        return list(logic.moves)

    # ------------------------------------------------------------------ bots
    def spawn_bot(self, ws_url: str, match_id: str, seat: int, kind: str, prefer: str | None = None,
                  level: str = "normal") -> None:
        """Run a bot of ``kind`` at ``level`` (easy | normal | hard) in ``seat`` of the match, connected
        over the websocket like any client; ``prefer``: the move it aims for (``Brain.prefer``).

        Raises ``RuntimeError`` at ``max_bots``."""
        if len(self.bots) >= self.settings.max_bots:
            raise RuntimeError(f"this server already hosts {len(self.bots)} bots")
        from topowrestle.bots import run_bot

        async def play() -> None:
            try:
                # Plays rematches for as long as its human stays; leaves when alone (so the match can go).
                await run_bot(ws_url, match_id, seat=seat, kind=kind, name=f"{kind} bot", rematches=1000,
                              alone_timeout=self.settings.empty_match_ttl_s, prefer=prefer, level=level)
            except Exception:
                log.exception("server-hosted %s bot in match %s stopped", kind, match_id)

        task = asyncio.get_running_loop().create_task(play(), name=f"bot-{match_id}-{seat}")
        self.bots.add(task)
        task.add_done_callback(self.bots.discard)
