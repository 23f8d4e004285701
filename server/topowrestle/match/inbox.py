"""The per-match queue of intents between two ticks: bounded per seat, superseded intents coalesced.

Sockets put intents in as they arrive (event-loop thread); the tick drains them all at once. A seat
that queues more than ``limit`` intents in one tick interval loses the newest (``put`` returns False
and the caller counts the drop): bounded memory whatever a client sends, and the match never waits.
"""

from __future__ import annotations

from topowrestle.match.intents import DragEnd, DragStart, Intent, coalesce_key


class Inbox:
    """Pending intents of both seats, in arrival order, at most ``limit`` per seat."""

    def __init__(self, limit: int) -> None:
        self.limit = limit
        self._items: list[tuple[int, Intent]] = []
        self._count = [0, 0]
        self._last: dict[tuple[int, tuple], int] = {}  # (seat, coalesce key) → index of the entry to replace

    def put(self, seat: int, intent: Intent) -> bool:
        """Queue ``intent`` for ``seat``; False if the seat's queue is full (the intent is dropped)."""
        key = coalesce_key(intent)
        if key is not None and (slot := self._last.get((seat, key))) is not None:
            self._items[slot] = (seat, intent)  # a newer drag_move / walk supersedes the queued one
            return True
        if self._count[seat] >= self.limit:
            return False
        self._append(seat, intent)
        return True

    def _append(self, seat: int, intent: Intent) -> None:
        key = coalesce_key(intent)
        if isinstance(intent, DragStart | DragEnd):
            # A later drag_move of this drag must not jump before its start/end: stop coalescing across it.
            self._last.pop((seat, ("drag_move", intent.drag)), None)
        if key is not None:
            self._last[(seat, key)] = len(self._items)
        self._count[seat] += 1
        self._items.append((seat, intent))

    def drain(self) -> list[tuple[int, Intent]]:
        """Everything queued, in arrival order, emptying the inbox."""
        items = self._items
        self._items, self._count, self._last = [], [0, 0], {}
        return items

    def discard(self, seat: int) -> None:
        """Forget a seat's pending intents (its player dropped or left)."""
        keep = [item for item in self.drain() if item[0] != seat]
        for other, intent in keep:
            self._append(other, intent)

    def __len__(self) -> int:
        return len(self._items)
