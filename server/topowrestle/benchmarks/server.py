"""Load test of the match server (issue 5): N concurrent matches, two bots each, on loopback.

The server is a real ``topowrestle serve`` process pinned to one CPU; the bots (an attacker against
an escaper, so both QPs work with the bodies in contact, attack after attack) run in this process,
pinned to another CPU when there is one. Per N: the achieved tick rate of every match (ticks counted
by the server over the measured window), tick wall time p50/p99 (the server's per-match loop
figures), and the snapshot delivery lag seen by the bots (arrival − the start of the tick that made
the snapshot, on the shared monotonic clock: tick compute + queueing + loopback). Target (issue 5):
8 matches at 60 Hz on one core with p99 tick ≤ 16 ms; issue 17 (compiled kernels): ≥ 20. The full run
ends with a capacity search (8, 12, 16, … matches until one count fails the criteria) that reports the
most matches one core holds.

Bounded: at most 40 matches, ``MEASURE_S`` seconds each after a warm-up, every process stopped.
"""

from __future__ import annotations

import asyncio
import os
import time

import numpy as np

from topowrestle.benchmarks import Row
from topowrestle.bots import run_bot
from topowrestle.net.live import LiveServer

MEASURE_S = 10.0
QUICK_MEASURE_S = 3.0
WARMUP_TIMEOUT_S = 60.0
#: Rules that keep every match in play for the whole measurement: no lock ends a round (the hold
#: would take 10 minutes), rounds last 10 minutes, the bots attack and escape over and over.
RULES = {"countdown_s": 0.5, "lock_hold_s": 600, "round_s": 600, "max_rounds": 1}


def _cpus() -> tuple[set[int] | None, set[int] | None]:
    """(server CPUs, bot CPUs): one core each when the machine has two."""
    if not hasattr(os, "sched_getaffinity"):
        return None, None
    cpus = sorted(os.sched_getaffinity(0))
    return ({cpus[0]}, set(cpus[1:])) if len(cpus) >= 2 else (None, None)


async def _load(server: LiveServer, n: int, seconds: float) -> dict:
    ids = [server.create_match()["id"] for _ in range(n)]
    lags: list[float] = []
    measuring = asyncio.Event()

    def record(message: dict) -> None:
        if measuring.is_set() and message["type"] == "snapshot":
            lags.append(message["_received"] - message["time"])

    end = time.monotonic() + WARMUP_TIMEOUT_S + seconds + 30
    bots = [asyncio.create_task(run_bot(server.ws_url, mid, seat=seat, kind=kind, deadline=end,
                                        on_message=record if seat == 0 else None))
            for mid in ids for seat, kind in ((0, "attacker"), (1, "escaper"))]
    try:
        warm_until = time.monotonic() + WARMUP_TIMEOUT_S
        while time.monotonic() < warm_until:
            phases = [server.status(mid)["phase"] for mid in ids]
            if all(p in ("free", "engaged", "attack") for p in phases):
                break
            await asyncio.sleep(0.2)
        await asyncio.sleep(1.0)  # past the first approach
        before = {mid: server.status(mid)["tick"] for mid in ids}
        started = time.monotonic()
        measuring.set()
        await asyncio.sleep(seconds)
        measuring.clear()
        elapsed = time.monotonic() - started
        after = {mid: server.status(mid) for mid in ids}
    finally:
        for task in bots:
            task.cancel()
        await asyncio.gather(*bots, return_exceptions=True)
    rates = [(after[mid]["tick"] - before[mid]) / elapsed for mid in ids]
    loops = [after[mid]["loop"] for mid in ids]
    return {
        "rates": rates,
        "p50": float(np.median([loop["tick_ms_p50"] for loop in loops])),
        "p99": float(max(loop["tick_ms_p99"] for loop in loops)),
        "cpu_p50": float(np.median([loop["tick_cpu_ms_p50"] for loop in loops])),
        "overruns": sum(loop["overruns"] for loop in loops),
        "skipped": sum(loop["skipped"] for loop in loops),
        "lag": np.array(lags) * 1e3,
    }


