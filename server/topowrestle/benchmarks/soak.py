"""Soak test of the server (issue 16): ``make bench BENCH_ARGS="--only soak"`` (``--minutes N``, default 3).

A real ``topowrestle serve`` process (pinned to one CPU when there are two) runs ``MATCHES`` matches of
bots — an attacker against an escaper, rematch after rematch — while one hostile client per match
keeps connecting and misbehaving: garbage and out-of-range frames, text frames, oversized messages,
ping bursts and floods, clients that stop reading, invalid hellos and guessed tokens, fragmented and
malformed websocket frames, abrupt disconnects, and HTTP requests the API must refuse. Every
``SAMPLE_S`` seconds it records the server's resident memory (``/proc/PID/status`` VmRSS), the
matches' tick p99 and the server's counters.

Reported: RSS over time and its growth after the warm-up (must stay ≤ 5 %: memory levels off), the
tick p99 (the worst match, per sample), errors (tick errors, tracebacks in the server log, bots that
failed), and the connections the server closed by reason. Bounded: at most ``MAX_MINUTES``.
"""

from __future__ import annotations

import asyncio
import contextlib
import os
import random
import socket
import struct
import time
import urllib.error
import urllib.request
from collections import Counter

import msgpack
import numpy as np
from websockets.asyncio.client import connect
from websockets.exceptions import ConnectionClosed, InvalidHandshake

from topowrestle.benchmarks import Row
from topowrestle.benchmarks.server import _cpus
from topowrestle.bots import run_bot
from topowrestle.net.live import LiveServer

MATCHES = 8
DEFAULT_MINUTES = 3.0
QUICK_MINUTES = 1.0
MAX_MINUTES = 10.0
SAMPLE_S = 5.0
#: Memory is compared from here on (the first connections, matches and imports settle before).
WARMUP_FRACTION = 0.35
#: Short rounds that end: matches cycle through locks, escapes, rounds and rematches.
RULES = {"countdown_s": 0.5, "intermission_s": 0.5, "round_s": 40, "max_rounds": 2, "lock_hold_s": 2.0,
         "seat_hold_s": 5, "empty_match_ttl_s": 20, "send_stall_s": 1.5, "hello_timeout_s": 2.0}


# ---------------------------------------------------------------- hostile frames
def _garbage(rng: random.Random) -> bytes | str:
    """One frame a fuzzer would send: valid-looking, corrupted, oversized or not msgpack at all."""
    kind = rng.randrange(10)
    if kind == 0:
        return rng.randbytes(rng.randrange(1, 80))
    if kind == 1:
        return "".join(chr(rng.randrange(32, 0x2FF)) for _ in range(rng.randrange(1, 40)))  # a text frame
    if kind == 2:
        return msgpack.packb({"type": "walk", "forward": 0.0, "left": 0.0, "turn": 0.0, "pad": b"x" * 6000})
    if kind == 3:
        return msgpack.packb({"type": "walk", "forward": rng.choice([float("nan"), 1e300, -7.0]), "left": 0.0,
                              "turn": 0.0})
    if kind == 4:
        return msgpack.packb({"type": rng.choice(["drag_start", "pick", "ik", "nope", "join"]),
                              "segment": rng.randrange(-5, 40), "move": "x" * rng.randrange(60), "seat": 0})
    if kind == 5:
        return msgpack.packb({"type": "ping", "id": rng.randrange(-10, 2**33)})
    if kind == 6:
        return msgpack.packb({"type": "resume", "protocol": 1, "token": "A" * rng.randrange(10, 70)})
    if kind == 7:
        return msgpack.packb([1, 2, {"type": "ready"}])
    if kind == 8:
        return msgpack.packb({"type": "walk", "forward": msgpack.Timestamp(rng.randrange(1000)), "left": 0,
                              "turn": 0}, datetime=False)
    return msgpack.packb({"type": "ping", "id": rng.randrange(1000)})[:-1]  # truncated


def _raw_frame(opcode: int, payload: bytes, fin: bool = True) -> bytes:
    """A masked client frame (RFC 6455 §5.2) for payloads under 126 bytes."""
    key = os.urandom(4)
    return (bytes([(0x80 if fin else 0) | opcode, 0x80 | len(payload)]) + key
            + bytes(b ^ key[k % 4] for k, b in enumerate(payload)))


