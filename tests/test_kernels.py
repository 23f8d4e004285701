"""Every compiled kernel against its numpy reference (values and gradients to ~1e-10), on random and
adversarial inputs, and the TOPOWRESTLE_KERNELS switch.

Each comparison calls the same public function twice, once under ``kernels.use("numpy")`` (the
reference) and once under ``kernels.use("numba")`` (the kernel), so the dispatch is tested as well.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from topowrestle import kernels
from topowrestle.control.context import NEAR_CLEARANCE, BodyState, PairState, StepContext
from topowrestle.control.geometry import segment_distance_rows, segment_distances
from topowrestle.control.limits import CapsuleClearance, SelfClearance, StepBound, SupportLimit, WritheBound
from topowrestle.control.step import assemble_qp, build_problem
from topowrestle.control.tasks import Tangle, Task, WritheTask
from topowrestle.topology import TopologyCoordinates, desired_writhe_matrix, writhe_matrix, writhe_matrix_and_gradient

pytestmark = pytest.mark.unit

RTOL = 1e-10


def both(fn, *args, **kwargs):
    """(reference result, compiled result) of one call."""
    with kernels.use("numpy"):
        ref = fn(*args, **kwargs)
    with kernels.use("numba"):
        out = fn(*args, **kwargs)
    return ref, out


def close(ref: np.ndarray, out: np.ndarray, rtol: float = RTOL) -> None:
    """Equal to ~1e-10 relative to the array's scale (gradients near a touch are large)."""
    ref, out = np.asarray(ref), np.asarray(out)
    assert ref.shape == out.shape
    assert out.dtype == ref.dtype or (ref.dtype.kind == out.dtype.kind == "i")
    scale = max(1.0, float(np.abs(ref).max(initial=0.0)))
    np.testing.assert_allclose(out, ref, rtol=rtol, atol=rtol * scale)



# ---------------------------------------------------------------- forward kinematics + Jacobian
def random_configurations(skeleton, rng, n):
    q = skeleton.neutral() + rng.normal(0.0, 0.8, (n, skeleton.dof))
    q[:, :3] = rng.normal(0.0, 1.0, (n, 3))
    return q


def test_forward_kinematics_matches_reference(skeleton):
    rng = np.random.default_rng(0)
    for q in [skeleton.neutral(), skeleton.placed(1.0, -2.0, 2.5), *random_configurations(skeleton, rng, 20)]:
        ref, out = both(skeleton.pose, q)
        for field in ("segments", "frames", "axes", "axis_origins", "q"):
            close(getattr(ref, field), getattr(out, field))
        close(*both(skeleton.segment_jacobian, ref))
        close(*both(skeleton.segment_jacobian, q))  # from q: FK inside


def test_forward_kinematics_batched_and_strided_input(skeleton):
    rng = np.random.default_rng(1)
    Q = random_configurations(skeleton, rng, 5)
    ref, out = both(skeleton.pose, Q)
    close(ref.segments, out.segments)
    close(ref.frames, out.frames)
    close(*both(skeleton.segment_jacobian, ref))
    # a non-contiguous view (every other row of a wider array) gives the same answer
    wide = np.repeat(Q, 2, axis=0)[::2]
    close(*both(lambda q: skeleton.pose(q).segments, wide))


def test_center_of_mass_and_its_jacobian(skeleton):
    rng = np.random.default_rng(7)
    for q in random_configurations(skeleton, rng, 5):
        pose = skeleton.pose(q)
        close(*both(skeleton.center_of_mass, pose))
        close(*both(skeleton.com_jacobian, skeleton.segment_jacobian(pose)))


def test_segment_jacobian_matches_finite_differences_when_compiled(skeleton):
    rng = np.random.default_rng(2)
    q = random_configurations(skeleton, rng, 1)[0]
    with kernels.use("numba"):
        J = skeleton.segment_jacobian(q)
        h = 1e-6
        for k in (0, 4, 10, 25, 41):
            dq = np.zeros(skeleton.dof)
            dq[k] = h
            fd = (skeleton.segments(q + dq) - skeleton.segments(q - dq)) / (2 * h)
            np.testing.assert_allclose(J[..., k], fd, atol=1e-7)


