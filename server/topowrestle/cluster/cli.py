"""``topowrestle cluster``: a local cluster — Redis (unless given one) and N game-server processes on
consecutive ports, each pinned to its own core, any of which serves the lobby.

Ctrl+C or SIGTERM drains every process (``SIGTERM`` to each: running matches end first, bounded by
``drain_timeout_s``), then stops the Redis it started.
"""

from __future__ import annotations

import argparse
import contextlib
import ctypes
import os
import signal
import subprocess
import sys
import time

from topowrestle.cluster.redis_server import RedisServer, RedisServerError


def _cpus() -> list[int]:
    return sorted(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else list(range(os.cpu_count() or 1))


def _worker_setup(cpu: int) -> None:
    """In the worker, before exec: pin it to ``cpu``, and (Linux) have it drain (SIGTERM) should the
    launcher die without stopping it."""
    with contextlib.suppress(AttributeError, OSError):
        os.sched_setaffinity(0, {cpu})
    with contextlib.suppress(OSError, AttributeError):
        ctypes.CDLL(None, use_errno=True).prctl(1, int(signal.SIGTERM))  # PR_SET_PDEATHSIG


def worker_command(port: int, host: str, public_host: str, redis_url: str, settings: list[str]) -> list[str]:
    """The ``topowrestle serve`` command line of one worker."""
    args = [sys.executable, "-m", "topowrestle", "serve", "--host", host, "--port", str(port), "--redis", redis_url,
            "--public-url", f"ws://{public_host}:{port}", "--log-level", "warning"]
    for item in settings:
        args += ["--set", item]
    return args


def _cmd_cluster(args: argparse.Namespace) -> int:
    cpus = _cpus()
    workers = args.workers or len(cpus)
    public_host = args.public_host or ("127.0.0.1" if args.host in ("0.0.0.0", "::") else args.host)
    redis = None
    redis_url = args.redis
    if redis_url is None:
        try:
            redis = RedisServer(args.redis_port).start()
        except RedisServerError as exc:
            print(f"topowrestle cluster: {exc}", file=sys.stderr)
            return 1
        redis_url = redis.url
    procs: list[subprocess.Popen] = []
    stopping = False

    def stop(_sig: int, _frame: object) -> None:
        nonlocal stopping
        stopping = True

    signal.signal(signal.SIGINT, stop)
    signal.signal(signal.SIGTERM, stop)
    try:
        for k in range(workers):
            cpu = cpus[k % len(cpus)]
            procs.append(subprocess.Popen(worker_command(args.port + k, args.host, public_host, redis_url,
                                                         args.set or []),
                                          preexec_fn=lambda cpu=cpu: _worker_setup(cpu),  # type: ignore[misc]
                                          start_new_session=True))  # Ctrl+C reaches us, not the workers
        print(f"topowrestle cluster: {workers} processes on ports {args.port}–{args.port + workers - 1}, "
              f"directory {redis_url}\n  lobby: http://{public_host}:{args.port}  (any port of the range serves "
              "it; Ctrl+C drains and stops)", flush=True)
        while not stopping and all(p.poll() is None for p in procs):
            time.sleep(0.2)
    finally:
        for p in procs:
            if p.poll() is None:
                p.send_signal(signal.SIGTERM)  # drain
        for p in procs:
            p.wait()
        if redis is not None:
            redis.stop()
    failed = [p.returncode for p in procs if p.returncode not in (0, -signal.SIGTERM)]
    return 1 if failed and not stopping else 0


def register(sub: argparse._SubParsersAction) -> None:
    cluster = sub.add_parser("cluster", help="run a local cluster: Redis and N game-server processes")
    cluster.add_argument("--workers", type=int, default=0, help="processes (default: one per core)")
    cluster.add_argument("--host", default="127.0.0.1", help="interface the processes listen on (default: "
                                                             "%(default)s)")
    cluster.add_argument("--public-host", dest="public_host",
                         help="host name clients reach the processes by (default: --host)")
    cluster.add_argument("--port", type=int, default=8000, help="the first process's port; the others follow "
                                                                "(default: %(default)s)")
    cluster.add_argument("--redis", metavar="URL", help="use this Redis (default: start one on --redis-port)")
    cluster.add_argument("--redis-port", dest="redis_port", type=int, default=0,
                         help="port of the Redis started here (default: any free one)")
    cluster.add_argument("--set", action="append", metavar="NAME=VALUE", help="a setting for every process "
                                                                              "(repeatable)")
    cluster.set_defaults(func=_cmd_cluster)
