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
from dataclasses import dataclass
from typing import cast

import msgpack

from topowrestle.bots.brains import make_brain, wrap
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
    seen = 0
    for _ in range(int(settings.tick_hz * (settings.round_s + 2 * settings.intermission_s + 10) * settings.max_rounds)):
        intents: list[tuple[int, Intent]] = []
        latest: dict[int, dict] = {}
        for sent in m.sent[seen:]:
            if sent.kind == "snapshot" and sent.to in (0, 1):
                latest[sent.to] = sent.payload
            elif sent.payload.get("type") == "event" and sent.to in (None, 1):
                brain.on_event(sent.payload)
        seen = len(m.sent)
        if 0 in latest:
            snap = latest[0]
            intents += newcomer.intents(snap, poses(snap, n_seg, len(snap["q"]) // 8))
        if 1 in latest:
            snap = latest[1]
            for type_, fields in brain.on_snapshot(snap, poses(snap, n_seg, len(snap["q"]) // 8)):
                intents.append((1, cast(Intent, protocol.decode(msgpack.packb({"type": type_, **fields}))[1])))
        m.tick(*intents)
        if m.state.result is not None:
            break
    return Trial([e["winner"] for e in m.events("round_over")], newcomer.reactions)
