"""What a bot does with each snapshot: walk into position, pick offered moves, drag to escape.

A brain sees exactly what a player sees (snapshots, events, the welcome's catalogue) and answers
with protocol messages ``(type, fields)``. Kinds:

* ``idle`` — says ready, then stands still (the attacker's sparring dummy);
* ``attacker`` — walks to the start placement of a move from the catalogue (its ``relation`` and
  ``distance`` to the opponent), picks a move as soon as the server offers one, and lets the
  attacker QP do the rest; after an escape it tries the next move. With ``prefer`` (a move name,
  ``topowrestle bot --move NAME``) it aims for that move only and picks nothing else, e.g. to try out
  a hold made in the posture editor;
* ``escaper`` — when attacked, escapes the way the paper recommends (§4.4: the efficient escape
  reduces the writhe with little motion): it drops to its knees, ducking the head forward and down
  out of the attacker's arms, with two drags (pelvis and head);
* ``sparring`` — both of the above.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal, get_args

import numpy as np

from topowrestle.bots.client import Poses
from topowrestle.control.placement import KNEEL_DRAGS, KNEEL_SECONDS, attacker_root

Message = tuple[str, dict]

#: Walking: proportional gains (1/s), the distance (m) at which a placement counts as reached, and
#: the clearance kept from the opponent's root while circling it (m).
POSITION_GAIN = 1.5
HEADING_GAIN = 2.5
ARRIVED_M = 0.04
CIRCLE_RADIUS_M = 0.95
#: Walk intents are re-sent only when they change by more than this (m/s, rad/s).
WALK_RESEND = 0.03
#: Re-send a pick not answered by an attack after this many seconds.
PICK_RETRY_S = 0.5

#: The kneeling escape (per the paper's rear-choke example): the control layer's drags (segment,
#: fraction along it, offset in the wrestler's frame), each ramped in over ESCAPE_RAMP_S seconds.
ESCAPE_DRAGS = KNEEL_DRAGS
ESCAPE_RAMP_S = KNEEL_SECONDS


def wrap(angle: float) -> float:
    """``angle`` in (−π, π]."""
    return math.atan2(math.sin(angle), math.cos(angle))


def placement(relation: str, distance: float, opponent: tuple[float, float, float]) -> tuple[float, float, float]:
    """Where the attacker's root should stand (x, y, heading in (−π, π]) for a move starting at
    ``relation``, ``distance`` metres from the opponent's root (protocol.md, "moves" in welcome): the
    control layer's placement table, the one the FSM was built from."""
    x, y, heading = attacker_root(relation, distance, opponent)
    return x, y, wrap(heading)


def walk_toward(me: tuple[float, float, float], goal: tuple[float, float, float],
                obstacle: tuple[float, float], max_speed: float, max_turn: float) -> tuple[float, float, float]:
    """Walk intent (forward, left m/s; turn rad/s) bringing ``me`` to ``goal`` without walking through
    the opponent: while the straight line passes close to it, circle it at ``CIRCLE_RADIUS_M``."""
    pos, target, obs = np.array(me[:2]), np.array(goal[:2]), np.array(obstacle)
    waypoint = target
    if np.linalg.norm(target - pos) > 0.15:
        a_me = math.atan2(*(pos - obs)[::-1])
        a_goal = math.atan2(*(target - obs)[::-1])
        delta = wrap(a_goal - a_me)
        if abs(delta) > 0.35:  # the goal is round the other side: go around
            radius = max(CIRCLE_RADIUS_M, float(np.linalg.norm(pos - obs)))
            step = math.copysign(min(abs(delta), 0.6), delta)
            waypoint = obs + radius * np.array([math.cos(a_me + step), math.sin(a_me + step)])
    error = waypoint - pos
    if np.linalg.norm(target - pos) < ARRIVED_M:
        error = np.zeros(2)
    velocity = POSITION_GAIN * error
    speed = float(np.linalg.norm(velocity))
    if speed > max_speed:
        velocity *= max_speed / speed
    heading = me[2]
    # Face the goal heading near the goal; face the opponent while circling (it is what one watches).
    wanted = goal[2] if np.linalg.norm(target - pos) < 0.6 else math.atan2(*(obs - pos)[::-1])
    turn = float(np.clip(HEADING_GAIN * wrap(wanted - heading), -max_turn, max_turn))
    c, s = math.cos(heading), math.sin(heading)
    return float(c * velocity[0] + s * velocity[1]), float(-s * velocity[0] + c * velocity[1]), turn


