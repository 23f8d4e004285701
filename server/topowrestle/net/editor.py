"""The posture editor's websocket (``WS /ws/editor``, shared/protocol.md §10): draft in, solved posture out.

A session is its own little world: its ``EditorSolver`` (a private ``Duel``) is never shared with a
match or another session, so editing cannot touch a running match. The client sends ``draft``
messages (placement + tangles, validated like a move file); the session solves the newest draft at
``editor_hz`` frames per second, each frame stepping the builder's 60 Hz ticks for its share of real
time in the editor thread pool (off the event loop; each tick takes its turn at the server's tick gate,
like a match tick), and streams ``editor_frame`` messages, a newer frame replacing an unsent one. Once
the draft's posture has settled, solving stops until the next change.

Limits: at most ``max_editor_sessions`` sessions (more: ``server_full``, close 1013); inbound messages
≤ ``max_message_bytes`` and ``editor_rate_per_s`` per second, invalid ones answered with ``error`` and
counted against the violation budget (spent: close 1008); nothing received for ``editor_idle_s``:
``idle``, close 4014.
"""

from __future__ import annotations

import asyncio
import contextlib
import functools
import logging
import math
import time
from dataclasses import dataclass
from typing import TYPE_CHECKING

from starlette.websockets import WebSocket

from topowrestle import __version__
from topowrestle.control.moves import RELATIONS, Move
from topowrestle.editor.library import SIGMA, parse_draft
from topowrestle.editor.solver import SETTLE_TICKS, EditorSolver
from topowrestle.fsm.relation import ENGAGE_DISTANCE
from topowrestle.fsm.solve import DT
from topowrestle.match.errors import CLOSE_FOR, CloseCode, ErrorCode, ProtocolError
from topowrestle.match.game import PROTOCOL_VERSION
from topowrestle.match.messages import error_payload
from topowrestle.match.runner import taking_turns
from topowrestle.match.settings import Settings
from topowrestle.net.limits import TokenBucket
from topowrestle.net.outbox import Outbox
from topowrestle.net.protocol import FieldSpec, MessageSpec, Ping, Protocol, encode, ping_spec
from topowrestle.net.session import write_outbox

if TYPE_CHECKING:
    from topowrestle.body import Skeleton
    from topowrestle.net.server import GameServer

log = logging.getLogger("topowrestle.net")

EDITOR_WS_PATH = "/ws/editor"
MAX_TANGLES = 6
SEQ_MAX = 2**31 - 1


@dataclass(frozen=True, slots=True)
class Draft:
    seq: int
    move: Move
    selected: int


@dataclass(frozen=True, slots=True)
class Reset:
    pass


def editor_messages(skeleton: Skeleton) -> list[MessageSpec]:
    """Every client → server message of the posture editor."""
    return [
        MessageSpec("draft", "the move being edited; the server solves the newest one", {
            "seq": FieldSpec("int", "the client's revision number, echoed in editor_frame.seq", lo=0, hi=SEQ_MAX),
            "move": FieldSpec("map", "{start: {relation, distance}, tangles: [{attacker, defender, writhe, center, "
                                     "density}]} as in a move file", parse=lambda v: parse_draft(v, skeleton)),
            "selected": FieldSpec("int", "the tangle whose writhe matrix editor_frame carries", required=False,
                                  default=0, lo=0, hi=MAX_TANGLES - 1),
        }, lambda v: Draft(v["seq"], v["move"], v["selected"])),
        MessageSpec("reset", "solve the draft again from its start placement", {}, lambda v: Reset()),
        ping_spec(),
    ]


def editor_info(settings: Settings, skeleton: Skeleton) -> dict:
    """What an editor needs to build its controls: chains and their segment counts, relations and every
    slider's range (the move validator's), the rates. Sent in ``editor_welcome`` and ``GET /api/editor``."""
    return {
        "protocol": PROTOCOL_VERSION, "server_version": __version__, "ws": EDITOR_WS_PATH,
        "editor_hz": settings.editor_hz, "tick_hz": 1.0 / DT, "settle_ticks": SETTLE_TICKS,
        "chains": {name: len(segments) for name, segments in skeleton.chains.items()},
        "relations": list(RELATIONS),
        "ranges": {"distance": [0.2, ENGAGE_DISTANCE], "writhe": [-3.0, 3.0], "center": [-0.5, 0.5],
                   "density": [-math.pi / 4, math.pi / 4], "sigma": SIGMA, "tangles": [1, MAX_TANGLES]},
        "limits": {"max_message_bytes": settings.max_message_bytes, "rate_per_s": settings.editor_rate_per_s,
                   "idle_s": settings.editor_idle_s},
    }


