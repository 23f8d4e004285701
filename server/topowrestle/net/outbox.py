"""One client's outgoing queue: bounded, with snapshots that supersede each other.

* Reliable messages (welcome, events, errors, pongs) are kept in order, at most ``limit`` of them;
  ``put_reliable`` returns False when that limit is hit — the client is not keeping up and is dropped.
* At most one snapshot waits: a newer snapshot replaces an unsent older one (counted by the caller),
  so a client on a slow link gets fewer, fresher snapshots and the server's memory stays bounded.
* Replies to the client's own messages (pongs, errors) are back-pressured instead: the reader awaits
  ``room()`` before it reads on, so a burst within the rate budget never overflows the queue.
* ``close`` queues the end: pending reliable messages go out first (an error before its close), the
  pending snapshot is discarded.

The match side only ever calls the non-blocking ``put_*``/``close``; the connection's writer task
awaits ``get``.
"""

from __future__ import annotations

import asyncio
from collections import deque
from dataclasses import dataclass


@dataclass(frozen=True)
class CloseRequest:
    code: int
    reason: str


class Outbox:
    def __init__(self, limit: int) -> None:
        self.limit = limit
        self._reliable: deque[tuple[str, bytes]] = deque()
        self._snapshot: bytes | None = None
        self._close: CloseRequest | None = None
        self._ready = asyncio.Event()
        self._drained = asyncio.Event()  # set whenever a reliable message leaves the queue

    def put_reliable(self, data: bytes, kind: str = "reliable") -> bool:
        """Queue an in-order message; False (nothing queued) when ``limit`` messages already wait.
        ``kind`` is a label for the metrics (event, error, welcome...)."""
        if self._close is not None:
            return True  # closing: nothing more goes out, and that is not the client's fault
        if len(self._reliable) >= self.limit:
            return False
        self._reliable.append((kind, data))
        self._ready.set()
        return True

    def put_snapshot(self, data: bytes) -> bool:
        """Make ``data`` the snapshot to send next; True if it replaced one that was never sent."""
        if self._close is not None:
            return False
        replaced = self._snapshot is not None
        self._snapshot = data
        self._ready.set()
        return replaced

    def close(self, code: int, reason: str) -> None:
        """Send what is queued (reliable only), then close with ``code``. The first close wins."""
        if self._close is None:
            self._close = CloseRequest(code, reason)
            self._snapshot = None
            self._ready.set()

    async def room(self) -> None:
        """Return once at most half of ``limit`` reliable messages wait (at once if so, or when closing):
        the other half stays free for the match's events, which never wait."""
        while len(self._reliable) > self.limit // 2 and self._close is None:
            self._drained.clear()
            await self._drained.wait()

    @property
    def closing(self) -> bool:
        return self._close is not None

    async def get(self) -> tuple[str, bytes] | CloseRequest:
        """The next thing to write — (kind, bytes): reliable messages in order, then the latest snapshot —
        or the close request once nothing reliable is left."""
        while True:
            if self._reliable:
                self._drained.set()
                return self._reliable.popleft()
            if self._close is not None:
                return self._close
            if self._snapshot is not None:
                data, self._snapshot = self._snapshot, None
                return "snapshot", data
            self._ready.clear()
            await self._ready.wait()
