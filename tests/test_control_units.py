"""Control building blocks: geometry, QP backends, limits' pruning, step acceptance, moves."""

import json
import math

import numpy as np
import pytest

from topowrestle.control import (
    SOLVERS,
    BodyState,
    Duel,
    MoveError,
    PairState,
    Placement,
    QPResult,
    QProblem,
    QPSolver,
    StepBound,
    StepContext,
    WritheBound,
    build_problem,
    chain_rule,
    load_moves,
    make_solver,
    parse_move,
    take_step,
)
from topowrestle.control.geometry import segment_distances
from topowrestle.control.limits import CapsuleClearance, Floor, JointLimits, SelfClearance
from topowrestle.control.tasks import DragTask, PostureTask
from topowrestle.topology import writhe_matrix

pytestmark = pytest.mark.unit



def close_pair(skeleton, seed=0):
    """Attacker right behind the defender with random joint angles: many near pairs."""
    rng = np.random.default_rng(seed)
    q_a = skeleton.placed(-0.3, 0.0, 0.0)
    q_a[6:] += rng.normal(0, 0.3, skeleton.dof - 6)
    q_a = skeleton.clip(q_a)
    return PairState.of(BodyState.of(skeleton, q_a), BodyState.of(skeleton, skeleton.neutral()))


# ---------------------------------------------------------------- geometry
def test_segment_distance_is_the_minimum_over_both_segments():
    rng = np.random.default_rng(1)
    a, b, c, d = rng.normal(size=(4, 300, 3))
    result = segment_distances(a, b, c, d)
    s = np.linspace(0, 1, 301)
    for k in range(0, 300, 7):
        p = a[k] + s[:, None] * (b[k] - a[k])
        q = c[k] + s[:, None] * (d[k] - c[k])
        brute = np.linalg.norm(p[:, None] - q[None], axis=-1).min()
        assert result.distance[k] <= brute + 1e-12
        assert result.distance[k] > brute - 1e-3  # the grid is 1/300 fine
        closest = np.linalg.norm(a[k] + result.s[k] * (b[k] - a[k]) - c[k] - result.t[k] * (d[k] - c[k]))
        assert closest == pytest.approx(result.distance[k], abs=1e-12)


def test_segment_distance_handles_parallel_and_point_segments():
    a, b = np.array([0.0, 0, 0]), np.array([1.0, 0, 0])
    assert segment_distances(a, b, a + [0, 1, 0], b + [0, 1, 0]).distance == pytest.approx(1.0)
    assert segment_distances(a, a, a + [0, 0, 2], a + [0, 0, 3]).distance == pytest.approx(2.0)
    assert segment_distances(a, b, [2, 0, 0], [3, 0, 0]).distance == pytest.approx(1.0)


def test_segment_distance_gradient_matches_finite_differences():
    rng = np.random.default_rng(2)
    P = rng.normal(size=(4, 3))
    grad = segment_distances(*P).gradient
    eps = 1e-6
    for k in range(4):
        for c in range(3):
            plus, minus = P.copy(), P.copy()
            plus[k, c] += eps
            minus[k, c] -= eps
            fd = (segment_distances(*plus).distance - segment_distances(*minus).distance) / (2 * eps)
            assert grad[k, c] == pytest.approx(fd, abs=1e-6)


# ---------------------------------------------------------------- QP backends
def random_problem(seed: int, n: int = 42, m: int = 60) -> QProblem:
    rng = np.random.default_rng(seed)
    M = rng.normal(size=(n, n))
    return QProblem(M @ M.T + np.eye(n), rng.normal(size=n), rng.normal(size=(m, n)), -np.full(m, 0.5),
                    np.full(m, 0.5), -np.full(n, 0.1), np.full(n, 0.1))


@pytest.mark.parametrize("seed", range(3))
def test_backends_agree_on_the_same_problem(seed):
    problem = random_problem(seed)
    results = {name: make_solver(name).solve(problem) for name in SOLVERS}
    for result in results.values():
        assert result.ok and problem.violation(result.x) < 1e-5
    objectives = [problem.objective(r.x) for r in results.values()]
    assert max(objectives) - min(objectives) < 1e-5 * (1 + abs(min(objectives)))


