"""A process's measured load, and the choice of the process a new match goes to.

The load that matters is CPU: a process steps its matches one tick at a time on one core, so what it
can still take is what its ticks leave of that core. ``busy`` is measured, not counted: the sum over
the process's matches of (ticks per second × CPU time per tick, p50 over the last seconds), in CPU
seconds per second — 1.0 is one core's worth, where ticks start to run late.
"""

from __future__ import annotations

from collections.abc import Collection, Iterable, Mapping
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from topowrestle.match.game import RUNNING
from topowrestle.match.runner import MatchRunner

#: Placement score per match on top of ``busy``: a match placed less than a heartbeat ago has no
#: measured ticks yet, and a burst of creations must not all land on the same process before its
#: next measurement. Small beside a playing match's cost (~0.05–0.3 of a core on the reference machine).
MATCH_WEIGHT = 0.01


@dataclass(frozen=True)
class Load:
    """What a process is doing now: counts, and its ticks' measured CPU."""

    matches: int
    playing: int  # matches in a running phase (countdown … round over)
    connections: int
    capacity: int  # max_matches
    busy: float  # CPU seconds of ticks per second (1.0 = one core)
    tick_cpu_ms_p50: float  # median over the matches' recent ticks, ms of CPU
    tick_ms_p99: float  # the worst match's p99 of tick wall time, ms

    def as_dict(self) -> dict[str, float | int]:
        return {k: round(v, 4) if isinstance(v, float) else v for k, v in asdict(self).items()}


def measure(runners: Iterable[MatchRunner], connections: int, capacity: int) -> Load:
    """The load of a process running ``runners`` (read on the event loop, between ticks)."""
    summaries = []
    playing = 0
    for runner in runners:
        summaries.append(runner.stats.summary())
        playing += runner.state.phase in RUNNING
    busy = sum(s.tick_rate_hz * s.tick_cpu_ms_p50 / 1e3 for s in summaries)
    cpu = [s.tick_cpu_ms_p50 for s in summaries if s.ticks]
    return Load(len(summaries), playing, connections, capacity, busy,
                float(np.median(cpu)) if cpu else 0.0, max((s.tick_ms_p99 for s in summaries), default=0.0))


def score(load: Mapping[str, Any]) -> float:
    """Lower is less loaded: measured ``busy`` plus ``MATCH_WEIGHT`` per match."""
    return float(load["busy"]) + MATCH_WEIGHT * int(load["matches"])


def choose(records: Iterable[Mapping[str, Any]], exclude: Collection[str] = ()) -> Mapping[str, Any] | None:
    """The least-loaded process record able to take a match (not draining, below capacity, not in
    ``exclude``); None if there is none. Ties go to the lower id (deterministic)."""
    able = [r for r in records if r["id"] not in exclude and not r["draining"]
            and r["load"]["matches"] < r["load"]["capacity"]]
    return min(able, key=lambda r: (score(r["load"]), r["id"]), default=None)
