"""Limits: inequality rows l ≤ A x ≤ u (or a tighter box lb ≤ x ≤ ub) on x = Δq.

Each limit is linearised at the current configuration and only emits rows that could become active
within one step; a step is bounded by ``StepBound`` (|x_k| ≤ Δ_k), so a row whose value cannot reach
its bound for any such x is provably inactive and is pruned.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from topowrestle import kernels
from topowrestle.body import Skeleton
from topowrestle.control.context import NearPairs, StepContext
from topowrestle.control.geometry import frame_paths


@dataclass(frozen=True)
class LimitRows:
    """Rows l ≤ A x ≤ u: A (k, dof), l (k,), u (k,)."""

    A: np.ndarray
    l: np.ndarray
    u: np.ndarray


#: The defender's joint groups, by the chain a segment belongs to (anything else is the trunk).
ARM_CHAINS = ("left_arm", "right_arm")
LEG_CHAINS = ("left_leg", "right_leg")


@dataclass(frozen=True)
class Compliance:
    """How much each of the defender's segments gives way to the attacker's pressure (a yielding
    defender; ``docs/control.md``, "A yielding defender"), per joint group: arms soft, trunk (pelvis,
    torso, neck and head) stiffer, legs stiff.

    In the attacker's step a defender segment j may be pressed ``press[j]`` metres past contact and
    its writhe pairs pushed ``sigma[j]`` past the σ bound; in the defender's step ``YieldTask``
    restores both with weight ``weight[j]`` — below a drag's 200, so the player's drags win over the
    pressure — and ``PostureTask`` stops holding a pressed limb's joints ``chain_dofs[j]`` (the DOFs
    between the segment and where its limb meets the trunk; none for the trunk, which keeps its posture
    and so gives way less the further it is bent).
    Arrays (n_segments,) and (n_segments, dof) bool.
    """

    press: np.ndarray
    sigma: np.ndarray
    weight: np.ndarray
    chain_dofs: np.ndarray
    sigma_bound: float = 0.2
    skin: float = 0.002

    @classmethod
    def of(cls, skeleton: Skeleton, arm: tuple[float, float, float] = (0.004, 0.05, 150.0),
           trunk: tuple[float, float, float] = (0.0015, 0.02, 100.0),
           leg: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> Compliance:
        """Per-group (press m, σ margin, weight) spread over the skeleton's segments."""
        n = skeleton.n_segments
        table = np.tile(np.array(trunk, float), (n, 1))
        base = np.array(skeleton.segment_frames)  # where a limb meets the trunk (the trunk: itself)
        for chains, values in ((ARM_CHAINS, arm), (LEG_CHAINS, leg)):
            for chain in chains:
                segments = skeleton.chains[chain]
                table[segments] = values
                base[segments] = max(skeleton.frames[skeleton.segment_frames[segments[0]]].parent, 0)
        ancestors = [set(path) for path in frame_paths(skeleton)]
        moves = np.array([[skeleton.dof_frame[k] in ancestors[skeleton.segment_frames[s]] for k in range(skeleton.dof)]
                          for s in range(n)])
        chain_dofs = moves & ~np.array([[skeleton.dof_frame[k] in ancestors[base[s]] for k in range(skeleton.dof)]
                                        for s in range(n)])
        press, sigma, weight = (np.ascontiguousarray(table[:, k]) for k in range(3))
        return cls(press, sigma, weight, chain_dofs)

    @property
    def yielding(self) -> np.ndarray:
        """(n_segments,) bool: segments that give way at all."""
        return self.weight > 0.0

    def contacts(self, ctx: StepContext) -> NearPairs:
        """The defender's step: near pairs in contact (clearance below the skin) on a yielding segment
        (once per step: ``PostureTask`` and ``YieldTask`` both ask)."""
        def compute() -> NearPairs:
            near = ctx.near_pairs
            return near.subset((near.clearance < self.skin) & self.yielding[near.j])

        return ctx.memo(("contacts", id(self)), compute)

    def pressed_writhe(self, ctx: StepContext) -> np.ndarray:
        """The defender's step: flat indices into T of pairs beyond σ on a yielding defender segment."""
        def compute() -> np.ndarray:
            t = ctx.T_flat
            n_def = ctx.T.shape[1]
            over = np.flatnonzero(np.abs(t) > self.sigma_bound)
            return over[self.yielding[over % n_def]]

        return ctx.memo(("pressed_writhe", id(self)), compute)

    def pressed_dofs(self, ctx: StepContext) -> np.ndarray:
        """The defender's step: (dof,) bool, the joints of every pressed chain."""
        pressed = np.zeros(len(self.weight), bool)  # the pressed segments, contact or writhe
        pressed[self.contacts(ctx).j] = True
        pressed[self.pressed_writhe(ctx) % ctx.T.shape[1]] = True
        return np.logical_or.reduce(self.chain_dofs[pressed], axis=0)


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
class UprightTrunk(Limit):
    """The attacker's trunk stays up: the flexion of ``dofs`` (the pelvis's pitch, the lumbar and
    thoracic flexion) stays within ± ``max_flex`` rad each — widened, per DOF, to the designed posture's
    own value ± ``margin`` when it bends further — so nothing folds the trunk in half, forward or back:
    not on the way to the start placement (a bear hug was made bent 90° at the waist from a metre
    away), nor diving after a defender who ducks out of the hold (the attacker of a rear choke folded
    68° at the waist to follow a kneeling defender down). A joint found beyond it may only straighten."""

    dofs: tuple[int, ...]
    max_flex: float = 0.3
    #: The designed posture's values of ``dofs`` (a hold drawn bent): the range widens to ± ``margin`` of them.
    bounds: tuple[float, ...] | None = None
    margin: float = 0.1
    name = "upright"

    def box(self, ctx: StepContext) -> tuple[np.ndarray, np.ndarray]:
        lb, ub = np.full(ctx.dof, -np.inf), np.full(ctx.dof, np.inf)
        q = ctx.me.q
        for n, k in enumerate(self.dofs):  # a few DOFs: Python floats, not small arrays
            if self.bounds is None:
                upper, lower = self.max_flex, -self.max_flex
            else:
                upper = max(self.max_flex, self.bounds[n] + self.margin)
                lower = min(-self.max_flex, self.bounds[n] - self.margin)
            ub[k] = max(upper - q[k], 0.0)
            lb[k] = min(lower - q[k], 0.0)
        return lb, ub


