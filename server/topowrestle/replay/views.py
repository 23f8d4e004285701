"""A stored replay read back: the API's payloads, the frame stream, the highlight and the record export.

Everything here reads a ``ReplayStore`` and decodes chunks (``codec``); nothing writes but the
thumbnail cache. The frames a client gets look like the snapshots a spectator saw (``shared/protocol.md``
§11): ``segments`` and ``q`` as little-endian float32 ``bin`` fields (the segments computed from the
decoded ``q`` by forward kinematics), the HUD fields of that tick, and ``time``: seconds since the
replay's first frame (ticks / tick_hz, so a pause in the match is a pause in the replay).
"""

from __future__ import annotations

import json
from collections.abc import Iterator
from pathlib import Path

import msgpack
import numpy as np

from topowrestle.body import Skeleton
from topowrestle.replay.codec import Frame, Quantiser, decode_chunk
from topowrestle.replay.store import ReplayStore

#: Events the viewer's timeline marks (the rest are still listed with the replay).
MARKED_EVENTS = ("round_started", "move_started", "move_switched", "lock", "escape", "round_over", "match_over",
                 "player_left", "seat_forfeited")
#: Frames per streamed message (one stored chunk is about one second; this caps a long one).
STREAM_FRAMES = 60
POSE_DTYPE = np.dtype("<f4")


def replay_links(replay_id: int) -> dict:
    return {"watch": f"/?replay={replay_id}", "frames": f"/api/replays/{replay_id}/frames",
            "thumbnail": f"/api/replays/{replay_id}/thumbnail.png"}


def summary_payload(row: dict) -> dict:
    """One listing entry: players, moves used, result, duration, status, links."""
    return {**row, "duration_s": round(row["duration_s"], 3), "links": replay_links(row["id"])}


def markers(events: list[dict], first_tick: int | None, tick_hz: float) -> list[dict]:
    """The timeline's markers: (time in s from the first frame, kind, seat, move) of the marked events.
    A forfeit is the ``match_over`` of reason ``forfeit``."""
    if first_tick is None:
        return []
    out = []
    for e in events:
        if e.get("kind") not in MARKED_EVENTS:
            continue
        kind = "forfeit" if e.get("kind") == "match_over" and e.get("reason") == "forfeit" else e["kind"]
        out.append({"time": round(max(0, e["tick"] - first_tick) / tick_hz, 4), "tick": e["tick"], "kind": kind,
                    "seat": e.get("seat", e.get("winner")), "move": e.get("move")})
    return out


def detail_payload(store: ReplayStore, row: dict) -> dict:
    events = store.events(row["id"])
    return {**summary_payload(row), "events": events, "markers": markers(events, row["first_tick"], row["tick_hz"])}


def chunk_frames(store: ReplayStore, quantiser: Quantiser, replay_id: int) -> Iterator[list[Frame]]:
    """The replay's stored frames, one decoded chunk (about a second) at a time, in order."""
    for blob in store.chunks(replay_id):
        yield decode_chunk(quantiser, blob)


def frames(store: ReplayStore, quantiser: Quantiser, replay_id: int) -> Iterator[Frame]:
    """Every stored frame of the replay, in order (decoded one chunk at a time)."""
    for chunk in chunk_frames(store, quantiser, replay_id):
        yield from chunk


def frame_payloads(skeleton: Skeleton, chunk: list[Frame], first_tick: int, tick_hz: float) -> list[dict]:
    """Frames as snapshot-like payloads; the segments of the whole chunk from one batched forward kinematics."""
    q = np.stack([f.q for f in chunk])  # (n, 2, dof)
    segments = skeleton.pose(q.reshape(-1, q.shape[-1])).segments.reshape(len(chunk), 2, -1, 2, 3)
    segments, q32 = segments.astype(POSE_DTYPE), q.astype(POSE_DTYPE)
    return [{**f.hud, "tick": f.tick, "time": round((f.tick - first_tick) / tick_hz, 6),
             "segments": segments[k].tobytes(), "q": q32[k].tobytes()} for k, f in enumerate(chunk)]


def frame_stream(store: ReplayStore, skeleton: Skeleton, quantiser: Quantiser, row: dict) -> Iterator[bytes]:
    """The replay's frames as a stream of msgpack maps ``{"type": "frames", "frames": [...]}`` (one per
    stored chunk, ≤ ``STREAM_FRAMES`` frames each), then ``{"type": "end", "frames": n}``."""
    count = 0
    first = row["first_tick"] or 0
    for chunk in chunk_frames(store, quantiser, row["id"]):
        for k in range(0, len(chunk), STREAM_FRAMES):
            batch = frame_payloads(skeleton, chunk[k:k + STREAM_FRAMES], first, row["tick_hz"])
            count += len(batch)
            yield msgpack.packb({"type": "frames", "frames": batch}, use_bin_type=True)
    yield msgpack.packb({"type": "end", "frames": count}, use_bin_type=True)


def highlight(store: ReplayStore, quantiser: Quantiser, row: dict) -> Frame | None:
    """The replay's highlight: the frame of its (last) lock; else the peak of its last attack (the frame
    of highest progress since the last ``move_started``); else its last frame; None without frames."""
    events = store.events(row["id"])
    locks = [e["tick"] for e in events if e.get("kind") == "lock"]
    starts = [e["tick"] for e in events if e.get("kind") == "move_started"]
    best: Frame | None = None
    best_key: tuple = ()
    last: Frame | None = None
    for frame in frames(store, quantiser, row["id"]):
        last = frame
        if locks:
            key: tuple = (frame.tick <= locks[-1], frame.tick)  # the last frame at or before the lock
        elif starts and frame.tick >= starts[-1]:
            key = (1, frame.hud.get("progress") or 0.0, frame.tick)
        else:
            continue
        if best is None or key > best_key:
            best, best_key = frame, key
    return best or last


def record_document(store: ReplayStore, quantiser: Quantiser, skeleton: Skeleton, row: dict) -> dict:
    """The replay in the ``topowrestle sim --record`` format (``control/simulate.py``): one record tick per
    frame (``dt`` = 1 / snapshot_hz), ``q`` by seat (wrestler 0 is seat 0), ``attacker`` the attacking
    seat (0 while nobody attacks), ``move`` the first move used; and a ``replay`` entry (id, match, result)."""
    ticks = []
    for k, frame in enumerate(frames(store, quantiser, row["id"])):
        attacker = frame.hud.get("attacker")
        ticks.append({"tick": k, "time": round(k / row["snapshot_hz"], 6), "attacker": attacker or 0,
                      "q": [frame.q[0].tolist(), frame.q[1].tolist()]})
    return {"format": "topowrestle-record", "version": 1, "dt": 1.0 / row["snapshot_hz"],
            "dof_names": list(skeleton.dof_names), "move": row["moves"][0] if row["moves"] else None,
            "move_path": None, "ticks": ticks,
            "replay": {"id": row["id"], "match_id": row["match_id"], "result": row["result"],
                       "players": row["players"], "server_ticks": [row["first_tick"], row["last_tick"]]}}


def export_record(store: ReplayStore, skeleton: Skeleton, replay_id: int, out: Path) -> int:
    """Write replay ``replay_id`` to ``out`` as a record; the number of ticks written. KeyError: no such replay."""
    row = store.get(replay_id)
    if row is None:
        raise KeyError(replay_id)
    doc = record_document(store, Quantiser(skeleton.dof_names), skeleton, row)
    Path(out).write_text(json.dumps(doc))
    return len(doc["ticks"])
