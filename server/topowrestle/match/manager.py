"""All matches of one server process: create, find (by id or by seat token), list, dispose, reap.

One process holds many matches (``max_matches``); each runs its own ``MatchRunner`` task, and all
share one pool of tick threads. A match keeps the ``MatchLogic`` (catalogue + FSM) it was created
with; ``logic`` is what new matches get — replaced after an FSM rebuild, never under a running match.
Idle matches (nobody connected for ``empty_match_ttl_s``) are disposed by a reaper task.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import secrets
import threading
import time
from collections import Counter
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from topowrestle.body import Skeleton, load_skeleton
from topowrestle.control.moves import MOVES_DIR, load_moves
from topowrestle.match.errors import ErrorCode, GameError
from topowrestle.match.game import MatchLogic
from topowrestle.match.metrics import Metrics
from topowrestle.match.offers import FsmUnavailableError, Offers
from topowrestle.match.runner import MatchRunner, Observer
from topowrestle.match.seats import token_hash
from topowrestle.match.settings import Settings

log = logging.getLogger("topowrestle.match")

#: Match ids: 9 random bytes, URL-safe (12 characters). Not secret (the lobby lists them); seats are
#: protected by their tokens.
MATCH_ID_BYTES = 9


class ServerFullError(GameError):
    def __init__(self, message: str) -> None:
        super().__init__(ErrorCode.SERVER_FULL, message)


def load_logic(settings: Settings, skeleton: Skeleton, fsm_path: Path | None = None,
               moves_dirs: Sequence[Path] | None = None) -> MatchLogic:
    """The shared rules object around the FSM file ``fsm_path`` (default ``shared/fsm.json``), which must be
    fresh with respect to the move files of ``moves_dirs`` (default ``shared/moves``). Raises
    ``FsmUnavailableError``."""
    offers = Offers.load(skeleton, fsm_path, moves_dirs)
    return MatchLogic(settings, skeleton, offers.moves(), offers)


def build_logic(settings: Settings, skeleton: Skeleton | None = None, fsm_path=None) -> MatchLogic:
    """The shared rules object: skeleton, move catalogue and the FSM (None, logged, when not built).

    Without an explicit ``fsm_path``: the FSM of built-in + user moves (``settings.user_fsm_path``) when
    the user library has moves and that file is fresh, else ``shared/fsm.json`` (built-in moves only)."""
    skeleton = skeleton or load_skeleton()
    user_moves = settings.user_moves_dir
    if fsm_path is None and user_moves.is_dir() and any(user_moves.glob("*.json")):
        try:
            return load_logic(settings, skeleton, settings.user_fsm_path, (MOVES_DIR, user_moves))
        except FsmUnavailableError as exc:
            log.warning("the user moves are not offered until the FSM is rebuilt (%s)", exc)
    try:
        return load_logic(settings, skeleton, fsm_path)
    except FsmUnavailableError as exc:
        log.warning("no FSM: matches run without attacks (%s)", exc)
    # Without an FSM the catalogue is the move files, so the client can still show what exists.
    return MatchLogic(settings, skeleton, load_moves(skeleton), None)


class MatchManager:
    """Registry of the process's matches. Create it, ``await start()``, and ``await stop()`` at shutdown."""

    def __init__(self, settings: Settings, logic: MatchLogic, metrics: Metrics | None = None) -> None:
        self.settings = settings
        self.logic = logic
        self.metrics = metrics or Metrics()
        self.matches: dict[str, MatchRunner] = {}
        self._tokens: dict[bytes, str] = {}  # token digest → match id (for resume without a match id)
        self.executor = (ThreadPoolExecutor(settings.tick_threads, thread_name_prefix="tick")
                         if settings.tick_in_thread else None)
        self.tick_gate = threading.Semaphore(1)  # the matches' ticks take turns (MatchRunner._timed_tick)
        self._reaper: asyncio.Task | None = None
        #: Gives each new match its observer (the replay recorder, set by the network layer), or None.
        self.observer_for: Callable[[str], Observer] | None = None
        self.metrics.gauge("topowrestle_matches", "Matches in this process, by phase.", self._matches_by_phase,
                           ("phase",))
        self.metrics.gauge("topowrestle_clients", "Connected clients, by role.", self._clients_by_role, ("role",))

    async def start(self) -> None:
        self._reaper = asyncio.get_running_loop().create_task(self._reap_forever(), name="match-reaper")

    async def stop(self) -> None:
        """Dispose every match (clients get ``match_closed`` and close 4012) and stop the tick threads."""
        if self._reaper is not None:
            self._reaper.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await self._reaper
        for runner in list(self.matches.values()):
            await runner.dispose("the server is shutting down")
        self.matches.clear()
        if self.executor is not None:
            self.executor.shutdown(wait=False, cancel_futures=True)

    # ------------------------------------------------------------------ matches
    def create(self, match_id: str | None = None) -> MatchRunner:
        """A new match, its loop started, with a random id (or ``match_id``: the caller checks it is free).
        Raises ``ServerFullError`` at ``max_matches``."""
        if len(self.matches) >= self.settings.max_matches:
            raise ServerFullError(f"this server already runs {len(self.matches)} matches")
        match_id = match_id or secrets.token_urlsafe(MATCH_ID_BYTES)
        observer = self.observer_for(match_id) if self.observer_for is not None else None
        runner = MatchRunner(match_id, self.logic, self.metrics, self.executor, self.tick_gate, observer=observer)
        self.matches[match_id] = runner
        runner.start()
        self.metrics.matches_created.inc()
        return runner

    def get(self, match_id: str) -> MatchRunner | None:
        return self.matches.get(match_id)

    def remember_token(self, token: str, match_id: str) -> None:
        runner = self.matches.get(match_id)
        if runner is not None:  # forget the match's tokens no seat holds any more (left, forfeited)
            held = {s.token_hash for s in runner.state.seats}
            self._tokens = {k: v for k, v in self._tokens.items() if v != match_id or k in held}
        self._tokens[token_hash(token)] = match_id

    def find_by_token(self, token: str) -> MatchRunner | None:
        """The match where ``token`` holds a seat (None: unknown, or its match is gone)."""
        match_id = self._tokens.get(token_hash(token))
        runner = self.matches.get(match_id) if match_id is not None else None
        if runner is None or runner.logic.find_seat(runner.state, token) is None:
            self._tokens.pop(token_hash(token), None)  # forfeited or disposed: forget it
            return None
        return runner

    def open_matches(self) -> list[dict]:
        """Summaries of matches with a free seat that are waiting to start (a finished or abandoned match
        is not listed), each with its ``loop`` figures as in ``MatchRunner.status``."""
        now = time.monotonic()
        summaries = ({**self.logic.summary(r.state, now), "loop": r.stats.summary().as_dict()}
                     for r in self.matches.values() if not r.state.disposed)
        return [s for s in summaries if s["open"]]

    async def dispose(self, match_id: str, message: str) -> None:
        runner = self.matches.pop(match_id, None)
        if runner is None:
            return
        await runner.dispose(message)
        self._tokens = {k: v for k, v in self._tokens.items() if v != match_id}

    async def _reap_forever(self) -> None:
        while True:
            await asyncio.sleep(self.settings.reap_interval_s)
            await self.reap(time.monotonic())

    async def reap(self, now: float) -> list[str]:
        """Dispose matches nobody has been connected to for ``empty_match_ttl_s``; their ids."""
        idle = [mid for mid, r in self.matches.items()
                if r.state.connections == 0 and now - r.state.last_connected >= self.settings.empty_match_ttl_s]
        for match_id in idle:
            await self.dispose(match_id, "the match was idle")
        return idle

    # ------------------------------------------------------------------ gauges
    def _matches_by_phase(self) -> dict[tuple[str, ...], float]:
        counts = Counter(str(r.state.phase) for r in self.matches.values())
        return {(phase,): float(n) for phase, n in counts.items()}

    def _clients_by_role(self) -> dict[tuple[str, ...], float]:
        players = sum(s.connected for r in self.matches.values() for s in r.state.seats)
        spectators = sum(r.state.spectators for r in self.matches.values())
        return {("player",): float(players), ("spectator",): float(spectators)}
