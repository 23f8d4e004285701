"""All three topology coordinates steer (issue 13 items 1, 5, 6): center and density follow their goals,
designed postures give a move its goals, and ``topowrestle sim --move PATH`` runs a move file."""

import copy
import dataclasses
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from topowrestle.control.duel import Duel
from topowrestle.control.moves import MoveError, load_moves, parse_move
from topowrestle.control.reach import reachable_range
from topowrestle.control.simulate import run_scenario, start_configurations, tangle_label
from topowrestle.control.tasks import WritheTask, tangle_block
from topowrestle.topology import topology_coordinates, topology_coordinates_and_gradient, writhe_matrix

pytestmark = [pytest.mark.unit, pytest.mark.slow]




# ---------------------------------------------------------------- the coordinates' derivative
@pytest.mark.parametrize("shape", [(4, 2), (4, 4), (2, 4), (3, 5)])
def test_coordinate_gradient_matches_central_differences(shape):
    rng = np.random.default_rng(sum(shape))
    T = rng.normal(size=shape) * 0.1 + 0.04
    coords, gradient, anisotropy = topology_coordinates_and_gradient(T)
    reference = topology_coordinates(T)  # (compiled moments by default: equal to rounding)
    assert np.allclose([coords.writhe, *coords.center, coords.density],
                       [reference.writhe, *reference.center, reference.density], rtol=0, atol=1e-12)
    assert 0.0 < anisotropy <= 1.0
    h = 1e-7
    for i in range(shape[0]):
        for j in range(shape[1]):
            step = np.zeros(shape)
            step[i, j] = h
            up, down = topology_coordinates(T + step), topology_coordinates(T - step)
            numeric = [(up.center[0] - down.center[0]) / (2 * h), (up.center[1] - down.center[1]) / (2 * h),
                       (up.density - down.density) / (2 * h)]
            np.testing.assert_allclose(gradient[:, i, j], numeric, atol=1e-6 * max(1.0, np.abs(gradient).max()))


def test_coordinate_gradient_is_zero_where_the_coordinates_are_defined_as_zero():
    _, gradient, anisotropy = topology_coordinates_and_gradient(np.zeros((4, 2)))
    assert not gradient.any() and anisotropy == 0.0
    single = np.zeros((4, 4))
    single[1, 2] = 0.3  # one cell: isotropic, density 0 by definition, its row is 0
    _, gradient, anisotropy = topology_coordinates_and_gradient(single)
    assert anisotropy == 0.0 and not gradient[2].any()


# ---------------------------------------------------------------- steering center and density
def sound(result) -> None:
    """What every scenario must keep: no NaN, no pass-through, clearance, joint limits, floor."""
    assert result.finite and result.failures == 0
    assert result.max_jump.max() <= 0.5
    assert result.min_clearance.min() >= -0.01
    assert result.joint_violation.max() <= 1e-9
    assert result.min_floor.min() >= -1e-4


def with_goals(move, goals):
    """``move`` with its tangles' center and density replaced (goals: one (center, density) per tangle)."""
    return dataclasses.replace(move, tangles=tuple(
        dataclasses.replace(t, center=c, density=d) for t, (c, d) in zip(move.tangles, goals, strict=True)))


STEER_TICKS = 420
#: Three moves, three chain-pair kinds: arm × torso (4 × 2), arm × neck+head (4 × 2), arm × arm (4 × 4).
#: Steering is the controller's property, so these are moves made of tangles with typed goals only
#: (``tests/data/topology_moves``: the library's moves before they were drawn from designed postures), no
#: designed posture pulling the body toward a shape of its own and no grips. Against the yielding
#: defender (the game's default) and against the paper's rigid one, each with its documented range
#: (``reach.reachable_range``; docs/control.md, "Steering center and density"). Against the yielding
#: defender the attacker presses nothing of a tangle's defender chain while it steers that tangle's
#: shape (``Duel._update_pressing``): before, the defender's give-way respread the block every tick
#: (the rear bear hug's left arm × torso reached d = 0.07 against a goal of 0.30).
TOPOLOGY_MOVES = Path(__file__).parent / "data" / "topology_moves"
DEFENDERS = [pytest.param(True, id="yielding"), pytest.param(False, id="rigid")]


@pytest.fixture(scope="module")
def topology_moves(skeleton):
    return load_moves(skeleton, TOPOLOGY_MOVES)

STEERED_MOVES = ("rear_bear_hug", "front_headlock", "side_headlock")


