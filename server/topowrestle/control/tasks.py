"""Tasks: what a wrestler wants this tick, each as weighted least-squares rows on x = Δq.

A task says only its rows: ``A x ≈ b`` with a weight per row (the QP cost is Σ w (A x − b)²,
i.e. P += 2 Aᵀ W A, q += −2 Aᵀ W b). New behaviour is a new task, not a branch in the solver
(the shape of mink's and Pink's tasks).

The paper's slack δ (eq. 8, 13) is eliminated: minimising ‖δ‖² subject to T + ΔT − T_d + δ = 0 is the
same as minimising ‖t + G x − t_d‖², so ``WritheTask`` is the rows A = G, b = t_d − t.

The tasks stay in one module (~400 lines): each is a short class and they are read side by side.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import numpy as np

from topowrestle import kernels
from topowrestle.body import Pose, Skeleton
from topowrestle.control.context import StepContext
from topowrestle.control.geometry import segment_point
from topowrestle.control.limits import Compliance
from topowrestle.topology import TopologyCoordinates, desired_writhe_matrix, topology_coordinates_and_gradient
from topowrestle.topology.coordinates import _desired


@dataclass(frozen=True)
class TaskRows:
    """Least-squares rows: minimise Σ_k weight_k (A_k x − b_k)²; A (k, dof), b (k,), weight (k,)."""

    A: np.ndarray
    b: np.ndarray
    weight: np.ndarray


class Task:
    """Base class: subclasses implement ``rows``."""

    def rows(self, ctx: StepContext) -> TaskRows | None:  # pragma: no cover - interface
        raise NotImplementedError


@dataclass(frozen=True)
class Tangle:
    """A tangle of an attacker chain with a defender chain and its target topology coordinates."""

    attacker_chain: str
    defender_chain: str
    writhe: float
    center: tuple[float, float]
    density: float

    @property
    def coordinates(self) -> TopologyCoordinates:
        return TopologyCoordinates(self.writhe, self.center, self.density)


def tangle_block(skeleton: Skeleton, T: np.ndarray, tangle: Tangle) -> np.ndarray:
    """The tangle's chain × chain block (n1, n2) of the attacker × defender writhe matrix T."""
    index, shape = skeleton.chain_pair_index(tangle.attacker_chain, tangle.defender_chain)
    return T.reshape(-1)[index].reshape(shape)


