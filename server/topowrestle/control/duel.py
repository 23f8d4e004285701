"""Two wrestlers stepped together: the attacker's QP, then the defender's (paper §4.4).

``Duel`` is the numerical heart of a match, with no clock, network or rules: each ``tick`` runs the
attacker step (eq. 10–14: track the move's tangles under the σ bound) and then the defender step
(eq. 15–18: the player's drags under the same bound, against the attacker's new pose). The match
layer, the headless ``topowrestle sim`` and the bots all drive it the same way.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from topowrestle.body import Skeleton
from topowrestle.control.context import BodyState, PairState
from topowrestle.control.geometry import segment_distances
from topowrestle.control.limits import (
    CapsuleClearance,
    Compliance,
    Floor,
    JointLimits,
    Limit,
    SelfClearance,
    StepBound,
    SupportLimit,
    UprightTrunk,
    WritheBound,
)
from topowrestle.control.moves import Move
from topowrestle.control.qp import DEFAULT_SOLVER, QPSolver, make_solver
from topowrestle.control.step import StepReport, StepSettings, take_step
from topowrestle.control.tasks import (
    BalanceTask,
    DesignedPostureTask,
    DragTask,
    FootContactTask,
    Grip,
    GripTask,
    HeldGripTask,
    PostureTask,
    RootTask,
    ScaledTask,
    SeparationTask,
    Tangle,
    Task,
    WritheOnlyTask,
    WritheTask,
    YieldTask,
    tangle_block,
)
from topowrestle.topology import TopologyCoordinates, topology_coordinates

#: How fast commanded topology coordinates may move toward a move's goal (per second).
#: The paper steps the target to (w + Δw, c + Δc, d + Δd) each tick, never jumping (§4.2).
WRITHE_RATE = 0.35
#: Walking stops at contact (``Duel._stop_at_contact``): capsule pairs closer than this (m) restrict the
#: walk, which may close their clearance down to ``WALK_SKIN_M`` (m) but no further.
WALK_CONTACT_M = 0.15
WALK_SKIN_M = 0.01
CENTER_RATE = 0.3
DENSITY_RATE = 0.6
#: A yielding defender standing still holds its root's x, y and heading with this weight (below a
#: drag's 200): pressure moves its limbs and spine, not its stance.
STANCE_WEIGHT = 100.0
#: Walking: each tick the gliding feet move this fraction of the way back to the standing stance under
#: the root (``Duel._glide``).
STANCE_RATE = 0.1
#: Walking in: an attack's tangles and grips are fully on once the attacker's root is within this many
#: metres and radians of the move's start placement (nothing at 1.5 times these), or once one of the
#: move's tangles is this far to its goal (the attack was already under way).
APPROACH_NEAR = 0.10
APPROACH_TURN = math.radians(15.0)
APPROACH_ENGAGED = 0.25
#: Engaged at its placement, the attacker walks on until its root is within ``ARRIVED_M`` m and
#: ``ARRIVED_TURN`` rad of it (at most ``ARRIVE_S`` s more): engaging only latches the tangles on, and a
#: root let go at the first tick within ``APPROACH_NEAR`` stood ~9 cm off for the whole attack (a rear
#: headlock started 9.5 cm behind and to the right of its placement stalls at 0.28 of its goal).
ARRIVED_M = 0.01
ARRIVED_TURN = math.radians(2.0)
ARRIVE_S = 0.5
#: A grip counts as closed (the defender is then held by it, ``HeldGripTask``) within this many metres
#: of closing, and lets go once pulled more than ``GRIP_RELEASE`` open.
GRIP_CLOSED = 0.02
GRIP_RELEASE = 0.08
#: A held landmark is kept at least this far (m) beyond contact with the hand.
GRIP_SKIN = 0.005
#: Designed postures (``DesignedPostureTask``): the attacker's pull is off below ``SHAPE_FROM`` of its
#: tangles' progress and full (weight ``SHAPE_WEIGHT``) from ``SHAPE_FULL``; the defender is held toward
#: its designed posture in proportion to the attack's progress, up to ``HELD_WEIGHT`` (< a drag's 200).
SHAPE_FROM = 0.6
SHAPE_FULL = 0.9
SHAPE_WEIGHT = 4.0
HELD_WEIGHT = 30.0
#: The attacker's trunk may flex this much (rad) beyond its designed posture's (``UprightTrunk``).
FLEX_MARGIN = 0.1


def approach(current: TopologyCoordinates, goal: TopologyCoordinates, dt: float) -> TopologyCoordinates:
    """Coordinates one tick from ``current`` toward ``goal``, each attribute moving at a bounded rate."""

    def toward(a: float, b: float, rate: float) -> float:
        step = rate * dt
        return a + max(-step, min(step, b - a))

    return TopologyCoordinates(
        toward(current.writhe, goal.writhe, WRITHE_RATE),
        (toward(current.center[0], goal.center[0], CENTER_RATE),
         toward(current.center[1], goal.center[1], CENTER_RATE)),
        toward(current.density, goal.density, DENSITY_RATE),
    )


def _turned(points: np.ndarray, center: np.ndarray, angle: float) -> np.ndarray:
    """``points`` (..., 2) world xy metres rotated by ``angle`` rad (counter-clockwise) about ``center`` (2,)."""
    c, s = math.cos(angle), math.sin(angle)
    rel = points - center
    return center + np.stack([c * rel[..., 0] - s * rel[..., 1], s * rel[..., 0] + c * rel[..., 1]], axis=-1)


@dataclass
class Drag:
    """A player's drag: a point at ``fraction`` along ``segment`` pulled toward ``target`` (world, m)."""

    segment: int
    fraction: float
    target: np.ndarray