def _measure(n: int, seconds: float, overrides: dict) -> dict:
    server_cpus, bot_cpus = _cpus()
    old = os.sched_getaffinity(0) if bot_cpus else None
    if bot_cpus:
        os.sched_setaffinity(0, bot_cpus)
    try:
        with LiveServer({**RULES, "max_matches": max(8, n), **overrides}, cpus=server_cpus) as server:
            return asyncio.run(_load(server, n, seconds))
    finally:
        if old is not None:
            os.sched_setaffinity(0, old)


#: Issue 17's capacity criteria: every match at 60 Hz (within 1 Hz, the window's edge effects), the
#: slowest match's tick p99 within one 16.7 ms frame, no skipped tick.
CAPACITY_MIN_HZ = 59.0
CAPACITY_P99_MS = 16.0
#: The match counts tried by the capacity search, in order; it stops at the first that fails.
CAPACITY_STEPS = (8, 12, 16, 20, 24, 28, 32, 40)


def _passes(r: dict) -> bool:
    return min(r["rates"]) >= CAPACITY_MIN_HZ and r["p99"] <= CAPACITY_P99_MS and r["skipped"] == 0


def capacity(seconds: float, steps: tuple[int, ...] = CAPACITY_STEPS) -> tuple[int, list[tuple[int, dict]]]:
    """The most concurrent matches one server core holds at 60 Hz (``_passes``), trying ``steps`` in
    order until one fails; returns (that count or 0, every run's figures)."""
    best, runs = 0, []
    for n in steps:
        r = _measure(n, seconds, {})
        runs.append((n, r))
        ok = _passes(r)
        print(f"  capacity {n} matches: {'holds' if ok else 'fails'} — rate {min(r['rates']):.1f}–"
              f"{max(r['rates']):.1f} Hz, tick p50 {r['p50']:.2f} ms, p99 {r['p99']:.2f} ms, "
              f"CPU p50 {r['cpu_p50']:.2f} ms, {r['skipped']} skipped")
        if not ok:
            break
        best = n
    return best, runs


def run(quick: bool) -> list[Row]:
    """Rows: per N, tick wall time p50/p99 with the achieved rate and snapshot lag in the note."""
    seconds = QUICK_MEASURE_S if quick else MEASURE_S
    # The defaults, then two alternatives to the one-at-a-time tick gate for comparison: ticks inline on the
    # event loop, and ticks of different matches in parallel threads (gate wait 0); then all matches on one
    # tick grid (one event-loop wake-up per tick for all of them), with the ticks in threads and inline.
    plan = [(1, {}), (2, {})] if quick else [(1, {}), (2, {}), (4, {}), (8, {}), (4, {"tick_in_thread": "false"}),
                                             (4, {"tick_gate_wait_s": "0"}), (8, {"tick_on_grid": "true"}),
                                             (8, {"tick_on_grid": "true", "tick_in_thread": "false"})]
    server_cpus, _ = _cpus()
    print(f"  server on CPU {sorted(server_cpus) if server_cpus else 'any'}, bots on the others; "
          f"{seconds:g} s per run; attacker vs escaper bots in every match")
    rows = []
    for n, overrides in plan:
        r = _measure(n, seconds, overrides)
        variant = "".join(f", {k}={v}" for k, v in overrides.items())
        lag = r["lag"]
        lag_text = f"lag p50 {np.median(lag):.1f} / p99 {np.percentile(lag, 99):.1f} ms" if lag.size else "no lag data"
        note = (f"achieved {min(r['rates']):.1f}–{max(r['rates']):.1f} Hz of 60; snapshot {lag_text}; "
                f"tick CPU p50 {r['cpu_p50']:.2f} ms; {r['overruns']} overruns, {r['skipped']} ticks skipped")
        print(f"  {n} matches{variant}: tick p50 {r['p50']:.2f} ms, p99 {r['p99']:.2f} ms; {note}")
        rows.append(Row(f"server, {n} matches{variant}: tick", r["p50"], r["p99"], note))
    if not quick:
        best, runs = capacity(seconds)
        last_n, last = runs[-1]
        rows.append(Row(f"server capacity: {best} matches per core at 60 Hz", last["p50"], last["p99"],
                        f"largest count with every match ≥ {CAPACITY_MIN_HZ:g} Hz, p99 tick ≤ "
                        f"{CAPACITY_P99_MS:g} ms, no skipped tick (last run: {last_n} matches); target ≥ 20"))
    return rows
