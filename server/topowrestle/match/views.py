"""What a match looks like on the wire: welcome, snapshot and summary payloads (shared/protocol.md).

The only place domain state (``topowrestle.match.state``) becomes a wire dict. ``PROTOCOL_VERSION``
is the protocol these payloads (and the network layer's decoder) speak.
"""

from __future__ import annotations

from topowrestle import __version__
from topowrestle.body import Skeleton
from topowrestle.control.moves import Move
from topowrestle.match.messages import Outgoing, pose_payload, tangle_entry
from topowrestle.match.offers import Offers
from topowrestle.match.settings import Settings
from topowrestle.match.state import MatchResult, MatchState, Phase, Seat

PROTOCOL_VERSION = 1

#: The settings a client sees in its welcome, as ``rules`` and as ``limits``.
RULES = ("countdown_s", "round_s", "intermission_s", "points_to_win", "max_rounds", "lock_progress",
         "lock_hold_s", "escape_progress", "attack_stall_s", "escape_cooldown_s", "seat_hold_s")
LIMITS = ("max_message_bytes", "rate_per_s", "rate_burst", "max_drags", "max_walk_speed", "max_turn_rate",
          "arena_half_extent_m", "arena_floor_m", "arena_ceiling_m", "max_name_chars")


def catalogue_entry(move: Move, offers: Offers | None) -> dict:
    """One move as listed in the welcome and ``GET /api/moves``."""
    return {"name": move.name, "display_name": move.display_name, "description": move.description,
            "relation": move.start.relation, "distance": move.start.distance,
            "counter": offers is not None and offers.is_counter(move.name),
            "tangles": [[t.attacker_chain, t.defender_chain] for t in move.tangles]}


def result_payload(result: MatchResult | None) -> dict | None:
    if result is None:
        return None
    return {"winner": result.winner, "reason": str(result.reason), "score": list(result.score)}


class MatchViews:
    """The payloads of every match of a server (shared: the static part of the welcome is built once)."""

    def __init__(self, settings: Settings, skeleton: Skeleton, moves: dict[str, Move], offers: Offers | None) -> None:
        self.settings = settings
        #: The move catalogue as sent in welcome and ``GET /api/moves``.
        self.catalogue = [catalogue_entry(m, offers) for m in moves.values()]
        self._static_welcome = {
            "protocol": PROTOCOL_VERSION,
            "server_version": __version__,
            "tick_hz": settings.tick_hz,
            "snapshot_hz": settings.snapshot_hz,
            "skeleton": skeleton.spec,
            "moves": self.catalogue,
            "fsm": offers is not None,
            "rules": {k: getattr(settings, k) for k in RULES},
            "limits": {k: getattr(settings, k) for k in LIMITS},
        }

    def welcome(self, state: MatchState, seat: int | None, token: str | None, now: float) -> dict:
        """The first message of a connection: who you are, the rules, the data to render (skeleton, moves)."""
        return {"type": "welcome", **self._static_welcome, "match": state.id,
                "role": "spectator" if seat is None else "player", "seat": seat, "token": token,
                "state": self.summary(state, now)}

    def summary(self, state: MatchState, now: float) -> dict:
        """The match at a glance (welcome, HTTP status): phase, round, score, seats, result."""
        return {
            "id": state.id,
            "phase": str(state.phase),
            "paused": state.paused,
            "round": state.round,
            "score": list(state.score),
            "escapes": list(state.escapes),
            "players": [self._player(s, now) for s in state.seats],
            "spectators": state.spectators,
            "result": result_payload(state.result),
            # Open to a newcomer only before it starts: a finished or abandoned match is not listed.
            "open": state.phase is Phase.WAITING and not all(s.taken for s in state.seats),
            "tick": state.tick,
        }

    def snapshots(self, state: MatchState, now: float) -> list[Outgoing]:
        """This tick's snapshot for seat 0, seat 1 and the spectators (identical but for ``moves``)."""
        segments, q = pose_payload(state.duel)
        attack = state.attack
        common = {
            "type": "snapshot",
            "tick": state.tick,
            "time": now,
            "clock": round(state.clock, 6),
            "phase": str(state.phase),
            "paused": state.paused,
            "round": state.round,
            "round_left": (None if state.round_ends_at is None
                           else max(0.0, round(state.round_ends_at - state.clock, 3))),
            "countdown": (max(0.0, round(state.phase_until - state.clock, 3))
                          if state.phase is Phase.COUNTDOWN and state.phase_until is not None else None),
            "score": list(state.score),
            "escapes": list(state.escapes),
            "attacker": None if attack is None else attack.attacker,
            "move": None if attack is None else attack.move,
            "ik": False if attack is None else attack.ik,
            "progress": None if attack is None else round(attack.clock.progress, 4),
            "lock": None if attack is None else round(attack.clock.held_for(state.clock), 3),
            "node": state.node,
            "tangles": [tangle_entry(t, measured) for t, measured in state.tangles],
            "drags": [[seat, drag, segment] for seat in (0, 1)
                      for drag, (segment, _) in state.seats[seat].drags.items()],
            "players": [self._player(s, now) for s in state.seats],
            "segments": segments,
            "q": q,
        }
        return [Outgoing(0, "snapshot", {**common, "moves": list(state.offered[0])}),
                Outgoing(1, "snapshot", {**common, "moves": list(state.offered[1])}),
                Outgoing("spectators", "snapshot", {**common, "moves": []})]

    def _player(self, s: Seat, now: float) -> dict:
        hold = None if s.away_since is None else max(0.0, round(self.settings.seat_hold_s - (now - s.away_since), 2))
        return {"taken": s.taken, "connected": s.connected, "name": s.name, "ready": s.ready, "rematch": s.rematch,
                "forfeit_in": hold}
