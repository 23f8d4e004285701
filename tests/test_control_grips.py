"""Grips: contacts a move names, tracked beside its tangles, that only finish what the tangles bring
within reach (test moves in tests/data/moves: built-in tangles plus grips)."""

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

from topowrestle.control import Grip, MoveError, load_move, parse_move
from topowrestle.control.simulate import run_scenario, tangle_label
from topowrestle.control.tasks import tangle_block
from topowrestle.topology import writhe_matrix

pytestmark = [pytest.mark.unit, pytest.mark.slow]

HZ = 60
DATA = Path(__file__).parent / "data" / "moves"
GRIP_MOVES = ["rear_bear_hug_locked", "hammerlock_wrist"]



def grip_reach(skeleton, result, move) -> np.ndarray:
    """(ticks + 1, n_grips): how far each grip is from closed, metres, from the record."""
    rows = []
    for tick in result.records:
        attacker, defender = (skeleton.pose(np.array(q)) for q in tick["q"])
        rows.append([g.reach(skeleton, attacker, defender) for g in move.grips])
    return np.array(rows)


@pytest.mark.parametrize("name", GRIP_MOVES)
def test_with_the_tangles_the_grips_close(skeleton, name):
    move = load_move(DATA / f"{name}.json", skeleton)
    result = run_scenario(skeleton, move, [], 6 * HZ, record=True)
    reach = grip_reach(skeleton, result, move)
    assert reach[0].min() > 0.2  # open at the start placement
    assert reach[-HZ:].max() <= 0.02, reach[-1]  # closed, and held for the last second
    for tangle in move.tangles:  # the grips do not spoil the tangles
        assert abs(result.writhe[tangle_label(tangle)][-1] - tangle.writhe) <= 0.15
    assert result.min_clearance.min() >= -0.01 and result.min_self_clearance.min() >= -0.01
    assert result.failures == 0 and result.finite


def test_the_hands_lock_only_with_the_grip(skeleton):
    move = load_move(DATA / "rear_bear_hug_locked.json", skeleton)
    without = dataclasses.replace(move, grips=())  # the same tangles alone leave the hands apart
    assert grip_reach(skeleton, run_scenario(skeleton, without, [], 4 * HZ, record=True), move)[-HZ:].min() > 0.025


@pytest.mark.parametrize("name", GRIP_MOVES)
def test_grips_alone_do_not_make_the_hold(skeleton, name):
    move = load_move(DATA / f"{name}.json", skeleton)
    alone = dataclasses.replace(move, tangles=())
    result = run_scenario(skeleton, alone, [], 5 * HZ, record=True)
    reach = grip_reach(skeleton, result, move)
    # The hand never went for it: never nearer the landmark than at the start (the yielding defender's
    # arm may settle a few cm farther away, so only nearing is ruled out).
    assert reach.min() > 0.2 and reach.min() > reach[0].min() - 0.01
    # The move's own tangles stay where the start placement has them: nothing twisted.
    first, last = (writhe_matrix(*(skeleton.segments(np.array(q)) for q in result.records[k]["q"])) for k in (0, -1))
    for tangle in move.tangles:
        assert abs(tangle_block(skeleton, last, tangle).sum() - tangle_block(skeleton, first, tangle).sum()) < 0.02


def test_grips_round_trip_through_the_move_dict(skeleton):
    move = load_move(DATA / "hammerlock_wrist.json", skeleton)
    assert move.grips == (Grip("right_hand", "forearm_r", 1.0, (0.0, 0.0, 0.0)),)
    assert parse_move(move.to_dict(), skeleton) == move
    locked = load_move(DATA / "rear_bear_hug_locked.json", skeleton)
    assert locked.grips == (Grip("left_hand", "right_hand", own=True),)
    assert parse_move(locked.to_dict(), skeleton) == locked
    plain = dataclasses.replace(move, grips=())
    assert "grips" not in plain.to_dict()  # moves without grips keep their format exactly


def test_a_landmark_offset_is_in_the_segment_frame(skeleton):
    q = skeleton.neutral()
    q[3] = np.pi / 2  # facing +y: the body's forward (x) is the world's +y
    pose = skeleton.pose(q)
    neck = pose.segments[skeleton.segment_index["neck"]]
    back = Grip("right_hand", "neck", 0.5, (-0.1, 0.0, 0.0)).landmark(skeleton, pose)
    assert np.allclose(back, neck.mean(axis=0) + [0.0, -0.1, 0.0], atol=1e-9)


@pytest.mark.parametrize("grips, message", [
    ({"hand": "left_hand"}, "grips must be a list"),
    ([{"hand": "left_hand"}], "grips[0] must be an object"),
    ([{"hand": "left_paw", "to": {"attacker": "right_hand"}}], "grips[0].hand must be one of"),
    ([{"hand": "left_hand", "to": {"attacker": "left_hand"}}], "other than left_hand"),
    ([{"hand": "left_hand", "to": {}}], "exactly one of"),
    ([{"hand": "left_hand", "to": {"attacker": "right_hand", "defender": "neck"}}], "exactly one of"),
    ([{"hand": "left_hand", "to": {"defender": "nape"}}], "grips[0].to.defender must be one of the segments"),
    ([{"hand": "left_hand", "to": {"defender": "neck", "fraction": 1.5}}], "grips[0].to.fraction must lie in"),
    ([{"hand": "left_hand", "to": {"defender": "neck", "offset": [0, 0]}}], "grips[0].to.offset must be three"),
    ([{"hand": "left_hand", "to": {"defender": "neck", "offset": [0, 0, 0.9]}}], "grips[0].to.offset[2] must lie in"),
    ([{"hand": "left_hand", "to": {"defender": "neck"}}, {"hand": "left_hand", "to": {"defender": "head"}}],
     "grips[1]: left_hand already grips"),
    ([{"hand": "left_hand", "to": {"defender": "neck"}}] * 5, "at most 4 grips"),
])
def test_invalid_grips_are_refused_with_the_field_named(skeleton, grips, message):
    data = json.loads((DATA / "hammerlock_wrist.json").read_text())
    data["grips"] = grips
    with pytest.raises(MoveError, match=message.replace("[", r"\[").replace("]", r"\]")):
        parse_move(data, skeleton)