# ---------------------------------------------------------------- GLI + gradient of all pairs
def adversarial_segments() -> tuple[np.ndarray, np.ndarray]:
    """Pairs that hit every guard: shared endpoints, touching, parallel, collinear, zero length."""
    s1, s2 = [], []

    def add(a, b, c, d):
        s1.append([a, b])
        s2.append([c, d])

    add([0, 0, 0], [1, 0, 0], [1, 0, 0], [2, 1, 0])  # shared endpoint (adjacent segments)
    add([0, 0, 0], [1, 0, 0], [0, 0, 0], [0, 1, 1])  # shared start
    add([0, 0, 0], [1, 0, 0], [0.5, 0, 0], [0.5, 1, 0])  # touching: c on a→b
    add([0, 0, 0], [1, 0, 0], [0.5, -1, 0], [0.5, 1, 0])  # crossing in one plane (N = 0)
    add([0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0])  # parallel
    add([0, 0, 0], [1, 0, 0], [0, 1e-13, 0], [1, 1e-13, 0])  # parallel, nearly touching
    add([0, 0, 0], [1, 0, 0], [2, 0, 0], [3, 0, 0])  # collinear
    add([0, 0, 0], [0, 0, 0], [0, 1, 0], [1, 1, 1])  # zero-length first segment
    add([0, 0, 0], [1, 0, 0], [0.3, 0.2, 0.1], [0.3, 0.2, 0.1])  # zero-length second segment
    add([0, 0, 0], [0, 0, 0], [0, 0, 0], [0, 0, 0])  # everything at one point
    add([0, 0, 0], [1, 0, 0], [0.5, -1, 1e-9], [0.5, 1, 1e-9])  # nearly crossing: a large gradient
    add([0, 0, 0], [1, 0, 0], [0.5, -1, 1], [0.5, 1, 1])  # a clean skew pair
    add([0, 0, 0], [1, 0, 0], [1 + 1e-14, 0, 0], [2, 1, 0])  # almost-shared endpoint
    return np.array(s1, float), np.array(s2, float)


def test_writhe_matrix_and_gradient_random(skeleton):
    rng = np.random.default_rng(3)
    for n1, n2 in ((20, 20), (1, 7), (6, 1), (3, 5)):
        s1, s2 = rng.normal(size=(n1, 2, 3)), rng.normal(size=(n2, 2, 3))
        (T0, g0), (T1, g1) = both(writhe_matrix_and_gradient, s1, s2)
        close(T0, T1)
        close(g0, g1)
        close(*both(writhe_matrix, s1, s2))


def test_writhe_matrix_and_gradient_adversarial():
    s1, s2 = adversarial_segments()
    # every pair against every pair: 13 × 13 mixes of the cases, and the diagonal is the cases themselves
    (T0, g0), (T1, g1) = both(writhe_matrix_and_gradient, s1, s2)
    assert np.all(np.isfinite(T1)) and np.all(np.isfinite(g1))
    close(T0, T1)
    # Near a crossing the gradient is a difference of terms of size ~1/distance, so rounding leaves
    # ~1e-16/distance in either implementation: compare each pair on its own scale, 1/distance.
    dist = segment_distances(s1[:, None, 0], s1[:, None, 1], s2[None, :, 0], s2[None, :, 1]).distance
    scale = np.maximum(1.0, 1.0 / np.maximum(dist, 1e-9))[:, :, None, None]
    assert np.all(np.abs(g1 - g0) <= RTOL * scale * np.maximum(1.0, np.abs(g0)))
    clean = dist > 1e-6
    close(g0[clean], g1[clean])
    diag = np.arange(len(s1))
    assert np.all(T1[diag[:10], diag[:10]] == 0.0)  # the degenerate cases are guarded to 0 ...
    assert abs(T1[11, 11]) > 0.01  # ... the clean skew pair is not


def test_writhe_matrix_of_two_bodies(skeleton):
    rng = np.random.default_rng(4)
    for q0, q1 in zip(random_configurations(skeleton, rng, 5), random_configurations(skeleton, rng, 5),
                      strict=True):
        q1[:3] = q0[:3] + rng.normal(0, 0.2, 3)  # close enough to tangle
        a, b = skeleton.segments(q0), skeleton.segments(q1)
        (T0, g0), (T1, g1) = both(writhe_matrix_and_gradient, a, b)
        close(T0, T1)
        close(g0, g1)
        (T0, _), (T1, _) = both(writhe_matrix_and_gradient, a, a)  # a body with itself: shared endpoints
        close(T0, T1)