def test_osqp_backend_is_warm_started_across_changing_row_counts():
    solver = make_solver("osqp")
    for seed, m in enumerate([10, 60, 200, 5]):  # 200 rows forces its capacity to grow
        problem = random_problem(seed, m=m)
        result = solver.solve(problem)
        assert result.ok and problem.violation(result.x) < 1e-5


def test_unknown_backend_is_a_clear_error():
    with pytest.raises(ValueError, match="unknown QP solver 'cplex'"):
        make_solver("cplex")


def test_backends_report_non_finite_problems_instead_of_raising():
    problem = random_problem(0)
    problem.q[0] = np.nan
    for name in SOLVERS:
        assert not make_solver(name).solve(problem).ok


# ---------------------------------------------------------------- limits and the problem
def test_chain_rule_matches_finite_differences_for_both_sides(skeleton):
    pair = close_pair(skeleton, seed=3)
    eps = 1e-6
    rng = np.random.default_rng(4)
    direction = rng.normal(size=skeleton.dof)
    for side in (0, 1):
        dT = chain_rule(pair.gradient, pair.body(side).jacobian, side) @ direction
        q = pair.body(side).q
        segs = [pair.attacker.segments, pair.defender.segments]
        plus, minus = list(segs), list(segs)
        plus[side] = skeleton.segments(q + eps * direction)
        minus[side] = skeleton.segments(q - eps * direction)
        fd = (writhe_matrix(*plus) - writhe_matrix(*minus)) / (2 * eps)
        np.testing.assert_allclose(dT, fd, atol=1e-6)


def test_pruned_writhe_rows_cannot_reach_sigma_within_one_step(skeleton):
    pair = close_pair(skeleton, seed=5)
    ctx = StepContext.of(skeleton, pair, 0, 1 / 60)
    step = StepBound().vector(skeleton.dof)
    limit = WritheBound()
    rows = limit.rows(ctx, step)
    kept = 0 if rows is None else len(rows.l)
    G = ctx.dT_dq.reshape(-1, skeleton.dof)
    t = ctx.T.ravel()
    worst = np.abs(t) + np.abs(G) @ step  # the largest |t + Gx| over the step box
    pruned = worst < limit.sigma
    assert kept == np.count_nonzero(~pruned) and kept < len(t)
    rng = np.random.default_rng(6)
    for x in rng.uniform(-step, step, size=(200, skeleton.dof)):
        assert np.all(np.abs(t[pruned] + G[pruned] @ x) <= limit.sigma)


@pytest.mark.parametrize("own", [False, True])
def test_pruned_clearance_rows_cannot_bind_within_one_step(skeleton, own):
    """A near capsule pair (of the two bodies, or of the solved body's own) gets no clearance row only
    when no step within the step box can close its linearised clearance down to the skin."""
    pair = close_pair(skeleton, seed=8)
    step = StepBound().vector(skeleton.dof)
    for side in (0, 1):
        ctx = StepContext.of(skeleton, pair, side, 1 / 60)
        limit = SelfClearance() if own else CapsuleClearance()
        near = ctx.self_pairs if own else ctx.near_pairs
        J = ctx.clearance_jacobian(near, own)
        lower = limit.skin - near.clearance
        pruned = np.abs(J) @ step < -lower
        rows = limit.rows(ctx, step)
        kept = 0 if rows is None else len(rows.l)
        assert kept == np.count_nonzero(~pruned) and len(near.i) > 0
        if rows is not None:
            np.testing.assert_array_equal(rows.l, lower[~pruned])
        rng = np.random.default_rng(9)
        for x in rng.uniform(-step, step, size=(200, skeleton.dof)):
            assert np.all(J[pruned] @ x > lower[pruned])


