"""A replay's highlight as a small picture: the lock (else the last attack's peak) drawn by ``render.py``.

The numpy renderer's three views (front, side, top, fixed to the defender's heading) are drawn for the
highlight frame and shrunk by ``SHRINK`` (box average) into a PNG of about 670 × 263 pixels. Drawing
takes about a second of pure-Python-heavy numpy, which in the server process would hold the GIL
against the matches' ticks: so it runs in one worker *process* (spawned, at niceness
``THUMBNAIL_NICE``: matches keep the CPU first), one picture at a time, once per replay — the PNG is
cached in the database and every later request is a read.
"""

from __future__ import annotations

import asyncio
import os
import threading
import time
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context

from topowrestle.body import Skeleton
from topowrestle.replay.codec import Quantiser
from topowrestle.replay.store import ReplayStore
from topowrestle.replay.views import highlight

SHRINK = 2
THUMBNAIL_NICE = 10
_skeleton: Skeleton | None = None  # the worker process's own, loaded once


def _start_worker(parent: int) -> None:
    """The worker's set-up: a lower priority, and an exit as soon as the server that spawned it is gone
    (even killed with SIGKILL, when nobody shuts the pool down)."""
    os.nice(THUMBNAIL_NICE)

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(1.0)
        os._exit(0)

    threading.Thread(target=watch, name="parent-watch", daemon=True).start()


def draw(q_attacker: list[float], q_defender: list[float], title: str, subtitle: str) -> bytes:
    """The thumbnail PNG of two configurations (runs in the worker process)."""
    global _skeleton
    import numpy as np

    from topowrestle.body import load_skeleton
    from topowrestle.render import contact_sheet, png_bytes, render_views

    if _skeleton is None:
        _skeleton = load_skeleton()
    image = render_views(_skeleton, np.asarray(q_attacker), np.asarray(q_defender), title, subtitle)
    return png_bytes(contact_sheet([image], columns=1, shrink=SHRINK))


class Thumbnailer:
    """Makes and caches replay thumbnails; ``close()`` at shutdown."""

    def __init__(self, store: ReplayStore, skeleton: Skeleton) -> None:
        self.store = store
        self.quantiser = Quantiser(skeleton.dof_names)
        self._pool: ProcessPoolExecutor | None = None
        self._turn = asyncio.Lock()  # one drawing at a time: a flood of first requests queues, it does not fork

    def _executor(self) -> ProcessPoolExecutor:
        if self._pool is None:
            self._pool = ProcessPoolExecutor(1, mp_context=get_context("spawn"), initializer=_start_worker,
                                             initargs=(os.getpid(),))
        return self._pool

    async def png(self, row: dict) -> bytes | None:
        """Replay ``row``'s thumbnail (cached, or drawn now and cached); None for a replay without frames."""
        cached = await asyncio.to_thread(self.store.thumbnail, row["id"])
        if cached is not None:
            return cached
        async with self._turn:
            cached = await asyncio.to_thread(self.store.thumbnail, row["id"])  # drawn while this one waited
            if cached is not None:
                return cached
            frame = await asyncio.to_thread(highlight, self.store, self.quantiser, row)
            if frame is None:
                return None
            attacker = frame.hud.get("attacker")
            a = 0 if attacker is None else int(attacker)
            names = [p.get("name") or f"player {s + 1}" for s, p in enumerate(row["players"] or [{}, {}])]
            title = str(frame.hud.get("move") or "replay")
            subtitle = (f"{' vs '.join(names)}: tick {frame.tick}, progress "
                        f"{round(100 * (frame.hud.get('progress') or 0))}")
            png = await asyncio.get_running_loop().run_in_executor(
                self._executor(), draw, frame.q[a].tolist(), frame.q[1 - a].tolist(), title, subtitle)
            await asyncio.to_thread(self.store.save_thumbnail, row["id"], png)
            return png

    def close(self) -> None:
        """Stop the worker process (waits for a drawing under way: about a second at most)."""
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)  # (without waiting, the worker outlives the server)
            self._pool = None
