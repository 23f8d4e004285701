"""Run one bot: connect, play snapshot by snapshot, report what happened."""

from __future__ import annotations

import contextlib
import time
from collections.abc import Callable
from dataclasses import dataclass, field

from websockets.exceptions import ConnectionClosed

from topowrestle.bots.brains import DEFAULT_LEVEL, Brain, make_brain
from topowrestle.bots.client import GameClient


@dataclass
class BotReport:
    """What a bot saw: its seat, every event, snapshot count and delivery lag, errors, the result."""

    seat: int | None
    kind: str
    events: list[dict] = field(default_factory=list)
    errors: list[dict] = field(default_factory=list)
    snapshots: int = 0
    lags: list[float] = field(default_factory=list)  # receive time − server's snapshot time (same host), s
    result: dict | None = None
    close_code: int | None = None
    token: str | None = None

    def kinds(self) -> list[str]:
        return [e["kind"] for e in self.events]


async def play(client: GameClient, brain: Brain | None, report: BotReport, rematches: int = 0,
               until: Callable[[dict], bool] | None = None, deadline: float | None = None,
               on_message: Callable[[dict], None] | None = None, alone_timeout: float | None = None) -> BotReport:
    """Drive ``client`` with ``brain`` (None: just listen) until the match is over (``rematches`` more
    times), ``until(message)`` is true, the connection closes, or the monotonic ``deadline`` passes.

    ``alone_timeout`` (seconds, players only): also stop once the other seat has been empty that long,
    or as soon as its player left or forfeited (a server-hosted bot must not keep a match alive)."""
    other = None if client.seat is None else 1 - client.seat
    alone_since = time.monotonic()
    try:
        while deadline is None or time.monotonic() < deadline:
            timeout = None if deadline is None else max(0.01, deadline - time.monotonic())
            if alone_timeout is not None:
                # Wake up now and then even when nothing arrives: a paused or finished match sends no
                # snapshots, and a bot alone in it must still notice and go.
                timeout = 1.0 if timeout is None else min(timeout, 1.0)
            try:
                message = await client.recv(timeout=timeout)
            except TimeoutError:
                if deadline is not None and time.monotonic() >= deadline:
                    break
                if alone_timeout is not None and time.monotonic() - alone_since > alone_timeout:
                    break
                continue
            if on_message is not None:
                on_message(message)
            kind = message["type"]
            out = []
            if kind == "snapshot":
                report.snapshots += 1
                report.lags.append(message["_received"] - message["time"])
                if brain is not None:
                    out = brain.on_snapshot(message, client.poses(message))
                if other is not None and message["players"][other]["taken"]:
                    alone_since = time.monotonic()
                elif alone_timeout is not None and time.monotonic() - alone_since > alone_timeout:
                    break
            elif kind == "event":
                report.events.append(message)
                if brain is not None:
                    out = brain.on_event(message)
                if alone_timeout is not None and message["kind"] in ("player_left", "seat_forfeited") and \
                        message["seat"] == other:
                    break
                if message["kind"] == "match_over":
                    report.result = {k: message[k] for k in ("winner", "reason", "score")}
                    if rematches <= 0:
                        break
                    rematches -= 1
                    out.append(("rematch", {}))
            elif kind == "error":
                report.errors.append(message)
            for type_, fields in out:
                await client.send(type_, **fields)
            if until is not None and until(message):
                break
    except ConnectionClosed as closed:
        report.close_code = closed.rcvd.code if closed.rcvd is not None else None
    return report


async def run_bot(url: str, match_id: str | None = None, seat: int | None = None, kind: str = "attacker",
                  name: str = "", token: str | None = None, rematches: int = 0, react_progress: float | None = None,
                  deadline: float | None = None, on_message: Callable[[dict], None] | None = None,
                  until: Callable[[dict], bool] | None = None, alone_timeout: float | None = None,
                  prefer: str | None = None, level: str = DEFAULT_LEVEL, seed: int | None = None) -> BotReport:
    """Join ``match_id`` in ``seat`` (or resume with ``token``) and play as ``kind`` until the match is
    over (or ``until(message)``, or the monotonic ``deadline``; see ``play``), then leave the seat.
    ``url``: ``ws://host:port/ws``; ``prefer``: the move an attacking bot aims for (``Brain.prefer``);
    ``level``: easy | normal | hard (``brains.LEVELS``); ``seed``: of its reaction times (None: random)."""
    if token is not None:
        client = await GameClient.resume(url, token)
    else:
        if match_id is None:
            raise ValueError("run_bot needs a match id or a seat token")
        client = await GameClient.join(url, match_id, seat=seat, name=name or f"{kind} bot")
    report = BotReport(client.seat, kind, token=client.token)
    brain = (make_brain(kind, client.seat, client.welcome, react_progress, prefer, level, seed)
             if client.seat is not None else None)
    try:
        return await play(client, brain, report, rematches=rematches, until=until, deadline=deadline,
                          on_message=on_message, alone_timeout=alone_timeout)
    finally:
        if report.close_code is None:
            with contextlib.suppress(ConnectionClosed):
                await client.send("leave")  # done: release the seat now rather than after the hold
        await client.close()
