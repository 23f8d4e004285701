"""Recording matches while they run: a per-match recorder fed after each tick, one writer thread.

The tick never waits on a disk. A ``MatchRecorder`` is the match's observer
(``topowrestle.match.runner.Observer``): after a tick the runner hands it the messages the tick sent
to everyone or to the spectators, and it only appends references to them to a bounded buffer (no
encoding, no I/O). Each match played — ``match_started`` to ``match_over`` — is one replay; the
frames are the spectators' snapshots (snapshot rate), the events every event sent to everyone.

The ``ReplayWriter`` thread wakes every ``replay_flush_s``, drains each recorder's buffer, quantises
and compresses what it took (``codec``), and writes it in one SQLite transaction per match. So a
killed server keeps every match that ended and the running ones up to their last flush.

Failures cost a recording, never a match: a buffer that fills (the writer is stuck behind a slow
disk) drops new frames, counted in ``topowrestle_replay_frames_dropped_total``; a write that fails is
logged (at most once per ``LOG_INTERVAL_S``) and counted in ``topowrestle_replay_write_failures_total``,
and what it held is lost; the writer and the match go on.
"""

from __future__ import annotations

import logging
import sqlite3
import threading
import time
from collections import deque
from dataclasses import dataclass, field

import numpy as np

from topowrestle.match.messages import Outgoing
from topowrestle.match.metrics import Metrics
from topowrestle.replay.codec import HUD_FIELDS, Frame, Quantiser, encode_chunk
from topowrestle.replay.store import ReplayStore, Retention, connect, transaction

log = logging.getLogger("topowrestle.replay")

LOG_INTERVAL_S = 10.0
#: Events that name a move the match used (the listing's "moves used").
MOVE_EVENTS = ("move_started", "move_switched")


@dataclass
class _Item:
    kind: str  # "start" | "frame" | "event" | "end"
    payload: dict | None
    wall: float = 0.0


@dataclass
class _Replay:
    """The writer's view of one replay being written (touched only by the writer thread)."""

    replay_id: int
    seq: int = 0
    event_seq: int = 0
    first_tick: int | None = None
    moves: list[str] = field(default_factory=list)
    players: list = field(default_factory=list)


class MatchRecorder:
    """One match's recording buffer. ``observe`` runs on the event loop after a tick; ``drain`` on the writer."""

    def __init__(self, writer: ReplayWriter, match_id: str, buffer_frames: int) -> None:
        self.writer = writer
        self.match_id = match_id
        self.buffer_frames = buffer_frames
        self._items: deque[_Item] = deque()
        self._frames = 0  # frames in _items (events, starts and ends are few and always kept)
        self._lock = threading.Lock()
        self.recording = False
        self.closed = False

    def observe(self, message: Outgoing) -> None:
        """One message the match sent (audience everyone or spectators): keep what a replay needs. Never
        raises: a message it cannot read costs the recording (counted), not the match's loop."""
        try:
            self._observe(message)
        except Exception:
            self.writer.write_failures.inc()
            log.exception("replay of match %s: a message could not be recorded", self.match_id)

    def _observe(self, message: Outgoing) -> None:
        payload = message.payload
        kind = payload.get("type")
        if kind == "snapshot":
            if self.recording and message.to == "spectators":
                self._push(_Item("frame", payload))
        elif kind == "event":
            event = payload.get("kind")
            if event == "match_started":
                if self.recording:  # (a new match without an end: close the old one first)
                    self._push(_Item("end", None))
                self.recording = True
                self._push(_Item("start", payload, time.time()))
            elif self.recording:
                self._push(_Item("event", payload))
                if event == "match_over":
                    self._push(_Item("end", payload, time.time()))
                    self.recording = False

    def close(self) -> None:
        """The match is gone: a replay still recording ends without a result."""
        if self.recording:
            self._push(_Item("end", None, time.time()))
            self.recording = False
        self.closed = True

    def _push(self, item: _Item) -> None:
        with self._lock:
            if item.kind == "frame":
                if self._frames >= self.buffer_frames:
                    self.writer.frames_dropped.inc()
                    return
                self._frames += 1
            self._items.append(item)

    def drain(self) -> list[_Item]:
        with self._lock:
            items, self._items, self._frames = list(self._items), deque(), 0
        return items


