"""Where a match tick's CPU goes outside the Duel, and what one tick grid for all matches saves.

(a) A headless match (``HeadlessMatch``, no sockets, no loop): an attacker bot against an escaper bot,
fed through the real protocol decoder as in ``bots.trial``, ticked back to back; per tick the CPU time
of ``MatchLogic.tick`` and, inside it, of the simulation step (the walk intents and ``Duel.tick``) —
the difference is the rules, the FSM lookup, the tangles and the snapshots.

(b) N steady matches in one event loop (``MatchRunner``, ticks in threads as in the server), created
1/(60·N) s apart so that their own deadlines spread over the frame, with and without
``tick_on_grid``: the process's CPU per match tick, the ticks' own, and the worst match's lag p99.
See docs/control.md, "A match tick in the server".
"""

from __future__ import annotations

import asyncio
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from functools import partial

import numpy as np

from topowrestle.benchmarks import Row
from topowrestle.benchmarks.loop import _Sink, _TimedLogic
from topowrestle.bots.brains import make_brain
from topowrestle.bots.trial import _brain_intents
from topowrestle.match.game import MatchLogic
from topowrestle.match.headless import HeadlessMatch
from topowrestle.match.intents import Ready
from topowrestle.match.manager import build_logic
from topowrestle.match.metrics import Metrics
from topowrestle.match.runner import MatchRunner
from topowrestle.match.settings import Settings
from topowrestle.match.state import MatchState, TickOutput
from topowrestle.net.protocol import Protocol

#: Rules that keep the attack going for the whole run (as the load benchmark's).
RULES = Settings(countdown_s=0.5, lock_hold_s=600.0, round_s=600.0, max_rounds=1)


class _SplitLogic(MatchLogic):
    """Counts the CPU time of its simulation step (both walk intents and the Duel's tick, both QPs)."""

    simulate_s = 0.0

    def _simulate(self, state: MatchState, out: TickOutput) -> None:
        c0 = time.thread_time()
        try:
            super()._simulate(state, out)
        finally:
            self.simulate_s += time.thread_time() - c0


def headless_split(ticks: int, warmup: int = 300) -> dict[str, np.ndarray]:
    """Per-tick CPU seconds of ``MatchLogic.tick`` ("tick") and of its simulation step inside it ("duel":
    the walk intents and the Duel's tick)."""
    base = build_logic(RULES)
    logic = _SplitLogic(base.settings, base.skeleton, base.moves, base.offers)
    m = HeadlessMatch(logic)
    attacker = make_brain("attacker", 0, m.join(name="attacker").welcome, seed=1)
    escaper = make_brain("escaper", 1, m.join(name="escaper").welcome, level="normal", seed=1)
    protocol = Protocol(logic.settings, logic.skeleton.n_segments, tuple(logic.moves))
    drivers = {b.seat: partial(_brain_intents, b, protocol, n_seg=logic.skeleton.n_segments)
               for b in (attacker, escaper)}
    m.tick((0, Ready()), (1, Ready()))
    tick_cpu, duel_cpu, seen = [], [], 0
    for k in range(warmup + ticks):
        latest: dict[int, dict] = {}
        for sent in m.sent[seen:]:
            if sent.kind == "snapshot" and sent.to in (0, 1):
                latest[sent.to] = sent.payload
            elif sent.payload.get("type") == "event":
                for brain in (attacker, escaper):
                    if sent.to in ("all", brain.seat):
                        brain.on_event(sent.payload)
        seen = len(m.sent)
        intents = [i for seat, snap in sorted(latest.items()) for i in drivers[seat](snap)]
        logic.simulate_s = 0.0
        c0 = time.thread_time()
        out = logic.tick(m.state, intents, m.now)
        cpu = time.thread_time() - c0
        m.now += logic.settings.dt
        m.sent.extend(out.messages)
        if k >= warmup:
            tick_cpu.append(cpu)
            duel_cpu.append(logic.simulate_s)
    return {"tick": np.array(tick_cpu), "duel": np.array(duel_cpu)}


async def _matches(base: MatchLogic, n: int, seconds: float) -> tuple[float, float, float]:
    """(process CPU per match tick, the ticks' own, worst lag p99 ms) of ``n`` matches created apart."""
    with ThreadPoolExecutor(base.settings.tick_threads) as pool:
        gate = threading.Semaphore(1)
        logics = [_TimedLogic(base.settings, base.skeleton, base.moves, base.offers) for _ in range(n)]
        runners = [MatchRunner(f"m{k}", lg, Metrics(), pool, gate) for k, lg in enumerate(logics)]
        for runner in runners:
            runner.start()
            await runner.join(_Sink(), "player", None, "bench")
            await asyncio.sleep(base.settings.dt / n)
        await asyncio.sleep(0.5)
        for lg in logics:
            lg.cpu_s, lg.ticks = 0.0, 0
        p0 = time.process_time()
        await asyncio.sleep(seconds)
        process = time.process_time() - p0
        ticks = max(sum(lg.ticks for lg in logics), 1)
        lag = max(r.stats.summary().lag_ms_p99 for r in runners)
        for runner in runners:
            await runner.dispose()
    return process / ticks, sum(lg.cpu_s for lg in logics) / ticks, lag


def run(quick: bool) -> list[Row]:
    split = headless_split(300 if quick else 1500)
    tick, duel = split["tick"] * 1e3, split["duel"] * 1e3
    rest = tick - duel
    print(f"  headless match, attacker bot vs escaper bot, {len(tick)} ticks back to back: MatchLogic.tick CPU "
          f"median {np.median(tick):.3f} ms (p99 {np.percentile(tick, 99):.3f}); the simulation inside it "
          f"{np.median(duel):.3f} ms; the rules, FSM, tangles and snapshots {np.median(rest):.3f} ms")
    rows = [Row("match tick CPU (headless, attacker vs escaper)", float(np.median(tick)),
                float(np.percentile(tick, 99))),
            Row("match tick CPU outside the simulation (rules, FSM, snapshots)", float(np.median(rest)),
                float(np.percentile(rest, 99)))]
    n, seconds, rounds = (4, 2.0, 1) if quick else (6, 4.0, 2)
    results: dict[bool, list[tuple[float, float, float]]] = {False: [], True: []}
    for _ in range(rounds):  # alternating, so a change of the machine's load touches both alike
        for on_grid in (False, True):
            results[on_grid].append(asyncio.run(_matches(build_logic(Settings(tick_on_grid=on_grid)), n, seconds)))
    for on_grid, runs in results.items():
        label = "on one tick grid" if on_grid else "own deadlines"
        text = "; ".join(f"{p * 1e3:.3f} ms (the ticks' own {o * 1e3:.3f}, around them {(p - o) * 1e3:.3f}, worst lag "
                         f"p99 {lag:.1f} ms)" for p, o, lag in runs)
        print(f"  {n} matches created apart, ticks in threads, {label}: process CPU per match tick {text}")
        per_tick = float(np.median([p for p, _, _ in runs])) * 1e3
        rows.append(Row(f"{n} matches in one loop, {label}: process CPU per match tick", per_tick, float("nan"),
                        f"{rounds} runs alternating with the other setting; " + text))
    return rows
