"""Compiled forward kinematics and segment Jacobian (numba), beside the numpy reference in
``skeleton.py``: same formulas, one loop over the frames in tree order instead of batched matmuls.

Frames are stored parent-before-child (the skeleton loader enforces it), so one forward pass
composes every world transform. A rotational DOF turns about a fixed local axis a, its local
rotation is R = I + sin(q)[a]× + (1 − cos q)[a]×² (Rodrigues), and its world axis is the rotation in
force just before it applied to a. Units and frames as in :mod:`topowrestle.body.skeleton`.
"""

from __future__ import annotations

import numpy as np

from topowrestle.kernels import jit


@jit
def forward_kinematics(Q, parents, offsets, slots, rot_axes, segment_frames, local):  # pragma: no cover - compiled
    """Q (B, dof) → frames (B, n_frames, 4, 4), axes (B, dof, 3), axis_origins (B, dof, 3),
    segments (B, n_segments, 2, 3). ``slots`` (n_frames, 3) rotational DOF indices (minus 3) of each
    frame, ``n_rot`` marking an unused slot; ``rot_axes`` (n_rot, 3) their local axes."""
    B, dof = Q.shape
    n_frames = parents.shape[0]
    n_rot = dof - 3
    n_seg = segment_frames.shape[0]
    frames = np.zeros((B, n_frames, 4, 4))
    axes = np.zeros((B, dof, 3))
    origins = np.zeros((B, dof, 3))
    segments = np.empty((B, n_seg, 2, 3))
    R = np.empty((3, 3))
    Rk = np.empty((3, 3))
    tmp = np.empty((3, 3))
    for bi in range(B):
        for c in range(3):
            axes[bi, c, c] = 1.0  # root translations move along the world axes
        for f in range(n_frames):
            p = parents[f]
            # R: the joint's rotation so far (its earlier slots), starting from the identity.
            for r in range(3):
                for c in range(3):
                    R[r, c] = 1.0 if r == c else 0.0
            if p >= 0:
                for r in range(3):
                    o = frames[bi, p, r, 3]
                    for c in range(3):
                        o += frames[bi, p, r, c] * offsets[f, c]
                    frames[bi, f, r, 3] = o
            else:
                for r in range(3):
                    frames[bi, f, r, 3] = Q[bi, r]
            for s in range(3):
                k = slots[f, s]
                if k == n_rot:
                    break
                ax, ay, az = rot_axes[k, 0], rot_axes[k, 1], rot_axes[k, 2]
                # world axis = R_parent · R · a, through the frame's world origin
                for r in range(3):
                    v = R[r, 0] * ax + R[r, 1] * ay + R[r, 2] * az
                    tmp[r, 0] = v
                for r in range(3):
                    if p >= 0:
                        w = (frames[bi, p, r, 0] * tmp[0, 0] + frames[bi, p, r, 1] * tmp[1, 0]
                             + frames[bi, p, r, 2] * tmp[2, 0])
                    else:
                        w = tmp[r, 0]
                    axes[bi, k + 3, r] = w
                    origins[bi, k + 3, r] = frames[bi, f, r, 3]
                # Rk = I + sin K + (1 − cos) K², K = [a]×, K² = a aᵀ − |a|² I
                sn, cs = np.sin(Q[bi, k + 3]), 1.0 - np.cos(Q[bi, k + 3])
                aa = ax * ax + ay * ay + az * az
                Rk[0, 0] = 1.0 + cs * (ax * ax - aa)
                Rk[1, 1] = 1.0 + cs * (ay * ay - aa)
                Rk[2, 2] = 1.0 + cs * (az * az - aa)
                Rk[0, 1] = -sn * az + cs * ax * ay
                Rk[1, 0] = sn * az + cs * ax * ay
                Rk[0, 2] = sn * ay + cs * ax * az
                Rk[2, 0] = -sn * ay + cs * ax * az
                Rk[1, 2] = -sn * ax + cs * ay * az
                Rk[2, 1] = sn * ax + cs * ay * az
                for r in range(3):
                    for c in range(3):
                        tmp[r, c] = R[r, 0] * Rk[0, c] + R[r, 1] * Rk[1, c] + R[r, 2] * Rk[2, c]
                for r in range(3):
                    for c in range(3):
                        R[r, c] = tmp[r, c]
            for r in range(3):
                for c in range(3):
                    if p >= 0:
                        frames[bi, f, r, c] = (frames[bi, p, r, 0] * R[0, c] + frames[bi, p, r, 1] * R[1, c]
                                               + frames[bi, p, r, 2] * R[2, c])
                    else:
                        frames[bi, f, r, c] = R[r, c]
            frames[bi, f, 3, 3] = 1.0
        for sgi in range(n_seg):
            f = segment_frames[sgi]
            for e in range(2):
                for r in range(3):
                    segments[bi, sgi, e, r] = (frames[bi, f, r, 0] * local[sgi, e, 0]
                                               + frames[bi, f, r, 1] * local[sgi, e, 1]
                                               + frames[bi, f, r, 2] * local[sgi, e, 2] + frames[bi, f, r, 3])
    return frames, axes, origins, segments


