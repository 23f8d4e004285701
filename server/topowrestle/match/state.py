"""One match's domain state — phases, seats, the attack under way, the result — and one tick's output.

Domain values only: nothing here is a wire payload (``topowrestle.match.views`` builds those). A
``MatchState`` is mutated in place by ``MatchLogic`` and its helpers (``seats``, ``phases``); the
``TickOutput`` collects what a tick or a lifecycle hook wants sent.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import StrEnum

from topowrestle.control.duel import Duel
from topowrestle.control.tasks import Tangle
from topowrestle.match.errors import ErrorCode, IntentError
from topowrestle.match.messages import Outgoing, error_payload
from topowrestle.match.offers import OfferMemory
from topowrestle.match.rules import AttackClock, MatchEnd
from topowrestle.topology import TopologyCoordinates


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

#: Moves offered to seat 0 and to seat 1 this tick.
Offered = tuple[tuple[str, ...], tuple[str, ...]]
NOTHING_OFFERED: Offered = ((), ())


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


@dataclass(frozen=True)
class MatchResult:
    """How a match ended: the winner's seat (None: a draw or abandoned), why, the final score."""

    winner: int | None
    reason: MatchEnd
    score: tuple[int, int]


@dataclass
class MatchState:
    """Everything about one match. Mutated in place by ``MatchLogic``."""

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
    offered: Offered = NOTHING_OFFERED
    #: What each seat has been shown, for the offers' hysteresis (``OfferMemory``).
    shown: OfferMemory = field(default_factory=OfferMemory)
    node: str | None = None
    #: The attack's tracked tangles with their measured coordinates (for the snapshot).
    tangles: list[tuple[Tangle, TopologyCoordinates]] = field(default_factory=list)
    seats: list[Seat] = field(default_factory=lambda: [Seat(), Seat()])
    spectators: int = 0
    result: MatchResult | None = None
    last_connected: float = 0.0  # caller clock when someone was last connected (for disposal)
    disposed: bool = False

    @property
    def paused(self) -> bool:
        return self.phase in RUNNING and any(s.away_since is not None for s in self.seats)

    @property
    def connections(self) -> int:
        return self.spectators + sum(s.connected for s in self.seats)


@dataclass
class TickOutput:
    """What one tick (or hook) produced: messages to send and figures for the metrics."""

    messages: list[Outgoing] = field(default_factory=list)
    simulated: bool = False
    solver_failures: tuple[int, int] = (0, 0)  # (attacker step, defender step) failures this tick
    _refused: set[tuple[int, ErrorCode]] = field(default_factory=set, repr=False)  # (seat, code) this tick

    def event(self, state: MatchState, kind: str, **fields: object) -> None:
        self.messages.append(Outgoing("all", "reliable", {"type": "event", "kind": kind, "tick": state.tick,
                                                          **fields}))

    def error(self, seat: int, refusal: IntentError, ref: str) -> None:
        if (seat, refusal.code) in self._refused:
            return  # one error per seat and code per tick: a flood of refusals cannot flood the reply queue
        self._refused.add((seat, refusal.code))
        self.messages.append(Outgoing(seat, "reliable", error_payload(refusal.code, refusal.message, ref)))
