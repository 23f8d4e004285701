"""Compiled writhe matrix and its endpoint gradient (numba), beside the numpy reference in
``gli.py``: the same closed form (paper eq. 1, spec §1), evaluated pair by pair in one loop.

Per pair (a → b of S1, c → d of S2): α = c − a, β = c − b, γ = d − b, δ = d − a; N = α·(β × γ);
D1, D2 the two Van Oosterom–Strackee denominators; a triangle with N² + D² ≤ eps·L⁶ is guarded
(contributes 0); T = atan2 of the product (D1 + iN)(D2 + iN) over 2π. The gradient is the
reference's symbolic form (``gli._coefficient_tables``' docstring) written out per endpoint.
"""

from __future__ import annotations

import math

import numpy as np

from topowrestle.kernels import jit

_INV_2PI = 1.0 / (2.0 * np.pi)
_TINY = 1e-300


@jit
def _pair(s1, i, s2, j, eps, want_grad, T, grad, work):  # pragma: no cover - compiled
    """T[i, j] and, if asked, grad[i, j] (4, 3) of segment s1[i] with segment s2[j]; ``work`` (4, 3)
    scratch for α, β, γ, δ."""
    al, be, ga, de = work[0], work[1], work[2], work[3]
    for c in range(3):
        al[c] = s2[j, 0, c] - s1[i, 0, c]
        de[c] = s2[j, 1, c] - s1[i, 0, c]
        ga[c] = s2[j, 1, c] - s1[i, 1, c]
        be[c] = s2[j, 0, c] - s1[i, 1, c]
    # c2 = δ × γ, N = −α·c2
    c2x = de[1] * ga[2] - de[2] * ga[1]
    c2y = de[2] * ga[0] - de[0] * ga[2]
    c2z = de[0] * ga[1] - de[1] * ga[0]
    N = -(al[0] * c2x + al[1] * c2y + al[2] * c2z)
    sa = al[0] * al[0] + al[1] * al[1] + al[2] * al[2]
    sd = de[0] * de[0] + de[1] * de[1] + de[2] * de[2]
    sg = ga[0] * ga[0] + ga[1] * ga[1] + ga[2] * ga[2]
    sb = be[0] * be[0] + be[1] * be[1] + be[2] * be[2]
    ba = be[0] * al[0] + be[1] * al[1] + be[2] * al[2]
    ad = al[0] * de[0] + al[1] * de[1] + al[2] * de[2]
    dg = de[0] * ga[0] + de[1] * ga[1] + de[2] * ga[2]
    gb = ga[0] * be[0] + ga[1] * be[1] + ga[2] * be[2]
    ag = al[0] * ga[0] + al[1] * ga[1] + al[2] * ga[2]
    La, Ld, Lg, Lb = math.sqrt(sa), math.sqrt(sd), math.sqrt(sg), math.sqrt(sb)
    p_ag = La * Lg + ag
    D1 = p_ag * Lb + ba * Lg + gb * La
    D2 = p_ag * Ld + ad * Lg + dg * La
    qq1 = D1 * D1 + N * N
    qq2 = D2 * D2 + N * N
    l2max = max(max(sa, sd), max(sg, sb))
    thr = l2max * l2max * l2max * eps
    ok1 = qq1 > thr
    ok2 = qq2 > thr
    zr1, zi1 = (D1, N) if ok1 else (1.0, 0.0)
    zr2, zi2 = (D2, N) if ok2 else (1.0, 0.0)
    T[i, j] = math.atan2(zi1 * zr2 + zr1 * zi2, zr1 * zr2 - zi1 * zi2) * _INV_2PI
    if not want_grad:
        return
    k1 = _INV_2PI / qq1 if ok1 else 0.0
    k2 = _INV_2PI / qq2 if ok2 else 0.0
    kN1, kN2 = k1 * N, k2 * N
    A = kN1 * Lg
    B = kN2 * Lg
    C = kN1 * La
    Dd = kN2 * La
    E = kN1 * Lb + kN2 * Ld
    cA = ((Lb * Lg + gb) * kN1 + (Ld * Lg + dg) * kN2) / max(La, _TINY)
    cC = ((Lb * La + ba) * kN1 + (Ld * La + ad) * kN2) / max(Lg, _TINY)
    cB = kN1 * p_ag / max(Lb, _TINY)
    cD = kN2 * p_ag / max(Ld, _TINY)
    s = k1 * D1 + k2 * D2
    for c in range(3):
        # the crosses c0 = β × α, c1 = α × δ (component c), c2 = δ × γ
        c1_, c2_ = (c + 1) % 3, (c + 2) % 3
        x0 = be[c1_] * al[c2_] - be[c2_] * al[c1_]
        x1 = al[c1_] * de[c2_] - al[c2_] * de[c1_]
        x2 = de[c1_] * ga[c2_] - de[c2_] * ga[c1_]
        grad[i, j, 0, c] = (cA + B) * al[c] + A * be[c] + (E + Dd) * ga[c] + (B + cD) * de[c] + s * (x0 - x1 + x2)
        grad[i, j, 1, c] = (A + E) * al[c] + (cB + C) * be[c] + (C + cC) * ga[c] + Dd * de[c] + s * x1
        grad[i, j, 2, c] = -(cA + A) * al[c] - (A + cB) * be[c] - (E + C) * ga[c] - B * de[c] - s * x2
        grad[i, j, 3, c] = -(E + B) * al[c] - C * be[c] - (cC + Dd) * ga[c] - (Dd + cD) * de[c] - s * x0


@jit
def writhe_matrix_and_gradient(s1, s2, eps, want_grad):  # pragma: no cover - compiled
    """s1 (n1, 2, 3), s2 (n2, 2, 3) → T (n1, n2) and grad (n1, n2, 4, 3) (zeros (0, 0, 4, 3)-shaped
    placeholder when ``want_grad`` is False)."""
    n1, n2 = s1.shape[0], s2.shape[0]
    T = np.empty((n1, n2))
    grad = np.empty((n1, n2, 4, 3)) if want_grad else np.empty((0, 0, 4, 3))
    work = np.empty((4, 3))
    for i in range(n1):
        for j in range(n2):
            _pair(s1, i, s2, j, eps, want_grad, T, grad, work)
    return T, grad
