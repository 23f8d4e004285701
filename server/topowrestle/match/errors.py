"""Typed errors with machine-readable codes, and the websocket close codes of ``shared/protocol.md``.

An ``ErrorCode`` travels to the client in an ``error`` message; ``violation`` says whether it counts
against the client's abuse budget (malformed or forbidden traffic) or is an ordinary game refusal
(e.g. a move that is no longer available, which a well-behaved client can hit by racing the server).
"""

from __future__ import annotations

from enum import IntEnum, StrEnum


class ErrorCode(StrEnum):
    # ---- protocol violations (count against the abuse budget)
    MALFORMED = "malformed"  # not a msgpack map with a string "type", trailing bytes, bad nesting
    NOT_BINARY = "not_binary"  # a text frame; the protocol is binary msgpack only
    TOO_LARGE = "too_large"  # larger than max_message_bytes
    RATE_LIMITED = "rate_limited"  # over the per-client token bucket; the message was dropped
    UNKNOWN_TYPE = "unknown_type"
    BAD_FIELD = "bad_field"  # missing, unknown, wrong type, non-finite or out-of-range field
    UNKNOWN_SEGMENT = "unknown_segment"
    UNKNOWN_MOVE = "unknown_move"
    READ_ONLY = "read_only"  # a spectator sent an intent
    NOT_JOINED = "not_joined"  # an intent before join/resume
    ALREADY_JOINED = "already_joined"  # join/resume on a connection that already has a seat
    ABUSE = "abuse"  # the abuse budget is spent; the connection is closed with 1008
    # ---- join and resume refusals (the connection is closed with the matching close code)
    BAD_PROTOCOL = "bad_protocol"  # unsupported protocol version
    MATCH_NOT_FOUND = "match_not_found"
    SEAT_TAKEN = "seat_taken"
    MATCH_FULL = "match_full"  # both seats taken (players) or max_spectators reached
    BAD_TOKEN = "bad_token"  # unknown, expired or forfeited seat token
    REPLACED = "replaced"  # the seat was resumed from another connection
    JOIN_TIMEOUT = "join_timeout"
    SERVER_FULL = "server_full"
    MATCH_CLOSED = "match_closed"  # the match was disposed (or the server is shutting down)
    TOO_SLOW = "too_slow"  # the client did not read its messages in time
    IDLE = "idle"  # a posture-editor connection sent nothing for editor_idle_s
    # ---- game refusals (not violations: a fair client can race into them)
    NOT_AVAILABLE = "not_available"  # the move is not offered to you now
    SWITCH_NOT_POSSIBLE = "switch_not_possible"  # the FSM has no switch from the current move here
    NOT_ATTACKER = "not_attacker"  # IK mode is for the attacker during an attack
    UNKNOWN_DRAG = "unknown_drag"  # drag_move / drag_end of a drag that was not started
    WRONG_PHASE = "wrong_phase"  # e.g. ready during a round, rematch before the match is over
    FSM_UNAVAILABLE = "fsm_unavailable"  # the server runs without a built FSM: no attacks possible

    @property
    def violation(self) -> bool:
        return self in _VIOLATIONS


_VIOLATIONS = frozenset({
    ErrorCode.MALFORMED, ErrorCode.NOT_BINARY, ErrorCode.TOO_LARGE, ErrorCode.RATE_LIMITED,
    ErrorCode.UNKNOWN_TYPE, ErrorCode.BAD_FIELD, ErrorCode.UNKNOWN_SEGMENT, ErrorCode.UNKNOWN_MOVE,
    ErrorCode.READ_ONLY, ErrorCode.NOT_JOINED, ErrorCode.ALREADY_JOINED,
})


class CloseCode(IntEnum):
    """Websocket close codes the server uses (RFC 6455 §7.4 and the private 4000–4999 range)."""

    NORMAL = 1000  # the client left
    POLICY = 1008  # persistent protocol violations (the abuse budget is spent)
    TOO_BIG = 1009  # a frame above max_frame_bytes (closed by the websocket layer itself)
    INTERNAL = 1011  # keepalive timeout (sent by the websocket layer)
    SERVICE_RESTART = 1012  # the server is shutting down (sent by the websocket layer to every connection)
    TRY_AGAIN = 1013  # max_connections reached
    JOIN_TIMEOUT = 4000
    BAD_HELLO = 4001  # the first message was not a valid join or resume
    MATCH_NOT_FOUND = 4004
    SEAT_UNAVAILABLE = 4009  # seat taken, match full, spectators full
    BAD_TOKEN = 4010
    REPLACED = 4011
    MATCH_CLOSED = 4012
    TOO_SLOW = 4013
    IDLE = 4014  # posture editor: nothing received for editor_idle_s


#: Close code for each refusal that ends a connection.
CLOSE_FOR = {
    ErrorCode.ABUSE: CloseCode.POLICY,
    ErrorCode.BAD_PROTOCOL: CloseCode.BAD_HELLO,
    ErrorCode.MATCH_NOT_FOUND: CloseCode.MATCH_NOT_FOUND,
    ErrorCode.SEAT_TAKEN: CloseCode.SEAT_UNAVAILABLE,
    ErrorCode.MATCH_FULL: CloseCode.SEAT_UNAVAILABLE,
    ErrorCode.BAD_TOKEN: CloseCode.BAD_TOKEN,
    ErrorCode.REPLACED: CloseCode.REPLACED,
    ErrorCode.JOIN_TIMEOUT: CloseCode.JOIN_TIMEOUT,
    ErrorCode.SERVER_FULL: CloseCode.TRY_AGAIN,
    ErrorCode.MATCH_CLOSED: CloseCode.MATCH_CLOSED,
    ErrorCode.TOO_SLOW: CloseCode.TOO_SLOW,
    ErrorCode.IDLE: CloseCode.IDLE,
}


class GameError(Exception):
    """Base of the server's typed errors: a code, a human-readable message."""

    def __init__(self, code: ErrorCode, message: str) -> None:
        super().__init__(message)
        self.code = code
        self.message = message

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.code.value!r}, {self.message!r})"


class ProtocolError(GameError):
    """An inbound message is malformed or not allowed (always ``code.violation``)."""


class JoinError(GameError):
    """join/resume refused; the connection is closed with ``CLOSE_FOR[code]``."""


class IntentError(GameError):
    """A valid intent the game cannot apply now (wrong phase, move not offered...)."""
