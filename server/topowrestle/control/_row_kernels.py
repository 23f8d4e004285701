"""Compiled row builders of the per-tick tasks and limits (numba), beside their numpy references.

Each kernel builds the rows one ``Task.rows`` or ``Limit.rows`` returns, from the same inputs and with
the same formulas as the reference code in ``tasks.py``, ``limits.py`` and ``context.py`` (which stays
the readable version, the ``TOPOWRESTLE_KERNELS=numpy`` path and the tests' oracle):

* ``writhe_task_rows`` — ``WritheTask.rows``: the block's element rows G, the total-writhe row and
  (when gated in) the three coordinate rows, with the analytic ∂(c1, c2, d)/∂T of
  ``topology_coordinates_and_gradient`` inlined (``_coordinates_gradient``);
* ``writhe_bound_rows`` — ``WritheBound.rows``: the pruning |T_ij| + Σ_k |G_ijk| Δ_k ≥ σ_ij and the rows;
* ``self_pairs`` and ``own_clearance_jacobian`` — ``StepContext.self_pairs`` and the two-sided
  ``clearance_jacobian``;
* ``floor_rows`` — ``Floor.rows``; ``support_rows`` — ``SupportLimit.rows``.

Units as the references: metres, radians, writhe units; all arrays float64 and C-contiguous.
"""

from __future__ import annotations

import math

import numpy as np

from topowrestle.control._kernels import exact_pairs
from topowrestle.kernels import jit
from topowrestle.topology._td_kernels import mass_centre

# As topology.coordinates: MASS_EPS, SPREAD_EPS, ISOTROPY_EPS.
_MASS_EPS = 1e-12
_SPREAD_EPS = 1e-20
_ISOTROPY_EPS = 1e-9


@jit
def _coordinates_gradient(T, n1, n2, out):  # pragma: no cover - compiled
    """``topology.coordinates._coordinates_and_gradient`` of the block T (n1·n2,), row-major: returns
    (c1, c2, d, anisotropy) and writes ∂(c1, c2, d)/∂T (3, n1·n2) to ``out`` (zeroed here)."""
    k = n1 * n2
    for r in range(3):
        for m in range(k):
            out[r, m] = 0.0
    rows = np.zeros(n1)
    cols = np.zeros(n2)
    mass = 0.0
    for i in range(n1):
        for j in range(n2):
            a = abs(T[i * n2 + j])
            rows[i] += a
            cols[j] += a
    for i in range(n1):
        mass += rows[i]
    if mass <= _MASS_EPS:
        return 0.0, 0.0, 0.0, 0.0
    v_bar, u_bar = mass_centre(rows, cols, mass)
    dv = np.empty(n1)
    du = np.empty(n2)
    for i in range(n1):
        dv[i] = (i + 0.5) / n1 - v_bar
    for j in range(n2):
        du[j] = (j + 0.5) / n2 - u_bar
    mu_uu = 0.0
    for j in range(n2):
        mu_uu += cols[j] * (du[j] * du[j])
    mu_uu /= mass
    mu_vv = 0.0
    for i in range(n1):
        mu_vv += rows[i] * (dv[i] * dv[i])
    mu_vv /= mass
    mu_uv = 0.0
    for j in range(n2):
        s = 0.0
        for i in range(n1):
            s += dv[i] * abs(T[i * n2 + j])
        mu_uv += s * du[j]
    mu_uv /= mass
    for i in range(n1):
        for j in range(n2):
            x = T[i * n2 + j]
            sign = (1.0 if x > 0.0 else (-1.0 if x < 0.0 else 0.0)) / mass
            out[0, i * n2 + j] = dv[i] * sign
            out[1, i * n2 + j] = du[j] * sign
    X = mu_uu - mu_vv
    Y = 2.0 * mu_uv
    r2 = X * X + Y * Y
    spread = mu_uu + mu_vv
    c1, c2 = v_bar - 0.5, u_bar - 0.5
    if spread <= _SPREAD_EPS or math.sqrt(r2) <= _ISOTROPY_EPS * spread:
        return c1, c2, 0.0, 0.0
    theta = 0.5 * math.atan2(Y, X)
    fold = 1.0 if theta >= 0.0 else -1.0
    const = 0.5 * Y * X - X * mu_uv
    for i in range(n1):
        for j in range(n2):
            x = T[i * n2 + j]
            sign = (1.0 if x > 0.0 else (-1.0 if x < 0.0 else 0.0)) / mass
            dtheta = dv[i] * du[j] * X - 0.5 * Y * (du[j] * du[j] - dv[i] * dv[i]) + const
            out[2, i * n2 + j] = dtheta * sign * (fold / r2)
    return c1, c2, abs(theta) - math.pi / 4, min(1.0, math.sqrt(r2) / spread)


