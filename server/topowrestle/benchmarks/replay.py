"""Recording's cost: what a tick pays (the recorder's ``observe`` of the tick's messages, on the event
loop), what the writer pays per flushed second (quantise, compress, one SQLite transaction; off the
tick's path, in its own thread), and the bytes a match-minute takes on disk.

Measured on a headless match (the real rules, no sockets) with the bodies closing a rear choke and
the defender's pelvis dragged about, so the poses change every frame as in play; the database is a
real SQLite file in a temporary directory.
"""

from __future__ import annotations

import math
import tempfile
import time
from pathlib import Path

import numpy as np

from topowrestle.benchmarks import Row
from topowrestle.body import load_skeleton
from topowrestle.control.simulate import start_configurations
from topowrestle.match.headless import HeadlessMatch
from topowrestle.match.intents import DragMove, DragStart
from topowrestle.match.manager import build_logic
from topowrestle.match.metrics import Metrics
from topowrestle.match.settings import Settings
from topowrestle.replay import ReplayStore, ReplayWriter, Retention


def run(quick: bool) -> list[Row]:
    skeleton = load_skeleton()
    settings = Settings(countdown_s=0.0, round_s=3600.0, lock_hold_s=3600.0, attack_stall_s=600.0)
    logic = build_logic(settings, skeleton)
    seconds = 10 if quick else 60
    with tempfile.TemporaryDirectory(prefix="topowrestle-bench-replay-") as tmp:
        store = ReplayStore(Path(tmp) / "replays.sqlite")
        writer = ReplayWriter(store, skeleton.dof_names, settings.tick_hz, settings.snapshot_hz,
                              Retention(1000, 1e9), Metrics())
        writer.attach()  # flush() on this thread: the writer thread does exactly this
        recorder = writer.recorder("bench")
        match = HeadlessMatch(logic)
        match.start()
        move = logic.moves["rear_choke"]
        match.place(*start_configurations(skeleton, move))
        match.state.duel.set_roles(0, move)
        pelvis = skeleton.segment_index["pelvis_l"]
        seen = 0
        observe_s, flush_s = [], []
        ticks_per_second = int(settings.tick_hz)
        match.tick((1, DragStart(0, pelvis, 0.0, (0.0, 0.0, 0.9))))
        for second in range(seconds):
            for k in range(ticks_per_second):
                t = second + k / ticks_per_second
                target = (0.25 * math.sin(t), 0.25 * math.cos(0.7 * t), 0.85 + 0.1 * math.sin(1.3 * t))
                match.tick((1, DragMove(0, target)))
                fresh = [m for m in match.sent[seen:] if m.to in ("all", "spectators")]
                seen = len(match.sent)
                t0 = time.perf_counter()
                for message in fresh:
                    recorder.observe(message)
                observe_s.append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            writer.flush()
            flush_s.append(time.perf_counter() - t0)
        row = store.page(1)[0][0]
        frames = row["frames"]
        stored = row["bytes"]
        with store.reader() as conn:
            events_bytes = conn.execute("SELECT coalesce(sum(length(data)), 0) FROM events").fetchone()[0]
        file_bytes = sum(p.stat().st_size for p in Path(tmp).iterdir())
        writer.detach()
    raw_per_min = 2 * skeleton.dof * 4 * settings.snapshot_hz * 60  # q as float32, what the wire carries
    per_min = stored * 60 / seconds
    obs = np.array(observe_s) * 1e3
    fl = np.array(flush_s) * 1e3
    print(f"  {seconds} s of play: {frames} frames, {stored} B of chunks (+{events_bytes} B of events), "
          f"file {file_bytes} B")
    print(f"  bytes per match-minute: {per_min / 1024:.1f} KiB of frames "
          f"({per_min / frames * seconds / 60:.0f} B per frame with its HUD; the poses alone as float32 would be "
          f"{raw_per_min / 1024:.0f} KiB)")
    print(f"  per tick (recorder.observe on the event loop): median {np.median(obs) * 1e3:.1f} µs, "
          f"p99 {np.percentile(obs, 99) * 1e3:.1f} µs")
    print(f"  per flushed second (writer thread: quantise, zlib, one transaction): median {np.median(fl):.2f} ms, "
          f"p99 {np.percentile(fl, 99):.2f} ms")
    return [Row("replay: record one tick (observe)", float(np.median(obs)), float(np.percentile(obs, 99)),
                "event loop; no encoding, no I/O"),
            Row("replay: write one second (writer thread)", float(np.median(fl)), float(np.percentile(fl, 99)),
                f"{per_min / 1024:.1f} KiB per match-minute on disk")]
