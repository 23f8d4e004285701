"""Gauss linking integral of segment pairs, writhe matrices and their derivatives (docs/topology.md §1–3)."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from topowrestle.topology import (
    WritheJacobian,
    gli,
    gli_and_gradient,
    gli_gradient,
    writhe_jacobian,
    writhe_matrix,
    writhe_matrix_and_gradient,
)

pytestmark = pytest.mark.unit

# --------------------------------------------------------------------------------------------------
# helpers
# --------------------------------------------------------------------------------------------------


def quadrature_gli(a, b, c, d, nodes: int = 120) -> float:
    """Eq. (1) by tensor Gauss–Legendre quadrature: (1/4π) ∫∫ (dγ1 × dγ2)·(γ1 − γ2)/|γ1 − γ2|³."""
    x, w = np.polynomial.legendre.leggauss(nodes)
    x = (x + 1) / 2
    w = w / 2
    g1 = a + x[:, None] * (b - a)
    g2 = c + x[:, None] * (d - c)
    r = g1[:, None, :] - g2[None, :, :]
    integrand = (r @ np.cross(b - a, d - c)) / np.linalg.norm(r, axis=-1) ** 3
    return float(w @ integrand @ w) / (4 * np.pi)


def separated_pairs(rng: np.random.Generator, count: int) -> np.ndarray:
    """(count, 4, 3) pairs a, b, c, d: lengths ≤ 1, segment distance ≥ 0.3 (quadrature converges)."""
    out = np.empty((count, 4, 3))
    for k in range(count):
        mid1 = np.zeros(3)
        direction = rng.normal(size=3)
        mid2 = direction / np.linalg.norm(direction) * rng.uniform(1.3, 3.0)
        half1 = rng.normal(size=3)
        half1 *= rng.uniform(0.05, 0.5) / np.linalg.norm(half1)
        half2 = rng.normal(size=3)
        half2 *= rng.uniform(0.05, 0.5) / np.linalg.norm(half2)
        out[k] = [mid1 - half1, mid1 + half1, mid2 - half2, mid2 + half2]
    return out + rng.normal(scale=2.0, size=(count, 1, 3))  # away from the origin, too


def random_pairs(rng: np.random.Generator, count: int, scale: float = 1.0) -> np.ndarray:
    """(count, 4, 3) generic pairs with endpoints ~ N(0, scale²): close and far, crossing views."""
    return rng.normal(scale=scale, size=(count, 4, 3))


def random_rotation(rng: np.random.Generator) -> np.ndarray:
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    q = q * np.sign(np.diag(r))
    if np.linalg.det(q) < 0:
        q[:, 0] = -q[:, 0]
    return q


def polygon_segments(vertices: np.ndarray) -> np.ndarray:
    """Closed polygon (m, 3) → its m segments (m, 2, 3)."""
    return np.stack([vertices, np.roll(vertices, -1, axis=0)], axis=1)


def circle(center, e1, e2, radius: float, m: int) -> np.ndarray:
    t = 2 * np.pi * np.arange(m) / m
    return np.asarray(center) + radius * (np.cos(t)[:, None] * np.asarray(e1) + np.sin(t)[:, None] * e2)


def torus_curve(m: int, winds: int, phase: float, big: float = 2.0, small: float = 1.0) -> np.ndarray:
    """Polygon on the torus (R, r): once around the long way, ``winds`` times around the tube."""
    t = 2 * np.pi * np.arange(m) / m
    rho = big + small * np.cos(winds * t + phase)
    return np.stack([rho * np.cos(t), rho * np.sin(t), small * np.sin(winds * t + phase)], axis=1)


def linking_number(poly1: np.ndarray, poly2: np.ndarray) -> float:
    return float(writhe_matrix(polygon_segments(poly1), polygon_segments(poly2)).sum())


def numeric_gradient(p: np.ndarray, h: float = 1e-6) -> np.ndarray:
    """Central differences of gli w.r.t. the 12 coordinates of one pair p (4, 3)."""
    out = np.zeros((4, 3))
    for k in range(4):
        for i in range(3):
            plus = p.copy()
            minus = p.copy()
            plus[k, i] += h
            minus[k, i] -= h
            out[k, i] = (gli(*plus) - gli(*minus)) / (2 * h)
    return out


# --------------------------------------------------------------------------------------------------
# value: eq. (1)
# --------------------------------------------------------------------------------------------------


@pytest.mark.slow
def test_matches_direct_quadrature_of_eq1():
    pairs = separated_pairs(np.random.default_rng(101), 240)
    closed = gli(pairs[:, 0], pairs[:, 1], pairs[:, 2], pairs[:, 3])
    quad = np.array([quadrature_gli(*p) for p in pairs])
    assert np.max(np.abs(quad)) > 1e-3  # the sample is not trivially zero
    np.testing.assert_allclose(closed, quad, rtol=0, atol=1e-10)


def test_single_pair_returns_zero_dim_array_and_broadcasts():
    rng = np.random.default_rng(102)
    a, b = rng.normal(size=(2, 5, 1, 3))
    c, d = rng.normal(size=(2, 7, 3))
    out = gli(a, b, c, d)
    assert out.shape == (5, 7)
    assert gli(a[2, 0], b[2, 0], c[4], d[4]).shape == ()
    assert gli(a[2, 0], b[2, 0], c[4], d[4]) == pytest.approx(out[2, 4], abs=1e-15)


def test_symmetric_in_the_two_segments():
    p = random_pairs(np.random.default_rng(103), 500)
    forward = gli(p[:, 0], p[:, 1], p[:, 2], p[:, 3])
    np.testing.assert_allclose(gli(p[:, 2], p[:, 3], p[:, 0], p[:, 1]), forward, atol=1e-14)


def test_writhe_matrix_of_swapped_chains_is_the_transpose():
    rng = np.random.default_rng(104)
    s1 = rng.normal(size=(9, 2, 3))
    s2 = rng.normal(size=(13, 2, 3))
    T = writhe_matrix(s1, s2)
    assert T.shape == (9, 13)
    np.testing.assert_allclose(writhe_matrix(s2, s1), T.T, atol=1e-14)


def test_writhe_matrix_entries_are_pairwise_gli():
    rng = np.random.default_rng(105)
    s1 = rng.normal(size=(6, 2, 3))
    s2 = rng.normal(size=(4, 2, 3))
    T = writhe_matrix(s1, s2)
    for i in range(6):
        for j in range(4):
            assert T[i, j] == pytest.approx(float(gli(s1[i, 0], s1[i, 1], s2[j, 0], s2[j, 1])), abs=1e-15)


@pytest.mark.parametrize("which", ["first", "second"])
def test_reversing_a_segment_flips_the_sign(which):
    p = random_pairs(np.random.default_rng(106), 500)
    a, b, c, d = p[:, 0], p[:, 1], p[:, 2], p[:, 3]
    flipped = gli(b, a, c, d) if which == "first" else gli(a, b, d, c)
    np.testing.assert_allclose(flipped, -gli(a, b, c, d), atol=1e-14)


def test_mirroring_the_scene_flips_the_sign():
    p = random_pairs(np.random.default_rng(107), 500)
    mirrored = p * np.array([-1.0, 1.0, 1.0])
    T = gli(p[:, 0], p[:, 1], p[:, 2], p[:, 3])
    assert np.max(np.abs(T)) > 0.1
    np.testing.assert_allclose(gli(*mirrored.transpose(1, 0, 2)), -T, atol=1e-14)


def test_invariant_under_rigid_motion_and_uniform_scaling():
    rng = np.random.default_rng(108)
    p = random_pairs(rng, 300)
    T = gli(*p.transpose(1, 0, 2))
    for _ in range(5):
        rot = random_rotation(rng)
        moved = (p @ rot.T) * rng.uniform(1e-2, 1e2) + rng.normal(scale=10.0, size=3)
        np.testing.assert_allclose(gli(*moved.transpose(1, 0, 2)), T, atol=1e-11)


def test_magnitude_stays_below_one_half():
    rng = np.random.default_rng(109)
    p = np.concatenate([random_pairs(rng, 20000), random_pairs(rng, 20000, scale=1e-3) + 5.0])
    T = gli(*p.transpose(1, 0, 2))
    assert np.all(np.abs(T) < 0.5)
    assert np.max(np.abs(T)) > 0.45  # the sample does contain near-crossings


def test_tends_to_one_half_as_perpendicular_interiors_approach_crossing():
    heights = 10.0 ** -np.arange(1, 8)
    a, b = np.array([-1.0, 0, 0]), np.array([1.0, 0, 0])
    T = np.array([float(gli(a, b, np.array([0, -1.0, h]), np.array([0, 1.0, h]))) for h in heights])
    gap = 0.5 - np.abs(T)
    assert np.all(np.diff(gap) < 0)  # strictly closer each time
    assert np.all(gap > 0)
    assert np.all(gap < heights)  # and linearly in the height: 1/2 − |T| = O(h)
    assert np.all(np.sign(T) == np.sign(T[0]))


def crossing_pair(rng: np.random.Generator):
    """Two random segments whose interiors cross at one point, and the unit normal of their plane."""
    x = rng.normal(size=3)
    while True:  # not nearly parallel: the approach to ±½ is ~ h/(L sin θ)
        u = rng.normal(size=3)
        v = rng.normal(size=3)
        if np.linalg.norm(np.cross(u, v)) > 0.3 * np.linalg.norm(u) * np.linalg.norm(v):
            break
    s, t = rng.uniform(0.2, 0.8, size=2)
    la, lc = rng.uniform(0.5, 2.0, size=2)
    a, b = x - s * la * u, x + (1 - s) * la * u
    c, d = x - t * lc * v, x + (1 - t) * lc * v
    n = np.cross(u, v)
    return a, b, c, d, n / np.linalg.norm(n), max(la * np.linalg.norm(u), lc * np.linalg.norm(v))


def test_jumps_by_exactly_one_when_one_segment_passes_through_the_other():
    rng = np.random.default_rng(110)
    for _ in range(100):
        a, b, c, d, n, length = crossing_pair(rng)
        h = 1e-8 * length  # 1e-6·L leaves a 1 − O(1e-5) gap: the approach to ±½ is linear in h
        before = float(gli(a, b, c - h * n, d - h * n))
        after = float(gli(a, b, c + h * n, d + h * n))
        assert abs(abs(after - before) - 1.0) < 1e-6
        assert abs(before + after) < 1e-6  # ±½ on either side


def test_continuous_away_from_intersections():
    rng = np.random.default_rng(111)
    p = separated_pairs(rng, 400)
    step = rng.normal(size=p.shape)
    step *= 1e-7 / np.linalg.norm(step, axis=-1, keepdims=True)
    T0 = gli(*p.transpose(1, 0, 2))
    T1 = gli(*(p + step).transpose(1, 0, 2))
    assert np.max(np.abs(T1 - T0)) < 1e-6


# --------------------------------------------------------------------------------------------------
# linking numbers of closed polygons (sum of the writhe matrix)
# --------------------------------------------------------------------------------------------------

X, Y, Z = np.eye(3)


def test_hopf_link_has_linking_number_one():
    ring1 = circle([0, 0, 0], X, Y, 1.0, 16)
    ring2 = circle([1, 0, 0], X, Z, 1.0, 16)
    lk = linking_number(ring1, ring2)
    assert abs(abs(lk) - 1.0) < 1e-9
    assert abs(linking_number(ring1, ring2[::-1]) + lk) < 1e-9


def test_unlinked_rings_have_linking_number_zero():
    ring1 = circle([0, 0, 0], X, Y, 1.0, 16)
    ring2 = circle([3, 0, 0], X, Z, 1.0, 16)
    assert abs(linking_number(ring1, ring2)) < 1e-9
    # also when they interpenetrate each other's disk without linking
    ring3 = circle([0.5, 0, 0.05], X, Y, 0.3, 16)
    assert abs(linking_number(ring1, ring3)) < 1e-9


def test_coarse_and_perturbed_polygons_still_give_an_integer():
    rng = np.random.default_rng(112)
    for m in (5, 7, 16, 33):
        ring1 = circle([0, 0, 0], X, Y, 1.0, m) + rng.normal(scale=0.05, size=(m, 3))
        ring2 = circle([1, 0, 0], X, Z, 1.0, m + 2) + rng.normal(scale=0.05, size=(m + 2, 3))
        assert abs(abs(linking_number(ring1, ring2)) - 1.0) < 1e-9


def test_curve_winding_twice_through_a_ring_links_it_twice():
    core = circle([0, 0, 0], X, Y, 2.0, 48)
    coil = torus_curve(96, winds=2, phase=0.0)
    lk = linking_number(core, coil)
    assert abs(abs(lk) - 2.0) < 1e-9
    assert abs(linking_number(core[::-1], coil) + lk) < 1e-9


def test_torus_link_2_4_has_linking_number_two():
    first = torus_curve(80, winds=2, phase=0.0)
    second = torus_curve(80, winds=2, phase=np.pi)
    lk = linking_number(first, second)
    assert abs(abs(lk) - 2.0) < 1e-9
    assert abs(linking_number(first, second[::-1]) + lk) < 1e-9


# --------------------------------------------------------------------------------------------------
# gradient
# --------------------------------------------------------------------------------------------------


def test_gradient_matches_central_differences():
    rng = np.random.default_rng(113)
    pairs = np.concatenate([separated_pairs(rng, 40), random_pairs(rng, 40)])
    for p in pairs:
        analytic = gli_gradient(*p)
        numeric = numeric_gradient(p)
        scale = np.max(np.abs(analytic))
        assert np.max(np.abs(analytic - numeric)) <= 1e-6 * scale + 1e-9


def test_gradient_of_near_crossing_pair_matches_central_differences():
    rng = np.random.default_rng(114)
    for _ in range(10):
        a, b, c, d, n, length = crossing_pair(rng)
        p = np.array([a, b, c + 1e-2 * length * n, d + 1e-2 * length * n])
        analytic = gli_gradient(*p)
        numeric = numeric_gradient(p, h=1e-7)
        assert np.max(np.abs(analytic - numeric)) <= 1e-6 * np.max(np.abs(analytic))


def test_gradient_identities_translation_scale_rotation():
    rng = np.random.default_rng(115)
    p = random_pairs(rng, 2000) + rng.normal(scale=3.0, size=(1, 1, 3))
    _, g = gli_and_gradient(*p.transpose(1, 0, 2))
    assert g.shape == (2000, 4, 3)
    scale = np.max(np.abs(g), axis=(1, 2)) * np.max(np.linalg.norm(p, axis=-1), axis=1)
    translation = np.abs(g.sum(axis=1)).max(axis=1)
    dilation = np.abs(np.einsum("nki,nki->n", p, g))
    rotation = np.abs(np.cross(p, g).sum(axis=1)).max(axis=1)
    assert np.all(translation <= 1e-12 * scale / np.max(np.linalg.norm(p, axis=-1), axis=1) + 1e-15)
    assert np.all(dilation <= 1e-11 * scale)
    assert np.all(rotation <= 1e-11 * scale)


def test_value_from_gli_and_gradient_equals_gli():
    p = random_pairs(np.random.default_rng(116), 300)
    T, _ = gli_and_gradient(*p.transpose(1, 0, 2))
    np.testing.assert_array_equal(T, gli(*p.transpose(1, 0, 2)))


# --------------------------------------------------------------------------------------------------
# degenerate input: finite values, finite gradients, no warnings
# --------------------------------------------------------------------------------------------------


def degenerate_cases() -> dict[str, np.ndarray]:
    a = np.array([0.3, -0.2, 1.1])
    u = np.array([1.0, 0.5, -0.25])
    w = np.array([-0.2, 1.0, 0.7])
    return {
        "shared endpoint b=c": np.array([a, a + u, a + u, a + u + w]),
        "shared endpoint a=c": np.array([a, a + u, a, a + w]),
        "shared endpoint b=d": np.array([a, a + u, a + w, a + u]),
        "collinear overlapping": np.array([a, a + u, a + 0.5 * u, a + 2 * u]),
        "collinear disjoint": np.array([a, a + u, a + 2 * u, a + 3 * u]),
        "collinear opposite": np.array([a, a + u, a + 3 * u, a + 1.5 * u]),
        "zero-length first": np.array([a, a, a + w, a + u]),
        "zero-length both": np.array([a, a, a + w, a + w]),
        "all one point": np.array([a, a, a, a]),
        "identical": np.array([a, a + u, a, a + u]),
        "identical reversed": np.array([a, a + u, a + u, a]),
        "touching T-junction": np.array([a, a + u, a + 0.4 * u, a + 0.4 * u + w]),
        "endpoint on interior, out of plane": np.array([a, a + u, a + 0.4 * u, a + 0.4 * u + np.cross(u, w)]),
        "parallel coplanar": np.array([a, a + u, a + w, a + w + u]),
    }


@pytest.mark.parametrize("name", sorted(degenerate_cases()))
def test_degenerate_pairs_are_finite_zero_and_silent(name):
    p = degenerate_cases()[name]
    with warnings.catch_warnings(), np.errstate(all="raise"):
        warnings.simplefilter("error")
        T, g = gli_and_gradient(*p)
        T_swapped = gli(p[2], p[3], p[0], p[1])
    assert np.isfinite(T)
    assert np.all(np.isfinite(g))
    # all of these are coplanar (or lower-dimensional) and non-crossing, or touch: GLI 0
    assert abs(float(T)) < 1e-12
    assert abs(float(T_swapped)) < 1e-12


def test_exactly_crossing_pair_is_finite_and_silent():
    p = np.array([[-1.0, 0, 0], [1.0, 0, 0], [0, -1.0, 0], [0, 1.0, 0]])
    with warnings.catch_warnings(), np.errstate(all="raise"):
        warnings.simplefilter("error")
        T, g = gli_and_gradient(*p)
    assert np.isfinite(T) and abs(float(T)) <= 0.5
    assert np.all(np.isfinite(g))


def test_nearly_degenerate_pairs_are_finite():
    rng = np.random.default_rng(117)
    cases = np.array(list(degenerate_cases().values()))
    with warnings.catch_warnings(), np.errstate(divide="raise", invalid="raise", over="raise"):
        warnings.simplefilter("error")
        for eps in (1e-14, 1e-10, 1e-6):
            p = cases + rng.normal(scale=eps, size=cases.shape)
            T, g = gli_and_gradient(*p.transpose(1, 0, 2))
            assert np.all(np.isfinite(T)) and np.all(np.abs(T) <= 0.5)
            assert np.all(np.isfinite(g))


def test_degenerate_pairs_inside_a_writhe_matrix():
    # one chain against itself: the diagonal is identical segments, the off-diagonals share endpoints
    rng = np.random.default_rng(118)
    chain = np.cumsum(rng.normal(size=(8, 3)), axis=0)
    seg = polygon_segments(chain)[:-1]
    with warnings.catch_warnings(), np.errstate(all="raise"):
        warnings.simplefilter("error")
        T, g = writhe_matrix_and_gradient(seg, seg)
    assert np.all(np.isfinite(g))
    np.testing.assert_allclose(np.diag(T), 0.0, atol=1e-12)
    np.testing.assert_allclose(np.diag(T, 1), 0.0, atol=1e-12)
    np.testing.assert_allclose(T, T.T, atol=1e-14)


# --------------------------------------------------------------------------------------------------
# writhe matrix gradient and ∂T/∂q
# --------------------------------------------------------------------------------------------------


def test_writhe_matrix_gradient_is_the_pairwise_gradient():
    rng = np.random.default_rng(119)
    s1 = rng.normal(size=(5, 2, 3))
    s2 = rng.normal(size=(7, 2, 3))
    T, g = writhe_matrix_and_gradient(s1, s2)
    assert g.shape == (5, 7, 4, 3)
    np.testing.assert_array_equal(T, writhe_matrix(s1, s2))
    for i in range(5):
        for j in range(7):
            pair = gli_gradient(s1[i, 0], s1[i, 1], s2[j, 0], s2[j, 1])
            np.testing.assert_allclose(g[i, j], pair, atol=1e-14)


def affine_bodies(rng: np.random.Generator, n1=6, n2=5, dof1=7, dof2=4):
    """Endpoints P(q) = P0 + A q for two bodies, so the endpoint Jacobians are exactly A."""
    P10 = rng.normal(size=(n1, 2, 3))
    P20 = rng.normal(size=(n2, 2, 3)) + np.array([0.3, 0.0, 0.0])
    A1 = rng.normal(scale=0.3, size=(n1, 2, 3, dof1))
    A2 = rng.normal(scale=0.3, size=(n2, 2, 3, dof2))
    return P10, P20, A1, A2


def test_writhe_jacobian_matches_finite_differences():
    rng = np.random.default_rng(120)
    P10, P20, A1, A2 = affine_bodies(rng)
    q1 = rng.normal(scale=0.1, size=A1.shape[-1])
    q2 = rng.normal(scale=0.1, size=A2.shape[-1])

    def t_of(q1, q2):
        return writhe_matrix(P10 + A1 @ q1, P20 + A2 @ q2)

    res = writhe_jacobian(P10 + A1 @ q1, P20 + A2 @ q2, A1, A2)
    assert isinstance(res, WritheJacobian)
    np.testing.assert_array_equal(res.T, t_of(q1, q2))
    h = 1e-6
    num1 = np.stack([(t_of(q1 + h * e, q2) - t_of(q1 - h * e, q2)) / (2 * h) for e in np.eye(q1.size)], -1)
    num2 = np.stack([(t_of(q1, q2 + h * e) - t_of(q1, q2 - h * e)) / (2 * h) for e in np.eye(q2.size)], -1)
    assert res.dT_dq1.shape == num1.shape == (6, 5, 7)
    assert res.dT_dq2.shape == num2.shape == (6, 5, 4)
    np.testing.assert_allclose(res.dT_dq1, num1, atol=1e-7 * np.max(np.abs(num1)))
    np.testing.assert_allclose(res.dT_dq2, num2, atol=1e-7 * np.max(np.abs(num2)))


def test_writhe_jacobian_sides_are_optional():
    rng = np.random.default_rng(121)
    P10, P20, A1, A2 = affine_bodies(rng)
    both = writhe_jacobian(P10, P20, A1, A2)
    only1 = writhe_jacobian(P10, P20, jac1=A1)
    only2 = writhe_jacobian(P10, P20, jac2=A2)
    neither = writhe_jacobian(P10, P20)
    assert only1.dT_dq2 is None and only2.dT_dq1 is None
    assert neither.dT_dq1 is None and neither.dT_dq2 is None
    np.testing.assert_array_equal(only1.dT_dq1, both.dT_dq1)
    np.testing.assert_array_equal(only2.dT_dq2, both.dT_dq2)
    np.testing.assert_array_equal(neither.T, both.T)


def test_writhe_jacobian_of_a_common_rigid_motion_cancels():
    # q = (translation t, small rotation ω about o) applied to both bodies: T is invariant, so
    # ∂T/∂q1 + ∂T/∂q2 = 0 when both bodies carry the same rigid-motion Jacobian [I | −[p − o]×].
    rng = np.random.default_rng(122)
    P10, P20, _, _ = affine_bodies(rng)
    o = rng.normal(size=3)

    def rigid_jacobian(P):
        r = P - o
        J = np.zeros((*P.shape, 6))
        J[..., :3] = np.eye(3)
        J[..., 3:] = np.moveaxis(np.cross(np.eye(3)[:, None, None, :], r), 0, -1)  # ∂(ω × r)/∂ω_k = e_k × r
        return J

    res = writhe_jacobian(P10, P20, rigid_jacobian(P10), rigid_jacobian(P20))
    assert np.max(np.abs(res.dT_dq1)) > 1e-2
    assert np.max(np.abs(res.dT_dq1 + res.dT_dq2)) < 1e-12


def test_input_validation():
    rng = np.random.default_rng(123)
    s1 = rng.normal(size=(4, 2, 3))
    s2 = rng.normal(size=(3, 2, 3))
    with pytest.raises(ValueError, match="shape"):
        gli(np.zeros(2), np.ones(2), np.zeros(2), np.ones(2))
    with pytest.raises(ValueError, match="seg1"):
        writhe_matrix(s1.reshape(4, 6), s2)
    with pytest.raises(ValueError, match="seg2"):
        writhe_matrix_and_gradient(s1, s2[:, :1])
    with pytest.raises(ValueError, match="jac1"):
        writhe_jacobian(s1, s2, jac1=np.zeros((3, 2, 3, 5)))
    with pytest.raises(ValueError, match="jac2"):
        writhe_jacobian(s1, s2, jac2=np.zeros((3, 2, 5)))


def test_empty_chains_give_empty_matrices():
    s = np.random.default_rng(124).normal(size=(3, 2, 3))
    assert writhe_matrix(np.zeros((0, 2, 3)), s).shape == (0, 3)
    T, g = writhe_matrix_and_gradient(s, np.zeros((0, 2, 3)))
    assert T.shape == (3, 0) and g.shape == (3, 0, 4, 3)
