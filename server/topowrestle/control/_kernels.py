"""Compiled kernels of the control layer (numba), beside their numpy references: segment–segment
distances and gradients (``geometry.segment_distance_rows``), the near capsule pairs of two bodies
(``context.StepContext.near_pairs``) and their clearance Jacobian (``StepContext.clearance_jacobian``),
and the step's QP assembly from its stacked rows (``step.assemble_qp``).
Same inputs, outputs and formulas as the references; units metres, world frame.

The chain rule ∂T/∂q (``context.chain_rule``) has no kernel: it is one batched matmul, which BLAS
already runs at the arithmetic's speed (measured ~8 µs for 20 × 20 pairs × 42 DOF against 15–20 µs
for the best loop written here, see docs/control.md).
"""

from __future__ import annotations

import math

import numpy as np

from topowrestle.kernels import jit

_EPS = 1e-12  # as geometry._EPS: the parallel / degenerate-length guard


@jit
def _clamp01(x):  # pragma: no cover - compiled
    return min(max(x, 0.0), 1.0)


@jit
def _closest(a, b, c, d, out_gap):  # pragma: no cover - compiled
    """Closest-point parameters (s, t) of segments a→b and c→d (3,) each, the gap p − p′ written to
    ``out_gap`` (3,); the reference's clamped projection (``geometry.segment_distance_rows``)."""
    uu = uv = ur = vv = vr = 0.0
    for k in range(3):
        u = b[k] - a[k]
        v = d[k] - c[k]
        r = a[k] - c[k]
        uu += u * u
        uv += u * v
        ur += u * r
        vv += v * v
        vr += v * r
    denom = uu * vv - uv * uv
    parallel = denom <= _EPS * max(uu * vv, _EPS)  # (or degenerate): s = 0
    s = 0.0 if parallel else _clamp01((uv * vr - vv * ur) / denom)
    t = (uv * s + vr) / max(vv, _EPS)
    t_clamped = _clamp01(t)
    if t != t_clamped:  # t had to be clamped: the best s for the clamped t
        s = _clamp01((uv * t_clamped - ur) / max(uu, _EPS))
    t = t_clamped
    for k in range(3):
        out_gap[k] = (a[k] - c[k]) + s * (b[k] - a[k]) - t * (d[k] - c[k])
    return s, t



@jit
def pair_gradient(gap, dist, s, t, out):  # pragma: no cover - compiled
    """∇ of a segment pair's distance with respect to its four endpoints (a, b, c, d), written to
    ``out`` (4, 3): the unit gap n = gap / dist shared by the closest points a + s(b − a) and
    c + t(d − c) in those proportions (as ``geometry.segment_distance_rows``)."""
    scale = max(dist, 1e-12)
    for k in range(3):
        nk = gap[k] / scale
        out[0, k] = (1.0 - s) * nk
        out[1, k] = s * nk
        out[2, k] = (t - 1.0) * nk
        out[3, k] = -t * nk

@jit
def segment_distance_rows(a, b, c, d):  # pragma: no cover - compiled
    """(k, 3) endpoints each → distance (k,), s (k,), t (k,), normal (k, 3), gradient (k, 4, 3)."""
    n = a.shape[0]
    distance = np.empty(n)
    s_out = np.empty(n)
    t_out = np.empty(n)
    normal = np.empty((n, 3))
    gradient = np.empty((n, 4, 3))
    gap = np.empty(3)
    for m in range(n):
        s, t = _closest(a[m], b[m], c[m], d[m], gap)
        dist = math.sqrt(gap[0] * gap[0] + gap[1] * gap[1] + gap[2] * gap[2])
        distance[m], s_out[m], t_out[m] = dist, s, t
        pair_gradient(gap, dist, s, t, gradient[m])
        scale = max(dist, 1e-12)
        for k in range(3):
            normal[m, k] = gap[k] / scale
    return distance, s_out, t_out, normal, gradient


@jit
def near_pairs(att, dfn, radii, reach, threshold):  # pragma: no cover - compiled
    """Capsule pairs (attacker segment i, defender segment j) with clearance below ``threshold`` m.

    att (n1, 2, 3), dfn (n2, 2, 3), radii and reach (bounding-sphere radii) per segment. The
    reference's two stages in one pass: the bounding-sphere prune, then the exact distance.
    Returns i (k,), j (k,), clearance (k,), gradient (k, 4, 3) of the distance w.r.t. (a_i, b_i, c_j, d_j).
    """
    n1, n2 = att.shape[0], dfn.shape[0]
    # first the bounding-sphere prune into a short candidate list, so that the outputs are sized by
    # the few candidates, not by all n1·n2 pairs
    cand_i = np.empty(n1 * n2, np.int64)
    cand_j = np.empty(n1 * n2, np.int64)
    cap = 0
    for i in range(n1):
        for j in range(n2):
            sq = 0.0
            for k in range(3):
                g = (att[i, 0, k] + att[i, 1, k] - dfn[j, 0, k] - dfn[j, 1, k]) * 0.5  # midpoints
                sq += g * g
            if math.sqrt(sq) - reach[i] - reach[j] >= threshold:
                continue
            cand_i[cap], cand_j[cap] = i, j
            cap += 1
    return exact_pairs(att, dfn, cand_i[:cap], cand_j[:cap], radii, threshold)


