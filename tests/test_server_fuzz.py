"""Fuzzing a running match (hypothesis): thousands of malformed, truncated, oversized, out-of-range,
NaN/Inf, wrong-type, unknown-type and other-seat frames from a seated player and from spectators.

The server must never crash, the match must keep ticking, the well-behaved player must see
no effect (no error, no disconnection, snapshots keep coming), and the offenders get errors and are
closed when they persist (1008), or at once when they misbehave before joining (4001).
"""

import asyncio
import contextlib
import itertools
import math
import threading
import time

import msgpack
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from websockets.exceptions import ConnectionClosed, InvalidStatus
from websockets.sync.client import ClientConnection, connect

from topowrestle.bots import GameClient
from topowrestle.net.live import LiveServer

pytestmark = [pytest.mark.process, pytest.mark.slow]

EXAMPLES = 2500

VALID = [
    {"type": "walk", "forward": 0.2, "left": -0.1, "turn": 0.5},
    {"type": "drag_start", "drag": 0, "segment": 13, "fraction": 1.0, "target": [0.5, 0.2, 1.2]},
    {"type": "drag_move", "drag": 0, "target": [0.6, 0.2, 1.3]},
    {"type": "drag_end", "drag": 0},
    {"type": "pick", "move": "front_headlock"},
    {"type": "ik", "on": True},
    {"type": "rematch"},
    {"type": "ping", "id": 3},
]
NUMERIC = {"forward", "left", "turn", "fraction", "drag", "segment", "id"}

msgpack_values = st.recursive(
    st.none() | st.booleans() | st.integers(-(2**63), 2**64 - 1) | st.floats() | st.text(max_size=16)
    | st.binary(max_size=16),
    lambda kids: st.lists(kids, max_size=4) | st.dictionaries(st.text(max_size=8), kids, max_size=4), max_leaves=10)


@st.composite
def corrupted(draw) -> bytes:
    message = dict(draw(st.sampled_from(VALID)))
    how = draw(st.sampled_from(["drop", "retype", "nonfinite", "range", "extra", "other_seat", "type"]))
    fields = [k for k in message if k != "type"]
    if how == "drop" and fields:
        del message[draw(st.sampled_from(fields))]
    elif how == "retype" and fields:
        message[draw(st.sampled_from(fields))] = draw(msgpack_values)
    elif how == "nonfinite":
        bad = draw(st.sampled_from([math.nan, math.inf, -math.inf]))
        numeric = [k for k in fields if k in NUMERIC]
        if numeric:
            message[draw(st.sampled_from(numeric))] = bad
        else:
            message["target"] = [0.0, bad, 1.0]
    elif how == "range":
        numeric = [k for k in fields if k in NUMERIC] or ["forward"]
        message[draw(st.sampled_from(numeric))] = draw(st.sampled_from([1e9, -1e9, 2**40, -1, 99]))
    elif how == "extra":
        message[draw(st.text(min_size=1, max_size=8))] = draw(msgpack_values)
    elif how == "other_seat":  # try to act for the other wrestler
        message[draw(st.sampled_from(["seat", "wrestler", "player", "as"]))] = 0
    else:
        message["type"] = draw(st.text(max_size=12))
    return msgpack.packb(message)


def oversized(n: int) -> bytes:
    return msgpack.packb({"type": "walk", "forward": 0.0, "left": 0.0, "turn": 0.0, "pad": b"x" * n})


FRAMES = st.one_of(
    st.sampled_from(VALID).map(msgpack.packb),
    corrupted(),
    corrupted(),
    st.binary(max_size=80),
    st.sampled_from(VALID).map(msgpack.packb).flatmap(lambda b: st.integers(0, len(b) - 1).map(lambda k: b[:k])),
    msgpack_values.map(msgpack.packb),
    st.integers(4097, 12000).map(oversized),
    st.text(max_size=30),  # a text frame
    st.just(msgpack.packb({"type": "join", "protocol": 1, "match": "x", "seat": 0})),  # already joined
    st.text(alphabet="ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789-_", min_size=32, max_size=32)
    .map(lambda t: msgpack.packb({"type": "resume", "protocol": 1, "token": t})),  # a guessed token
)
SENDERS = st.sampled_from(["player"] * 6 + ["spectator"] * 3 + ["fresh"])


class GoodPlayer(threading.Thread):
    """Seat 0, well behaved: walks back and forth and pings, and records everything it receives."""

    def __init__(self, server: LiveServer, match_id: str) -> None:
        super().__init__(daemon=True)
        self.server, self.match_id = server, match_id
        self.snapshots: list[tuple[float, int]] = []
        self.errors: list[dict] = []
        self.closed: int | None = None
        self.joined = threading.Event()
        self.stop = threading.Event()

    def run(self) -> None:
        asyncio.run(self._play())

    async def _play(self) -> None:
        client = await GameClient.join(self.server.ws_url, self.match_id, seat=0, name="good")
        self.joined.set()

        async def act():
            k = 0
            while not self.stop.is_set():
                await client.send("walk", forward=0.3 if k % 2 else -0.3, left=0.0, turn=0.0)
                await client.send("ping", id=k)
                k += 1
                await asyncio.sleep(0.25)

        actor = asyncio.create_task(act())
        try:
            while not self.stop.is_set():
                try:
                    message = await client.recv(timeout=0.5)
                except TimeoutError:
                    continue
                if message["type"] == "snapshot":
                    self.snapshots.append((message["_received"], message["tick"]))
                elif message["type"] == "error":
                    self.errors.append(message)
        except ConnectionClosed as closed:
            self.closed = closed.rcvd.code if closed.rcvd else -1
        finally:
            actor.cancel()
            await client.close()


