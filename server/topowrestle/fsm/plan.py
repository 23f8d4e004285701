"""One move's states before merging: its designed posture, the subsets of its tangles reached by
untangling one tangle at a time, and transit states where one step is too large (paper §4.3).

A move with K tangles F has the 2^K subsets of F as its states — the union of all shortest paths from
its designed state (S = F) to the untangled state (S = ∅), one tangle released per step. Each proper
subset S is solved from one parent, S ∪ {t} with t = min(F ∖ S) (deterministic), by ``untangle``; the
empty subset is the start placement itself ("the two characters simply stand next to each other").
The other steps into S (from S ∪ {t′}, t′ ≠ t) are untangled too, so every shortest path is a chain
of edges.

**Transit states (ours).** The paper connects two states only when every route-pair writhe differs by
less than 0.5. Route writhes add up the tangles of all segments along two routes, so releasing one
limb can change some route pair by more than 0.5 (releasing the rear choke's left arm changes
left_hand–right_hand × head–left_hand by 0.56). Rather than leave such states unconnected, the untangling
trajectory itself supplies the missing states: walking it from the parent, a transit state is taken
just before the tangle list has moved ``TRANSIT_STEP`` (L∞) from the last kept state, so consecutive
states always differ by less than the threshold. A step that already satisfies the rule directly gets
no transit state.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field

import numpy as np

from topowrestle.body import Skeleton
from topowrestle.control.moves import Move
from topowrestle.fsm.routes import tangle_list
from topowrestle.fsm.solve import (
    RELEASE_TICKS,
    UNTANGLE_TICKS,
    Posture,
    approach,
    solve_designed,
    start_posture,
    untangle,
)

#: The paper's rule (§4.3): states connect when every route-pair writhe differs by less than this.
THRESHOLD = 0.5
#: Transit states are spaced by at most this (L∞ over the tangle list): a margin below THRESHOLD so
#: the rule still holds after the stored postures are rounded and recomputed.
TRANSIT_STEP = 0.45

Subset = tuple[int, ...]


class BuildError(RuntimeError):
    """The FSM cannot be built as designed (a step breaks the 0.5 rule, an attack is unreachable...)."""


@dataclass(frozen=True)
class StateKey:
    """Identifies a state within one move: a subset of its tangles (``transit`` = 0), or the
    ``transit``-th transit state (1, 2, ...) on the step from ``upper`` down to ``subset``."""

    subset: Subset
    upper: Subset | None = None
    transit: int = 0

    @property
    def goal(self) -> Subset:
        """The subset a step into this state heads for: a transit state's ``upper``, else ``subset``."""
        return self.upper if self.transit and self.upper is not None else self.subset


@dataclass
class PlannedState:
    """A state of one move: its key, posture and tangle list L (n_routes²,)."""

    key: StateKey
    posture: Posture
    L: np.ndarray


@dataclass
class MovePlan:
    """All states of one move and its forward steps (lower key → upper key, toward the designed state)."""

    move: str
    states: dict[StateKey, PlannedState] = field(default_factory=dict)
    steps: list[tuple[StateKey, StateKey]] = field(default_factory=list)
    seconds: float = 0.0
    careful: bool = False  # planned by the second try (plan_move): its tangled states stay its own


def linf(a: np.ndarray, b: np.ndarray) -> float:
    """L∞ distance of two tangle lists."""
    return float(np.max(np.abs(a - b)))


def transit_indices(sequence: np.ndarray, step: float = TRANSIT_STEP) -> list[int]:
    """Greedy transit points along an untangling: ``sequence`` (n, n_routes²) holds the parent's tangle
    list (row 0), the trajectory, and the child's list (row n − 1). Returns the rows to keep as transit
    states so that consecutive kept rows (0, chosen..., n − 1) differ by less than ``step`` (L∞).
    Raises BuildError if a single tick moves the list by ``step`` or more."""
    chosen: list[int] = []
    last = 0
    for k in range(1, len(sequence)):
        if linf(sequence[k], sequence[last]) >= step:
            if k - 1 == last:
                raise BuildError(f"the tangle list jumps by ≥ {step} in one tick; cannot place a transit state")
            chosen.append(k - 1)
            last = k - 1
    return chosen


