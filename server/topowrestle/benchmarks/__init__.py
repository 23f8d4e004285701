"""``make bench``: every benchmark module registers a function that prints its figures and returns
rows for the combined table. Timings are wall-clock medians and 99th percentiles over many runs, one
thread (the Makefile pins BLAS threads to 1)."""

from __future__ import annotations

import importlib
import os
import platform
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

#: Benchmark modules, in report order. Each has ``run(quick: bool) -> list[Row]``.
MODULES = ("topology", "control", "fsm", "snapshot", "replay", "loop", "match", "server", "cluster", "soak")
#: Run only when named (``--only soak``): minutes long, and heavy on a shared machine.
OPT_IN = ("soak",)


@dataclass(frozen=True)
class Row:
    """One line of the combined table: a name, median and p99 in milliseconds, and a note."""

    name: str
    median_ms: float
    p99_ms: float
    note: str = ""


def time_calls(fn: Callable[[], object], repeats: int, warmup: int = 20) -> tuple[float, float]:
    """Median and p99 of ``fn()`` in milliseconds over ``repeats`` calls after ``warmup`` calls."""
    for _ in range(warmup):
        fn()
    samples = np.empty(repeats)
    for k in range(repeats):
        t0 = time.perf_counter()
        fn()
        samples[k] = time.perf_counter() - t0
    return float(np.median(samples) * 1e3), float(np.percentile(samples, 99) * 1e3)


def run_all(quick: bool = False, only: list[str] | None = None, minutes: float | None = None) -> list[Row]:
    """Run the benchmarks (all but the opt-in ones, or the named modules) and print one combined report;
    ``minutes``: how long the soak runs."""
    print(f"topowrestle benchmarks — {platform.python_implementation()} {platform.python_version()}, "
          f"numpy {np.__version__}, {os.cpu_count()} CPUs, OPENBLAS_NUM_THREADS="
          f"{os.environ.get('OPENBLAS_NUM_THREADS', 'unset')}{' (quick)' if quick else ''}\n")
    rows: list[Row] = []
    for name in MODULES:
        if (only and name not in only) or (not only and name in OPT_IN):
            continue
        try:
            module = importlib.import_module(f"topowrestle.benchmarks.{name}")
        except ModuleNotFoundError as exc:
            if exc.name != f"topowrestle.benchmarks.{name}":
                raise
            continue  # that part of the game has no benchmark yet
        print(f"== {name}")
        rows.extend(module.run(quick, minutes=minutes) if name == "soak" else module.run(quick))
        print()
    print("| benchmark | median (ms) | p99 (ms) | note |")
    print("|---|---|---|---|")
    for row in rows:
        print(f"| {row.name} | {row.median_ms:.3f} | {row.p99_ms:.3f} | {row.note} |")
    return rows
