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
import logging
import math
from collections.abc import Callable, Coroutine
from concurrent.futures import Executor
from contextlib import AbstractContextManager
from dataclasses import dataclass
from typing import Any

import numpy as np
from starlette.websockets import WebSocket

from topowrestle import __version__
from topowrestle.body import Skeleton
from topowrestle.control import move_format
from topowrestle.control.moves import Move
from topowrestle.control.postures import MAX_REACH, MIN_WRITHE, DesignedPosture, PostureError, parse_designed_posture
from topowrestle.editor.library import SIGMA, parse_draft
from topowrestle.editor.solver import MODES, SETTLE_TICKS, TOLERANCE, EditorSolver
from topowrestle.fsm.relation import ENGAGE_DISTANCE
from topowrestle.fsm.solve import DT
from topowrestle.match.errors import ErrorCode
from topowrestle.match.metrics import Metrics
from topowrestle.match.settings import Settings
from topowrestle.match.views import PROTOCOL_VERSION
from topowrestle.net.base import SocketSession
from topowrestle.net.protocol import FieldSpec, MessageSpec, Protocol, ProtocolError, encode, ping_spec

log = logging.getLogger("topowrestle.net")

EDITOR_WS_PATH = "/ws/editor"
MAX_TANGLES = move_format.TANGLES[1]
SEQ_MAX = 2**31 - 1


@dataclass(frozen=True, slots=True)
class Draft:
    seq: int
    move: Move
    selected: int
    mode: str = "tune"


@dataclass(frozen=True, slots=True)
class Reset:
    pass


@dataclass(frozen=True, slots=True)
class PoseDrag:
    wrestler: int  # 0 attacker, 1 defender
    drag: int
    segment: int
    fraction: float
    target: tuple[float, float, float]


@dataclass(frozen=True, slots=True)
class PoseRelease:
    wrestler: int
    drag: int


@dataclass(frozen=True, slots=True)
class LoadPosture:
    posture: DesignedPosture


@dataclass(frozen=True, slots=True)
class Place:
    x: float
    y: float
    yaw: float


#: Wire names of the two wrestlers in pose messages (their indices in the editor's Duel).
WRESTLERS = ("attacker", "defender")
#: How far from the defender the attacker may be placed (m, each of x and y): ``postures.MAX_REACH``.
PLACE_EXTENT = MAX_REACH


def editor_messages(skeleton: Skeleton, settings: Settings) -> list[MessageSpec]:
    """Every client → server message of the posture editor."""
    ext = settings.arena_half_extent_m
    wrestler = FieldSpec("choice", "whose segment: attacker or defender", choices=WRESTLERS)
    drag = FieldSpec("int", "the client's id for this drag (one per pointer)", lo=0, hi=settings.max_drags - 1)
    return [
        MessageSpec("draft", "the move being edited; the server solves the newest one", {
            "seq": FieldSpec("int", "the client's revision number, echoed in editor_frame.seq", lo=0, hi=SEQ_MAX),
            "move": FieldSpec("map", "{start: {relation, distance}, tangles: [{attacker, defender, writhe, center, "
                                     "density}]} as in a move file", parse=lambda v: parse_draft(v, skeleton)),
            "selected": FieldSpec("int", "the tangle whose writhe matrix editor_frame carries", required=False,
                                  default=0, lo=0, hi=MAX_TANGLES - 1),
            "mode": FieldSpec("choice", "tune: the attacker QP tracks the tangles; pose: the user drags both "
                                        "wrestlers and the tangles only name the chosen pairs",
                              required=False, default="tune", choices=MODES),
        }, lambda v: Draft(v["seq"], v["move"], v["selected"], v["mode"])),
        MessageSpec("reset", "solve the draft again from its start placement (unposed)", {}, lambda v: Reset()),
        MessageSpec("pose_drag", "start or move a drag of either wrestler's segment (the match's drag IK)", {
            "wrestler": wrestler, "drag": drag,
            "segment": FieldSpec("int", "segment index in skeleton.segments", lo=0, hi=skeleton.n_segments - 1,
                                 range_code=ErrorCode.UNKNOWN_SEGMENT),
            "fraction": FieldSpec("number", "where along the segment, 0 start … 1 end", lo=0.0, hi=1.0),
            "target": FieldSpec("vec3", "world point the segment point is pulled toward, metres (the defender "
                                        "stands at the origin facing +x)",
                                bounds=((-ext, ext), (-ext, ext), (settings.arena_floor_m, settings.arena_ceiling_m))),
        }, lambda v: PoseDrag(WRESTLERS.index(v["wrestler"]), v["drag"], v["segment"], v["fraction"], v["target"])),
        MessageSpec("pose_release", "let go of a drag (the limb stays where it is)", {"wrestler": wrestler,
                                                                                       "drag": drag},
                    lambda v: PoseRelease(WRESTLERS.index(v["wrestler"]), v["drag"])),
        MessageSpec("place", "move and turn the attacker, its pose kept (defender's root frame)", {
            "x": FieldSpec("number", "pelvis x, metres forward of the defender's", lo=-PLACE_EXTENT, hi=PLACE_EXTENT),
            "y": FieldSpec("number", "pelvis y, metres to the defender's left", lo=-PLACE_EXTENT, hi=PLACE_EXTENT),
            "yaw": FieldSpec("number", "heading relative to the defender's, radians", lo=-math.pi, hi=math.pi),
        }, lambda v: Place(v["x"], v["y"], v["yaw"])),
        MessageSpec("load_posture", "put both bodies into a saved move's designed posture (to edit it again)", {
            "posture": FieldSpec("map", "a designed_posture object as in a move file",
                                 parse=lambda v: parse_designed_posture(v, skeleton)),
        }, lambda v: LoadPosture(v["posture"])),
        ping_spec(),
    ]


