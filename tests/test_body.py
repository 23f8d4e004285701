"""The 42-DOF wrestler: skeleton data, forward kinematics and analytic Jacobians."""

import copy
import itertools
import json

import numpy as np
import pytest

from topowrestle.body import DEFAULT_SKELETON_PATH, Skeleton, SkeletonError, load_skeleton

pytestmark = pytest.mark.unit


@pytest.fixture(scope="module")
def skeleton() -> Skeleton:
    return load_skeleton()


def random_configurations(skeleton: Skeleton, count: int, seed: int) -> np.ndarray:
    """Random q within joint limits (root placed within a few metres, any heading)."""
    rng = np.random.default_rng(seed)
    lo = np.where(np.isfinite(skeleton.lower), skeleton.lower, -3.0)
    hi = np.where(np.isfinite(skeleton.upper), skeleton.upper, 3.0)
    return rng.uniform(lo, hi, size=(count, skeleton.dof))


def finite_difference_segments(skeleton: Skeleton, q: np.ndarray, eps: float = 1e-6) -> np.ndarray:
    cols = []
    for k in range(skeleton.dof):
        dq = np.zeros(skeleton.dof)
        dq[k] = eps
        cols.append((skeleton.segments(q + dq) - skeleton.segments(q - dq)) / (2 * eps))
    return np.stack(cols, axis=-1)


def test_has_42_degrees_of_freedom_6_of_them_root(skeleton):
    assert skeleton.dof == 42
    assert skeleton.dof_names[:6] == ("root_x", "root_y", "root_z", "root_yaw", "root_pitch", "root_roll")
    assert sum(len(f.dofs) for f in skeleton.frames[1:]) == 36


def test_is_made_of_15_to_20_named_line_segments(skeleton):
    assert 15 <= skeleton.n_segments <= 20
    for name in ("pelvis_l", "abdomen", "chest", "neck", "head", "clavicle_l", "upperarm_r", "forearm_l",
                 "hand_r", "thigh_l", "shin_r", "foot_l"):
        assert name in skeleton.segment_names
    assert np.all(skeleton.radii > 0) and np.all(skeleton.masses > 0)


def test_neutral_pose_stands_on_the_floor_at_adult_height(skeleton):
    pose = skeleton.pose(skeleton.neutral())
    assert abs(skeleton.lowest_point(pose)) < 1e-9
    assert 1.70 <= skeleton.end_effector(pose, "head")[2] <= 1.80
    com = skeleton.center_of_mass(pose)
    feet = pose.segments[[skeleton.end_effectors["left_foot"], skeleton.end_effectors["right_foot"]]]
    # Centre of mass above the feet's support (between heels and toes, between the feet).
    assert feet[..., 0].min() <= com[0] <= feet[..., 0].max()
    assert feet[..., 1].min() <= com[1] <= feet[..., 1].max()


def test_joint_limits_contain_the_neutral_pose(skeleton):
    q = skeleton.neutral()
    assert np.all(skeleton.lower <= q) and np.all(q <= skeleton.upper)
    assert np.all(np.isfinite(skeleton.lower[6:])) and np.all(np.isfinite(skeleton.upper[6:]))
    assert np.all(skeleton.upper[6:] - skeleton.lower[6:] < 2 * np.pi)


def test_end_effectors_are_head_hands_and_feet(skeleton):
    assert set(skeleton.end_effectors) == {"head", "left_hand", "right_hand", "left_foot", "right_foot"}


@pytest.mark.parametrize("chain", ["left_arm", "right_arm", "neck_head", "torso", "left_leg", "right_leg"])
def test_chains_are_connected_and_run_root_to_end_effector(skeleton, chain):
    q = random_configurations(skeleton, 1, seed=3)[0]
    seg = skeleton.segments(q)[skeleton.chains[chain]]
    np.testing.assert_allclose(seg[1:, 0], seg[:-1, 1], atol=1e-12)
    # Root → end effector: every DOF that moves a segment also moves the next one down the chain.
    moved_by = np.abs(skeleton.segment_jacobian(q)[skeleton.chains[chain]]).sum(axis=(1, 2)) > 0
    for parent, child in itertools.pairwise(moved_by):
        assert np.all(child[parent]) and child.sum() > parent.sum()
    ends = [skeleton.end_effector(skeleton.pose(q), e) for e in skeleton.end_effectors]
    if chain != "torso":
        assert min(np.linalg.norm(seg[-1, 1] - e) for e in ends) < 1e-12


def test_segment_lengths_are_rigid(skeleton):
    rest = np.linalg.norm(np.diff(skeleton.segments(skeleton.neutral()), axis=1), axis=-1)
    for q in random_configurations(skeleton, 10, seed=1):
        lengths = np.linalg.norm(np.diff(skeleton.segments(q), axis=1), axis=-1)
        np.testing.assert_allclose(lengths, rest, atol=1e-12)


