"""The time a match loop runs on: the process's monotonic clock, or a virtual one for tests.

``MatchRunner`` reads every instant it schedules or reports by (tick deadlines, the ``now`` its
hooks and ticks get, the stamps of its loop statistics, the tick durations) from a ``Clock`` and
waits only through ``Clock.sleep``. ``MonotonicClock`` is the real one. ``VirtualClock`` lets a test
run loops for virtual seconds in no wall time: time moves only when every registered loop is asleep
(it jumps to the earliest wake-up), and a test can make a tick cost virtual time with ``spend`` — so
rate logic (fixed step, catch-up, overruns, snapshot rate) is checked exactly, not against wall time.
"""

from __future__ import annotations

import asyncio
import heapq
import itertools
import threading
import time
from typing import Protocol


class Clock(Protocol):
    """Monotonic seconds and a way to wait for them."""

    def now(self) -> float: ...

    async def sleep(self, seconds: float) -> None: ...


class MonotonicClock:
    """The process's monotonic clock (``time.monotonic``, the event loop's own time base)."""

    def now(self) -> float:
        return time.monotonic()

    async def sleep(self, seconds: float) -> None:
        await asyncio.sleep(seconds)


class VirtualClock:
    """Virtual monotonic time for ``sleepers`` loops of one event loop (start at ``start`` seconds).

    ``await advance(seconds)`` runs the loops until virtual time has moved by ``seconds``: it waits until
    all ``sleepers`` are blocked in ``sleep`` (a tick running in a worker thread is waited for), then
    wakes the earliest, and so on. ``spend(seconds)`` (from a tick, in any thread) makes time pass
    while the caller works, as a slow tick would.
    """

    def __init__(self, sleepers: int = 1, start: float = 1000.0) -> None:
        self.sleepers = sleepers
        self._now = start
        self._lock = threading.Lock()
        self._waiting: list[tuple[float, int, asyncio.Future[None]]] = []
        self._order = itertools.count()

    def now(self) -> float:
        with self._lock:
            return self._now

    def spend(self, seconds: float) -> None:
        with self._lock:
            self._now += seconds

    async def sleep(self, seconds: float) -> None:
        future = asyncio.get_running_loop().create_future()
        heapq.heappush(self._waiting, (self.now() + max(0.0, seconds), next(self._order), future))
        await future

    async def advance(self, seconds: float) -> None:
        """Let virtual time move on by ``seconds`` (from the test, not from a loop)."""
        end = self.now() + seconds
        while True:
            while len(self._waiting) < self.sleepers:
                await asyncio.sleep(0.0005)  # a loop is running (possibly in a worker thread)
            wake_at, _, future = self._waiting[0]
            if future.done():  # its loop was cancelled (the match was disposed)
                heapq.heappop(self._waiting)
                continue
            if wake_at > end:
                with self._lock:
                    self._now = max(self._now, end)
                return
            heapq.heappop(self._waiting)
            with self._lock:
                self._now = max(self._now, wake_at)
            future.set_result(None)
            await asyncio.sleep(0)
