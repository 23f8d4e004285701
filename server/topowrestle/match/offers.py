"""The one place the match talks to the FSM (``topowrestle.fsm``, docs/fsm-contract.md).

Everything the rules need from the state machine goes through ``Offers``: which moves each seat may
launch from where the bodies are (the paper's Fig. 6 icons), how far the current attack is, which
tangles the attacker tracks now, whether a mid-way switch is possible and what counters the defender
holds. Orientation is handled here once: the FSM always reads T_ab with rows = the wrestler that
would attack, so seat 1's view of the free phase uses the transpose of seat 0's matrix.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from topowrestle.body import Skeleton
from topowrestle.control.moves import Move
from topowrestle.control.tasks import Tangle
from topowrestle.fsm import Fsm, FsmError, load_fsm, relation

#: Where wrestler A stands relative to B (``fsm.relation``): (skeleton, q_a, q_b) → relation or None.
Relation = Callable[[Skeleton, np.ndarray, np.ndarray], str | None]


class FsmUnavailableError(RuntimeError):
    """No usable FSM (``shared/fsm.json`` missing, stale or malformed)."""


@dataclass(frozen=True)
class FreeView:
    """The free/engaged phase: what each seat could launch as attacker right now.

    ``attacks[s]``: move names seat ``s`` may pick; ``nodes[s]``: the FSM node located with seat ``s``
    as the would-be attacker (None: not in the FSM, e.g. too far apart).
    """

    attacks: tuple[tuple[str, ...], tuple[str, ...]]
    nodes: tuple[str | None, str | None]


@dataclass(frozen=True)
class AttackView:
    """One tick of an attack, seen from the FSM.

    ``progress`` 0..1 along the move's path to its designed state; ``tangles`` what the attacker should
    track now; ``switches`` other moves the attacker may switch to from here; ``counters`` moves the
    defender may launch (becoming the attacker); ``node`` the located FSM node (None: outside);
    ``formation`` how far each of the move's tangles is made (0..1, the move's order).
    """

    node: str | None
    progress: float
    tangles: tuple[Tangle, ...]
    switches: tuple[str, ...]
    counters: tuple[str, ...]
    formation: tuple[float, ...] = ()


class Offers:
    """The FSM as the match sees it. Pure computation, no state between calls."""

    def __init__(self, skeleton: Skeleton, fsm: Fsm, relation: Relation = relation) -> None:
        self.skeleton = skeleton
        self._fsm = fsm
        self._relation = relation

    @classmethod
    def load(cls, skeleton: Skeleton, path: Path | None = None, moves_dirs: Sequence[Path] | None = None) -> Offers:
        """Load the built FSM (``shared/fsm.json`` by default) or raise ``FsmUnavailableError``; it must be
        fresh with respect to the move files of ``moves_dirs`` (default: ``shared/moves``)."""
        try:
            fsm = load_fsm(path, moves_dir=moves_dirs)
        except (FsmError, OSError, ValueError) as exc:
            raise FsmUnavailableError(str(exc)) from exc
        return cls(skeleton, fsm)

    @property
    def fsm(self) -> Fsm:
        """The FSM these offers read (for tools and benchmarks; the match asks through ``Offers``)."""
        return self._fsm

    def move(self, name: str) -> Move:
        return self._fsm.move(name)

    def moves(self) -> dict[str, Move]:
        """Every move of the FSM by name (sorted): the catalogue players can be offered."""
        return {name: self._fsm.move(name) for name in self._fsm.move_names}

    def is_counter(self, name: str) -> bool:
        """True for moves launched only as counters (by the defender, from a state under way)."""
        return self._fsm.is_counter(name)

    def free(self, T_01: np.ndarray, q0: np.ndarray, q1: np.ndarray) -> FreeView:
        """Offers in the free phase; ``T_01`` is the writhe matrix with seat 0's segments as rows."""
        seen = self._fsm.locate_pair(T_01, self._relation(self.skeleton, q0, q1), self._relation(self.skeleton, q1, q0))
        nodes = (seen[0].node, seen[1].node)
        return FreeView((tuple(self._fsm.attacks(nodes[0])), tuple(self._fsm.attacks(nodes[1]))), nodes)

    def start(self, move: str, T_ad: np.ndarray) -> tuple[Tangle, ...]:
        """The tangles to track when ``move`` is launched (T_ad: attacker rows)."""
        return tuple(self._fsm.next_tangles(move, T_ad))

    def attack(self, move: str, T_ad: np.ndarray, q_a: np.ndarray, q_d: np.ndarray) -> AttackView:
        """Where the attack ``move`` stands (``T_ad`` attacker × defender): one ``Fsm.where`` query.

        Switches follow the attack's own path (the global nearest node also counts a limb's incidental
        contacts, so it can sit on another move's path while this attack is half-formed), never to a
        counter-only move (launched by the defender only, protocol.md §5 `counter`); counters are those
        of the located node."""
        where = self._fsm.where(move, T_ad, self._relation(self.skeleton, q_a, q_d))
        switches = tuple(m for m in where.switches if not self.is_counter(m))
        return AttackView(where.location.node, where.progress, where.tangles, switches, where.counters,
                          where.formation)

    def switch(self, from_move: str, to_move: str, T_ad: np.ndarray) -> tuple[Tangle, ...] | None:
        """Tangles kept when switching mid-way, or None when the FSM has no such switch from here (or
        ``to_move`` is counter-only: never a switch)."""
        if self.is_counter(to_move):
            return None
        kept = self._fsm.switch(from_move, to_move, T_ad)
        return None if kept is None else tuple(kept)


