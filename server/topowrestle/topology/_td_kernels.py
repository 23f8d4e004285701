"""Compiled desired writhe matrix T_d (numba), beside the numpy reference ``coordinates._desired``:
the same point masses of I (eq. 4) rotated, translated and splatted bilinearly (eq. 3, spec §3),
one loop over the K = 8·n1 points instead of a dozen array operations.
"""

from __future__ import annotations

import math

import numpy as np

from topowrestle.kernels import jit


@jit
def desired(n1, n2, w, c1, c2, d, points_per_row):  # pragma: no cover - compiled
    """T_d (n1, n2) for writhe w, center (c1, c2), density d (see ``desired_writhe_matrix``)."""
    k_points = points_per_row * n1
    alpha = d - math.pi / 4
    sin_a, cos_a = -math.sin(alpha), math.cos(alpha)
    width = n2 + 1
    grid = np.zeros((n1 + 1) * width)  # padded by one cell each way, cropped at the end
    low_u_max, low_v_max = max(n2 - 2, 0), max(n1 - 2, 0)
    kept = 0
    for k in range(k_points):
        offset = (k + 0.5) / k_points - 0.5
        u = offset * sin_a + (0.5 + c2)
        v = offset * cos_a + (0.5 + c1)
        if abs(u - 0.5) > 0.5 or abs(v - 0.5) > 0.5:
            continue  # outside the closed unit square
        kept += 1
        fu = min(max(u * n2 - 0.5, 0.0), n2 - 1.0)
        fv = min(max(v * n1 - 0.5, 0.0), n1 - 1.0)
        lu = min(int(fu), low_u_max)
        lv = min(int(fv), low_v_max)
        wu1, wv1 = fu - lu, fv - lv
        wu0, wv0 = 1.0 - wu1, 1.0 - wv1
        base = lv * width + lu
        grid[base] += wv0 * wu0
        grid[base + 1] += wv0 * wu1
        grid[base + width] += wv1 * wu0
        grid[base + width + 1] += wv1 * wu1
    out = np.zeros((n1, n2))
    if kept == 0:
        return out
    total = 0.0
    for i in range(n1):
        for j in range(n2):
            out[i, j] = grid[i * width + j]
            total += out[i, j]
    if total <= 0.0:
        return np.zeros((n1, n2))
    scale = w / total
    for i in range(n1):
        for j in range(n2):
            out[i, j] *= scale
    return out


@jit
def mass_centre(rows, cols, mass):  # pragma: no cover - compiled
    """(v̄, ū): the mass centre on the unit square of a block whose row sums of |T| are ``rows``
    (n1,) and column sums ``cols`` (n2,), total ``mass`` > 0; cell centres (i + ½)/n."""
    n1, n2 = rows.shape[0], cols.shape[0]
    v_bar = 0.0
    for i in range(n1):
        v_bar += rows[i] * ((i + 0.5) / n1)
    u_bar = 0.0
    for j in range(n2):
        u_bar += cols[j] * ((j + 0.5) / n2)
    return v_bar / mass, u_bar / mass


@jit
def moments(T):  # pragma: no cover - compiled
    """Sums of ``topology_coordinates`` for T (n1, n2): writhe ΣT, mass Σ|T|, the mass centres
    v̄, ū (unit square) and the central second moments μuu, μvv, μuv, each normalised by the mass
    (the last five 0 when the mass is 0). Same formulas, cell centres (i + ½)/n."""
    n1, n2 = T.shape
    rows = np.zeros(n1)
    cols = np.zeros(n2)
    writhe = 0.0
    mass = 0.0
    for i in range(n1):
        for j in range(n2):
            x = T[i, j]
            writhe += x
            m = abs(x)
            rows[i] += m
            cols[j] += m
    for i in range(n1):
        mass += rows[i]
    if mass <= 0.0:
        return writhe, mass, 0.0, 0.0, 0.0, 0.0, 0.0
    v_bar, u_bar = mass_centre(rows, cols, mass)
    mu_uu = mu_vv = mu_uv = 0.0
    for j in range(n2):
        du = (j + 0.5) / n2 - u_bar
        mu_uu += cols[j] * (du * du)
    for i in range(n1):
        dv = (i + 0.5) / n1 - v_bar
        mu_vv += rows[i] * (dv * dv)
        for j in range(n2):
            mu_uv += dv * abs(T[i, j]) * ((j + 0.5) / n2 - u_bar)
    return writhe, mass, v_bar, u_bar, mu_uu / mass, mu_vv / mass, mu_uv / mass
