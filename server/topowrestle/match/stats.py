"""Rolling statistics of a match's loop: tick durations, achieved tick rate, schedule lag.

Kept per match over the last ``window`` ticks (a few seconds), so ``GET /api/matches/{id}`` and the
load benchmark can report p50/p99 without scraping histograms.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class LoopSummary:
    """Figures over the recent window: milliseconds, Hz, counts since the match began."""

    ticks: int
    tick_rate_hz: float
    tick_ms_p50: float
    tick_ms_p99: float
    tick_ms_max: float
    tick_cpu_ms_p50: float
    lag_ms_p99: float
    overruns: int
    skipped: int
    errors: int

    def as_dict(self) -> dict[str, float | int]:
        return {k: (round(v, 3) if isinstance(v, float) else v) for k, v in self.__dict__.items()}


class LoopStats:
    """Per-tick samples of one match loop (wall seconds, CPU seconds, lag behind schedule)."""

    def __init__(self, window: int = 600) -> None:
        self._wall: deque[float] = deque(maxlen=window)
        self._cpu: deque[float] = deque(maxlen=window)
        self._lag: deque[float] = deque(maxlen=window)
        self._stamps: deque[float] = deque(maxlen=window)
        self.ticks = 0
        self.overruns = 0
        self.skipped = 0
        self.errors = 0

    def record(self, wall: float, cpu: float, lag: float, at: float) -> None:
        self.ticks += 1
        self._wall.append(wall)
        self._cpu.append(cpu)
        self._lag.append(max(0.0, lag))
        self._stamps.append(at)

    def summary(self) -> LoopSummary:
        if not self._wall:
            return LoopSummary(self.ticks, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, self.overruns, self.skipped, self.errors)
        wall = np.array(self._wall) * 1e3
        span = self._stamps[-1] - self._stamps[0]
        rate = (len(self._stamps) - 1) / span if span > 0 else 0.0
        return LoopSummary(self.ticks, rate, float(np.percentile(wall, 50)), float(np.percentile(wall, 99)),
                           float(wall.max()), float(np.percentile(np.array(self._cpu) * 1e3, 50)),
                           float(np.percentile(np.array(self._lag) * 1e3, 99)), self.overruns, self.skipped,
                           self.errors)
