"""The wire protocol: every client message decodes to its typed intent, every bad one is refused with
the right code, nothing else ever escapes the decoder, and shared/protocol.md documents it all."""

import asyncio
import contextlib
import math
import re

import msgpack
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from topowrestle import SHARED_DIR
from topowrestle.match import CloseCode, ErrorCode, ProtocolError, Settings, build_logic
from topowrestle.match.headless import HeadlessMatch
from topowrestle.match.intents import DragMove, DragStart, IkMode, Pick, Ready, Walk
from topowrestle.net.limits import TokenBucket
from topowrestle.net.outbox import CloseRequest, Outbox
from topowrestle.net.protocol import Join, Ping, Protocol, Resume, client_messages

pytestmark = pytest.mark.unit

S = Settings()
MOVES = ("front_headlock", "rear_choke")
PROTOCOL = Protocol(S, 20, MOVES)
DOC = (SHARED_DIR / "protocol.md").read_text()


def decode(message: dict):
    return PROTOCOL.decode(msgpack.packb(message))[1]


def code_of(data: bytes) -> ErrorCode:
    with pytest.raises(ProtocolError) as err:
        PROTOCOL.decode(data)
    return err.value.code


# ---------------------------------------------------------------- valid messages
@pytest.mark.parametrize("message, expected", [
    ({"type": "join", "protocol": 1, "match": "abc_-9"}, Join(1, "abc_-9", "player", None, "")),
    ({"type": "join", "protocol": 1, "match": "m", "role": "spectator", "seat": None, "name": " Ana "},
     Join(1, "m", "spectator", None, "Ana")),
    ({"type": "resume", "protocol": 1, "token": "A" * 32}, Resume(1, "A" * 32)),
    ({"type": "drag_start", "drag": 1, "segment": 19, "fraction": 1, "target": [0.5, -4, 3]},
     DragStart(1, 19, 1.0, (0.5, -4.0, 3.0))),
    ({"type": "drag_move", "drag": 0, "target": (1.0, 2.0, 0.0)}, DragMove(0, (1.0, 2.0, 0.0))),
    ({"type": "walk", "forward": 1.0, "left": -1, "turn": 2.0}, Walk(1.0, -1.0, 2.0)),
    ({"type": "pick", "move": "rear_choke"}, Pick("rear_choke")),
    ({"type": "ik", "on": False}, IkMode(False)),
    ({"type": "ready"}, Ready()),
    ({"type": "ping", "id": 2**31 - 1}, Ping(2**31 - 1)),
])
def test_valid_messages_decode_to_their_typed_form(message, expected):
    assert decode(message) == expected


def test_every_intent_message_builds_the_intent_of_that_name():
    samples = {"drag": 0, "segment": 0, "fraction": 0.0, "target": [0.0, 0.0, 1.0], "forward": 0.0, "left": 0.0,
               "turn": 0.0, "move": "rear_choke", "on": True}
    for spec in client_messages(S, 20, MOVES):
        if spec.intent:
            message = {"type": spec.type, **{k: samples[k] for k in spec.fields}}
            assert type(decode(message)).kind == spec.type


def test_float32_numbers_are_accepted():
    data = msgpack.packb({"type": "walk", "forward": 0.5, "left": 0.0, "turn": 0.25}, use_single_float=True)
    assert PROTOCOL.decode(data)[1] == Walk(0.5, 0.0, 0.25)


# ---------------------------------------------------------------- invalid messages
WALK = {"type": "walk", "forward": 0.1, "left": 0.0, "turn": 0.0}
DRAG = {"type": "drag_start", "drag": 0, "segment": 3, "fraction": 0.5, "target": [0.0, 0.0, 1.0]}


