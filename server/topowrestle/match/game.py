"""One match's rules as a plain object: lifecycle hooks and ``tick(state, intents, now)``, no I/O.

``MatchLogic`` holds what all matches share (settings, skeleton, move catalogue, the FSM's ``Offers``)
and no per-match data; a ``MatchState`` (``topowrestle.match.state``) is one match. Hooks, in the
spirit of a Colyseus room / a Nakama match handler:

* ``create`` → a new state (phase ``waiting``);
* ``join`` → a seat and its token (or a spectator), or ``JoinError`` with a reason;
* ``drop`` → the connection was lost: the seat is held ``seat_hold_s`` and a running round pauses;
* ``reconnect`` → ``resume`` with the token: the seat is restored, the round goes on where it paused;
* ``leave`` → the player left on purpose: the seat is released (a running match is forfeited);
* ``dispose`` → the match is going away;
* ``tick`` → apply the queued intents, step both QPs (attacker, then defender), ask the FSM where the
  bodies are, apply the rules, and say what to send — returned, never sent from here.

The parts: seats and tokens in ``seats``, the phase machine in ``phases``, the scoring rules in
``rules`` (``AttackClock`` alone judges escape and lock), the wire payloads in ``views``; this module
applies intents, runs the simulation and asks the FSM and the rules.

Time: ``now`` is the caller's monotonic clock in seconds (seat holds are wall time); the game clock
``state.clock`` advances ``dt`` per tick and freezes while the match is paused, so countdowns, round
timers and lock timers lose nothing while a player reconnects.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from topowrestle.body import Skeleton
from topowrestle.control.duel import Duel
from topowrestle.control.moves import Move
from topowrestle.match import seats
from topowrestle.match.errors import ErrorCode, IntentError
from topowrestle.match.intents import DragEnd, DragMove, DragStart, IkMode, Intent, Pick, Ready, Rematch, Walk
from topowrestle.match.messages import Outgoing
from topowrestle.match.offers import Offers, relative_root
from topowrestle.match.phases import PhaseMachine, clear_attack
from topowrestle.match.rules import AttackClock, Verdict
from topowrestle.match.settings import Settings
from topowrestle.match.state import (
    IDLE_SIMULATED,
    IN_PLAY,
    NOTHING_OFFERED,
    RUNNING,
    Attack,
    MatchState,
    Phase,
    Seat,
    TickOutput,
)
from topowrestle.match.views import MatchViews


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
        self.phases = PhaseMachine(settings, self._new_duel)
        self.views = MatchViews(settings, skeleton, moves, offers)
        self._snapshot_every = settings.tick_hz / settings.snapshot_hz

    @property
    def catalogue(self) -> list[dict]:
        """The move catalogue as sent in welcome and ``GET /api/moves``."""
        return self.views.catalogue

    # ================================================================== lifecycle hooks
    def create(self, match_id: str, now: float) -> MatchState:
        """A new match waiting for its players (wrestlers at the start placement)."""
        return MatchState(match_id, now, self._new_duel(), last_connected=now)

    def join(self, state: MatchState, role: str, seat: int | None, name: str, now: float) -> JoinResult:
        """Seat a player (``seat`` 0/1 or None for the first free one) or add a spectator.

        Raises ``JoinError``: MATCH_CLOSED, SEAT_TAKEN (the asked-for seat), MATCH_FULL (no free
        seat / too many spectators).
        """
        out = TickOutput()
        seated, token = seats.seat_player(state, role, seat, name, self.settings, now, out)
        return JoinResult(seated, token, self.welcome(state, seated, token, now), out.messages)

    def find_seat(self, state: MatchState, token: str) -> int | None:
        """The seat ``token`` holds in this match, or None."""
        return seats.find_seat(state, token)

    def reconnect(self, state: MatchState, token: str, now: float) -> JoinResult:
        """Resume the seat ``token`` holds; the round continues where it paused. Raises BAD_TOKEN."""
        out = TickOutput()
        seat = seats.resume(state, token, now, out)
        # Both agreed while this one was away (a dropped link in the waiting room): start now it is back.
        if state.phase is Phase.WAITING:
            self._start_once_all(state, lambda s: s.ready, out)
        elif state.phase is Phase.OVER:
            self._start_once_all(state, lambda s: s.rematch, out)
        return JoinResult(seat, None, self.welcome(state, seat, None, now), out.messages)

    def drop(self, state: MatchState, seat: int | None, now: float) -> list[Outgoing]:
        """A connection was lost (seat None: a spectator). A player's seat is held for ``seat_hold_s``;
        its drags end and its walk stops; a running round pauses until it is back."""
        out = TickOutput()
        seats.drop(state, seat, now, self.settings, out)
        return out.messages

    def leave(self, state: MatchState, seat: int | None, now: float) -> list[Outgoing]:
        """The player left on purpose: the seat is released at once; a running match is forfeited."""
        if seat is None:
            return self.drop(state, None, now)
        out = TickOutput()
        seats.release_controls(state, seat)
        self._vacate(state, seat, "player_left", out)
        return out.messages

    def dispose(self, state: MatchState) -> list[Outgoing]:
        """The match is going away (idle, or the server shuts down)."""
        state.disposed = True
        out = TickOutput()
        out.event(state, "match_closed")
        return out.messages

    # ================================================================== the tick
    def tick(self, state: MatchState, intents: list[tuple[int, Intent]], now: float) -> TickOutput:
        """One fixed step: intents → attacker QP → defender QP → FSM → rules → snapshot (when due).
        Mutates ``state``; returns what to send and the tick's figures."""
        out = TickOutput()
        state.tick += 1
        if state.connections:
            state.last_connected = now
        for seat in seats.expired(state, now, self.settings):
            self._vacate(state, seat, "seat_forfeited", out)
        for seat, intent in intents:
            if not state.seats[seat].connected:
                continue  # queued before its connection was lost
            try:
                self._apply(state, seat, intent, out)
            except IntentError as refusal:
                out.error(seat, refusal, intent.kind)
        if not state.paused:
            state.clock += self.settings.dt
            self.phases.advance_timers(state, out)
            if self._should_simulate(state):
                self._simulate(state, out)
                self._judge(state, out)
            if state.phase in IN_PLAY and state.round_ends_at is not None and state.clock >= state.round_ends_at:
                self.phases.end_round(state, None, "timeout", out)
        if self._snapshot_due(state.tick):
            out.messages.extend(self.views.snapshots(state, now))
        return out

    def recover(self, state: MatchState) -> None:
        """After repeated tick failures: put both wrestlers back at their start placement (the score,
        round and phase stay; an attack under way ends)."""
        state.duel = self._new_duel()
        state.attack = None  # the old Duel's roles died with it
        for seat in (0, 1):
            seats.release_controls(state, seat)
        clear_attack(state)
        if state.phase is Phase.ATTACK:
            self.phases.transition(state, Phase.FREE)

    def _vacate(self, state: MatchState, seat: int, event: str, out: TickOutput) -> None:
        """``seat`` is free again (left, or not resumed in time): a running match is forfeited."""
        seats.vacate(state, seat, event, out)
        if state.phase in RUNNING:
            self.phases.forfeit(state, seat, out)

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
        if move not in state.offered[seat]:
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
        assert self.offers is not None  # _pick refuses every pick without an FSM
        T = self._T(state, seat)
        state.attack = Attack(seat, move, AttackClock(state.clock), self.offers.start(move, T), counter=counter)
        # The free phase's offers (or the last attack's counters) are gone: a pick of one later in this
        # tick (the other seat's, received after this one) is refused, not taken as a counter — the
        # first pick received wins (protocol.md §6, "Fair picking").
        state.offered = NOTHING_OFFERED
        state.shown.forget()
        self.phases.transition(state, Phase.ATTACK)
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
        s = state.seats[seat]
        if not s.ready:
            s.ready = True
            out.event(state, "ready", seat=seat)
        self._start_once_all(state, lambda s: s.ready, out)

    def _rematch(self, state: MatchState, seat: int, out: TickOutput) -> None:
        if state.phase is not Phase.OVER:
            raise IntentError(ErrorCode.WRONG_PHASE, "rematch is possible once the match is over")
        s = state.seats[seat]
        if not s.rematch:
            s.rematch = True
            out.event(state, "rematch_requested", seat=seat)
        self._start_once_all(state, lambda s: s.rematch, out)

    def _start_once_all(self, state: MatchState, agreed: Callable[[Seat], bool], out: TickOutput) -> None:
        """Start the match when both players are present and have ``agreed`` (ready, or rematch)."""
        if all(s.taken and s.connected and agreed(s) for s in state.seats):
            self.phases.start_match(state, out)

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
            duel.set_walk(seat, *walk, max_speed=self.settings.max_walk_speed, max_turn=self.settings.max_turn_rate)
        report = duel.tick()
        out.simulated = True
        out.solver_failures = (int(report.steps[0].failed), int(report.steps[1].failed))

    def _judge(self, state: MatchState, out: TickOutput) -> None:
        """Ask the FSM where the bodies are: what each seat is offered; during an attack, its progress,
        which ``AttackClock`` (the only judge) turns into a lock, an escape or neither."""
        if self.offers is None or state.phase not in IN_PLAY:
            clear_attack(state)
            return
        attack = state.attack
        if attack is None:
            if state.clock < state.cooldown_until:
                state.offered, state.node = NOTHING_OFFERED, None
                state.shown.forget()
            else:
                free = self.offers.free(self._T(state, 0), state.duel.q(0), state.duel.q(1))
                state.offered = (self._shown(state, 0, free.attacks[0]), self._shown(state, 1, free.attacks[1]))
                state.node = next((n for n, a in zip(free.nodes, free.attacks, strict=True) if a), None)
            self.phases.transition(state, Phase.ENGAGED if any(state.offered) else Phase.FREE)
            state.tangles = []
            return
        a, d = attack.attacker, attack.defender
        view = self.offers.attack(attack.move, self._T(state, a), state.duel.q(a), state.duel.q(d))
        state.node = view.node
        # Each tangle's formation is judged once the attacker has reached its placement (the Duel's
        # ``engaged``): walking in, limbs brush the defender and wind incidentally — a side headlock
        # launched 0.41 m off read 0.32 on its arm × arm tangle, which fell back as it walked on and
        # counted as an escape ("untangled") before the hold had begun.
        engaged = state.duel.wrestlers[a].engaged
        verdict = attack.clock.judge(view.progress, state.clock, self.settings, view.formation if engaged else ())
        if verdict is Verdict.LOCK:
            out.event(state, "lock", seat=a, move=attack.move)
            self.phases.end_round(state, a, "lock", out)
        elif verdict is not None:
            self.phases.escaped(state, str(verdict), out)
        else:
            attack.tangles = view.tangles or attack.tangles
            self._track(state, attack)
            offered: list[tuple[str, ...]] = [(), ()]
            counters = state.shown.update(d, view.counters, state.clock, None, self.settings.counter_min_s, 0.0)
            offered[a], offered[d] = view.switches, counters
            state.offered = (offered[0], offered[1])
            state.tangles = state.duel.tangle_coordinates()

    def _shown(self, state: MatchState, seat: int, located: tuple[str, ...]) -> tuple[str, ...]:
        """The free-phase attacks ``seat`` is shown: those the FSM locates now, and those shown lately
        while it stays near their placement (``OfferMemory``; protocol.md §6 "Fair picking")."""
        settings = self.settings
        where = relative_root(state.duel.q(seat), state.duel.q(1 - seat))
        return state.shown.update(seat, located, state.clock, where, settings.offer_min_s, settings.offer_hold_s,
                                  settings.offer_near_m, settings.offer_near_rad)

    def _track(self, state: MatchState, attack: Attack, reset_roles: bool = False) -> None:
        """Make the Duel's attacker track ``attack.tangles`` (the FSM's next targets for the move)."""
        duel = state.duel
        assert self.offers is not None  # an attack exists only with an FSM
        if reset_roles or duel.attacker != attack.attacker:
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

    def _snapshot_due(self, tick: int) -> bool:
        return math.floor(tick / self._snapshot_every + 1e-9) != math.floor((tick - 1) / self._snapshot_every + 1e-9)


    # ================================================================== views
    def snapshots(self, state: MatchState, now: float) -> list[Outgoing]:
        """This tick's snapshots (``MatchViews.snapshots``)."""
        return self.views.snapshots(state, now)

    def welcome(self, state: MatchState, seat: int | None, token: str | None, now: float) -> dict:
        """A connection's first message (``MatchViews.welcome``)."""
        return self.views.welcome(state, seat, token, now)

    def summary(self, state: MatchState, now: float) -> dict:
        """The match at a glance (``MatchViews.summary``)."""
        return self.views.summary(state, now)
