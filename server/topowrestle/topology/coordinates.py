"""Topology coordinates (writhe, center, density) of a writhe matrix, and the desired writhe matrix.

Paper §4.1–4.2: the writhe w is eq. (2), the sum of the writhe matrix; center and density are not
given as formulas in the paper, so this module follows ``docs/topology.md`` §4 (a
moment definition pinned by eq. 3–4), and builds the desired matrix T_d = S(Tr(R(I, d − π/4), c), w)
of eq. (3) from the base matrix I of eq. (4) exactly as in §5 of that page.

Matrix convention (both directions)
-----------------------------------
A writhe matrix has shape (n1, n2): row i ↔ segment i of chain S1, column j ↔ segment j of S2, chains
oriented root → end effector. Cells are mapped to the unit square (u, v) by their centres,
``v_i = (i + ½)/n1`` (along S1, rows) and ``u_j = (j + ½)/n2`` (along S2, columns), i, j 0-based.
All coordinates are dimensionless: w in "crossings", c ∈ (−½, ½)² as a fraction of each chain's
length (c1 along S1, c2 along S2), d an angle in radians in [−π/4, π/4]:
d = +π/4 one column (S1 wraps around one spot of a straight S2, the paper's I), d = 0 the diagonal
(both twist around each other), d = −π/4 one row (S2 wraps around S1).
"""

from __future__ import annotations

import math
import numbers
import operator
from collections.abc import Iterable
from dataclasses import dataclass
from typing import cast

import numpy as np
from numpy.typing import ArrayLike

from topowrestle import kernels

__all__ = ["TopologyCoordinates", "base_writhe_matrix", "desired_writhe_matrix", "topology_coordinates",
           "topology_coordinates_and_gradient"]

#: Total |T| at or below which a matrix counts as untangled (M ≈ 0 in docs/topology.md §4): center and density 0.
MASS_EPS = 1e-12
#: Relative size of the second-moment anisotropy below which the spread is isotropic (density 0).
ISOTROPY_EPS = 1e-9
#: Total second moment (unit-square units) at or below which |T| sits in a single cell: rounding noise
#: of order 1e-33 would otherwise decide the principal axis (any real spread is ≥ ~1e-14).
SPREAD_EPS = 1e-20
#: Point masses per row of I when rotating it (docs/topology.md §5: K = 8·n1).
POINTS_PER_ROW = 8


@dataclass(frozen=True)
class TopologyCoordinates:
    """Topology coordinates of a writhe matrix (paper §4.1; definitions of docs/topology.md §4).

    ``writhe`` w = ΣT (eq. 2); ``center`` (c1, c2): mass centre of |T| along S1 (rows) and S2
    (columns), each in (−½, ½); ``density`` d ∈ [−π/4, π/4] rad. Dimensionless.
    """

    writhe: float
    center: tuple[float, float]
    density: float


