"""One match's rules as a plain object: lifecycle hooks and ``tick(state, intents, now)``, no I/O.

``MatchLogic`` holds what all matches share (settings, skeleton, move catalogue, the FSM) and no
per-match data; a ``MatchState`` is one match. Hooks, in the spirit of a Colyseus room / a Nakama
match handler:

* ``create`` → a new state (phase ``waiting``);
* ``join`` → a seat and its token (or a spectator), or ``JoinError`` with a reason;
* ``drop`` → the connection was lost: the seat is held ``seat_hold_s`` and a running round pauses;
* ``reconnect`` → ``resume`` with the token: the seat is restored, the round goes on where it paused;
* ``leave`` → the player left on purpose: the seat is released (a running match is forfeited);
* ``dispose`` → the match is going away;
* ``tick`` → apply the queued intents, step both QPs (attacker, then defender), ask the FSM where the
  bodies are, apply the rules, and say what to send — returned, never sent from here.

Time: ``now`` is the caller's monotonic clock in seconds (seat holds are wall time); the game clock
``state.clock`` advances ``dt`` per tick and freezes while the match is paused, so countdowns, round
timers and lock timers lose nothing while a player reconnects.
"""

from __future__ import annotations

import hashlib
import math
import secrets
from dataclasses import dataclass, field
from enum import StrEnum

import numpy as np

from topowrestle import __version__
from topowrestle.body import Skeleton
from topowrestle.control.duel import Duel
from topowrestle.control.moves import Move
from topowrestle.control.tasks import Tangle
from topowrestle.match.errors import ErrorCode, IntentError, JoinError
from topowrestle.match.intents import DragEnd, DragMove, DragStart, IkMode, Intent, Pick, Ready, Rematch, Walk
from topowrestle.match.messages import Outgoing, error_payload, pose_payload, tangle_entry
from topowrestle.match.offers import Offers
from topowrestle.match.rules import AttackClock, MatchEnd, Verdict, match_result
from topowrestle.match.settings import Settings

PROTOCOL_VERSION = 1

#: Token entropy: 24 random bytes = 192 bits, URL-safe base64 (32 characters).
TOKEN_BYTES = 24


class Phase(StrEnum):
    WAITING = "waiting"  # seats not both filled and ready
    COUNTDOWN = "countdown"  # wrestlers at their start placement, frozen
    FREE = "free"  # walking, dragging; no attack offered
    ENGAGED = "engaged"  # close enough: the FSM offers attacks to at least one seat
    ATTACK = "attack"  # an attack is under way
    ROUND_OVER = "round_over"  # intermission before the next countdown
    OVER = "over"  # the match has a result; rematch possible


#: Phases of a running match: a seat away pauses them.
RUNNING = frozenset({Phase.COUNTDOWN, Phase.FREE, Phase.ENGAGED, Phase.ATTACK, Phase.ROUND_OVER})
#: Phases in which the round clock runs and the round can time out.
IN_PLAY = frozenset({Phase.FREE, Phase.ENGAGED, Phase.ATTACK})
#: Phases whose bodies are stepped only while some player is connected (nothing to score, CPU saved).
IDLE_SIMULATED = frozenset({Phase.WAITING, Phase.OVER})


def token_hash(token: str) -> bytes:
    """Seat tokens are kept only as SHA-256 digests: a leaked state/status never leaks a credential."""
    return hashlib.sha256(token.encode()).digest()


@dataclass
class Seat:
    """One of the two player seats."""

    token_hash: bytes | None = None  # None: free
    name: str = ""
    connected: bool = False
    away_since: float | None = None  # caller clock (s) when the connection was lost; the hold runs from here
    ready: bool = False
    rematch: bool = False
    drags: dict[int, tuple[int, float]] = field(default_factory=dict)  # drag id → (segment, fraction)
    walk: tuple[float, float, float] = (0.0, 0.0, 0.0)

    @property
    def taken(self) -> bool:
        return self.token_hash is not None


@dataclass
class Attack:
    """The attack under way: who, which move, what is tracked and how it is going."""

    attacker: int
    move: str
    clock: AttackClock
    tangles: tuple[Tangle, ...]
    counter: bool = False
    ik: bool = False

    @property
    def defender(self) -> int:
        return 1 - self.attacker


