"""Drive one match's rules without sockets or a loop: a simulated clock and direct hook calls.

For tests and benchmarks: every tick advances the clock by exactly ``dt``, intents are given per
call, and everything sent is recorded. ``place`` puts the wrestlers anywhere (e.g. a move's start
placement) to reach a situation without walking there.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from topowrestle.control.duel import Duel
from topowrestle.match.game import JoinResult, MatchLogic
from topowrestle.match.intents import Intent, Ready
from topowrestle.match.messages import Outgoing
from topowrestle.match.state import MatchState, TickOutput


class HeadlessMatch:
    """One ``MatchState`` and the ``MatchLogic`` that runs it, on a clock that starts at 0 s."""

    def __init__(self, logic: MatchLogic, match_id: str = "headless") -> None:
        self.logic = logic
        self.now = 0.0
        self.state: MatchState = logic.create(match_id, self.now)
        self.sent: list[Outgoing] = []

    # ------------------------------------------------------------------ hooks
    def join(self, role: str = "player", seat: int | None = None, name: str = "") -> JoinResult:
        result = self.logic.join(self.state, role, seat, name, self.now)
        self.sent.extend(result.messages)
        return result

    def reconnect(self, token: str) -> JoinResult:
        result = self.logic.reconnect(self.state, token, self.now)
        self.sent.extend(result.messages)
        return result

    def drop(self, seat: int | None) -> None:
        self.sent.extend(self.logic.drop(self.state, seat, self.now))

    def leave(self, seat: int | None) -> None:
        self.sent.extend(self.logic.leave(self.state, seat, self.now))

    # ------------------------------------------------------------------ time
    def tick(self, *intents: tuple[int, Intent]) -> TickOutput:
        """One tick with these (seat, intent) pairs, then the clock moves on by ``dt``."""
        output = self.logic.tick(self.state, list(intents), self.now)
        self.now += self.logic.settings.dt
        self.sent.extend(output.messages)
        return output

    def run(self, ticks: int, until: Callable[[MatchState], bool] | None = None,
            each: Callable[[MatchState], list[tuple[int, Intent]]] | None = None) -> int:
        """Up to ``ticks`` ticks (``each(state)`` gives every tick's intents); stops once ``until(state)``.
        Returns the number of ticks run."""
        for k in range(ticks):
            self.tick(*(each(self.state) if each is not None else ()))
            if until is not None and until(self.state):
                return k + 1
        return ticks

    def wait(self, seconds: float) -> None:
        """Let wall time pass without ticking (a long stall, or the seat hold running out)."""
        self.now += seconds

    # ------------------------------------------------------------------ set-up helpers
    def start(self) -> tuple[JoinResult, JoinResult]:
        """Two players join and are ready; runs the countdown. Returns their join results."""
        players = self.join(name="A"), self.join(name="B")
        self.tick((0, Ready()), (1, Ready()))
        self.run(int(np.ceil(self.logic.settings.countdown_s * self.logic.settings.tick_hz)) + 2,
                 until=lambda s: s.phase.value == "free")
        return players

    def place(self, q0: np.ndarray, q1: np.ndarray) -> None:
        """Put wrestler 0 at ``q0`` and 1 at ``q1`` (a fresh Duel, drags cleared; for the free phase)."""
        settings = self.logic.settings
        self.state.duel = Duel(self.logic.skeleton, q0, q1, dt=settings.dt, solver=settings.solver)
        for seat in self.state.seats:
            seat.drags.clear()

    def events(self, kind: str | None = None) -> list[dict]:
        """Every event sent so far (of ``kind``), in order."""
        return [m.payload for m in self.sent if m.payload["type"] == "event"
                and (kind is None or m.payload["kind"] == kind)]

    def errors(self, seat: int) -> list[dict]:
        return [m.payload for m in self.sent if m.payload["type"] == "error" and m.to == seat]