def plan_move(skeleton: Skeleton, move: Move, S: np.ndarray, careful: bool = False) -> MovePlan:
    """Solve every state of ``move`` (designed, subsets by untangling, transit states). Deterministic.

    ``careful``: the second try for a move whose plan broke the 0.5 rule once merged (``build_fsm``):
    steps into the untangled state keep a margin below 0.5 (see ``_add_step``), and its tangled states
    are not merged with other moves' (a merged node keeps another move's posture, up to 0.5 away)."""
    K = len(move.tangles)
    full: Subset = tuple(range(K))
    plan = MovePlan(move.name, careful=careful)

    def add(key: StateKey, posture: Posture) -> PlannedState:
        state = PlannedState(key, posture, tangle_list(posture.T, S))
        plan.states[key] = state
        return state

    add(StateKey(full), solve_designed(skeleton, move))
    empty = add(StateKey(()), start_posture(skeleton, move))
    for size in range(K - 1, -1, -1):
        for subset in itertools.combinations(full, size):
            # Every step into this subset (all shortest paths, §4.3); the first one solves the subset.
            for order, removed in enumerate(sorted(set(full) - set(subset))):
                _add_step(skeleton, move, S, plan, subset, removed, solves=order == 0 and size > 0, empty=empty,
                          careful=careful)
    return plan


def _add_step(skeleton: Skeleton, move: Move, S: np.ndarray, plan: MovePlan, subset: Subset, removed: int,
              solves: bool, empty: PlannedState, careful: bool = False) -> None:
    """Join ``subset`` ∪ {removed} (solved) to ``subset``: directly when the 0.5 rule holds, else through
    transit states taken from untangling ``removed`` in IK mode. With ``solves`` the untangling's final
    posture becomes the subset's state; otherwise the subset is already solved (or is the start
    placement) and the trajectory must end within reach of it, or that step is left out — it is only
    one of several shortest paths (the solving step never is)."""
    upper = tuple(sorted((*subset, removed)))
    parent = plan.states[StateKey(upper)]
    child = None if solves else plan.states[StateKey(subset)] if subset else empty
    # ``careful``: into the untangled state with a margin. That state merges with the other moves'
    # untangled states of its relation and the FSM keeps the first one's posture, so a direct step just
    # under 0.5 from this move's own start can break the rule from the merged node (a transit bridges it).
    direct = TRANSIT_STEP if careful and not subset else THRESHOLD
    if child is not None and linf(parent.L, child.L) < direct:
        plan.steps.append((child.key, parent.key))
        return
    keep = tuple(move.tangles[k] for k in subset)
    remove = move.tangles[removed]

    def untangling(release_all: bool = False):
        ticks = RELEASE_TICKS if release_all else UNTANGLE_TICKS
        return untangle(skeleton, move, parent.posture, keep, remove, S, ticks=ticks, release_all=release_all)

    def attack_approach():
        # The attack itself from the untangled start toward this tangle (what a match's attacker does
        # on this edge), walked backwards so that the chain runs from the parent as everywhere else.
        assert child is not None  # (only walked into the untangled state, which is always there)
        lists, postures = approach(skeleton, move, child.posture, (remove,), S)
        return postures[0], lists[::-1], postures[::-1]

    # Into the untangled state, releasing the tangle can leave limbs it crossed by the way still
    # crossed, so the walk ends far from the start: then the attack's own approach, or an untangling
    # that releases every incidental tangle too (``untangle``'s release_all), may bridge it.
    walks = [untangling] if solves or subset else [untangling, attack_approach, lambda: untangling(True)]
    for walk in walks:
        final, lists, postures = walk()
        if child is None:
            child = PlannedState(StateKey(subset), final, tangle_list(final.T, S))
            sequence, points = np.vstack([parent.L, lists]), [parent.posture, *postures]
        else:
            sequence, points = np.vstack([parent.L, lists, child.L]), [parent.posture, *postures, child.posture]
        try:
            transits = transit_indices(sequence)
        except BuildError:
            if solves:
                raise
            continue
        # the walk's last leg, to the state it must reach
        if solves or linf(sequence[-1], sequence[transits[-1] if transits else 0]) < THRESHOLD:
            break
    else:
        return  # no walk reaches the subset: this step is left out (another shortest path may lead there;
        # the FSM's reachability check says if none does)
    if solves:
        plan.states[child.key] = child
    chain = [parent.key]
    for n, index in enumerate(transits, start=1):
        key = StateKey(subset, upper, n)
        plan.states[key] = PlannedState(key, points[index], sequence[index])
        chain.append(key)
    chain.append(child.key)
    # the forward (attack) direction runs up the chain: child → ... → parent
    plan.steps.extend((lower, higher) for higher, lower in itertools.pairwise(chain))
