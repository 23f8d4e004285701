"""One websocket connection: read → limit → validate → forward; write from a bounded outbox.

Thin on purpose: the session knows the protocol and the per-client limits, never the rules. Its
reader enforces, in order, binary frames only, the message-rate bucket, the size limit and the schema
(``Protocol.decode``); each failure is answered with an ``error`` and spends one unit of the
violation budget — when that is spent the connection is closed with 1008. Before join/resume any
invalid or other message ends the connection (4001): unauthenticated connections get no slack.

The writer drains the outbox; a send that stays blocked for ``send_stall_s`` (the client stopped
reading), replies the reader cannot queue for that long, or match events that overflow the outbox drop
the client at once, with no effect on the match (which
only ever queues). A dropped player's seat is held by the match for a resume.
"""

from __future__ import annotations

import asyncio
import contextlib
import fcntl
import logging
import struct
import termios
import time
from collections.abc import Callable
from typing import TYPE_CHECKING, Protocol

from starlette.websockets import WebSocket

from topowrestle.match.errors import CLOSE_FOR, CloseCode, ErrorCode, GameError, JoinError, ProtocolError
from topowrestle.match.game import PROTOCOL_VERSION
from topowrestle.match.messages import Outgoing, error_payload
from topowrestle.match.metrics import Metrics
from topowrestle.match.runner import MatchRunner
from topowrestle.match.settings import Settings
from topowrestle.net.limits import TokenBucket
from topowrestle.net.outbox import CloseRequest, Outbox
from topowrestle.net.protocol import Join, Leave, MessageSpec, Ping, Resume, encode

if TYPE_CHECKING:
    from topowrestle.net.server import GameServer

log = logging.getLogger("topowrestle.net")


class Session(Protocol):
    """A websocket's handler (``ClientSession``, ``EditorSession``): runs until the connection ends."""

    async def run(self) -> None: ...


async def refuse_full(ws: WebSocket, metrics: Metrics, message: str) -> None:
    """Turn a connection away at a capacity limit: accept, ``error(server_full)``, close 1013."""
    await ws.accept()
    await ws.send_bytes(encode(error_payload(ErrorCode.SERVER_FULL.value, message)))
    await ws.close(int(CloseCode.TRY_AGAIN), ErrorCode.SERVER_FULL.value)
    metrics.clients_dropped.inc("server_full")


async def serve_capped(ws: WebSocket, game: GameServer, count: str, limit: int, refusal: str,
                       session: Callable[[WebSocket, GameServer], Session]) -> None:
    """Run ``session(ws, game)`` while counting it in ``game.<count>`` — or, with ``limit`` of them open
    already, turn the connection away (``refuse_full`` saying ``refusal``)."""
    if getattr(game, count) >= limit:
        await refuse_full(ws, game.metrics, refusal)
        return
    setattr(game, count, getattr(game, count) + 1)
    try:
        await session(ws, game).run()
    finally:
        setattr(game, count, getattr(game, count) - 1)


#: Where the websocket protocol (``topowrestle.net.app.WebSocketProtocol``) puts its asyncio transport.
TRANSPORT_KEY = "topowrestle.transport"


