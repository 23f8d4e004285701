"""The match loop in real time, in this process (no sockets; a seated player, so both bodies are
stepped every tick): the achieved tick rate of a steady match, and of a healthy match beside a
pathologically slow one (each of its ticks takes 50 ms, three intervals) — with ticks in threads and
no gate, and with the tick gate.

These are the figures the functional tests leave out (``tests/test_match_runner.py`` checks the
schedule exactly on a virtual clock, and only relations between real-thread matches).
"""

from __future__ import annotations

import asyncio
import threading
import time
from concurrent.futures import ThreadPoolExecutor

from topowrestle.benchmarks import Row
from topowrestle.match.game import MatchLogic
from topowrestle.match.intents import Intent
from topowrestle.match.manager import build_logic
from topowrestle.match.metrics import Metrics
from topowrestle.match.runner import MatchRunner
from topowrestle.match.settings import Settings
from topowrestle.match.state import MatchState, TickOutput

SLOW_TICK_S = 0.05


class _SlowLogic(MatchLogic):
    def tick(self, state: MatchState, intents: list[tuple[int, Intent]], now: float) -> TickOutput:
        time.sleep(SLOW_TICK_S)
        return super().tick(state, intents, now)


class _Sink:
    """A connected player that reads nothing: its seat makes the match step both bodies."""

    def deliver(self, message: object) -> None:
        pass

    def close(self, code: object, message: str) -> None:
        pass


async def _run(seconds: float, *runners: MatchRunner) -> None:
    for runner in runners:
        runner.start()
        await runner.join(_Sink(), "player", None, "bench")
    await asyncio.sleep(seconds)
    for runner in runners:
        await runner.dispose()


def run(quick: bool) -> list[Row]:
    """Rows: tick wall time p50/p99 of the measured match, its achieved rate in the note."""
    seconds = 2.0 if quick else 5.0
    logic = build_logic(Settings())
    slow_logic = _SlowLogic(logic.settings, logic.skeleton, logic.moves, logic.offers)
    rows = []
    steady = MatchRunner("steady", logic, Metrics(), executor=None)
    asyncio.run(_run(seconds, steady))
    cases = [("steady match, ticks inline", steady)]
    for name, gate in (("beside a slow match, ticks in threads, no gate", None),
                       ("beside a slow match, tick gate", threading.Semaphore(1))):
        with ThreadPoolExecutor(2) as pool:
            good = MatchRunner("good", logic, Metrics(), pool, gate)
            slow = MatchRunner("slow", slow_logic, Metrics(), pool, gate)
            asyncio.run(_run(seconds, slow, good))
        cases.append((name, good))
    for name, runner in cases:
        s = runner.stats.summary()
        note = (f"achieved {s.tick_rate_hz:.1f} Hz of 60; lag p99 {s.lag_ms_p99:.1f} ms; {s.overruns} overruns, "
                f"{s.skipped} ticks skipped")
        print(f"  {name} ({seconds:g} s): tick p50 {s.tick_ms_p50:.2f} ms, p99 {s.tick_ms_p99:.2f} ms; {note}")
        rows.append(Row(f"loop, {name}: tick", s.tick_ms_p50, s.tick_ms_p99, note))
    return rows
