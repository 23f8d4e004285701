"""What a seated player may ask for, already validated by the network layer (types, ranges, ids).

An intent carries no seat: the seat is the one the sender's connection holds (from its token), so a
client can never act for the other wrestler. The match checks what depends on the game (is that move
offered now, is that drag started) when it applies the intent at the start of a tick.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar


@dataclass(frozen=True, slots=True)
class DragStart:
    """Grab the point at ``fraction`` (0 start … 1 end) along ``segment`` and pull it to ``target``."""

    kind: ClassVar[str] = "drag_start"  # its message type in the protocol
    drag: int  # 0 … max_drags − 1, the client's name for this drag (one per pointer)
    segment: int  # index into shared/skeleton.json "segments"
    fraction: float
    target: tuple[float, float, float]  # world metres, z up


@dataclass(frozen=True, slots=True)
class DragMove:
    kind: ClassVar[str] = "drag_move"  # its message type in the protocol
    drag: int
    target: tuple[float, float, float]


@dataclass(frozen=True, slots=True)
class DragEnd:
    kind: ClassVar[str] = "drag_end"  # its message type in the protocol
    drag: int


@dataclass(frozen=True, slots=True)
class Walk:
    """Walk/turn in the wrestler's own frame: m/s forward and to the left, rad/s counter-clockwise."""

    kind: ClassVar[str] = "walk"  # its message type in the protocol
    forward: float
    left: float
    turn: float


@dataclass(frozen=True, slots=True)
class Pick:
    """Launch ``move`` (attack, counter, or switch of the current attack)."""

    kind: ClassVar[str] = "pick"  # its message type in the protocol
    move: str


@dataclass(frozen=True, slots=True)
class IkMode:
    kind: ClassVar[str] = "ik"  # its message type in the protocol
    on: bool


@dataclass(frozen=True, slots=True)
class Ready:
    kind: ClassVar[str] = "ready"  # its message type in the protocol


@dataclass(frozen=True, slots=True)
class Rematch:
    kind: ClassVar[str] = "rematch"  # its message type in the protocol


Intent = DragStart | DragMove | DragEnd | Walk | Pick | IkMode | Ready | Rematch


def coalesce_key(intent: Intent) -> tuple | None:
    """Intents with the same key within one tick supersede each other (only the last one matters):
    every drag_move of one drag, every walk. None: keep every one, in order."""
    if isinstance(intent, DragMove):
        return ("drag_move", intent.drag)
    if isinstance(intent, Walk):
        return ("walk",)
    return None