@pytest.mark.parametrize("yielding", DEFENDERS)
@pytest.mark.parametrize("move_name", STEERED_MOVES)
def test_center_and_density_goals_over_the_reachable_range_are_reached(skeleton, topology_moves, move_name, yielding):
    move = topology_moves[move_name]
    rng = np.random.default_rng(len(move_name))
    for _ in range(2):
        goals = []
        for t in move.tangles:
            lo, hi = reachable_range(t, yielding)  # the documented range of this chain pair
            c = (float(rng.uniform(lo[0], hi[0])), float(rng.uniform(lo[1], hi[1])))
            goals.append((c, float(rng.uniform(lo[2], hi[2]))))
        varied = with_goals(move, goals)
        result = run_scenario(skeleton, varied, [], STEER_TICKS, yielding=yielding)
        sound(result)
        for tangle in varied.tangles:
            got = result.coordinates[tangle_label(tangle)]
            label = f"{move_name} {tangle_label(tangle)} goal c={tangle.center} d={tangle.density:+.2f}"
            assert abs(got["writhe"] - tangle.writhe) <= 0.1, label
            assert max(abs(g - c) for g, c in zip(got["center"], tangle.center, strict=True)) <= 0.1, f"{label}: {got}"
            assert abs(got["density"] - tangle.density) <= 0.15, f"{label}: {got}"


@pytest.mark.parametrize("yielding", DEFENDERS)
def test_far_apart_goals_give_far_apart_reached_values(skeleton, topology_moves, yielding):
    """The two ends of the documented range, both tangles at once: the reached values differ by most of
    the goals' difference (they were ≤ 0.02 apart when the targets started from the measured values)."""
    for move_name, k in (("rear_bear_hug", 0), ("front_headlock", 1)):
        move = topology_moves[move_name]
        lo, hi = reachable_range(move.tangles[k], yielding)
        ends = []
        for end in (lo, hi):
            goals = [((end[0], end[1]), end[2]) if i == k else (t.center, t.density)
                     for i, t in enumerate(move.tangles)]
            result = run_scenario(skeleton, with_goals(move, goals), [], STEER_TICKS, yielding=yielding)
            sound(result)
            ends.append(result.coordinates[tangle_label(move.tangles[k])])
        low, high = ends
        assert high["density"] - low["density"] >= 0.6 * (hi[2] - lo[2]), (move_name, low, high)
        assert high["center"][0] - low["center"][0] >= 0.5 * (hi[0] - lo[0]), (move_name, low, high)


def test_a_goal_outside_the_reachable_range_costs_its_shape_never_the_writhe(skeleton, topology_moves):
    """Best effort, writhe first: a center far outside the arm × neck range (the twist at the shoulder
    and the neck's root) is not reached, but the hold's writhe is."""
    move = topology_moves["side_headlock"]
    lo, _ = reachable_range(move.tangles[0])
    goals = [((-0.15, -0.15), -0.4), (move.tangles[1].center, move.tangles[1].density)]
    assert lo[0] > -0.15
    result = run_scenario(skeleton, with_goals(move, goals), [], STEER_TICKS)  # the yielding defender
    sound(result)
    for tangle in move.tangles:
        assert abs(result.coordinates[tangle_label(tangle)]["writhe"] - tangle.writhe) <= 0.1


def test_commanded_center_and_density_step_from_the_previous_command_not_from_the_measured(skeleton, topology_moves):
    """The cause of inert c and d: targets rebuilt each tick from the measured coordinates. Once the
    tangle's writhe is near its goal, the Duel keeps its own commanded c and d, moving by at most the
    rates per tick toward the goal; before that (the writhe winding up) they are the measured ones."""
    move = topology_moves["rear_bear_hug"]
    tangle = move.tangles[0]
    key = (tangle.attacker_chain, tangle.defender_chain)
    duel = Duel(skeleton, *start_configurations(skeleton, move), yielding=False)
    duel.set_roles(0, move)
    for _ in range(300):
        duel.tick()
        if WritheTask.shape_gate(tangle, float(tangle_block(skeleton, duel.pair.T, tangle).sum())) > 0.0:
            break
    else:
        pytest.fail("the writhe never came near its goal")
    goal = (-0.1, 0.05, 0.3)  # far from where the bear hug's shape settles by itself (d ≈ 0.7)
    duel.set_roles(0, with_goals(move, [((goal[0], goal[1]), goal[2])] * 2))
    commanded = []
    for _ in range(40):
        duel.tick()
        commanded.append(duel.wrestlers[0].commanded[key])
    density = np.array([c.density for c in commanded])
    center = np.array([c.center for c in commanded])
    assert np.abs(np.diff(density)).max() <= 0.6 / 60 + 1e-12  # DENSITY_RATE per tick
    assert np.abs(np.diff(center, axis=0)).max() <= 0.3 / 60 + 1e-12  # CENTER_RATE per tick
    assert np.all(np.diff(np.abs(goal[2] - density)) <= 1e-12)  # monotone toward the goal, never reset
    measured = topology_coordinates(tangle_block(skeleton, duel.pair.T, tangle))
    assert density[-1] == pytest.approx(goal[2]) and center[-1] == pytest.approx(goal[:2])  # the goal itself,
    assert abs(measured.density - goal[2]) > 0.6 / 60  # not one step from the measured (the body lags)
    duel.set_roles(0, move)  # a new attack starts again from the measured coordinates
    assert not duel.wrestlers[0].commanded


