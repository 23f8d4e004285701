"""A throwaway ``redis-server`` on a loopback port (no persistence), for the local cluster, the tests
and the benchmark. ``with RedisServer() as redis: redis.url``; ``stop()`` and ``start()`` again on the
same port simulate an outage."""

from __future__ import annotations

import shutil
import subprocess
import tempfile
import time

import redis

from topowrestle.net.live import free_port, stop_process


class RedisServerError(RuntimeError):
    """redis-server is not installed, or did not start."""


def redis_server_binary() -> str | None:
    """The path of ``redis-server`` (Debian package ``redis-server``), or None."""
    return shutil.which("redis-server")


class RedisServer:
    """``redis-server`` in a subprocess on ``127.0.0.1:port`` (a free one by default)."""

    def __init__(self, port: int = 0, start_timeout: float = 10.0) -> None:
        self.port = port or free_port()
        self.start_timeout = start_timeout
        self.proc: subprocess.Popen | None = None
        self._log = tempfile.TemporaryFile(mode="w+")  # noqa: SIM115 — lives as long as the object

    @property
    def url(self) -> str:
        return f"redis://127.0.0.1:{self.port}/0"

    def start(self) -> RedisServer:
        binary = redis_server_binary()
        if binary is None:
            raise RedisServerError("redis-server is not installed (Debian: apt-get install redis-server; "
                                   "scripts/install-system-packages.sh does it)")
        self.proc = subprocess.Popen([binary, "--port", str(self.port), "--bind", "127.0.0.1", "--save", "",
                                      "--appendonly", "no", "--daemonize", "no", "--protected-mode", "yes"],
                                     stdout=self._log, stderr=subprocess.STDOUT)
        client = redis.Redis(host="127.0.0.1", port=self.port, socket_connect_timeout=0.5)
        deadline = time.monotonic() + self.start_timeout
        try:
            while time.monotonic() < deadline:
                if self.proc.poll() is not None:
                    break
                try:
                    client.ping()
                    return self
                except redis.exceptions.ConnectionError:
                    time.sleep(0.05)
        finally:
            client.close()
        self.stop()
        self._log.seek(0)
        raise RedisServerError(f"redis-server did not start on port {self.port}:\n{self._log.read()}")

    def stop(self) -> None:
        if self.proc is not None:
            stop_process(self.proc)
        self.proc = None

    def __enter__(self) -> RedisServer:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()
