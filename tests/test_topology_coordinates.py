"""Topology coordinates of a writhe matrix (docs/topology.md §4) and the desired writhe matrix (eq. 3–4, §5)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from topowrestle.topology import (
    TopologyCoordinates,
    base_writhe_matrix,
    desired_writhe_matrix,
    topology_coordinates,
)

pytestmark = pytest.mark.unit

QUARTER = math.pi / 4

# --------------------------------------------------------------------------------------------------
# topology_coordinates
# --------------------------------------------------------------------------------------------------


def test_result_is_a_frozen_dataclass_of_floats():
    tc = topology_coordinates(np.eye(3))
    assert isinstance(tc, TopologyCoordinates)
    assert isinstance(tc.writhe, float) and isinstance(tc.density, float)
    assert isinstance(tc.center, tuple) and len(tc.center) == 2
    with pytest.raises(dataclasses.FrozenInstanceError):
        tc.writhe = 1.0  # type: ignore[misc]


def test_writhe_is_the_sum_of_the_matrix():
    T = np.random.default_rng(201).normal(size=(7, 5))
    assert topology_coordinates(T).writhe == pytest.approx(T.sum(), abs=1e-14)


@pytest.mark.parametrize(("n1", "n2", "j"), [(5, 5, 2), (6, 4, 0), (9, 7, 6), (3, 8, 5)])
def test_single_column_has_density_plus_quarter_pi(n1, n2, j):
    T = np.zeros((n1, n2))
    T[:, j] = np.random.default_rng(202).uniform(0.1, 1.0, n1)
    assert topology_coordinates(T).density == pytest.approx(QUARTER, abs=1e-9)


@pytest.mark.parametrize(("n1", "n2", "i"), [(5, 5, 2), (4, 6, 0), (7, 9, 6), (8, 3, 5)])
def test_single_row_has_density_minus_quarter_pi(n1, n2, i):
    T = np.zeros((n1, n2))
    T[i, :] = np.random.default_rng(203).uniform(0.1, 1.0, n2)
    assert topology_coordinates(T).density == pytest.approx(-QUARTER, abs=1e-9)


@pytest.mark.parametrize("n", [2, 3, 6, 11])
def test_diagonal_and_anti_diagonal_have_density_zero(n):
    assert topology_coordinates(np.eye(n)).density == pytest.approx(0.0, abs=1e-9)
    assert topology_coordinates(np.fliplr(np.eye(n))).density == pytest.approx(0.0, abs=1e-9)
    assert topology_coordinates(-0.3 * np.eye(n)).density == pytest.approx(0.0, abs=1e-9)


def test_density_of_intermediate_tilts_lies_between():
    # a band between the column and the diagonal measures between 0 and π/4
    T = np.zeros((9, 9))
    for i in range(9):
        T[i, 2 + i // 2] = 1.0
    d = topology_coordinates(T).density
    assert 0.1 < d < QUARTER - 0.1


@pytest.mark.parametrize(("n1", "n2"), [(1, 1), (4, 4), (5, 3), (2, 9)])
def test_center_of_a_single_cell(n1, n2):
    for i in range(n1):
        for j in range(n2):
            T = np.zeros((n1, n2))
            T[i, j] = -0.7
            tc = topology_coordinates(T)
            assert tc.center[0] == pytest.approx((i + 0.5) / n1 - 0.5, abs=1e-12)
            assert tc.center[1] == pytest.approx((j + 0.5) / n2 - 0.5, abs=1e-12)
            assert tc.density == 0.0  # a single cell is isotropic
            assert tc.writhe == pytest.approx(-0.7, abs=1e-15)


def test_isotropic_spread_has_density_zero():
    assert topology_coordinates(np.ones((6, 6))).density == 0.0
    plus = np.zeros((5, 5))
    plus[2, :] = 1.0
    plus[:, 2] = 1.0
    assert topology_coordinates(plus).density == 0.0


def test_untangled_matrix_has_zero_center_and_density():
    for T in (np.zeros((4, 6)), np.full((3, 3), 1e-15)):
        tc = topology_coordinates(T)
        assert tc.center == (0.0, 0.0)
        assert tc.density == 0.0
        assert tc.writhe == pytest.approx(T.sum(), abs=1e-20)


def test_sign_of_entries_does_not_move_center_or_density():
    T = np.random.default_rng(204).normal(size=(6, 8))
    a = topology_coordinates(T)
    b = topology_coordinates(np.abs(T))
    c = topology_coordinates(-T)
    assert a.center == pytest.approx(b.center, abs=1e-14)
    assert a.density == pytest.approx(b.density, abs=1e-14)
    assert c.writhe == pytest.approx(-a.writhe, abs=1e-14)
    assert c.density == pytest.approx(a.density, abs=1e-14)


def test_transposing_swaps_center_and_negates_density():
    # exchanging the roles of S1 and S2 (rows ↔ columns) swaps c1, c2 and mirrors d
    rng = np.random.default_rng(205)
    for _ in range(20):
        T = rng.normal(size=(rng.integers(2, 9), rng.integers(2, 9)))
        a = topology_coordinates(T)
        b = topology_coordinates(T.T)
        assert b.center == pytest.approx(a.center[::-1], abs=1e-12)
        assert b.density == pytest.approx(-a.density, abs=1e-9)
        assert -QUARTER <= a.density <= QUARTER


@pytest.mark.parametrize(
    "bad", [np.zeros(4), np.zeros((0, 3)), np.zeros((2, 2, 2)), [[1.0, np.nan]], [[np.inf]]]
)
def test_invalid_writhe_matrix_raises(bad):
    with pytest.raises(ValueError):
        topology_coordinates(bad)


# --------------------------------------------------------------------------------------------------
# base matrix I (eq. 4) and desired writhe matrix T_d (eq. 3)
# --------------------------------------------------------------------------------------------------


def test_base_matrix_small_cases_by_hand():
    np.testing.assert_array_equal(base_writhe_matrix(2, 3), [[0, 0.5, 0], [0, 0.5, 0]])
    np.testing.assert_array_equal(base_writhe_matrix(2, 4), [[0, 0.25, 0.25, 0], [0, 0.25, 0.25, 0]])
    np.testing.assert_array_equal(base_writhe_matrix(3, 1), [[1 / 3], [1 / 3], [1 / 3]])
    np.testing.assert_array_equal(base_writhe_matrix(1, 2), [[0.5, 0.5]])


@pytest.mark.parametrize("n1", [1, 2, 3, 4, 7, 10, 20])
@pytest.mark.parametrize("n2", [1, 2, 3, 4, 5, 8, 11, 20])
def test_desired_matrix_at_base_coordinates_is_eq4(n1, n2):
    T = desired_writhe_matrix(n1, n2, 1.0, (0.0, 0.0), QUARTER)
    base = base_writhe_matrix(n1, n2)
    assert base.sum() == pytest.approx(1.0, abs=1e-15)
    np.testing.assert_allclose(T, base, rtol=0, atol=1e-12)


def test_desired_matrix_sums_to_the_writhe():
    rng = np.random.default_rng(206)
    nonzero = 0
    for _ in range(500):
        n1, n2 = rng.integers(1, 15, size=2)
        w = rng.normal(scale=2.0)
        c = rng.uniform(-0.7, 0.7, size=2)
        d = rng.uniform(-QUARTER, QUARTER)
        T = desired_writhe_matrix(int(n1), int(n2), w, (c[0], c[1]), d)
        assert T.shape == (n1, n2)
        if np.any(T):
            nonzero += 1
            assert T.sum() == pytest.approx(w, abs=1e-12 * max(1.0, abs(w)))
            assert np.all(T * np.sign(w) >= 0)  # a single-signed twist
        else:  # every point of the rotated line left the unit square
            assert max(abs(c[0]), abs(c[1])) > 0.5 - 1e-12
    assert nonzero > 400


def test_mass_pushed_out_of_the_square_gives_zeros():
    np.testing.assert_array_equal(desired_writhe_matrix(6, 6, 1.0, (1.2, 0.0), QUARTER), 0.0)
    # at d = 0 the line spans u ∈ ½ ± ½·cos(π/4): c2 = −0.9 moves all of it below u = 0
    np.testing.assert_array_equal(desired_writhe_matrix(6, 6, 1.0, (0.0, -0.9), 0.0), 0.0)
    assert np.any(desired_writhe_matrix(6, 6, 1.0, (0.0, -0.8), 0.0))


@pytest.mark.parametrize("n", [4, 5, 6, 8, 10, 12, 20])
def test_round_trip_recovers_writhe_and_density_square(n):
    for d in np.linspace(-QUARTER, QUARTER, 41):
        T = desired_writhe_matrix(n, n, 1.7, (0.0, 0.0), d)
        tc = topology_coordinates(T)
        assert tc.writhe == pytest.approx(1.7, abs=1e-12)
        assert abs(tc.density - d) < 0.05
        assert tc.center == pytest.approx((0.0, 0.0), abs=1e-9)


@pytest.mark.parametrize(("n1", "n2"), [(5, 20), (20, 5), (6, 9), (12, 7), (5, 5)])
def test_round_trip_recovers_density_rectangular(n1, n2):
    for d in np.linspace(-QUARTER, QUARTER, 41):
        tc = topology_coordinates(desired_writhe_matrix(n1, n2, -0.6, (0.0, 0.0), d))
        assert tc.writhe == pytest.approx(-0.6, abs=1e-12)
        assert abs(tc.density - d) < 0.05


@pytest.mark.parametrize("n1", [4, 6, 10, 20, 30])
def test_translating_along_the_line_pushes_mass_out(n1):
    # docs/topology.md §5: d = π/4, c1 = 0.2 measures back as c1 ≈ 0.09 (the part beyond the border is dropped)
    tc = topology_coordinates(desired_writhe_matrix(n1, 7, 1.0, (0.2, 0.0), QUARTER))
    assert tc.center[0] == pytest.approx(0.09, abs=0.02)
    assert tc.center[1] == pytest.approx(0.0, abs=1e-12)
    assert tc.writhe == pytest.approx(1.0, abs=1e-12)


def test_translating_across_the_line_moves_the_column():
    T = desired_writhe_matrix(6, 10, 1.0, (0.0, 0.35), QUARTER)
    np.testing.assert_allclose(T.sum(axis=0), np.eye(10)[8], atol=1e-12)  # u = 0.85: centre of column 8
    assert topology_coordinates(T).center[1] == pytest.approx(0.35, abs=1e-12)
    halfway = desired_writhe_matrix(6, 10, 1.0, (0.0, 0.3), QUARTER)  # u = 0.8: between columns 7, 8
    np.testing.assert_allclose(halfway.sum(axis=0)[7:9], [0.5, 0.5], atol=1e-12)


@pytest.mark.parametrize("n", [3, 6, 7])
def test_density_minus_quarter_pi_is_a_row(n):
    # exact for square matrices only: K = 8·n1 points give 8 per cell along a column of n1 cells
    T = desired_writhe_matrix(n, n, 1.0, (0.0, 0.0), -QUARTER)
    np.testing.assert_allclose(T, base_writhe_matrix(n, n).T, atol=1e-12)


def test_single_cell_matrix():
    np.testing.assert_allclose(desired_writhe_matrix(1, 1, -0.8, (0.1, -0.2), 0.3), [[-0.8]], atol=1e-15)


@pytest.mark.parametrize(
    "args",
    [
        (0, 4, 1.0, (0, 0), 0.0),
        (4, -1, 1.0, (0, 0), 0.0),
        (2.5, 4, 1.0, (0, 0), 0.0),
        (True, 4, 1.0, (0, 0), 0.0),
        ("3", 4, 1.0, (0, 0), 0.0),
        (4, 4, math.nan, (0, 0), 0.0),
        (4, 4, math.inf, (0, 0), 0.0),
        (4, 4, "1", (0, 0), 0.0),
        (4, 4, 1.0, (0, 0, 0), 0.0),
        (4, 4, 1.0, 0.0, 0.0),
        (4, 4, 1.0, (math.nan, 0), 0.0),
        (4, 4, 1.0, (0, 0), -math.inf),
        (4, 4, 1.0, (0, 0), None),
    ],
)
def test_invalid_desired_arguments_raise(args):
    with pytest.raises(ValueError):
        desired_writhe_matrix(*args)


@pytest.mark.parametrize("args", [(0, 3), (3, 0), (1.5, 2), (2, None)])
def test_invalid_base_arguments_raise(args):
    with pytest.raises(ValueError):
        base_writhe_matrix(*args)


def test_numpy_scalars_are_accepted():
    center = np.array([0.0, 0.1])
    T = desired_writhe_matrix(np.int64(5), np.int32(4), np.float64(0.5), center, np.float32(0.2))
    assert T.shape == (5, 4)
    assert T.sum() == pytest.approx(0.5, abs=1e-12)


def reference_desired(n1, n2, w, c, d):
    """Spec §3 step by step, one point at a time (slow, literal)."""
    K = 8 * n1
    grid = np.zeros((n1, n2))
    alpha = d - QUARTER
    for k in range(1, K + 1):
        u, v = 0.5, (k - 0.5) / K
        # rotate counter-clockwise about (½, ½) in the (u, v) plane
        du, dv = u - 0.5, v - 0.5
        cs, sn = math.cos(alpha), math.sin(alpha)
        u, v = 0.5 + du * cs - dv * sn, 0.5 + du * sn + dv * cs
        u, v = u + c[1], v + c[0]
        if not (0.0 <= u <= 1.0 and 0.0 <= v <= 1.0):
            continue
        fu = min(max(u * n2 - 0.5, 0.0), n2 - 1.0)
        fv = min(max(v * n1 - 0.5, 0.0), n1 - 1.0)
        for i in range(n1):
            for j in range(n2):
                grid[i, j] += max(0.0, 1 - abs(fv - i)) * max(0.0, 1 - abs(fu - j))
    return grid * (w / grid.sum()) if grid.sum() > 0 else grid


def test_desired_matrix_matches_a_literal_reference():
    rng = np.random.default_rng(207)
    for _ in range(60):
        n1, n2 = (int(x) for x in rng.integers(1, 9, size=2))
        w = rng.normal()
        c = tuple(rng.uniform(-0.4, 0.4, size=2))
        d = rng.uniform(-QUARTER, QUARTER)
        expected = reference_desired(n1, n2, w, c, d)
        np.testing.assert_allclose(desired_writhe_matrix(n1, n2, w, c, d), expected, atol=1e-12)


@pytest.mark.parametrize("n", [5, 8])
def test_density_zero_is_the_main_diagonal(n):
    # counter-clockwise rotation of the centre column by −π/4 runs from (0, 0) to (1, 1): i = j
    T = desired_writhe_matrix(n, n, 1.0, (0.0, 0.0), 0.0)
    np.testing.assert_allclose(T, T.T, atol=1e-12)
    assert np.trace(T) > 0.5
    assert np.trace(np.fliplr(T)) < 0.25
