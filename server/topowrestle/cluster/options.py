"""How a process joins a cluster (kept apart from ``node`` so the single-process server imports no
Redis client)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class ClusterOptions:
    """``serve --redis URL --public-url ws://HOST:PORT``: the directory and this process's public address."""

    redis_url: str
    public_url: str