@dataclass
class Shown:
    """One offer as a seat has seen it: game-clock seconds it was ``first`` shown and ``last`` located by
    the FSM, and ``where`` the would-be attacker stood then (``relative_root``; None: not tracked)."""

    first: float
    last: float
    where: tuple[float, float, float] | None


def relative_root(q_a: np.ndarray, q_d: np.ndarray) -> tuple[float, float, float]:
    """Where wrestler A's root stands in B's frame: (forward m, left m, heading difference rad in (−π, π]).
    ``q_*``: generalised coordinates (root x, y, z, heading first)."""
    dx, dy = float(q_a[0] - q_d[0]), float(q_a[1] - q_d[1])
    c, s = math.cos(q_d[3]), math.sin(q_d[3])
    turn = float(q_a[3] - q_d[3])
    return c * dx + s * dy, -s * dx + c * dy, math.atan2(math.sin(turn), math.cos(turn))


@dataclass
class OfferMemory:
    """The hysteresis of what each seat is offered (protocol.md §6, "Fair picking").

    An offer the FSM locates is shown at once; it stays shown — and pickable — while it was first shown
    less than ``min_s`` ago or last located less than ``hold_s`` ago, as long as the would-be attacker
    stays within ``near_m`` / ``near_rad`` of where it stood when last located (``where`` None: no such
    condition, e.g. the counters of an attack). So an offer never flickers while the bodies stay near
    its placement, and every offer is up long enough for a person to read it and press its key.
    Offers keep the order they were first shown in (a key 1…9 stays on its move)."""

    seats: tuple[dict[str, Shown], dict[str, Shown]] = field(default_factory=lambda: ({}, {}))

    def update(self, seat: int, located: Sequence[str], clock: float, where: tuple[float, float, float] | None,
               min_s: float, hold_s: float, near_m: float = math.inf, near_rad: float = math.inf) -> tuple[str, ...]:
        """Record this tick's ``located`` offers for ``seat`` at game time ``clock``; what it is shown."""
        memo = self.seats[seat]
        for name in located:
            memo[name] = Shown(memo[name].first if name in memo else clock, clock, where)
        for name, shown in list(memo.items()):
            if shown.last == clock:
                continue
            recent = clock - shown.first < min_s - 1e-9 or clock - shown.last < hold_s - 1e-9
            near = where is None or shown.where is None or (
                math.hypot(where[0] - shown.where[0], where[1] - shown.where[1]) <= near_m
                and abs(math.remainder(where[2] - shown.where[2], math.tau)) <= near_rad)
            if not (recent and near):
                del memo[name]
        return tuple(memo)

    def forget(self, seat: int | None = None) -> None:
        """Nothing shown any more (to ``seat``, or to both)."""
        for s in (0, 1) if seat is None else (seat,):
            self.seats[s].clear()
