"""Cluster scaling (issue 18): matches held at 60 Hz by 1 and by 2 game-server processes.

A throwaway ``redis-server`` and P ``topowrestle serve --redis …`` processes, process k pinned to CPU
k; the matches are created through process 0's lobby (so placed by measured load) and played by an
attacker and an escaper bot each, all bots in one separate process (``python -m
topowrestle.benchmarks.cluster bots …``), unpinned. Matches are added two at a time; after each step
every match's achieved tick rate is measured over a window (ticks counted by its process). "Matches at
60 Hz" is the largest count at which every match still ran at ≥ 95 % of 60 Hz (the ramp stops after
two steps in a row below that). The scaling factor is that count with 2 processes over that with 1;
beside it, the peak tick throughput (Σ over matches of the achieved Hz, in matches' worth of 60 Hz),
which a shared, noisy machine disturbs less. On a 2-core machine the 2-process run shares its cores
with the bots (the 1-process run gives them the other core), so the factor is a lower bound there.
"""

from __future__ import annotations

import asyncio
import os
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor

from topowrestle.benchmarks import Row
from topowrestle.bots import run_bot
from topowrestle.cluster.redis_server import RedisServer, redis_server_binary
from topowrestle.net.live import LiveServer, free_port

#: As the server benchmark: matches stay in play (no lock ends a round, rounds last 10 minutes).
RULES = {"countdown_s": 0.5, "lock_hold_s": 600, "round_s": 600, "max_rounds": 1, "cluster_heartbeat_s": 0.5,
         "cluster_ttl_s": 2.0}
HELD = 0.95 * 60  # Hz
STEP = 2


def _bots_process(pairs: list[tuple[str, str]]) -> subprocess.Popen:
    args = [sys.executable, "-m", "topowrestle.benchmarks.cluster", "bots"]
    for ws, mid in pairs:
        args += [ws, mid]
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
    return subprocess.Popen(args, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


def _rates(lobby: LiveServer, ids: list[str], seconds: float) -> list[float]:
    before = {mid: lobby.status(mid)["tick"] for mid in ids}
    t0 = time.monotonic()
    time.sleep(seconds)
    after = {mid: lobby.status(mid)["tick"] for mid in ids}
    elapsed = time.monotonic() - t0
    return [(after[mid] - before[mid]) / elapsed for mid in ids]


Step = tuple[int, float, float, dict[str, int]]  # matches, slowest match's Hz, Σ Hz of all, matches per process


def _ramp(processes: int, cap: int, seconds: float, redis_url: str) -> list[Step]:
    """One ``Step`` per ramp step, until two steps in a row fall below HELD (or ``cap`` matches)."""
    cpus = sorted(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else []
    ports = [free_port() for _ in range(processes)]
    servers = [LiveServer({**RULES, "max_matches": cap}, cpus={cpus[k % len(cpus)]} if cpus else None, port=p,
                          args=["--redis", redis_url, "--public-url", f"ws://127.0.0.1:{p}"])
               for k, p in enumerate(ports)]
    bots: list[subprocess.Popen] = []
    steps = []
    try:
        with ThreadPoolExecutor(processes) as pool:
            list(pool.map(LiveServer.__enter__, servers))
        lobby = servers[0]
        while len(lobby.get("/api/cluster")["processes"]) < processes:
            time.sleep(0.1)
        ids: list[str] = []
        where: dict[str, int] = {}
        while len(ids) < cap:
            created = [lobby.create_match() for _ in range(STEP)]
            for match in created:
                where[match["ws"]] = where.get(match["ws"], 0) + 1
            ids += [m["id"] for m in created]
            bots.append(_bots_process([(m["ws"], m["id"]) for m in created]))
            deadline = time.monotonic() + 60
            while time.monotonic() < deadline and not all(
                    lobby.status(mid)["phase"] in ("free", "engaged", "attack") for mid in ids):
                time.sleep(0.2)
            time.sleep(1.0)
            rates = _rates(lobby, ids, seconds)
            steps.append((len(ids), min(rates), sum(rates), dict(sorted(where.items()))))
            print(f"    {processes} process(es), {len(ids)} matches: slowest {min(rates):.1f} Hz, all together "
                  f"{sum(rates):.0f} match ticks/s; per process {sorted(where.values(), reverse=True)}", flush=True)
            if len(steps) >= 2 and max(step[1] for step in steps[-2:]) < HELD:
                break  # two steps in a row below: past what it holds (one alone may be the shared machine)
    finally:
        for proc in bots:
            proc.terminate()
        for proc in bots:
            proc.wait(timeout=10)
        for server in servers:
            server.__exit__(None, None, None)
    return steps


def _held(steps: list[Step]) -> int:
    return max((step[0] for step in steps if step[1] >= HELD), default=0)


def run(quick: bool) -> list[Row]:
    if redis_server_binary() is None:
        print("  skipped: redis-server is not installed (scripts/install-system-packages.sh)")
        return []
    seconds = 2.0 if quick else 4.0
    cap = 6 if quick else 16
    print(f"  matches added {STEP} at a time, {seconds:g} s measured per step; 'held' = every match ≥ {HELD:g} Hz; "
          f"{os.cpu_count()} CPUs; bots in one separate process")
    held, peak = {}, {}
    rows = []
    with RedisServer() as redis:
        for processes in (1, 2):
            steps = _ramp(processes, cap, seconds, redis.url)
            held[processes] = _held(steps)
            peak[processes] = max(step[2] for step in steps) / 60  # matches' worth of 60 Hz ticks
            last = steps[-1]
            note = (f"held {held[processes]} matches at 60 Hz; peak throughput {peak[processes]:.1f} matches' "
                    f"worth of 60 Hz ticks; at {last[0]} the slowest ran {last[1]:.1f} Hz"
                    + (" (cap reached)" if last[1] >= HELD else ""))
            rows.append(Row(f"cluster, {processes} process(es): matches at 60 Hz", float(held[processes]),
                            float(held[processes]), note))
    factor = held[2] / held[1] if held[1] else float("nan")
    throughput = peak[2] / peak[1] if peak[1] else float("nan")
    print(f"  matches at 60 Hz: 1 process {held[1]}, 2 processes {held[2]} (factor {factor:.2f}); peak tick "
          f"throughput {peak[1]:.1f} vs {peak[2]:.1f} matches' worth (factor {throughput:.2f})")
    rows.append(Row("cluster, scaling factor 2 vs 1 process", factor, throughput,
                    "matches held at 60 Hz (median column), peak tick throughput (p99 column), ratios"))
    return rows


async def _play(pairs: list[tuple[str, str]]) -> None:
    far = time.monotonic() + 86400
    await asyncio.gather(*(run_bot(ws, mid, seat=seat, kind=kind, deadline=far)
                           for ws, mid in pairs for seat, kind in ((0, "attacker"), (1, "escaper"))),
                         return_exceptions=True)


if __name__ == "__main__" and sys.argv[1:2] == ["bots"]:
    rest = sys.argv[2:]
    asyncio.run(_play(list(zip(rest[::2], rest[1::2], strict=True))))