# ---------------------------------------------------------------- capsule distances
def adversarial_capsule_rows() -> tuple[np.ndarray, ...]:
    rows = [
        ([0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]),  # parallel, overlapping in projection
        ([0, 0, 0], [1, 0, 0], [2, 1, 0], [3, 1, 0]),  # parallel, disjoint projections
        ([0, 0, 0], [1, 0, 0], [2, 0, 0], [3, 0, 0]),  # collinear
        ([0, 0, 0], [1, 0, 0], [0.5, 0, 0], [0.5, 1, 0]),  # touching (distance 0)
        ([0, 0, 0], [1, 0, 0], [0.5, -1, 0], [0.5, 1, 0]),  # crossing
        ([0, 0, 0], [1, 0, 0], [1, 0, 0], [1, 1, 1]),  # shared endpoint
        ([0, 0, 0], [0, 0, 0], [0, 1, 0], [1, 1, 0]),  # point vs segment
        ([0, 0, 0], [1, 0, 0], [0.2, 0.3, 0.4], [0.2, 0.3, 0.4]),  # segment vs point
        ([0.1, 0.2, 0.3], [0.1, 0.2, 0.3], [0.1, 0.2, 0.3], [0.1, 0.2, 0.3]),  # point on point
        ([0, 0, 0], [1, 0, 0], [-0.5, 0.5, 0], [-0.5, 0.5, 1]),  # closest at an endpoint (clamped s)
        ([0, 0, 0], [1, 0, 0], [0.3, 1, 1], [0.6, 1, 1 + 1e-13]),  # nearly parallel
    ]
    return tuple(np.array(col, float) for col in zip(*rows, strict=True))


def compare_distances(ref, out) -> None:
    for field in ("distance", "s", "t", "normal", "gradient"):
        close(getattr(ref, field), getattr(out, field))


def test_segment_distances_adversarial_and_random():
    compare_distances(*both(segment_distance_rows, *adversarial_capsule_rows()))
    rng = np.random.default_rng(5)
    pts = rng.normal(size=(4, 200, 3))
    compare_distances(*both(segment_distance_rows, *pts))
    compare_distances(*both(segment_distances, pts[0][:10, None], pts[1][:10, None], pts[2][None, :7],
                            pts[3][None, :7]))  # broadcast form
    compare_distances(*both(segment_distance_rows, *(np.zeros((0, 3)),) * 4))  # no rows


def step_context(skeleton, q0, q1, side):
    pair = PairState.of(BodyState.of(skeleton, q0), BodyState.of(skeleton, q1))
    return StepContext.of(skeleton, pair, side, 1 / 60)


def test_near_pairs_and_clearance_jacobian(skeleton):
    rng = np.random.default_rng(6)
    seen = 0
    for _ in range(8):
        q0 = skeleton.neutral() + rng.normal(0, 0.3, skeleton.dof)
        q1 = skeleton.placed(*rng.uniform(0.1, 0.45, 2), rng.uniform(-np.pi, np.pi),
                             q=skeleton.neutral() + rng.normal(0, 0.3, skeleton.dof))
        q0[:3] = skeleton.neutral()[:3]
        for side in (0, 1):
            with kernels.use("numpy"):
                ref_ctx = step_context(skeleton, q0, q1, side)
                ref = ref_ctx.near_pairs
                ref_J = ref_ctx.clearance_jacobian(ref)
            with kernels.use("numba"):
                ctx = step_context(skeleton, q0, q1, side)
                out = ctx.near_pairs
                out_J = ctx.clearance_jacobian(out)
            np.testing.assert_array_equal(out.i, ref.i)
            np.testing.assert_array_equal(out.j, ref.j)
            close(ref.clearance, out.clearance)
            close(ref.gradient, out.gradient)
            close(ref_J, out_J)
            assert np.all(out.clearance < NEAR_CLEARANCE)
            seen += len(out.i)
    assert seen > 20  # the bodies were close enough for the test to mean something