def editor_info(settings: Settings, skeleton: Skeleton) -> dict:
    """What an editor needs to build its controls: the move format (``move_format.spec``: name rules,
    relations, chains and their segment counts, ranges), every slider's range as a draft allows it
    (the format's, the distance up to the FSM's engage distance, σ), the rates. Sent in
    ``editor_welcome`` and ``GET /api/editor``."""
    spec = move_format.spec(skeleton)
    return {
        "protocol": PROTOCOL_VERSION, "server_version": __version__, "ws": EDITOR_WS_PATH,
        "editor_hz": settings.editor_hz, "tick_hz": 1.0 / DT, "settle_ticks": SETTLE_TICKS,
        "tolerance": TOLERANCE, "modes": list(MODES), "wrestlers": list(WRESTLERS), "max_drags": settings.max_drags,
        "place_extent": PLACE_EXTENT, "tangled_writhe": MIN_WRITHE,
        "format": spec, "chains": spec["chains"], "relations": spec["relations"],
        "ranges": {**spec["ranges"], "distance": [move_format.DISTANCE[0], ENGAGE_DISTANCE], "sigma": SIGMA},
        "limits": {"max_message_bytes": settings.max_message_bytes, "rate_per_s": settings.editor_rate_per_s,
                   "idle_s": settings.editor_idle_s, "arena_half_extent_m": settings.arena_half_extent_m,
                   "arena_floor_m": settings.arena_floor_m, "arena_ceiling_m": settings.arena_ceiling_m},
    }


@dataclass(frozen=True)
class EditorServices:
    """What an editor session needs of its server: the skeleton, the editor's decoder, the thread pool
    its solves run in, and ``turn`` — a context manager entered around each solver tick (the server's
    tick gate, so editor ticks take turns with match ticks instead of fighting them for the GIL)."""

    skeleton: Skeleton
    protocol: Protocol
    executor: Executor
    turn: Callable[[], AbstractContextManager[object]]


