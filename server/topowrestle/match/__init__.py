"""Matches: the rules (``game``), the fixed-step loop (``runner``), the registry (``manager``).

Plain asyncio on top of the numerical core: no sockets, no msgpack — the network layer feeds intents
in and takes ``Outgoing`` messages out. ``MatchLogic`` can be driven headless (tests, bots, benchmarks).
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
