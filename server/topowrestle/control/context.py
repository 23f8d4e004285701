"""The state one wrestler's step reads: both bodies, the writhe matrix and its derivatives.

Convention used throughout the control layer: the writhe matrix T is always oriented
(attacker segments) × (defender segments), T[i, j] = GLI(attacker segment i, defender segment j),
whichever of the two is being solved. ``dT_dq`` is the derivative with respect to the configuration
of the wrestler being solved ("self"), shape (n_att, n_def, dof).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from functools import cached_property
from typing import Any

import numpy as np

from topowrestle import kernels
from topowrestle.body import Pose, Skeleton
from topowrestle.control.geometry import segment_distance_rows, self_clearance_pairs
from topowrestle.topology import writhe_matrix_and_gradient


def chain_rule(gradient: np.ndarray, jacobian: np.ndarray, side: int) -> np.ndarray:
    """∂T/∂q from the GLI endpoint gradient and one body's segment Jacobian.

    ``gradient`` (n1, n2, 4, 3): ∂T_ij/∂(a_i, b_i, c_j, d_j). ``jacobian`` (n_side, 2, 3, dof):
    ∂endpoints/∂q of body ``side`` (0: the rows' body, 1: the columns' body).
    Returns (n1, n2, dof): ∂T_ij/∂q = ∇_a T·J_a + ∇_b T·J_b (side 0) or ∇_c T·J_c + ∇_d T·J_d (side 1),
    as one batched matmul over the 6 endpoint coordinates.
    """
    n1, n2 = gradient.shape[:2]
    n_side, _, _, dof = jacobian.shape
    J = jacobian.reshape(n_side, 6, dof)
    if side == 0:
        return gradient[:, :, :2, :].reshape(n1, n2, 6) @ J
    g = gradient[:, :, 2:, :].reshape(n1, n2, 6).transpose(1, 0, 2)  # (n2, n1, 6)
    out = np.empty((n1, n2, dof))  # written through its transpose: the result is C-contiguous
    np.matmul(g, J, out=out.transpose(1, 0, 2))
    return out


#: Capsule pairs closer than this (metres) are "near": they get clearance rows and separation.
NEAR_CLEARANCE = 0.12


@dataclass(frozen=True)
class NearPairs:
    """Near capsule pairs: segment ``i`` (k,) — the attacker's, or for a body's own pairs (``self_pairs``)
    the solved wrestler's — and segment ``j`` (k,) — the defender's, or again the solved wrestler's;
    ``clearance`` (k,) metres (negative: overlapping), ``gradient`` (k, 4, 3) of the distance w.r.t.
    (a_i, b_i, c_j, d_j)."""

    i: np.ndarray
    j: np.ndarray
    clearance: np.ndarray
    gradient: np.ndarray

    def subset(self, mask: np.ndarray) -> NearPairs:
        return NearPairs(self.i[mask], self.j[mask], self.clearance[mask], self.gradient[mask])


@dataclass(eq=False)
class BodyState:
    """One wrestler's configuration with its forward kinematics and segment Jacobian, computed once."""

    skeleton: Skeleton
    q: np.ndarray
    pose: Pose
    jacobian: np.ndarray  # (n_segments, 2, 3, dof)

    @classmethod
    def of(cls, skeleton: Skeleton, q: np.ndarray) -> BodyState:
        pose = skeleton.pose(q)
        return cls(skeleton, pose.q.copy(), pose, skeleton.segment_jacobian(pose))

    @property
    def segments(self) -> np.ndarray:
        return self.pose.segments

    @cached_property
    def com(self) -> np.ndarray:
        """Centre of mass (3,), world metres."""
        return self.skeleton.center_of_mass(self.pose)

    @cached_property
    def com_jacobian(self) -> np.ndarray:
        """∂com/∂q (3, dof)."""
        return self.skeleton.com_jacobian(self.jacobian)


@dataclass
class PairState:
    """Both wrestlers and the writhe data between them: T (n_att, n_def), gradient (n_att, n_def, 4, 3)."""

    attacker: BodyState
    defender: BodyState
    T: np.ndarray
    gradient: np.ndarray

    @classmethod
    def of(cls, attacker: BodyState, defender: BodyState) -> PairState:
        T, gradient = writhe_matrix_and_gradient(attacker.segments, defender.segments)
        return cls(attacker, defender, T, gradient)

    def body(self, side: int) -> BodyState:
        return self.attacker if side == 0 else self.defender

    def with_body(self, side: int, body: BodyState) -> PairState:
        """The pair with one wrestler replaced (writhe data recomputed)."""
        return PairState.of(body, self.defender) if side == 0 else PairState.of(self.attacker, body)