@pytest.mark.parametrize("data, code", [
    (b"", ErrorCode.MALFORMED),
    (b"\xc1", ErrorCode.MALFORMED),  # never-used msgpack byte
    (msgpack.packb(WALK)[:-3], ErrorCode.MALFORMED),  # truncated
    (msgpack.packb(WALK) + b"\x00", ErrorCode.MALFORMED),  # trailing data
    (msgpack.packb([1, 2]), ErrorCode.MALFORMED),
    (msgpack.packb({"kind": "walk"}), ErrorCode.MALFORMED),
    (msgpack.packb({"type": 5}), ErrorCode.MALFORMED),
    (msgpack.packb({1: "walk"}), ErrorCode.MALFORMED),  # non-string keys
    (msgpack.packb({"type": "walk", "x": msgpack.ExtType(3, b"12")}), ErrorCode.MALFORMED),
    (b"\x91" * 3000 + b"\xc0", ErrorCode.MALFORMED),  # deeply nested arrays
    (b"\xdd\xff\xff\xff\xff", ErrorCode.MALFORMED),  # array claiming 4 billion items
    (msgpack.packb({"type": "walk", "pad": "x" * S.max_message_bytes}), ErrorCode.TOO_LARGE),
    (msgpack.packb({"type": "teleport"}), ErrorCode.UNKNOWN_TYPE),
    (msgpack.packb({**WALK, "seat": 1}), ErrorCode.BAD_FIELD),  # the seat comes from the token, never a field
    (msgpack.packb({"type": "walk", "forward": 0.1, "left": 0.0}), ErrorCode.BAD_FIELD),
    (msgpack.packb({**WALK, "forward": math.nan}), ErrorCode.BAD_FIELD),
    (msgpack.packb({**WALK, "turn": math.inf}), ErrorCode.BAD_FIELD),
    (msgpack.packb({**WALK, "forward": 1.5}), ErrorCode.BAD_FIELD),
    (msgpack.packb({**WALK, "forward": True}), ErrorCode.BAD_FIELD),
    (msgpack.packb({**WALK, "forward": "1"}), ErrorCode.BAD_FIELD),
    (msgpack.packb({**DRAG, "segment": 20}), ErrorCode.UNKNOWN_SEGMENT),
    (msgpack.packb({**DRAG, "segment": -1}), ErrorCode.UNKNOWN_SEGMENT),
    (msgpack.packb({**DRAG, "segment": 2.0}), ErrorCode.BAD_FIELD),
    (msgpack.packb({**DRAG, "drag": S.max_drags}), ErrorCode.BAD_FIELD),
    (msgpack.packb({**DRAG, "fraction": 1.01}), ErrorCode.BAD_FIELD),
    (msgpack.packb({**DRAG, "target": [0.0, 0.0]}), ErrorCode.BAD_FIELD),
    (msgpack.packb({**DRAG, "target": [0.0, 0.0, 99.0]}), ErrorCode.BAD_FIELD),
    (msgpack.packb({**DRAG, "target": [0.0, 0.0, -1e308 * 10]}), ErrorCode.BAD_FIELD),
    (msgpack.packb({**DRAG, "target": [2**64 - 1, 0.0, 1.0]}), ErrorCode.BAD_FIELD),
    (msgpack.packb({"type": "pick", "move": "no_such_move"}), ErrorCode.UNKNOWN_MOVE),
    (msgpack.packb({"type": "pick", "move": None}), ErrorCode.BAD_FIELD),
    (msgpack.packb({"type": "ik", "on": 1}), ErrorCode.BAD_FIELD),
    (msgpack.packb({"type": "join", "protocol": 1, "match": "a/b"}), ErrorCode.BAD_FIELD),
    (msgpack.packb({"type": "join", "protocol": 1, "match": "m", "seat": 2}), ErrorCode.BAD_FIELD),
    (msgpack.packb({"type": "join", "protocol": 1, "match": "m", "name": "a\nb"}), ErrorCode.BAD_FIELD),
    (msgpack.packb({"type": "join", "protocol": 1, "match": "m", "role": "referee"}), ErrorCode.BAD_FIELD),
    (msgpack.packb({"type": "resume", "protocol": 1, "token": "short"}), ErrorCode.BAD_FIELD),
    (msgpack.packb({"type": "ping", "id": -1}), ErrorCode.BAD_FIELD),
])
def test_invalid_messages_are_refused_with_the_matching_code(data, code):
    assert code_of(data) is code


