"""The wire protocol (``shared/protocol.md``): binary msgpack frames, validated field by field.

Every client message is a msgpack map with a string ``type`` and exactly the fields its type
declares — an unknown field is an error (a ``seat`` field, say, is never silently ignored: the seat
comes from the connection's token only). Numbers must be finite and within range; segment ids and
move names must exist. ``Protocol.decode`` turns bytes into a typed message or raises
``ProtocolError`` with the code to send back; it never raises anything else.
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable
from dataclasses import dataclass

import msgpack

from topowrestle.match.errors import ErrorCode, ProtocolError
from topowrestle.match.intents import DragEnd, DragMove, DragStart, IkMode, Pick, Ready, Rematch, Walk
from topowrestle.match.settings import Settings
from topowrestle.match.views import PROTOCOL_VERSION

MATCH_ID_PATTERN = re.compile(r"^[A-Za-z0-9_-]{1,32}$")
TOKEN_PATTERN = re.compile(r"^[A-Za-z0-9_-]{16,64}$")
#: Display names: printable — no control (Unicode Cc), format (Cf: bidi overrides such as U+202E, zero-width
#: characters) or line/paragraph separator (Zl, Zp) characters; every such code point of Unicode 14.
NAME_PATTERN = re.compile(r"^[^\x00-\x1f\x7f-\x9f\xad\u0600-\u0605\u061c\u06dd\u070f\u0890-\u0891\u08e2\u180e"
                          r"\u200b-\u200f\u2028-\u202e\u2060-\u2064\u2066-\u206f\ufeff\ufff9-\ufffb\U000110bd"
                          r"\U000110cd\U00013430-\U00013438\U0001bca0-\U0001bca3\U0001d173-\U0001d17a\U000e0001"
                          r"\U000e0020-\U000e007f]*\Z")
PING_ID_MAX = 2**31 - 1


@dataclass(frozen=True, slots=True)
class Join:
    protocol: int
    match: str
    role: str  # "player" | "spectator"
    seat: int | None
    name: str


@dataclass(frozen=True, slots=True)
class Resume:
    protocol: int
    token: str


@dataclass(frozen=True, slots=True)
class Ping:
    id: int


@dataclass(frozen=True, slots=True)
class Leave:
    pass


@dataclass(frozen=True)
class FieldSpec:
    """One field: its kind ("int", "number", "bool", "str", "vec3", "choice", "map"), range and meaning.

    A "map" field is a nested structure checked by ``parse`` (value → typed value, ``ValueError`` /
    ``TypeError`` saying what is wrong), e.g. the posture editor's draft move."""

    kind: str
    doc: str
    required: bool = True
    nullable: bool = False
    lo: float | None = None
    hi: float | None = None
    max_len: int | None = None
    pattern: re.Pattern | None = None
    choices: tuple | None = None
    bounds: tuple[tuple[float, float], ...] | None = None  # vec3: (lo, hi) per axis
    default: object = None
    range_code: ErrorCode = ErrorCode.BAD_FIELD  # code for a well-typed value out of range
    parse: Callable[[object], object] | None = None  # "map" fields

    def check(self, name: str, value: object) -> object:
        if value is None:
            if self.nullable:
                return None
            raise ProtocolError(ErrorCode.BAD_FIELD, f"{name} must not be nil")
        if self.kind == "int":
            if isinstance(value, bool) or not isinstance(value, int):
                raise ProtocolError(ErrorCode.BAD_FIELD, f"{name} must be an integer")
            self._range(name, value)
            return value
        if self.kind == "number":
            return self._number(name, value, self.lo, self.hi)
        if self.kind == "bool":
            if not isinstance(value, bool):
                raise ProtocolError(ErrorCode.BAD_FIELD, f"{name} must be true or false")
            return value
        if self.kind in ("str", "choice"):
            if not isinstance(value, str):
                raise ProtocolError(ErrorCode.BAD_FIELD, f"{name} must be a string")
            if self.max_len is not None and len(value) > self.max_len:
                raise ProtocolError(ErrorCode.BAD_FIELD, f"{name} must be at most {self.max_len} characters")
            if self.pattern is not None and not self.pattern.match(value):
                raise ProtocolError(ErrorCode.BAD_FIELD, f"{name} must match {self.pattern.pattern}")
            if self.choices is not None and value not in self.choices:
                raise ProtocolError(self.range_code, f"{name} must be one of {', '.join(map(str, self.choices))}")
            return value
        if self.kind == "vec3":
            if not isinstance(value, list | tuple) or len(value) != 3:
                raise ProtocolError(ErrorCode.BAD_FIELD, f"{name} must be an array of 3 numbers")
            axes = self.bounds or ((None, None),) * 3
            return tuple(self._number(f"{name}[{k}]", v, lo, hi) for k, (v, (lo, hi)) in enumerate(zip(value, axes,
                                                                                                      strict=True)))
        if self.kind == "map":
            if not isinstance(value, dict):
                raise ProtocolError(ErrorCode.BAD_FIELD, f"{name} must be a map")
            if self.parse is None:
                raise AssertionError(f"map field {name} has no parse function")
            try:
                return self.parse(value)
            except (ValueError, TypeError) as exc:
                raise ProtocolError(self.range_code, f"{name}: {exc}") from None
        raise AssertionError(f"unknown field kind {self.kind}")

    def _range(self, name: str, value: float) -> None:
        if (self.lo is not None and value < self.lo) or (self.hi is not None and value > self.hi):
            raise ProtocolError(self.range_code, f"{name} must lie in [{self.lo}, {self.hi}], got {value}")

    @staticmethod
    def _number(name: str, value: object, lo: float | None, hi: float | None) -> float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ProtocolError(ErrorCode.BAD_FIELD, f"{name} must be a number")
        value = float(value)  # msgpack integers are at most 64-bit: always representable as a float
        if not math.isfinite(value):
            raise ProtocolError(ErrorCode.BAD_FIELD, f"{name} must be finite")
        if (lo is not None and value < lo) or (hi is not None and value > hi):
            raise ProtocolError(ErrorCode.BAD_FIELD, f"{name} must lie in [{lo}, {hi}], got {value}")
        return value