@jit
def exact_pairs(first, second, cand_i, cand_j, radii, threshold):  # pragma: no cover - compiled
    """Of the candidate pairs (segment cand_i[c] of ``first``, segment cand_j[c] of ``second``; both
    (n, 2, 3), the same array for a body's own pairs), those whose capsule clearance is below
    ``threshold`` m, by the exact distance: i, j, clearance (k,), gradient (k, 4, 3) of the distance
    w.r.t. (a_i, b_i, c_j, d_j)."""
    cap = cand_i.shape[0]
    ii = np.empty(cap, np.int64)
    jj = np.empty(cap, np.int64)
    clearance = np.empty(cap)
    gradient = np.empty((cap, 4, 3))
    gap = np.empty(3)
    count = 0
    for c in range(cap):
        i, j = cand_i[c], cand_j[c]
        s, t = _closest(first[i, 0], first[i, 1], second[j, 0], second[j, 1], gap)
        dist = math.sqrt(gap[0] * gap[0] + gap[1] * gap[1] + gap[2] * gap[2])
        clear = dist - radii[i] - radii[j]
        if not clear < threshold:
            continue
        ii[count], jj[count], clearance[count] = i, j, clear
        pair_gradient(gap, dist, s, t, gradient[count])
        count += 1
    return ii[:count].copy(), jj[:count].copy(), clearance[:count].copy(), gradient[:count].copy()


@jit
def clearance_jacobian(gradient, jacobian, index, side):  # pragma: no cover - compiled
    """∂clearance/∂q (k, dof) of one body: Σ over its two endpoints of ∇distance · J[index]."""
    k_pairs = gradient.shape[0]
    dof = jacobian.shape[3]
    out = np.zeros((k_pairs, dof))
    base = 2 * side
    for m in range(k_pairs):
        sgi = index[m]
        for e in range(2):
            for c in range(3):
                g = gradient[m, base + e, c]
                if g == 0.0:
                    continue
                for k in range(dof):
                    out[m, k] += g * jacobian[sgi, e, c, k]
    return out


@jit
def _maximum(a, b):  # pragma: no cover - compiled
    """np.maximum of two floats (NaN propagates, as numpy's does)."""
    if a != a or b != b:
        return math.nan
    return a if a >= b else b


@jit
def _minimum(a, b):  # pragma: no cover - compiled
    """np.minimum of two floats (NaN propagates, as numpy's does)."""
    if a != a or b != b:
        return math.nan
    return a if a <= b else b


@jit
def assemble_qp(A, w, b, regularisation, box_lo, box_hi, lo, hi):  # pragma: no cover - compiled
    """The QP of one step from its stacked rows, in one pass (``step.assemble_qp`` is the reference):

    cost P = 2 W_q + 2 AᵀWA, q = −2 AᵀWb of the task rows A (m, n), weights w (m,), targets b (m,);
    the box lb, ub (n,): the tightest of the limits' boxes box_lo, box_hi (k, n), widened to admit 0;
    the rows' bounds lo, hi (r,) widened to admit 0. One call instead of the reference's ~15 numpy
    calls; the products stay BLAS's."""
    m, n = A.shape
    WA = np.empty((m, n))
    for i in range(m):
        for j in range(n):
            WA[i, j] = w[i] * A[i, j]
    P = np.dot(A.T, WA)  # BLAS, as the reference's products (a loop here was 2× slower: dense writhe rows)
    q = np.dot(b, WA)
    for j in range(n):
        q[j] *= -2.0
        for k in range(n):
            P[j, k] *= 2.0
        P[j, j] += 2.0 * regularisation
    lb = np.empty(n)
    ub = np.empty(n)
    for j in range(n):
        low, high = -math.inf, math.inf
        for r in range(box_lo.shape[0]):
            low = _maximum(low, box_lo[r, j])
            high = _minimum(high, box_hi[r, j])
        lb[j] = _minimum(low, 0.0)
        ub[j] = _maximum(high, 0.0)
    lo_out = np.empty(lo.shape[0])
    hi_out = np.empty(hi.shape[0])
    for r in range(lo.shape[0]):
        lo_out[r] = _minimum(lo[r], 0.0)
        hi_out[r] = _maximum(hi[r], 0.0)
    return P, q, lb, ub, lo_out, hi_out