class EditorSession:
    """One ``/ws/editor`` connection and its private solver."""

    def __init__(self, websocket: WebSocket, server: GameServer) -> None:
        self.ws = websocket
        self.server = server
        self.settings = settings = server.settings
        self.metrics = server.metrics
        self.skeleton = server.logic.skeleton
        self.protocol: Protocol = server.editor_protocol
        self.outbox = Outbox(settings.outgoing_queue_len)
        self.rate = TokenBucket(settings.editor_rate_per_s, settings.editor_rate_per_s)
        self.violations = TokenBucket(settings.violation_refill_per_s, settings.violation_burst)
        self.solver = EditorSolver(self.skeleton, settings.solver)
        self.pending: Draft | None = None
        self.reset_asked = False
        self._wake = asyncio.Event()
        self._abort = asyncio.Event()

    async def run(self) -> None:
        await self.ws.accept()
        self._reply({"type": "editor_welcome", **editor_info(self.settings, self.skeleton)})
        tasks = [asyncio.create_task(coro, name=f"editor-{kind}") for kind, coro in (
            ("read", self._read()), ("write", write_outbox(self.ws, self.outbox, self.settings, self.metrics,
                                                           self._drop)),
            ("solve", self._solve_forever()), ("abort", self._abort.wait()))]
        try:
            await asyncio.wait(tasks, return_when=asyncio.FIRST_COMPLETED)
        finally:
            for task in tasks:
                task.cancel()
            for task in tasks:
                with contextlib.suppress(asyncio.CancelledError, Exception):
                    await task

    def _drop(self, reason: str) -> None:
        self.metrics.clients_dropped.inc(reason)
        self._abort.set()

    # ------------------------------------------------------------------ inbound
    async def _read(self) -> None:
        while True:
            try:  # replies wait for the client to read them (as in ClientSession._read)
                async with asyncio.timeout(self.settings.send_stall_s):
                    await self.outbox.room()
            except TimeoutError:
                self._drop("too_slow")
                return
            try:  # asyncio.timeout, not wait_for (which may swallow this task's cancel on Python 3.11)
                async with asyncio.timeout(self.settings.editor_idle_s):
                    message = await self.ws.receive()
            except TimeoutError:
                self._close(ErrorCode.IDLE, f"nothing received for {self.settings.editor_idle_s:g} s")
                continue
            if message["type"] == "websocket.disconnect":
                return
            if not self.outbox.closing:
                self._handle(message.get("bytes"))

    def _handle(self, data: bytes | None) -> None:
        try:
            if data is None:
                raise ProtocolError(ErrorCode.NOT_BINARY, "frames must be binary msgpack")
            if not self.rate.take():
                raise ProtocolError(ErrorCode.RATE_LIMITED, f"at most {self.settings.editor_rate_per_s:g} "
                                                            "messages/s; this one was dropped")
            _, msg = self.protocol.decode(data)
        except ProtocolError as violation:
            self.metrics.invalid_messages.inc(violation.code.value)
            self._reply(error_payload(violation.code.value, violation.message))
            if not self.violations.take():
                self.metrics.clients_dropped.inc("abuse")
                self._close(ErrorCode.ABUSE, "too many invalid messages")
            return
        self.metrics.messages_in.inc()
        if isinstance(msg, Ping):
            self._reply({"type": "pong", "id": msg.id, "time": time.monotonic()})
            return
        if isinstance(msg, Draft):
            self.pending = msg  # only the newest draft matters: the solver picks it up at its next frame
        elif isinstance(msg, Reset):
            self.reset_asked = True
        self._wake.set()

    # ------------------------------------------------------------------ solving
    async def _solve_forever(self) -> None:
        loop = asyncio.get_running_loop()
        period = 1.0 / self.settings.editor_hz
        ticks = max(1, round(period / DT))  # builder ticks per frame: the solve runs in real time
        deadline = loop.time()
        while True:
            if self.pending is None and not self.reset_asked and (self.solver.move is None or self.solver.settled):
                self._wake.clear()
                await self._wake.wait()
                deadline = loop.time()
            if self.pending is not None:
                draft, self.pending = self.pending, None
                self.solver.set_draft(draft.move, draft.selected, draft.seq)
            if self.reset_asked:
                self.reset_asked = False
                self.solver.reset()
            if self.solver.move is None:
                continue  # a reset before any draft: nothing to solve yet
            try:
                frame = await loop.run_in_executor(self.server.editor_executor, self._step, ticks)
            except Exception:  # the session ends (its socket closes); the server and other sessions go on
                log.exception("posture editor: solving the draft failed")
                raise
            self.outbox.put_snapshot(encode(frame))
            deadline += period
            await asyncio.sleep(max(0.0, deadline - loop.time()))

    def _step(self, ticks: int) -> dict:
        """In an editor thread: advance the solve and build the frame (the solver is this session's own)."""
        turn = functools.partial(taking_turns, self.server.manager.tick_gate, self.settings.tick_gate_wait_s)
        self.solver.advance(ticks, turn)
        return self.solver.frame()

    # ------------------------------------------------------------------ outbound
    def _reply(self, payload: dict) -> None:
        if not self.outbox.put_reliable(encode(payload), payload["type"]):
            self._drop("too_slow")

    def _close(self, code: ErrorCode, message: str) -> None:
        self._reply(error_payload(code.value, message))
        self.outbox.close(int(CLOSE_FOR.get(code, CloseCode.NORMAL)), code.value)
