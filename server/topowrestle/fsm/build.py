"""``topowrestle fsm build``: the designed postures become an FSM (paper §4.3, docs/topology.md §7, docs/fsm.md).

1. **States per move** (``plan.plan_move``, run in parallel over moves): the designed posture, the
   subsets of its tangles by untangling one at a time in IK mode, transit states where a step would
   break the 0.5 rule.
2. **Merging.** States of different attacks are one node when they stand in the same relation, hold the
   same tangles (the same attacker chain × defender chain pairs with the same writhe signs) and their
   tangle lists agree within 0.5 everywhere. The paper merges by the 0.5 rule alone; we also require the
   same tangles because the rule is not transitive and, with σ-bounded tangles of 0.25–0.45 per chain
   pair, a one-tangle state is often within 0.5 of the untangled one — merging those would erase the
   very steps the machine is made of. (ours) Transit states belong to their move and are not merged.
   A node keeps the posture of its first state (moves in name order), so the file holds one posture
   per node and every rule can be rechecked from it.
3. **Edges.** Each move's steps become directed edges (toward its designed state = the attack; the
   reverse is the escape), labelled by the move and carrying the attacker's targets: the move's
   tangles of the subset the step leads to. Every edge must satisfy the 0.5 rule between the nodes'
   stored postures, and every move's designed node must be reachable from the untangled node.
4. **Counters** (§4.3: "there are also states that the defender can start an attack"). A move marked
   ``"counter": true`` is built like an attack, in its own orientation (the counter-attacker's rows). It
   can be launched by the defender B from a node N of another move when B, in N's stored posture, stands
   in the counter's relation to A, N is not untangled, and N seen from B (the transposed route-writhe
   matrix, T_ba = T_abᵀ) is within 0.5 of a non-designed state of the counter: a counter edge N → that
   state. (ours: the paper does not say how those states are found)

The result is a plain dict (the file format of ``store``), deterministic for given inputs.
"""

from __future__ import annotations

import os
import time
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context
from pathlib import Path

import numpy as np

from topowrestle.body import Skeleton, load_skeleton
from topowrestle.control.moves import Move, load_move
from topowrestle.fsm.nodes import Edge, EdgeKind, Node
from topowrestle.fsm.plan import THRESHOLD, BuildError, MovePlan, StateKey, linf, plan_move
from topowrestle.fsm.progress import Progress, describe
from topowrestle.fsm.relation import ENGAGE_DISTANCE, relation
from topowrestle.fsm.routes import incidence_matrix, skeleton_routes
from topowrestle.fsm.store import FsmError, MovesDirs, document, move_files, moves_dirs, source_hashes


def tangle_label(move: Move, index: int) -> str:
    """A tangle as it appears in state names: ``attacker_chain>defender_chain`` and its writhe sign."""
    t = move.tangles[index]
    return f"{t.attacker_chain}>{t.defender_chain}{'+' if t.writhe >= 0 else '-'}"


def _solve(work: tuple[str, str, str, bool]) -> MovePlan:
    """Worker: plan one move from (skeleton path, move file, move name, careful); top level so it pickles."""
    skeleton_path, move_path, _, careful = work
    skeleton = load_skeleton(skeleton_path)
    move = load_move(Path(move_path), skeleton)
    S = incidence_matrix(skeleton_routes(skeleton), skeleton.n_segments)
    t0 = time.perf_counter()
    plan = plan_move(skeleton, move, S, careful=careful)
    plan.seconds = time.perf_counter() - t0
    return plan


def _planned(done: int, total: int, plan: MovePlan) -> dict:
    return {"event": "planned", "done": done, "total": total, "move": plan.move, "states": len(plan.states),
            "seconds": round(plan.seconds, 3)}