class EditorSession(SocketSession):
    """One ``/ws/editor`` connection and its private solver."""

    def __init__(self, websocket: WebSocket, settings: Settings, metrics: Metrics, services: EditorServices) -> None:
        super().__init__(websocket, settings, metrics, settings.editor_rate_per_s, settings.editor_rate_per_s)
        self.services = services
        self.skeleton = services.skeleton
        self.solver = EditorSolver(self.skeleton, settings.solver)
        self.pending: Draft | None = None
        self.reset_asked = False
        #: Pose messages received since the last frame, applied in order before the next one (between
        #: solves: the solver is never touched while its thread steps it). Newer moves of one drag
        #: replace older ones; a burst beyond ``MAX_POSE_QUEUE`` keeps the newest.
        self.pose_queue: list[PoseDrag | PoseRelease | Place | LoadPosture] = []
        self._wake = asyncio.Event()

    # ------------------------------------------------------------------ SocketSession
    @property
    def protocol(self) -> Protocol:
        return self.services.protocol

    async def opened(self) -> None:
        self.reply({"type": "editor_welcome", **editor_info(self.settings, self.skeleton)})

    def extra_tasks(self) -> dict[str, Coroutine[Any, Any, None]]:
        return {"solve": self._solve_forever()}

    def receive_timeout(self) -> tuple[float, Callable[[], None]]:
        seconds = self.settings.editor_idle_s
        return seconds, lambda: self.close(ErrorCode.IDLE, f"nothing received for {seconds:g} s")

    async def handle(self, spec: MessageSpec, msg: object) -> None:
        if isinstance(msg, Draft):
            self.pending = msg  # only the newest draft matters: the solver picks it up at its next frame
        elif isinstance(msg, Reset):
            self.reset_asked = True
            self.pose_queue.clear()  # a reset undoes the pose anyway
        elif isinstance(msg, PoseDrag | PoseRelease | Place | LoadPosture):
            if isinstance(msg, PoseDrag | Place):  # only the newest target of a drag / placement matters
                self.pose_queue = [m for m in self.pose_queue if not _supersedes(msg, m)]
            self.pose_queue = [*self.pose_queue, msg][-MAX_POSE_QUEUE:]
        self._wake.set()

    def _apply_pose(self) -> None:
        """Apply the queued pose messages (before a frame's solve, on the event loop). One the solver
        refuses — no draft yet, a placement inside the defender — is answered with an ``error`` saying
        why (``bad_field``, a violation like any invalid field) and the session goes on."""
        queue, self.pose_queue = self.pose_queue, []
        for msg in queue:
            try:
                if self.solver.move is None:
                    raise ValueError("send a draft first: there is nothing to pose yet")
                if isinstance(msg, PoseDrag):
                    self.solver.drag(msg.wrestler, msg.drag, msg.segment, msg.fraction, np.array(msg.target))
                elif isinstance(msg, PoseRelease):
                    self.solver.release(msg.wrestler, msg.drag)
                elif isinstance(msg, LoadPosture):
                    self.solver.load(msg.posture)
                else:
                    self.solver.place(msg.x, msg.y, msg.yaw)
            except (ValueError, PostureError) as exc:  # PostureError is a ValueError; named for the reader
                kind = {PoseDrag: "pose_drag", PoseRelease: "pose_release", Place: "place",
                        LoadPosture: "load_posture"}[type(msg)]
                self.on_violation(ProtocolError(ErrorCode.BAD_FIELD, f"{kind}: {exc}"), None)

    # ------------------------------------------------------------------ solving
    async def _solve_forever(self) -> None:
        loop = asyncio.get_running_loop()
        period = 1.0 / self.settings.editor_hz
        ticks = max(1, round(period / DT))  # builder ticks per frame: the solve runs in real time
        deadline = loop.time()
        while True:
            if self.pending is None and not self.reset_asked and not self.pose_queue \
                    and (self.solver.move is None or self.solver.stopped):
                self._wake.clear()
                await self._wake.wait()
                deadline = loop.time()
            if self.pending is not None:
                draft, self.pending = self.pending, None
                self.solver.set_draft(draft.move, draft.selected, draft.seq, draft.mode)
            if self.reset_asked:
                self.reset_asked = False
                self.solver.reset()
            if self.pose_queue:
                self._apply_pose()
            if self.solver.move is None:
                continue  # a reset before any draft: nothing to solve yet
            try:
                frame = await loop.run_in_executor(self.services.executor, self._step, ticks)
            except Exception:  # the session ends (its socket closes); the server and other sessions go on
                log.exception("posture editor: solving the draft failed")
                raise
            self.outbox.put_snapshot(encode(frame))
            deadline += period
            await asyncio.sleep(max(0.0, deadline - loop.time()))

    def _step(self, ticks: int) -> dict:
        """In an editor thread: advance the solve and build the frame (the solver is this session's own)."""
        self.solver.advance(ticks, self.services.turn)
        return self.solver.frame()


#: Pose messages kept between two frames at most (the rate limit allows ~2 per frame).
MAX_POSE_QUEUE = 16


def _supersedes(new: PoseDrag | Place, old: PoseDrag | PoseRelease | Place | LoadPosture) -> bool:
    """Whether queued ``old`` is made pointless by ``new``: a later target of the same drag (same
    segment), or a later placement."""
    if isinstance(new, Place):
        return isinstance(old, Place)
    return isinstance(old, PoseDrag) and (old.wrestler, old.drag, old.segment) == (new.wrestler, new.drag, new.segment)