@pytest.mark.parametrize("seed", range(5))
def test_segment_jacobian_matches_finite_differences(skeleton, seed):
    q = random_configurations(skeleton, 1, seed)[0]
    J = skeleton.segment_jacobian(q)
    assert J.shape == (skeleton.n_segments, 2, 3, 42)
    np.testing.assert_allclose(J, finite_difference_segments(skeleton, q), atol=1e-7)


def test_batched_pose_equals_single_poses(skeleton):
    Q = random_configurations(skeleton, 3, seed=7)
    batch = skeleton.pose(Q)
    jac = skeleton.segment_jacobian(batch)
    for b, q in enumerate(Q):
        np.testing.assert_allclose(batch.segments[b], skeleton.segments(q), atol=1e-14)
        np.testing.assert_allclose(jac[b], skeleton.segment_jacobian(q), atol=1e-14)


def test_point_jacobian_of_interior_points_matches_finite_differences(skeleton):
    q = random_configurations(skeleton, 1, seed=11)[0]
    seg_ids = np.arange(skeleton.n_segments)
    t = np.linspace(0.1, 0.9, skeleton.n_segments)

    def points(qq):
        s = skeleton.segments(qq)
        return (1 - t)[:, None] * s[:, 0] + t[:, None] * s[:, 1]

    J = skeleton.point_jacobian(skeleton.pose(q), points(q), seg_ids)
    eps = 1e-6
    fd = np.stack([(points(q + eps * e) - points(q - eps * e)) / (2 * eps) for e in np.eye(42)], axis=-1)
    np.testing.assert_allclose(J, fd, atol=1e-7)


def test_center_of_mass_jacobian_matches_finite_differences(skeleton):
    q = random_configurations(skeleton, 1, seed=5)[0]
    J = skeleton.com_jacobian(skeleton.segment_jacobian(q))
    eps = 1e-6
    fd = np.stack([(skeleton.center_of_mass(skeleton.pose(q + eps * e))
                    - skeleton.center_of_mass(skeleton.pose(q - eps * e))) / (2 * eps) for e in np.eye(42)], axis=-1)
    np.testing.assert_allclose(J, fd, atol=1e-8)


def test_placement_is_part_of_q(skeleton):
    a = skeleton.placed(1.0, -0.5, heading=np.pi / 2)
    seg_a = skeleton.segments(a)
    seg_0 = skeleton.segments(skeleton.neutral())
    # Turning by +90° about z maps body-forward (+x) to world +y, then the root moves to (1, −0.5).
    expected = seg_0 @ np.array([[0, 1, 0], [-1, 0, 0], [0, 0, 1]]) + np.array([1.0, -0.5, 0.0])
    np.testing.assert_allclose(seg_a, expected, atol=1e-12)
    foot = skeleton.end_effector(skeleton.pose(a), "left_foot")
    assert foot[1] > -0.5  # the toes point along world +y after the turn


def test_forward_flexion_moves_the_arm_forward(skeleton):
    q = skeleton.neutral()
    q[skeleton.dof_names.index("shoulder_r_flex")] = np.pi / 2
    hand = skeleton.end_effector(skeleton.pose(q), "right_hand")
    assert hand[0] > 0.6  # reaching forward along +x


@pytest.mark.parametrize("bad", [np.zeros(41), np.zeros((2, 3)), np.full(42, np.nan), np.full(42, np.inf)])
def test_rejects_bad_configurations(skeleton, bad):
    with pytest.raises(ValueError):
        skeleton.pose(bad)


def test_malformed_skeleton_files_raise_skeleton_error(tmp_path):
    spec = json.loads(DEFAULT_SKELETON_PATH.read_text())
    broken = copy.deepcopy(spec)
    broken["joints"][1]["parent"] = "no_such_joint"
    with pytest.raises(SkeletonError, match="parent"):
        Skeleton(broken)
    broken = copy.deepcopy(spec)
    del broken["segments"]
    with pytest.raises(SkeletonError):
        Skeleton(broken)
    path = tmp_path / "bad.json"
    path.write_text("{not json")
    with pytest.raises(SkeletonError, match="cannot read"):
        load_skeleton(path)


def test_chain_writhe_between_two_wrestlers_is_a_block_of_the_full_matrix(skeleton):
    from topowrestle.topology import chain_topology_coordinates, chain_writhe_matrix, writhe_matrix

    q1 = random_configurations(skeleton, 1, seed=21)[0]
    q2 = skeleton.placed(0.3, 0.1, 2.0)
    full = writhe_matrix(skeleton.segments(q1), skeleton.segments(q2))
    for a in skeleton.chains:
        for b in skeleton.chains:
            block = chain_writhe_matrix(skeleton, q1, q2, a, b)
            np.testing.assert_array_equal(block, full[np.ix_(skeleton.chains[a], skeleton.chains[b])])
    coords = chain_topology_coordinates(skeleton, q1, q2, "right_arm", "neck_head")
    assert coords.writhe == pytest.approx(full[np.ix_(skeleton.chains["right_arm"],
                                                      skeleton.chains["neck_head"])].sum())
    with pytest.raises(ValueError, match="unknown chain"):
        chain_writhe_matrix(skeleton, q1, q2, "tail", "neck_head")