@dataclass
class WritheTask(Task):
    """Track the desired writhe matrix T_d of one chain pair (eq. 3–4, 10–13), and its center and density.

    ``target`` holds this tick's commanded coordinates (the move controller moves them toward the
    goal at a bounded rate). The slack cost δᵀ W_δ δ uses W_δ = ``element_weight``·I +
    ``writhe_weight``·11ᵀ: the first spreads the twist like T_d, the second weighs the total writhe
    Σδ on its own. With the diagonal term alone the tracking stalls wherever the element-wise pull
    presses a limb into the other body; the total writhe keeps pulling along the directions that wrap
    around it (found in the rear-choke scenario).

    The element rows alone leave center and density loose: the bodies cannot make T_d element for
    element, and the least-squares fit of a shape they cannot make has other moments than the shape
    (on 4 × 2 blocks T_d itself measures back coarsely). So three **coordinate rows** make the
    moments the goal: M·∂c1/∂q x ≈ M·(c1* − c1), likewise c2, and M·a·∂d/∂q x ≈ M·a·(d* − d), with
    the analytic ∂(c, d)/∂T (``topology_coordinates_and_gradient``) through G, M = Σ|T| (writhe units,
    like the element rows) and a the anisotropy (the density is undefined on an isotropic spread).
    The writhe comes first: these rows act only along the writhe's level set (their component along
    ∂w/∂q is removed) and only while the writhe is near the tangle's goal (full weight within
    max(``writhe_first``·|w_goal|, 0.005), none beyond twice that: the writhe settles above 96 % of its goal even
    when the shape fights it; at 4 % the writhe settled near 92 %, and a match's attack could stall
    short of its lock at 90 %), so a shape goal out of reach costs the shape, never the hold.
    """

    tangle: Tangle
    target: TopologyCoordinates
    element_weight: float = 5.0
    writhe_weight: float = 200.0
    coordinate_weight: float = 300.0
    max_center_error: float = 0.1
    max_density_error: float = 0.2
    writhe_first: float = 0.01  # of the goal writhe: the match locks a hold at 90 % of it

    def rows(self, ctx: StepContext) -> TaskRows:
        index, (n1, n2) = ctx.skeleton.chain_pair_index(self.tangle.attacker_chain, self.tangle.defender_chain)
        if kernels.compiled():  # the same rows in one compiled pass (control/_row_kernels.py)
            from topowrestle.control._row_kernels import writhe_task_rows

            target = self.target
            T_d = _desired(n1, n2, float(target.writhe), float(target.center[0]), float(target.center[1]),
                           float(target.density))
            # the gate from numpy's own sum, as below, so that a writhe at its edge is gated alike
            gate = self.shape_gate(self.tangle, float(ctx.T_flat[index].sum()))
            return TaskRows(*writhe_task_rows(
                ctx.dT_dq_flat, ctx.T_flat, index, n1, n2, T_d.ravel(), float(self.element_weight),
                float(self.writhe_weight), float(self.coordinate_weight), gate,
                float(target.center[0]), float(target.center[1]), float(target.density),
                float(self.max_center_error), float(self.max_density_error)))
        T_d = desired_writhe_matrix(n1, n2, self.target.writhe, self.target.center, self.target.density)
        G = ctx.dT_dq_flat[index]
        T_block = ctx.T_flat[index]
        b = T_d.ravel() - T_block
        g = G.sum(axis=0)  # ∂w/∂q
        gate = self.shape_gate(self.tangle, float(T_block.sum()))
        if gate == 0.0:  # still winding the writhe up (most of an attack's approach): no shape rows
            return TaskRows(np.vstack([G, g]), np.append(b, b.sum()),
                            np.append(np.full(len(b), self.element_weight), self.writhe_weight))
        measured, dC, anisotropy = topology_coordinates_and_gradient(T_block.reshape(n1, n2))
        mass = float(np.abs(T_block).sum()) * gate
        scale = np.array([mass, mass, mass * anisotropy])
        error = np.array([self.target.center[0] - measured.center[0], self.target.center[1] - measured.center[1],
                          self.target.density - measured.density])
        np.clip(error, -self._limits, self._limits, out=error)
        C = dC.reshape(3, -1) @ G
        C *= scale[:, None]
        gg = float(g @ g)
        if gg > 1e-18:  # along the writhe's level set only
            C -= np.outer(C @ (g / gg), g)
        weight = np.concatenate([np.full(len(b), self.element_weight), [self.writhe_weight],
                                 np.full(3, self.coordinate_weight)])
        return TaskRows(np.vstack([G, g, C]), np.concatenate([b, [b.sum()], scale * error]), weight)

    @classmethod
    def shape_gate(cls, tangle: Tangle, writhe: float) -> float:
        """How much the shape (center, density) is steered, 0..1, with the tangle's writhe at ``writhe``:
        1 within ``writhe_first``·|w_goal| of the goal writhe, 0 beyond twice that."""
        near = max(cls.writhe_first * abs(tangle.writhe), 0.005)
        return min(1.0, max(0.0, 2.0 - abs(tangle.writhe - writhe) / near))

    @property
    def _limits(self) -> np.ndarray:
        return np.array([self.max_center_error, self.max_center_error, self.max_density_error])


@dataclass
class ScaledTask(Task):
    """Another task with every weight multiplied by ``scale`` (≥ 0): how a move's tangles and grips
    ramp in while the attacker reaches its start placement (``Duel``, "Walking in")."""

    task: Task
    scale: float

    def rows(self, ctx: StepContext) -> TaskRows | None:
        rows = self.task.rows(ctx)
        if rows is None or self.scale <= 0.0:
            return None
        return TaskRows(rows.A, rows.b, rows.weight * self.scale)


