"""A websocket client speaking only the documented protocol (``shared/protocol.md``).

The bots use it; so do the integration tests and the load benchmark. Decoding follows the protocol's
advice for float arrays: ``bin`` payloads are copied into aligned numpy arrays (``poses``).
"""

from __future__ import annotations

import asyncio
import time
from collections.abc import Callable
from dataclasses import dataclass

import msgpack
import numpy as np
from websockets.asyncio.client import ClientConnection, connect

PROTOCOL_VERSION = 1


class ServerRefused(Exception):  # noqa: N818 — reads better at the call site than ServerRefusedError
    """The server answered join/resume with an error (and closes the connection)."""

    def __init__(self, error: dict) -> None:
        super().__init__(f"{error.get('code')}: {error.get('message')}")
        self.error = error
        self.code = error.get("code")


@dataclass(frozen=True)
class Poses:
    """Both wrestlers' pose from one snapshot, by seat: ``segments`` (2, n_seg, 2, 3) m, ``q`` (2, dof)."""

    segments: np.ndarray
    q: np.ndarray

    def root(self, seat: int) -> tuple[float, float, float]:
        """(x, y, heading) of a wrestler's root: metres, radians."""
        q = self.q[seat]
        return float(q[0]), float(q[1]), float(q[3])


def poses(snapshot: dict, n_segments: int, dof: int) -> Poses:
    """Decode a snapshot's float32 ``segments`` and ``q`` (copied: msgpack bins may sit unaligned)."""
    segments = np.frombuffer(bytes(snapshot["segments"]), dtype="<f4").reshape(2, n_segments, 2, 3)
    q = np.frombuffer(bytes(snapshot["q"]), dtype="<f4").reshape(2, dof)
    return Poses(segments.astype(float), q.astype(float))


class GameClient:
    """One connection to ``/ws``. ``await GameClient.join(url, match_id, ...)`` or ``.resume(url, token)``."""

    def __init__(self, ws: ClientConnection, welcome: dict) -> None:
        self.ws = ws
        self.welcome = welcome
        self.seat: int | None = welcome["seat"]
        self.token: str | None = welcome.get("token")
        skeleton = welcome["skeleton"]
        self.n_segments = len(skeleton["segments"])
        self.dof = 6 + sum(len(j["dofs"]) for j in skeleton["joints"])
        self.segment_index = {s["name"]: k for k, s in enumerate(skeleton["segments"])}

    @staticmethod
    async def _open(url: str, hello: dict, open_timeout: float) -> tuple[ClientConnection, dict]:
        ws = await connect(url, compression=None, max_size=2**22, open_timeout=open_timeout, ping_interval=20,
                           ping_timeout=20, close_timeout=3)
        await ws.send(msgpack.packb(hello, use_bin_type=True))
        reply = msgpack.unpackb(await ws.recv(), raw=False)
        if reply.get("type") == "error":
            await ws.close()
            raise ServerRefused(reply)
        return ws, reply

    @classmethod
    async def join(cls, url: str, match_id: str, role: str = "player", seat: int | None = None, name: str = "",
                   open_timeout: float = 10.0) -> GameClient:
        hello = {"type": "join", "protocol": PROTOCOL_VERSION, "match": match_id, "role": role, "name": name}
        if seat is not None:
            hello["seat"] = seat
        return cls(*await cls._open(url, hello, open_timeout))

    @classmethod
    async def resume(cls, url: str, token: str, open_timeout: float = 10.0) -> GameClient:
        return cls(*await cls._open(url, {"type": "resume", "protocol": PROTOCOL_VERSION, "token": token},
                                    open_timeout))

    async def send(self, type_: str, **fields) -> None:
        await self.ws.send(msgpack.packb({"type": type_, **fields}, use_bin_type=True))

    async def recv(self, timeout: float | None = None) -> dict:
        """The next server message, decoded; its local arrival time (``time.monotonic()``) in ``_received``."""
        data = await (asyncio.wait_for(self.ws.recv(), timeout) if timeout is not None else self.ws.recv())
        message = msgpack.unpackb(data, raw=False)
        message["_received"] = time.monotonic()
        return message

    async def next_matching(self, predicate: Callable[[dict], bool], timeout: float = 30.0) -> dict:
        """The next server message for which ``predicate`` is true (others are skipped); TimeoutError
        after ``timeout`` seconds."""
        async with asyncio.timeout(timeout):
            while True:
                message = await self.recv()
                if predicate(message):
                    return message

    def poses(self, snapshot: dict) -> Poses:
        return poses(snapshot, self.n_segments, self.dof)

    async def close(self) -> None:
        await self.ws.close()
