"""The match directory in Redis: which processes are alive, their load, and where every match runs.

Keys (all under ``prefix``, default ``topowrestle:``):

* ``proc:{id}`` — the process's record (JSON: public websocket URL, HTTP URL, capacity, load,
  draining), written by every heartbeat with a TTL: a process that stops beating leaves by itself;
* ``procs`` — the set of process ids ever registered (pruned of ids whose record expired);
* ``proc:{id}:matches`` — hash match id → the match's summary (JSON), same TTL as the record;
* ``match:{mid}`` — the id of the process running the match. It outlives the process record
  (``REMEMBER_S``), so a lookup of a match whose process died can say so instead of "no such match".

Each heartbeat rewrites a process's keys in one transaction (``MULTI``), so readers never see a record
without its matches. Any Redis failure raises ``DirectoryUnavailableError``.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import redis.asyncio as aioredis
from redis.asyncio.retry import Retry
from redis.backoff import NoBackoff
from redis.exceptions import RedisError

#: How long a match id stays mapped to its process after the last heartbeat that listed it (seconds).
REMEMBER_S = 3600.0


class DirectoryUnavailableError(RuntimeError):
    """Redis cannot be reached (or answered an error): the cluster view is unknown right now."""


@dataclass(frozen=True)
class Lookup:
    """Where a match is: ``process`` (its record) and ``summary``, or why it is not (``reason``:
    ``unknown`` — never listed or ended; ``process_gone`` — its process left the cluster)."""

    match_id: str
    process: dict[str, Any] | None = None
    summary: dict[str, Any] | None = None
    reason: str = "unknown"
    process_id: str | None = None


class Directory:
    """A client of the match directory (one per process; ``await close()`` at the end)."""

    def __init__(self, url: str, prefix: str = "topowrestle:", timeout_s: float = 1.0) -> None:
        self.url = url
        self.prefix = prefix
        # Fail fast (no retries): a heartbeat or a lobby request must not hang while Redis is down.
        self.redis = aioredis.Redis.from_url(url, socket_timeout=timeout_s, socket_connect_timeout=timeout_s,
                                             retry=Retry(NoBackoff(), 0), decode_responses=True)

    async def close(self) -> None:
        await self.redis.aclose()

    def _key(self, *parts: str) -> str:
        return self.prefix + ":".join(parts)

    async def publish(self, process_id: str, record: Mapping[str, Any], matches: Mapping[str, Mapping[str, Any]],
                      ended: set[str], ttl_s: float) -> None:
        """Write the process's record and matches (all of them), expiring after ``ttl_s``; forget the
        ``ended`` match ids (disposed since the last publish)."""
        ttl_ms = max(1, round(ttl_s * 1000))
        proc, listed = self._key("proc", process_id), self._key("proc", process_id, "matches")
        try:
            async with self.redis.pipeline(transaction=True) as pipe:
                pipe.set(proc, json.dumps(record), px=ttl_ms)
                pipe.sadd(self._key("procs"), process_id)
                pipe.delete(listed)
                if matches:
                    pipe.hset(listed, mapping={mid: json.dumps(s) for mid, s in matches.items()})
                    pipe.pexpire(listed, ttl_ms)
                for mid in matches:
                    pipe.set(self._key("match", mid), process_id, px=round(REMEMBER_S * 1000))
                for mid in ended:
                    pipe.delete(self._key("match", mid))
                await pipe.execute()
        except RedisError as exc:
            raise DirectoryUnavailableError(str(exc)) from exc

    async def withdraw(self, process_id: str, matches: set[str]) -> None:
        """Remove the process and its matches (a clean exit)."""
        try:
            async with self.redis.pipeline(transaction=True) as pipe:
                pipe.delete(self._key("proc", process_id), self._key("proc", process_id, "matches"))
                pipe.srem(self._key("procs"), process_id)
                for mid in matches:
                    pipe.delete(self._key("match", mid))
                await pipe.execute()
        except RedisError as exc:
            raise DirectoryUnavailableError(str(exc)) from exc

    async def processes(self) -> list[dict[str, Any]]:
        """The live processes' records (each with its ``id``), ids sorted; expired ones are pruned."""
        try:
            ids = sorted(str(i) for i in await self.redis.smembers(self._key("procs")))
            if not ids:
                return []
            records = await self.redis.mget([self._key("proc", i) for i in ids])
            dead = [i for i, r in zip(ids, records, strict=True) if r is None]
            if dead:
                await self.redis.srem(self._key("procs"), *dead)
        except RedisError as exc:
            raise DirectoryUnavailableError(str(exc)) from exc
        return [{**json.loads(r), "id": i} for i, r in zip(ids, records, strict=True) if r is not None]

    async def matches(self, process_ids: list[str]) -> dict[str, list[dict[str, Any]]]:
        """Process id → the summaries of its matches."""
        try:
            async with self.redis.pipeline(transaction=False) as pipe:
                for pid in process_ids:
                    pipe.hvals(self._key("proc", pid, "matches"))
                lists = await pipe.execute()
        except RedisError as exc:
            raise DirectoryUnavailableError(str(exc)) from exc
        return {pid: [json.loads(s) for s in values] for pid, values in zip(process_ids, lists, strict=True)}

    async def find(self, match_id: str) -> Lookup:
        """Where ``match_id`` runs (``Lookup``)."""
        try:
            found = await self.redis.get(self._key("match", match_id))
            if found is None:
                return Lookup(match_id)
            pid = str(found)  # (decode_responses: str)
            record = await self.redis.get(self._key("proc", pid))
            summary = await self.redis.hget(self._key("proc", pid, "matches"), match_id)
        except RedisError as exc:
            raise DirectoryUnavailableError(str(exc)) from exc
        if record is None:
            return Lookup(match_id, reason="process_gone", process_id=pid)
        if summary is None:
            return Lookup(match_id, process_id=pid)  # ended on a live process
        return Lookup(match_id, {**json.loads(record), "id": pid}, json.loads(summary), "", pid)
