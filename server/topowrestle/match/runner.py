"""One match's asyncio task: a fixed-step loop on the monotonic clock around ``MatchLogic.tick``.

Schedule: tick k is due at ``t0 + k·dt`` (no drift: deadlines are computed, never accumulated from
sleeps). A late tick runs at once; a loop more than ``max_catchup_ticks`` behind re-anchors its
schedule and counts the ticks it skipped — it never silently runs slow. With ``tick_on_grid`` the
first deadline is the next multiple of dt on the clock, so all matches' ticks fall due together and the
event loop wakes once per tick for all of them (a wake-up costs ~0.1 ms of CPU on the development VM).
A tick whose own duration exceeds ``dt`` is an overrun (counted). A tick that raises is counted and
logged; the loop carries on, and after ``tick_error_reset`` failures in a row the round restarts from
its start placement.

With ``tick_in_thread`` the numeric tick runs in a worker thread: the event loop keeps reading and
writing sockets (GIL switches every few ms) instead of freezing for a whole tick. The ticks of all
matches take turns through a shared gate, except that a tick kept waiting ``tick_gate_wait_s`` by a
slow one runs alongside it: healthy matches do not fight over the GIL, and one slow match does not
hold up the others. Lifecycle hooks (join, resume, drop, leave) take the match's
lock, so they never run while its tick does — the state is only ever touched by one of them at a time.

Time is the runner's ``Clock`` (``topowrestle.match.clock``): the monotonic clock in service, a virtual
one in tests, so the schedule logic is tested without wall time.

Delivery never blocks: messages go to ``Recipient.deliver``, which only queues (the network layer's
per-client outbox).
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import math
import threading
import time
from collections.abc import Iterator
from concurrent.futures import Executor
from typing import Protocol

from topowrestle.match.clock import Clock, MonotonicClock
from topowrestle.match.errors import ErrorCode
from topowrestle.match.game import JoinResult, MatchLogic
from topowrestle.match.inbox import Inbox
from topowrestle.match.intents import Intent
from topowrestle.match.messages import Outgoing
from topowrestle.match.metrics import Metrics
from topowrestle.match.state import MatchState, TickOutput
from topowrestle.match.stats import LoopStats

log = logging.getLogger("topowrestle.match")

#: Log at most one traceback per match per this many seconds (a failing tick repeats 60 times a second).
ERROR_LOG_INTERVAL_S = 5.0


@contextlib.contextmanager
def taking_turns(gate: threading.Semaphore | None, wait_s: float) -> Iterator[bool]:
    """Hold ``gate`` (the server's tick gate) for the block if it comes free within ``wait_s`` seconds, else
    run the block anyway (one slow holder must not stall everyone); yields whether it got the turn."""
    turn = gate is not None and gate.acquire(timeout=wait_s)
    try:
        yield turn
    finally:
        if turn and gate is not None:
            gate.release()


class Recipient(Protocol):
    """A connection as the match sees it (implemented by the network layer). Both calls return at once."""

    def deliver(self, message: Outgoing) -> None: ...

    def close(self, code: ErrorCode, message: str) -> None: ...


class Observer(Protocol):
    """Sees what a match sends to everyone and to the spectators (the replay recorder, a layer above).
    ``observe`` runs on the event loop after each tick and must only queue; ``close`` when the match goes."""

    def observe(self, message: Outgoing) -> None: ...

    def close(self) -> None: ...


class MatchRunner:
    """Runs one match: its state, its inbox of intents, its recipients and its loop task."""

    def __init__(self, match_id: str, logic: MatchLogic, metrics: Metrics, executor: Executor | None,
                 gate: threading.Semaphore | None = None, clock: Clock | None = None,
                 observer: Observer | None = None) -> None:
        self.clock: Clock = clock or MonotonicClock()
        self.logic = logic
        self.settings = logic.settings
        self.metrics = metrics
        self.executor = executor
        self.gate = gate  # shared by the matches whose ticks take turns (see _timed_tick)
        self.state: MatchState = logic.create(match_id, self.clock.now())
        self.inbox = Inbox(self.settings.input_queue_len)
        self.players: list[Recipient | None] = [None, None]
        self.spectators: set[Recipient] = set()
        self.stats = LoopStats(window=max(60, int(5 * self.settings.tick_hz)))
        self.observer = observer
        self._lock = asyncio.Lock()
        self._task: asyncio.Task | None = None
        self._failures_in_row = 0
        self._last_error_log = -ERROR_LOG_INTERVAL_S

    @property
    def id(self) -> str:
        return self.state.id

    def start(self) -> None:
        self._task = asyncio.get_running_loop().create_task(self._run(), name=f"match-{self.id}")

    # ------------------------------------------------------------------ lifecycle (from the network layer)
    async def join(self, recipient: Recipient, role: str, seat: int | None, name: str) -> JoinResult:
        """Seat ``recipient`` (or add it as a spectator); raises ``JoinError``."""
        async with self._lock:
            result = self.logic.join(self.state, role, seat, name, self.clock.now())
            recipient.deliver(Outgoing(result.seat if result.seat is not None else "spectators", "reliable",
                                       result.welcome))
            if result.seat is None:
                self.spectators.add(recipient)
            else:
                self.players[result.seat] = recipient
            self._deliver(result.messages)
            return result

    async def resume(self, recipient: Recipient, token: str) -> JoinResult:
        """Give the seat ``token`` holds to ``recipient``; an older connection of that seat is closed."""
        async with self._lock:
            result = self.logic.reconnect(self.state, token, self.clock.now())
            seat = result.seat
            assert seat is not None  # a resumed token always holds a seat
            previous = self.players[seat]
            if previous is not None and previous is not recipient:
                previous.close(ErrorCode.REPLACED, "this seat was resumed from another connection")
            self.players[seat] = recipient
            recipient.deliver(Outgoing(seat, "reliable", result.welcome))
            self._deliver(result.messages)
            return result

    async def drop(self, recipient: Recipient) -> None:
        """``recipient``'s connection is gone (its seat, if any, is held)."""
        async with self._lock:
            seat = self._seat_of(recipient)
            if seat is None and recipient not in self.spectators:
                return  # already replaced or left
            self._detach(recipient, seat)
            self._deliver(self.logic.drop(self.state, seat, self.clock.now()))

    async def leave(self, recipient: Recipient) -> None:
        """``recipient`` leaves on purpose (a player's seat is released)."""
        async with self._lock:
            seat = self._seat_of(recipient)
            if seat is None and recipient not in self.spectators:
                return
            self._detach(recipient, seat)
            self._deliver(self.logic.leave(self.state, seat, self.clock.now()))

    def submit(self, recipient: Recipient, intent: Intent) -> bool:
        """Queue an intent of ``recipient``'s seat for the next tick. False: not a seated player of this
        match any more, or the seat's queue is full (the intent is dropped and counted)."""
        seat = self._seat_of(recipient)
        if seat is None:
            return False
        if not self.inbox.put(seat, intent):
            self.metrics.dropped_messages.inc("in", "input_queue_full")
            return False
        return True

    async def dispose(self, message: str = "the match was closed") -> None:
        """End the match: tell everyone, close every connection, stop the loop."""
        async with self._lock:
            if self.state.disposed:
                return
            self._deliver(self.logic.dispose(self.state))
            if self.observer is not None:
                self.observer.close()
            for recipient in [*self.players, *self.spectators]:
                if recipient is not None:
                    recipient.close(ErrorCode.MATCH_CLOSED, message)
            self.players, self.spectators = [None, None], set()
        if self._task is not None and self._task is not asyncio.current_task():
            self._task.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await self._task

    def _seat_of(self, recipient: Recipient) -> int | None:
        for seat in (0, 1):
            if self.players[seat] is recipient:
                return seat
        return None

    def _detach(self, recipient: Recipient, seat: int | None) -> None:
        if seat is None:
            self.spectators.discard(recipient)
        else:
            self.players[seat] = None
            self.inbox.discard(seat)

    # ------------------------------------------------------------------ the loop
    async def _run(self) -> None:
        dt = self.settings.dt
        deadline = self.clock.now()
        if self.settings.tick_on_grid:  # the next multiple of dt: every such match falls due at the same instants
            deadline = math.ceil(deadline / dt - 1e-9) * dt
        while not self.state.disposed:
            async with self._lock:
                if self.state.disposed:
                    break
                started = self.clock.now()
                output = await self._tick_once(self.inbox.drain(), started, lag=started - deadline)
                if output is not None:
                    self._deliver(output.messages)
            deadline += dt
            now = self.clock.now()
            behind = now - deadline
            if behind > self.settings.max_catchup_ticks * dt:
                skipped = int(behind / dt)
                deadline += skipped * dt
                self.stats.skipped += skipped
                self.metrics.ticks_skipped.inc(amount=skipped)
            await self.clock.sleep(max(0.0, deadline - now))  # sleep(0) when late: sockets still get served

    async def _tick_once(self, intents: list[tuple[int, Intent]], now: float, lag: float) -> TickOutput | None:
        try:
            if self.executor is not None:
                output, wall, cpu = await asyncio.get_running_loop().run_in_executor(
                    self.executor, self._timed_tick, intents, now)
            else:
                output, wall, cpu = self._timed_tick(intents, now)
        except Exception:
            self._tick_failed()
            return None
        self._failures_in_row = 0
        self.stats.record(wall, cpu, lag, now)
        self.metrics.ticks.inc()
        self.metrics.tick_seconds.observe(wall)
        if wall > self.settings.dt:
            self.stats.overruns += 1
            self.metrics.tick_overruns.inc()
        for role, failures in zip(("attacker", "defender"), output.solver_failures, strict=True):
            if failures:
                self.metrics.solver_failures.inc(role, amount=failures)
        return output

    def _timed_tick(self, intents: list[tuple[int, Intent]], now: float) -> tuple[TickOutput, float, float]:
        # Ticks of different matches take turns: two numeric ticks in parallel threads only fight over the
        # GIL and both overrun (measured, benchmarks/server.py). A tick waits at most tick_gate_wait_s for
        # its turn, so a match stuck in a slow tick delays the others by that much, not by its whole tick.
        with taking_turns(self.gate, self.settings.tick_gate_wait_s):
            wall0, cpu0 = self.clock.now(), time.thread_time()
            output = self.logic.tick(self.state, intents, now)
            return output, self.clock.now() - wall0, time.thread_time() - cpu0

    def _tick_failed(self) -> None:
        self.stats.errors += 1
        self.metrics.tick_errors.inc()
        self._failures_in_row += 1
        now = self.clock.now()
        if now - self._last_error_log >= ERROR_LOG_INTERVAL_S:
            self._last_error_log = now
            log.exception("match %s: tick %d failed (%d in a row); the loop carries on", self.id, self.state.tick,
                          self._failures_in_row)
        if self._failures_in_row >= self.settings.tick_error_reset:
            self._failures_in_row = 0
            try:
                self.logic.recover(self.state)
                log.warning("match %s: wrestlers reset to their start placement after repeated tick failures",
                            self.id)
            except Exception:
                log.exception("match %s: recovery failed", self.id)

    def _deliver(self, messages: list[Outgoing]) -> None:
        observer = self.observer
        for message in messages:
            if observer is not None and message.to in ("all", "spectators"):
                observer.observe(message)
            if message.to == "all":
                recipients = [*(p for p in self.players if p is not None), *self.spectators]
            elif message.to == "spectators":
                recipients = list(self.spectators)
            else:
                recipient = self.players[message.to]
                recipients = [] if recipient is None else [recipient]
            for recipient in recipients:
                recipient.deliver(message)

    # ------------------------------------------------------------------ views
    async def status(self) -> dict:
        """The match summary plus its loop figures (for ``GET /api/matches/{id}``), read between ticks."""
        async with self._lock:
            return {**self.logic.summary(self.state, self.clock.now()), "loop": self.stats.summary().as_dict()}
