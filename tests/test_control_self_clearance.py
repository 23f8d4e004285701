"""No self-penetration: each body's own non-adjacent capsules stay apart in both wrestlers' steps."""

import numpy as np
import pytest

from topowrestle.body import load_skeleton
from topowrestle.control import BodyState, Duel, PairState, SelfClearance, StepContext
from topowrestle.control.geometry import segment_distance_rows, self_clearance_pairs, tree_links
from topowrestle.control.moves import load_moves
from topowrestle.control.simulate import kneel_script, run_scenario, self_clearance, start_configurations

pytestmark = [pytest.mark.unit, pytest.mark.slow]

HZ = 60




def names(skeleton, *pair):
    return tuple(skeleton.segment_index[n] for n in pair)


def test_the_pair_table_keeps_arms_and_legs_apart_and_none_overlaps_at_rest(skeleton):
    i, j = self_clearance_pairs(skeleton)
    pairs = set(zip(i.tolist(), j.tolist(), strict=True))
    for a, b in [("pelvis_r", "forearm_r"), ("abdomen", "forearm_l"), ("chest", "hand_r"), ("head", "hand_l"),
                 ("hand_l", "hand_r"), ("upperarm_l", "upperarm_r"), ("thigh_l", "thigh_r"), ("shin_l", "shin_r"),
                 ("forearm_r", "thigh_r"), ("abdomen", "upperarm_l")]:
        assert tuple(sorted(names(skeleton, a, b))) in pairs, (a, b)
    for a, b in [("upperarm_l", "forearm_l"), ("chest", "upperarm_l"), ("pelvis_l", "thigh_r"), ("chest", "head"),
                 ("thigh_l", "shin_l"), ("chest", "thigh_l")]:
        assert tuple(sorted(names(skeleton, a, b))) not in pairs, (a, b)
    assert np.all(tree_links(skeleton)[i, j] >= 2)
    segments = skeleton.segments(skeleton.neutral())
    rest = segment_distance_rows(segments[i, 0], segments[i, 1], segments[j, 0], segments[j, 1]).distance
    assert np.all(rest - skeleton.radii[i] - skeleton.radii[j] > 0.0)
    assert self_clearance(skeleton, segments) > 0.0


def test_self_clearance_gradient_matches_finite_differences(skeleton):
    rng = np.random.default_rng(3)
    q = skeleton.clip(skeleton.neutral() + np.r_[np.zeros(6), rng.normal(0, 0.6, skeleton.dof - 6)])
    # Fold the right arm across the belly so several own pairs are near.
    q[list(skeleton.dof_names).index("shoulder_r_flex")] = 0.8
    q[list(skeleton.dof_names).index("elbow_r_flex")] = 2.0
    me = BodyState.of(skeleton, q)
    other = BodyState.of(skeleton, skeleton.placed(3.0, 0.0, 0.0))
    ctx = StepContext.of(skeleton, PairState.of(other, me), 1, 1 / 60)
    near = ctx.self_pairs
    assert len(near.i) >= 3
    J = ctx.clearance_jacobian(near, own=True)
    radii = skeleton.radii[near.i] + skeleton.radii[near.j]

    def clearance(qq):
        s = skeleton.segments(qq)
        return segment_distance_rows(s[near.i, 0], s[near.i, 1], s[near.j, 0], s[near.j, 1]).distance - radii

    h = 1e-6
    numeric = np.stack([(clearance(q + h * e) - clearance(q - h * e)) / (2 * h) for e in np.eye(skeleton.dof)], 1)
    assert np.allclose(J, numeric, atol=1e-5)


@pytest.mark.parametrize("limited", [True, False])
def test_a_hand_dragged_into_its_own_belly_stops_at_the_skin(skeleton, limited):
    duel = Duel(skeleton, skeleton.placed(3.0, 0.0, 0.0), skeleton.neutral())
    if not limited:  # the same drag without the limit: shows the test can fail
        duel.limits = [lim for lim in duel.limits if not isinstance(lim, SelfClearance)]
    belly = duel.body(1).segments[skeleton.segment_index["abdomen"]].mean(axis=0)
    duel.set_drag(1, 0, skeleton.segment_index["forearm_r"], 0.5, belly)
    worst = np.inf
    for _ in range(90):
        duel.tick()
        worst = min(worst, self_clearance(skeleton, duel.body(1).segments))
    if limited:
        assert worst >= -0.01
    else:
        assert worst < -0.03


def assert_sound(result) -> None:
    """Both bodies' own capsules ≥ −1 cm and the checks of every scenario (between bodies, pass-through,
    joint limits, floor, finite)."""
    assert result.min_self_clearance.min() >= -0.01, result.min_self_clearance.min(axis=0)
    assert result.min_clearance.min() >= -0.01
    assert result.max_jump.max() <= 0.5
    assert result.joint_violation.max() <= 1e-9
    assert result.min_floor.min() >= -1e-3
    assert result.finite and result.failures == 0


@pytest.mark.parametrize("move_name", sorted(load_moves(load_skeleton())))
def test_no_body_passes_through_itself_in_any_built_in_move(skeleton, moves, move_name):
    # The yielding defender (``Duel(yielding=True)``) is the harder case: its limbs get pushed about.
    # The rigid one runs in test_control_scenarios (and the FSM tests), with the same check.
    assert_sound(run_scenario(skeleton, moves[move_name], [], 5 * HZ, yielding=True))


@pytest.mark.parametrize("yielding", [False, True])
@pytest.mark.parametrize("move_name, react_at", [("arm_drag", 0.2), ("rear_choke", 3.0)])
def test_no_body_passes_through_itself_when_the_defender_kneels(skeleton, moves, move_name, react_at, yielding):
    assert_sound(run_scenario(skeleton, moves[move_name], kneel_script(skeleton, react_at), 10 * HZ,
                              yielding=yielding))


def test_start_placements_do_not_overlap_either_body(skeleton, moves):
    for move in moves.values():
        for q in start_configurations(skeleton, move):
            assert self_clearance(skeleton, skeleton.segments(q)) > 0.0