# ---------------------------------------------------------------- designed postures
def posture_of(skeleton, q_att, q_def) -> dict:
    """A designed_posture object for two world configurations, in the defender's root frame."""
    x, y, yaw = q_def[0], q_def[1], q_def[3]
    c, s = math.cos(yaw), math.sin(yaw)
    dx, dy = q_att[0] - x, q_att[1] - y
    names = skeleton.dof_names
    return {
        "attacker": {"root": {"x": c * dx + s * dy, "y": -s * dx + c * dy, "z": q_att[2], "yaw": q_att[3] - yaw,
                              "pitch": q_att[4], "roll": q_att[5]},
                     "joints": {names[k]: float(q_att[k]) for k in range(6, len(names))}},
        "defender": {"root": {"z": q_def[2], "pitch": q_def[4], "roll": q_def[5]},
                     "joints": {names[k]: float(q_def[k]) for k in range(6, len(names))}},
    }


@pytest.fixture(scope="module")
def choke_keyframe(skeleton, moves):
    """The rear choke's solved posture (120 ticks), with its writhe matrix in the world frame."""
    move = moves["rear_choke"]
    duel = Duel(skeleton, *start_configurations(skeleton, move))
    duel.set_roles(0, move)
    for _ in range(120):
        duel.tick()
    q_att, q_def = duel.q(0), duel.q(1)
    q_def[3] += 0.7  # turn the whole scene: the posture is relative to the defender, the goals must not change
    q_att[3] += 0.7
    c, s = math.cos(0.7), math.sin(0.7)
    q_att[:2] = [c * q_att[0] - s * q_att[1], s * q_att[0] + c * q_att[1]]
    q_def[:2] = [c * q_def[0] - s * q_def[1], s * q_def[0] + c * q_def[1]]
    q_att[:2] += [0.4, -1.1]
    q_def[:2] += [0.4, -1.1]
    T = writhe_matrix(skeleton.pose(q_att).segments, skeleton.pose(q_def).segments)
    return posture_of(skeleton, q_att, q_def), T


def designed_move(posture: dict, pairs=(("right_arm", "neck_head"), ("right_arm", "right_arm"))) -> dict:
    return {"format": 1, "name": "keyframe_choke", "display_name": "Keyframe choke",
            "start": {"relation": "behind", "distance": 0.3}, "designed_posture": posture,
            "tangles": [{"attacker": a, "defender": d} for a, d in pairs]}


def test_a_designed_posture_gives_the_goals_measured_on_it(skeleton, choke_keyframe):
    posture, T = choke_keyframe
    move = parse_move(designed_move(posture), skeleton)
    assert move.designed_posture is not None
    for tangle in move.tangles:
        expected = topology_coordinates(tangle_block(skeleton, T, tangle))
        assert abs(expected.writhe) > 0.1  # the keyframe really tangles the pair
        assert tangle.writhe == pytest.approx(expected.writhe, abs=1e-9)
        assert tangle.center == pytest.approx(expected.center, abs=1e-9)
        assert tangle.density == pytest.approx(expected.density, abs=1e-9)
    again = parse_move(json.loads(json.dumps(move.to_dict())), skeleton)  # the saved form round-trips
    assert again == move
    assert all(set(t) == {"attacker", "defender"} for t in move.to_dict()["tangles"])