class ReplayWriter:
    """The thread that writes every recorder's buffer to the ``ReplayStore`` once per ``flush_s``."""

    def __init__(self, store: ReplayStore, dof_names: tuple[str, ...], tick_hz: float, snapshot_hz: float,
                 retention: Retention, metrics: Metrics, flush_s: float = 1.0, buffer_frames: int = 900,
                 rules: dict | None = None) -> None:
        self.store = store
        self.rules = rules or {}  # the welcome's rules, stored with each replay (the viewer's HUD needs them)
        self.quantiser = Quantiser(dof_names)
        self.tick_hz, self.snapshot_hz = tick_hz, snapshot_hz
        self.retention = retention
        self.flush_s = flush_s
        self.buffer_frames = buffer_frames
        self.frames_dropped = metrics.counter("topowrestle_replay_frames_dropped_total",
                                              "Replay frames dropped because a recording buffer was full.")
        self.write_failures = metrics.counter("topowrestle_replay_write_failures_total",
                                              "Replay writes that failed (logged; the match went on).")
        self.frames_written = metrics.counter("topowrestle_replay_frames_written_total", "Replay frames stored.")
        self.bytes_written = metrics.counter("topowrestle_replay_bytes_written_total",
                                             "Compressed replay frame bytes stored.")
        self._recorders: dict[MatchRecorder, _Replay | None] = {}
        self._lock = threading.Lock()
        self._wake = threading.Event()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._conn: sqlite3.Connection | None = None
        self._last_log = -LOG_INTERVAL_S
        self.flushes = 0

    # ------------------------------------------------------------------ lifecycle (event loop)
    def recorder(self, match_id: str) -> MatchRecorder:
        """A new match's recorder, registered with this writer."""
        rec = MatchRecorder(self, match_id, self.buffer_frames)
        with self._lock:
            self._recorders[rec] = None
        return rec

    def start(self) -> None:
        """Open the writer's connection, mark what a killed predecessor left running, prune, start the thread."""
        try:
            conn = connect(self.store.path)
            try:
                with transaction(conn):
                    interrupted = self.store.mark_interrupted(conn)
                    pruned = self.store.prune(conn, self.retention)
            finally:
                conn.close()
        except sqlite3.Error as exc:  # (another process holding the file too long): record anyway
            self.write_failures.inc()
            log.error("replays: marking and pruning at start failed (%s); recording goes on", exc)
            interrupted = pruned = 0
        if interrupted or pruned:
            log.info("replays: %d left running by a previous process marked interrupted, %d pruned", interrupted,
                     pruned)
        self._thread = threading.Thread(target=self._run, name="replay-writer", daemon=True)
        self._thread.start()

    def stop(self) -> None:
        """Flush what is buffered (open replays end without a result) and stop the thread."""
        with self._lock:
            for rec in self._recorders:
                rec.close()
        self._stop.set()
        self._wake.set()
        if self._thread is not None:
            self._thread.join(timeout=30)
            self._thread = None

    def flush_now(self) -> None:
        """Wake the writer for a flush without waiting for its interval (tests, shutdown)."""
        self._wake.set()

    def attach(self) -> None:
        """Open the writer's connection on the calling thread, to ``flush()`` there without the writer
        thread (tests, benchmarks: the thread does exactly this)."""
        self._conn = connect(self.store.path)

    def detach(self) -> None:
        if self._conn is not None:
            self._conn.close()
            self._conn = None

    # ------------------------------------------------------------------ the thread
    def _run(self) -> None:
        self.attach()
        try:
            while True:
                stopping = self._stop.is_set()
                self.flush()
                if stopping:
                    break
                self._wake.wait(self.flush_s)
                self._wake.clear()
        finally:
            self.detach()

    def flush(self) -> None:
        """Write what every recorder buffered; forget recorders whose match is gone and written."""
        with self._lock:
            recorders = list(self._recorders.items())
        ended = False
        for rec, replay in recorders:
            items = rec.drain()
            if items:
                replay, finished = self._write(rec, replay, items)
                ended |= finished
            with self._lock:
                if rec.closed and replay is None and not rec._items:
                    self._recorders.pop(rec, None)
                else:
                    self._recorders[rec] = replay
        if ended:
            self._prune()
        self.flushes += 1

    def _write(self, rec: MatchRecorder, replay: _Replay | None, items: list[_Item]) -> tuple[_Replay | None, bool]:
        """Write one recorder's drained items in one transaction; (the replay still open after them, whether
        one ended)."""
        conn = self._conn
        assert conn is not None
        state = None if replay is None else _Replay(**{**replay.__dict__, "moves": list(replay.moves)})
        frames: list[Frame] = []
        finished = False
        try:
            with transaction(conn):
                for item in items:
                    if item.kind == "start":
                        self._close(conn, state, frames, None, item.wall)  # (an open one ends unfinished)
                        frames = []
                        assert item.payload is not None
                        state = _Replay(self.store.begin(conn, rec.match_id, item.wall, [], self.tick_hz,
                                                         self.snapshot_hz, self.rules))
                        self._event(conn, state, item.payload)
                    elif state is None:
                        continue  # the start was lost (a failed write): nothing to attach these to
                    elif item.kind == "frame":
                        assert item.payload is not None
                        frames.append(frame_of(item.payload, self.quantiser.dof))
                    elif item.kind == "event":
                        assert item.payload is not None
                        self._event(conn, state, item.payload)
                    elif item.kind == "end":
                        self._close(conn, state, frames, item.payload, item.wall)
                        state, frames = None, []
                        finished = True
                if state is not None:
                    self._chunk(conn, state, frames)
        except Exception as exc:  # sqlite3.Error, OSError, a malformed payload: the match must not notice
            self.write_failures.inc()
            now = time.monotonic()
            if now - self._last_log >= LOG_INTERVAL_S:
                self._last_log = now
                log.error("replay of match %s: a write failed (%s); %d items lost, recording goes on", rec.match_id,
                          exc, len(items))
            return replay, False
        return state, finished

    def _event(self, conn, state: _Replay, event: dict) -> None:
        self.store.add_event(conn, state.replay_id, state.event_seq, event)
        state.event_seq += 1
        move = event.get("move")
        if event.get("kind") in MOVE_EVENTS and isinstance(move, str) and move not in state.moves:
            state.moves.append(move)
            self.store.note_moves(conn, state.replay_id, state.moves)

    def _chunk(self, conn, state: _Replay, frames: list[Frame]) -> None:
        if not frames:
            return
        blob = encode_chunk(self.quantiser, frames)
        if state.first_tick is None:
            state.first_tick = frames[0].tick
        players = frames[-1].hud.get("players") or []
        state.players = [{"name": p.get("name", ""), "taken": bool(p.get("taken"))} for p in players]
        duration = (frames[-1].tick - state.first_tick) / self.tick_hz
        self.store.append(conn, state.replay_id, state.seq, frames[0].tick, frames[-1].tick, len(frames), blob,
                          duration, state.players)
        state.seq += 1
        self.frames_written.inc(amount=len(frames))
        self.bytes_written.inc(amount=len(blob))

    def _close(self, conn, state: _Replay | None, frames: list[Frame], end: dict | None, wall: float) -> None:
        if state is None:
            return
        self._chunk(conn, state, frames)
        result = None if end is None else {"winner": end.get("winner"), "reason": end.get("reason"),
                                           "score": end.get("score")}
        self.store.finish(conn, state.replay_id, result, state.moves, wall,
                          "finished" if end is not None else "unfinished")

    def _prune(self) -> None:
        with self._lock:
            recording = frozenset(r.replay_id for r in self._recorders.values() if r is not None)
        conn = self._conn
        assert conn is not None
        try:
            with transaction(conn):
                self.store.prune(conn, self.retention, keep_ids=recording)
        except Exception as exc:
            self.write_failures.inc()
            log.error("replays: pruning failed (%s)", exc)


def frame_of(snapshot: dict, dof: int) -> Frame:
    """A spectator snapshot payload as a recorded frame (q from its float32 bytes, the HUD fields copied)."""
    q = np.frombuffer(snapshot["q"], "<f4").reshape(2, dof).astype(np.float64)
    return Frame(int(snapshot["tick"]), q, {k: snapshot.get(k) for k in HUD_FIELDS})