@dataclass(frozen=True)
class Grip:
    """A contact a move asks for: the attacker's end effector ``hand`` (a name of
    ``Skeleton.end_effectors``; its point is the end of that segment) on a landmark.

    The landmark is the point at ``fraction`` along the defender's segment ``target`` (start → end) plus
    ``offset`` (metres, in the frame that segment is attached to: x forward, y left, z up at rest) — or
    with ``own`` the attacker's end effector ``target`` (hands locked; fraction and offset unused).
    """

    hand: str
    target: str
    fraction: float = 0.5
    offset: tuple[float, float, float] = (0.0, 0.0, 0.0)
    own: bool = False

    def landmark(self, skeleton: Skeleton, pose: Pose) -> np.ndarray:
        """World position (3,) of the landmark on ``pose`` (the body it belongs to)."""
        if self.own:
            return pose.segments[skeleton.end_effectors[self.target], 1]
        return segment_point(skeleton, pose, skeleton.segment_index[self.target], self.fraction, self.offset)

    def gap(self, skeleton: Skeleton) -> float:
        """Distance (m) between the hand's point and the landmark when the grip is closed: the hand's
        radius plus the part of the target capsule's radius the offset does not already cover (a
        landmark on the axis is touched at the capsule's surface; one offset to the surface or beyond,
        at the landmark itself); for hands locked, both hands' radii."""
        r, effectors = skeleton.radii, skeleton.end_effectors
        if self.own:
            return float(r[effectors[self.hand]] + r[effectors[self.target]])
        covered = float(np.linalg.norm(self.offset))
        return float(r[effectors[self.hand]] + max(0.0, r[skeleton.segment_index[self.target]] - covered))

    def reach(self, skeleton: Skeleton, attacker: Pose, defender: Pose) -> float:
        """How far (m) the hand is from closing the grip: |landmark − hand point| − ``gap``."""
        hand = attacker.segments[skeleton.end_effectors[self.hand], 1]
        landmark = self.landmark(skeleton, attacker if self.own else defender)
        return float(np.linalg.norm(landmark - hand)) - self.gap(skeleton)


@dataclass
class GripTask(Task):
    """Close a grip (attacker step only): the hand's point moves toward the landmark until they touch.

    Topology stays the driver: the task is silent while the hand is farther than ``reach`` metres
    from closing, and its weight ramps linearly up to ``weight`` at ``full`` metres, so a grip only
    finishes what the tangles brought within reach. Rows: (J_hand − J_landmark) x ≈ u · min(r, v·dt),
    u the unit vector toward the landmark, r the remaining distance (negative: back off), J_landmark
    zero for a landmark on the defender (fixed during the attacker's step).
    """

    grip: Grip
    #: A grip closed on the defender (``Duel.held``): the landmark's place in the hand's frame (3,), m;
    #: the hand then holds that relative place (the same one ``HeldGripTask`` keeps from the other side).
    held: np.ndarray | None = None
    weight: float = 150.0
    reach: float = 0.22
    full: float = 0.10
    max_speed: float = 1.2  # m/s

    def rows(self, ctx: StepContext) -> TaskRows | None:
        skeleton, me = ctx.skeleton, ctx.me
        remaining = self.grip.reach(skeleton, me.pose, ctx.other.pose)
        ramp = min(1.0, (self.reach - remaining) / (self.reach - self.full))
        if ramp <= 0.0:
            return None
        h = skeleton.end_effectors[self.grip.hand]
        J = me.jacobian[h, 1]
        if self.grip.own:
            J = J - me.jacobian[skeleton.end_effectors[self.grip.target], 1]
        landmark = self.grip.landmark(skeleton, me.pose if self.grip.own else ctx.other.pose)
        if self.held is not None:  # closed on the defender: keep the hand where it holds the landmark
            b = landmark - me.pose.frames[skeleton.segment_frames[h], :3, :3] @ self.held - me.segments[h, 1]
            norm, reach = float(np.linalg.norm(b)), self.max_speed * ctx.dt
            if norm > reach:
                b *= reach / norm
            return TaskRows(J, b, np.full(3, self.weight * ramp))
        toward = landmark - me.segments[h, 1]
        toward /= max(float(np.linalg.norm(toward)), 1e-9)
        b = toward * float(np.clip(remaining, -self.max_speed * ctx.dt, self.max_speed * ctx.dt))
        return TaskRows(J, b, np.full(3, self.weight * ramp))