@dataclass
class MatchState:
    """Everything about one match. Mutated in place by ``MatchLogic`` (and returned by ``tick``)."""

    id: str
    created_at: float
    duel: Duel
    phase: Phase = Phase.WAITING
    tick: int = 0  # loop ticks, including paused ones (the snapshot sequence number)
    clock: float = 0.0  # game seconds: advances only in simulated, unpaused ticks
    round: int = 0  # 1-based once the match started
    score: list[int] = field(default_factory=lambda: [0, 0])
    escapes: list[int] = field(default_factory=lambda: [0, 0])  # escapes made by each seat (as defender)
    phase_until: float | None = None  # game clock: end of the countdown / intermission
    round_ends_at: float | None = None
    cooldown_until: float = 0.0
    attack: Attack | None = None
    offers: tuple[tuple[str, ...], tuple[str, ...]] = ((), ())
    node: str | None = None
    tangles: list[dict] = field(default_factory=list)  # active tangles for the snapshot
    seats: list[Seat] = field(default_factory=lambda: [Seat(), Seat()])
    spectators: int = 0
    result: dict | None = None
    last_connected: float = 0.0  # caller clock when someone was last connected (for disposal)
    disposed: bool = False
    duel_escaped: bool = False  # the Duel reported "escaped" this tick

    @property
    def paused(self) -> bool:
        return self.phase in RUNNING and any(s.away_since is not None for s in self.seats)

    @property
    def connections(self) -> int:
        return self.spectators + sum(s.connected for s in self.seats)


@dataclass
class TickOutput:
    """What one tick produced: messages to send and figures for the metrics."""

    messages: list[Outgoing] = field(default_factory=list)
    simulated: bool = False
    solver_failures: tuple[int, int] = (0, 0)  # (attacker step, defender step) failures this tick
    _refused: set[tuple[int, ErrorCode]] = field(default_factory=set, repr=False)  # (seat, code) this tick

    def event(self, state: MatchState, kind: str, **fields) -> None:
        self.messages.append(Outgoing("all", "reliable", {"type": "event", "kind": kind, "tick": state.tick,
                                                          **fields}))

    def error(self, seat: int, refusal: IntentError, ref: str) -> None:
        if (seat, refusal.code) in self._refused:
            return  # one error per seat and code per tick: a flood of refusals cannot flood the reply queue
        self._refused.add((seat, refusal.code))
        self.messages.append(Outgoing(seat, "reliable", error_payload(refusal.code, refusal.message, ref)))


@dataclass(frozen=True)
class JoinResult:
    seat: int | None  # None: spectator
    token: str | None  # players only; the only time the token is ever sent
    welcome: dict
    messages: list[Outgoing]