# ---------------------------------------------------------------- T_d
@pytest.mark.parametrize("n1, n2", [(1, 1), (1, 6), (5, 1), (4, 5), (7, 7), (10, 3)])
def test_desired_writhe_matrix(n1, n2):
    rng = np.random.default_rng(n1 * 10 + n2)
    cases = [(1.0, (0.0, 0.0), np.pi / 4), (-2.5, (0.3, -0.2), 0.0), (0.7, (0.0, 0.0), -np.pi / 4),
             (1.0, (0.49, 0.49), 0.1), (1.0, (3.0, 3.0), 0.0),  # every point outside: zeros
             (0.0, (0.1, 0.1), 0.3)]
    cases += [(rng.normal(), tuple(rng.uniform(-0.6, 0.6, 2)), rng.uniform(-np.pi / 4, np.pi / 4))
              for _ in range(20)]
    for w, c, d in cases:
        close(*both(desired_writhe_matrix, n1, n2, w, c, d))


def test_topology_coordinates(skeleton):
    from topowrestle.topology import topology_coordinates

    rng = np.random.default_rng(8)
    single = np.zeros((4, 5))
    single[2, 3] = 0.7
    diagonal = np.diag([0.2, -0.3, 0.4, 0.1])
    cases = [rng.normal(size=(n1, n2)) for n1, n2 in ((1, 1), (3, 7), (7, 3), (20, 20))]
    cases += [np.zeros((3, 4)), single, diagonal, diagonal[::-1], np.full((5, 5), 1e-13)]
    with kernels.use("numpy"):
        T_choke = writhe_matrix_and_gradient(skeleton.segments(skeleton.neutral()),
                                             skeleton.segments(skeleton.placed(-0.3, 0.0, 0.0)))[0]
    cases.append(T_choke[:7, :4])
    for T in cases:
        ref, out = both(topology_coordinates, T)
        close(np.array([ref.writhe, *ref.center, ref.density]), np.array([out.writhe, *out.center, out.density]))


# ---------------------------------------------------------------- task and limit rows
def rows_of(obj, ctx, step):
    """Every array a task's or limit's rows (and box) are made of, in order (None: no rows)."""
    if isinstance(obj, Task):
        r = obj.rows(ctx)
        return None if r is None else [r.A, r.b, r.weight]
    r, box = obj.rows(ctx, step), obj.box(ctx)
    return [*(() if r is None else (r.A, r.l, r.u)), *(() if box is None else box)]


def compare_rows(ref, out, what, rtol: float = RTOL):
    assert (ref is None) == (out is None), what
    if ref is None:
        return
    assert len(ref) == len(out), what
    for a, b in zip(ref, out, strict=True):
        a, b = np.asarray(a, float), np.asarray(b, float)
        assert a.shape == b.shape, what
        finite = np.isfinite(a)
        np.testing.assert_array_equal(np.isfinite(b), finite, err_msg=what)
        np.testing.assert_array_equal(b[~finite], a[~finite], err_msg=what)
        close(a[finite], b[finite], rtol)


@pytest.fixture(scope="module")
def duel_states(skeleton):
    """(pair, side, tasks, limits) of both steps, sampled from a yielding rear choke closing and
    holding, with the defender dragged away, and from free play with both players dragging."""
    from topowrestle.control.duel import Duel
    from topowrestle.control.moves import load_moves
    from topowrestle.control.simulate import start_configurations

    move = load_moves(skeleton)["rear_choke"]
    hand = skeleton.end_effectors["right_hand"]
    states = []
    with kernels.use("numba"):
        for attack in (True, False):
            duel = Duel(skeleton, *start_configurations(skeleton, move))
            duel.set_roles(0, move if attack else None)
            for k in range(240):
                if attack and k == 150:
                    duel.set_drag(1, 0, hand, 1.0, np.array([0.3, -0.4, 1.2]))
                if not attack:
                    for w in (0, 1):
                        chest = duel.body(1 - w).segments[skeleton.segment_index["chest"]].mean(axis=0)
                        circle = [0.25 * np.cos(k / 30 + w), 0.25 * np.sin(k / 30 + w), 0.0]
                        duel.set_drag(w, 0, hand, 1.0, chest + circle)
                if k % 30 == 29:
                    for side, wrestler in ((0, duel.attacker), (1, duel.defender)):
                        limits = [*duel.limits, SupportLimit(duel.wrestlers[wrestler].foot_anchors)]
                        if side == 0 and duel.move is not None:
                            limits.append(duel._upright())
                        states.append((duel.pair, side, duel._tasks(wrestler), limits))
                duel.tick()
    return states