@dataclass
class Wrestler:
    """Per-wrestler control state that persists between ticks (anchors, drags, intents, solver)."""

    solver: QPSolver
    foot_anchors: np.ndarray  # (2, 2, 3) both endpoints of both feet, world metres
    posture: np.ndarray  # (dof,) joint reference (root entries unused)
    drags: dict[int, Drag] = field(default_factory=dict)
    walk: tuple[float, float, float] = (0.0, 0.0, 0.0)  # forward m/s, left m/s, turn rad/s (body frame)
    ik_mode: bool = False
    ik_writhes: dict[Tangle, float] = field(default_factory=dict)
    #: Commanded coordinates per chain pair (attacker chain, defender chain), last tick's target: its
    #: center and density are stepped on from there (they start at the measured ones when the
    #: tracking starts); its writhe is not reused (see ``_tasks``). Cleared by a new move and by IK mode.
    commanded: dict[tuple[str, str], TopologyCoordinates] = field(default_factory=dict)
    failures: int = 0
    #: The current attack has reached its start placement (``Duel.approach_scale``); reset by ``set_roles``.
    engaged: bool = False
    #: Ticks since ``engaged`` while still walking the last of the way in (``Duel._walking_in``), None
    #: once arrived (or engaged by an attack already under way: no walk). Reset by ``set_roles``.
    walking_in: int | None = 0


def _support_center(anchors: np.ndarray) -> np.ndarray:
    """The midpoint (2,) world xy m of the planted feet's anchors (n_feet, 2, 3): ``BalanceTask``'s support."""
    return anchors[..., :2].reshape(-1, 2).mean(axis=0)


def _clamp(value: float, limit: float) -> float:
    """``value`` within ±``limit`` (NaN stays NaN, as with np.clip)."""
    return value if value != value else min(max(value, -limit), limit)


@dataclass(frozen=True)
class TickReport:
    """One tick: both steps' reports (attacker first), the roles and the attack's progress (0..1, None
    without an attack). The Duel only measures: whether an attack is escaped or locked is the match's
    call (``topowrestle.match.rules``)."""

    tick: int
    attacker: int
    steps: tuple[StepReport, StepReport]
    seconds: float
    progress: float | None = None