@dataclass(frozen=True)
class MessageSpec:
    """A client message type: its fields and how to build the typed message from checked values."""

    type: str
    doc: str
    fields: dict[str, FieldSpec]
    build: Callable[[dict], object]
    hello: bool = False  # join / resume: allowed (only) before a seat is held
    intent: bool = False  # forwarded to the match (players only)


def client_messages(settings: Settings, n_segments: int, move_names: tuple[str, ...]) -> list[MessageSpec]:
    """Every client → server message with its fields, limits taken from ``settings``."""
    ext = settings.arena_half_extent_m
    target = FieldSpec("vec3", "world point the segment point is pulled toward, metres (x, y, z up)",
                       bounds=((-ext, ext), (-ext, ext), (settings.arena_floor_m, settings.arena_ceiling_m)))
    drag = FieldSpec("int", "the client's id for this drag (one per pointer)", lo=0, hi=settings.max_drags - 1)
    version = FieldSpec("int", f"protocol version, must be {PROTOCOL_VERSION}", lo=0, hi=2**31 - 1)
    speed, turn = settings.max_walk_speed, settings.max_turn_rate
    return [
        MessageSpec("join", "take a seat (or watch) in a match", {
            "protocol": version,
            "match": FieldSpec("str", "match id from the HTTP API", pattern=MATCH_ID_PATTERN, max_len=32),
            "role": FieldSpec("choice", "player or spectator", required=False, choices=("player", "spectator"),
                              default="player"),
            "seat": FieldSpec("int", "the seat asked for; nil or absent: the first free one", required=False,
                              nullable=True, lo=0, hi=1),
            "name": FieldSpec("str", "display name", required=False, max_len=settings.max_name_chars,
                              pattern=NAME_PATTERN, default=""),
        }, lambda v: Join(v["protocol"], v["match"], v["role"], v["seat"], v["name"].strip()), hello=True),
        MessageSpec("resume", "take back a held seat with its token", {
            "protocol": version,
            "token": FieldSpec("str", "the seat token from welcome", pattern=TOKEN_PATTERN, max_len=64),
        }, lambda v: Resume(v["protocol"], v["token"]), hello=True),
        MessageSpec("drag_start", "grab a point of one of your segments and pull it", {
            "drag": drag,
            "segment": FieldSpec("int", "segment index in skeleton.segments", lo=0, hi=n_segments - 1,
                                 range_code=ErrorCode.UNKNOWN_SEGMENT),
            "fraction": FieldSpec("number", "where along the segment, 0 start … 1 end", lo=0.0, hi=1.0),
            "target": target,
        }, lambda v: DragStart(v["drag"], v["segment"], v["fraction"], v["target"]), intent=True),
        MessageSpec("drag_move", "move the target of a started drag", {"drag": drag, "target": target},
                    lambda v: DragMove(v["drag"], v["target"]), intent=True),
        MessageSpec("drag_end", "let go", {"drag": drag}, lambda v: DragEnd(v["drag"]), intent=True),
        MessageSpec("walk", "walk/turn intent in your wrestler's frame (held until changed)", {
            "forward": FieldSpec("number", "m/s forward (negative: back)", lo=-speed, hi=speed),
            "left": FieldSpec("number", "m/s to the left (negative: right)", lo=-speed, hi=speed),
            "turn": FieldSpec("number", "rad/s counter-clockwise seen from above", lo=-turn, hi=turn),
        }, lambda v: Walk(v["forward"], v["left"], v["turn"]), intent=True),
        MessageSpec("pick", "launch an offered move (attack, counter or switch)", {
            "move": FieldSpec("choice", "a move name from welcome.moves", max_len=48, choices=move_names,
                              range_code=ErrorCode.UNKNOWN_MOVE),
        }, lambda v: Pick(v["move"]), intent=True),
        MessageSpec("ik", "attacker IK mode on/off", {"on": FieldSpec("bool", "true: IK mode")},
                    lambda v: IkMode(v["on"]), intent=True),
        MessageSpec("ready", "ready to start the match", {}, lambda v: Ready(), intent=True),
        MessageSpec("rematch", "ask for a rematch once the match is over", {}, lambda v: Rematch(), intent=True),
        MessageSpec("leave", "leave the match (a player's seat is released)", {}, lambda v: Leave()),
        ping_spec(),
    ]


