"""Gauss linking integral (GLI) of straight segments, writhe matrices and their derivatives.

Paper (Ho & Komura, wrestling FSM) §4.1 eq. (1) integrated in closed form over two straight
segments, and §4.2 eq. (2): the writhe matrix ``T[i, j] = GLI(segment i of S1, segment j of S2)``.
The formulas are those of ``docs/topology.md`` §1–3 (the maths spec); this module implements
them exactly, vectorised over all segment pairs at once. (One file of ~400 lines on purpose: the
closed form, its guards and its analytic gradient are one derivation and are read together.)

Conventions
-----------
* Points are in metres in one common frame (the world frame of the game); the GLI is dimensionless
  and invariant under rigid motions and uniform scaling, so any frame works as long as all four
  endpoints of a pair share it.
* Segment 1 runs ``a → b``, segment 2 runs ``c → d``. With ``α = c − a, β = c − b, γ = d − b,
  δ = d − a`` the vectors ``p2 − p1`` (p1 on segment 1, p2 on segment 2) sweep the parallelogram
  α β γ δ, and the GLI is its signed solid angle over 4π, split along the diagonal α–γ into the
  triangles (α, β, γ) and (γ, δ, α) (Van Oosterom–Strackee)::

      N  = α · (β × γ)                                  (shared by both triangles)
      D1 = |α||β||γ| + (α·β)|γ| + (γ·α)|β| + (γ·β)|α|
      D2 = |γ||δ||α| + (γ·δ)|α| + (δ·α)|γ| + (α·γ)|δ|
      T  = (2 atan2(N, D1) + 2 atan2(N, D2)) / (4π)

  The sign convention is that of eq. (1); the tests check it against direct quadrature.
* Guard (docs/topology.md §1, "ours"): a triangle whose ``N² + D²`` is not above ``eps · L⁶`` (L the largest of
  |α|, |β|, |γ|, |δ|) contributes 0 to the value and 0 to the gradient. That happens for a shared
  endpoint (adjacent segments of one chain: 0 is the right answer), collinear or zero-length
  segments and segments that touch; no NaN, no warning is produced for such input.

Speed
-----
This is the per-tick hot path (20 × 20 segment pairs, gradient included), so there is no Python loop
per pair: every quantity is a numpy operation over all pairs, and for 400 pairs the call cost is
dominated by the ~70 numpy calls, not by the arithmetic. The layout below is chosen so that almost
every grouping the formulas need is a plain slice (a view) rather than a copy. The writhe matrices
dispatch to a compiled kernel (``_gli_kernels``, same formulas pair by pair) unless
``TOPOWRESTLE_KERNELS=numpy``; this code is its reference and test oracle.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from topowrestle import kernels

__all__ = [
    "GLI_EPS",
    "WritheJacobian",
    "gli",
    "gli_and_gradient",
    "gli_gradient",
    "writhe_jacobian",
    "writhe_matrix",
    "writhe_matrix_and_gradient",
]

#: Relative guard of docs/topology.md §1: a triangle with N² + D² ≤ GLI_EPS · L⁶ contributes nothing.
#: (√1e-24 = 1e-12: the triangle is degenerate to twelve digits relative to the pair's size.)
GLI_EPS = 1e-24

_INV_2PI = 1.0 / (2.0 * np.pi)  # T = (Σ_t 2·atan2)/(4π) = (Σ_t atan2)/(2π)
_TINY = 1e-300  # floor for |x| before taking 1/|x|: only ever used where the triangle is guarded

# --------------------------------------------------------------------------------------------------
# Work-array layout (shape (5, 8, n), n = number of pairs)
#
# axis 0, components: x, y, z, x, y. The two repeated rows make the cyclic component shifts of a
#   cross product plain slices: (u × v)_k = u_{k+1} v_{k+2} − u_{k+2} v_{k+1} for k = 0, 1, 2.
# axis 1, slots: 0 β, 1 α, 2 δ, 3 γ, 4 β, 5 β×α, 6 α×δ, 7 δ×γ.
#   * slot k+5 = slot k × slot k+1 (k = 0, 1, 2): the three crosses are one sliced product;
#   * slots k, k+1 (k = 0..3) give the four edge dots β·α, α·δ, δ·γ, γ·β in one einsum;
#   * slots 1..4 (α, δ, γ, β) are the four pair vectors, slots 1..7 the basis Y in which the gradient
#     is assembled: every endpoint gradient is Σ_w M[p, w] Y[w] with scalar coefficients M.
# --------------------------------------------------------------------------------------------------
_S_BETA0, _S_ALPHA, _S_DELTA, _S_GAMMA = 0, 1, 2, 3
_N_SLOTS = 8


def _coefficient_tables() -> tuple[np.ndarray, np.ndarray]:
    """Index tables that assemble the 4 × 7 gradient coefficients M from 10 scalar "symbols".

    Derivation (docs/topology.md §2), with k_t = 1/(2π (N² + D_t²)) (0 where guarded) and
    ∂D/∂x = x̂(|y||z| + y·z) + y|z| + z|y| for triangle (x, y, z):

        ∇_p T = s ∇_p N − N Σ_t k_t ∇_p D_t,      s = k_1 D_1 + k_2 D_2.

    Collecting Σ_t k_t ∂D_t/∂v on the vectors v = α, β, γ, δ gives a symmetric combination
    (P_xy = |x||y| + x·y):

        N H_α = cA α + A β + E γ + B δ          A = N k1|γ|,  B = N k2|γ|
        N H_β = A α + cB β + C γ                C = N k1|α|,  Dd = N k2|α|
        N H_γ = E α + C β + cC γ + Dd δ         E = N (k1|β| + k2|δ|)
        N H_δ = B α + Dd γ + cD δ               cA = N (k1 P_βγ + k2 P_γδ)/|α|,  cB = N k1 P_γα/|β|
                                                cC = N (k1 P_αβ + k2 P_δα)/|γ|,  cD = N k2 P_αγ/|δ|

    and the endpoint map of docs/topology.md §2 (∇_a = −(g_α + g_δ), ∇_b = −(g_β + g_γ), ∇_c = g_α + g_β,
    ∇_d = g_γ + g_δ) turns it into N ∇_p D with each coefficient a sum of at most two symbols.
    ∇N is the same function for both triangles (N = (b − a) × (d − c) · (a − c)); in the crosses
    c0 = β×α, c1 = α×δ, c2 = δ×γ:  ∇_a N = c0 − c1 + c2, ∇_b N = c1, ∇_c N = −c2, ∇_d N = −c0.

    Symbols: 0 A, 1 B, 2 C, 3 Dd, 4 E, 5 cA, 6 cB, 7 cC, 8 cD, 9 s, 10 zero; 11..21 their negatives.
    Returns (I1, I2), each (28,), such that M = sym[I1] + sym[I2] (row-major over (endpoint, Y slot)).
    """
    A, B, C, Dd, E, cA, cB, cC, cD, s, zero = range(11)
    # N ∇_p D over (α, β, γ, δ), as lists of (sign, symbol); rows p = a, b, c, d.
    n_grad_d = [
        [[(-1, cA), (-1, B)], [(-1, A)], [(-1, E), (-1, Dd)], [(-1, B), (-1, cD)]],
        [[(-1, A), (-1, E)], [(-1, cB), (-1, C)], [(-1, C), (-1, cC)], [(-1, Dd)]],
        [[(1, cA), (1, A)], [(1, A), (1, cB)], [(1, E), (1, C)], [(1, B)]],
        [[(1, E), (1, B)], [(1, C)], [(1, cC), (1, Dd)], [(1, Dd), (1, cD)]],
    ]
    y_slot_of_vector = {0: 0, 1: 3, 2: 2, 3: 1}  # α, β, γ, δ → position in Y = (α, δ, γ, β, c0, c1, c2)
    grad_n = [[1, -1, 1], [0, 1, 0], [0, 0, -1], [-1, 0, 0]]  # ∇_p N over (c0, c1, c2)
    i1 = np.full((4, 7), zero)
    i2 = np.full((4, 7), zero)
    for p in range(4):
        for v in range(4):
            # grad = s ∇N − N ∇D: flip the sign of N ∇D; a negative symbol lives at index + 11.
            terms = [sym if -sign > 0 else sym + 11 for sign, sym in n_grad_d[p][v]] + [zero]
            i1[p, y_slot_of_vector[v]], i2[p, y_slot_of_vector[v]] = terms[0], terms[1]
        for m, coeff in enumerate(grad_n[p]):
            if coeff:
                i1[p, 4 + m] = s if coeff > 0 else s + 11
    return i1.ravel(), i2.ravel()


_I1, _I2 = _coefficient_tables()


def _finish_work(work: np.ndarray) -> None:
    """Complete a work array whose slots 1..4 (α, δ, γ, β; components 0..2) are filled."""
    work[:3, _S_BETA0] = work[:3, 4]
    work[3:, :5] = work[:2, :5]


def _core(work: np.ndarray, eps: float, want_grad: bool) -> tuple[np.ndarray, np.ndarray | None]:
    """GLI (n,) and, if asked, its gradient (n, 4, 3) (endpoints a, b, c, d) from a finished work array.

    Overwrites the cross-product slots of ``work``. All inputs finite; no Python loop over pairs.
    """
    n = work.shape[2]
    cross = work[:3, 5:]
    if want_grad:
        np.multiply(work[1:4, 0:3], work[2:5, 1:4], out=cross)
        cross -= work[2:5, 0:3] * work[1:4, 1:4]  # c0 = β×α, c1 = α×δ, c2 = δ×γ
    else:  # the value needs c2 only
        np.multiply(work[1:4, 2], work[2:5, 3], out=cross[:, 2])
        cross[:, 2] -= work[2:5, 2] * work[1:4, 3]
    vecs = work[:3, 1:5]  # α, δ, γ, β
    sq = np.einsum("cwn,cwn->wn", vecs, vecs)  # |α|², |δ|², |γ|², |β|²
    edge = np.einsum("cwn,cwn->wn", work[:3, 0:4], vecs)  # β·α, α·δ, δ·γ, γ·β
    dot_ag = np.einsum("cn,cn->n", work[:3, _S_ALPHA], work[:3, _S_GAMMA])
    # N = α·(β×γ) = −α·(δ×γ) (γ = β − α + δ, and α·(β×α) = α·(α×δ) = 0).
    N = np.einsum("cn,cn->n", work[:3, _S_ALPHA], cross[:, 2])
    np.negative(N, out=N)

    L = np.sqrt(sq)
    La, Lg = L[0], L[2]
    Lbd = L[3:0:-2]  # (|β|, |δ|): the vertex that is not on the shared diagonal α–γ, per triangle
    d_g = edge[0:2]  # (α·β, δ·α): the dots weighted by |γ| in (D1, D2)
    d_a = edge[3:1:-1]  # (β·γ, γ·δ): the dots weighted by |α|
    p_ag = La * Lg
    p_ag += dot_ag  # P_αγ = |α||γ| + α·γ, common to D1 and D2
    D = p_ag * Lbd
    D += d_g * Lg
    D += d_a * La  # (D1, D2), docs/topology.md §1
    Q = D * D
    Q += N * N
    l2max = sq.max(0)
    thr = l2max * l2max
    thr *= l2max
    thr *= eps
    ok = np.greater(Q, thr)  # (2, n): the per-triangle guard of docs/topology.md §1, N² + D² > eps·L⁶

    # One atan2 instead of two: arg((D1 + iN)(D2 + iN)) = atan2(N, D1) + atan2(N, D2), exact because
    # both angles carry the sign of N and add up to half the parallelogram's solid angle, which is
    # below 2π, so the sum stays in (−π, π) (only within rounding of an exact crossing, where T is
    # undefined anyway, can it land on the other side of ±½). A guarded triangle is replaced by the
    # neutral factor 1 + 0i, i.e. contributes 0.
    zr = np.where(ok, D, 1.0)
    zi = N * ok
    T = np.arctan2(zi[0] * zr[1] + zr[0] * zi[1], zr[0] * zr[1] - zi[0] * zi[1])
    T *= _INV_2PI
    if not want_grad:
        return T, None

    k = np.where(ok, _INV_2PI, 0.0)
    k /= np.where(ok, Q, 1.0)  # k_t = 1/(2π Q_t), 0 where guarded
    kN = k * N
    inv_l = np.reciprocal(np.maximum(L, _TINY))  # huge only where |x| ≈ 0, and then k_t = 0 there
    sym = np.empty((22, n))
    base = sym[:11]
    np.multiply(kN, Lg, out=base[0:2])  # A, B
    np.multiply(kN, La, out=base[2:4])  # C, Dd
    t = kN * Lbd
    np.add(t[0], t[1], out=base[4])  # E
    t = Lbd * Lg
    t += d_a
    t *= kN
    np.add(t[0], t[1], out=base[5])
    base[5] *= inv_l[0]  # cA
    t = Lbd * La
    t += d_g
    t *= kN
    np.add(t[0], t[1], out=base[7])
    base[7] *= inv_l[2]  # cC
    np.multiply(kN * p_ag, inv_l[3:0:-2], out=base[6:9:2])  # cB, cD
    t = k * D
    np.add(t[0], t[1], out=base[9])  # s
    base[10] = 0.0
    np.negative(base, out=sym[11:])
    coef = np.take(sym, _I1, axis=0)
    coef += np.take(sym, _I2, axis=0)
    grad = np.einsum("pwn,cwn->npc", coef.reshape(4, 7, n), work[:3, 1:])
    return T, grad


def _as_points(x: ArrayLike, name: str) -> np.ndarray:
    arr = np.asarray(x, dtype=float)
    if arr.ndim == 0 or arr.shape[-1] != 3:
        raise ValueError(f"{name} must have shape (..., 3), got {arr.shape}")
    return arr


def _generic(a: ArrayLike, b: ArrayLike, c: ArrayLike, d: ArrayLike, eps: float, want_grad: bool):
    pts = [_as_points(x, name) for x, name in zip((a, b, c, d), "abcd", strict=True)]
    # (np.broadcast / math.prod / transpose: np.broadcast_shapes, np.prod and np.moveaxis cost ~10 µs
    # each in Python overhead, which matters at 400 pairs)
    shape = np.broadcast(*(p[..., 0] for p in pts)).shape
    n = math.prod(shape)
    if n == 0:
        return np.zeros(shape), (np.zeros((*shape, 4, 3)) if want_grad else None)
    nd = len(shape)
    # components first, padded to the broadcast rank so that broadcasting aligns the batch axes
    axes = (nd, *range(nd))
    pa, pb, pc, pd = (p.reshape((1,) * (nd + 1 - p.ndim) + p.shape).transpose(axes) for p in pts)
    work = np.empty((5, _N_SLOTS, n))
    vecs = work[:3, 1:5].reshape(3, 4, *shape)
    np.subtract(pc, pa, out=vecs[:, 0])  # α
    np.subtract(pd, pa, out=vecs[:, 1])  # δ
    np.subtract(pd, pb, out=vecs[:, 2])  # γ
    np.subtract(pc, pb, out=vecs[:, 3])  # β
    _finish_work(work)
    T, grad = _core(work, eps, want_grad)
    return T.reshape(shape), (grad.reshape(*shape, 4, 3) if grad is not None else None)


def gli(a: ArrayLike, b: ArrayLike, c: ArrayLike, d: ArrayLike, *, eps: float = GLI_EPS) -> np.ndarray:
    """Gauss linking integral (eq. 1) of segment ``a → b`` with segment ``c → d``.

    Parameters
    ----------
    a, b, c, d : array_like, shape (..., 3)
        Endpoints in metres, one common frame; the leading axes broadcast against each other.
    eps : float
        Relative degeneracy guard (docs/topology.md §1); see the module docstring.

    Returns
    -------
    np.ndarray, shape (...)
        Dimensionless GLI in (−½, ½); 0 for degenerate pairs (shared endpoint, collinear, zero length,
        touching). Symmetric in the two segments, odd under reversing either or mirroring the scene.
    """
    return _generic(a, b, c, d, eps, want_grad=False)[0]


def gli_and_gradient(
    a: ArrayLike, b: ArrayLike, c: ArrayLike, d: ArrayLike, *, eps: float = GLI_EPS
) -> tuple[np.ndarray, np.ndarray]:
    """GLI and its analytic gradient in one pass, sharing every intermediate value.

    For two chains prefer :func:`writhe_matrix_and_gradient` / :func:`writhe_jacobian` (same kernel,
    no broadcasting of four inputs).

    Parameters as :func:`gli`. Returns ``(T, grad)`` with ``T`` of shape (...) and ``grad`` of shape
    (..., 4, 3): ``grad[..., k, :]`` is ∂T/∂(endpoint k) in 1/metre, endpoints in the order a, b, c, d
    (docs/topology.md §2; zero for a guarded triangle's share). It satisfies Σ_k ∇_k = 0,
    Σ_k p_k·∇_k = 0 and Σ_k p_k × ∇_k = 0 (translation, scale and rotation invariance).
    """
    T, grad = _generic(a, b, c, d, eps, want_grad=True)
    return T, grad


def gli_gradient(
    a: ArrayLike, b: ArrayLike, c: ArrayLike, d: ArrayLike, *, eps: float = GLI_EPS
) -> np.ndarray:
    """Gradient (..., 4, 3) of :func:`gli` w.r.t. the endpoints a, b, c, d (1/metre)."""
    return gli_and_gradient(a, b, c, d, eps=eps)[1]


# --------------------------------------------------------------------------------------------------
# Writhe matrices (eq. 2) between two chains of segments
# --------------------------------------------------------------------------------------------------

# Slots 1..4 = α, δ, γ, β = (c−a, d−a, d−b, c−b): for endpoint a of S1 the S2 endpoints (c, d), for
# endpoint b the S2 endpoints (d, c). One broadcast subtraction fills all four.
_S2_ENDPOINTS = np.array([[0, 1], [1, 0]])


def _as_segments(seg: ArrayLike, name: str) -> np.ndarray:
    arr = np.asarray(seg, dtype=float)
    if arr.ndim != 3 or arr.shape[1:] != (2, 3):
        raise ValueError(f"{name} must have shape (n, 2, 3), got {arr.shape}")
    return arr


def _matrix(seg1: ArrayLike, seg2: ArrayLike, eps: float, want_grad: bool):
    s1 = _as_segments(seg1, "seg1")
    s2 = _as_segments(seg2, "seg2")
    n1, n2 = s1.shape[0], s2.shape[0]
    if n1 == 0 or n2 == 0:
        return np.zeros((n1, n2)), (np.zeros((n1, n2, 4, 3)) if want_grad else None)
    if kernels.compiled():  # the same closed form, pair by pair in one compiled loop
        from topowrestle.topology._gli_kernels import writhe_matrix_and_gradient as compiled_matrix

        T, grad = compiled_matrix(np.ascontiguousarray(s1), np.ascontiguousarray(s2), float(eps), want_grad)
        return T, (grad if want_grad else None)
    p1 = s1.transpose(2, 1, 0)  # (3, 2, n1): component, endpoint (a, b), segment
    p2 = s2.transpose(2, 1, 0)
    work = np.empty((5, _N_SLOTS, n1 * n2))
    np.subtract(
        p2[:, _S2_ENDPOINTS, None, :],
        p1[:, :, None, :, None],
        out=work[:3, 1:5].reshape(3, 2, 2, n1, n2),
    )
    _finish_work(work)
    T, grad = _core(work, eps, want_grad)
    return T.reshape(n1, n2), (grad.reshape(n1, n2, 4, 3) if grad is not None else None)


def writhe_matrix(seg1: ArrayLike, seg2: ArrayLike, *, eps: float = GLI_EPS) -> np.ndarray:
    """Writhe matrix T (n1, n2) of two chains (paper eq. 2): ``T[i, j] = gli(seg1[i], seg2[j])``.

    ``seg1`` (n1, 2, 3) and ``seg2`` (n2, 2, 3) hold segment endpoints in metres, one common frame;
    segment k runs ``seg[k, 0] → seg[k, 1]`` (chains oriented root → end effector, docs/topology.md). Rows
    follow S1, columns S2; ``T.sum()`` is the writhe w and ``writhe_matrix(seg2, seg1) == T.T``.
    """
    return _matrix(seg1, seg2, eps, want_grad=False)[0]


def writhe_matrix_and_gradient(
    seg1: ArrayLike, seg2: ArrayLike, *, eps: float = GLI_EPS
) -> tuple[np.ndarray, np.ndarray]:
    """Writhe matrix (n1, n2) and its gradient (n1, n2, 4, 3) w.r.t. the pair's endpoints.

    ``grad[i, j]`` rows are ∂T_ij/∂ seg1[i, 0], seg1[i, 1], seg2[j, 0], seg2[j, 1] (1/metre).
    """
    T, grad = _matrix(seg1, seg2, eps, want_grad=True)
    return T, grad


class WritheJacobian(NamedTuple):
    """Writhe matrix and its derivatives w.r.t. the two bodies' generalised coordinates.

    ``T`` (n1, n2); ``dT_dq1`` (n1, n2, dof1) or None; ``dT_dq2`` (n1, n2, dof2) or None. Units: 1 per
    unit of q (1/rad for joint angles, 1/metre for root translations).
    """

    T: np.ndarray
    dT_dq1: np.ndarray | None
    dT_dq2: np.ndarray | None


def _endpoint_jacobian(jac: ArrayLike | None, n: int, name: str) -> np.ndarray | None:
    if jac is None:
        return None
    arr = np.asarray(jac, dtype=float)
    if arr.ndim != 4 or arr.shape[:3] != (n, 2, 3):
        raise ValueError(f"{name} must have shape ({n}, 2, 3, dof), got {arr.shape}")
    return arr.reshape(n, 6, arr.shape[3])  # rows (endpoint, component), matching grad's layout


def writhe_jacobian(
    seg1: ArrayLike,
    seg2: ArrayLike,
    jac1: ArrayLike | None = None,
    jac2: ArrayLike | None = None,
    *,
    eps: float = GLI_EPS,
) -> WritheJacobian:
    """∂T/∂q by the chain rule through the endpoint Jacobians (docs/topology.md §3, paper eq. 6).

    Parameters
    ----------
    seg1, seg2 : array_like, (n1, 2, 3) and (n2, 2, 3)
        Segment endpoints in metres (world frame), as for :func:`writhe_matrix`.
    jac1, jac2 : array_like or None, (n1, 2, 3, dof1) and (n2, 2, 3, dof2)
        ∂(endpoint position)/∂q of each body (e.g. ``Skeleton.segment_jacobian``); None skips that side.

    Returns
    -------
    WritheJacobian
        ``dT_dq1[i, j] = ∇_a T_ij · J1[i, 0] + ∇_b T_ij · J1[i, 1]`` and
        ``dT_dq2[i, j] = ∇_c T_ij · J2[j, 0] + ∇_d T_ij · J2[j, 1]``.
    """
    s1 = _as_segments(seg1, "seg1")
    s2 = _as_segments(seg2, "seg2")
    n1, n2 = s1.shape[0], s2.shape[0]
    j1 = _endpoint_jacobian(jac1, n1, "jac1")
    j2 = _endpoint_jacobian(jac2, n2, "jac2")
    if j1 is None and j2 is None:
        return WritheJacobian(writhe_matrix(s1, s2, eps=eps), None, None)
    T, grad = _matrix(s1, s2, eps, want_grad=True)
    g = grad.reshape(n1, n2, 12)  # (a, b, c, d) × (x, y, z); a view, no copy
    # One batched matmul per body (measured faster than einsum and than a Python loop of dots):
    # body 1 batches over i, (n2 × 6) @ (6 × dof1); body 2 batches over j, (n1 × 6) @ (6 × dof2).
    dq1 = None if j1 is None else np.matmul(g[:, :, :6], j1)
    dq2 = None
    if j2 is not None:
        dq2 = np.empty((n1, n2, j2.shape[2]))
        np.matmul(g[:, :, 6:].transpose(1, 0, 2), j2, out=dq2.transpose(1, 0, 2))
    return WritheJacobian(T, dq1, dq2)
