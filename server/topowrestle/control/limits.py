"""Limits: inequality rows l ≤ A x ≤ u (or a tighter box lb ≤ x ≤ ub) on x = Δq.

Each limit is linearised at the current configuration and only emits rows that could become active
within one step; a step is bounded by ``StepBound`` (|x_k| ≤ Δ_k), so a row whose value cannot reach
its bound for any such x is provably inactive and is pruned.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from topowrestle.control.context import StepContext


@dataclass(frozen=True)
class LimitRows:
    """Rows l ≤ A x ≤ u: A (k, dof), l (k,), u (k,)."""

    A: np.ndarray
    l: np.ndarray
    u: np.ndarray


class Limit:
    """Base class: subclasses implement ``rows`` (general rows) and/or ``box`` (bounds on x)."""

    name = "limit"

    def rows(self, ctx: StepContext, step: np.ndarray) -> LimitRows | None:
        """Rows for this step; ``step`` (dof,) is the step bound Δ (rows that cannot bind are pruned)."""
        return None

    def box(self, ctx: StepContext) -> tuple[np.ndarray, np.ndarray] | None:
        return None


@dataclass
class StepBound(Limit):
    """|Δq_k| ≤ Δ_k per tick: root translation in metres, every angle in radians (a speed limit)."""

    translation: float = 0.025
    rotation: float = 0.06
    name = "step"

    def vector(self, dof: int) -> np.ndarray:
        step = np.full(dof, self.rotation)
        step[:3] = self.translation
        return step

    def box(self, ctx: StepContext) -> tuple[np.ndarray, np.ndarray]:
        step = self.vector(ctx.dof)
        return -step, step


@dataclass
class JointLimits(Limit):
    """lower ≤ q + x ≤ upper. A joint found outside its range may move back but not further out."""

    name = "joints"

    def box(self, ctx: StepContext) -> tuple[np.ndarray, np.ndarray]:
        q = ctx.me.q
        lb = ctx.skeleton.lower - q
        ub = ctx.skeleton.upper - q
        return np.minimum(lb, 0.0), np.maximum(ub, 0.0)


@dataclass
class WritheBound(Limit):
    """The σ bound |T_ij + ΔT_ij| ≤ σ over every segment pair of the two bodies (eq. 12, 17).

    Pruning: the linearised ΔT_ij = G_ij·x with |x_k| ≤ Δ_k can change T_ij by at most Σ_k |G_ijk| Δ_k,
    so pairs with |T_ij| + Σ_k |G_ijk| Δ_k < σ cannot reach the bound this step and get no row.
    A pair already beyond σ (|T_ij| > σ, e.g. after a drag) is relaxed to its current value: it may
    untangle but not tangle further, and the QP stays feasible.
    """

    sigma: float = 0.2
    name = "writhe"

    def rows(self, ctx: StepContext, step: np.ndarray) -> LimitRows | None:
        G = ctx.dT_dq.reshape(-1, ctx.dof)
        t = ctx.T.ravel()
        reach = np.abs(G) @ step
        active = np.abs(t) + reach >= self.sigma
        if not np.any(active):
            return None
        G, t = G[active], t[active]
        bound = np.maximum(self.sigma, np.abs(t))
        return LimitRows(G, -bound - t, bound - t)


@dataclass
class CapsuleClearance(Limit):
    """Capsules of the two bodies do not come closer: clearance_ij + ∇clearance_ij·x ≥ skin.

    Only near pairs (``StepContext.near_pairs``, clearance below 12 cm) get a row: a step moves a
    point by at most a few centimetres. A pair already overlapping gets "no worse" (≥ 0 change); ``SeparationTask``
    pushes it apart softly, so the QP is never made infeasible by an overlap it inherited.
    """

    skin: float = 0.002
    name = "clearance"
    own = False  # True: the solved wrestler's own pairs (``SelfClearance``)

    def rows(self, ctx: StepContext, step: np.ndarray) -> LimitRows | None:
        near = ctx.self_pairs if self.own else ctx.near_pairs
        if len(near.i) == 0:
            return None
        lower = self.skin - near.clearance
        return LimitRows(ctx.clearance_jacobian(near, self.own), lower, np.full(len(lower), np.inf))


@dataclass
class SelfClearance(CapsuleClearance):
    """A body does not pass through itself: the same rows as ``CapsuleClearance`` over the solved
    wrestler's own non-adjacent capsule pairs (``geometry.self_clearance_pairs``: an arm against the
    torso, pelvis, head, legs and the other arm, the legs against each other), both capsules moving
    with x. Pruned the same way (``StepContext.self_pairs``); an overlapping pair gets "no worse" and
    ``SeparationTask`` pushes it apart.
    """

    name = "self_clearance"
    own = True


@dataclass
class Floor(Limit):
    """Nothing below the floor: every capsule's lowest point z − r + J_z x ≥ 0 (world z = 0)."""

    near: float = 0.1
    recovery: float = 0.01
    name = "floor"

    def rows(self, ctx: StepContext, step: np.ndarray) -> LimitRows | None:
        height = ctx.me.segments[:, :, 2] - ctx.skeleton.radii[:, None]  # (n, 2)
        near = np.argwhere(height < self.near)
        if len(near) == 0:
            return None
        A = ctx.me.jacobian[near[:, 0], near[:, 1], 2, :]
        lower = np.minimum(-height[near[:, 0], near[:, 1]], self.recovery)
        return LimitRows(A, lower, np.full(len(lower), np.inf))


@dataclass
class SupportLimit(Limit):
    """Balance: the centre of mass stays over the feet's support, a rectangle in the wrestler's heading
    frame around its foot anchors, widened by ``margin`` metres (a static-balance stand-in).

    ``anchors`` (n_feet, 2, 3) world metres: the solved wrestler's foot anchors.
    A COM found outside is brought back by at most ``recovery`` m per tick.
    """

    anchors: np.ndarray
    margin: float = 0.08
    recovery: float = 0.01
    name = "support"

    def rows(self, ctx: StepContext, step: np.ndarray) -> LimitRows | None:
        heading = ctx.me.q[3]
        c, s = np.cos(heading), np.sin(heading)
        axes = np.array([[c, s], [-s, c]])  # rows: the heading frame's forward and left, in world xy
        feet = self.anchors[..., :2].reshape(-1, 2) @ axes.T
        lo, hi = feet.min(axis=0) - self.margin, feet.max(axis=0) + self.margin
        com = axes @ ctx.me.com[:2]
        J = axes @ ctx.me.com_jacobian[:2]
        lower = np.minimum(lo - com, self.recovery)
        upper = np.maximum(hi - com, -self.recovery)
        return LimitRows(J, lower, upper)
