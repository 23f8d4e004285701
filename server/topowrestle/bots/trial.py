"""A headless trial of a bot level: a scripted new player with human timing against a server-hosted bot.

The "new player" walks straight at the bot (W, turning to face it as with Q/E) and, when a hold is
offered, waits a human reaction (0.3–0.6 s after the icon first shows; never faster) before picking it;
attacked, it does nothing. A ``passive`` one never picks either. The bot is the ``sparring`` brain at the
given level, fed through the real protocol decoder; the match runs headless (real QPs and FSM, a
simulated clock: faster than real time). ``scripts/bot-levels.py`` prints the figures over many seeds.
"""

from __future__ import annotations

import math
import random
from collections.abc import Callable
from dataclasses import dataclass
from functools import partial
from typing import cast

import msgpack

from topowrestle.bots.brains import Brain, make_brain, wrap
from topowrestle.bots.client import Poses, poses
from topowrestle.match.game import MatchLogic
from topowrestle.match.headless import HeadlessMatch
from topowrestle.match.intents import Intent, Pick, Ready, Walk
from topowrestle.net.protocol import Protocol


class Newcomer:
    """Walks at the opponent, picks an offer 0.3–0.6 s (game time) after it shows, else stays put."""

    def __init__(self, seat: int, rng: random.Random, passive: bool) -> None:
        self.seat, self.rng, self.passive = seat, rng, passive
        self.shown_at: float | None = None
        self.delay = 0.0
        self.reactions: list[float] = []  # s from an offer showing to the pick

    def intents(self, snap: dict, pose: Poses) -> list[tuple[int, Intent]]:
        still: list[tuple[int, Intent]] = [(self.seat, Walk(0.0, 0.0, 0.0))]
        if snap["phase"] not in ("free", "engaged") or snap["paused"]:
            self.shown_at = None
            return still
        now = snap["clock"]
        if snap["moves"] and not self.passive:
            if self.shown_at is None:
                self.shown_at, self.delay = now, self.rng.uniform(0.3, 0.6)
            if now - self.shown_at >= self.delay:
                self.reactions.append(now - self.shown_at)
                self.shown_at = None
                return [*still, (self.seat, Pick(snap["moves"][0]))]
            return still
        self.shown_at = None
        if self.passive:
            return still
        x, y, h = pose.root(self.seat)
        ox, oy, _ = pose.root(1 - self.seat)
        bearing = wrap(math.atan2(oy - y, ox - x) - h)
        forward = 0.5 if math.hypot(ox - x, oy - y) > 0.55 and abs(bearing) < 0.6 else 0.0
        return [(self.seat, Walk(forward, 0.0, max(-1.5, min(1.5, 2.0 * bearing))))]


@dataclass
class Trial:
    """One match's outcome: each round's winner (None: a timeout) and the new player's pick times."""

    rounds: list[int | None]
    reactions: list[float]

    @property
    def won(self) -> int:
        """Rounds the new player (seat 0) won."""
        return sum(1 for w in self.rounds if w == 0)


