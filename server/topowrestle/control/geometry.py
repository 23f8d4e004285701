"""Closest points and distances between line segments, vectorised over all pairs.

Used by the capsule-clearance limits: the σ bound on the writhe matrix (eq. 12) only repels
interior–interior approaches, so a joint can still come arbitrarily close to a segment. Capsules
(segment + radius) catch that, between the two bodies and within each body (``self_clearance_pairs``).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import numpy as np

from topowrestle import kernels
from topowrestle.body import Pose, Skeleton

_EPS = 1e-12


@dataclass(frozen=True)
class SegmentDistances:
    """Closest-point data of segment pairs (a→b, c→d), all shaped by the broadcast pair shape (...).

    ``distance`` (...) metres; ``s``, ``t`` (...) the closest points' fractions along each segment;
    ``normal`` (..., 3) unit vector from the point on c→d to the point on a→b (an arbitrary
    perpendicular unit vector where they touch); ``gradient`` (..., 4, 3): ∂distance/∂(a, b, c, d).
    """

    distance: np.ndarray
    s: np.ndarray
    t: np.ndarray
    normal: np.ndarray
    gradient: np.ndarray


def _clamp01(x: np.ndarray) -> np.ndarray:
    """Clamp to [0, 1] in place (np.clip's wrapper costs more than the two ufuncs)."""
    np.maximum(x, 0.0, out=x)
    return np.minimum(x, 1.0, out=x)


def segment_distances(a: np.ndarray, b: np.ndarray, c: np.ndarray, d: np.ndarray) -> SegmentDistances:
    """Minimum distance between segments a→b and c→d and its gradient w.r.t. the endpoints.

    Inputs (..., 3) metres, broadcast. The closest parameters minimise |a + s(b−a) − c − t(d−c)| over
    [0, 1]² (clamped projection, Ericson's *Real-Time Collision Detection* §5.1.9, vectorised); by
    Danskin's theorem the distance's gradient is the objective's at the minimiser, with the normal
    n = (p − p′)/|p − p′|: ∂/∂a = (1−s)n, ∂/∂b = s n, ∂/∂c = −(1−t)n, ∂/∂d = −t n.
    Degenerate segments (points) and parallel pairs are handled; touching pairs get a zero normal
    (their distance is not differentiable there) — callers treat them as overlapping anyway.
    """
    a, b, c, d = np.broadcast_arrays(*(np.asarray(v, float) for v in (a, b, c, d)))
    shape = a.shape[:-1]
    result = segment_distance_rows(*(v.reshape(-1, 3) for v in (a, b, c, d)))
    return SegmentDistances(result.distance.reshape(shape), result.s.reshape(shape), result.t.reshape(shape),
                            result.normal.reshape(*shape, 3), result.gradient.reshape(*shape, 4, 3))


def segment_distance_rows(a: np.ndarray, b: np.ndarray, c: np.ndarray, d: np.ndarray) -> SegmentDistances:
    """:func:`segment_distances` for float arrays already shaped (k, 3) — no broadcasting (the
    per-step capsule check calls this: each numpy call it saves is microseconds)."""
    if kernels.compiled():  # the same clamped projection, pair by pair in one compiled loop
        from topowrestle.control._kernels import segment_distance_rows as compiled_rows

        return SegmentDistances(*compiled_rows(*(np.ascontiguousarray(v, dtype=float) for v in (a, b, c, d))))
    # u = b − a, v = d − c, r = a − c as rows of one (k, 3, 3) array, so all their dot products come
    # from a single batched matmul (the cost here is the number of numpy calls, not arithmetic).
    uvr = np.empty((len(a), 3, 3))
    u, v, r = uvr[:, 0], uvr[:, 1], uvr[:, 2]
    np.subtract(b, a, out=u)
    np.subtract(d, c, out=v)
    np.subtract(a, c, out=r)
    gram = uvr @ uvr.transpose(0, 2, 1)
    uu, uv, ur, vv, vr = gram[:, 0, 0], gram[:, 0, 1], gram[:, 0, 2], gram[:, 1, 1], gram[:, 1, 2]
    denom = uu * vv - uv * uv
    # Unconstrained s on the infinite lines, clamped; parallel (or degenerate) pairs take s = 0.
    parallel = denom <= _EPS * np.maximum(uu * vv, _EPS)
    s = (uv * vr - vv * ur) / np.where(parallel, 1.0, denom)
    s[parallel] = 0.0
    _clamp01(s)
    # Best t for that s; where t had to be clamped, the best s for the clamped t.
    t = (uv * s + vr) / np.maximum(vv, _EPS)
    t_clamped = _clamp01(t.copy())
    s_again = _clamp01((uv * t_clamped - ur) / np.maximum(uu, _EPS))
    s = np.where(t != t_clamped, s_again, s)
    t = t_clamped
    gap = r + s[:, None] * u - t[:, None] * v
    distance = np.sqrt(np.einsum("kc,kc->k", gap, gap))
    normal = gap / np.maximum(distance, 1e-12)[:, None]
    weights = np.empty((len(a), 4, 1))
    weights[:, 0, 0], weights[:, 1, 0], weights[:, 2, 0], weights[:, 3, 0] = 1.0 - s, s, t - 1.0, -t
    return SegmentDistances(distance, s, t, normal, weights * normal[:, None, :])


#: Segment pairs of one body at most this many joints apart in the skeleton tree are "near-adjacent".
NEAR_ADJACENT_LINKS = 3
#: A near-adjacent pair closer than this at rest (metres) is left out of self-clearance: its capsules
#: overlap or nearly touch through the joints between them (the chest and the upper arm meet at the
#: shoulder, a thigh and the chest at the hip when the waist bends), which the crude capsules cannot tell
#: from a penetration.
REST_GAP = 0.02


def frame_paths(skeleton: Skeleton) -> list[list[int]]:
    """For every frame of the skeleton, the frames from it up to the root (itself first)."""
    parents = [f.parent for f in skeleton.frames]
    paths = []
    for frame in range(len(parents)):
        path = [frame]
        while parents[path[-1]] >= 0:
            path.append(parents[path[-1]])
        paths.append(path)
    return paths


def tree_links(skeleton: Skeleton) -> np.ndarray:
    """(n_segments, n_segments) int: how many joints separate two segments' frames in the tree
    (0: the same frame, 1: parent and child, 2: siblings or grandparent, …)."""
    paths = frame_paths(skeleton)
    frames = skeleton.segment_frames
    links = np.zeros((skeleton.n_segments, skeleton.n_segments), int)
    for i, fi in enumerate(frames):
        for j, fj in enumerate(frames):
            up = paths[fi]
            common = next(f for f in up if f in paths[fj])
            links[i, j] = up.index(common) + paths[fj].index(common)
    return links


@cache
def self_clearance_pairs(skeleton: Skeleton) -> tuple[np.ndarray, np.ndarray]:
    """The segment pairs (i, j), i < j, of one body whose capsules must stay apart: (k,) and (k,).

    From the skeleton's tree: every pair except those on the same or adjacent frames, and except
    near-adjacent pairs (≤ ``NEAR_ADJACENT_LINKS`` joints apart) within ``REST_GAP`` at the neutral pose.
    What remains is the arms against the torso, pelvis, head, legs and the other arm, the legs against
    each other and the trunk against the shins and feet; none of them overlaps at rest. Cached per
    skeleton; the arrays are read-only.
    """
    segments = skeleton.segments(skeleton.neutral())
    i, j = np.triu_indices(skeleton.n_segments, k=1)
    rest = segment_distance_rows(segments[i, 0], segments[i, 1], segments[j, 0], segments[j, 1]).distance
    rest -= skeleton.radii[i] + skeleton.radii[j]
    links = tree_links(skeleton)[i, j]
    keep = (links > 1) & ((links > NEAR_ADJACENT_LINKS) | (rest >= REST_GAP))
    i, j = i[keep], j[keep]
    i.setflags(write=False)
    j.setflags(write=False)
    return i, j


def segment_point(skeleton: Skeleton, pose: Pose, segment: int, fraction: float,
                  offset: np.ndarray | tuple[float, float, float] = (0.0, 0.0, 0.0)) -> np.ndarray:
    """World position (3,) of a landmark on ``pose``: the point at ``fraction`` along
    segment ``segment`` (an index; start → end) plus ``offset`` (metres) in the frame that segment is
    attached to (at rest x forward, y to the wrestler's left, z up). A grip's target
    (``tasks.Grip.landmark``) and a shape check's body part (``shapes``) are both such points."""
    a, b = pose.segments[segment]
    rotation = pose.frames[skeleton.segment_frames[segment], :3, :3]
    return (1.0 - fraction) * a + fraction * b + rotation @ np.asarray(offset, float)
