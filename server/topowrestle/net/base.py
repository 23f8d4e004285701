"""What every websocket of the server shares: read → limit → decode → handle; write from a bounded outbox.

``SocketSession`` is the base of the game socket (``net.session.ClientSession``) and the posture
editor's (``net.editor.EditorSession``). Its reader enforces, in order, binary frames only, the
message-rate bucket and the schema (``Protocol.decode``, which also enforces the size limit); each
failure is a violation: answered with an ``error`` and paid from the violation budget — when that is
spent the connection is closed with 1008 (``ErrorCode.ABUSE``). A subclass says what a decoded
message does (``handle``), how long the reader waits for the next one (``receive_timeout``) and what
a violation costs before the client is trusted (``on_violation``).

The writer drains the outbox; a peer that takes nothing of what was written for ``send_stall_s``
(``SendProgress``: bytes written and not acknowledged by its TCP — the client stopped reading), a send
blocked that long, replies the reader cannot queue for that long (back-pressure: the reader waits for
``Outbox.room`` before it reads the next message, so a burst of pings cannot overflow the outbox) or
match events that overflow the outbox drop the client at once (``drop``): the session ends and a close
frame (4013) is tried without waiting on the client for long. Timeouts use ``asyncio.timeout``, not
``asyncio.wait_for``: on Python 3.11 ``wait_for`` swallows a cancel that arrives as its (instant)
await completes, and a task of a dropped session would live on, half-alive.

Sessions see the server only through what they are given (settings, metrics, a protocol): nothing
here imports the server object.
"""

from __future__ import annotations

import asyncio
import contextlib
import fcntl
import logging
import struct
import termios
import time
from collections.abc import Awaitable, Callable, Coroutine
from dataclasses import dataclass
from typing import Any

from starlette.websockets import WebSocket

from topowrestle.match.errors import CLOSE_FOR, CloseCode, ErrorCode, GameError, ProtocolError
from topowrestle.match.messages import error_payload
from topowrestle.match.metrics import Metrics
from topowrestle.match.settings import Settings
from topowrestle.net.limits import TokenBucket
from topowrestle.net.outbox import CloseRequest, Outbox
from topowrestle.net.protocol import MessageSpec, Ping, Protocol, encode

log = logging.getLogger("topowrestle.net")


@dataclass
class Slots:
    """A capped count of open sessions of one kind (game connections, editor sessions)."""

    limit: int
    open: int = 0

    def take(self) -> bool:
        """Count one more session, or False at ``limit``."""
        if self.open >= self.limit:
            return False
        self.open += 1
        return True

    def release(self) -> None:
        self.open -= 1


async def refuse_full(ws: WebSocket, metrics: Metrics, message: str) -> None:
    """Turn a connection away at a capacity limit: accept, ``error(server_full)``, close 1013."""
    await ws.accept()
    await ws.send_bytes(encode(error_payload(ErrorCode.SERVER_FULL.value, message)))
    await ws.close(int(CloseCode.TRY_AGAIN), ErrorCode.SERVER_FULL.value)
    metrics.clients_dropped.inc("server_full")


async def serve_capped(ws: WebSocket, slots: Slots, metrics: Metrics, refusal: str,
                       session: Callable[[], Awaitable[None]]) -> None:
    """Run ``session()`` while it holds one of ``slots`` — or, with all of them taken, turn the
    connection away (``refuse_full`` saying ``refusal``)."""
    if not slots.take():
        await refuse_full(ws, metrics, refusal)
        return
    try:
        await session()
    finally:
        slots.release()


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
                async with asyncio.timeout(settings.close_timeout_s):
                    await ws.close(item.code, item.reason)
            return
        if progress.stalled():
            drop("too_slow")
            return
        kind, data = item
        try:
            async with asyncio.timeout(settings.send_stall_s):
                await ws.send_bytes(data)
        except TimeoutError:
            drop("too_slow")
            return
        except Exception:  # any failure to write means the connection is gone
            return
        progress.written()
        metrics.messages_out.inc(kind)