def ping_spec() -> MessageSpec:
    """``ping``, the same on the game's and the posture editor's websockets."""
    return MessageSpec("ping", "round-trip probe; answered by pong", {
        "id": FieldSpec("int", "echoed in pong", lo=0, hi=PING_ID_MAX),
    }, lambda v: Ping(v["id"]))


def _reject_ext(code: int, data: bytes) -> object:
    raise ValueError(f"msgpack extension type {code} is not part of the protocol")


def _reject_timestamps(container: dict | list) -> dict | list:
    """msgpack decodes its timestamp extension (type -1) itself, past ``ext_hook``: refuse it in any map
    or array (a top-level one is not a map, so malformed anyway)."""
    values = container.values() if isinstance(container, dict) else container
    if any(isinstance(v, msgpack.Timestamp) for v in values):
        raise ValueError("msgpack extension type -1 (timestamp) is not part of the protocol")
    return container


class Protocol:
    """Decoder/validator of client messages and encoder of server messages for one server's limits."""

    def __init__(self, settings: Settings, n_segments: int = 0, move_names: tuple[str, ...] = (),
                 specs: list[MessageSpec] | None = None) -> None:
        """The game's messages (``client_messages``), or ``specs`` (the posture editor's)."""
        self.settings = settings
        specs = specs if specs is not None else client_messages(settings, n_segments, move_names)
        self.specs = {spec.type: spec for spec in specs}

    def decode(self, data: bytes) -> tuple[MessageSpec, object]:
        """(spec, typed message) of one binary frame; ``ProtocolError`` otherwise."""
        if len(data) > self.settings.max_message_bytes:
            raise ProtocolError(ErrorCode.TOO_LARGE, f"messages are at most {self.settings.max_message_bytes} "
                                                         f"bytes, got {len(data)}")
        try:
            # The frame is ≤ max_message_bytes, which bounds every string, array and map inside it.
            raw = msgpack.unpackb(data, raw=False, strict_map_key=True, ext_hook=_reject_ext, timestamp=0,
                                 object_hook=_reject_timestamps, list_hook=_reject_timestamps)
        except Exception as exc: # any failure to decode is the client's malformed frame
            raise ProtocolError(ErrorCode.MALFORMED, f"not a valid msgpack value: {type(exc).__name__}") from None
        if not isinstance(raw, dict) or not isinstance(raw.get("type"), str):
            raise ProtocolError(ErrorCode.MALFORMED, 'a message is a msgpack map with a string "type"')
        spec = self.specs.get(raw["type"])
        if spec is None:
            raise ProtocolError(ErrorCode.UNKNOWN_TYPE, f"unknown message type {raw['type'][:40]!r}")
        unknown = [k for k in raw if k != "type" and k not in spec.fields]
        if unknown:
            raise ProtocolError(ErrorCode.BAD_FIELD, f"{spec.type} has no field {str(unknown[0])[:40]!r}")
        values = {}
        for name, fs in spec.fields.items():
            if name not in raw:
                if fs.required:
                    raise ProtocolError(ErrorCode.BAD_FIELD, f"{spec.type} needs the field {name!r}")
                values[name] = fs.default
                continue
            values[name] = fs.check(name, raw[name])
        return spec, spec.build(values)


def encode(payload: dict) -> bytes:
    """One server message as a binary msgpack frame (bytes → bin, str → str)."""
    return msgpack.packb(payload, use_bin_type=True)
