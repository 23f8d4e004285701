"""The scoring rules, as pure functions of numbers (no bodies, no FSM): lock, escape, round, match.

* **Lock**: the attack's progress (the FSM's, the very number snapshots carry) stays at or above
  ``lock_progress`` (the hold's designed state) for ``lock_hold_s`` seconds → the attacker scores the
  round. One threshold: a tick below it restarts the timer, so every tick timed shows ≥ ``lock_progress``.
* **Escape**: an attack under way (its peak progress reached ``engaged_progress``) falls back to
  ``escape_progress`` or below — the bodies are untangled again — or the Duel reports "escaped"; an
  attack whose progress has not risen (by ``STALL_EPSILON``) for ``attack_stall_s`` while short of the
  designed state is escaped too (the defender holds it off: a stalemate would otherwise last to the
  end of the round). An escape ends the attack; the round goes on.
* **Round**: ends with a lock (one point to the attacker) or when ``round_s`` runs out (no point).
* **Match**: the first to ``points_to_win`` wins; after ``max_rounds`` the higher score wins, equal
  scores draw; a seat not resumed within ``seat_hold_s`` (or left) forfeits.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum

from topowrestle.control.duel import attack_escaped
from topowrestle.match.settings import Settings


class Verdict(StrEnum):
    LOCK = "lock"
    ESCAPE_UNTANGLED = "untangled"
    ESCAPE_STALLED = "stalled"


#: A rise of the peak progress smaller than this does not count as the attack moving on (0..1).
STALL_EPSILON = 0.02


@dataclass
class AttackClock:
    """Progress history of one attack, in match-clock seconds."""

    started_at: float
    peak: float = 0.0
    progress: float = 0.0
    lock_since: float | None = None
    rose_at: float | None = None  # when the peak last rose by STALL_EPSILON (None: not yet)

    def __post_init__(self) -> None:
        if self.rose_at is None:
            self.rose_at = self.started_at

    def held_for(self, now: float) -> float:
        """Seconds the designed state has been held (0 when not in it)."""
        return 0.0 if self.lock_since is None else now - self.lock_since

    def judge(self, progress: float, now: float, settings: Settings, duel_escaped: bool = False) -> Verdict | None:
        """Record this tick's ``progress`` (0..1) at match time ``now`` and say whether the attack ended."""
        self.progress = progress
        if progress >= self.peak + STALL_EPSILON:
            self.peak, self.rose_at = progress, now
        else:
            self.peak = max(self.peak, progress)
        if duel_escaped or attack_escaped(self.peak, progress, settings.engaged_progress, settings.escape_progress):
            return Verdict.ESCAPE_UNTANGLED
        if self.lock_since is None and progress < settings.lock_progress and \
                now - self.rose_at >= settings.attack_stall_s:
            return Verdict.ESCAPE_STALLED
        if progress < settings.lock_progress:
            self.lock_since = None
        elif self.lock_since is None:
            self.lock_since = now
        if self.lock_since is not None and now - self.lock_since >= settings.lock_hold_s:
            return Verdict.LOCK
        return None


class MatchEnd(StrEnum):
    POINTS = "points"  # someone reached points_to_win
    ROUNDS = "rounds"  # max_rounds played; higher score wins, or a draw
    FORFEIT = "forfeit"  # a seat was not resumed in time, or its player left
    ABANDONED = "abandoned"  # both seats forfeited


def match_result(score: tuple[int, int], rounds_played: int, settings: Settings) -> tuple[int | None, MatchEnd] | None:
    """(winner seat or None for a draw, why) once the match is decided after a round, else None."""
    for seat in (0, 1):
        if score[seat] >= settings.points_to_win:
            return seat, MatchEnd.POINTS
    if rounds_played >= settings.max_rounds:
        if score[0] == score[1]:
            return None, MatchEnd.ROUNDS
        return (0 if score[0] > score[1] else 1), MatchEnd.ROUNDS
    return None