def test_every_row_admits_standing_still(skeleton):
    pair = close_pair(skeleton, seed=7)
    ctx = StepContext.of(skeleton, pair, 1, 1 / 60)
    tasks = [PostureTask(skeleton.neutral()), DragTask(5, 0.5, np.array([1.0, 1.0, 3.0]))]
    limits = [StepBound(), JointLimits(), WritheBound(), CapsuleClearance(), Floor()]
    problem = build_problem(ctx, tasks, limits, 0.02)
    assert problem.violation(np.zeros(skeleton.dof)) == 0.0
    assert {"writhe", "clearance", "floor"} & set(problem.row_groups)


class FailingSolver(QPSolver):
    name = "failing"

    def solve(self, problem):
        return QPResult(np.zeros(problem.n), False, "failing:always")


class ExplodingSolver(QPSolver):
    name = "exploding"

    def solve(self, problem):
        raise RuntimeError("boom")


class HugeStepSolver(QPSolver):
    """Returns a step straight through the other body (ignores the σ rows) to test acceptance."""

    def __init__(self, x):
        self.x = x

    def solve(self, problem):
        return QPResult(self.x.copy(), True, "huge")


@pytest.mark.parametrize("solver", [FailingSolver(), ExplodingSolver()])
def test_a_failed_solve_keeps_the_pose_and_says_so(skeleton, solver):
    pair = close_pair(skeleton)
    new, report = take_step(skeleton, pair, 0, [PostureTask(skeleton.neutral())], [StepBound()], solver, 1 / 60)
    assert report.failed and new is pair


def test_a_step_through_the_other_body_is_halved_or_refused(skeleton):
    # The defender's right arm swings up through the attacker standing in front of it: taken whole,
    # the step carries a segment through another (one T_ij jumps by ~0.9).
    flex = skeleton.dof_names.index("shoulder_r_flex")
    q_def = skeleton.neutral()
    q_def[flex] = 1.0
    q_att = skeleton.placed(0.4, -0.05, math.pi)
    pair = PairState.of(BodyState.of(skeleton, q_att), BodyState.of(skeleton, q_def))
    x = np.zeros(skeleton.dof)
    x[flex] = 0.4
    whole = PairState.of(pair.attacker, BodyState.of(skeleton, q_def + x))
    assert np.abs(whole.T - pair.T).max() > 0.5  # the scenario really is a pass-through
    limits = [StepBound(translation=10, rotation=10)]
    new, report = take_step(skeleton, pair, 1, [], limits, HugeStepSolver(x), 1 / 60)
    assert report.status in ("reduced", "kept")
    assert np.abs(new.T - pair.T).max() <= 0.25 + 1e-12


def test_duel_tick_never_raises_on_a_failing_solver(skeleton):
    duel = Duel(skeleton, skeleton.placed(-1.0, 0, 0), skeleton.neutral())
    duel.wrestlers[0].solver = ExplodingSolver()
    before = duel.q(0)
    report = duel.tick()
    assert report.steps[0].failed and np.array_equal(duel.q(0), before)
    assert duel.wrestlers[0].failures == 1


def test_duel_rejects_bad_intents(skeleton):
    duel = Duel(skeleton, skeleton.placed(-1.0, 0, 0), skeleton.neutral())
    for segment, fraction, target in [(99, 0.5, [0, 0, 1]), (3, 1.5, [0, 0, 1]), (3, 0.5, [np.nan, 0, 1]),
                                      (3, 0.5, [0, 1])]:
        with pytest.raises(ValueError):
            duel.set_drag(1, 0, segment, fraction, np.array(target, float))


def test_walking_moves_the_root_and_the_feet_at_a_bounded_speed(skeleton):
    duel = Duel(skeleton, skeleton.placed(-2.0, 0, 0), skeleton.neutral())
    duel.set_walk(1, forward=5.0, left=0.0, turn=0.0, max_speed=1.0, max_turn=2.0)  # clamped to 1 m/s
    start = duel.q(1)
    for _ in range(60):
        duel.tick()
    feet = duel.body(1).segments[list(duel.feet)]
    assert feet[..., 0].min() > 0.4  # the feet came along
    # 1 m in the second, plus at most the lean of a standing wrestler: the balance task puts the centre
    # of mass over the feet's midpoint, 5 cm ahead of where the rest posture has it, so the root creeps
    # ahead of the walk as the lean builds (0.7 cm in this second; a known defect, docs/control.md
    # "Holds in a match", where the fix and why it is not in yet are measured).
    moved = duel.q(1)[0] - start[0]
    assert 0.5 < moved <= 1.0 + 0.05