@dataclass
class HeldGripTask(Task):
    """A closed grip holds the defender (its own step): the gripped landmark keeps its place in the
    attacker's hand, so a hand that moves or turns carries the limb (a hammerlock folds the arm, an arm
    drag pulls it, a front headlock pulls the head down).

    ``held`` (3,) is where the landmark was in the hand's frame when the grip closed (``Duel.held``).
    Rows: J_landmark x ≈ clip(h + R_hand·held − l, v·dt), l the landmark, h and R_hand the attacker's
    hand point and frame (fixed in this step). J_landmark is the segment's point Jacobian at
    ``fraction`` (the offset's own turning is left out: offsets are a few cm). The weight is below a
    drag's 200, so a player's drag beats the grip; the Duel lets go of a grip pulled open by more than
    ``GRIP_RELEASE``.
    """

    grip: Grip
    held: np.ndarray
    #: (dof,) bool: the joints the grip may move (a limb's own, up to the trunk: ``Compliance.chain_dofs``
    #: of the gripped segment; all joints for a trunk landmark). None: every DOF.
    dofs: np.ndarray | None = None
    weight: float = 120.0
    max_speed: float = 1.2  # m/s

    @staticmethod
    def hand_frame(skeleton: Skeleton, pose: Pose, grip: Grip) -> tuple[np.ndarray, np.ndarray]:
        """The gripping hand's point (3,) and its segment's frame rotation (3, 3) on the attacker's pose."""
        h = skeleton.end_effectors[grip.hand]
        return pose.segments[h, 1], pose.frames[skeleton.segment_frames[h], :3, :3]

    def rows(self, ctx: StepContext) -> TaskRows:
        skeleton, me = ctx.skeleton, ctx.me
        s = skeleton.segment_index[self.grip.target]
        J = (1.0 - self.grip.fraction) * me.jacobian[s, 0] + self.grip.fraction * me.jacobian[s, 1]
        if self.dofs is not None:  # a gripped arm moves at its own joints, not by hauling the body along
            J = J * self.dofs
        hand, rotation = self.hand_frame(skeleton, ctx.other.pose, self.grip)
        error = hand + rotation @ self.held - self.grip.landmark(skeleton, me.pose)
        norm, reach = float(np.linalg.norm(error)), self.max_speed * ctx.dt
        if norm > reach:
            error *= reach / norm
        return TaskRows(J, error, np.full(3, self.weight))


@dataclass
class WritheOnlyTask(Task):
    """IK mode (paper §4.4, end): keep the chain pair's total writhe, 1ᵀ(t + G x) = w_d, and nothing
    else, so tangled parts stay tangled while the player drags."""

    tangle: Tangle
    writhe: float
    weight: float = 200.0

    def rows(self, ctx: StepContext) -> TaskRows:
        index, _ = ctx.skeleton.chain_pair_index(self.tangle.attacker_chain, self.tangle.defender_chain)
        G = ctx.dT_dq_flat[index].sum(axis=0)[None, :]
        return TaskRows(G, np.array([self.writhe - ctx.T_flat[index].sum()]), np.array([self.weight]))


@dataclass
class DragTask(Task):
    """Pull a point on a segment toward a world target (the player's pointer), metres.

    ``fraction`` ∈ [0, 1] places the point along the segment (start → end). The per-tick pull is
    clipped to ``max_speed``·dt so a far target is approached, not jumped to.
    """

    segment: int
    fraction: float
    target: np.ndarray
    weight: float = 200.0
    max_speed: float = 2.5  # m/s

    def point(self, ctx: StepContext) -> np.ndarray:
        a, b = ctx.me.segments[self.segment]
        return (1.0 - self.fraction) * a + self.fraction * b

    def rows(self, ctx: StepContext) -> TaskRows:
        J_seg = ctx.me.jacobian[self.segment]
        J = (1.0 - self.fraction) * J_seg[0] + self.fraction * J_seg[1]  # rigid segment: linear in t
        error = np.asarray(self.target, float) - self.point(ctx)
        reach = self.max_speed * ctx.dt
        norm = float(np.linalg.norm(error))
        if norm > reach:
            error *= reach / norm
        return TaskRows(J, error, np.full(3, self.weight))


@dataclass
class PostureTask(Task):
    """Drift the joints back toward a reference posture: keeps the QP well-posed and the wrestler
    natural when nothing else asks for a joint. The trunk — the pelvis's pitch and roll and the spine —
    is stiffer than the limbs: a wrestler reaches with arms and legs, not by folding in half."""

    reference: np.ndarray
    weight: float = 0.05
    trunk_weight: float = 2.0
    gain: float = 0.05  # fraction of the error removed per tick
    #: A yielding defender: the joints of a chain the attacker presses are not held (weight × ``pressed``).
    compliance: Compliance | None = None
    pressed: float = 0.0

    def rows(self, ctx: StepContext) -> TaskRows:
        dofs = ctx.skeleton.posture_dofs
        A = ctx.skeleton.posture_selector
        b = self.gain * (self.reference[dofs] - ctx.me.q[dofs])
        weight = np.where(ctx.skeleton.trunk_dofs[dofs], self.trunk_weight, self.weight)
        if self.compliance is not None:
            weight = np.where(self.compliance.pressed_dofs(ctx)[dofs], weight * self.pressed, weight)
        return TaskRows(A, b, weight)


