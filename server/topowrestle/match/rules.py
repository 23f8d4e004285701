"""The scoring rules, as pure functions of numbers (no bodies, no FSM): lock, escape, round, match.

* **Lock**: the attack's progress (the FSM's, the very number snapshots carry) stays at or above
  ``lock_progress`` (the hold's designed state) for ``lock_hold_s`` seconds → the attacker scores the
  round. One threshold: a tick below it restarts the timer, so every tick timed shows ≥ ``lock_progress``.
* **Escape**: an attack under way (its peak progress reached ``engaged_progress``) falls back below
  ``escape_progress`` — the bodies are untangled again — or one of its tangles, once made that far, is
  undone below ``escape_progress`` (the part of the hold the defender slipped out of); an attack
  whose progress has not risen (by ``stall_progress_step``) for ``attack_stall_s`` while short of the
  designed state is escaped too (the defender holds it off: a stalemate would otherwise last to the
  end of the round). An escape ends the attack; the round goes on.
  These rules are the only judge: the ``Duel`` measures progress and never ends an attack itself, so
  every threshold here is a ``Settings`` value (``--set escape_progress=0.05`` moves the escape point).
* **Round**: ends with a lock (one point to the attacker) or when ``round_s`` runs out (no point).
* **Match**: the first to ``points_to_win`` wins; after ``max_rounds`` the higher score wins, equal
  scores draw; a seat not resumed within ``seat_hold_s`` (or left) forfeits.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from enum import StrEnum

from topowrestle.match.settings import Settings


class Verdict(StrEnum):
    LOCK = "lock"
    ESCAPE_UNTANGLED = "untangled"
    ESCAPE_STALLED = "stalled"


@dataclass
class AttackClock:
    """Progress history of one attack, in match-clock seconds."""

    started_at: float
    peak: float = 0.0
    progress: float = 0.0
    lock_since: float | None = None
    formation: tuple[float, ...] = ()  # each tangle's formation, this tick
    tangle_peaks: list[float] = field(default_factory=list)  # each tangle's highest formation so far
    rose_at: float = field(init=False)  # when the peak last rose by stall_progress_step (at first: the start)

    def __post_init__(self) -> None:
        self.rose_at = self.started_at

    def held_for(self, now: float) -> float:
        """Seconds the designed state has been held (0 when not in it)."""
        return 0.0 if self.lock_since is None else now - self.lock_since

    def judge(self, progress: float, now: float, settings: Settings,
              formation: Sequence[float] = ()) -> Verdict | None:
        """Record this tick's ``progress`` (0..1) at match time ``now`` and say whether the attack ended.

        ``formation`` (optional): how far each of the move's tangles is made (0..1). The attack is
        escaped (untangled) when its progress falls back below ``escape_progress`` once under way
        (``engaged_progress``) — or when one tangle does: a tangle once made that far, then undone, is a
        part of the hold the defender slipped out of (the paper's kneel ducks the neck out of a rear
        choke's arm), whatever the others hold (the choke's arm × arm tangle stays made as the defender
        kneels, and the mean alone never fell)."""
        self.progress, self.formation = progress, tuple(formation)
        if progress >= self.peak + settings.stall_progress_step:
            self.peak, self.rose_at = progress, now
        else:
            self.peak = max(self.peak, progress)
        if len(self.tangle_peaks) != len(formation):
            self.tangle_peaks = [0.0] * len(formation)
        self.tangle_peaks = [max(p, f) for p, f in zip(self.tangle_peaks, formation, strict=True)]
        if self.peak >= settings.engaged_progress and progress < settings.escape_progress:
            return Verdict.ESCAPE_UNTANGLED
        if any(p >= settings.engaged_progress and f < settings.escape_progress
               for p, f in zip(self.tangle_peaks, formation, strict=True)):
            return Verdict.ESCAPE_UNTANGLED
        assert self.rose_at is not None  # (set in __post_init__)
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


def escape_rule(settings: Settings) -> Callable[[float, float], str | None]:
    """The escape rules above over one attack's progress series, for a caller without a match (the
    ``topowrestle sim`` scenarios): ``rule(progress, seconds)`` is ``"escaped"`` on the tick an escape
    verdict falls (untangled or stalled), else None. A lock does not end a scenario."""
    clock = AttackClock(0.0)

    def rule(progress: float, now: float) -> str | None:
        verdict = clock.judge(progress, now, settings)
        return "escaped" if verdict in (Verdict.ESCAPE_UNTANGLED, Verdict.ESCAPE_STALLED) else None

    return rule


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
