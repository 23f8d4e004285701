"""The match loop in real time, in this process (no sockets; a seated player, so both bodies are
stepped every tick): the achieved tick rate of a steady match, and of a healthy match beside a
pathologically slow one (each of its ticks takes 50 ms, three intervals) — with ticks in threads and
no gate, and with the tick gate.

The steady match also runs with its ticks in a worker thread (the server's default), and for both
steady cases the note says what the loop costs around the tick: the process's CPU time per tick
minus the tick's own (``MatchLogic.tick``), and the event loop's thread's share — on the development
VM waking up to each deadline, and handing the tick to the thread and back, cost more than the
bookkeeping (docs/control.md, "A match tick in the server").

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


class _TimedLogic(MatchLogic):
    """Counts the CPU time of its ticks (the tick's own thread), so the loop's cost around them shows."""

    cpu_s = 0.0
    ticks = 0

    def tick(self, state: MatchState, intents: list[tuple[int, Intent]], now: float) -> TickOutput:
        c0 = time.thread_time()
        try:
            return super().tick(state, intents, now)
        finally:
            self.cpu_s += time.thread_time() - c0
            self.ticks += 1


class _Sink:
    """A connected player that reads nothing: its seat makes the match step both bodies."""

    def deliver(self, message: object) -> None:
        pass

    def close(self, code: object, message: str) -> None:
        pass


async def _run(seconds: float, *runners: MatchRunner) -> tuple[float, float]:
    """Run the matches for ``seconds``; returns (process, event-loop thread) CPU seconds over the last
    ``seconds`` − 0.5 s (the first half second, the first ticks' warm-up, left out)."""
    for runner in runners:
        runner.start()
        await runner.join(_Sink(), "player", None, "bench")
    await asyncio.sleep(0.5)
    process, loop_thread = time.process_time(), time.thread_time()
    for runner in runners:
        if isinstance(runner.logic, _TimedLogic):
            runner.logic.cpu_s, runner.logic.ticks = 0.0, 0
    await asyncio.sleep(seconds - 0.5)
    process, loop_thread = time.process_time() - process, time.thread_time() - loop_thread
    for runner in runners:
        await runner.dispose()
    return process, loop_thread


def _around(logic: _TimedLogic, cpu: tuple[float, float]) -> str:
    """What the loop cost per tick around the ticks themselves (one match running)."""
    process, loop_thread = cpu
    n = max(logic.ticks, 1)
    tick = logic.cpu_s / n
    return (f"process CPU {process / n * 1e3:.2f} ms per tick, the tick's own {tick * 1e3:.2f} ms: "
            f"{(process / n - tick) * 1e3:.2f} ms around it (event-loop thread {loop_thread / n * 1e3:.2f} ms)")


def run(quick: bool) -> list[Row]:
    """Rows: tick wall time p50/p99 of the measured match, its achieved rate in the note."""
    seconds = 2.0 if quick else 5.0
    logic = build_logic(Settings())
    slow_logic = _SlowLogic(logic.settings, logic.skeleton, logic.moves, logic.offers)
    rows = []
    cases, around = [], {}
    for name, threads in (("steady match, ticks inline", 0), ("steady match, ticks in a thread", 1)):
        timed = _TimedLogic(logic.settings, logic.skeleton, logic.moves, logic.offers)
        with ThreadPoolExecutor(max(threads, 1)) as pool:
            steady = MatchRunner("steady", timed, Metrics(), pool if threads else None)
            around[name] = _around(timed, asyncio.run(_run(seconds, steady)))
        cases.append((name, steady))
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
                f"{s.skipped} ticks skipped" + (f"; {around[name]}" if name in around else ""))
        print(f"  {name} ({seconds:g} s): tick p50 {s.tick_ms_p50:.2f} ms, p99 {s.tick_ms_p99:.2f} ms; {note}")
        rows.append(Row(f"loop, {name}: tick", s.tick_ms_p50, s.tick_ms_p99, note))
    return rows