@dataclass
class WritheBound(Limit):
    """The σ bound |T_ij + ΔT_ij| ≤ σ over every segment pair of the two bodies (eq. 12, 17).

    Pruning: the linearised ΔT_ij = G_ij·x with |x_k| ≤ Δ_k can change T_ij by at most Σ_k |G_ijk| Δ_k,
    so pairs with |T_ij| + Σ_k |G_ijk| Δ_k < σ cannot reach the bound this step and get no row.
    A pair already beyond σ (|T_ij| > σ, e.g. after a drag) is relaxed to its current value: it may
    untangle but not tangle further, and the QP stays feasible. With ``compliance`` the attacker's
    step may push pairs of attacker segment i and yielding defender segment j to
    σ + ``pressing[i, j]``·``compliance.sigma[j]`` (``pressing`` None: 1 for every pair).
    """

    sigma: float = 0.2
    compliance: Compliance | None = None
    #: (n_att, n_def) 0..1, or None (all 1): how much of the compliance margins each pair may use this
    #: step — ``Duel`` sets it in place each tick: a tangle's defender chain is pressed while the tangle
    #: is being made, not while its shape is steered (``docs/control.md``, "A yielding defender").
    pressing: np.ndarray | None = None
    name = "writhe"

    def _sigma_pairs(self, n_att: int, n_def: int) -> np.ndarray:
        """(n_att·n_def,) the bound of each pair p = i·n_def + j in the attacker's step."""
        assert self.compliance is not None
        if self.pressing is None:
            return np.tile(self.sigma + self.compliance.sigma, n_att)
        return (self.sigma + self.pressing * self.compliance.sigma[None, :]).ravel()

    def rows(self, ctx: StepContext, step: np.ndarray) -> LimitRows | None:
        n_att, n_def = ctx.T.shape
        if kernels.compiled():  # the pruning and the rows in one compiled pass (control/_row_kernels.py)
            from topowrestle.control._row_kernels import writhe_bound_rows

            if self.compliance is not None and ctx.side == 0:
                sigma_pairs = self._sigma_pairs(n_att, n_def)
            else:
                sigma_pairs = np.full(n_att * n_def, float(self.sigma))
            A, lower, upper = writhe_bound_rows(ctx.dT_dq_flat, ctx.T_flat, step, sigma_pairs)
            return LimitRows(A, lower, upper) if len(lower) else None
        G = ctx.dT_dq_flat
        t = ctx.T_flat
        reach = np.abs(G) @ step
        if self.compliance is not None and ctx.side == 0:
            sigma = self._sigma_pairs(n_att, n_def)
            active = np.abs(t) + reach >= sigma
            sigma = sigma[active]
        else:
            active = np.abs(t) + reach >= self.sigma
            sigma = np.full(int(active.sum()), self.sigma)
        if not np.any(active):
            return None
        G, t = G[active], t[active]
        bound = np.maximum(sigma, np.abs(t))
        return LimitRows(G, -bound - t, bound - t)


#: ``clearance_rows``' "no compliance" (an empty press array).
_NO_PRESS = np.zeros(0)


