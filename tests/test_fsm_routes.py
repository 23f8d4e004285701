"""Routes between end effectors, tangle lists and the relation of two wrestlers (fast, no solver)."""

import math

import numpy as np
import pytest

from topowrestle.control.moves import Placement
from topowrestle.fsm import ENGAGE_DISTANCE, incidence_matrix, relation, route_writhes, skeleton_routes, tangle_list
from topowrestle.topology import writhe_matrix

pytestmark = pytest.mark.unit



@pytest.fixture(scope="module")
def routes(skeleton):
    return skeleton_routes(skeleton)


def random_pose(skeleton, rng, x=0.0, heading=0.0):
    q = skeleton.placed(x, 0.0, heading)
    q[6:] += rng.normal(0.0, 0.4, skeleton.dof - 6)
    return skeleton.clip(q)


def route_polyline(skeleton, q, route):
    """The route's segments in traversal order, each oriented along the route: (k, 2, 3)."""
    seg = skeleton.segments(q)[list(route.segments)]
    return np.where(np.array(route.signs)[:, None, None] > 0, seg, seg[:, ::-1])


def test_there_is_one_route_per_pair_of_end_effectors(skeleton, routes):
    assert len(routes) == math.comb(len(skeleton.end_effectors), 2) == 10
    assert len({(r.start, r.end) for r in routes}) == 10
    by_name = {r.name: r for r in routes}
    hands = by_name["left_hand-right_hand"]
    names = [skeleton.segment_names[s] for s in hands.segments]
    assert names == ["hand_l", "forearm_l", "upperarm_l", "clavicle_l", "clavicle_r", "upperarm_r", "forearm_r",
                     "hand_r"]
    assert hands.signs == (-1, -1, -1, -1, 1, 1, 1, 1)


def test_each_route_is_a_continuous_path_from_one_effector_to_the_other(skeleton, routes):
    q = random_pose(skeleton, np.random.default_rng(1))
    pose = skeleton.pose(q)
    for route in routes:
        line = route_polyline(skeleton, q, route)
        assert np.allclose(line[1:, 0], line[:-1, 1], atol=1e-9), route.name
        assert np.allclose(line[0, 0], skeleton.end_effector(pose, route.start), atol=1e-9)
        assert np.allclose(line[-1, 1], skeleton.end_effector(pose, route.end), atol=1e-9)


def test_route_writhes_from_the_incidence_equal_the_gli_of_the_route_curves(skeleton, routes):
    rng = np.random.default_rng(7)
    q_a, q_b = random_pose(skeleton, rng, -0.25), random_pose(skeleton, rng, 0.0, 0.3)
    S = incidence_matrix(routes, skeleton.n_segments)
    W = route_writhes(writhe_matrix(skeleton.segments(q_a), skeleton.segments(q_b)), S)
    for i, ra in enumerate(routes):
        for j, rb in enumerate(routes):
            direct = writhe_matrix(route_polyline(skeleton, q_a, ra), route_polyline(skeleton, q_b, rb)).sum()
            assert W[i, j] == pytest.approx(direct, abs=1e-12)


def test_the_tangle_list_is_row_major_and_transposes_with_the_roles(skeleton, routes):
    rng = np.random.default_rng(3)
    q_a, q_b = random_pose(skeleton, rng, -0.3), random_pose(skeleton, rng)
    T = writhe_matrix(skeleton.segments(q_a), skeleton.segments(q_b))
    S = incidence_matrix(routes, skeleton.n_segments)
    L = tangle_list(T, S)
    assert L.shape == (100,)
    assert L[10 * 4 + 1] == pytest.approx(S[4] @ T @ S[1])
    assert np.allclose(tangle_list(T.T, S).reshape(10, 10), L.reshape(10, 10).T)
    assert np.allclose(tangle_list(np.stack([T, T.T]), S)[1], tangle_list(T.T, S))


@pytest.mark.parametrize("rel", ["behind", "front", "left", "right"])
def test_each_start_placement_has_its_own_relation(skeleton, rel):
    for heading in (0.0, 1.0, -2.5):
        q_b = skeleton.placed(0.4, -0.2, heading)
        x, y, h = Placement(rel, 0.4).attacker_root(q_b[:2], heading)
        assert relation(skeleton, skeleton.placed(x, y, h), q_b) == rel


def test_wrestlers_apart_or_turned_away_are_not_engaged(skeleton):
    q_b = skeleton.neutral()
    x, y, h = Placement("behind", ENGAGE_DISTANCE + 0.05).attacker_root(q_b[:2], 0.0)
    assert relation(skeleton, skeleton.placed(x, y, h), q_b) is None
    x, y, h = Placement("behind", 0.4).attacker_root(q_b[:2], 0.0)
    assert relation(skeleton, skeleton.placed(x, y, h + math.pi), q_b) is None  # back to back


@pytest.mark.process
def test_fsm_show_draws_states_by_tangles_and_edges_by_move(tmp_path):
    import subprocess
    import sys

    dot = subprocess.run([sys.executable, "-m", "topowrestle", "fsm", "show", "--format", "dot"],
                         capture_output=True, text=True, timeout=60, check=True).stdout
    assert dot.startswith("digraph fsm {") and "cluster_behind" in dot
    assert "R arm × neck +" in dot and 'label="rear_choke"' in dot and "[Rear-choke hold]" in dot
    # svg and png go through Graphviz, which scripts/install-system-packages.sh installs (make test).
    for fmt, magic in (("svg", b"<?xml"), ("png", b"\x89PNG")):
        out = tmp_path / f"fsm.{fmt}"
        subprocess.run([sys.executable, "-m", "topowrestle", "fsm", "show", "--format", fmt, "--out", str(out)],
                       timeout=60, check=True)
        assert out.read_bytes().lstrip().startswith(magic)


@pytest.mark.process
def test_fsm_check_accepts_the_committed_file():
    import subprocess
    import sys

    proc = subprocess.run([sys.executable, "-m", "topowrestle", "fsm", "check"], capture_output=True, text=True,
                          timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert "up to date" in proc.stdout
