"""The FSM at run time (paper §4.3–4.4): where the two bodies are, what each player may launch, and
what the attacker should track next. Pure numpy; the only I/O is loading the built file.

Per tick the match calls ``locate`` (two 10 × 20 matmuls for the route writhes S T Sᵀ, then one L∞
over the nodes of the current relation, ~10 numpy calls) and, during an attack, ``next_tangles`` /
``progress`` (the same plus a projection on the next edge).

Orientation: every ``T_ab`` is the full-body writhe matrix (n_seg, n_seg) with rows the segments of
wrestler A — the attacker, or the one who would attack — and columns those of B.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from topowrestle.body import Skeleton, load_skeleton
from topowrestle.control.moves import Move, MoveError, parse_move
from topowrestle.control.tasks import Tangle
from topowrestle.fsm.store import FsmError, MovesDirs, read_fsm


@dataclass(frozen=True)
class Location:
    """The nearest node (L∞ over the tangle list) within the threshold, or ``node`` None ("not in the
    FSM"); ``distance`` is the L∞ distance to the nearest node of the relation (inf without one)."""

    node: str | None
    distance: float


@dataclass(frozen=True)
class _MovePath:
    """One move's part of the machine: its nodes (global indices), their tangle lists (k, n_routes²),
    hops from the untangled node and to the designed node, and per local node the edges that lead one
    hop closer to the designed state: (j, targets, edge vector L_j − L_i, its squared norm)."""

    nodes: np.ndarray
    lists: np.ndarray
    from_start: np.ndarray
    to_goal: np.ndarray
    ahead: dict[int, list[tuple[int, tuple[int, ...], np.ndarray, float]]]


def _hops(n: int, edges: list[tuple[int, int]], source: int) -> np.ndarray:
    """Breadth-first hop counts from ``source`` over directed ``edges`` (local indices); unreachable: n."""
    out = np.full(n, n)
    out[source] = 0
    queue = deque([source])
    while queue:
        u = queue.popleft()
        for a, b in edges:
            if a == u and out[b] == n:
                out[b] = out[u] + 1
                queue.append(b)
    return out


class Fsm:
    """A built FSM (``store`` format) ready for per-tick queries. See the module docstring."""

    def __init__(self, doc: dict, skeleton: Skeleton | None = None) -> None:
        self.skeleton = skeleton or load_skeleton()
        try:
            self._load(doc)
        except (KeyError, TypeError, ValueError, IndexError, MoveError) as exc:
            raise FsmError(f"malformed FSM file: {exc!r}") from exc

    def _load(self, doc: dict) -> None:
        sk = self.skeleton
        self.threshold = float(doc["threshold"])
        self.routes = tuple(r["name"] for r in doc["routes"])
        self.S = np.zeros((len(doc["routes"]), sk.n_segments))
        for r, route in enumerate(doc["routes"]):
            self.S[r, [sk.segment_index[s] for s in route["segments"]]] = route["signs"]
        self._moves = {name: parse_move(entry["move"], sk) for name, entry in doc["moves"].items()}
        self._counter_moves = {name for name, entry in doc["moves"].items() if entry["counter"]}
        self.nodes: dict[str, dict] = {n["id"]: n for n in doc["nodes"]}
        self.node_ids = tuple(self.nodes)
        index = {nid: k for k, nid in enumerate(self.node_ids)}
        self.lists = np.array([n["tangle_list"] for n in doc["nodes"]], float)  # (n_nodes, n_routes²)
        if self.lists.shape[1] != len(self.routes) ** 2:
            raise ValueError("tangle lists do not match the routes")
        self.edges: list[dict] = doc["edges"]
        relations = np.array([n["relation"] for n in doc["nodes"]])
        self._by_relation = {rel: (np.flatnonzero(relations == rel), self.lists[relations == rel])
                             for rel in sorted(set(relations))}
        self._attacks = {nid: self._launchable(node) for nid, node in self.nodes.items()}
        self._counters: dict[str, list[str]] = {nid: [] for nid in self.nodes}
        for e in self.edges:
            if e["kind"] == "counter" and e["move"] not in self._counters[e["from"]]:
                self._counters[e["from"]].append(e["move"])
        for names in self._counters.values():
            names.sort()
        self._paths = {name: self._path(name, index) for name in self._moves}

    def _launchable(self, node: dict) -> list[str]:
        """Moves A may launch here: every move with this state on its way (not at its designed state);
        counters only once under way (from untangled they are launched only as counters)."""
        if node["kind"] == "transit":  # between two states: what the secured (base) state allows, and its own move
            names = {node["move"], *self._launchable(self.nodes[node["base"]])}
        else:
            names = {m for m in node["members"] if m not in node["designed_for"]}
        if node["kind"] == "untangled":
            names -= self._counter_moves
        return sorted(names)

    def _path(self, name: str, index: dict[str, int]) -> _MovePath:
        local_ids = [nid for nid in self.node_ids if name in self.nodes[nid]["members"]]
        local = {nid: k for k, nid in enumerate(local_ids)}
        lists = self.lists[[index[n] for n in local_ids]]
        edges = [(local[e["from"]], local[e["to"]], tuple(e["targets"])) for e in self.edges
                 if e["move"] == name and e["kind"] == "attack"]
        start = next(k for k, nid in enumerate(local_ids) if self.nodes[nid]["kind"] == "untangled")
        goal = next(k for k, nid in enumerate(local_ids) if name in self.nodes[nid]["designed_for"])
        to_goal = _hops(len(local_ids), [(b, a) for a, b, _ in edges], goal)
        ahead: dict[int, list[tuple[int, tuple[int, ...], np.ndarray, float]]] = {k: [] for k in local.values()}
        for a, b, targets in edges:
            if to_goal[b] == to_goal[a] - 1:  # on a shortest path to the designed state
                vector = lists[b] - lists[a]
                ahead[a].append((b, targets, vector, max(float(vector @ vector), 1e-12)))
        return _MovePath(np.array([index[n] for n in local_ids]), lists,
                         _hops(len(local_ids), [(a, b) for a, b, _ in edges], start), to_goal, ahead)

    # ------------------------------------------------------------------ queries
    def tangle_list(self, T_ab: np.ndarray) -> np.ndarray:
        """The tangle list (n_routes²,) of a full-body writhe matrix T_ab (n_seg, n_seg)."""
        return (self.S @ T_ab @ self.S.T).ravel()

    def locate(self, T_ab: np.ndarray, rel: str | None) -> Location:
        """The nearest node of relation ``rel`` (L∞ over the tangle list) within the threshold."""
        if rel is None or rel not in self._by_relation:
            return Location(None, math.inf)
        indices, lists = self._by_relation[rel]
        distances = np.abs(lists - self.tangle_list(T_ab)).max(axis=1)
        k = int(distances.argmin())
        d = float(distances[k])
        return Location(self.node_ids[indices[k]] if d < self.threshold else None, d)

    def attacks(self, node: str | None) -> list[str]:
        """Moves A may launch as the attacker from ``node`` ([] for None)."""
        return list(self._attacks.get(node, [])) if node is not None else []

    def counters(self, node: str | None) -> list[str]:
        """Counter moves B (the current defender) may launch from ``node``; launching one makes B the
        attacker (then locate with T_ba = T_abᵀ and B's relation to A)."""
        return list(self._counters.get(node, [])) if node is not None else []

    def move(self, name: str) -> Move:
        """The move ``name`` as stored in the FSM (the same as its file when the FSM is fresh)."""
        try:
            return self._moves[name]
        except KeyError:
            raise FsmError(f"unknown move {name!r}; known: {', '.join(sorted(self._moves))}") from None

    @property
    def move_names(self) -> tuple[str, ...]:
        return tuple(sorted(self._moves))

    def is_counter(self, name: str) -> bool:
        return name in self._counter_moves

    def _position(self, name: str, T_ab: np.ndarray) -> tuple[_MovePath, int, int | None, tuple[int, ...], float]:
        """Where T_ab stands on ``name``'s path: the nearest of its nodes i, the next node j toward the
        designed state (None once there) with that edge's targets, and the fraction f ∈ [0, 1] of the
        way from i to j (projection of the tangle list on the edge). ~8 numpy calls."""
        if name not in self._paths:
            self.move(name)  # raises FsmError
        path = self._paths[name]
        L = self.tangle_list(T_ab)
        distances = np.abs(path.lists - L).max(axis=1)
        i = int(distances.argmin())
        ahead = path.ahead[i]
        if not ahead:  # the designed state (or, for a broken build, a dead end: treat as arrived)
            return path, i, None, (), 1.0 if path.to_goal[i] == 0 else 0.0
        # Among the next states, aim at the one the bodies are already closest to (ties: lowest index).
        j, targets, vector, norm2 = min(ahead, key=lambda a: (distances[a[0]], a[0])) if len(ahead) > 1 else ahead[0]
        f = float((L - path.lists[i]) @ vector) / norm2
        return path, i, j, targets, min(1.0, max(0.0, f))

    def progress(self, name: str, T_ab: np.ndarray) -> float:
        """0..1 along ``name``'s path from the untangled state to its designed state: (hops from the
        untangled node to the nearest node + the fraction of the next edge) / (that path's length)."""
        path, i, j, _, f = self._position(name, T_ab)
        if j is None:
            return f
        done = float(path.from_start[i])
        return min(1.0, (done + f) / (done + float(path.to_goal[i])))

    def next_tangles(self, name: str, T_ab: np.ndarray) -> tuple[Tangle, ...]:
        """What the attacker should track now: the next edge's targets (the move's tangles of the state
        the edge leads to), or all the move's tangles at (or off the path near) its designed state."""
        move = self.move(name)
        _, _, j, targets, _ = self._position(name, T_ab)
        if j is None:
            return move.tangles
        return tuple(move.tangles[k] for k in targets)

    def path_node(self, name: str, T_ab: np.ndarray) -> str:
        """The node of ``name``'s own path nearest to T_ab (L∞): where the attack stands on its way."""
        path, i, _, _, _ = self._position(name, T_ab)
        return self.node_ids[path.nodes[i]]

    def _secured(self, name: str, T_ab: np.ndarray) -> dict:
        """The state the attack ``name`` has secured: its path node, or a transit state's base."""
        node = self.nodes[self.path_node(name, T_ab)]
        return self.nodes[node["base"]] if node["kind"] == "transit" else node

    def switches(self, name: str, T_ab: np.ndarray) -> list[str]:
        """(extra) The moves the attack ``name`` can switch to from where it stands (``switch`` is not
        None for each), sorted. Prefer this to ``attacks(locate(...))`` during an attack: it follows
        the attack's own path."""
        return sorted(m for m in self._secured(name, T_ab)["members"] if m != name)

    def switch(self, from_name: str, to_name: str, T_ab: np.ndarray) -> tuple[Tangle, ...] | None:
        """Switch the attack from ``from_name`` to ``to_name`` (§4.4: "the attack can be switched in
        the middle ... making use of the already tangled parts").

        Where the attack stands is its nearest node on ``from_name``'s path (``path_node``; part-way
        through a step, the state it leaves). None when that state is not one of ``to_name``'s;
        otherwise ``to_name``'s versions of the tangles already held there — what the attacker keeps
        (() from the untangled state)."""
        self.move(to_name)
        node = self._secured(from_name, T_ab)
        if to_name not in node["members"]:
            return None
        target = self._moves[to_name]
        return tuple(target.tangles[k] for k in node["members"][to_name])


def load_fsm(path: str | Path | None = None, skeleton: Skeleton | None = None, moves_dir: MovesDirs = None) -> Fsm:
    """Load ``shared/fsm.json`` (or ``path``); FsmError if it is missing, malformed or stale — built from
    other files than the skeleton and the moves of ``moves_dir`` (default ``shared/moves``; several
    directories for an FSM of built-in and user moves)."""
    return Fsm(read_fsm(Path(path) if path is not None else None, moves_dir=moves_dir), skeleton)