class Hostile:
    """One misbehaving client of one match; counts the close codes the server answered with."""

    def __init__(self, server: LiveServer, match_id: str, seed: int, stop_at: float) -> None:
        self.server, self.match_id, self.stop_at = server, match_id, stop_at
        self.rng = random.Random(seed)
        self.closes: Counter[str] = Counter()
        self.sent = 0

    def _hello(self, role: str = "spectator") -> bytes:
        return msgpack.packb({"type": "join", "protocol": 1, "match": self.match_id, "role": role,
                              "name": self.rng.choice(["", "fuzz", "evil\u202e", "x" * 30])})

    async def run(self) -> None:
        acts = [self._garbage_session, self._ping_burst, self._stall, self._bad_hello, self._raw_frames,
                self._abort, self._http]
        while time.monotonic() < self.stop_at:
            act = self.rng.choice(acts)
            try:
                await asyncio.wait_for(act(), 20)
            except (OSError, ConnectionClosed, InvalidHandshake, TimeoutError, EOFError) as exc:
                self.closes[f"client:{type(exc).__name__}"] += 1
            await asyncio.sleep(self.rng.uniform(0.05, 0.4))

    def _closed(self, ws) -> None:
        self.closes[str(ws.close_code)] += 1

    async def _drain(self, ws, seconds: float) -> None:
        with contextlib.suppress(TimeoutError):
            async with asyncio.timeout(seconds):
                while True:
                    await ws.recv()

    async def _garbage_session(self) -> None:
        async with connect(self.server.ws_url, compression=None, max_size=2**22, close_timeout=1) as ws:
            await ws.send(self._hello())
            for _ in range(self.rng.randrange(5, 60)):
                await ws.send(_garbage(self.rng))
                self.sent += 1
            with contextlib.suppress(ConnectionClosed):
                await self._drain(ws, 1.0)
            self._closed(ws)

    async def _ping_burst(self) -> None:
        async with connect(self.server.ws_url, compression=None, max_size=2**22, close_timeout=1) as ws:
            await ws.send(self._hello())
            n = self.rng.choice([70, 110, 400])  # within rate_burst, and a flood past it
            for k in range(n):
                await ws.send(msgpack.packb({"type": "ping", "id": k}))
            self.sent += n
            try:
                await self._drain(ws, 1.5)
                await ws.send(msgpack.packb({"type": "leave"}))
                await self._drain(ws, 1.0)
            except ConnectionClosed:
                pass
            self._closed(ws)

    async def _stall(self) -> None:
        """A spectator that never reads (a tiny receive buffer fills at once), then vanishes."""
        sock = socket.socket()
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
        sock.setblocking(False)
        await asyncio.get_running_loop().sock_connect(sock, ("127.0.0.1", self.server.port))
        ws = await connect(self.server.ws_url, sock=sock, max_queue=1, compression=None, close_timeout=1)
        ws.transport.pause_reading()
        await ws.send(self._hello())
        await asyncio.sleep(self.rng.uniform(2.0, 5.0))
        ws.transport.abort()
        self.closes["client:stalled"] += 1

    async def _bad_hello(self) -> None:
        hello = self.rng.choice([msgpack.packb({"type": "walk", "forward": 0, "left": 0, "turn": 0}),
                                 msgpack.packb({"type": "join", "protocol": 2, "match": self.match_id}),
                                 msgpack.packb({"type": "resume", "protocol": 1, "token": "B" * 32}),
                                 msgpack.packb({"type": "join", "protocol": 1, "match": self.match_id, "seat": 0}),
                                 b"\xc1", None])
        async with connect(self.server.ws_url, compression=None, close_timeout=1, open_timeout=5) as ws:
            if hello is not None:  # None: say nothing until the hello timeout
                await ws.send(hello)
            with contextlib.suppress(ConnectionClosed):
                await self._drain(ws, 4.0)
            self._closed(ws)

    async def _raw_frames(self) -> None:
        """Websocket-level faults: orphan continuations, fragmented pings, bad close frames."""
        reader, writer = await asyncio.open_connection("127.0.0.1", self.server.port)
        try:
            key = "dGhlIHNhbXBsZSBub25jZQ=="
            writer.write((f"GET /ws HTTP/1.1\r\nHost: x\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
                          f"Sec-WebSocket-Key: {key}\r\nSec-WebSocket-Version: 13\r\n\r\n").encode())
            await reader.readuntil(b"\r\n\r\n")
            hello = self._hello()
            bad = self.rng.choice([_raw_frame(0x0, b"orphan"), _raw_frame(0x9, b"x", fin=False),
                                   _raw_frame(0x8, struct.pack("!H", 1000) + b"\xff\xfe"),
                                   _raw_frame(0x8, struct.pack("!H", 999)), _raw_frame(0x1, b"\xc3\x28"),
                                   _raw_frame(0x2, hello[:4], fin=False) + _raw_frame(0x9, b"mid")
                                   + _raw_frame(0x0, hello[4:]) + _raw_frame(0x8, struct.pack("!H", 1000))])
            writer.write(_raw_frame(0x2, hello) + bad)
            await writer.drain()
            with contextlib.suppress(TimeoutError, asyncio.IncompleteReadError, ConnectionError):
                async with asyncio.timeout(3):
                    while await reader.read(65536):
                        pass
            self.closes["raw"] += 1
        finally:
            writer.close()

    async def _abort(self) -> None:
        ws = await connect(self.server.ws_url, compression=None, close_timeout=1)
        await ws.send(self._hello())
        await asyncio.sleep(self.rng.uniform(0.0, 1.0))
        ws.transport.abort()
        self.closes["client:aborted"] += 1

    async def _http(self) -> None:
        body = self.rng.choice([b'{"bot_seat": NaN}', b'{"id": "\\ud800"}', b'{"\\ud800": 1}', b"\x80\x81",
                                b'{"bot": "idle", "bot_seat": "1"}', b"[" * 2000 + b"]" * 2000,
                                b'{"id": "' + b"x" * 20000 + b'"}', b'{"move": {"name": NaN}}'])
        path = self.rng.choice(["/api/matches", "/api/editor/moves", f"/api/matches/{self.match_id}%ff"])

        def post() -> int:
            req = urllib.request.Request(self.server.base_url + path, data=body, method="POST",
                                         headers={"content-type": "application/json"})
            try:
                with urllib.request.urlopen(req, timeout=10) as response:
                    return response.status
            except urllib.error.HTTPError as err:
                return err.code

        status = await asyncio.to_thread(post)
        self.closes[f"http:{status}"] += 1


