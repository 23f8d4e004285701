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
  out of the attacker's arms, with two drags (pelvis and head); caught by the neck from behind (a rear
  choke, a rear headlock), it dives forward instead (the same two drags, further forward: the head away
  from the attacker, out of its arm's reach) — kneeling straight down, the arm follows the neck down
  and wraps it again; caught by the neck from the front (a front headlock) it sits back out of it,
  away from the attacker; caught round the torso from behind (a rear bear hug) it slips down out of
  the arms with one arm raised (pelvis and right hand: kneeling, its arms caught on the hug's);
* ``sparring`` — both of the above.

Every kind plays at a **level** (``easy``, ``normal``, ``hard``; ``Level``): how long it takes to react to
an offer or a counter (a human's reaction time, with jitter), how often it does not notice one at a
glance, when its escape starts and how far it kneels. A bot never picks an offer the instant it appears:
at least ``reaction_s − jitter_s`` of game time (0.3 s even on ``hard``) pass first, as for a person
who sees the icon and presses its key.
"""

from __future__ import annotations

import math
import random
from dataclasses import dataclass, field
from typing import Literal, get_args

import numpy as np

from topowrestle.bots.client import Poses
from topowrestle.control.placement import (
    BACK_OUT_DRAGS,
    DIVE_DRAGS,
    KNEEL_DRAGS,
    KNEEL_SECONDS,
    SLIP_OUT_DRAGS,
    attacker_root,
)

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
#: The escape from a hold round the neck (a tangle of the defender's ``NECK_CHAIN``) taken from behind
#: (``behind``): the control layer's forward dive, the same drags and ramp.
REAR_ESCAPE_DRAGS = DIVE_DRAGS
#: The escape from a hold round the neck taken from the front (``in_front``): the control layer's
#: sitting back out of it, away from the attacker, the same drags and ramp.
FRONT_ESCAPE_DRAGS = BACK_OUT_DRAGS
#: The escape from arms round the torso (a tangle of the defender's ``TORSO_CHAIN``) taken from behind:
#: the control layer's slipping down out of them with one arm raised (other grabs, the same ramp).
TORSO_ESCAPE_DRAGS = SLIP_OUT_DRAGS
NECK_CHAIN = "neck_head"
TORSO_CHAIN = "torso"
ESCAPE_RAMP_S = KNEEL_SECONDS
assert [d[:2] for d in ESCAPE_DRAGS] == [d[:2] for d in REAR_ESCAPE_DRAGS] == [d[:2] for d in FRONT_ESCAPE_DRAGS]


@dataclass(frozen=True)
class Level:
    """How humanly a bot plays (times in game seconds: they stand still while the match is paused).

    ``reaction_s`` ± ``jitter_s`` (uniform): from an offer (or a counter) first shown to the bot's pick;
    ``miss_chance``: at each glance (one per reaction time) the chance the bot does not notice an offer
    it could pick — it looks again one reaction time later; ``escape_progress``: the attack's progress
    (0..1) at which the defending bot starts its escape, plus one reaction time; ``escape_depth``: the
    fraction of the kneeling drags' offsets it reaches (1: the full escape); ``counters``: whether it
    picks the counters it is offered while attacked; ``walk_share``: the share of the top walking and
    turning speeds it walks to a placement with.
    """

    reaction_s: float
    jitter_s: float
    miss_chance: float
    escape_progress: float
    escape_depth: float
    counters: bool
    walk_share: float = 0.6

    def reaction(self, rng: random.Random) -> float:
        """One reaction time (s), never below 0.3 s: nobody presses a key faster after seeing an icon."""
        return max(0.3, self.reaction_s + rng.uniform(-self.jitter_s, self.jitter_s))


BotLevel = Literal["easy", "normal", "hard"]
#: The levels (protocol.md §1 ``bot_level``; ``topowrestle bot --level``). ``easy`` is slow to react and
#: to walk, misses many offers at first glance, escapes late and only half way and never counters: a
#: new player can win rounds.
LEVELS: dict[str, Level] = {
    "easy": Level(reaction_s=1.0, jitter_s=0.3, miss_chance=0.4, escape_progress=0.6, escape_depth=0.5,
                  counters=False, walk_share=0.35),
    "normal": Level(reaction_s=0.5, jitter_s=0.15, miss_chance=0.1, escape_progress=0.35, escape_depth=1.0,
                    counters=True),
    "hard": Level(reaction_s=0.3, jitter_s=0.0, miss_chance=0.0, escape_progress=0.25, escape_depth=1.0,
                  counters=True, walk_share=0.75),
}
BOT_LEVELS: tuple[BotLevel, ...] = get_args(BotLevel)
assert tuple(LEVELS) == BOT_LEVELS
DEFAULT_LEVEL: BotLevel = "normal"


class Reactions:
    """When a bot acts on each thing it is offered: a human's reaction time after it shows, with glances
    that may miss it (``Level``). Keyed by move name; an offer that goes away is forgotten, so one that
    comes back is reacted to afresh."""

    def __init__(self, level: Level, rng: random.Random) -> None:
        self.level, self.rng = level, rng
        self._glance: dict[str, float] = {}  # move → game time of the next look at it
        self._noticed: set[str] = set()

    def ready(self, offered: list[str], now: float) -> list[str]:
        """The moves of ``offered`` (in order) the bot has noticed by game time ``now``."""
        for name in list(self._glance):
            if name not in offered:
                del self._glance[name]
                self._noticed.discard(name)
        for name in offered:
            if name not in self._glance:
                self._glance[name] = now + self.level.reaction(self.rng)
            elif name not in self._noticed and now >= self._glance[name]:
                if self.rng.random() >= self.level.miss_chance:
                    self._noticed.add(name)
                else:
                    self._glance[name] = now + self.level.reaction(self.rng)
        return [name for name in offered if name in self._noticed]

    def clear(self) -> None:
        self._glance.clear()
        self._noticed.clear()


def wrap(angle: float) -> float:
    """``angle`` in (−π, π]."""
    return math.atan2(math.sin(angle), math.cos(angle))


def placement(relation: str, distance: float, opponent: tuple[float, float, float]) -> tuple[float, float, float]:
    """Where the attacker's root should stand (x, y, heading in (−π, π]) for a move starting at
    ``relation``, ``distance`` metres from the opponent's root (protocol.md, "moves" in welcome): the
    control layer's placement table, the one the FSM was built from."""
    x, y, heading = attacker_root(relation, distance, opponent)
    return x, y, wrap(heading)


def _seen_from(me: tuple[float, float, float], other: tuple[float, float, float]) -> tuple[float, float]:
    """Where ``other``'s root (x, y, heading) stands in ``me``'s frame: (forward, left) metres."""
    dx, dy = other[0] - me[0], other[1] - me[1]
    c, s = math.cos(me[2]), math.sin(me[2])
    return c * dx + s * dy, -s * dx + c * dy


def behind(me: tuple[float, float, float], other: tuple[float, float, float]) -> bool:
    """Whether ``other``'s root (x, y, heading) stands behind ``me`` — within 45° of straight back, as
    a ``behind`` placement does (the side placements stand at 90°, ``front`` ahead)."""
    forward, left = _seen_from(me, other)
    return forward < -abs(left)


def in_front(me: tuple[float, float, float], other: tuple[float, float, float]) -> bool:
    """Whether ``other``'s root stands in front of ``me`` — within 45° of straight ahead, as a ``front``
    placement does."""
    forward, left = _seen_from(me, other)
    return forward > abs(left)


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
    #: A scripted escape trigger (tests, tools): the escape starts the tick the attack is this far, with no
    #: reaction time. None (every hosted bot): the level's ``escape_progress`` plus one reaction time.
    react_progress: float | None = None
    prefer: str | None = None  # aim for this move only (when the catalogue has it)
    level: Level = LEVELS[DEFAULT_LEVEL]
    seed: int | None = None  # of the reaction times' random draws (None: unpredictable, as a person)
    _reactions: Reactions = field(init=False)
    _counters: Reactions = field(init=False)
    _escape_at: float | None = None  # game time the escape will start (one reaction after the trigger)
    _sent_walk: tuple[float, float, float] = (0.0, 0.0, 0.0)
    _ready_sent: bool = False
    _picked_at: float = -1e9
    _target: int = 0
    _escape_started: float | None = None
    _grabs: list[np.ndarray] = field(default_factory=list)
    _ramp_sent: float = 0.0
    _escape_drags: tuple[tuple[str, float, tuple[float, float, float]], ...] = ESCAPE_DRAGS
    #: Game times (s) at which this bot started an escape, every one so far (tools: ``bots.trial``).
    escapes_started: list[float] = field(default_factory=list)

    def __post_init__(self) -> None:
        rng = random.Random(self.seed)
        self._reactions, self._counters = Reactions(self.level, rng), Reactions(self.level, rng)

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
            self._escape_started, self._escape_at, self._grabs = None, None, []
            self._reactions.clear()
            self._counters.clear()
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
        now = snapshot["clock"]
        if self.escape:
            out.extend(self._escape(snapshot, poses, attacked))
        if phase == "attack":
            noticed = self._counters.ready(snapshot["moves"] if attacked else [], now)
            if attacked and self.attack and self.level.counters and noticed and now - self._picked_at >= PICK_RETRY_S:
                self._picked_at = now
                out.append(("pick", {"move": noticed[0]}))
            return self._walk(out, (0.0, 0.0, 0.0))
        self._counters.clear()
        if not self.attack:
            return out
        move = self.catalogue[self._target % len(self.catalogue)]
        wanted = move["name"]
        # Offers it would never pick (``prefer`` another move) do not stop it on its way to its placement.
        moves = [m for m in snapshot["moves"] if self.prefer is None or m == wanted]
        if moves:
            noticed = self._reactions.ready(moves, now)
            choice = wanted if wanted in noticed else (noticed[0] if noticed and self.prefer is None else None)
            if choice is not None and now - self._picked_at >= PICK_RETRY_S:
                self._picked_at = now
                out.append(("pick", {"move": choice}))
            return self._walk(out, (0.0, 0.0, 0.0))
        self._reactions.clear()
        me, opponent = poses.root(self.seat), poses.root(1 - self.seat)
        goal = placement(move["relation"], move["distance"], opponent)
        limits = self.welcome["limits"]
        share = self.level.walk_share
        return self._walk(out, walk_toward(me, goal, opponent[:2], share * limits["max_walk_speed"],
                                           min(1.0, share + 0.15) * limits["max_turn_rate"]))

    def _walk(self, out: list[Message], walk: tuple[float, float, float]) -> list[Message]:
        if max(abs(a - b) for a, b in zip(walk, self._sent_walk, strict=True)) > WALK_RESEND or (
                walk == (0.0, 0.0, 0.0) != self._sent_walk):
            self._sent_walk = walk
            out.append(("walk", {"forward": walk[0], "left": walk[1], "turn": walk[2]}))
        return out

    def _escape_for(self, snapshot: dict, poses: Poses) -> tuple[tuple[str, float, tuple[float, float, float]], ...]:
        """The escape from this attack, by what a player sees of it: whether it catches the neck
        (``NECK_CHAIN``, the snapshot's ``move`` looked up in the welcome's catalogue) and where its
        attacker stands. Caught by the neck from behind: dive forward (``REAR_ESCAPE_DRAGS``); from the
        front: sit back out (``FRONT_ESCAPE_DRAGS``) — both away from the attacker, whose arm follows a
        neck kneeling straight down; caught round the torso from behind: slip down out of the arms with
        one arm raised (``TORSO_ESCAPE_DRAGS``), the defender's arms over the hug catch on the
        attacker's when it kneels; anything else: kneel out (``ESCAPE_DRAGS``)."""
        move = next((m for m in self.welcome["moves"] if m["name"] == snapshot.get("move")), None)
        chains = {chain for _, chain in move.get("tangles", ())} if move is not None else set()
        me, attacker = poses.root(self.seat), poses.root(1 - self.seat)
        if NECK_CHAIN not in chains:
            return TORSO_ESCAPE_DRAGS if TORSO_CHAIN in chains and behind(me, attacker) else ESCAPE_DRAGS
        if behind(me, attacker):
            return REAR_ESCAPE_DRAGS
        return FRONT_ESCAPE_DRAGS if in_front(me, attacker) else ESCAPE_DRAGS

    def _escape(self, snapshot: dict, poses: Poses, attacked: bool) -> list[Message]:
        """Kneel out of the attack (out of a neck hold from behind or in front, away from the attacker:
        ``_escape_for``):
        two drags ramped to their offsets; let go when it is over."""
        segment_index = {s["name"]: k for k, s in enumerate(self.welcome["skeleton"]["segments"])}
        if not attacked:
            self._escape_at = None
            if self._escape_started is None:
                return []
            self._escape_started, self._grabs = None, []
            return [("drag_end", {"drag": k}) for k in range(len(self._escape_drags))]
        progress = snapshot["progress"] or 0.0
        now = snapshot["clock"]
        heading = poses.root(self.seat)[2]
        c, s = math.cos(heading), math.sin(heading)
        if self._escape_started is None:
            human = self.react_progress is None
            trigger = self.level.escape_progress if self.react_progress is None else self.react_progress
            if self._escape_at is None and progress >= trigger:
                self._escape_at = now + (self.level.reaction(self._reactions.rng) if human else 0.0)
            if self._escape_at is None or now < self._escape_at:
                return []
            self._escape_started, self._grabs, self._ramp_sent = now, [], 0.0
            self.escapes_started.append(now)
            self._escape_drags = self._escape_for(snapshot, poses)
            out = []
            for k, (name, fraction, _) in enumerate(self._escape_drags):
                a, b = poses.segments[self.seat, segment_index[name]]
                point = a + fraction * (b - a)
                self._grabs.append(point)
                out.append(("drag_start", {"drag": k, "segment": segment_index[name], "fraction": fraction,
                                           "target": [float(v) for v in point]}))
            return out
        ramp = self.level.escape_depth * min(1.0, (now - self._escape_started) / ESCAPE_RAMP_S)
        if ramp <= self._ramp_sent:
            return []  # fully down: the drags hold their targets until let go
        self._ramp_sent = ramp
        out = []
        floor = self.welcome["limits"]["arena_floor_m"]
        for k, (_, _, (fwd, left, up)) in enumerate(self._escape_drags):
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


def make_brain(kind: str, seat: int, welcome: dict, react_progress: float | None = None, prefer: str | None = None,
               level: str = DEFAULT_LEVEL, seed: int | None = None) -> Brain:
    """The brain of a bot ``kind`` (idle | attacker | escaper | sparring) at ``level`` (easy | normal |
    hard); ``prefer``: a move to aim for; ``react_progress``: a scripted escape trigger replacing the level's
    (the escape starts as soon as the attack is that far, without a reaction time)."""
    if kind not in KINDS:
        raise ValueError(f"unknown bot kind {kind!r}; known: {', '.join(KINDS)}")
    if level not in LEVELS:
        raise ValueError(f"unknown bot level {level!r}; known: {', '.join(LEVELS)}")
    attack, escape = KINDS[kind]
    return Brain(seat, welcome, attack=attack, escape=escape, react_progress=react_progress, prefer=prefer,
                 level=LEVELS[level], seed=seed)
