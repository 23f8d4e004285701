"""Routes between end effectors and the tangle list of two postures (paper §4.3; docs/topology.md §7).

The paper evaluates the topological status of two bodies "based on the concept of rational tangles":
the writhes between all the routes that connect end effectors. Ours (``docs/topology.md`` §7):

* the end effectors are head, left hand, right hand, left foot, right foot (``skeleton.end_effectors``);
* a **route** is the path in the skeleton tree between two of them, an oriented chain of segments
  running from the first effector to the second — C(5, 2) = 10 routes per wrestler;
* a route is stored as its **signed segment incidence** s ∈ {−1, 0, 1}^n_segments: +1 where the route
  traverses a segment start → end, −1 where it runs against the segment's stored direction;
* because the GLI is bilinear in its two curves and odd under reversing either one, the writhe of
  route r_A (wrestler A) with route r_B (wrestler B) is exactly ``s_Aᵀ W s_B`` for the segment-level
  writhe matrix W = T_ab (eq. 2 summed over the two routes' segments): the 10 × 10 route writhes are
  ``S W Sᵀ`` with S the (10, n_segments) incidence matrix — two matmuls, no geometry;
* the **tangle list** L(P) of a posture pair is those 100 route-pair writhes flattened row-major
  (A's route i, B's route j → index 10 i + j), a fixed order shared by the builder and the runtime.

The route graph is found from the rest pose: segment endpoints that coincide are one joint node, so the
segments form a tree whose leaves include the effectors (an effector is its segment's *end* point).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np

from topowrestle.body import Skeleton

#: Segment endpoints closer than this (metres) at rest are the same joint of the route tree.
JOINT_TOLERANCE = 1e-6


@dataclass(frozen=True)
class Route:
    """The oriented path from end effector ``start`` to end effector ``end``.

    ``segments`` are indices in traversal order; ``signs`` (same length) are +1 where the route runs a
    segment start → end and −1 where it runs end → start.
    """

    start: str
    end: str
    segments: tuple[int, ...]
    signs: tuple[int, ...]

    @property
    def name(self) -> str:
        return f"{self.start}-{self.end}"


def _joint_nodes(skeleton: Skeleton) -> np.ndarray:
    """(n_segments, 2) joint-node id of every segment's start and end, from the rest pose."""
    points = skeleton.segments(skeleton.neutral()).reshape(-1, 3)
    ids = np.empty(len(points), int)
    nodes: list[np.ndarray] = []
    for k, p in enumerate(points):  # 40 points, once per skeleton: clarity beats vectorising
        match = next((n for n, q in enumerate(nodes) if np.linalg.norm(p - q) < JOINT_TOLERANCE), None)
        if match is None:
            nodes.append(p)
            match = len(nodes) - 1
        ids[k] = match
    return ids.reshape(-1, 2)


def _tree_path(adjacency: dict[int, list[tuple[int, int, int]]], source: int, target: int) -> list[tuple[int, int]]:
    """(segment, sign) steps from joint ``source`` to joint ``target`` in the segment tree (DFS)."""
    stack: list[tuple[int, list[tuple[int, int]]]] = [(source, [])]
    seen = {source}
    while stack:
        node, path = stack.pop()
        if node == target:
            return path
        for neighbour, segment, sign in adjacency[node]:
            if neighbour not in seen:
                seen.add(neighbour)
                stack.append((neighbour, [*path, (segment, sign)]))
    raise ValueError(f"no path between joints {source} and {target}: the skeleton is not connected")


def skeleton_routes(skeleton: Skeleton) -> tuple[Route, ...]:
    """The C(n_effectors, 2) routes, ordered by effector pairs in ``skeleton.end_effectors`` order.

    Raises ValueError if the segments do not form a tree (a route would then be ambiguous).
    """
    joints = _joint_nodes(skeleton)
    n_joints = int(joints.max()) + 1
    if n_joints != skeleton.n_segments + 1:
        raise ValueError(f"segments must form a tree: {skeleton.n_segments} segments join {n_joints} joints")
    adjacency: dict[int, list[tuple[int, int, int]]] = {n: [] for n in range(n_joints)}
    for segment, (a, b) in enumerate(joints):
        adjacency[int(a)].append((int(b), segment, +1))
        adjacency[int(b)].append((int(a), segment, -1))
    effectors = list(skeleton.end_effectors.items())
    routes = []
    for (name_a, seg_a), (name_b, seg_b) in itertools.combinations(effectors, 2):
        steps = _tree_path(adjacency, int(joints[seg_a, 1]), int(joints[seg_b, 1]))
        routes.append(Route(name_a, name_b, tuple(s for s, _ in steps), tuple(g for _, g in steps)))
    return tuple(routes)


def incidence_matrix(routes: tuple[Route, ...], n_segments: int) -> np.ndarray:
    """Signed incidence S (n_routes, n_segments) ∈ {−1, 0, 1}: row r is route r's vector s_r."""
    S = np.zeros((len(routes), n_segments))
    for r, route in enumerate(routes):
        S[r, list(route.segments)] = route.signs
    return S


def route_writhes(T_ab: np.ndarray, S: np.ndarray) -> np.ndarray:
    """GLI of every route of A with every route of B: S T_ab Sᵀ, (n_routes, n_routes).

    ``T_ab`` (n_segments, n_segments) or a batch (..., n_segments, n_segments); rows A's segments.
    """
    return S @ T_ab @ S.T


def tangle_list(T_ab: np.ndarray, S: np.ndarray) -> np.ndarray:
    """The tangle list L (n_routes², ): route writhes flattened row-major (A's route major); batches
    (..., n_segments, n_segments) give (..., n_routes²)."""
    W = route_writhes(T_ab, S)
    return W.reshape(*W.shape[:-2], -1)