@jit
def segment_jacobian(segments, axes, origins, moves):  # pragma: no cover - compiled
    """segments (B, n, 2, 3), axes and axis_origins (B, dof, 3), moves (n, dof) bool →
    (B, n, 2, 3, dof): column k is e_k for the root translations (k < 3), ω_k × (p − o_k) for a
    rotation that moves the segment, zero otherwise."""
    B, n = segments.shape[0], segments.shape[1]
    dof = axes.shape[1]
    out = np.zeros((B, n, 2, 3, dof))
    for bi in range(B):
        for s in range(n):
            for e in range(2):
                px, py, pz = segments[bi, s, e, 0], segments[bi, s, e, 1], segments[bi, s, e, 2]
                for c in range(3):
                    out[bi, s, e, c, c] = 1.0
                for k in range(3, dof):
                    if not moves[s, k]:
                        continue
                    wx, wy, wz = axes[bi, k, 0], axes[bi, k, 1], axes[bi, k, 2]
                    # ω × p − ω × o, as the reference forms it (two products, no lever arm)
                    ox, oy, oz = origins[bi, k, 0], origins[bi, k, 1], origins[bi, k, 2]
                    out[bi, s, e, 0, k] = (wy * pz - wz * py) - (wy * oz - wz * oy)
                    out[bi, s, e, 1, k] = (wz * px - wx * pz) - (wz * ox - wx * oz)
                    out[bi, s, e, 2, k] = (wx * py - wy * px) - (wx * oy - wy * ox)
    return out


@jit
def com_jacobian(jacobian, weights):  # pragma: no cover - compiled
    """∂com/∂q (3, dof) = ½ Σ_n w_n (J[n, 0] + J[n, 1]); ``weights`` (n,) the mass fractions."""
    n, dof = jacobian.shape[0], jacobian.shape[3]
    out = np.zeros((3, dof))
    for s in range(n):
        w = weights[s]
        for e in range(2):
            for c in range(3):
                for k in range(dof):
                    out[c, k] += w * jacobian[s, e, c, k]
    for c in range(3):
        for k in range(dof):
            out[c, k] *= 0.5
    return out


@jit
def center_of_mass(segments, masses):  # pragma: no cover - compiled
    """Centre of mass (3,) of segments (n, 2, 3) with each mass at its segment's midpoint."""
    out = np.zeros(3)
    total = 0.0
    for s in range(segments.shape[0]):
        total += masses[s]
        for c in range(3):
            out[c] += masses[s] * (0.5 * (segments[s, 0, c] + segments[s, 1, c]))
    for c in range(3):
        out[c] /= total
    return out