class SendProgress:
    """Whether the peer is still taking what was written to it.

    Pending bytes are those written and not yet acknowledged by the peer's TCP: asyncio's write buffer
    plus the kernel's send queue (``TIOCOUTQ``, Linux; elsewhere the write buffer only). A peer that
    reads leaves nothing pending, or less than after the previous write; one that stopped reading
    leaves them growing once its receive buffer is full. ``stalled()`` — called before each write —
    is true after ``stall_s`` seconds without such progress.
    """

    def __init__(self, transport: asyncio.WriteTransport | None, stall_s: float,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self.transport, self.stall_s, self._clock = transport, stall_s, clock
        sock = transport.get_extra_info("socket") if transport is not None else None
        self._fd = sock.fileno() if sock is not None and hasattr(termios, "TIOCOUTQ") else None
        self._after_write = 0
        self._since = clock()

    def pending(self) -> int:
        """Bytes written to the peer and not yet acknowledged (0 without a transport)."""
        if self.transport is None or self.transport.is_closing():
            return 0
        queued = self.transport.get_write_buffer_size()
        if self._fd is not None:
            with contextlib.suppress(OSError):
                queued += struct.unpack("i", fcntl.ioctl(self._fd, termios.TIOCOUTQ, b"\0\0\0\0"))[0]
        return queued

    def stalled(self) -> bool:
        now, pending = self._clock(), self.pending()
        if pending == 0 or pending < self._after_write:
            self._since = now
        return now - self._since >= self.stall_s

    def written(self) -> None:
        self._after_write = self.pending()


async def write_outbox(ws: WebSocket, outbox: Outbox, settings: Settings, metrics: Metrics,
                       drop: Callable[[str], None]) -> None:
    """A connection's writer: drain ``outbox`` into ``ws`` until its close request (sent, then done) or
    the connection fails. A peer that takes nothing of what was written for ``send_stall_s``
    (``SendProgress``), or a send blocked that long, calls ``drop("too_slow")`` and stops."""
    progress = SendProgress(ws.scope.get(TRANSPORT_KEY), settings.send_stall_s)
    while True:
        item = await outbox.get()
        if isinstance(item, CloseRequest):
            with contextlib.suppress(Exception):
                await asyncio.wait_for(ws.close(item.code, item.reason), settings.close_timeout_s)
            return
        if progress.stalled():
            drop("too_slow")
            return
        kind, data = item
        try:
            # asyncio.timeout, not wait_for: on Python 3.11 wait_for swallows a cancel that arrives as its
            # (instant) send completes, and this writer would outlive its session, half-alive.
            async with asyncio.timeout(settings.send_stall_s):
                await ws.send_bytes(data)
        except TimeoutError:
            drop("too_slow")
            return
        except Exception: # any failure to write means the connection is gone
            return
        progress.written()
        metrics.messages_out.inc(kind)


class ClientSession:
    """A connection and the seat (or spectator place) it holds. Implements the match's ``Recipient``."""

    def __init__(self, websocket: WebSocket, server: GameServer) -> None:
        self.ws = websocket
        self.server = server
        self.settings = server.settings
        self.metrics = server.metrics
        self.outbox = Outbox(self.settings.outgoing_queue_len)
        self.rate = TokenBucket(self.settings.rate_per_s, self.settings.rate_burst)
        self.violations = TokenBucket(self.settings.violation_refill_per_s, self.settings.violation_burst)
        self.runner: MatchRunner | None = None
        self.seat: int | None = None
        self.left = False
        self._abort = asyncio.Event()

    # ------------------------------------------------------------------ Recipient
    def deliver(self, message: Outgoing) -> None:
        if message.encoded is None:
            message.encoded = encode(message.payload)  # once per message, shared by its recipients
        if message.kind == "snapshot":
            if self.outbox.put_snapshot(message.encoded):
                self.metrics.dropped_messages.inc("out", "snapshot_superseded")
        else:
            self._queue(message.encoded, message.payload["type"])

    def close(self, code: ErrorCode, message: str) -> None:
        """Send ``error(code)`` and close with the matching close code once queued messages are out."""
        self._send_error(code, message)
        self.outbox.close(int(CLOSE_FOR.get(code, CloseCode.NORMAL)), code.value)

    # ------------------------------------------------------------------ the connection
    async def run(self) -> None:
        """Serve the connection until it closes (either side) or is dropped."""
        await self.ws.accept()
        reader = asyncio.create_task(self._read(), name="ws-read")
        writer = asyncio.create_task(self._write(), name="ws-write")
        aborted = asyncio.create_task(self._abort.wait(), name="ws-abort")
        try:
            await asyncio.wait({reader, writer, aborted}, return_when=asyncio.FIRST_COMPLETED)
        finally:
            for task in (reader, writer, aborted):
                task.cancel()
            for task in (reader, writer, aborted):
                with contextlib.suppress(asyncio.CancelledError, Exception):
                    await task
            if self.runner is not None and not self.left:
                await self.runner.drop(self)
            if self._abort.is_set():
                # Dropped for not reading: try a close frame, but never wait on this client for long.
                with contextlib.suppress(Exception):
                    await asyncio.wait_for(self.ws.close(int(CloseCode.TOO_SLOW), ErrorCode.TOO_SLOW.value),
                                           self.settings.close_timeout_s)

    def _drop(self, reason: str) -> None:
        """Stop serving this client now, without waiting for it (it is not reading)."""
        if not self._abort.is_set():
            self.metrics.clients_dropped.inc(reason)
            self._abort.set()

    async def _write(self) -> None:
        await write_outbox(self.ws, self.outbox, self.settings, self.metrics, self._drop)

    async def _read(self) -> None:
        while True:
            try:
                # Back-pressure: replies to this client wait for it to read them (up to send_stall_s).
                async with asyncio.timeout(self.settings.send_stall_s):
                    await self.outbox.room()
            except TimeoutError:
                self._drop("too_slow")
                return
            try:
                if self.runner is None and not self.outbox.closing:
                    async with asyncio.timeout(self.settings.hello_timeout_s):
                        message = await self.ws.receive()
                else:
                    message = await self.ws.receive()
            except TimeoutError:
                self._refuse(JoinError(ErrorCode.JOIN_TIMEOUT, f"send join or resume within "
                                                                 f"{self.settings.hello_timeout_s:g} s"), None)
                continue
            if message["type"] == "websocket.disconnect":
                return
            if self.outbox.closing:
                continue  # closing: the rest of what the client says does not matter
            await self._handle(message)

    async def _handle(self, message: dict) -> None:
        data = message.get("bytes")
        if data is None:
            self._violation(ProtocolError(ErrorCode.NOT_BINARY, "frames must be binary msgpack"), None)
            return
        if not self.rate.take():
            self._violation(ProtocolError(ErrorCode.RATE_LIMITED, f"at most {self.settings.rate_per_s:g} "
                                                                      f"messages/s; this one was dropped"), None)
            return
        try:
            spec, msg = self.server.protocol.decode(data)
        except ProtocolError as violation:
            self._violation(violation, None)
            return
        self.metrics.messages_in.inc()
        if self.runner is None:
            if spec.hello:
                await self._hello(msg)
            else:
                self._refuse(JoinError(ErrorCode.NOT_JOINED, "send join or resume first"), spec.type,
                             close_code=CloseCode.BAD_HELLO)
            return
        self._dispatch(spec, msg)

    def _dispatch(self, spec: MessageSpec, msg: object) -> None:
        if spec.hello:
            self._violation(ProtocolError(ErrorCode.ALREADY_JOINED, "this connection already joined"), spec.type)
        elif isinstance(msg, Ping):
            self._reply({"type": "pong", "id": msg.id, "time": time.monotonic()})
        elif isinstance(msg, Leave):
            self.left = True
            task = asyncio.get_running_loop().create_task(self.runner.leave(self))
            task.add_done_callback(lambda _: self.outbox.close(int(CloseCode.NORMAL), "left"))
        elif self.seat is None:
            self._violation(ProtocolError(ErrorCode.READ_ONLY, "spectators cannot send intents"), spec.type)
        else:
            self.runner.submit(self, msg)  # a full queue drops it (counted by the runner)

    async def _hello(self, msg: Join | Resume) -> None:
        manager = self.server.manager
        try:
            if msg.protocol != PROTOCOL_VERSION:
                raise JoinError(ErrorCode.BAD_PROTOCOL, f"this server speaks protocol {PROTOCOL_VERSION}")
            if isinstance(msg, Join):
                runner = manager.get(msg.match)
                if runner is None:
                    raise JoinError(ErrorCode.MATCH_NOT_FOUND, f"there is no match {msg.match!r}")
                result = await runner.join(self, msg.role, msg.seat, msg.name)
                if result.token is not None:
                    manager.remember_token(result.token, runner.id)
            else:
                runner = manager.find_by_token(msg.token)
                if runner is None:
                    raise JoinError(ErrorCode.BAD_TOKEN, "this seat token is unknown, expired or forfeited")
                result = await runner.resume(self, msg.token)
        except JoinError as refusal:
            self.metrics.invalid_messages.inc(refusal.code.value)
            self._refuse(refusal, "join" if isinstance(msg, Join) else "resume")
            return
        self.runner, self.seat = runner, result.seat

    def _queue(self, data: bytes, kind: str) -> None:
        if not self.outbox.put_reliable(data, kind):
            self.metrics.dropped_messages.inc("out", "queue_full")
            self._drop("too_slow")

    def _reply(self, payload: dict) -> None:
        """A message for this connection only (pong, error)."""
        self._queue(encode(payload), payload["type"])

    # ------------------------------------------------------------------ errors
    def _send_error(self, code: ErrorCode, message: str, ref: str | None = None) -> None:
        self._reply(error_payload(code.value, message, ref))

    def _violation(self, violation: ProtocolError, ref: str | None) -> None:
        self.metrics.invalid_messages.inc(violation.code.value)
        if self.runner is None:
            self._refuse(violation, ref, close_code=CloseCode.BAD_HELLO)
            return
        self._send_error(violation.code, violation.message, ref)
        if not self.violations.take():
            self.metrics.clients_dropped.inc("abuse")
            self.close(ErrorCode.ABUSE, "too many invalid messages")

    def _refuse(self, refusal: GameError, ref: str | None, close_code: int | None = None) -> None:
        self._send_error(refusal.code, refusal.message, ref)
        code = close_code if close_code is not None else CLOSE_FOR.get(refusal.code, CloseCode.BAD_HELLO)
        self.outbox.close(int(code), refusal.code.value)
