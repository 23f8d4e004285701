"""How a process joins a cluster (kept apart from ``node`` so the single-process server imports no
Redis client)."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from urllib.parse import urlsplit


@dataclass(frozen=True)
class ClusterOptions:
    """``serve --redis URL --public-url ws://HOST:PORT``: the directory and this process's public address."""

    redis_url: str
    public_url: str

    def on_port(self, port: int) -> ClusterOptions:
        """These options with a public URL of port 0 (``ws://HOST:0``: replicas that each bind any free
        port) turned into ``port``, the one bound; other URLs unchanged."""
        parts = urlsplit(self.public_url)
        if parts.port != 0:
            return self
        host = f"[{parts.hostname}]" if ":" in (parts.hostname or "") else parts.hostname
        return dataclasses.replace(self, public_url=parts._replace(netloc=f"{host}:{port}").geturl())