@dataclass
class DesignedPostureTask(Task):
    """Pull toward a move's designed posture (``designed_posture``, paper §4.3): x_k ≈ ``gain``·(q*_k −
    q_k) over the posture DOFs (pelvis pitch and roll, every joint), weight ``weight``·``scale``.

    The attacker's copy is gated by its tangles' progress (``Duel``: nothing until the writhe is mostly
    there), so topology makes the hold and the posture only shapes it; the defender's copy is the hold
    on the defender ("held" toward the designed defender posture as the attack progresses), below a
    drag's weight and dropped while the player drags. ``reference`` (dof,) a configuration (its root x,
    y, z and yaw unused)."""

    reference: np.ndarray
    scale: float
    weight: float = 4.0
    gain: float = 0.08

    def rows(self, ctx: StepContext) -> TaskRows | None:
        if self.scale <= 0.0:
            return None
        dofs = ctx.skeleton.posture_dofs
        b = self.gain * (self.reference[dofs] - ctx.me.q[dofs])
        return TaskRows(ctx.skeleton.posture_selector, b, np.full(len(dofs), self.weight * self.scale))


@dataclass
class FootContactTask(Task):
    """Planted feet stay put: both endpoints of each foot segment track their anchors (world, m).

    ``anchors`` (n_feet, 2, 3) heel (ankle) then toe; the walking controller moves them, nothing
    else does. The toes hold firm; the heels hold softer, so a strong pull (a deep kneel) can rise
    onto the toes instead of being stopped by the ankles' range.
    """

    feet: tuple[int, ...]
    anchors: np.ndarray
    weight: float = 2000.0
    heel_weight: float = 150.0

    def rows(self, ctx: StepContext) -> TaskRows:
        feet = list(self.feet)
        J = ctx.me.jacobian[feet].reshape(-1, ctx.dof)
        b = (self.anchors - ctx.me.segments[feet]).reshape(-1)
        weight = np.empty((len(feet), 2, 3))
        weight[:, 0], weight[:, 1] = self.heel_weight, self.weight
        return TaskRows(J, b, weight.reshape(-1))


@dataclass
class BalanceTask(Task):
    """Keep the centre of mass (x, y) over the feet's support: track the midpoint of the foot anchors.

    ``lead`` (2,) m: how far the support moved this tick (walking: the feet glide, ``Duel._glide``); the
    centre of mass moves with it as well as ``gain`` of the way to it. Without it the centre of mass
    tracked a walking support only at ``gain`` per tick, lagged by several centimetres, and the QP held
    it back with the arms and spine against the root's walk: an attacker walking in arrived with its right
    shoulder raised 0.5 rad and its neck and spine bent sideways (a rear bear hug's left arm then went
    over the defender's arm, not under it)."""

    support_center: np.ndarray  # (2,) world metres
    weight: float = 100.0
    gain: float = 0.2
    lead: np.ndarray | None = None

    def rows(self, ctx: StepContext) -> TaskRows:
        b = self.gain * (self.support_center - ctx.me.com[:2])
        if self.lead is not None:
            b = b + self.lead
        return TaskRows(ctx.me.com_jacobian[:2], b, np.full(2, self.weight))


@dataclass
class SeparationTask(Task):
    """Overlapping capsules (inherited from the other wrestler's step or a linearisation error), of the
    two bodies or within the solved one (``StepContext.self_pairs``), are pushed apart by up to
    ``rate`` metres per tick; soft, so it can never make the QP infeasible."""

    weight: float = 500.0
    rate: float = 0.01  # m per tick
    #: A yielding defender's step leaves its yielding segments' overlaps to ``YieldTask``.
    compliance: Compliance | None = None

    def rows(self, ctx: StepContext) -> TaskRows | None:
        parts = []
        for near, own in ((ctx.near_pairs, False), (ctx.self_pairs, True)):
            overlap = near.clearance < 0.0
            if self.compliance is not None and not own:
                overlap &= ~self.compliance.yielding[near.j]
            overlapping = near.subset(overlap)
            if len(overlapping.i):
                parts.append((ctx.clearance_jacobian(overlapping, own), overlapping.clearance))
        if not parts:
            return None
        push = np.minimum(-np.concatenate([c for _, c in parts]) + 0.002, self.rate)
        return TaskRows(np.concatenate([J for J, _ in parts]), push, np.full(len(push), self.weight))