# ---------------------------------------------------------------- sampling
def _rss_mb(pid: int) -> float:
    with open(f"/proc/{pid}/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024
    return float("nan")


def _counters(metrics: dict[str, float], prefix: str) -> dict[str, float]:
    """``{label value: count}`` of one labelled counter family of ``/metrics``."""
    out = {}
    for key, value in metrics.items():
        if key.startswith(prefix + "{"):
            out[key[len(prefix) + 1:-1].split("=", 1)[1].strip('"')] = value
    return out


async def _soak(server: LiveServer, minutes: float) -> dict:
    ids = [server.create_match()["id"] for _ in range(MATCHES)]
    started = time.monotonic()
    stop_at = started + minutes * 60
    bots = [asyncio.create_task(run_bot(server.ws_url, mid, seat=seat, kind=kind, rematches=10**6,
                                        deadline=stop_at + 5))
            for mid in ids for seat, kind in ((0, "attacker"), (1, "escaper"))]
    hostiles = [Hostile(server, mid, seed, stop_at) for seed, mid in enumerate(ids)]
    fuzzers = [asyncio.create_task(h.run()) for h in hostiles]
    samples: list[dict] = []
    proc = server.proc
    assert proc is not None  # (a LiveServer in its with-block runs its process)
    try:
        while time.monotonic() < stop_at:
            await asyncio.sleep(SAMPLE_S)
            loops = [server.status(mid)["loop"] for mid in ids if _exists(server, mid)]
            samples.append({"t": time.monotonic() - started, "rss": _rss_mb(proc.pid),
                            "p99": max((loop["tick_ms_p99"] for loop in loops), default=float("nan")),
                            "rate": min((loop["tick_rate_hz"] for loop in loops), default=float("nan")),
                            "connections": server.get("/healthz")["connections"]})
    finally:
        await asyncio.gather(*fuzzers, return_exceptions=True)
        for task in bots:
            task.cancel()
        outcomes = await asyncio.gather(*bots, return_exceptions=True)
    await asyncio.sleep(3.0)  # the last connections close
    settled = _rss_mb(proc.pid)
    metrics = server.metrics()
    log = server.log()
    return {
        "samples": samples, "settled_rss": settled, "metrics": metrics,
        "bot_failures": sum(isinstance(o, Exception) and not isinstance(o, asyncio.CancelledError)
                            for o in outcomes),
        "tracebacks": log.count("Traceback"), "log_lines": log.count("\n"),
        "client_closes": sum((h.closes for h in hostiles), Counter()), "hostile_frames": sum(h.sent for h in hostiles),
    }


def _exists(server: LiveServer, match_id: str) -> bool:
    try:
        server.status(match_id)
        return True
    except RuntimeError:
        return False


def run(quick: bool, minutes: float | None = None) -> list[Row]:
    """Rows: RSS growth after the warm-up, and the tick p99 over the soak."""
    minutes = min(MAX_MINUTES, minutes if minutes is not None else QUICK_MINUTES if quick else DEFAULT_MINUTES)
    server_cpus, bot_cpus = _cpus()
    print(f"  {MATCHES} matches of bots (attacker vs escaper, rematches) + one hostile client per match, "
          f"{minutes:g} min; server on CPU {sorted(server_cpus) if server_cpus else 'any'}")
    old = os.sched_getaffinity(0) if bot_cpus else None
    if bot_cpus:
        os.sched_setaffinity(0, bot_cpus)
    try:
        with LiveServer({**RULES, "max_matches": 2 * MATCHES}, cpus=server_cpus) as server:
            r = asyncio.run(_soak(server, minutes))
    finally:
        if old is not None:
            os.sched_setaffinity(0, old)
    samples = r["samples"]
    t = np.array([s["t"] for s in samples])
    rss = np.array([s["rss"] for s in samples])
    p99 = np.array([s["p99"] for s in samples])
    warm = t >= WARMUP_FRACTION * t[-1]
    baseline = float(np.median(rss[warm][: max(1, warm.sum() // 4)]))
    final = float(np.median(rss[-max(1, len(rss) // 8):]))
    growth = 100 * (final / baseline - 1)
    print("  RSS over time (MB):", ", ".join(f"{s['t']:.0f}s {s['rss']:.1f}" for s in samples[::3]),
          f"; after the run {r['settled_rss']:.1f}")
    print(f"  RSS after warm-up: {baseline:.1f} → {final:.1f} MB ({growth:+.1f} %, must be ≤ 5 %)"
          f"{'' if growth <= 5 else '  ** GROWING **'}")
    print(f"  tick p99 (worst match per 5 s window): median {np.nanmedian(p99):.2f} ms, max {np.nanmax(p99):.2f} ms; "
          f"slowest match rate min {min(s['rate'] for s in samples):.1f} Hz; connections ≤ "
          f"{max(s['connections'] for s in samples)}")
    metrics = r["metrics"]
    dropped = _counters(metrics, "topowrestle_clients_dropped_total")
    invalid = _counters(metrics, "topowrestle_invalid_messages_total")
    errors = metrics.get("topowrestle_tick_errors_total", 0)
    print(f"  errors: {errors:.0f} tick errors, {r['tracebacks']} tracebacks in the server log "
          f"({r['log_lines']} lines), {r['bot_failures']} bots failed")
    print("  closed by the server, by reason:", ", ".join(f"{k} {v:.0f}" for k, v in sorted(dropped.items())))
    print("  invalid messages, by code:", ", ".join(f"{k} {v:.0f}" for k, v in sorted(invalid.items())))
    print(f"  hostile clients: {r['hostile_frames']} frames; outcomes", ", ".join(
        f"{k} {v}" for k, v in sorted(r["client_closes"].items())))
    note = (f"RSS {baseline:.0f}→{final:.0f} MB ({growth:+.1f} %) over {minutes:g} min; {errors:.0f} tick errors, "
            f"{r['tracebacks']} tracebacks; drops {', '.join(f'{k} {v:.0f}' for k, v in sorted(dropped.items()))}")
    return [Row(f"soak, {MATCHES} matches + hostile clients: tick", float(np.nanmedian(p99)), float(np.nanmax(p99)),
                note)]