def clearance_rtol(obj, ctx) -> float:
    """The tolerance of a limit's rows: RTOL, or for capsule-clearance rows RTOL / sin of the most
    nearly parallel near pair's angle. Near-parallel capsules (a standing defender's two shins,
    sin ∠ ~1e-4) let the closest points slide along the axes, so the two paths' last-bit differences
    in the inputs grow by ~1/sin in the gradient (measured 9e-9 on shin × shin, sin ∠ = 1.6e-4)."""
    if isinstance(obj, SelfClearance):
        near, segments = ctx.self_pairs, (ctx.me.segments, ctx.me.segments)
    elif isinstance(obj, CapsuleClearance):  # (attacker × defender pairs, whoever is solved)
        near, segments = ctx.near_pairs, (ctx.pair.attacker.segments, ctx.pair.defender.segments)
    else:
        return RTOL
    if not len(near.i):
        return RTOL
    a = segments[0][near.i, 1] - segments[0][near.i, 0]
    b = segments[1][near.j, 1] - segments[1][near.j, 0]
    sin = np.linalg.norm(np.cross(a, b), axis=1) / np.linalg.norm(a, axis=1) / np.linalg.norm(b, axis=1)
    return RTOL / max(float(sin.min()), 1e-6)


def test_task_and_limit_rows_match_reference_on_duel_states(skeleton, duel_states):
    """Every task's and limit's rows, and the assembled QP, with the compiled row builders
    (``control/_row_kernels.py``) against the numpy reference, on states of real duels."""
    step = StepBound().vector(skeleton.dof)
    seen: dict[str, int] = {}
    for pair, side, tasks, limits in duel_states:
        contexts = {}
        for name in kernels.BACKENDS:
            with kernels.use(name):
                contexts[name] = StepContext.of(skeleton, pair, side, 1 / 60)
        for obj in [*tasks, *limits]:
            with kernels.use("numpy"):
                ref = rows_of(obj, contexts["numpy"], step)
            with kernels.use("numba"):
                out = rows_of(obj, contexts["numba"], step)
            compare_rows(ref, out, f"{type(obj).__name__} (side {side})", clearance_rtol(obj, contexts["numpy"]))
            label = type(obj).__name__
            if isinstance(obj, WritheTask) and ref is not None:
                block, _ = skeleton.chain_pair_index(obj.tangle.attacker_chain, obj.tangle.defender_chain)
                label += " with coordinate rows" if len(ref[1]) > block.size + 1 else ""
            if ref and len(ref[0]):
                seen[label] = seen.get(label, 0) + 1
        problems = []
        for name in kernels.BACKENDS:
            with kernels.use(name):
                problems.append(build_problem(contexts[name], tasks, limits, 0.02))
        ref_p, out_p = problems
        compare_rows([ref_p.P, ref_p.q, ref_p.A, ref_p.l, ref_p.u, ref_p.lb, ref_p.ub],
                     [out_p.P, out_p.q, out_p.A, out_p.l, out_p.u, out_p.lb, out_p.ub], f"problem (side {side})",
                     max(clearance_rtol(limit, contexts["numpy"]) for limit in limits))
        assert ref_p.row_groups == out_p.row_groups
    # every compiled builder was exercised with rows to compare
    for label in ("WritheTask", "WritheTask with coordinate rows", "YieldTask", "WritheBound", "CapsuleClearance",
                  "SelfClearance", "Floor", "SupportLimit", "SeparationTask", "PostureTask"):
        assert seen.get(label, 0) > 0, (label, seen)