class SocketSession:
    """One websocket: its outbox, its rate and violation buckets, the reader, the writer and the close.

    ``rate_per_s`` / ``rate_burst``: the inbound message bucket. Subclasses implement ``handle`` and
    may override ``receive_timeout``, ``on_violation``, ``opened``, ``closed`` and ``extra_tasks``.
    """

    def __init__(self, websocket: WebSocket, settings: Settings, metrics: Metrics, rate_per_s: float,
                 rate_burst: float) -> None:
        self.ws = websocket
        self.settings = settings
        self.metrics = metrics
        self.outbox = Outbox(settings.outgoing_queue_len)
        self.rate_per_s = rate_per_s
        self.rate = TokenBucket(rate_per_s, rate_burst)
        self.violations = TokenBucket(settings.violation_refill_per_s, settings.violation_burst)
        self._abort = asyncio.Event()

    # ------------------------------------------------------------------ to override
    @property
    def protocol(self) -> Protocol:
        """The decoder of this socket's messages."""
        raise NotImplementedError

    async def handle(self, spec: MessageSpec, msg: object) -> None:
        """A decoded message (a ``Ping`` is answered before this is called)."""
        raise NotImplementedError

    def receive_timeout(self) -> tuple[float, Callable[[], None]] | None:
        """(seconds, what to do when nothing arrived in them) for the next receive; None: wait forever."""
        return None

    def on_violation(self, violation: ProtocolError, ref: str | None) -> None:
        """Answer a violation with an ``error``; a spent budget closes the connection (1008)."""
        self.send_error(violation.code, violation.message, ref)
        if not self.violations.take():
            self.metrics.clients_dropped.inc("abuse")
            self.close(ErrorCode.ABUSE, "too many invalid messages")

    async def opened(self) -> None:
        """After the accept, before the first read."""

    async def closed(self) -> None:
        """After the reader, the writer and every extra task have ended."""

    def extra_tasks(self) -> dict[str, Coroutine[Any, Any, None]]:
        """Further coroutines that run with the reader and writer (name → coroutine); the first of all of
        them to end ends the session."""
        return {}

    # ------------------------------------------------------------------ the connection
    async def run(self) -> None:
        """Serve the connection until it closes (either side) or is dropped."""
        await self.ws.accept()
        await self.opened()
        coroutines = {"read": self._read(), "write": write_outbox(self.ws, self.outbox, self.settings,
                                                                   self.metrics, self.drop),
                      "abort": self._abort.wait(), **self.extra_tasks()}
        tasks = [asyncio.create_task(coro, name=f"ws-{name}") for name, coro in coroutines.items()]
        try:
            await asyncio.wait(tasks, return_when=asyncio.FIRST_COMPLETED)
        finally:
            for task in tasks:
                task.cancel()
            for task in tasks:
                with contextlib.suppress(asyncio.CancelledError, Exception):
                    await task
            await self.closed()
            if self._abort.is_set():
                # Dropped for not reading: try a close frame, but never wait on this client for long.
                with contextlib.suppress(Exception):
                    async with asyncio.timeout(self.settings.close_timeout_s):
                        await self.ws.close(int(CloseCode.TOO_SLOW), ErrorCode.TOO_SLOW.value)

    def drop(self, reason: str) -> None:
        """Stop serving this client now, without waiting for it (it is not reading)."""
        if not self._abort.is_set():
            self.metrics.clients_dropped.inc(reason)
            self._abort.set()

    async def _read(self) -> None:
        while True:
            try:  # back-pressure: replies to this client wait for it to read them (up to send_stall_s)
                async with asyncio.timeout(self.settings.send_stall_s):
                    await self.outbox.room()
            except TimeoutError:
                self.drop("too_slow")
                return
            timeout = None if self.outbox.closing else self.receive_timeout()
            if timeout is None:
                message = await self.ws.receive()
            else:
                seconds, on_timeout = timeout
                try:
                    async with asyncio.timeout(seconds):
                        message = await self.ws.receive()
                except TimeoutError:
                    on_timeout()
                    continue
            if message["type"] == "websocket.disconnect":
                return
            if self.outbox.closing:
                continue  # closing: the rest of what the client says does not matter
            await self._receive(message.get("bytes"))

    async def _receive(self, data: bytes | None) -> None:
        try:
            if data is None:
                raise ProtocolError(ErrorCode.NOT_BINARY, "frames must be binary msgpack")
            if not self.rate.take():
                raise ProtocolError(ErrorCode.RATE_LIMITED, f"at most {self.rate_per_s:g} messages/s; "
                                                            "this one was dropped")
            spec, msg = self.protocol.decode(data)
        except ProtocolError as violation:
            self.metrics.invalid_messages.inc(violation.code.value)
            self.on_violation(violation, None)
            return
        self.metrics.messages_in.inc()
        if isinstance(msg, Ping) and self.answers_ping():
            self.on_ping()
            self.reply({"type": "pong", "id": msg.id, "time": time.monotonic()})
            return
        await self.handle(spec, msg)

    def answers_ping(self) -> bool:
        """Whether a ``ping`` is answered now (the game socket answers only once joined)."""
        return True

    def on_ping(self) -> None:
        """A ``ping`` arrived and is being answered (the game socket starts its heartbeat check)."""

    # ------------------------------------------------------------------ outbound
    def queue(self, data: bytes, kind: str) -> None:
        """A reliable message; an outbox that overflows drops the client (it is not reading)."""
        if not self.outbox.put_reliable(data, kind):
            self.metrics.dropped_messages.inc("out", "queue_full")
            self.drop("too_slow")

    def reply(self, payload: dict) -> None:
        """A message for this connection only (pong, error, welcome)."""
        self.queue(encode(payload), payload["type"])

    def send_error(self, code: ErrorCode, message: str, ref: str | None = None) -> None:
        self.reply(error_payload(code.value, message, ref))

    def close(self, code: ErrorCode, message: str) -> None:
        """Send ``error(code)`` and close with the matching close code once queued messages are out."""
        self.send_error(code, message)
        self.outbox.close(int(CLOSE_FOR.get(code, CloseCode.NORMAL)), code.value)

    def refuse(self, refusal: GameError, ref: str | None, close_code: int | None = None) -> None:
        """Send ``error(refusal)`` and close with ``close_code`` (default: the refusal's, else 4001)."""
        self.send_error(refusal.code, refusal.message, ref)
        code = close_code if close_code is not None else CLOSE_FOR.get(refusal.code, CloseCode.BAD_HELLO)
        self.outbox.close(int(code), refusal.code.value)
