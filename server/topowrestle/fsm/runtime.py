"""The FSM at run time (paper §4.3–4.4): where the two bodies are, what each player may launch, and
what the attacker should track next. Pure numpy; the only I/O is loading the built file.

Per tick the match makes one query per phase, each computing the tangle list (route writhes S T Sᵀ,
two 10 × 20 matmuls) once: in the free phase ``locate_pair`` (both seats' views: the tangle list of
T_ba = T_abᵀ is the transposed route-writhe matrix, no second product), during an attack ``where``
(the nearest node of the relation, the attack's position on its own path, its progress, the next
tangles, switches and counters — ~20 numpy calls). The single-purpose queries (``locate``,
``progress``, ``next_tangles``, ``switches``, ...) answer one question each, for tools and tests.

Orientation: every ``T_ab`` is the full-body writhe matrix (n_seg, n_seg) with rows the segments of
wrestler A — the attacker, or the one who would attack — and columns those of B. States and edges are
the builder's typed ``Node`` / ``Edge`` (``fsm.nodes``).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from topowrestle.body import Skeleton, load_skeleton
from topowrestle.control.moves import Move, MoveError, parse_move
from topowrestle.control.simulate import start_configurations
from topowrestle.control.tasks import Tangle
from topowrestle.fsm.nodes import Edge, Node
from topowrestle.fsm.store import FsmError, MovesDirs, read_fsm, stored_move_fields
from topowrestle.topology import writhe_matrix


@dataclass(frozen=True)
class Location:
    """The nearest node (L∞ over the tangle list) within the threshold, or ``node`` None ("not in the
    FSM"); ``distance`` is the L∞ distance to the nearest node of the relation (inf without one)."""

    node: str | None
    distance: float


@dataclass(frozen=True)
class Where:
    """One tick of an attack, from one tangle list (``Fsm.where``).

    ``location``: the nearest node of the current relation (as ``locate``); ``path_node``: the nearest
    node of the attack's own path; ``progress`` 0..1 along that path to the designed state;
    ``tangles``: what the attacker should track now; ``switches``: the moves it can switch to from the
    state it has secured; ``counters``: the counter moves the defender may launch from ``location``;
    ``formation``: how far each of the move's tangles is made, 0..1 (``Fsm._formation``), in the move's
    order."""

    location: Location
    path_node: str
    progress: float
    tangles: tuple[Tangle, ...]
    switches: tuple[str, ...]
    counters: tuple[str, ...]
    formation: tuple[float, ...] = ()


@dataclass(frozen=True)
class _Position:
    """Where a tangle list stands on one move's path: the path edge it projects on, from node ``i``
    (local index) to the next node ``j`` toward the designed state (None once there) with that edge's
    ``targets``, the fraction ``f`` ∈ [0, 1] of the way from i to j, the ``nearest`` node (L∞), and
    ``made`` ∈ [0, 1], how much of the hold is made (the mean formation of its tangles; 1 at the designed
    state)."""

    path: _MovePath
    i: int
    j: int | None
    targets: tuple[int, ...]
    f: float
    nearest: int
    made: float
    formation: np.ndarray  # (K,) each of the move's tangles' formation (``Fsm._formation``)


@dataclass(frozen=True)
class _MovePath:
    """One move's part of the machine: its nodes (global indices), their tangle lists (k, n_routes²),
    hops to the designed node, which of the move's K tangles each node holds (``formed``, k × K), and
    the E edges that lead one hop closer to the designed state: their start and end (local), targets,
    formation vectors formed_end − formed_start (E, K) and squared norms (E,); ``rest`` (K,) the writhe
    of each tangle's chain pair with both wrestlers standing at the move's start placement (the
    builder's untangled start, ``start_configurations``)."""

    nodes: np.ndarray
    lists: np.ndarray
    to_goal: np.ndarray
    formed: np.ndarray
    edge_start: np.ndarray
    edge_end: np.ndarray
    edge_targets: tuple[tuple[int, ...], ...]
    edge_vector: np.ndarray
    edge_norm2: np.ndarray
    rest: np.ndarray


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
        except (KeyError, TypeError, ValueError, IndexError, StopIteration, MoveError) as exc:
            raise FsmError(f"malformed FSM file: {exc!r}") from exc

    def _load(self, doc: dict) -> None:
        sk = self.skeleton
        self.threshold = float(doc["threshold"])
        self.routes = tuple(r["name"] for r in doc["routes"])
        self._n_routes = len(self.routes)
        self.S = np.zeros((len(doc["routes"]), sk.n_segments))
        for r, route in enumerate(doc["routes"]):
            self.S[r, [sk.segment_index[s] for s in route["segments"]]] = route["signs"]
        self._moves = {name: parse_move(stored_move_fields(entry), sk) for name, entry in doc["moves"].items()}
        self.nodes: dict[str, Node] = {node.id: node for node in map(Node.from_dict, doc["nodes"])}
        self.node_ids = tuple(self.nodes)
        index = {nid: k for k, nid in enumerate(self.node_ids)}
        self.lists = np.array([node.tangle_list for node in self.nodes.values()], float)  # (n_nodes, n_routes²)
        if self.lists.shape[1] != self._n_routes ** 2:
            raise ValueError("tangle lists do not match the routes")
        self.edges: list[Edge] = [Edge.from_dict(e) for e in doc["edges"]]
        relations = np.array([node.relation for node in self.nodes.values()])
        self._by_relation = {rel: (np.flatnonzero(relations == rel), self.lists[relations == rel])
                             for rel in sorted(set(relations))}
        self._attacks = {nid: self._launchable(node) for nid, node in self.nodes.items()}
        self._counters: dict[str, list[str]] = {nid: [] for nid in self.nodes}
        for e in self.edges:
            if e.kind == "counter" and e.move not in self._counters[e.source]:
                self._counters[e.source].append(e.move)
        for names in self._counters.values():
            names.sort()
        #: Per move, filled on first use: each tangle's cells of the writhe matrix, and (rest writhes, whether
        #: at rest, the formation's denominators) for ``_formation``.
        self._cells: dict[str, tuple[np.ndarray, ...]] = {}
        self._scales: dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}
        self._paths = {name: self._path(name, index) for name in self._moves}

    def _launchable(self, node: Node) -> list[str]:
        """Moves A may launch here: every move with this state on its way (not at its designed state);
        counters only once under way (from untangled they are launched only as counters)."""
        if node.kind == "transit":  # between two states: what the secured (base) state allows, and its own move
            assert node.move is not None and node.base is not None
            names = {node.move, *self._launchable(self.nodes[node.base])}
        else:
            names = {m for m in node.members if m not in node.designed_for}
        if node.kind == "untangled":
            names -= {m for m in names if self._moves[m].counter}
        return sorted(names)

    def _path(self, name: str, index: dict[str, int]) -> _MovePath:
        local_ids = [nid for nid in self.node_ids if name in self.nodes[nid].members]
        local = {nid: k for k, nid in enumerate(local_ids)}
        lists = self.lists[[index[n] for n in local_ids]]
        edges = [(local[e.source], local[e.target], e.targets) for e in self.edges
                 if e.move == name and e.kind == "attack"]
        goal = next(k for k, nid in enumerate(local_ids) if name in self.nodes[nid].designed_for)
        to_goal = _hops(len(local_ids), [(b, a) for a, b, _ in edges], goal)
        toward = [(a, b, targets) for a, b, targets in edges if to_goal[b] == to_goal[a] - 1]  # shortest paths
        # Each state of the path in the move's own terms: which of its tangles it holds (1) or not (0).
        formed = np.zeros((len(local_ids), len(self._moves[name].tangles)))
        for nid, k in local.items():
            formed[k, list(self.nodes[nid].members[name])] = 1.0
        starts = np.array([a for a, _, _ in toward], int)
        ends = np.array([b for _, b, _ in toward], int)
        vectors = formed[ends] - formed[starts] if toward else np.zeros((0, formed.shape[1]))
        norm2 = np.maximum(np.einsum("ek,ek->e", vectors, vectors), 1e-12)
        q_att, q_def = start_configurations(self.skeleton, self._moves[name])
        rest = self._tangle_writhes(name, writhe_matrix(self.skeleton.segments(q_att), self.skeleton.segments(q_def)))
        return _MovePath(np.array([index[n] for n in local_ids]), lists,
                         to_goal, formed,
                         starts, ends, tuple(t for _, _, t in toward), vectors, norm2, rest)

    def _tangle_writhes(self, name: str, T_ab: np.ndarray) -> np.ndarray:
        """(K,) the writhe w (eq. 2: the sum of its block of T_ab) of each of ``name``'s K tangles."""
        flat = T_ab.ravel()
        cells = self._cells.get(name)
        if cells is None:
            cells = self._cells[name] = tuple(self.skeleton.chain_pair_index(t.attacker_chain, t.defender_chain)[0]
                                              for t in self._moves[name].tangles)
        return np.array([float(flat[index].sum()) for index in cells])

    def _formation(self, name: str, T_ab: np.ndarray) -> np.ndarray:
        """(K,) how far each of ``name``'s K tangles is formed in T_ab, 0..1: its writhe's way from where
        it stands with both wrestlers at the start placement (``rest``) to its goal,
        clip((w − w_rest) / (w_goal − w_rest), 0, 1). Measured from the rest value, not from 0: limbs
        that merely stand near each other already wind (a rear choke's arm × neck pair reads 0.28 of its
        goal at the start placement, which counted a hold not begun as under way). A tangle whose rest
        writhe is already at its goal counts as formed."""
        scale = self._scales.get(name)
        if scale is None:  # per move, once: what depends on the move alone
            rest = self._paths[name].rest
            goal = np.array([t.writhe for t in self._moves[name].tangles])
            span = goal - rest
            at_rest = goal * span <= 1e-9  # the rest writhe is already at (or beyond) the goal
            scale = self._scales[name] = (rest, at_rest, np.where(at_rest, 1.0, span))
        rest, at_rest, denominator = scale
        made = (self._tangle_writhes(name, T_ab) - rest) / denominator
        return np.where(at_rest, 1.0, np.clip(made, 0.0, 1.0))

    # ------------------------------------------------------------------ per-tick queries
    def tangle_list(self, T_ab: np.ndarray) -> np.ndarray:
        """The tangle list (n_routes²,) of a full-body writhe matrix T_ab (n_seg, n_seg)."""
        return (self.S @ T_ab @ self.S.T).ravel()

    def _locate(self, L: np.ndarray, rel: str | None) -> Location:
        if rel is None or rel not in self._by_relation:
            return Location(None, math.inf)
        indices, lists = self._by_relation[rel]
        distances = np.abs(lists - L).max(axis=1)
        k = int(distances.argmin())
        d = float(distances[k])
        return Location(self.node_ids[indices[k]] if d < self.threshold else None, d)

    def locate(self, T_ab: np.ndarray, rel: str | None) -> Location:
        """The nearest node of relation ``rel`` (L∞ over the tangle list) within the threshold."""
        return self._locate(self.tangle_list(T_ab), rel)

    def locate_pair(self, T_ab: np.ndarray, rel_ab: str | None, rel_ba: str | None) -> tuple[Location, Location]:
        """``locate`` for both would-be attackers at once: A (``T_ab``, A's relation to B) and B (T_ba =
        T_abᵀ, B's relation to A). One S T Sᵀ: the tangle list of T_abᵀ is the transposed route matrix."""
        L = self.tangle_list(T_ab)
        n = self._n_routes
        return self._locate(L, rel_ab), self._locate(L.reshape(n, n).T.ravel(), rel_ba)

    def where(self, name: str, T_ab: np.ndarray, rel: str | None) -> Where:
        """Everything the match needs in one tick of the attack ``name`` (``T_ab`` attacker × defender,
        ``rel`` the attacker's relation to the defender), from one tangle list. See ``Where``."""
        L = self.tangle_list(T_ab)
        location = self._locate(L, rel)
        pos = self._position(name, L, T_ab)
        return Where(location, self.node_ids[pos.path.nodes[pos.nearest]], pos.made,
                     self._next(name), self._switches(name, pos), tuple(self.counters(location.node)),
                     tuple(float(f) for f in pos.formation))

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
        return name in self._moves and self._moves[name].counter

    # ------------------------------------------------------------------ an attack's own path
    def _position(self, name: str, L: np.ndarray, T_ab: np.ndarray) -> _Position:
        """Where the attack ``name`` stands on its path (``_Position``).

        How much of the hold is made is the mean of its tangles' formation (``_formation``: each
        tangle's writhe on its way from the start placement's value to its goal). The path's states are
        made of the move's tangles (the paper's intermediate states untangle them one by one), so this
        is the hop count along the path when every hop forms one tangle — but continuous, and blind to
        the other limbs' incidental contacts, which differ between the builder's idle defender and a
        match by up to the FSM threshold. (Measured on the tangle lists instead, the nearest node flipped
        between an edge's ends half-way along it — a rear choke read 0.11, 0.33, 0.11: under way, then
        escaped — and a front headlock fully made in a match measured 1.0 from its own designed state
        and 0.9 from an intermediate one, and never locked.) Nearest to the designed state by the lists
        also counts as arrived (1.0).

        What to track next is the path edge nearest to the formation, among the edges that form one
        of the move's tangles (edges that only untangle other limbs do not move the formation)."""
        if name not in self._paths:
            self.move(name)  # raises FsmError
        path = self._paths[name]
        nearest = int(np.abs(path.lists - L).max(axis=1).argmin())
        x = self._formation(name, T_ab)
        if path.to_goal[nearest] == 0:  # at the designed state
            return _Position(path, nearest, None, (), 1.0, nearest, 1.0, x)
        made = float(x.mean()) if x.size else 0.0
        forming = np.flatnonzero(path.edge_norm2 > 1e-9)
        if not forming.size:  # a lone node, or no edge forms a tangle: track the whole move
            return _Position(path, nearest, None, (), made, nearest, made, x)
        start, vector = path.edge_start[forming], path.edge_vector[forming]
        offsets = x - path.formed[start]                                                # (E, K)
        f = np.clip(np.einsum("ek,ek->e", offsets, vector) / path.edge_norm2[forming], 0.0, 1.0)
        off = np.abs(offsets - f[:, None] * vector).max(axis=1)
        # Ties — past the end of one edge is the start of the next — go to the edge further along, so
        # an attack at a state tracks the next one's tangles.
        tied = np.flatnonzero(off <= off.min() + 1e-9)
        along = path.formed[start].sum(axis=1) + f
        e = int(forming[tied[np.argmax(along[tied])]])
        i, j, fe = int(path.edge_start[e]), int(path.edge_end[e]), float(f[forming == e][0])
        if path.to_goal[j] == 0 and fe >= 1.0:  # on the designed state itself
            return _Position(path, j, None, (), 1.0, nearest, 1.0, x)
        return _Position(path, i, j, path.edge_targets[e], fe, nearest, made, x)

    def _next(self, name: str) -> tuple[Tangle, ...]:
        """What the attacker tracks: the move's target configuration — all its tangles — wherever the
        attack stands on its path (§4.4: "once the attack is specified, the attacker tries to tangle
        its body with the defender's body according to the target configuration", T_d of eq. 13). The
        path's states locate the attack, measure its progress and offer switches and counters (§4.3,
        Fig. 6); they are the builder's untangling of the designed posture, not a sequence to track.
        Tracked edge by edge (each edge's targets, plus what is half formed) the holds were not made
        from their own placement: an edge ends only at f = 1, which a tracked tangle approaches but
        never reaches (a front headlock stood at 0.98 of its first tangle and 0.33 progress, a
        hammerlock at 0.5) or which an obstructed tangle never reaches (a side headlock's head × torso
        tangle at 0.68, the arm round the head never tracked: 0.56, 4 of 9 shape checks); moving on
        past half an edge, tangles tracked in the builder's order instead of together left the front
        headlock at 2 of 7 shape checks and a half nelson at 0.64 (docs/fsm.md §5)."""
        return self.move(name).tangles  # (an unknown name: FsmError)

    def _secured(self, pos: _Position) -> Node:
        """The state an attack at ``pos`` has secured: its path node, or a transit state's base."""
        node = self.nodes[self.node_ids[pos.path.nodes[pos.nearest]]]
        if node.kind == "transit":
            assert node.base is not None
            return self.nodes[node.base]
        return node

    def _switches(self, name: str, pos: _Position) -> tuple[str, ...]:
        return tuple(sorted(m for m in self._secured(pos).members if m != name))

    def progress(self, name: str, T_ab: np.ndarray) -> float:
        """0..1 from the untangled state to ``name``'s designed state: how much of the hold is made (the
        mean formation of its tangles, see ``_position``)."""
        return self._position(name, self.tangle_list(T_ab), T_ab).made

    def next_tangles(self, name: str, T_ab: np.ndarray) -> tuple[Tangle, ...]:
        """What the attacker should track now: the move's whole target configuration, wherever T_ab stands
        on its path (``_next``)."""
        del T_ab  # where the attack stands does not change its target (kept: the query's signature)
        return self._next(name)

    def path_node(self, name: str, T_ab: np.ndarray) -> str:
        """The node of ``name``'s own path nearest to T_ab (L∞): where the attack stands on its way."""
        pos = self._position(name, self.tangle_list(T_ab), T_ab)
        return self.node_ids[pos.path.nodes[pos.nearest]]

    def switches(self, name: str, T_ab: np.ndarray) -> list[str]:
        """(extra) The moves the attack ``name`` can switch to from where it stands (``switch`` is not
        None for each), sorted. Prefer this to ``attacks(locate(...))`` during an attack: it follows
        the attack's own path."""
        return list(self._switches(name, self._position(name, self.tangle_list(T_ab), T_ab)))

    def switch(self, from_name: str, to_name: str, T_ab: np.ndarray) -> tuple[Tangle, ...] | None:
        """Switch the attack from ``from_name`` to ``to_name`` (§4.4: "the attack can be switched in
        the middle ... making use of the already tangled parts").

        Where the attack stands is its nearest node on ``from_name``'s path (``path_node``; part-way
        through a step, the state it leaves). None when that state is not one of ``to_name``'s;
        otherwise ``to_name``'s versions of the tangles already held there — what the attacker keeps
        (() from the untangled state)."""
        self.move(to_name)
        node = self._secured(self._position(from_name, self.tangle_list(T_ab), T_ab))
        if to_name not in node.members:
            return None
        target = self._moves[to_name]
        return tuple(target.tangles[k] for k in node.members[to_name])


def load_fsm(path: str | Path | None = None, skeleton: Skeleton | None = None, moves_dir: MovesDirs = None) -> Fsm:
    """Load ``shared/fsm.json`` (or ``path``); FsmError if it is missing, malformed or stale — built from
    other files than the skeleton and the moves of ``moves_dir`` (default ``shared/moves``; several
    directories for an FSM of built-in and user moves)."""
    return Fsm(read_fsm(Path(path) if path is not None else None, moves_dir=moves_dir), skeleton)