def _brain_intents(brain: Brain, protocol: Protocol, snap: dict, n_seg: int) -> list[tuple[int, Intent]]:
    """A brain's answer to a snapshot, through the real protocol decoder (as a bot client's would be)."""
    return [(brain.seat, cast(Intent, protocol.decode(msgpack.packb({"type": type_, **fields}))[1]))
            for type_, fields in brain.on_snapshot(snap, poses(snap, n_seg, len(snap["q"]) // 8))]


def _play(m: HeadlessMatch, protocol: Protocol, drivers: dict[int, Callable[[dict], list[tuple[int, Intent]]]],
          brains: list[Brain], ticks: int, until: Callable[[list[dict]], bool]) -> list[dict]:
    """Tick ``m`` up to ``ticks`` times: each seat's driver answers its latest snapshot, the brains hear
    the events; stop once ``until(events so far)``. Returns the events (seat 0's copy of each)."""
    seen = 0
    events: list[dict] = []
    for _ in range(ticks):
        intents: list[tuple[int, Intent]] = []
        latest: dict[int, dict] = {}
        for sent in m.sent[seen:]:
            if sent.kind == "snapshot" and sent.to in (0, 1):
                latest[sent.to] = sent.payload
            elif sent.payload.get("type") == "event":
                if sent.to in ("all", 0):
                    events.append(sent.payload)
                for brain in brains:
                    if sent.to in ("all", brain.seat):
                        brain.on_event(sent.payload)
        seen = len(m.sent)
        for seat, snap in sorted(latest.items()):
            if seat in drivers:
                intents += drivers[seat](snap)
        m.tick(*intents)
        if until(events):
            break
    return events


def trial(logic: MatchLogic, level: str, seed: int, passive: bool = False) -> Trial:
    """Play one match (``logic.settings``' rules): the new player in seat 0, a sparring bot at ``level``
    (its reaction times drawn with ``seed``) in seat 1."""
    settings = logic.settings
    m = HeadlessMatch(logic)
    m.join(name="new player")
    brain = make_brain("sparring", 1, m.join(name="bot").welcome, level=level, seed=seed)
    newcomer = Newcomer(0, random.Random(seed), passive)
    protocol = Protocol(settings, logic.skeleton.n_segments, tuple(logic.moves))
    n_seg = logic.skeleton.n_segments
    m.tick((0, Ready()), (1, Ready()))
    drivers = {0: lambda snap: newcomer.intents(snap, poses(snap, n_seg, len(snap["q"]) // 8)),
               1: lambda snap: _brain_intents(brain, protocol, snap, n_seg)}
    ticks = int(settings.tick_hz * (settings.round_s + 2 * settings.intermission_s + 10) * settings.max_rounds)
    _play(m, protocol, drivers, [brain], ticks, lambda _: m.state.result is not None)
    return Trial([e["winner"] for e in m.events("round_over")], newcomer.reactions)


def escape_trial(logic: MatchLogic, move: str, level: str, seed: int, seconds: float = 40.0) -> str:
    """One attack of ``move`` against an escaping bot: an attacker bot (seat 0) walks to the move's start
    placement and picks it; the escaper (seat 1) at ``level`` escapes it (``Brain._escape_for``) with that
    level's human timing (its reaction times drawn with ``seed``). The first attack's outcome: ``"escaped
    (REASON)"`` (``untangled``: the escape undid it; ``stalled``: the attack stopped rising), ``"REASON before any
    escape"`` (the rules ended it before the escaper had started to move: the attacker did not make the
    hold even unopposed), ``"locked"``, or ``"no attack"`` (the move was never picked within ``seconds``, or
    the attack was still on at the end)."""
    m = HeadlessMatch(logic)
    attacker = make_brain("attacker", 0, m.join(name="attacker").welcome, prefer=move, seed=seed)
    escaper = make_brain("escaper", 1, m.join(name="escaper").welcome, level=level, seed=seed)
    protocol = Protocol(logic.settings, logic.skeleton.n_segments, tuple(logic.moves))
    n_seg = logic.skeleton.n_segments
    m.tick((0, Ready()), (1, Ready()))
    drivers: dict[int, Callable[[dict], list[tuple[int, Intent]]]] = {
        b.seat: partial(_brain_intents, b, protocol, n_seg=n_seg) for b in (attacker, escaper)}

    def ended(events: list[dict]) -> list[dict]:
        return [e for e in events if e["kind"] in ("escape", "lock") and e.get("move") == move]

    events = _play(m, protocol, drivers, [attacker, escaper], int(seconds * logic.settings.tick_hz),
                   lambda seen: bool(ended(seen)))
    done = ended(events)
    if not done:
        return "no attack"
    if done[0]["kind"] == "lock":
        return "locked"
    reason = done[0].get("reason")
    return f"escaped ({reason})" if escaper.escapes_started else f"{reason} before any escape"
