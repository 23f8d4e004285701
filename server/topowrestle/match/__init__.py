"""Matches: the rules of one match, its fixed-step loop and the registry of all of them.

Plain asyncio on top of the numerical core: no sockets, no msgpack — the network layer feeds intents
in and takes ``Outgoing`` messages out. ``MatchLogic`` can be driven headless (tests, bots, benchmarks).

* ``game`` — ``MatchLogic``: lifecycle hooks, intents, the tick (simulation, the FSM, the rules);
* ``state`` — ``MatchState`` and its parts (phases, seats, the attack, the result), ``TickOutput``;
* ``seats`` — tokens, join, resume, drop, vacate; ``phases`` — the phase machine (one ``transition``,
  one ``clear_attack``); ``rules`` — lock, escape, match result (``AttackClock``, the only judge);
* ``views`` — every wire payload (welcome, snapshot, summary) and ``PROTOCOL_VERSION``;
* ``offers`` — the one place the match asks the FSM; ``settings`` — every limit and rule;
* ``runner`` — one match's loop on a ``clock`` (monotonic, or virtual in tests); ``manager`` — the
  registry; ``headless`` — a match without a loop; ``intents``, ``messages``, ``errors``, ``inbox``,
  ``metrics``, ``stats``, ``cli``.
"""

from topowrestle.match.errors import CloseCode, ErrorCode, GameError, IntentError, JoinError, ProtocolError
from topowrestle.match.game import MatchLogic
from topowrestle.match.manager import MatchManager, build_logic
from topowrestle.match.settings import Settings, SettingsError
from topowrestle.match.state import MatchResult, MatchState, Phase
from topowrestle.match.views import PROTOCOL_VERSION

__all__ = [
    "PROTOCOL_VERSION",
    "CloseCode",
    "ErrorCode",
    "GameError",
    "IntentError",
    "JoinError",
    "MatchLogic",
    "MatchManager",
    "MatchResult",
    "MatchState",
    "Phase",
    "ProtocolError",
    "Settings",
    "SettingsError",
    "build_logic",
]