@jit
def writhe_task_rows(G_all, T_flat, index, n1, n2, T_d, element_weight, writhe_weight, coordinate_weight,
                     gate, target_c1, target_c2, target_d, max_center, max_density):  # pragma: no cover - compiled
    """``WritheTask.rows``: A (k + 1 [+ 3], dof), b, weight. ``G_all`` (n_att·n_def, dof) = ∂T/∂q flat,
    ``index`` (k,) the block's flat indices, ``T_d`` (k,) the desired block, ``gate`` the shape gate
    (``WritheTask.shape_gate``: no coordinate rows at 0)."""
    k = index.shape[0]
    dof = G_all.shape[1]
    T_block = np.empty(k)
    for m in range(k):
        T_block[m] = T_flat[index[m]]
    n_rows = k + 1 if gate == 0.0 else k + 4
    A = np.zeros((n_rows, dof))
    b = np.empty(n_rows)
    weight = np.empty(n_rows)
    b_sum = 0.0
    for m in range(k):
        row = index[m]
        for c in range(dof):
            x = G_all[row, c]
            A[m, c] = x
            A[k, c] += x
        b[m] = T_d[m] - T_block[m]
        b_sum += b[m]
        weight[m] = element_weight
    b[k] = b_sum
    weight[k] = writhe_weight
    if gate == 0.0:
        return A, b, weight
    dC = np.empty((3, k))
    c1, c2, d, anisotropy = _coordinates_gradient(T_block, n1, n2, dC)
    mass = 0.0
    for m in range(k):
        mass += abs(T_block[m])
    mass *= gate
    scale = (mass, mass, mass * anisotropy)
    error = (min(max(target_c1 - c1, -max_center), max_center), min(max(target_c2 - c2, -max_center), max_center),
             min(max(target_d - d, -max_density), max_density))
    for r in range(3):
        for c in range(dof):
            s = 0.0
            for m in range(k):
                s += dC[r, m] * A[m, c]
            A[k + 1 + r, c] = s * scale[r]
    gg = 0.0
    for c in range(dof):
        gg += A[k, c] * A[k, c]
    if gg > 1e-18:  # along the writhe's level set only
        for r in range(3):
            along = 0.0
            for c in range(dof):
                along += A[k + 1 + r, c] * (A[k, c] / gg)
            for c in range(dof):
                A[k + 1 + r, c] -= along * A[k, c]
    for r in range(3):
        b[k + 1 + r] = scale[r] * error[r]
        weight[k + 1 + r] = coordinate_weight
    return A, b, weight


@jit
def writhe_bound_rows(G, t, step, sigma_pairs):  # pragma: no cover - compiled
    """``WritheBound.rows``: the pairs that can reach their bound, |t_p| + Σ_k |G_pk| step_k ≥ σ_p
    (``sigma_pairs`` (n_pairs,), pair p = i·n_def + j), and their rows (A, l, u) with the bound relaxed
    to |t_p| beyond it. ``G`` (n_pairs, dof), ``t`` (n_pairs,)."""
    n, dof = G.shape
    active = np.empty(n, np.int64)
    count = 0
    for p in range(n):
        reach = 0.0
        for c in range(dof):
            reach += abs(G[p, c]) * step[c]
        if abs(t[p]) + reach >= sigma_pairs[p]:
            active[count] = p
            count += 1
    A = np.empty((count, dof))
    lower = np.empty(count)
    upper = np.empty(count)
    for r in range(count):
        p = active[r]
        for c in range(dof):
            A[r, c] = G[p, c]
        bound = max(sigma_pairs[p], abs(t[p]))
        lower[r] = -bound - t[p]
        upper[r] = bound - t[p]
    return A, lower, upper


@jit
def self_pairs(seg, pair_i, pair_j, radii, reach, threshold):  # pragma: no cover - compiled
    """``StepContext.self_pairs``: of the candidate pairs (pair_i, pair_j) of one body's segments
    ``seg`` (n, 2, 3), those whose capsule clearance is below ``threshold`` m (bounding-sphere prune,
    then the exact distance). Returns i, j, clearance (k,), gradient (k, 4, 3)."""
    keep = np.empty(pair_i.shape[0], np.bool_)
    for p in range(pair_i.shape[0]):  # the bounding-sphere prune
        i, j = pair_i[p], pair_j[p]
        sq = 0.0
        for k in range(3):
            g = ((seg[i, 0, k] + seg[i, 1, k]) - (seg[j, 0, k] + seg[j, 1, k])) * 0.5
            sq += g * g
        keep[p] = math.sqrt(sq) - reach[i] - reach[j] < threshold
    return exact_pairs(seg, seg, pair_i[keep], pair_j[keep], radii, threshold)


