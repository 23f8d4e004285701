"""The phase machine of a match: waiting → countdown → free ⇄ engaged ⇄ attack → round over → … → over.

``transition`` is the only place ``state.phase`` changes: it sets the timers the new phase runs on
(countdown, round clock, intermission) and ends the attack under way when the phase leaves it
(``clear_attack``, the one reset of attack, offers, FSM node and tangles). The other functions are the
match's steps — start a match or a round, run the timers, end a round, end or forfeit the match —
each announcing itself as an event. Timers are on the game clock (``state.clock``), which stands still
while the match is paused.
"""

from __future__ import annotations

from collections.abc import Callable

from topowrestle.control.duel import Duel
from topowrestle.match.rules import MatchEnd, match_result
from topowrestle.match.settings import Settings
from topowrestle.match.state import NOTHING_OFFERED, MatchResult, MatchState, Phase, TickOutput

#: Phases entered with the attack (and everything offered) cleared.
_CLEARING = frozenset({Phase.COUNTDOWN, Phase.ROUND_OVER, Phase.OVER})


def clear_attack(state: MatchState) -> None:
    """No attack under way and nothing offered: the Duel's attacker stops tracking."""
    if state.attack is not None:
        state.duel.set_roles(state.attack.attacker, None)
    state.attack, state.offered, state.node, state.tangles = None, NOTHING_OFFERED, None, []
    state.shown.forget()


class PhaseMachine:
    """The phase steps of every match of a ``MatchLogic`` (shared: holds no per-match data).

    ``new_duel`` makes both wrestlers' start placement (a new round starts from it).
    """

    def __init__(self, settings: Settings, new_duel: Callable[[], Duel]) -> None:
        self.settings = settings
        self.new_duel = new_duel

    def transition(self, state: MatchState, to: Phase) -> None:
        """Enter phase ``to``: set its timers; leaving an attack (or entering a countdown, round-over or
        over phase) clears the attack. Free ⇄ engaged ⇄ attack within a round keep the round clock."""
        came_from = state.phase
        if to is came_from:
            return
        if to in _CLEARING or came_from is Phase.ATTACK:
            clear_attack(state)
        state.phase = to
        if to is Phase.COUNTDOWN:
            state.phase_until, state.round_ends_at = state.clock + self.settings.countdown_s, None
        elif to is Phase.ROUND_OVER:
            state.phase_until, state.round_ends_at = state.clock + self.settings.intermission_s, None
        elif to is Phase.OVER:
            state.phase_until = state.round_ends_at = None
        elif came_from is Phase.COUNTDOWN:  # the round starts: its clock runs from now
            state.phase_until, state.round_ends_at = None, state.clock + self.settings.round_s

    def start_match(self, state: MatchState, out: TickOutput) -> None:
        state.score, state.escapes, state.round, state.result = [0, 0], [0, 0], 0, None
        for s in state.seats:
            s.ready = s.rematch = False
        out.event(state, "match_started")
        self.start_round(state, out)

    def start_round(self, state: MatchState, out: TickOutput) -> None:
        """The next round's countdown, both wrestlers back at their start placement."""
        state.round += 1
        state.duel = self.new_duel()
        for seat in state.seats:
            seat.drags.clear()
        state.attack = None  # the old Duel's roles died with it
        self.transition(state, Phase.COUNTDOWN)
        state.cooldown_until = 0.0
        out.event(state, "countdown", round=state.round, seconds=self.settings.countdown_s)

    def advance_timers(self, state: MatchState, out: TickOutput) -> None:
        """The countdown ends (the round starts) or the intermission ends (the next countdown)."""
        if state.phase_until is None or state.clock < state.phase_until - 1e-9:
            return
        if state.phase is Phase.COUNTDOWN:
            self.transition(state, Phase.FREE)
            out.event(state, "round_started", round=state.round)
        elif state.phase is Phase.ROUND_OVER:
            self.start_round(state, out)

    def end_round(self, state: MatchState, winner: int | None, reason: str, out: TickOutput) -> None:
        """The round ends (a lock for ``winner``, or a timeout); the match too once it is decided."""
        if winner is not None:
            state.score[winner] += 1
        clear_attack(state)
        out.event(state, "round_over", round=state.round, winner=winner, reason=reason, score=list(state.score))
        decided = match_result((state.score[0], state.score[1]), state.round, self.settings)
        if decided is not None:
            self.end_match(state, decided[0], decided[1], out)
        else:
            self.transition(state, Phase.ROUND_OVER)

    def end_match(self, state: MatchState, winner: int | None, reason: MatchEnd, out: TickOutput) -> None:
        self.transition(state, Phase.OVER)
        state.result = MatchResult(winner, reason, (state.score[0], state.score[1]))
        for s in state.seats:
            s.rematch = False
        out.event(state, "match_over", winner=winner, reason=str(reason), score=list(state.score))

    def forfeit(self, state: MatchState, seat: int, out: TickOutput) -> None:
        """``seat`` is gone from a running match: the other player wins (if still there), else nobody."""
        other = state.seats[1 - seat]
        if other.taken and (other.connected or other.away_since is not None):
            self.end_match(state, 1 - seat, MatchEnd.FORFEIT, out)
        else:
            self.end_match(state, None, MatchEnd.ABANDONED, out)

    def escaped(self, state: MatchState, reason: str, out: TickOutput) -> None:
        """The defender got out of the attack: it ends, the round goes on after a cooldown."""
        attack = state.attack
        assert attack is not None
        state.escapes[attack.defender] += 1
        out.event(state, "escape", seat=attack.defender, move=attack.move, reason=reason)
        self.transition(state, Phase.FREE)
        state.cooldown_until = state.clock + self.settings.escape_cooldown_s