class Offender:
    """Sends frames as seat 1 (resuming its seat whenever it is closed), as a spectator, or as a fresh
    connection that never joined; drains and classifies whatever comes back."""

    def __init__(self, server: LiveServer, match_id: str) -> None:
        self.server, self.match_id = server, match_id
        self.token: str | None = None
        self.connections: dict[str, ClientConnection | None] = {"player": None, "spectator": None}
        self.replies: list[dict] = []
        self.close_codes: list[int] = []
        self.sent = 0

    def _open(self, who: str) -> ClientConnection:
        ws = connect(self.server.ws_url, compression=None, max_size=2**22, open_timeout=10, close_timeout=1,
                     legacy=True)  # a long-lived connection, closed in close()
        if who == "spectator":
            hello = {"type": "join", "protocol": 1, "match": self.match_id, "role": "spectator"}
        elif self.token is not None:
            hello = {"type": "resume", "protocol": 1, "token": self.token}
        else:
            hello = {"type": "join", "protocol": 1, "match": self.match_id, "seat": 1}
        ws.send(msgpack.packb(hello))
        reply = msgpack.unpackb(ws.recv(timeout=10))
        if reply["type"] == "error":  # e.g. our seat was released by a fuzzed "leave": join it again
            self.token = None
            ws.close()
            return self._open(who)
        if who == "player" and reply.get("token"):
            self.token = reply["token"]
        return ws

    def _drain(self, ws: ClientConnection, wait: float = 0.0) -> None:
        while True:
            try:
                data = ws.recv(timeout=wait)
            except TimeoutError:
                return
            message = msgpack.unpackb(data) if isinstance(data, bytes) else {"type": "text?"}
            if message["type"] in ("error", "welcome", "pong"):
                self.replies.append(message)

    def send(self, frame: bytes | str, who: str) -> None:
        self.sent += 1
        if who == "fresh":  # misbehaving before join: one error, close 4001 (or 1009 for a huge frame)
            try:
                with connect(self.server.ws_url, compression=None, open_timeout=10, close_timeout=1) as ws:
                    ws.send(frame)
                    self._drain(ws, wait=5.0)
            except ConnectionClosed as closed:
                self.close_codes.append(closed.rcvd.code if closed.rcvd else -1)
            except InvalidStatus:
                raise
            return
        ws = self.connections[who]
        try:
            if ws is None:
                ws = self.connections[who] = self._open(who)
            ws.send(frame)
            self._drain(ws)
        except ConnectionClosed as closed:
            self.close_codes.append(closed.rcvd.code if closed.rcvd else -1)
            self.connections[who] = None
            with contextlib.suppress(ConnectionClosed):
                self._drain(ws)  # what arrived before the close (the "abuse" error)

    def close(self) -> None:
        for ws in self.connections.values():
            if ws is not None:
                ws.close()


@pytest.fixture(scope="module")
def server():
    with LiveServer() as live:
        yield live


def test_fuzzed_messages_never_hurt_the_server_the_match_or_the_well_behaved_player(server):
    match_id = server.create_match()["id"]
    good = GoodPlayer(server, match_id)
    good.start()
    assert good.joined.wait(20)
    offender = Offender(server, match_id)
    time.sleep(0.5)
    tick_before, t_before = server.status(match_id)["tick"], time.monotonic()

    @settings(max_examples=EXAMPLES, deadline=None, database=None,
              suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large, HealthCheck.large_base_example])
    @given(frame=FRAMES, who=SENDERS)
    def send_one(frame, who):
        offender.send(frame, who)
        assert server.alive(), server.log()

    send_one()
    fuzz_seconds = time.monotonic() - t_before
    status = server.status(match_id)
    offender.close()
    time.sleep(0.5)
    good.stop.set()
    good.join(10)

    # The server and the match: alive, ticking at its rate.
    assert server.alive() and server.get("/healthz")["status"] == "ok"
    tick_rate = (status["tick"] - tick_before) / fuzz_seconds
    print(f"fuzz: {offender.sent} frames in {fuzz_seconds:.1f} s, {len(offender.close_codes)} closes; match "
          f"{tick_rate:.1f} Hz, loop {status['loop']}")
    # Kept ticking (the benchmark measures speed; this machine is shared): a stalled or crashed loop fails.
    assert tick_rate >= 0.5 * 60, f"the match ticked at {tick_rate:.1f} Hz under fuzzing"
    assert status["loop"]["errors"] == 0
    # The well-behaved player: no error, never closed, snapshots all along.
    assert good.errors == [] and good.closed is None
    times = [t for t, _ in good.snapshots if t_before <= t <= t_before + fuzz_seconds]
    assert len(times) >= 0.5 * 30 * fuzz_seconds
    assert max(b - a for a, b in itertools.pairwise(times)) < 1.0
    assert status["players"][0]["connected"]
    # The offenders: errors with codes, closed when they persisted.
    codes = {r["code"] for r in offender.replies if r["type"] == "error"}
    assert {"malformed", "bad_field", "too_large", "not_binary", "unknown_type", "abuse"} <= codes, codes
    assert 1008 in offender.close_codes and 4001 in offender.close_codes
    metrics = server.metrics()
    invalid = sum(v for k, v in metrics.items() if k.startswith("topowrestle_invalid_messages_total"))
    assert invalid >= 0.5 * EXAMPLES
    assert metrics['topowrestle_clients_dropped_total{reason="abuse"}'] >= 10