def test_qp_assembly_random_empty_and_conflicting(skeleton):
    """The step's QP assembly (``step.assemble_qp``: cost products, box, widening to admit 0) compiled
    against the reference: random rows, zero weights, no task rows, no limit rows, no box, boxes that
    conflict (lb > ub: resolved toward no motion), infinite and NaN bounds."""
    rng = np.random.default_rng(17)
    dof = skeleton.dof
    cases = []
    for m, k, r in ((40, 3, 25), (1, 1, 1), (0, 2, 10), (12, 0, 0), (78, 4, 60)):
        A = rng.normal(0.0, 1.0, (m, dof)) * (rng.random((m, dof)) < 0.4)  # sparse, as posture rows are
        w = rng.uniform(0.0, 5.0, m)
        w[: m // 4] = 0.0
        lo, hi = rng.normal(-0.1, 0.2, r), rng.normal(0.1, 0.2, r)
        box_lo, box_hi = rng.normal(-0.2, 0.1, (k, dof)), rng.normal(0.2, 0.1, (k, dof))
        cases.append((A, w, rng.normal(0.0, 1.0, m), 0.02, box_lo, box_hi, lo, hi))
    A, w, b, reg, box_lo, box_hi, lo, hi = cases[0]
    box_lo, box_hi, lo, hi = box_lo.copy(), box_hi.copy(), lo.copy(), hi.copy()
    box_lo[0, :5], box_hi[1, :5] = 0.3, -0.3  # conflicting: the box lies on one side of 0
    box_lo[2, 5], box_hi[2, 6] = -np.inf, np.inf
    box_lo[1, 7], hi[3], lo[4] = np.nan, np.nan, -np.inf
    cases.append((A, w, b, reg, box_lo, box_hi, lo, hi))
    for case in cases:
        ref, out = both(assemble_qp, *case)
        for name, r_arr, o_arr in zip(("P", "q", "lb", "ub", "l", "u"), ref, out, strict=True):
            finite = np.isfinite(r_arr)
            np.testing.assert_array_equal(o_arr[~finite], r_arr[~finite], err_msg=name)  # the same inf / NaN
            close(r_arr[finite], o_arr[finite])
        P, _, lb, ub, l, u = out
        assert np.all(~(lb > 0.0)) and np.all(~(ub < 0.0)) and np.all(~(l > 0.0)) and np.all(~(u < 0.0))
        np.testing.assert_allclose(P, P.T, atol=1e-12)


def fake_context(skeleton, T, dT_dq, side=0):
    """A StepContext whose writhe matrix and ∂T/∂q are given (random or degenerate) arrays."""
    body = BodyState.of(skeleton, skeleton.neutral())
    pair = PairState(body, body, T, np.zeros((*T.shape, 4, 3)))
    return StepContext(skeleton, pair, side, 1 / 60, dT_dq)


def test_writhe_task_rows_random_and_degenerate_blocks(skeleton):
    """WritheTask's kernel (element, total-writhe and coordinate rows) on blocks whose coordinates are
    degenerate — empty, a single cell (isotropic), a line, the gate's edges — and on random ones."""
    rng = np.random.default_rng(11)
    n = skeleton.n_segments
    tangle = Tangle("right_arm", "neck_head", 0.4, (0.05, 0.05), -0.4)
    index, (n1, n2) = skeleton.chain_pair_index(tangle.attacker_chain, tangle.defender_chain)
    blocks = [np.zeros((n1, n2)), np.eye(n1, n2) * 0.1]
    single = np.zeros((n1, n2))
    single[1, 1] = 0.4
    line = np.zeros((n1, n2))
    line[:, 0] = 0.1
    blocks += [single, line, -line]
    blocks += [rng.normal(0, 0.1, (n1, n2)) for _ in range(6)]
    gates = (0.4, 0.4 - 0.004, 0.4 - 0.0075, 0.4 - 0.01, 0.3)  # full, partial and no shape rows
    cases = 0
    for block in blocks:
        for goal in gates:
            T = rng.normal(0, 0.05, (n, n))
            if np.abs(block).sum() > 0:
                block = block * (goal / block.sum()) if abs(block.sum()) > 1e-9 else block
            T.reshape(-1)[index] = block.ravel()
            for G in (rng.normal(0, 1.0, (n, n, skeleton.dof)), np.zeros((n, n, skeleton.dof))):
                target = TopologyCoordinates(goal, tuple(rng.uniform(-0.3, 0.3, 2)), rng.uniform(-0.7, 0.7))
                task = WritheTask(tangle, target)
                ctx = fake_context(skeleton, T, G)
                with kernels.use("numpy"):
                    ref = rows_of(task, ctx, None)
                with kernels.use("numba"):
                    out = rows_of(task, fake_context(skeleton, T, G), None)
                compare_rows(ref, out, f"WritheTask block {block.ravel()[:3]} goal {goal}")
                cases += len(ref[1]) > n1 * n2 + 1
    assert cases > 10  # the coordinate rows were compared, not only the element rows


def test_writhe_bound_rows_random_and_beyond_sigma(skeleton):
    from topowrestle.control.limits import Compliance

    rng = np.random.default_rng(12)
    n = skeleton.n_segments
    step = StepBound().vector(skeleton.dof)
    compliance = Compliance.of(skeleton)
    for scale in (0.0, 0.05, 1.0, 5.0):
        T = rng.normal(0, 0.15, (n, n))
        T[0, :3] = [0.2, -0.2, 0.5]  # on σ and beyond it (relaxed to |T|)
        G = rng.normal(0, scale, (n, n, skeleton.dof))
        for side in (0, 1):
            pressing = rng.uniform(0.0, 1.0, (n, n))  # per pair (``Duel._update_pressing``)
            for limit in (WritheBound(), WritheBound(compliance=compliance), WritheBound(sigma=2.0),
                          WritheBound(compliance=compliance, pressing=pressing)):
                with kernels.use("numpy"):
                    ref = rows_of(limit, fake_context(skeleton, T, G, side), step)
                with kernels.use("numba"):
                    out = rows_of(limit, fake_context(skeleton, T, G, side), step)
                compare_rows(ref, out, f"WritheBound scale {scale} side {side}")


def test_self_pairs_floor_and_support_on_folded_and_sunk_bodies(skeleton):
    """Self pairs (bounding-sphere prune, exact distance, two-sided Jacobian), the floor's rows and
    the support rectangle on random bodies folded into themselves and sunk into the floor."""
    from topowrestle.control.limits import Floor

    rng = np.random.default_rng(13)
    step = StepBound().vector(skeleton.dof)
    seen_self, seen_floor = 0, 0
    for k in range(12):
        q = skeleton.neutral() + rng.normal(0, 0.9 if k % 2 else 0.3, skeleton.dof)
        q[:3] = (0.0, 0.0, rng.uniform(0.3, 1.0))
        q[3] = rng.uniform(-np.pi, np.pi)
        anchors = rng.normal(0, 0.3, (2, 2, 3))
        limits = (SelfClearance(), CapsuleClearance(), Floor(), Floor(near=0.5), SupportLimit(anchors))
        for side in (0, 1):
            contexts = {}
            for name in kernels.BACKENDS:
                with kernels.use(name):
                    contexts[name] = step_context(skeleton, q, skeleton.placed(0.3, 0.1, 2.0), side)
            ref_pairs, out_pairs = contexts["numpy"].self_pairs, contexts["numba"].self_pairs
            np.testing.assert_array_equal(out_pairs.i, ref_pairs.i)
            np.testing.assert_array_equal(out_pairs.j, ref_pairs.j)
            close(ref_pairs.clearance, out_pairs.clearance)
            close(ref_pairs.gradient, out_pairs.gradient)
            seen_self += len(ref_pairs.i)
            for limit in limits:
                with kernels.use("numpy"):
                    ref = rows_of(limit, contexts["numpy"], step)
                with kernels.use("numba"):
                    out = rows_of(limit, contexts["numba"], step)
                compare_rows(ref, out, f"{type(limit).__name__} pose {k} side {side}")
                seen_floor += isinstance(limit, Floor) and ref is not None and len(ref) > 0
    assert seen_self > 20 and seen_floor > 5


# ---------------------------------------------------------------- a whole tick
def test_a_duel_follows_the_same_trajectory_with_either_backend(skeleton):
    """200 ticks of a yielding rear choke with the defender dragged away (every task and limit of a
    hold: tangles with their coordinate rows, grips, designed postures, yielding, self-clearance):
    the compiled path and the reference stay together to rounding (measured ≤ 1e-12 at every tick)."""
    from topowrestle.control.duel import Duel
    from topowrestle.control.moves import load_moves
    from topowrestle.control.simulate import start_configurations

    move = load_moves(skeleton)["rear_choke"]
    trajectories = []
    for name in ("numpy", "numba"):
        with kernels.use(name):
            duel = Duel(skeleton, *start_configurations(skeleton, move))
            duel.set_roles(0, move)
            duel.set_drag(1, 0, skeleton.end_effectors["right_hand"], 1.0, np.array([0.3, -0.4, 1.2]))
            q = []
            for _ in range(200):
                duel.tick()
                q.append(np.concatenate([duel.q(0), duel.q(1)]))
            trajectories.append(np.array(q))
    np.testing.assert_allclose(trajectories[1], trajectories[0], rtol=0, atol=2e-12)


# ---------------------------------------------------------------- the switch
PROBE = """
import json, sys
import numpy as np
from topowrestle import kernels
from topowrestle.body import load_skeleton
from topowrestle.control.duel import Duel
sk = load_skeleton()
duel = Duel(sk, sk.neutral(), sk.placed(0.5, 0.0, np.pi))
duel.tick()
print(json.dumps({"backend": kernels.backend(), "numba_imported": "numba" in sys.modules,
                  "kernel_modules": sorted(m for m in sys.modules if m.endswith("_kernels"))}))
"""


def probe(value: str | None) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k != kernels.ENV_VAR}
    if value is not None:
        env[kernels.ENV_VAR] = value
    return subprocess.run([sys.executable, "-c", PROBE], env=env, capture_output=True, text=True, timeout=300)


