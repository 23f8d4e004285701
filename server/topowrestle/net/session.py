"""The game websocket (``WS /ws``): one connection and the seat (or spectator place) it holds.

Thin on purpose: the session knows the protocol and the per-client limits, never the rules. The
reader, the limits, the violation budget, the writer and the close are ``SocketSession``'s
(``net.base``). Before join/resume the client gets no slack: any invalid or other message ends the
connection (4001), and nothing received for ``hello_timeout_s`` ends it too (4000). Once joined,
intents go to the match's runner; a dropped player's seat is held by the match for a resume. A
client that has pinged once is on a heartbeat: nothing from it for ``heartbeat_timeout_s`` drops it
at once (the seat is held, the match pauses for both), without waiting for TCP to notice.

The session sees the server through two narrow interfaces: ``protocol()`` (the decoder in service,
replaced after an FSM rebuild) and a ``MatchDirectory`` (find a match, remember a seat token).
"""

from __future__ import annotations

import asyncio
import logging
from collections.abc import Callable
from typing import Protocol, cast

from starlette.websockets import WebSocket

from topowrestle.match.errors import CloseCode, ErrorCode, JoinError, ProtocolError
from topowrestle.match.intents import Intent
from topowrestle.match.messages import Outgoing
from topowrestle.match.metrics import Metrics
from topowrestle.match.runner import MatchRunner
from topowrestle.match.settings import Settings
from topowrestle.match.views import PROTOCOL_VERSION
from topowrestle.net.base import SocketSession
from topowrestle.net.protocol import Join, Leave, MessageSpec, Resume, encode
from topowrestle.net.protocol import Protocol as Decoder

log = logging.getLogger("topowrestle.net")


class MatchDirectory(Protocol):
    """What a game session needs of the match registry (``MatchManager``)."""

    def get(self, match_id: str) -> MatchRunner | None: ...

    def find_by_token(self, token: str) -> MatchRunner | None: ...

    def remember_token(self, token: str, match_id: str) -> None: ...


class ClientSession(SocketSession):
    """A connection and the seat (or spectator place) it holds. Implements the match's ``Recipient``."""

    def __init__(self, websocket: WebSocket, settings: Settings, metrics: Metrics, protocol: Callable[[], Decoder],
                 matches: MatchDirectory) -> None:
        super().__init__(websocket, settings, metrics, settings.rate_per_s, settings.rate_burst)
        self._protocol = protocol
        self.matches = matches
        self.runner: MatchRunner | None = None
        self.seat: int | None = None
        self.left = False
        self.heartbeat = False  # the client pings: its silence for heartbeat_timeout_s means it is gone

    @property
    def protocol(self) -> Decoder:
        return self._protocol()

    # ------------------------------------------------------------------ Recipient
    def deliver(self, message: Outgoing) -> None:
        if message.encoded is None:
            message.encoded = encode(message.payload)  # once per message, shared by its recipients
        if message.kind == "snapshot":
            if self.outbox.put_snapshot(message.encoded):
                self.metrics.dropped_messages.inc("out", "snapshot_superseded")
        else:
            self.queue(message.encoded, message.payload["type"])

    # ------------------------------------------------------------------ SocketSession
    async def closed(self) -> None:
        if self.runner is not None and not self.left:
            await self.runner.drop(self)

    def receive_timeout(self) -> tuple[float, Callable[[], None]] | None:
        if self.runner is not None:
            # The application heartbeat (protocol.md §3): a client that pings is expected to go on doing
            # so; silence means a dead link, found in heartbeat_timeout_s rather than when TCP notices.
            return (self.settings.heartbeat_timeout_s, lambda: self.drop("silent")) if self.heartbeat else None
        seconds = self.settings.hello_timeout_s
        return seconds, lambda: self.refuse(JoinError(ErrorCode.JOIN_TIMEOUT, f"send join or resume within "
                                                                               f"{seconds:g} s"), None)

    def answers_ping(self) -> bool:
        return self.runner is not None

    def on_ping(self) -> None:
        self.heartbeat = True

    def on_violation(self, violation: ProtocolError, ref: str | None) -> None:
        if self.runner is None:
            self.refuse(violation, ref, close_code=CloseCode.BAD_HELLO)
        else:
            super().on_violation(violation, ref)

    async def handle(self, spec: MessageSpec, msg: object) -> None:
        if self.runner is None:
            if isinstance(msg, Join | Resume):  # spec.hello
                await self._hello(msg)
            else:
                self.refuse(JoinError(ErrorCode.NOT_JOINED, "send join or resume first"), spec.type,
                            close_code=CloseCode.BAD_HELLO)
            return
        self._dispatch(spec, msg)

    def _dispatch(self, spec: MessageSpec, msg: object) -> None:
        assert self.runner is not None
        if spec.hello:
            self.on_violation(ProtocolError(ErrorCode.ALREADY_JOINED, "this connection already joined"), spec.type)
        elif isinstance(msg, Leave):
            self.left = True
            task = asyncio.get_running_loop().create_task(self.runner.leave(self))
            task.add_done_callback(lambda _: self.outbox.close(int(CloseCode.NORMAL), "left"))
        elif self.seat is None:
            self.on_violation(ProtocolError(ErrorCode.READ_ONLY, "spectators cannot send intents"), spec.type)
        else:
            # Not hello, leave or ping: the decoder built an intent. A full queue drops it (counted by the runner).
            self.runner.submit(self, cast(Intent, msg))

    async def _hello(self, msg: Join | Resume) -> None:
        manager = self.matches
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
            self.refuse(refusal, "join" if isinstance(msg, Join) else "resume")
            return
        self.runner, self.seat = runner, result.seat
