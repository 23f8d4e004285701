"""A real server process on a free loopback port, for integration tests and the load benchmark.

``with LiveServer({"lock_hold_s": "1.5"}) as server:`` starts ``topowrestle serve`` (the very command
``make run`` uses) with setting overrides, waits for ``/healthz``, and stops it on exit (terminate,
then kill after 10 s). Its output goes to a temporary file (``server.log()``), never to a pipe that
could fill up and block it.
"""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
import tempfile
import time
import urllib.error
import urllib.request
from collections.abc import Sequence


def free_port() -> int:
    """An ephemeral TCP port free on 127.0.0.1 right now."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def stop_process(proc: subprocess.Popen, timeout: float = 10.0) -> None:
    """Terminate ``proc`` if it runs, then kill it after ``timeout`` seconds; reaped either way."""
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(timeout=timeout)


class LiveServer:
    """``topowrestle serve`` in a subprocess. ``cpus``: pin it to these CPU ids (Linux)."""

    def __init__(self, overrides: dict[str, object] | None = None, cpus: set[int] | None = None,
                 start_timeout: float = 60.0, args: Sequence[str] = (), port: int = 0) -> None:
        self.overrides = {k: str(v) for k, v in (overrides or {}).items()}
        self.args = tuple(args)  # more `serve` arguments (e.g. --redis URL --public-url URL)
        self.fixed_port = port
        self.cpus = cpus
        self.start_timeout = start_timeout
        self.port = 0
        self.proc: subprocess.Popen | None = None
        self._log = tempfile.TemporaryFile(mode="w+")  # noqa: SIM115 — lives as long as the object: log() after exit

    @property
    def base_url(self) -> str:
        return f"http://127.0.0.1:{self.port}"

    @property
    def ws_url(self) -> str:
        return f"ws://127.0.0.1:{self.port}/ws"

    def __enter__(self) -> LiveServer:
        self.port = self.fixed_port or free_port()
        args = [sys.executable, "-m", "topowrestle", "serve", "--host", "127.0.0.1", "--port", str(self.port),
                "--log-level", "warning", *self.args]
        for name, value in self.overrides.items():
            args += ["--set", f"{name}={value}"]
        env = {**os.environ, "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
        cpus = self.cpus
        preexec = (lambda: os.sched_setaffinity(0, cpus)) if cpus and hasattr(os, "sched_setaffinity") else None
        self.proc = subprocess.Popen(args, stdout=self._log, stderr=subprocess.STDOUT, env=env, preexec_fn=preexec)
        deadline = time.monotonic() + self.start_timeout
        while time.monotonic() < deadline:
            if self.proc.poll() is not None:
                raise RuntimeError(f"the server exited early ({self.proc.returncode}):\n{self.log()}")
            try:
                self.get("/healthz")
                return self
            except OSError:
                time.sleep(0.1)
        self.__exit__(None, None, None)
        raise RuntimeError(f"the server did not answer /healthz within {self.start_timeout:g} s:\n{self.log()}")

    def __exit__(self, *exc) -> None:
        if self.proc is not None:
            stop_process(self.proc)

    def alive(self) -> bool:
        return self.proc is not None and self.proc.poll() is None

    def log(self) -> str:
        self._log.seek(0)
        return self._log.read()

    # ------------------------------------------------------------------ HTTP
    def request(self, method: str, path: str, body: dict | None = None, timeout: float = 10.0) -> tuple[int, dict]:
        data = None if body is None else json.dumps(body).encode()
        req = urllib.request.Request(self.base_url + path, data=data, method=method,
                                     headers={"content-type": "application/json"})
        try:
            with urllib.request.urlopen(req, timeout=timeout) as response:
                return response.status, json.loads(response.read())
        except urllib.error.HTTPError as err:
            return err.code, json.loads(err.read() or b"{}")

    def get(self, path: str) -> dict:
        status, body = self.request("GET", path)
        if status != 200:
            raise RuntimeError(f"GET {path}: {status} {body}")
        return body

    def create_match(self, **body) -> dict:
        status, reply = self.request("POST", "/api/matches", body)
        if status != 201:
            raise RuntimeError(f"POST /api/matches: {status} {reply}")
        return reply

    def status(self, match_id: str) -> dict:
        return self.get(f"/api/matches/{match_id}")

    def metrics(self) -> dict[str, float]:
        """``/metrics`` as {"name{labels}": value} (histogram buckets included; the ``process`` label,
        the same on every series, left out)."""
        from prometheus_client.parser import text_string_to_metric_families

        with urllib.request.urlopen(self.base_url + "/metrics", timeout=10) as response:
            text = response.read().decode()
        out = {}
        for family in text_string_to_metric_families(text):
            for sample in family.samples:
                labels = ",".join(f'{k}="{v}"' for k, v in sample.labels.items() if k != "process")
                out[sample.name + (f"{{{labels}}}" if labels else "")] = sample.value
        return out