def test_protocol_violations_and_game_refusals_are_told_apart():
    assert ErrorCode.BAD_FIELD.violation and ErrorCode.RATE_LIMITED.violation and ErrorCode.READ_ONLY.violation
    assert not ErrorCode.NOT_AVAILABLE.violation and not ErrorCode.UNKNOWN_DRAG.violation


msgpack_values = st.recursive(
    st.none() | st.booleans() | st.integers(-(2**63), 2**64 - 1) | st.floats() | st.text(max_size=12)
    | st.binary(max_size=12),
    lambda children: st.lists(children, max_size=4) | st.dictionaries(st.text(max_size=10), children, max_size=5),
    max_leaves=12)
TYPES = st.sampled_from([spec.type for spec in client_messages(S, 20, MOVES)] + ["nope"])


@settings(max_examples=400, deadline=None)
@given(st.binary(max_size=200))
def test_random_bytes_never_raise_anything_but_a_protocol_error(data):
    with contextlib.suppress(ProtocolError):
        PROTOCOL.decode(data)


@pytest.mark.slow
@settings(max_examples=600, deadline=None)
@given(TYPES, st.dictionaries(st.sampled_from(["drag", "segment", "fraction", "target", "forward", "left", "turn",
                                               "move", "on", "id", "protocol", "match", "token", "seat", "role",
                                               "name", "extra"]), msgpack_values, max_size=5))
def test_random_maps_of_every_type_never_raise_anything_but_a_protocol_error(type_, fields):
    with contextlib.suppress(ProtocolError):
        PROTOCOL.decode(msgpack.packb({"type": type_, **fields}))


# ---------------------------------------------------------------- per-client limits
def test_token_bucket_allows_the_burst_then_the_rate():
    now = [0.0]
    bucket = TokenBucket(rate=10.0, capacity=5.0, clock=lambda: now[0])
    assert sum(bucket.take() for _ in range(20)) == 5
    now[0] += 0.5
    assert sum(bucket.take() for _ in range(20)) == 5  # 0.5 s × 10/s
    now[0] += 100.0
    assert sum(bucket.take() for _ in range(20)) == 5  # never above capacity


async def test_outbox_sends_reliable_in_order_and_only_the_newest_snapshot():
    box = Outbox(limit=3)
    assert box.put_snapshot(b"s1") is False
    assert box.put_reliable(b"e1", "event") and box.put_reliable(b"e2", "event")
    assert box.put_snapshot(b"s2") is True  # replaced the unsent s1
    assert [await box.get() for _ in range(3)] == [("event", b"e1"), ("event", b"e2"), ("snapshot", b"s2")]
    getter = asyncio.ensure_future(box.get())
    await asyncio.sleep(0)
    assert not getter.done()
    box.put_reliable(b"e3")
    assert await getter == ("reliable", b"e3")


async def test_outbox_overflow_is_reported_and_close_flushes_reliable_first():
    box = Outbox(limit=2)
    assert box.put_reliable(b"a") and box.put_reliable(b"b") and not box.put_reliable(b"c")
    box.put_snapshot(b"s")
    box.close(1008, "abuse")
    assert [await box.get() for _ in range(3)] == [("reliable", b"a"), ("reliable", b"b"), CloseRequest(1008, "abuse")]


# ---------------------------------------------------------------- the document
def section(heading: str) -> str:
    """The text of protocol.md under ``heading`` (a whole heading line) up to the next heading."""
    start = DOC.index(f"\n{heading}\n") + len(heading) + 2
    following = re.search(r"^#{2,3} ", DOC[start:], re.M)
    return DOC[start:start + following.start()] if following else DOC[start:]