@jit
def own_clearance_jacobian(gradient, jacobian, pair_i, pair_j):  # pragma: no cover - compiled
    """∂clearance/∂q (k, dof) of pairs within one body: ∇_(a,b) · J[i] + ∇_(c,d) · J[j]."""
    k_pairs = gradient.shape[0]
    dof = jacobian.shape[3]
    out = np.zeros((k_pairs, dof))
    first = np.zeros(dof)
    for m in range(k_pairs):
        for c in range(dof):
            first[c] = 0.0
        for side in range(2):
            s = pair_i[m] if side == 0 else pair_j[m]
            acc = first if side == 0 else out[m]
            for e in range(2):
                for x in range(3):
                    g = gradient[m, 2 * side + e, x]
                    for c in range(dof):
                        acc[c] += g * jacobian[s, e, x, c]
        for c in range(dof):
            out[m, c] += first[c]
    return out


@jit
def floor_rows(segments, jacobian, radii, near, margin, recovery):  # pragma: no cover - compiled
    """``Floor.rows``: for every capsule end whose lowest point z − r is below ``near``, the row
    J_z (dof,) and its lower bound min(margin − height, recovery); (A, lower) in (segment, end) order."""
    n = segments.shape[0]
    dof = jacobian.shape[3]
    which = np.empty(2 * n, np.int64)
    count = 0
    for s in range(n):
        for e in range(2):
            if segments[s, e, 2] - radii[s] < near:
                which[count] = 2 * s + e
                count += 1
    A = np.empty((count, dof))
    lower = np.empty(count)
    for r in range(count):
        s, e = which[r] // 2, which[r] % 2
        for c in range(dof):
            A[r, c] = jacobian[s, e, 2, c]
        lower[r] = min(margin - (segments[s, e, 2] - radii[s]), recovery)
    return A, lower


@jit
def support_rows(anchors, heading, com, com_jacobian, margin, recovery):  # pragma: no cover - compiled
    """``SupportLimit.rows``: the centre of mass in the heading frame within the feet's rectangle
    widened by ``margin``; anchors (n_points, 3), com (3,), com_jacobian (3, dof) → A (2, dof), l, u."""
    c, s = math.cos(heading), math.sin(heading)
    axes = np.array([[c, s], [-s, c]])
    lo = np.full(2, np.inf)
    hi = np.full(2, -np.inf)
    for p in range(anchors.shape[0]):
        for r in range(2):
            f = anchors[p, 0] * axes[r, 0] + anchors[p, 1] * axes[r, 1]
            lo[r] = min(lo[r], f)
            hi[r] = max(hi[r], f)
    dof = com_jacobian.shape[1]
    A = np.empty((2, dof))
    lower = np.empty(2)
    upper = np.empty(2)
    for r in range(2):
        for k in range(dof):
            A[r, k] = axes[r, 0] * com_jacobian[0, k] + axes[r, 1] * com_jacobian[1, k]
        com_r = axes[r, 0] * com[0] + axes[r, 1] * com[1]
        lower[r] = min(lo[r] - margin - com_r, recovery)
        upper[r] = max(hi[r] + margin - com_r, -recovery)
    return A, lower, upper


@jit
def clearance_rows(J, clearance, skin, press, step):  # pragma: no cover - compiled
    """``CapsuleClearance.rows`` after the Jacobian: each near pair's lower bound skin − clearance
    (− press[k] when ``press`` is given: how far the attacker's step may press pair k into a yielding
    defender; an empty ``press`` otherwise), and only the rows that can bind within the step box,
    Σ_c |J_kc| step_c ≥ −lower. Returns (A, lower, upper = +inf)."""
    k_pairs, dof = J.shape
    lower_all = np.empty(k_pairs)
    keep = np.empty(k_pairs, np.int64)
    count = 0
    for k in range(k_pairs):
        low = skin - clearance[k]
        if press.shape[0] > 0:
            low -= press[k]
        lower_all[k] = low
        reach = 0.0
        for c in range(dof):
            reach += abs(J[k, c]) * step[c]
        if reach >= -low:
            keep[count] = k
            count += 1
    A = np.empty((count, dof))
    lower = np.empty(count)
    upper = np.full(count, np.inf)
    for r in range(count):
        k = keep[r]
        for c in range(dof):
            A[r, c] = J[k, c]
        lower[r] = lower_all[k]
    return A, lower, upper