@dataclass
class CapsuleClearance(Limit):
    """Capsules of the two bodies do not come closer: clearance_ij + ∇clearance_ij·x ≥ skin.

    Only near pairs (``StepContext.near_pairs``, clearance below 12 cm) get a row, and of those only the
    ones whose linearised clearance can reach the bound within the step box (|x_k| ≤ Δ_k: the row
    ∇c·x ≥ skin − clearance cannot bind when Σ_k |∇c_k| Δ_k < clearance − skin), like ``WritheBound``'s
    pruning: the QP's solution is the same, with a quarter fewer rows. A pair already overlapping gets
    "no worse" (≥ 0 change); ``SeparationTask`` pushes it apart softly, so the QP is never made
    infeasible by an overlap it inherited. With
    ``compliance`` the attacker's step may press a yielding defender segment j
    ``pressing[i, j]``·``compliance.press[j]`` metres past contact with attacker segment i (``YieldTask``
    then moves the defender out; ``pressing`` as in ``WritheBound``, None: 1).
    """

    skin: float = 0.002
    compliance: Compliance | None = None
    pressing: np.ndarray | None = None  # (n_att, n_def) 0..1 per pair, or None (all 1)
    name = "clearance"
    own = False  # True: the solved wrestler's own pairs (``SelfClearance``)

    def _press(self, ctx: StepContext, near: NearPairs) -> np.ndarray | None:
        """(k,) m each near pair may press past contact in this step, or None: only the attacker's step
        against a yielding defender presses (``compliance.press`` of the defender segment, times the
        pair's ``pressing`` share)."""
        if self.compliance is None or ctx.side != 0 or self.own:
            return None
        press = self.compliance.press[near.j]
        return press if self.pressing is None else press * self.pressing[near.i, near.j]

    def rows(self, ctx: StepContext, step: np.ndarray) -> LimitRows | None:
        near = ctx.self_pairs if self.own else ctx.near_pairs
        if len(near.i) == 0:
            return None
        press = self._press(ctx, near)
        if kernels.compiled():  # the bounds and the pruning in one compiled pass (control/_row_kernels.py)
            from topowrestle.control._row_kernels import clearance_rows

            A, lower, upper = clearance_rows(ctx.clearance_jacobian(near, self.own), near.clearance,
                                             float(self.skin), _NO_PRESS if press is None else press, step)
            return LimitRows(A, lower, upper) if len(lower) else None
        lower = self.skin - near.clearance
        if press is not None:
            lower -= press
        J = ctx.clearance_jacobian(near, self.own)
        # Pruning, as for the σ rows: with |x_k| ≤ Δ_k the row's ∇c·x is at least −Σ_k |∇c_k| Δ_k, so a
        # pair that cannot close down to its bound within one step gets no row (most near pairs).
        can_bind = np.abs(J) @ step >= -lower
        if not can_bind.all():
            J, lower = J[can_bind], lower[can_bind]
            if len(lower) == 0:
                return None
        return LimitRows(J, lower, np.full(len(lower), np.inf))


@dataclass
class SelfClearance(CapsuleClearance):
    """A body does not pass through itself: the same rows as ``CapsuleClearance`` over the solved
    wrestler's own non-adjacent capsule pairs (``geometry.self_clearance_pairs``: an arm against the
    torso, pelvis, head, legs and the other arm, the legs against each other), both capsules moving
    with x. Pruned the same way (``StepContext.self_pairs``); an overlapping pair gets "no worse" and
    ``SeparationTask`` pushes it apart. The skin is wider than between the bodies (5 mm, not 2): a
    limb's own pairs turn about joints a step rotates by up to 0.06 rad, and the linearised distance
    under-predicts how far the capsules then close — measured up to ~1 cm in a kneeling rear choke with
    the 2 mm skin.
    """

    skin: float = 0.005
    name = "self_clearance"
    own = True


@dataclass
class Floor(Limit):
    """Nothing below the floor: every capsule's lowest point z − r + J_z x ≥ ``margin`` (world z = 0).

    The row is linear; a point that a step turns about a far joint drops a little more than J_z x
    says (second order: up to ~0.3 mm for a foot rocking onto its toes during a kneel), so the row
    keeps ``margin`` above the floor and the point lands on it, not under it.
    """

    near: float = 0.1
    recovery: float = 0.01
    margin: float = 0.0005
    name = "floor"

    def rows(self, ctx: StepContext, step: np.ndarray) -> LimitRows | None:
        if kernels.compiled():  # (control/_row_kernels.py)
            from topowrestle.control._row_kernels import floor_rows

            A, lower = floor_rows(ctx.me.segments, ctx.me.jacobian, ctx.skeleton.radii, float(self.near),
                                  float(self.margin), float(self.recovery))
            return LimitRows(A, lower, np.full(len(lower), np.inf)) if len(lower) else None
        height = ctx.me.segments[:, :, 2] - ctx.skeleton.radii[:, None]  # (n, 2)
        near = np.argwhere(height < self.near)
        if len(near) == 0:
            return None
        A = ctx.me.jacobian[near[:, 0], near[:, 1], 2, :]
        lower = np.minimum(self.margin - height[near[:, 0], near[:, 1]], self.recovery)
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
        if kernels.compiled():  # (control/_row_kernels.py)
            from topowrestle.control._row_kernels import support_rows

            me = ctx.me
            return LimitRows(*support_rows(np.ascontiguousarray(self.anchors.reshape(-1, 3)), float(me.q[3]), me.com,
                                           me.com_jacobian, float(self.margin), float(self.recovery)))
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
