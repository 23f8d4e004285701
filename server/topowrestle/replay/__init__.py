"""Replays and match history: every match recorded while it runs, stored in SQLite, read back.

Layering: an application layer beside ``net`` — it knows ``match`` (the messages a match sends) and
the body's forward kinematics; the match layer knows only its ``Observer`` protocol, and the
numerical core knows nothing of it. Parts: ``codec`` (quantised, compressed frames), ``store``
(the SQLite schema and migrations), ``recorder`` (per-match buffers and the writer thread),
``views`` (API payloads, the frame stream, the record export), ``thumbnail`` (the highlight
picture). Docs: ``docs/replays.md``.
"""

from topowrestle.replay.codec import Frame, Quantiser, ReplayFormatError, decode_chunk, encode_chunk
from topowrestle.replay.recorder import MatchRecorder, ReplayWriter
from topowrestle.replay.store import ReplayStore, Retention, StoreError

__all__ = ["Frame", "MatchRecorder", "Quantiser", "ReplayFormatError", "ReplayStore", "ReplayWriter", "Retention",
           "StoreError", "decode_chunk", "encode_chunk"]