# ---------------------------------------------------------------- moves
def test_the_library_loads_and_every_move_is_valid(skeleton):
    moves = load_moves(skeleton)
    assert {"rear_choke", "full_nelson"} <= set(moves)
    for name, move in moves.items():
        assert move.name == name and move.tangles
        again = parse_move(json.loads(json.dumps(move.to_dict())), skeleton)
        assert again == move


@pytest.mark.parametrize("change, message", [
    ({"name": "../evil"}, "name must match"),
    ({"format": 2}, "format must be 1"),
    ({"display_name": ""}, "display_name"),
    ({"start": {"relation": "above", "distance": 0.3}}, "start.relation"),
    ({"start": {"relation": "behind", "distance": float("nan")}}, "finite number"),
    ({"tangles": []}, "1 to 6 tangles"),
    ({"tangles": [{"attacker": "tail", "defender": "neck_head", "writhe": 0.3, "center": [0, 0], "density": 0}]},
     "attacker must be one of"),
    ({"tangles": [{"attacker": "right_arm", "defender": "neck_head", "writhe": 9, "center": [0, 0], "density": 0}]},
     "writhe must lie in"),
    ({"tangles": [{"attacker": "right_arm", "defender": "neck_head", "writhe": 0.3, "center": [0], "density": 0}]},
     "center must be two numbers"),
])
def test_invalid_moves_are_refused_with_the_field_named(skeleton, change, message):
    data = load_moves(skeleton)["rear_choke"].to_dict()
    if "tangles" in change:  # typed goals: the move without its designed posture (the two do not mix)
        data.pop("designed_posture", None)
    data.update(change)
    with pytest.raises(MoveError, match=message):
        parse_move(data, skeleton)


@pytest.mark.parametrize("relation, offset, turn", [
    ("behind", (-0.5, 0.0), 0.0), ("front", (0.5, 0.0), math.pi),
    ("left", (0.0, 0.5), -math.pi / 2), ("right", (0.0, -0.5), math.pi / 2),
])
def test_start_placements_are_relative_to_the_defender(relation, offset, turn):
    heading = 0.7
    x, y, h = Placement(relation, 0.5).attacker_root(np.array([1.0, 2.0]), heading)
    c, s = math.cos(heading), math.sin(heading)
    expected = np.array([1.0, 2.0]) + np.array([[c, -s], [s, c]]) @ np.array(offset)
    assert (x, y) == pytest.approx(tuple(expected))
    assert h == pytest.approx(heading + turn)


def test_walk_limits_are_the_callers(skeleton):
    duel = Duel(skeleton, skeleton.placed(-2.0, 0, 0), skeleton.neutral())
    duel.set_walk(1, forward=5.0, left=-5.0, turn=9.0, max_speed=2.5, max_turn=3.0)
    assert duel.wrestlers[1].walk == (2.5, -2.5, 3.0)


def test_the_duel_measures_an_attack_undone_and_never_ends_it(skeleton):
    from topowrestle.control.moves import load_moves
    from topowrestle.control.simulate import start_configurations

    move = load_moves(skeleton)["rear_choke"]
    duel = Duel(skeleton, *start_configurations(skeleton, move))
    duel.set_roles(0, move)
    peak = max(duel.tick().progress for _ in range(120))
    assert peak >= 0.3  # well under way
    duel.set_ik_mode(True, {t: 0.0 for t in move.tangles})  # the attacker itself undoes the hold
    undone = [duel.tick().progress for _ in range(180)]
    assert min(undone) < 0.12  # below any escape threshold the match might use …
    assert duel.move is move and duel.tracked_tangles == move.tangles  # … and the attack is still the caller's