@pytest.mark.process
def test_switch_numpy_runs_the_reference_path_and_never_imports_numba():
    result = probe("numpy")
    assert result.returncode == 0, result.stderr
    report = json.loads(result.stdout)
    assert report == {"backend": "numpy", "numba_imported": False, "kernel_modules": []}


@pytest.mark.process
def test_default_runs_the_compiled_kernels():
    result = probe(None)
    assert result.returncode == 0, result.stderr
    report = json.loads(result.stdout)
    assert report["backend"] == "numba" and report["numba_imported"]
    assert {"topowrestle.body._fk_kernels", "topowrestle.topology._gli_kernels",
            "topowrestle.control._kernels"} <= set(report["kernel_modules"])


@pytest.mark.process
def test_switch_refuses_an_unknown_value_with_a_clear_error():
    result = probe("fortran")
    assert result.returncode != 0
    assert "TOPOWRESTLE_KERNELS='fortran'" in result.stderr and "numba, numpy" in result.stderr


def test_use_restores_the_previous_backend_and_refuses_unknown_names():
    before = kernels.backend()
    with kernels.use("numpy"):
        assert not kernels.compiled()
        with kernels.use("numba"):
            assert kernels.compiled()
        assert kernels.backend() == "numpy"
    assert kernels.backend() == before
    with pytest.raises(kernels.KernelConfigError), kernels.use("cuda"):
        pass