def plan_all(skeleton_path: Path, moves_dir: MovesDirs, names: list[str], jobs: int,
             progress: Progress, careful: bool = False) -> list[MovePlan]:
    """Plan every move, ``jobs`` processes at a time; results in ``names`` order (deterministic)."""
    files = move_files(moves_dir)
    work = [(str(skeleton_path), str(files[name]), name, careful) for name in names]
    if jobs <= 1:
        plans = []
        for k, item in enumerate(work, start=1):
            plans.append(_solve(item))
            progress(_planned(k, len(work), plans[-1]))
        return plans
    # Workers get one BLAS thread each: two processes on two cores beat threads inside one solve.
    saved = {k: os.environ.get(k) for k in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")}
    os.environ.update(dict.fromkeys(saved, "1"))
    try:
        with ProcessPoolExecutor(max_workers=jobs, mp_context=get_context("spawn")) as pool:
            plans = []
            for k, plan in enumerate(pool.map(_solve, work), start=1):
                plans.append(plan)
                progress(_planned(k, len(work), plan))
            return plans
    finally:
        for key, value in saved.items():
            if value is None:
                os.environ.pop(key, None)
            else:
                os.environ[key] = value


class Graph:
    """Merging and edges over the planned states of all moves (steps 2–4 of the module docstring)."""

    def __init__(self, skeleton: Skeleton, moves: dict[str, Move]) -> None:
        self.skeleton, self.moves = skeleton, moves
        self.counters = {name for name, move in moves.items() if move.counter}
        self.nodes: dict[str, Node] = {}
        self.edges: dict[tuple[str, str, str], Edge] = {}
        self.where: dict[tuple[str, StateKey], str] = {}  # (move, state key) → node id

    # ------------------------------------------------------------------ step 2: nodes
    def _new_id(self, base: str) -> str:
        if base not in self.nodes:
            return base
        n = 2
        while f"{base}#{n}" in self.nodes:
            n += 1
        return f"{base}#{n}"

    def add_plan(self, plan: MovePlan) -> None:
        move = self.moves[plan.move]
        rel = move.start.relation
        K = len(move.tangles)
        lattice = sorted((k for k in plan.states if k.transit == 0), key=lambda k: (len(k.subset), k.subset))
        for key in lattice:
            state = plan.states[key]
            labels = tuple(sorted(tangle_label(move, i) for i in key.subset))
            # A careful plan (build_fsm's second try) shares only the untangled state.
            node = None if plan.careful and labels else self._merge_target(rel, labels, state.L, plan.move)
            if node is None:
                name = f"{rel}:{'+'.join(labels) if labels else 'untangled'}"
                node = Node(self._new_id(name), rel, "untangled" if not labels else "intermediate", labels,
                            state.posture.q_att, state.posture.q_def, state.L)
                self.nodes[node.id] = node
            node.members[plan.move] = key.subset
            if len(key.subset) == K:
                node.designed_for.append(plan.move)
                node.kind = "designed"
            self.where[(plan.move, key)] = node.id
        transits = sorted((k for k in plan.states if k.transit), key=lambda k: (len(k.subset), k.subset, k.upper,
                                                                                k.transit))
        for number, key in enumerate(transits, start=1):
            state = plan.states[key]
            node = Node(self._new_id(f"{rel}:{plan.move}~{number}"), rel, "transit",
                        tuple(sorted(tangle_label(move, i) for i in key.subset)), state.posture.q_att,
                        state.posture.q_def, state.L, move=plan.move,
                        base=self.where[(plan.move, StateKey(key.subset))],
                        toward=self.where[(plan.move, StateKey(key.goal))])
            node.members[plan.move] = key.subset
            self.nodes[node.id] = node
            self.where[(plan.move, key)] = node.id
        for lower, upper in plan.steps:
            self._add_edge(plan.move, "attack", self.where[(plan.move, lower)], self.where[(plan.move, upper)],
                           upper.goal)

    def _merge_target(self, rel: str, labels: tuple[str, ...], L: np.ndarray, move: str) -> Node | None:
        """The existing node this state merges into: same relation and tangles, another move's, within
        0.5 of its stored list (the nearest such), or None."""
        best, best_d = None, THRESHOLD
        for node in self.nodes.values():
            if node.kind == "transit" or node.relation != rel or node.tangles != labels or move in node.members:
                continue
            d = linf(node.tangle_list, L)
            if d < best_d:
                best, best_d = node, d
        return best

    def _add_edge(self, move: str, kind: EdgeKind, source: str, target: str, targets: tuple[int, ...]) -> None:
        d = linf(self.nodes[source].tangle_list, self.nodes[target].tangle_list)
        self.edges.setdefault((source, target, move), Edge(source, target, move, kind, tuple(targets), d))

    # ------------------------------------------------------------------ step 3: checks
    def rule_breakers(self) -> set[str]:
        """The moves with an attack edge that breaks the 0.5 rule."""
        return {e.move for e in self.edges.values() if e.kind == "attack" and e.distance >= THRESHOLD}

    def check(self) -> None:
        """Every attack edge obeys the 0.5 rule; every move's designed node is reachable from untangled."""
        bad = [e for e in self.edges.values() if e.kind == "attack" and e.distance >= THRESHOLD]
        if bad:
            raise BuildError("edges breaking the 0.5 rule (retune these moves): " + "; ".join(
                f"{e.move}: {e.source} → {e.target} differs by {e.distance:.3f}" for e in bad))
        for name, move in self.moves.items():
            start = self.where[(name, StateKey(()))]
            goal = self.where[(name, StateKey(tuple(range(len(move.tangles)))))]
            seen, frontier = {start}, [start]
            while frontier:
                frontier = [e.target for e in self.edges.values() if e.move == name and e.kind == "attack"
                            and e.source in frontier and e.target not in seen]
                seen.update(frontier)
            if goal not in seen:
                raise BuildError(f"{name}: its designed state {goal} cannot be reached from {start}")

    # ------------------------------------------------------------------ step 4: counters
    def add_counters(self) -> None:
        n = len(skeleton_routes(self.skeleton))
        for name in sorted(self.counters):
            move = self.moves[name]
            entries = [node for node in self.nodes.values() if name in node.members and name not in node.designed_for]
            entry_lists = np.array([node.tangle_list for node in entries])
            for node in list(self.nodes.values()):
                if node.kind == "untangled" or name in node.members:
                    continue
                if relation(self.skeleton, node.q_def, node.q_att) != move.start.relation:
                    continue
                seen_from_b = node.tangle_list.reshape(n, n).T.ravel()
                distances = np.abs(entry_lists - seen_from_b).max(axis=1)
                best = int(np.argmin(distances))
                if distances[best] < THRESHOLD:
                    entry = entries[best]
                    nxt = self.first_step(name, entry.id)
                    self.edges[(node.id, entry.id, name)] = Edge(node.id, entry.id, name, "counter", nxt,
                                                                 float(distances[best]))

    def first_step(self, move: str, node: str) -> tuple[int, ...]:
        """Targets of ``move``'s first attack edge out of ``node`` (by target id)."""
        out = sorted((e for e in self.edges.values() if e.move == move and e.kind == "attack" and e.source == node),
                     key=lambda e: e.target)
        return out[0].targets if out else tuple(range(len(self.moves[move].tangles)))


def _graph(skeleton: Skeleton, moves: dict[str, Move], plans: list[MovePlan]) -> Graph:
    """The merged states and edges of ``plans`` (steps 2–3), not yet checked."""
    graph = Graph(skeleton, moves)
    for plan in plans:
        graph.add_plan(plan)
    return graph


def _print(record: dict) -> None:
    print(describe(record), flush=True)


def build_fsm(skeleton_path: Path, moves_dir: MovesDirs, jobs: int = 2, progress: Progress = _print) -> dict:
    """Build the FSM document (``store`` format) from the skeleton and move files. Deterministic.

    ``moves_dir``: one directory or several (built-in and user moves); a name in two is a ``BuildError``.
    ``progress`` receives the build's records (``fsm.progress``; default: printed as text)."""
    started = time.perf_counter()
    skeleton = load_skeleton(skeleton_path)
    try:
        files = move_files(moves_dir)
    except FsmError as exc:
        raise BuildError(str(exc)) from None
    moves = {name: load_move(path, skeleton) for name, path in files.items()}
    if not moves:
        raise BuildError(f"no moves in {', '.join(map(str, moves_dirs(moves_dir)))}")
    far = [m.name for m in moves.values() if m.start.distance > ENGAGE_DISTANCE]
    if far:
        raise BuildError(f"moves starting farther than ENGAGE_DISTANCE = {ENGAGE_DISTANCE} m: {far}")
    progress({"event": "start", "moves": len(moves), "counters": sum(m.counter for m in moves.values()),
              "jobs": jobs})
    plans = plan_all(skeleton_path, moves_dir, sorted(moves), jobs, progress)
    graph = _graph(skeleton, moves, plans)
    retune = sorted(graph.rule_breakers())
    if retune:  # once more for those, with a margin into the merged untangled state (plan_move, careful)
        progress({"event": "replan", "moves": retune})
        again = {p.move: p for p in plan_all(skeleton_path, moves_dir, retune, jobs, lambda _: None, careful=True)}
        plans = [again.get(p.move, p) for p in plans]
        graph = _graph(skeleton, moves, plans)
    graph.check()
    graph.add_counters()
    doc = document(skeleton, moves, graph.nodes.values(), graph.edges.values(),
                   source_hashes(skeleton_path, moves_dir))
    shared = sum(1 for node in graph.nodes.values() if len(node.members) > 1 and node.kind != "untangled")
    progress({"event": "built", "states": len(graph.nodes), "shared": shared, "edges": len(graph.edges),
              "counter_edges": sum(e.kind == "counter" for e in graph.edges.values()),
              "seconds": round(time.perf_counter() - started, 3)})
    return doc