@dataclass
class Brain:
    """A bot's policy. ``attack``: seek and pick moves; ``escape``: kneel out of attacks."""

    seat: int
    welcome: dict
    attack: bool = True
    escape: bool = False
    react_progress: float = 0.35  # the escaper starts kneeling once the attack is this far
    prefer: str | None = None  # aim for this move only (when the catalogue has it)
    _sent_walk: tuple[float, float, float] = (0.0, 0.0, 0.0)
    _ready_sent: bool = False
    _picked_at: float = -1e9
    _target: int = 0
    _escape_started: float | None = None
    _grabs: list[np.ndarray] = field(default_factory=list)
    _ramp_sent: float = 0.0

    @property
    def catalogue(self) -> list[dict]:
        """Moves this bot aims for: ``prefer`` alone if the catalogue has it, else those launchable as
        attacks (counters only come up mid-attack)."""
        preferred = [m for m in self.welcome["moves"] if m["name"] == self.prefer]
        return preferred or [m for m in self.welcome["moves"] if not m.get("counter")] or self.welcome["moves"]

    def on_event(self, event: dict) -> list[Message]:
        if event["kind"] == "escape" and event.get("seat") != self.seat:
            self._target += 1  # that one was escaped: try the next move of the catalogue
        if event["kind"] in ("countdown", "match_over"):
            self._escape_started, self._grabs = None, []
        return []

    def on_snapshot(self, snapshot: dict, poses: Poses) -> list[Message]:
        phase = snapshot["phase"]
        out: list[Message] = []
        if phase == "waiting":
            if not self._ready_sent and snapshot["players"][1 - self.seat]["taken"]:
                self._ready_sent = True
                out.append(("ready", {}))
            return out
        self._ready_sent = False
        if snapshot["paused"] or phase in ("countdown", "round_over", "over"):
            return self._walk(out, (0.0, 0.0, 0.0))
        attacked = phase == "attack" and snapshot["attacker"] == 1 - self.seat
        if self.escape:
            out.extend(self._escape(snapshot, poses, attacked))
        if phase == "attack":
            return self._walk(out, (0.0, 0.0, 0.0))
        if not self.attack:
            return out
        moves = snapshot["moves"]
        if moves:
            now = snapshot["clock"]
            if now - self._picked_at >= PICK_RETRY_S:
                wanted = self.catalogue[self._target % len(self.catalogue)]["name"]
                self._picked_at = now
                if wanted in moves or self.prefer is None:
                    out.append(("pick", {"move": wanted if wanted in moves else moves[0]}))
            return self._walk(out, (0.0, 0.0, 0.0))
        move = self.catalogue[self._target % len(self.catalogue)]
        me, opponent = poses.root(self.seat), poses.root(1 - self.seat)
        goal = placement(move["relation"], move["distance"], opponent)
        limits = self.welcome["limits"]
        return self._walk(out, walk_toward(me, goal, opponent[:2], 0.6 * limits["max_walk_speed"],
                                           0.75 * limits["max_turn_rate"]))

    def _walk(self, out: list[Message], walk: tuple[float, float, float]) -> list[Message]:
        if max(abs(a - b) for a, b in zip(walk, self._sent_walk, strict=True)) > WALK_RESEND or (
                walk == (0.0, 0.0, 0.0) != self._sent_walk):
            self._sent_walk = walk
            out.append(("walk", {"forward": walk[0], "left": walk[1], "turn": walk[2]}))
        return out

    def _escape(self, snapshot: dict, poses: Poses, attacked: bool) -> list[Message]:
        """Kneel out of the attack: two drags ramped to their offsets; let go when it is over."""
        segment_index = {s["name"]: k for k, s in enumerate(self.welcome["skeleton"]["segments"])}
        if not attacked:
            if self._escape_started is None:
                return []
            self._escape_started, self._grabs = None, []
            return [("drag_end", {"drag": k}) for k in range(len(ESCAPE_DRAGS))]
        progress = snapshot["progress"] or 0.0
        now = snapshot["clock"]
        heading = poses.root(self.seat)[2]
        c, s = math.cos(heading), math.sin(heading)
        if self._escape_started is None:
            if progress < self.react_progress:
                return []
            self._escape_started, self._grabs, self._ramp_sent = now, [], 0.0
            out = []
            for k, (name, fraction, _) in enumerate(ESCAPE_DRAGS):
                a, b = poses.segments[self.seat, segment_index[name]]
                point = a + fraction * (b - a)
                self._grabs.append(point)
                out.append(("drag_start", {"drag": k, "segment": segment_index[name], "fraction": fraction,
                                           "target": [float(v) for v in point]}))
            return out
        ramp = min(1.0, (now - self._escape_started) / ESCAPE_RAMP_S)
        if ramp <= self._ramp_sent:
            return []  # fully down: the drags hold their targets until let go
        self._ramp_sent = ramp
        out = []
        floor = self.welcome["limits"]["arena_floor_m"]
        for k, (_, _, (fwd, left, up)) in enumerate(ESCAPE_DRAGS):
            offset = np.array([c * fwd - s * left, s * fwd + c * left, up])
            target = self._grabs[k] + ramp * offset
            target[2] = max(target[2], floor)
            out.append(("drag_move", {"drag": k, "target": [float(v) for v in target]}))
        return out


#: Bot kinds → (attacks, escapes).
BotKind = Literal["idle", "attacker", "escaper", "sparring"]
KINDS: dict[BotKind, tuple[bool, bool]] = {"idle": (False, False), "attacker": (True, False),
                                           "escaper": (False, True), "sparring": (True, True)}
BOT_KINDS: tuple[BotKind, ...] = get_args(BotKind)
assert tuple(KINDS) == BOT_KINDS


def make_brain(kind: str, seat: int, welcome: dict, react_progress: float = 0.35, prefer: str | None = None) -> Brain:
    """The brain of a bot ``kind``: idle | attacker | escaper | sparring; ``prefer``: a move to aim for."""
    if kind not in KINDS:
        raise ValueError(f"unknown bot kind {kind!r}; known: {', '.join(KINDS)}")
    attack, escape = KINDS[kind]
    return Brain(seat, welcome, attack=attack, escape=escape, react_progress=react_progress, prefer=prefer)
