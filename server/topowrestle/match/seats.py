"""The two player seats and the spectator places: tokens, join, resume, drop, vacate.

A seat is held by a random token (``TOKEN_BYTES`` of entropy, sent once, in the welcome) of which
only the SHA-256 digest is kept. A lost connection holds the seat ``seat_hold_s`` (``away_since``)
and ends its drags and walk; a resume with the token restores it; a seat left on purpose, or not
resumed in time, is vacated. What a vacated seat means for a running match (a forfeit) is the phase
machine's business (``topowrestle.match.phases``), not this module's.
"""

from __future__ import annotations

import hashlib
import secrets

from topowrestle.match.errors import ErrorCode, JoinError
from topowrestle.match.settings import Settings
from topowrestle.match.state import MatchState, Phase, Seat, TickOutput

#: Token entropy: 24 random bytes = 192 bits, URL-safe base64 (32 characters).
TOKEN_BYTES = 24


def token_hash(token: str) -> bytes:
    """Seat tokens are kept only as SHA-256 digests: a leaked state/status never leaks a credential."""
    return hashlib.sha256(token.encode()).digest()


def seat_player(state: MatchState, role: str, seat: int | None, name: str, settings: Settings, now: float,
                out: TickOutput) -> tuple[int | None, str | None]:
    """Seat a player (``seat`` 0/1, or None for the first free one) or add a spectator: (seat, token),
    both None for a spectator.

    Raises ``JoinError``: MATCH_CLOSED, SEAT_TAKEN (the asked-for seat), MATCH_FULL (no free seat / too
    many spectators).
    """
    if state.disposed:
        raise JoinError(ErrorCode.MATCH_CLOSED, "this match is closed")
    if role == "spectator":
        if state.spectators >= settings.max_spectators:
            raise JoinError(ErrorCode.MATCH_FULL, f"this match already has {state.spectators} spectators")
        state.spectators += 1
        state.last_connected = now
        return None, None
    if seat is not None and state.seats[seat].taken:
        raise JoinError(ErrorCode.SEAT_TAKEN, f"seat {seat} is taken")
    free = [s for s in (0, 1) if not state.seats[s].taken]
    if not free:
        raise JoinError(ErrorCode.MATCH_FULL, "both seats are taken; join as a spectator")
    seat = free[0] if seat is None else seat
    token = secrets.token_urlsafe(TOKEN_BYTES)
    s = state.seats[seat]
    s.token_hash, s.name, s.connected, s.away_since = token_hash(token), name or f"Player {seat + 1}", True, None
    state.last_connected = now
    out.event(state, "player_joined", seat=seat, name=s.name)
    return seat, token


def find_seat(state: MatchState, token: str) -> int | None:
    """The seat ``token`` holds in this match, or None."""
    digest = token_hash(token)
    for seat in (0, 1):
        held = state.seats[seat].token_hash
        if held is not None and secrets.compare_digest(held, digest):
            return seat
    return None


def resume(state: MatchState, token: str, now: float, out: TickOutput) -> int:
    """Restore the seat ``token`` holds and announce ``player_back``. Raises BAD_TOKEN.

    Announced also when the seat was still connected (resumed over an open connection, which is closed
    as replaced): every resume is announced, so the others know the seat changed hands."""
    seat = find_seat(state, token) if not state.disposed else None
    if seat is None:
        raise JoinError(ErrorCode.BAD_TOKEN, "this seat token is unknown, expired or forfeited")
    s = state.seats[seat]
    s.connected, s.away_since = True, None
    state.last_connected = now
    out.event(state, "player_back", seat=seat)
    return seat


def drop(state: MatchState, seat: int | None, now: float, settings: Settings, out: TickOutput) -> None:
    """A connection was lost (seat None: a spectator). A player's seat is held from ``now``; its drags
    end and its walk stops."""
    if seat is None:
        state.spectators = max(0, state.spectators - 1)
        return
    s = state.seats[seat]
    if not s.connected:
        return
    s.connected, s.away_since = False, now
    release_controls(state, seat)
    out.event(state, "player_away", seat=seat, hold_s=settings.seat_hold_s)


def release_controls(state: MatchState, seat: int) -> None:
    """End the seat's drags (also in the Duel) and stop its walk."""
    s = state.seats[seat]
    for drag in list(s.drags):
        state.duel.end_drag(seat, drag)
    s.drags.clear()
    s.walk = (0.0, 0.0, 0.0)


def expired(state: MatchState, now: float, settings: Settings) -> list[int]:
    """Seats away for ``seat_hold_s`` or longer (to be vacated)."""
    away = ((seat, state.seats[seat].away_since) for seat in (0, 1))
    return [seat for seat, since in away if since is not None and now - since >= settings.seat_hold_s]


def vacate(state: MatchState, seat: int, event: str, out: TickOutput) -> None:
    """``seat`` is free again (left, or not resumed in time): say ``event``; in a waiting match both
    players must be ready again."""
    state.seats[seat] = Seat()
    out.event(state, event, seat=seat)
    if state.phase is Phase.WAITING:
        for other in state.seats:
            other.ready = False