def _as_writhe_matrix(T: ArrayLike) -> np.ndarray:
    arr = np.asarray(T, dtype=float)
    if arr.ndim != 2 or arr.size == 0:
        raise ValueError(f"a writhe matrix must be a non-empty 2-D array, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError("a writhe matrix must be finite")
    return arr


def topology_coordinates(T: ArrayLike) -> TopologyCoordinates:
    """Writhe, center and density of a writhe matrix T (n1, n2), docs/topology.md §4.

    With m = |T|, M = Σm: ``c1 = Σ m v / M − ½``, ``c2 = Σ m u / M − ½``; the second central moments
    μuu, μvv, μuv of m over the cell centres give the principal-axis angle
    ``θ = ½ atan2(2 μuv, μuu − μvv)`` (measured from the u axis, i.e. along a row), folded onto
    [0, π/2] (an anti-diagonal counts as a diagonal), and ``d = θ − π/4``. If M ≈ 0, c = (0, 0) and
    d = 0; if the spread is isotropic (μuu ≈ μvv and μuv ≈ 0, e.g. a single cell), d = 0.
    """
    arr = _as_writhe_matrix(T)
    if kernels.compiled():  # the same sums in one compiled pass
        from topowrestle.topology._td_kernels import moments

        writhe, mass, v_bar, u_bar, mu_uu, mu_vv, mu_uv = moments(np.ascontiguousarray(arr))
        if mass <= MASS_EPS:
            return TopologyCoordinates(writhe, (0.0, 0.0), 0.0)
        return _from_moments(writhe, v_bar, u_bar, mu_uu, mu_vv, mu_uv)
    n1, n2 = arr.shape
    writhe = float(arr.sum())
    m = np.abs(arr)
    mass = float(m.sum())
    if mass <= MASS_EPS:
        return TopologyCoordinates(writhe, (0.0, 0.0), 0.0)
    v, u = _cell_centres(n1), _cell_centres(n2)
    rows = m.sum(axis=1)
    cols = m.sum(axis=0)
    v_bar = float(rows @ v) / mass
    u_bar = float(cols @ u) / mass
    dv = v - v_bar
    du = u - u_bar
    # central moments (raw moments minus the mean² would cancel: a single cell must give exactly 0)
    mu_uu = float(cols @ (du * du)) / mass
    mu_vv = float(rows @ (dv * dv)) / mass
    mu_uv = float(dv @ m @ du) / mass
    return _from_moments(writhe, v_bar, u_bar, mu_uu, mu_vv, mu_uv)


def _from_moments(writhe: float, v_bar: float, u_bar: float, mu_uu: float, mu_vv: float,
                  mu_uv: float) -> TopologyCoordinates:
    """Center and density from the mass centre and the central second moments (spec §2)."""
    spread = mu_uu + mu_vv
    if spread <= SPREAD_EPS or math.hypot(mu_uu - mu_vv, 2.0 * mu_uv) <= ISOTROPY_EPS * spread:
        density = 0.0
    else:
        theta = 0.5 * math.atan2(2.0 * mu_uv, mu_uu - mu_vv)
        density = abs(theta) - math.pi / 4  # fold θ < 0 onto −θ (docs/topology.md §4)
    return TopologyCoordinates(writhe, (v_bar - 0.5, u_bar - 0.5), density)


def _cell_centres(n: int) -> np.ndarray:
    """(i + ½)/n for i < n: the unit-square coordinates of n cells (cached, read-only)."""
    centres = _CELL_CENTRES.get(n)
    if centres is None:
        centres = (np.arange(n) + 0.5) / n
        centres.setflags(write=False)
        _CELL_CENTRES[n] = centres
    return centres


_CELL_CENTRES: dict[int, np.ndarray] = {}


def _check_size(n: object, name: str) -> int:
    if isinstance(n, bool):
        raise ValueError(f"{name} must be an integer ≥ 1, got {n!r}")
    try:
        value = operator.index(n)  # type: ignore[arg-type]  # (anything else: TypeError, caught)
    except TypeError:
        raise ValueError(f"{name} must be an integer ≥ 1, got {n!r}") from None
    if value < 1:
        raise ValueError(f"{name} must be an integer ≥ 1, got {value}")
    return value


def _check_real(x: object, name: str) -> float:
    if isinstance(x, np.ndarray) and x.ndim == 0:
        x = x.item()
    # numbers.Real covers Python and numpy ints and floats; strings, None, bool and complex are refused
    if isinstance(x, bool) or not isinstance(x, numbers.Real):
        raise ValueError(f"{name} must be a finite real number, got {x!r}")
    value = float(x)
    if not math.isfinite(value):
        raise ValueError(f"{name} must be a finite real number, got {value}")
    return value


def base_writhe_matrix(n1: int, n2: int) -> np.ndarray:
    """The paper's base matrix I (n1, n2), eq. (4): total 1 spread evenly down the centre column.

    n2 odd: 1/n1 in column (n2 + 1)/2 (1-based); n2 even: 1/(2 n1) in columns n2/2 and n2/2 + 1.
    """
    n1 = _check_size(n1, "n1")
    n2 = _check_size(n2, "n2")
    out = np.zeros((n1, n2))
    if n2 % 2:
        out[:, n2 // 2] = 1.0 / n1
    else:
        out[:, n2 // 2 - 1 : n2 // 2 + 1] = 0.5 / n1
    return out


def desired_writhe_matrix(n1: int, n2: int, writhe: float, center: ArrayLike, density: float) -> np.ndarray:
    """Desired writhe matrix T_d (n1, n2) = S(Tr(R(I, d − π/4), c), w), paper eq. (3), docs/topology.md §5.

    1. I (eq. 4) as K = 8·n1 point masses on the centre column of the unit square: u = ½,
       v_k = (k − ½)/K, k = 1..K.
    2. R: rotate each point by α = d − π/4 counter-clockwise about (½, ½) in the (u, v) plane.
    3. Tr: u += c2, v += c1 (``center = (c1, c2)``, as returned by :func:`topology_coordinates`).
    4. Drop points outside the closed unit square; splat the rest bilinearly onto the cell centres
       (fractional indices u·n2 − ½ and v·n1 − ½, clamped to the border cells).
    5. S: scale so that ΣT_d = w; if every point left the square, T_d = 0.

    At (w, c, d) = (1, (0, 0), π/4) this is exactly :func:`base_writhe_matrix` (each row receives
    exactly 8 points' worth of weight). Raises ValueError for n1, n2 not integers ≥ 1 or non-finite
    w, c, d.
    """
    n1 = _check_size(n1, "n1")
    n2 = _check_size(n2, "n2")
    w = _check_real(writhe, "writhe")
    try:
        c1_in, c2_in = cast(Iterable[object], center)  # (anything but a pair: TypeError or ValueError)
    except (TypeError, ValueError):
        raise ValueError(f"center must be a pair (c1, c2), got {center!r}") from None
    c1 = _check_real(c1_in, "center[0]")
    c2 = _check_real(c2_in, "center[1]")
    d = _check_real(density, "density")

    return _desired(n1, n2, w, c1, c2, d)


class _SplatTables:
    """Constants of T_d for one shape (n1, n2), built once: rows are (u, v) throughout."""

    def __init__(self, n1: int, n2: int) -> None:
        k = POINTS_PER_ROW * n1
        self.offsets = (np.arange(k) + 0.5) / k - 0.5  # v_k − ½ of I's point masses (docs/topology.md §5)
        self.scale = np.array([[n2], [n1]], float)
        self.last = np.array([[n2 - 1.0], [n1 - 1.0]])
        # The lower neighbour is kept one short of the last cell so the upper one exists (for n = 1
        # both fractions are 0 and the upper neighbour, a padding cell, gets zero weight).
        self.lower_max = np.array([[max(n2 - 2, 0)], [max(n1 - 2, 0)]])
        self.width = n2 + 1  # padded grid (n1 + 1, n2 + 1), cropped afterwards
        self.corners = np.array([[0], [1], [self.width], [self.width + 1]])
        self.size = (n1 + 1) * self.width


_SPLAT_TABLES: dict[tuple[int, int], _SplatTables] = {}


def _desired(n1: int, n2: int, w: float, c1: float, c2: float, d: float) -> np.ndarray:
    """:func:`desired_writhe_matrix` without argument checks, for callers whose values are known
    valid (the control tasks, every tick: written for few numpy calls, each of which costs µs)."""
    if kernels.compiled():  # the same splat, one compiled loop over the points
        from topowrestle.topology._td_kernels import desired

        return desired(n1, n2, w, c1, c2, d, POINTS_PER_ROW)
    tables = _SPLAT_TABLES.get((n1, n2))
    if tables is None:
        tables = _SPLAT_TABLES[(n1, n2)] = _SplatTables(n1, n2)
    alpha = d - math.pi / 4
    # The points start at u = ½, so the rotation about (½, ½) reduces to an outer product.
    pts = np.empty((2, len(tables.offsets)))
    np.multiply(tables.offsets, -math.sin(alpha), out=pts[0])
    pts[0] += 0.5 + c2
    np.multiply(tables.offsets, math.cos(alpha), out=pts[1])
    pts[1] += 0.5 + c1
    inside = np.abs(pts - 0.5) <= 0.5  # in the closed unit square
    keep = inside[0] & inside[1]
    f = pts[:, keep]
    if f.shape[1] == 0:
        return np.zeros((n1, n2))
    f *= tables.scale  # fractional cell indices, clamped to the border cells
    f -= 0.5
    np.maximum(f, 0.0, out=f)
    np.minimum(f, tables.last, out=f)
    low = np.minimum(f.astype(np.intp), tables.lower_max)
    both = np.empty((2, *f.shape))  # (lower, upper) neighbour weights along u and v
    np.subtract(f, low, out=both[1])
    np.subtract(1.0, both[1], out=both[0])
    weight = both[:, None, 1] * both[None, :, 0]  # rows: corners 0, 1, width, width + 1
    index = low[1] * tables.width
    index += low[0]
    grid = np.bincount((index + tables.corners).ravel(), weight.ravel(), minlength=tables.size)
    grid = grid.reshape(n1 + 1, tables.width)[:n1, :n2]
    total = grid.sum()
    if total <= 0.0:
        return np.zeros((n1, n2))
    grid *= w / total
    return grid


def topology_coordinates_and_gradient(T: ArrayLike) -> tuple[TopologyCoordinates, np.ndarray, float]:
    """:func:`topology_coordinates` of T (n1, n2) with the derivative of (c1, c2, d) w.r.t. every T_ij.

    Returns ``(coordinates, gradient, anisotropy)``: ``gradient`` (3, n1, n2) holds ∂c1/∂T, ∂c2/∂T and
    ∂d/∂T (the writhe's is 1 everywhere); ``anisotropy`` ∈ [0, 1] is √((μuu − μvv)² + 4μuv²) / (μuu + μvv),
    1 for a line of cells, 0 where the spread is isotropic and the density undefined (there its
    derivative is large and meaningless, so callers weigh density rows by it).

    With m = |T|, s = sign T and M = Σm (spec §2), differentiating the moments (the terms through the
    means vanish because Σ m (u − ū) = Σ m (v − v̄) = 0):
    ``∂c1/∂m_ij = (v_i − v̄)/M``, ``∂c2/∂m_ij = (u_j − ū)/M``,
    ``∂μab/∂m_ij = ((a − ā)(b − b̄) − μab)/M`` for a, b ∈ {u, v},
    ``∂θ = ½ (X ∂Y − Y ∂X)/(X² + Y²)`` with X = μuu − μvv, Y = 2μuv, ``∂d = sign(θ) ∂θ`` (the fold),
    and ∂/∂T_ij = s_ij ∂/∂m_ij. Where M ≈ 0 the gradient is 0 (center and density are defined as 0);
    where the spread is isotropic the density's row is 0.
    """
    return _coordinates_and_gradient(_as_writhe_matrix(T))


def _coordinates_and_gradient(arr: np.ndarray) -> tuple[TopologyCoordinates, np.ndarray, float]:
    """:func:`topology_coordinates_and_gradient` without argument checks (the control task's per-tick
    call): the moments are computed once, for the coordinates and their derivative alike."""
    n1, n2 = arr.shape
    writhe = float(arr.sum())
    gradient = np.zeros((3, n1, n2))
    m = np.abs(arr)
    mass = float(m.sum())
    if mass <= MASS_EPS:
        return TopologyCoordinates(writhe, (0.0, 0.0), 0.0), gradient, 0.0
    v, u = _cell_centres(n1), _cell_centres(n2)
    rows, cols = m.sum(axis=1), m.sum(axis=0)
    v_bar, u_bar = float(rows @ v) / mass, float(cols @ u) / mass
    dv, du = v - v_bar, u - u_bar  # v_i − v̄ (rows), u_j − ū (columns)
    du2, dv2 = du * du, dv * dv
    mu_uu, mu_vv = float(cols @ du2) / mass, float(rows @ dv2) / mass
    mu_uv = float(dv @ m @ du) / mass
    sign = np.sign(arr) / mass
    gradient[0] = dv[:, None] * sign
    gradient[1] = du[None, :] * sign
    X, Y = mu_uu - mu_vv, 2.0 * mu_uv
    r2, spread = X * X + Y * Y, mu_uu + mu_vv
    center = (v_bar - 0.5, u_bar - 0.5)
    if spread <= SPREAD_EPS or math.sqrt(r2) <= ISOTROPY_EPS * spread:
        return TopologyCoordinates(writhe, center, 0.0), gradient, 0.0
    theta = 0.5 * math.atan2(Y, X)
    fold = 1.0 if theta >= 0.0 else -1.0
    # ∂θ/∂m_ij · M = ½ (X (2 (dv_i du_j − μuv)) − Y (du_j² − dv_i² − X)) / r², the constant terms
    # (−2Xμuv + YX) included
    dtheta = np.multiply.outer(dv, du)
    dtheta *= X
    dtheta -= 0.5 * Y * (du2[None, :] - dv2[:, None])
    dtheta += 0.5 * Y * X - X * mu_uv
    gradient[2] = dtheta * sign * (fold / r2)
    return TopologyCoordinates(writhe, center, abs(theta) - math.pi / 4), gradient, min(1.0, math.sqrt(r2) / spread)