def row(text: str, name: str) -> str:
    """The second cell (the fields) of the table row of ``text`` whose first cell is ``name`` (in backticks)."""
    rows = [line for line in text.splitlines() if line.startswith(f"| `{name}` |")]
    assert len(rows) == 1, f"{name}: {len(rows)} table rows"
    return re.split(r"(?<!\\)\|", rows[0])[2]  # cells split at | but not at an escaped \|


def braces(text: str, after: str) -> set[str]:
    """The names listed in the first ``{a, b: ..., c}`` after ``after`` in ``text``."""
    listed = text[text.index(after):]
    listed = listed[listed.index("{") + 1:listed.index("}")]
    return {item.split(":")[0].strip() for item in listed.split(",")}


CLIENT_MESSAGES = section("## 4. Client → server messages")
ERRORS = section("## 7. Errors, limits and close codes")


def test_protocol_md_documents_every_message_field_code_and_event():
    for spec in client_messages(S, 20, MOVES):
        documented = row(CLIENT_MESSAGES, spec.type)  # each field in its own message's row
        for name in spec.fields:
            assert f"`{name}`" in documented, f"{spec.type}.{name}"
    for code in ErrorCode:
        assert f"| `{code.value}` |" in ERRORS, code
    for close in CloseCode:
        assert f"| {close.value} |" in ERRORS, close
    for setting in ("max_message_bytes", "rate_per_s", "seat_hold_s", "outgoing_queue_len", "send_stall_s",
                    "violation_burst", "max_frame_bytes", "hello_timeout_s"):
        assert f"`{setting}`" in DOC


def test_protocol_md_documents_every_server_message_field():
    logic = build_logic(Settings(countdown_s=0.0))
    m = HeadlessMatch(logic)
    welcomes = [m.join().welcome, m.join(role="spectator").welcome, m.join().welcome]
    m.tick((0, Ready()), (1, Ready()))
    m.run(4)
    m.leave(0)
    payloads = [*welcomes, *(o.payload for o in m.sent), {"type": "pong", "id": 1, "time": 0.0},
                {"type": "error", "code": "malformed", "message": "", "ref": None}]
    events = section("### `event`")
    for payload in payloads:
        kind = payload["type"]
        if kind == "event":  # the kind's own fields in its row; type, kind and tick in the section's text
            documented = row(events, payload["kind"])
            for key in payload.keys() - {"type", "kind", "tick"}:
                assert f"`{key}`" in documented, f"event {payload['kind']}.{key}"
            assert all(f"`{key}`" in events for key in ("kind", "tick"))
            continue
        documented = section(f"### `{kind}`")  # a table of fields, or the form {type: "...", a, b}
        listed = braces(documented, "{type") if "{type" in documented else set()
        for key in payload.keys() - {"type"}:
            assert f"| `{key}` |" in documented or key in listed, f"{kind}.{key}"
    status = section("## 1. HTTP API")
    assert set(welcomes[0]["state"]) <= braces(status, "`status` (also `welcome.state`)")
    assert set(welcomes[0]["state"]["players"][0]) <= braces(status, "player = ")
    sent = {p["type"] for p in payloads} | {p["kind"] for p in payloads if p["type"] == "event"}
    assert {"snapshot", "event", "welcome", "error", "pong", "player_joined", "ready", "match_started", "countdown",
            "round_started", "player_left", "match_over"} <= sent


def test_the_client_names_the_servers_close_codes_alike():
    from topowrestle import REPO_ROOT

    source = (REPO_ROOT / "client_web" / "src" / "close-codes.js").read_text()
    body = source[source.index("Object.freeze({"):source.index("});")]
    client = {name: int(value) for name, value in re.findall(r"^\s+([A-Z_]+): (\d+),", body, re.M)}
    server = {code.name: code.value for code in CloseCode}
    assert {name: value for name, value in client.items() if name in server} == \
        {name: value for name, value in server.items() if name in client}
    assert {c.name for c in CloseCode if c.value >= 4000} <= set(client)  # every code of the game's own range
    own = set(client) - set(server)
    assert own == {"ABNORMAL", "SILENT"} and not {client[n] for n in own} & set(server.values())