class Duel:
    """Two wrestlers of one skeleton, stepped attacker-then-defender at ``dt`` seconds per tick.

    Wrestlers are numbered 0 and 1; ``attacker`` says which one attacks (0 by default, also in the
    free phase, where it only fixes the step order). ``move`` (optional) is the attacker's current
    attack; its tangles are tracked with targets approaching the goal coordinates gradually.
    ``track(tangles)`` narrows what the attacker tracks to an explicit tuple (the FSM's next edge,
    ``topowrestle.fsm``); progress still measures the whole move. The attack lasts until the caller
    ends it (``set_roles(attacker, None)``). The defender gives way to the attacker's pressure
    (``limits.Compliance``, ``tasks.YieldTask``); ``yielding=False`` makes it the paper's rigid defender
    (eq. 15–18 alone), kept for tests that compare against it.
    """

    def __init__(self, skeleton: Skeleton, q0: np.ndarray, q1: np.ndarray, dt: float = 1.0 / 60.0,
                 solver: str = DEFAULT_SOLVER, settings: StepSettings | None = None, yielding: bool = True) -> None:
        self.skeleton = skeleton
        self.dt = float(dt)
        self.settings = settings or StepSettings()
        self.feet = (skeleton.end_effectors["left_foot"], skeleton.end_effectors["right_foot"])
        bodies = [BodyState.of(skeleton, q0), BodyState.of(skeleton, q1)]
        self.wrestlers = [self._new_wrestler(b, solver) for b in bodies]
        self.attacker = 0
        self.move: Move | None = None
        self.tracked: tuple[Tangle, ...] | None = None  # None: the move's full set (see ``track``)
        self.tick_count = 0
        #: The grips closed on the defender (``GRIP_CLOSED``; let go beyond ``GRIP_RELEASE``): index into
        #: ``move.grips`` → where the landmark was in the hand's frame when it closed (3,), m. The
        #: defender's step keeps each landmark there (``HeldGripTask``).
        self.held: dict[int, np.ndarray] = {}
        self._designed_cache: tuple[Move, tuple[np.ndarray, np.ndarray]] | None = None
        #: The defender's yielding (``Compliance``, the default): the attacker's step may press its arms
        #: and trunk a little, its own step gives way. None (``yielding=False``): a rigid defender, the
        #: paper's eq. 15–18 alone.
        self.compliance: Compliance | None = Compliance.of(skeleton) if yielding else None
        #: (n_segments, n_segments) 0..1 per attacker × defender segment pair: how much of the compliance's
        #: press and σ margins the pair may use in the attacker's step (``_update_pressing``, each tick;
        #: the two limits below read it, in place).
        self.pressing = np.ones((skeleton.n_segments, skeleton.n_segments))
        #: Limits shared by both wrestlers; each step adds its wrestler's own ``SupportLimit``.
        self.limits: list[Limit] = [StepBound(), JointLimits(),
                                    WritheBound(compliance=self.compliance, pressing=self.pressing),
                                    CapsuleClearance(compliance=self.compliance, pressing=self.pressing),
                                    SelfClearance(), Floor()]
        self._pair = PairState.of(bodies[0], bodies[1])
        #: The standing stance: both feet's endpoints (2, 2, 2) in the root's frame (x forward, y left, m)
        #: of the neutral configuration, where walking brings the feet back to (``_glide``).
        neutral = skeleton.neutral()
        self._stance = BodyState.of(skeleton, neutral).segments[list(self.feet)][..., :2] - neutral[:2]
        index = {name: k for k, name in enumerate(skeleton.dof_names)}
        self._flex_dofs = (index["root_pitch"], index["lumbar_flex"], index["thorax_flex"])
        #: (pair, tangles, their coordinates): ``tangle_coordinates``'s last answer.
        self._measured: tuple[PairState | None, tuple[Tangle, ...], list] = (None, (), [])

    def _new_wrestler(self, body: BodyState, solver: str) -> Wrestler:
        posture = self.skeleton.neutral()
        return Wrestler(make_solver(solver), body.segments[list(self.feet)].copy(), posture)

    # ------------------------------------------------------------------ state
    @property
    def defender(self) -> int:
        return 1 - self.attacker

    def body(self, wrestler: int) -> BodyState:
        return self._pair.body(0 if wrestler == self.attacker else 1)

    def q(self, wrestler: int) -> np.ndarray:
        return self.body(wrestler).q.copy()

    @property
    def pair(self) -> PairState:
        """Attacker × defender state (writhe matrix rows: attacker segments)."""
        return self._pair

    def set_roles(self, attacker: int, move: Move | None) -> None:
        """Make ``attacker`` (0 or 1) the attacker with ``move`` (None: no attack, free/IK phase)."""
        if attacker not in (0, 1):
            raise ValueError("attacker must be 0 or 1")
        if attacker != self.attacker:
            self._pair = PairState.of(self._pair.defender, self._pair.attacker)
            self.attacker = attacker
        self.move = move
        self.tracked = None
        w = self.wrestlers[attacker]
        # An attack already under way when it starts (a switch, an FSM state mid-hold: one of its
        # tangles ≥ APPROACH_ENGAGED of its goal) is engaged at once, with no walk; any other walks in.
        # Judged here, not while walking in: an arm brushing the defender on the way (a rear bear hug's
        # right arm × right arm reached 0.25 of its goal 25 cm out) must not end the walk.
        w.engaged = move is not None and self._formed() >= APPROACH_ENGAGED
        w.walking_in = None if w.engaged else 0
        self.held = {}
        self.set_ik_mode(False)

    @property
    def tracked_tangles(self) -> tuple[Tangle, ...]:
        """What the attacker tracks: the explicit ``track`` tuple, else the move's tangles (() without one)."""
        if self.move is None:
            return ()
        return self.move.tangles if self.tracked is None else self.tracked

    def track(self, tangles: tuple[Tangle, ...] | None) -> None:
        """Track exactly ``tangles`` (e.g. the FSM's next edge targets) instead of the move's full set;
        None goes back to the full set. Needs a move (``set_roles``); IK mode re-holds the new set."""
        self.tracked = None if tangles is None else tuple(tangles)
        w = self.wrestlers[self.attacker]
        if w.ik_mode:
            self.set_ik_mode(True)

    def set_ik_mode(self, on: bool, writhes: dict[Tangle, float] | None = None) -> None:
        """Attacker IK mode (§4.4 end): keep each tracked tangle's current writhe, follow drags otherwise.

        ``writhes`` (optional) holds chosen tangles at a given writhe instead of the measured one
        (the FSM builder untangles a limb by lowering its held writhe toward 0 tick by tick)."""
        w = self.wrestlers[self.attacker]
        w.ik_mode = bool(on) and self.move is not None
        w.commanded.clear()
        chosen = writhes or {}
        T = self._pair.T
        w.ik_writhes = {t: float(chosen[t]) if t in chosen else float(tangle_block(self.skeleton, T, t).sum())
                        for t in (self.tracked_tangles if w.ik_mode else ())}

    def tangle_coordinates(self) -> list[tuple[Tangle, TopologyCoordinates]]:
        """The tracked tangles (``tracked_tangles``) with their measured topology coordinates.

        Measured once per pose pair: the match reads them after a tick (for its snapshot) and the next
        tick's attacker step needs the very same ones (its targets approach from them)."""
        if self.move is None:
            return []
        tangles = self.tracked_tangles
        pair, cached, measured = self._measured
        if pair is not self._pair or cached != tangles:
            measured = [(t, topology_coordinates(tangle_block(self.skeleton, self._pair.T, t))) for t in tangles]
            self._measured = (self._pair, tangles, measured)
        return list(measured)

    def progress(self) -> float | None:
        """How far the current attack is: mean of clip(measured writhe / goal writhe, 0, 1), or None."""
        if self.move is None:
            return None
        ratios = [min(max(float(tangle_block(self.skeleton, self._pair.T, t).sum()) / t.writhe, 0.0), 1.0)
                  for t in self.move.tangles if abs(t.writhe) > 1e-9]
        return sum(ratios) / len(ratios) if ratios else 1.0

    # ------------------------------------------------------------------ intents
    def set_drag(self, wrestler: int, drag_id: int, segment: int, fraction: float, target: np.ndarray) -> None:
        if not 0 <= segment < self.skeleton.n_segments:
            raise ValueError(f"segment must be in [0, {self.skeleton.n_segments})")
        if not (0.0 <= fraction <= 1.0 and np.all(np.isfinite(target)) and np.shape(target) == (3,)):
            raise ValueError("fraction must be in [0, 1] and target three finite numbers")
        self.wrestlers[wrestler].drags[drag_id] = Drag(segment, float(fraction), np.array(target, float))

    def end_drag(self, wrestler: int, drag_id: int) -> None:
        self.wrestlers[wrestler].drags.pop(drag_id, None)

    def set_walk(self, wrestler: int, forward: float, left: float, turn: float, *, max_speed: float,
                 max_turn: float) -> None:
        """Walk intent in the wrestler's own frame: m/s forward and left, rad/s turning, each clamped to
        the caller's limits (±``max_speed`` m/s, ±``max_turn`` rad/s: the match's ``Settings``)."""
        # min/max on floats, not np.clip (~2 µs a call on a scalar; this runs for both wrestlers every tick)
        self.wrestlers[wrestler].walk = (_clamp(float(forward), max_speed), _clamp(float(left), max_speed),
                                         _clamp(float(turn), max_turn))

    # ------------------------------------------------------------------ the tick
    def _tasks(self, wrestler: int) -> list[Task]:
        w = self.wrestlers[wrestler]
        body = self.body(wrestler)
        support_before = _support_center(w.foot_anchors)  # (walking glides the anchors)
        # Only under an attack: in free play nobody presses, and both wrestlers are alike (a stance hold
        # on one of them made it settle ~100× slower than the other after a placement).
        yielding = self.compliance if wrestler == self.defender and self.move is not None else None
        tasks: list[Task] = [PostureTask(w.posture, compliance=yielding), SeparationTask(compliance=yielding)]
        if yielding is not None:
            # A defender nobody steers keeps the attack's tangles while it gives way; one the player
            # drags is free of that (escaping is the player's business).
            tasks.append(YieldTask(yielding, () if w.drags else self.tracked_tangles))
        forward, left, turn = w.walk
        if yielding is not None and not (forward or left or turn):
            # A pressed defender gives way with its limbs and spine, not by turning or sliding on its
            # planted feet: without this a rear bear hug turned the idle defender's root 31° in 5 s.
            # Below a drag's weight, so a dragged pelvis still moves (and kept while dragged: without it
            # a kneeling defender's knees crept 2 mm into the floor in the arm drag).
            tasks.append(RootTask(body.q[:2].copy(), float(body.q[3]), weight=STANCE_WEIGHT))
        if forward or left or turn:
            heading = body.q[3]
            c, s = math.cos(heading), math.sin(heading)
            velocity = np.array([c * forward - s * left, s * forward + c * left])
            velocity = self._stop_at_contact(wrestler, velocity)
            target_xy = body.q[:2] + velocity * self.dt
            tasks.append(RootTask(target_xy, heading + turn * self.dt))
            # Feet glide with the root while walking: the anchors follow the commanded displacement and
            # turn with it about the root. Anchors that only slid would leave a turn in the twisted legs,
            # which unwind it as soon as the turn stops (a wrestler could never face a new way).
            self._glide(w, body, velocity * self.dt, turn * self.dt)
        if wrestler == self.attacker and self.move is not None:
            tasks.extend(self._attack_tasks(w, body))  # (walking in moves the foot anchors: first)
        if wrestler == self.defender and self.move is not None and self.move.designed_posture is not None \
                and yielding is not None and not w.drags:
            # The hold on the defender: its passive posture goes toward the designed one as the attack
            # progresses (a nelson raises the arms, a front headlock bends it forward); a drag drops it.
            tasks.append(DesignedPostureTask(self._designed[1], self._attack_progress() * self.approach_scale(),
                                             weight=HELD_WEIGHT, gain=0.05))
        if yielding is not None and self.move is not None:  # (a rigid defender is not held)
            tasks.extend(HeldGripTask(self.move.grips[k], held, self._held_dofs(self.move.grips[k]))
                         for k, held in sorted(self.held.items()))
        tasks.append(FootContactTask(self.feet, w.foot_anchors))
        support = _support_center(w.foot_anchors)
        tasks.append(BalanceTask(support, lead=support - support_before))
        for drag in w.drags.values():
            tasks.append(DragTask(drag.segment, drag.fraction, drag.target))
        return tasks

    def _stop_at_contact(self, wrestler: int, velocity: np.ndarray) -> np.ndarray:
        """The root's walking velocity (2,) m/s, world xy, without what would walk into the other body.

        Walking stops at contact (it never pushes): for every pair of capsules (one of each body) closer
        than ``WALK_CONTACT_M``, the part of the velocity along their contact normal that closes the
        gap is cut so this tick's walk closes at most the clearance left above ``WALK_SKIN_M``. Sliding
        along the other body stays free. The clearance limit of the QP alone lets a whole-body walk step
        (linearised) sink in by a centimetre or more; this keeps the root task from asking for it."""
        mine, other = self.body(wrestler).segments, self.body(1 - wrestler).segments
        radii = self.skeleton.radii
        near = segment_distances(mine[:, None, 0], mine[:, None, 1], other[None, :, 0], other[None, :, 1])
        clearance = near.distance - radii[:, None] - radii[None, :]
        for i, j in zip(*np.nonzero(clearance < WALK_CONTACT_M), strict=True):
            normal = near.normal[i, j, :2]  # from the other body toward this one
            length = float(np.hypot(*normal))
            if length < 1e-9:
                continue  # touching axes (no direction): the QP's separation pushes them apart
            normal = normal / length
            closing = -float(velocity @ normal) * self.dt  # metres this tick's walk would close the gap by
            allowed = max(0.0, float(clearance[i, j]) - WALK_SKIN_M)
            if closing > allowed:
                velocity = velocity + normal * (closing - allowed) / self.dt
        return velocity

    def approach_scale(self) -> float:
        """How far the tangles and grips of the current attack are switched in, 0..1 (see "Walking in",
        ``docs/control.md``): 1 once the attacker has reached the move's start placement relative to the
        defender (within ``APPROACH_NEAR`` m and ``APPROACH_TURN`` rad) or the attack is already under
        way when it starts (one of its tangles ≥ ``APPROACH_ENGAGED`` of its goal: a switch, an FSM
        state mid-hold; judged by ``set_roles``);
        before that it ramps from 0 at 1.5 times those distances. Latched per attack (``set_roles``)."""
        w = self.wrestlers[self.attacker]
        if self.move is None or w.engaged:
            return 1.0
        error, turn = self.placement_error()
        scale = min(1.0, max(0.0, 3.0 - 2.0 * error / APPROACH_NEAR)) * \
            min(1.0, max(0.0, 3.0 - 2.0 * abs(turn) / APPROACH_TURN))
        if scale >= 1.0:
            w.engaged = True
        return scale

    def _walking_in(self, w: Wrestler) -> bool:
        """Whether the attacker still walks toward its start placement this tick: until its root is
        within ``ARRIVED_M`` / ``ARRIVED_TURN`` of it and its feet within ``ARRIVED_M`` of the standing
        stance under it (``_glide``), or ``ARRIVE_S`` after it engaged. Latched per attack."""
        if w.walking_in is None:
            return False
        if w.engaged:
            error, turn = self.placement_error()
            q = self.body(self.attacker).q
            stance = self._stance_under(q[:2], float(q[3]))
            feet = float(np.abs(w.foot_anchors[..., :2] - stance).max())  # (the walk brings them under it)
            if (max(error, feet) <= ARRIVED_M and abs(turn) <= ARRIVED_TURN) or w.walking_in * self.dt >= ARRIVE_S:
                w.walking_in = None
                return False
            w.walking_in += 1
        return True

    def placement_error(self) -> tuple[float, float]:
        """(metres, radians): how far the attacker's root is from the current move's start placement
        relative to the defender's root, horizontally, and how far its heading is turned from it."""
        if self.move is None:
            return 0.0, 0.0
        a, d = self.body(self.attacker).q, self.body(self.defender).q
        x, y, heading = self.move.start.attacker_root(d[:2], float(d[3]))
        return math.hypot(x - a[0], y - a[1]), float(np.angle(np.exp(1j * (heading - a[3]))))

    @property
    def _designed(self) -> tuple[np.ndarray, np.ndarray]:
        """The current move's designed (attacker, defender) configurations (cached per move)."""
        assert self.move is not None and self.move.designed_posture is not None
        cached = self._designed_cache
        if cached is None or cached[0] is not self.move:
            cached = (self.move, self.move.designed_posture.configurations(self.skeleton))
            self._designed_cache = cached
        return cached[1]

    def _attack_progress(self) -> float:
        """Mean clip(writhe / goal, 0, 1) over the move's tangles — the whole hold, whatever step of it
        is tracked (0 without any: with no tangles nothing is made, so nothing is shaped or held)."""
        tangles = [t for t in (self.move.tangles if self.move is not None else ()) if abs(t.writhe) > 1e-9]
        if not tangles:
            return 0.0
        T = self._pair.T
        return sum(min(max(float(tangle_block(self.skeleton, T, t).sum()) / t.writhe, 0.0), 1.0)
                   for t in tangles) / len(tangles)

    def _formed(self) -> float:
        """The most formed of the move's tangles: max clip(writhe / goal, 0, 1) (0 without a move)."""
        if self.move is None:
            return 0.0
        T = self._pair.T
        return max((min(max(float(tangle_block(self.skeleton, T, t).sum()) / t.writhe, 0.0), 1.0)
                    for t in self.move.tangles if abs(t.writhe) > 1e-9), default=0.0)

    def _attack_tasks(self, w: Wrestler, body: BodyState) -> list[Task]:
        """The attacker's own tasks: walk in to the start placement, then (ramping in as it is reached)
        the move's tangles and grips; or, in IK mode, hold the tracked tangles' writhe."""
        assert self.move is not None
        if w.ik_mode:
            return [WritheOnlyTask(t, wd) for t, wd in w.ik_writhes.items()]
        tasks: list[Task] = []
        scale = self.approach_scale()
        if self._walking_in(w):
            d = self.body(self.defender).q
            x, y, heading = self.move.start.attacker_root(d[:2], float(d[3]))
            root = RootTask(np.array([x, y]), heading)
            tasks.append(root)
            self._glide(w, body, *root.step(body.q, self.dt))
        # Center and density step from the previous *commanded* values: stepped from the measured
        # ones, T_d was "the ideal shape of where we are", which differs from T by more than one
        # step, and the pull toward the goal was lost (c and d did not steer). The writhe steps
        # from the measured one, as in the paper: a commanded writhe running ahead would pull
        # harder the further the defender escapes (a kneel at 0.2 s would not escape the choke).
        # The shape waits for the writhe, as in WritheTask: while the writhe is still far from its
        # goal the commanded c and d are the measured ones (T_d follows the limb's own shape, as
        # before), so an attack begun from anywhere winds up as it always did.
        attack: list[Task] = []
        for tangle, measured in self.tangle_coordinates():
            key = (tangle.attacker_chain, tangle.defender_chain)
            if WritheTask.shape_gate(tangle, measured.writhe) == 0.0 or scale < 1.0:
                w.commanded.pop(key, None)
            previous = w.commanded.get(key, measured)
            target = approach(TopologyCoordinates(measured.writhe, previous.center, previous.density),
                              tangle.coordinates, self.dt)
            w.commanded[key] = target
            attack.append(WritheTask(tangle, target))
        attack.extend(GripTask(grip, self.held.get(k)) for k, grip in enumerate(self.move.grips))
        if self.move.designed_posture is not None:
            # The shape of the hold, once topology has made it: off until the tangles are mostly there.
            gate = min(1.0, max(0.0, (self._attack_progress() - SHAPE_FROM) / (SHAPE_FULL - SHAPE_FROM)))
            attack.append(DesignedPostureTask(self._designed[0], gate, weight=SHAPE_WEIGHT))
        if scale >= 1.0:
            tasks.extend(attack)
        elif scale > 0.0:
            tasks.extend(ScaledTask(task, scale) for task in attack)
        return tasks

    def _held_dofs(self, grip: Grip) -> np.ndarray:
        """(dof,) bool: the defender's joints a held grip moves — the gripped limb's own (to where it
        meets the trunk), or for a trunk landmark (neck, head, chest) every joint but the root's."""
        assert self.compliance is not None
        s = self.skeleton.segment_index[grip.target]
        own = self.compliance.chain_dofs[s]
        if own.any():
            return own
        joints = np.ones(self.skeleton.dof, bool)
        joints[:6] = False
        return joints

    def _upright(self) -> UprightTrunk:
        """The attacker's trunk bound (``UprightTrunk``): ±0.3 rad per flexion DOF, or the designed
        posture's own flexion ± ``FLEX_MARGIN`` where it bends further (a hold drawn bent over)."""
        if self.move is None or self.move.designed_posture is None:
            return UprightTrunk(self._flex_dofs)
        designed = self._designed[0]
        return UprightTrunk(self._flex_dofs, bounds=tuple(float(designed[k]) for k in self._flex_dofs),
                            margin=FLEX_MARGIN)

    def _update_held(self) -> None:
        """Close the move's defender grips within ``GRIP_CLOSED`` of closing, let go those pulled more
        than ``GRIP_RELEASE`` open (hands locked on the attacker's own hand hold nothing of the defender)."""
        if self.move is None or not self.move.grips or self.compliance is None:
            return
        attacker, defender = self._pair.attacker.pose, self._pair.defender.pose
        for k, grip in enumerate(self.move.grips):
            if grip.own:
                continue
            reach = grip.reach(self.skeleton, attacker, defender)
            if k not in self.held and reach <= GRIP_CLOSED and self.approach_scale() >= 1.0:
                hand, rotation = HeldGripTask.hand_frame(self.skeleton, attacker, grip)
                offset = rotation.T @ (grip.landmark(self.skeleton, defender) - hand)
                # held at contact, never inside it (the clearance rows would fight the grip)
                length = max(float(np.linalg.norm(offset)), 1e-9)
                self.held[k] = offset * (max(length, grip.gap(self.skeleton) + GRIP_SKIN) / length)
            elif reach > GRIP_RELEASE:
                self.held.pop(k, None)

    def _glide(self, w: Wrestler, body: BodyState, step_xy: np.ndarray, turn: float) -> None:
        """Planted feet glide with a commanded root motion (a walk): the anchors move with the root's
        planar step ``step_xy`` (m) and turn ``turn`` (rad) about it, and ``STANCE_RATE`` of the way
        back to the standing stance under the root (``_stance``): the root never follows its command
        exactly, and without this the feet trailed 5 cm behind the pelvis after a walk (a rear
        headlock walked into from there stalled at 0.28 of its goal; from the standing stance it locks)."""
        glided = _turned(w.foot_anchors[..., :2], body.q[:2], turn) + step_xy
        heading = float(body.q[3]) + turn
        stance = self._stance_under(body.q[:2] + step_xy, heading)
        w.foot_anchors[..., :2] = glided + STANCE_RATE * (stance - glided)

    def _stance_under(self, root_xy: np.ndarray, heading: float) -> np.ndarray:
        """The standing stance's foot endpoints (2, 2, 2) world xy m under a root at ``root_xy`` facing
        ``heading`` (rad)."""
        return _turned(self._stance, np.zeros(2), heading) + root_xy

    def _update_pressing(self) -> None:
        """Set ``pressing`` for this tick's attacker step: nothing presses the defender chain of a tangle
        whose center and density are being steered, except the limb of a tangle on that chain that is
        still being made (``docs/control.md``, "A yielding defender").

        Each tracked tangle's "making" is 1 − ``WritheTask.shape_gate``: 1 while its writhe is being wound
        up, 0 once it is near its goal, when its shape rows are on. Pairs onto a tangle's defender chain
        get at most its making (from any attacker segment: a rear bear hug's chest pressing the back
        respread the arm × torso blocks as much as an arm did); then each tangle's own block (its
        attacker chain × its defender chain) at least its making, so a second arm still winding onto a
        neck the first arm already shapes may press it (a nelson lifts the arms that way: without it
        they rose to 45° instead of 97°). Every other pair 1: a limb goes on pressing the defender's
        other parts. A move with a designed posture or grips presses as before (all 1): its held
        defender posture sets its shape and its grips and posture pull finish the hold by pressing
        (gated, the front headlock's forearm stayed 8.5 cm from the throat, the hammerlock wrist grip
        2.8 cm open); so does an attack in IK mode.

        Why: pressing is free in the attacker's QP (a bound, not a cost), so the shape rows leaned on it
        and the defender's give-way moved the pressed chain out along the contact normal every tick,
        respreading the very block being shaped (side headlock, right arm × neck at a density goal of
        −0.45: the defender's steps changed the density by 0.06 a tick, +0.01 on average against the
        attacker's −0.008; it settled at −0.07)."""
        pressing = self.pressing
        pressing.fill(1.0)
        w = self.wrestlers[self.attacker]
        move = self.move
        if self.compliance is None or move is None or move.designed_posture is not None or move.grips or w.ik_mode:
            return
        chains = self.skeleton.chains
        making = [(tangle, 1.0 - WritheTask.shape_gate(tangle, measured.writhe))
                  for tangle, measured in self.tangle_coordinates()]
        for tangle, value in making:
            columns = chains[tangle.defender_chain]
            pressing[:, columns] = np.minimum(pressing[:, columns], value)
        for tangle, value in making:  # a tangle being made presses its own chain, shaped tangles or not
            block = np.ix_(chains[tangle.attacker_chain], chains[tangle.defender_chain])
            pressing[block] = np.maximum(pressing[block], value)

    def tick(self) -> TickReport:
        """Advance one tick: attacker step, then defender step with the attacker's new pose."""
        started = time.perf_counter()
        self._update_pressing()
        reports = []
        for side, wrestler in ((0, self.attacker), (1, self.defender)):
            limits = [*self.limits, SupportLimit(self.wrestlers[wrestler].foot_anchors)]
            if wrestler == self.attacker and self.move is not None:
                limits.append(self._upright())  # no folding in half, walking in or holding
            self._pair, report = take_step(self.skeleton, self._pair, side, self._tasks(wrestler), limits,
                                           self.wrestlers[wrestler].solver, self.dt, self.settings)
            if report.failed:
                self.wrestlers[wrestler].failures += 1
            reports.append(report)
            if side == 0:
                self._update_held()
        self.tick_count += 1
        return TickReport(self.tick_count, self.attacker, (reports[0], reports[1]), time.perf_counter() - started,
                          self.progress())