class MatchLogic:
    """The rules of every match of a server (shared: holds no per-match data)."""

    def __init__(self, settings: Settings, skeleton: Skeleton, moves: dict[str, Move], offers: Offers | None) -> None:
        self.settings = settings
        self.skeleton = skeleton
        self.moves = moves
        self.offers = offers
        self._snapshot_every = settings.tick_hz / settings.snapshot_hz
        #: The move catalogue as sent in welcome and ``GET /api/moves``.
        self.catalogue = [self._catalogue_entry(m) for m in moves.values()]
        self._static_welcome = {
            "protocol": PROTOCOL_VERSION,
            "server_version": __version__,
            "tick_hz": settings.tick_hz,
            "snapshot_hz": settings.snapshot_hz,
            "skeleton": skeleton.spec,
            "moves": self.catalogue,
            "fsm": offers is not None,
            "rules": {k: getattr(settings, k) for k in (
                "countdown_s", "round_s", "intermission_s", "points_to_win", "max_rounds", "lock_progress",
                "lock_hold_s", "escape_progress", "attack_stall_s", "escape_cooldown_s", "seat_hold_s")},
            "limits": {k: getattr(settings, k) for k in (
                "max_message_bytes", "rate_per_s", "rate_burst", "max_drags", "max_walk_speed", "max_turn_rate",
                "arena_half_extent_m", "arena_floor_m", "arena_ceiling_m", "max_name_chars")},
        }

    def _catalogue_entry(self, move: Move) -> dict:
        return {"name": move.name, "display_name": move.display_name, "description": move.description,
                "relation": move.start.relation, "distance": move.start.distance,
                "counter": self.offers is not None and self.offers.is_counter(move.name),
                "tangles": [[t.attacker_chain, t.defender_chain] for t in move.tangles]}

    # ================================================================== lifecycle hooks
    def create(self, match_id: str, now: float) -> MatchState:
        """A new match waiting for its players (wrestlers at the start placement)."""
        return MatchState(match_id, now, self._new_duel(), last_connected=now)

    def join(self, state: MatchState, role: str, seat: int | None, name: str, now: float) -> JoinResult:
        """Seat a player (``seat`` 0/1 or None for the first free one) or add a spectator.

        Raises ``JoinError``: MATCH_CLOSED, SEAT_TAKEN (the asked-for seat), MATCH_FULL (no free
        seat / too many spectators).
        """
        if state.disposed:
            raise JoinError(ErrorCode.MATCH_CLOSED, "this match is closed")
        out = TickOutput()
        if role == "spectator":
            if state.spectators >= self.settings.max_spectators:
                raise JoinError(ErrorCode.MATCH_FULL, f"this match already has {state.spectators} spectators")
            state.spectators += 1
            state.last_connected = now
            return JoinResult(None, None, self.welcome(state, None, None, now), [])
        if seat is not None and state.seats[seat].taken:
            raise JoinError(ErrorCode.SEAT_TAKEN, f"seat {seat} is taken")
        free = [s for s in (0, 1) if not state.seats[s].taken]
        if not free:
            raise JoinError(ErrorCode.MATCH_FULL, "both seats are taken; join as a spectator")
        seat = free[0] if seat is None else seat
        token = secrets.token_urlsafe(TOKEN_BYTES)
        s = state.seats[seat]
        s.token_hash, s.name, s.connected, s.away_since = token_hash(token), name or f"player {seat + 1}", True, None
        state.last_connected = now
        out.event(state, "player_joined", seat=seat, name=s.name)
        return JoinResult(seat, token, self.welcome(state, seat, token, now), out.messages)

    def find_seat(self, state: MatchState, token: str) -> int | None:
        """The seat ``token`` holds in this match, or None."""
        digest = token_hash(token)
        for seat in (0, 1):
            held = state.seats[seat].token_hash
            if held is not None and secrets.compare_digest(held, digest):
                return seat
        return None

    def reconnect(self, state: MatchState, token: str, now: float) -> JoinResult:
        """Resume the seat ``token`` holds; the round continues where it paused. Raises BAD_TOKEN."""
        seat = self.find_seat(state, token) if not state.disposed else None
        if seat is None:
            raise JoinError(ErrorCode.BAD_TOKEN, "this seat token is unknown, expired or forfeited")
        s = state.seats[seat]
        s.connected, s.away_since = True, None
        state.last_connected = now
        out = TickOutput()
        # Also when the seat was still connected (resumed over an open connection, which is closed as
        # replaced): every resume is announced, so the others know the seat changed hands.
        out.event(state, "player_back", seat=seat)
        return JoinResult(seat, None, self.welcome(state, seat, None, now), out.messages)

    def drop(self, state: MatchState, seat: int | None, now: float) -> list[Outgoing]:
        """A connection was lost (seat None: a spectator). A player's seat is held for ``seat_hold_s``;
        its drags end and its walk stops; a running round pauses until it is back."""
        out = TickOutput()
        if seat is None:
            state.spectators = max(0, state.spectators - 1)
            return []
        s = state.seats[seat]
        if not s.connected:
            return []
        s.connected, s.away_since = False, now
        self._release_controls(state, seat)
        out.event(state, "player_away", seat=seat, hold_s=self.settings.seat_hold_s)
        return out.messages

    def leave(self, state: MatchState, seat: int | None, now: float) -> list[Outgoing]:
        """The player left on purpose: the seat is released at once; a running match is forfeited."""
        if seat is None:
            return self.drop(state, None, now)
        out = TickOutput()
        self._release_controls(state, seat)
        self._vacate(state, seat, "player_left", out)
        return out.messages

    def dispose(self, state: MatchState) -> list[Outgoing]:
        """The match is going away (idle, or the server shuts down)."""
        state.disposed = True
        out = TickOutput()
        out.event(state, "match_closed")
        return out.messages

    # ================================================================== the tick
    def tick(self, state: MatchState, intents: list[tuple[int, Intent]], now: float) -> tuple[MatchState, TickOutput]:
        """One fixed step: intents → attacker QP → defender QP → FSM → rules → snapshot (when due)."""
        out = TickOutput()
        state.tick += 1
        if state.connections:
            state.last_connected = now
        self._expire_seats(state, now, out)
        for seat, intent in intents:
            if not state.seats[seat].connected:
                continue  # queued before its connection was lost
            try:
                self._apply(state, seat, intent, out)
            except IntentError as refusal:
                out.error(seat, refusal, intent.kind)
        if not state.paused:
            state.clock += self.settings.dt
            self._advance_timers(state, out)
            if self._should_simulate(state):
                self._simulate(state, out)
                self._judge(state, out)
            if state.phase in IN_PLAY and state.round_ends_at is not None and state.clock >= state.round_ends_at:
                self._end_round(state, None, "timeout", out)
        if self._snapshot_due(state.tick):
            out.messages.extend(self.snapshots(state, now))
        return state, out

    def recover(self, state: MatchState) -> None:
        """After repeated tick failures: put both wrestlers back at their start placement (the score,
        round and phase stay; an attack under way ends)."""
        state.duel = self._new_duel()
        for seat in (0, 1):
            self._release_controls(state, seat)
        state.attack, state.offers, state.node, state.tangles = None, ((), ()), None, []
        if state.phase is Phase.ATTACK:
            state.phase = Phase.FREE

    # ------------------------------------------------------------------ intents
    def _apply(self, state: MatchState, seat: int, intent: Intent, out: TickOutput) -> None:
        s = state.seats[seat]
        duel = state.duel
        if isinstance(intent, DragStart):
            s.drags[intent.drag] = (intent.segment, intent.fraction)
            duel.set_drag(seat, intent.drag, intent.segment, intent.fraction, np.array(intent.target))
        elif isinstance(intent, DragMove):
            if intent.drag not in s.drags:
                raise IntentError(ErrorCode.UNKNOWN_DRAG, f"drag {intent.drag} was not started (or has ended)")
            segment, fraction = s.drags[intent.drag]
            duel.set_drag(seat, intent.drag, segment, fraction, np.array(intent.target))
        elif isinstance(intent, DragEnd):
            if s.drags.pop(intent.drag, None) is None:
                raise IntentError(ErrorCode.UNKNOWN_DRAG, f"drag {intent.drag} was not started (or has ended)")
            duel.end_drag(seat, intent.drag)
        elif isinstance(intent, Walk):
            s.walk = (intent.forward, intent.left, intent.turn)
        elif isinstance(intent, Pick):
            self._pick(state, seat, intent.move, out)
        elif isinstance(intent, IkMode):
            self._ik(state, seat, intent.on, out)
        elif isinstance(intent, Ready):
            self._ready(state, seat, out)
        elif isinstance(intent, Rematch):
            self._rematch(state, seat, out)

    def _pick(self, state: MatchState, seat: int, move: str, out: TickOutput) -> None:
        if self.offers is None:
            raise IntentError(ErrorCode.FSM_UNAVAILABLE, "this server runs without a built FSM: no attacks")
        if state.paused or state.phase not in (Phase.FREE, Phase.ENGAGED, Phase.ATTACK):
            raise IntentError(ErrorCode.WRONG_PHASE, f"moves can be picked in the free/engaged/attack phases, "
                                                       f"not now ({'paused' if state.paused else state.phase})")
        if move not in state.offers[seat]:
            raise IntentError(ErrorCode.NOT_AVAILABLE, f"{move} is not offered to you now")
        attack = state.attack
        if attack is not None and seat == attack.attacker:
            # §4.4: switching keeps what is already tangled — the FSM says whether the current state lies
            # on the new move's way; the new move's progress then starts from there, not from zero.
            if self.offers.switch(attack.move, move, self._T(state, seat)) is None:
                raise IntentError(ErrorCode.SWITCH_NOT_POSSIBLE, f"cannot switch from {attack.move} to {move} here")
            out.event(state, "move_switched", seat=seat, previous=attack.move, move=move)
            attack.move, attack.clock = move, AttackClock(state.clock)
            attack.tangles = self.offers.start(move, self._T(state, seat))
            self._track(state, attack, reset_roles=True)
            return
        counter = attack is not None  # the defender launching one of its counters becomes the attacker
        self._start_attack(state, seat, move, counter, out)

    def _start_attack(self, state: MatchState, seat: int, move: str, counter: bool, out: TickOutput) -> None:
        T = self._T(state, seat)
        state.attack = Attack(seat, move, AttackClock(state.clock), self.offers.start(move, T), counter=counter)
        state.phase = Phase.ATTACK
        self._track(state, state.attack, reset_roles=True)
        out.event(state, "move_started", seat=seat, move=move, counter=counter)

    def _ik(self, state: MatchState, seat: int, on: bool, out: TickOutput) -> None:
        attack = state.attack
        if attack is None or attack.attacker != seat or state.paused:
            raise IntentError(ErrorCode.NOT_ATTACKER, "IK mode is for the attacker during an attack")
        if attack.ik != on:
            attack.ik = on
            state.duel.set_ik_mode(on)
            out.event(state, "ik_mode", seat=seat, on=on)

    def _ready(self, state: MatchState, seat: int, out: TickOutput) -> None:
        if state.phase is not Phase.WAITING:
            raise IntentError(ErrorCode.WRONG_PHASE, "ready is for the waiting phase (use rematch after a match)")
        self._agree(state, seat, "ready", "ready", out)

    def _rematch(self, state: MatchState, seat: int, out: TickOutput) -> None:
        if state.phase is not Phase.OVER:
            raise IntentError(ErrorCode.WRONG_PHASE, "rematch is possible once the match is over")
        self._agree(state, seat, "rematch", "rematch_requested", out)

    def _agree(self, state: MatchState, seat: int, flag: str, event: str, out: TickOutput) -> None:
        """Set the seat's ``flag`` (announcing ``event`` once); start the match when both present
        players have set it."""
        if not getattr(state.seats[seat], flag):
            setattr(state.seats[seat], flag, True)
            out.event(state, event, seat=seat)
        if all(s.taken and s.connected and getattr(s, flag) for s in state.seats):
            self._start_match(state, out)

    # ------------------------------------------------------------------ phases
    def _start_match(self, state: MatchState, out: TickOutput) -> None:
        state.score, state.escapes, state.round, state.result = [0, 0], [0, 0], 0, None
        for s in state.seats:
            s.ready = s.rematch = False
        out.event(state, "match_started")
        self._start_round(state, out)

    def _start_round(self, state: MatchState, out: TickOutput) -> None:
        state.round += 1
        state.duel = self._new_duel()
        for seat in (0, 1):
            state.seats[seat].drags.clear()
        state.attack, state.offers, state.node, state.tangles = None, ((), ()), None, []
        state.phase, state.round_ends_at = Phase.COUNTDOWN, None
        state.phase_until = state.clock + self.settings.countdown_s
        state.cooldown_until = 0.0
        out.event(state, "countdown", round=state.round, seconds=self.settings.countdown_s)

    def _advance_timers(self, state: MatchState, out: TickOutput) -> None:
        if state.phase_until is None or state.clock < state.phase_until - 1e-9:
            return
        if state.phase is Phase.COUNTDOWN:
            state.phase, state.phase_until = Phase.FREE, None
            state.round_ends_at = state.clock + self.settings.round_s
            out.event(state, "round_started", round=state.round)
        elif state.phase is Phase.ROUND_OVER:
            self._start_round(state, out)

    def _end_round(self, state: MatchState, winner: int | None, reason: str, out: TickOutput) -> None:
        self._end_attack(state)
        if winner is not None:
            state.score[winner] += 1
        out.event(state, "round_over", round=state.round, winner=winner, reason=reason, score=list(state.score))
        decided = match_result((state.score[0], state.score[1]), state.round, self.settings)
        if decided is not None:
            self._end_match(state, decided[0], decided[1], out)
        else:
            state.phase, state.phase_until = Phase.ROUND_OVER, state.clock + self.settings.intermission_s
            state.round_ends_at = None

    def _end_match(self, state: MatchState, winner: int | None, reason: MatchEnd, out: TickOutput) -> None:
        self._end_attack(state)
        state.phase, state.phase_until, state.round_ends_at = Phase.OVER, None, None
        state.result = {"winner": winner, "reason": str(reason), "score": list(state.score)}
        for s in state.seats:
            s.rematch = False
        out.event(state, "match_over", **state.result)

    def _forfeit(self, state: MatchState, seat: int, out: TickOutput) -> None:
        other = 1 - seat
        if state.seats[other].taken and (state.seats[other].connected or state.seats[other].away_since is not None):
            self._end_match(state, other, MatchEnd.FORFEIT, out)
        else:
            self._end_match(state, None, MatchEnd.ABANDONED, out)

    def _expire_seats(self, state: MatchState, now: float, out: TickOutput) -> None:
        for seat in (0, 1):
            s = state.seats[seat]
            if s.away_since is None or now - s.away_since < self.settings.seat_hold_s:
                continue
            self._vacate(state, seat, "seat_forfeited", out)

    def _vacate(self, state: MatchState, seat: int, event: str, out: TickOutput) -> None:
        """``seat`` is free again (left, or not resumed in time): say ``event``; a running match is
        forfeited, a waiting one needs both players ready again."""
        state.seats[seat] = Seat()
        out.event(state, event, seat=seat)
        if state.phase in RUNNING:
            self._forfeit(state, seat, out)
        elif state.phase is Phase.WAITING:
            for other in state.seats:
                other.ready = False

    # ------------------------------------------------------------------ simulation and judging
    def _should_simulate(self, state: MatchState) -> bool:
        if state.phase is Phase.COUNTDOWN:
            return False
        if state.phase in IDLE_SIMULATED:
            return any(s.connected for s in state.seats)
        return True

    def _simulate(self, state: MatchState, out: TickOutput) -> None:
        duel = state.duel
        frozen_walk = state.phase is Phase.ATTACK  # the defender escapes by dragging, not by walking away
        for seat in (0, 1):
            walk = (0.0, 0.0, 0.0) if frozen_walk else self._inside_arena(duel.q(seat), state.seats[seat].walk)
            duel.set_walk(seat, *walk)
        report = duel.tick()
        out.simulated = True
        out.solver_failures = (int(report.steps[0].failed), int(report.steps[1].failed))
        state.duel_escaped = "escaped" in report.events  # read by _judge this tick

    def _judge(self, state: MatchState, out: TickOutput) -> None:
        if self.offers is None or state.phase not in IN_PLAY:
            state.offers, state.node, state.tangles = ((), ()), None, []
            return
        attack = state.attack
        if attack is None:
            if state.clock < state.cooldown_until:
                state.offers, state.node = ((), ()), None
            else:
                view = self.offers.free(self._T(state, 0), state.duel.q(0), state.duel.q(1))
                state.offers = view.attacks
                state.node = next((n for n, a in zip(view.nodes, view.attacks, strict=True) if a), None)
            state.phase = Phase.ENGAGED if any(state.offers) else Phase.FREE
            state.tangles = []
            return
        a, d = attack.attacker, attack.defender
        view = self.offers.attack(attack.move, self._T(state, a), state.duel.q(a), state.duel.q(d))
        state.node = view.node
        verdict = attack.clock.judge(view.progress, state.clock, self.settings,
                                     duel_escaped=state.duel_escaped)
        if verdict is Verdict.LOCK:
            out.event(state, "lock", seat=a, move=attack.move)
            self._end_round(state, a, "lock", out)
        elif verdict is not None:
            state.escapes[d] += 1
            out.event(state, "escape", seat=d, move=attack.move, reason=str(verdict))
            self._end_attack(state)
            state.cooldown_until = state.clock + self.settings.escape_cooldown_s
            state.phase = Phase.FREE
        else:
            attack.tangles = view.tangles or attack.tangles
            self._track(state, attack)
            offers = [(), ()]
            offers[a], offers[d] = view.switches, view.counters
            state.offers = (offers[0], offers[1])
            state.tangles = [tangle_entry(t, m) for t, m in state.duel.tangle_coordinates()]

    def _end_attack(self, state: MatchState) -> None:
        if state.attack is not None:
            state.duel.set_roles(state.attack.attacker, None)
        state.attack, state.offers, state.node, state.tangles = None, ((), ()), None, []

    def _track(self, state: MatchState, attack: Attack, reset_roles: bool = False) -> None:
        """Make the Duel's attacker track ``attack.tangles`` (the FSM's next targets for the move)."""
        duel = state.duel
        if reset_roles or duel.move is None or duel.attacker != attack.attacker:
            duel.set_roles(attack.attacker, self.offers.move(attack.move))  # resets IK mode
            attack.ik = False
        if duel.tracked != attack.tangles:
            duel.track(attack.tangles)

    # ------------------------------------------------------------------ helpers
    def _new_duel(self) -> Duel:
        half = self.settings.start_distance_m / 2
        return Duel(self.skeleton, self.skeleton.placed(-half, 0.0, 0.0), self.skeleton.placed(half, 0.0, math.pi),
                    dt=self.settings.dt, solver=self.settings.solver)

    def _inside_arena(self, q: np.ndarray, walk: tuple[float, float, float]) -> tuple[float, float, float]:
        """``walk`` without its stepping part when it would take the root out of the arena (turning stays)."""
        forward, left, turn = walk
        c, s = math.cos(q[3]), math.sin(q[3])
        x = q[0] + (c * forward - s * left) * self.settings.dt
        y = q[1] + (s * forward + c * left) * self.settings.dt
        limit = self.settings.arena_half_extent_m
        return walk if abs(x) <= limit and abs(y) <= limit else (0.0, 0.0, turn)

    @staticmethod
    def _T(state: MatchState, attacker: int) -> np.ndarray:
        """The writhe matrix with ``attacker``'s segments as rows."""
        duel = state.duel
        return duel.pair.T if duel.attacker == attacker else duel.pair.T.T

    def _release_controls(self, state: MatchState, seat: int) -> None:
        s = state.seats[seat]
        for drag in list(s.drags):
            state.duel.end_drag(seat, drag)
        s.drags.clear()
        s.walk = (0.0, 0.0, 0.0)

    def _snapshot_due(self, tick: int) -> bool:
        return math.floor(tick / self._snapshot_every + 1e-9) != math.floor((tick - 1) / self._snapshot_every + 1e-9)

    # ================================================================== views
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
            "tangles": state.tangles,
            "drags": [[seat, drag, segment] for seat in (0, 1)
                      for drag, (segment, _) in state.seats[seat].drags.items()],
            "players": [self._player_view(s, now) for s in state.seats],
            "segments": segments,
            "q": q,
        }
        return [Outgoing(0, "snapshot", {**common, "moves": list(state.offers[0])}),
                Outgoing(1, "snapshot", {**common, "moves": list(state.offers[1])}),
                Outgoing("spectators", "snapshot", {**common, "moves": []})]

    def _player_view(self, s: Seat, now: float) -> dict:
        hold = None if s.away_since is None else max(0.0, round(self.settings.seat_hold_s - (now - s.away_since), 2))
        return {"taken": s.taken, "connected": s.connected, "name": s.name, "ready": s.ready, "rematch": s.rematch,
                "forfeit_in": hold}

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
            "players": [self._player_view(s, now) for s in state.seats],
            "spectators": state.spectators,
            "result": state.result,
            "open": state.phase in (Phase.WAITING, Phase.OVER) and not all(s.taken for s in state.seats),
            "tick": state.tick,
        }