@dataclass
class YieldTask(Task):
    """A yielding defender (its own step): where the attacker pressed a yielding segment past contact
    or pushed its writhe past σ (``Compliance``, allowed in the attacker's step), give way.

    Contact rows: ∇clearance·x ≈ min(skin − clearance, ``rate``) — the pressed point moves out along the
    contact normal by the penetration. Writhe rows: G_ij x ≈ −sign(T_ij)·min(|T_ij| − σ, ``writhe_rate``)
    — back under the bound, weighted ``writhe_scale`` times the contact weight (writhe per metre of
    approach is ~5–20 at these distances). Weights are the segment's ``Compliance.weight``, below a
    drag's, so a player's drag holds a limb against the pressure; the limits stay hard either way.

    Giving way is passive: while anything is pressed, one row per tangle in ``hold`` keeps its writhe,
    1ᵀG_block x ≈ 0 (weight ``hold_weight``), so the defender's own step does not twist the attack's
    tangles back and forth (it did: the arm drag's writhe swung between −0.16 and −0.58 around −0.3).
    The Duel passes no tangles while the player drags.
    """

    compliance: Compliance
    hold: tuple[Tangle, ...] = ()
    rate: float = 0.01  # m per tick
    writhe_rate: float = 0.02  # per tick
    writhe_scale: float = 0.2
    hold_weight: float = 20.0

    def rows(self, ctx: StepContext) -> TaskRows | None:
        c = self.compliance
        contacts = c.contacts(ctx)
        pressed = c.pressed_writhe(ctx)
        if len(contacts.i) == 0 and len(pressed) == 0:
            return None
        G = ctx.dT_dq_flat
        t = ctx.T_flat[pressed]
        n_def = ctx.T.shape[1]
        A = [ctx.clearance_jacobian(contacts), G[pressed]]
        b = [np.minimum(c.skin - contacts.clearance, self.rate),
             -np.sign(t) * np.minimum(np.abs(t) - c.sigma_bound, self.writhe_rate)]
        w = [c.weight[contacts.j], self.writhe_scale * c.weight[pressed % n_def]]
        for tangle in self.hold:
            index, _ = ctx.skeleton.chain_pair_index(tangle.attacker_chain, tangle.defender_chain)
            A.append(G[index].sum(axis=0)[None, :])
            b.append(np.zeros(1))
            w.append(np.array([self.hold_weight]))
        return TaskRows(np.concatenate(A), np.concatenate(b), np.concatenate(w))


@dataclass
class RootTask(Task):
    """Locomotion in the free phase: move the root (x, y, heading) toward a target at bounded speed."""

    target_xy: np.ndarray
    target_heading: float
    weight: float = 500.0
    max_speed: float = 1.2  # m/s
    max_turn: float = 2.5  # rad/s
    dofs: tuple[int, int, int] = field(default=(0, 1, 3))

    def step(self, q: np.ndarray, dt: float) -> tuple[np.ndarray, float]:
        """This tick's commanded root motion from ``q``: planar step (2,) m and turn (rad), speed-bounded."""
        step = np.asarray(self.target_xy, float) - q[:2]
        reach = self.max_speed * dt
        norm = math.sqrt(float(step @ step))
        if norm > reach:
            step *= reach / norm
        turned = float(self.target_heading - q[3])
        turn = math.atan2(math.sin(turned), math.cos(turned))  # wrapped to (−π, π]
        return step, min(max(turn, -self.max_turn * dt), self.max_turn * dt)

    def rows(self, ctx: StepContext) -> TaskRows:
        step, turn = self.step(ctx.me.q, ctx.dt)
        A = _selector(ctx.dof, self.dofs)
        return TaskRows(A, np.array([step[0], step[1], turn]), np.full(3, self.weight))


@functools.cache
def _selector(dof: int, dofs: tuple[int, ...]) -> np.ndarray:
    """Rows ``dofs`` of the (dof × dof) identity (read-only, cached)."""
    rows = np.eye(dof)[list(dofs)]
    rows.setflags(write=False)
    return rows