@pytest.mark.process
def test_the_cache_directory_is_chosen_before_numba_is_imported(tmp_path):
    """NUMBA_CACHE_DIR wins, then TOPOWRESTLE_NUMBA_CACHE, then var/numba-cache in the repository."""
    code = "import topowrestle.kernels as k, numba; print(numba.config.CACHE_DIR); print(k.cache_dir())"
    base = {k: v for k, v in os.environ.items() if k not in ("NUMBA_CACHE_DIR", "TOPOWRESTLE_NUMBA_CACHE")}
    cases = [({}, str(kernels.DEFAULT_CACHE_DIR)),
             ({"TOPOWRESTLE_NUMBA_CACHE": str(tmp_path / "ours")}, str(tmp_path / "ours")),
             ({"TOPOWRESTLE_NUMBA_CACHE": str(tmp_path / "ours"), "NUMBA_CACHE_DIR": str(tmp_path / "numba")},
              str(tmp_path / "numba"))]
    for extra, expected in cases:
        # numba imported after topowrestle.kernels, as every kernel module does
        result = subprocess.run([sys.executable, "-c", code], env={**base, **extra}, capture_output=True, text=True,
                                timeout=120)
        assert result.returncode == 0, result.stderr
        assert result.stdout.split() == [expected, expected]