@dataclass(eq=False)
class StepContext:
    """What tasks and limits see while one wrestler (``side`` 0 attacker, 1 defender) is solved."""

    skeleton: Skeleton
    pair: PairState
    side: int
    dt: float
    dT_dq: np.ndarray  # (n_att, n_def, dof) w.r.t. the solved wrestler

    @classmethod
    def of(cls, skeleton: Skeleton, pair: PairState, side: int, dt: float) -> StepContext:
        return cls(skeleton, pair, side, dt, chain_rule(pair.gradient, pair.body(side).jacobian, side))

    @property
    def me(self) -> BodyState:
        return self.pair.body(self.side)

    @property
    def other(self) -> BodyState:
        return self.pair.body(1 - self.side)

    @property
    def T(self) -> np.ndarray:
        return self.pair.T

    @property
    def dof(self) -> int:
        return self.skeleton.dof

    def memo(self, key: object, compute: Callable[[], Any]) -> Any:
        """``compute()`` once per step and ``key``: what several tasks and limits of one step read alike
        (a yielding defender's contacts and pressed pairs feed ``PostureTask`` and ``YieldTask``)."""
        memo = self.__dict__.setdefault("_memo", {})
        if key not in memo:
            memo[key] = compute()
        return memo[key]

    @cached_property
    def dT_dq_flat(self) -> np.ndarray:
        """``dT_dq`` as (n_att·n_def, dof), C-contiguous, made once per step (the defender's ∂T/∂q is
        a transposed view, which every ``reshape`` would copy again)."""
        return np.ascontiguousarray(self.dT_dq.reshape(-1, self.dof))

    @cached_property
    def T_flat(self) -> np.ndarray:
        """T as (n_att·n_def,), C-contiguous."""
        return np.ascontiguousarray(self.pair.T.reshape(-1))

    @cached_property
    def near_pairs(self) -> NearPairs:
        """Attacker × defender capsule pairs within ``NEAR_CLEARANCE`` m, with exact clearance.

        A cheap bounding-sphere test (a sphere through both endpoints, grown by the radius, around
        each segment's midpoint) prunes the 400 pairs to the few that can be near; the exact
        segment–segment distance runs only on those. Sphere clearance ≤ capsule clearance, so no near
        pair is missed."""
        att, dfn = self.pair.attacker.segments, self.pair.defender.segments
        radii, reach = self.skeleton.radii, self.skeleton.bounding_radii
        if kernels.compiled():  # both stages in one compiled pass over the pairs
            from topowrestle.control._kernels import near_pairs

            return NearPairs(*near_pairs(np.ascontiguousarray(att), np.ascontiguousarray(dfn), radii, reach,
                                         NEAR_CLEARANCE))
        gap = (att[:, None, 0] + att[:, None, 1] - dfn[None, :, 0] - dfn[None, :, 1]) * 0.5  # midpoints
        sphere_gap = np.sqrt(np.einsum("ijc,ijc->ij", gap, gap)) - reach[:, None] - reach[None, :]
        i, j = np.nonzero(sphere_gap < NEAR_CLEARANCE)
        dist = segment_distance_rows(att[i, 0], att[i, 1], dfn[j, 0], dfn[j, 1])
        clearance = dist.distance - radii[i] - radii[j]
        keep = clearance < NEAR_CLEARANCE
        return NearPairs(i[keep], j[keep], clearance[keep], dist.gradient[keep])

    @cached_property
    def self_pairs(self) -> NearPairs:
        """The solved wrestler's own non-adjacent capsule pairs (``geometry.self_clearance_pairs``)
        within ``NEAR_CLEARANCE`` m, pruned by bounding spheres like ``near_pairs``."""
        seg = self.me.segments
        radii, reach = self.skeleton.radii, self.skeleton.bounding_radii
        i, j = self_clearance_pairs(self.skeleton)
        if kernels.compiled():  # both stages in one compiled pass over the candidate pairs
            from topowrestle.control._row_kernels import self_pairs

            return NearPairs(*self_pairs(np.ascontiguousarray(seg), i, j, radii, reach, NEAR_CLEARANCE))
        mid = seg[:, 0] + seg[:, 1]
        gap = (mid[i] - mid[j]) * 0.5
        near = np.sqrt(np.einsum("kc,kc->k", gap, gap)) - reach[i] - reach[j] < NEAR_CLEARANCE
        i, j = i[near], j[near]
        dist = segment_distance_rows(seg[i, 0], seg[i, 1], seg[j, 0], seg[j, 1])
        clearance = dist.distance - radii[i] - radii[j]
        keep = clearance < NEAR_CLEARANCE
        return NearPairs(i[keep], j[keep], clearance[keep], dist.gradient[keep])

    def clearance_jacobian(self, near: NearPairs, own: bool = False) -> np.ndarray:
        """∂clearance/∂q of the solved wrestler for the given near pairs: (k, dof). ``own``: the pairs
        are the solved wrestler's own (``self_pairs``), so both capsules move with q."""
        if own:
            J = self.me.jacobian
            if kernels.compiled():
                from topowrestle.control._row_kernels import own_clearance_jacobian

                return own_clearance_jacobian(np.ascontiguousarray(near.gradient), J, near.i, near.j)
            return (np.einsum("kpc,kpcd->kd", near.gradient[:, :2], J[near.i])
                    + np.einsum("kpc,kpcd->kd", near.gradient[:, 2:], J[near.j]))
        if kernels.compiled():
            from topowrestle.control._kernels import clearance_jacobian

            index = near.i if self.side == 0 else near.j
            return clearance_jacobian(np.ascontiguousarray(near.gradient), self.me.jacobian,
                                      np.ascontiguousarray(index, dtype=np.int64), self.side)
        if self.side == 0:
            return np.einsum("kpc,kpcd->kd", near.gradient[:, :2], self.me.jacobian[near.i])
        return np.einsum("kpc,kpcd->kd", near.gradient[:, 2:], self.me.jacobian[near.j])