def test_a_move_from_a_designed_posture_is_attacked_toward_its_goals(skeleton, choke_keyframe):
    posture, _ = choke_keyframe
    move = parse_move(designed_move(posture, pairs=(("right_arm", "neck_head"),)), skeleton)
    result = run_scenario(skeleton, move, [], 240)
    sound(result)
    got = result.coordinates["right_arm:neck_head"]
    assert abs(got["writhe"] - move.tangles[0].writhe) <= 0.1


def broken(posture: dict, role: str, part: str, key: str, value) -> dict:
    out = copy.deepcopy(posture)
    out[role][part][key] = value
    return out


@pytest.mark.parametrize("change, message", [
    (lambda p: broken(p, "attacker", "joints", "elbow_r_flexx", 0.3), "unknown joint 'elbow_r_flexx'"),
    (lambda p: broken(p, "attacker", "joints", "elbow_r_flex", 9.0), "designed_posture.attacker.joints.elbow_r_flex"
                                                                      " must lie in its range"),
    (lambda p: broken(p, "defender", "joints", "knee_l_flex", float("nan")), "must be a finite number"),
    (lambda p: broken(p, "defender", "root", "x", 0.2), "the defender's x, y and yaw are the frame itself"),
    (lambda p: broken(p, "attacker", "root", "x", 3.0), "within 1.5 m"),
    (lambda p: broken(p, "attacker", "root", "z", 0.3), "under the floor"),
    (lambda p: broken(p, "attacker", "root", "x", 0.05), "inside the defender's"),
    (lambda p: {"attacker": p["attacker"]}, 'exactly "attacker" and "defender"'),
    (lambda p: {**p, "attacker": {"pose": {}}}, 'with "root" and/or "joints"'),
])
def test_bad_designed_postures_are_refused_with_the_field_named(skeleton, choke_keyframe, change, message):
    posture, _ = choke_keyframe
    with pytest.raises(MoveError) as err:
        parse_move(designed_move(change(posture)), skeleton)
    assert message in str(err.value)


def test_designed_goals_and_typed_goals_do_not_mix_and_an_untangled_pair_is_an_error(skeleton, choke_keyframe):
    posture, _ = choke_keyframe
    data = designed_move(posture)
    data["tangles"][0]["writhe"] = 0.4
    with pytest.raises(MoveError, match="goals come from the posture"):
        parse_move(data, skeleton)
    with pytest.raises(MoveError, match="does not tangle left_leg × right_leg"):
        parse_move(designed_move(posture, pairs=(("left_leg", "right_leg"),)), skeleton)


# ---------------------------------------------------------------- sim --move PATH
def test_sim_runs_a_move_file_from_anywhere_and_names_it(tmp_path, topology_moves):
    variant = topology_moves["rear_bear_hug"].to_dict()
    variant["tangles"][0]["density"] = 0.35
    path = tmp_path / "variants" / "my_dense_hug.json"  # not named after the move: a variant, not a library
    path.parent.mkdir()
    path.write_text(json.dumps(variant))
    record = tmp_path / "rec.json"
    proc = subprocess.run([sys.executable, "-m", "topowrestle", "sim", "--move", str(path), "--ticks", "20",
                           "--json", "--record", str(record)], capture_output=True, text=True, timeout=120, check=True)
    summary = json.loads(proc.stdout)
    assert summary["move"] == "rear_bear_hug" and summary["move_path"] == str(path.resolve())
    assert summary["tangles"]["right_arm:torso"]["target_density"] == 0.35
    doc = json.loads(record.read_text())
    assert doc["move"] == "rear_bear_hug" and doc["move_path"] == str(path.resolve())
    text = subprocess.run([sys.executable, "-m", "topowrestle", "sim", "--move", str(path), "--ticks", "5"],
                          capture_output=True, text=True, timeout=120, check=True).stdout
    assert text.startswith(f"rear_bear_hug ({path.resolve()}) against an idle defender")


@pytest.mark.parametrize("content, message", [
    (None, "cannot read move"),
    ("{not json", "cannot read move"),
    ('{"format": 1, "name": "x"}', "display_name must be"),
])
def test_sim_refuses_a_bad_move_file_clearly(tmp_path, content, message):
    path = tmp_path / "bad.json"
    if content is not None:
        path.write_text(content)
    proc = subprocess.run([sys.executable, "-m", "topowrestle", "sim", "--move", str(path), "--ticks", "5"],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2 and message in proc.stderr and str(path) in proc.stderr
