"""A yielding defender: the attacker's pressure moves the defender's limbs (arms soft, trunk stiffer,
legs stiff) while the player's drags still win over it."""

import json
from pathlib import Path

import numpy as np
import pytest

from topowrestle.control.limits import Compliance
from topowrestle.control.moves import load_move
from topowrestle.control.simulate import kneel_script, load_script, run_scenario, tangle_label
from topowrestle.match.rules import escape_rule
from topowrestle.match.settings import Settings

pytestmark = [pytest.mark.unit, pytest.mark.slow]

HZ = 60
DATA = Path(__file__).parent / "data" / "moves"



@pytest.fixture(scope="module")
def lift(skeleton):
    return load_move(DATA / "nelson_lift.json", skeleton)


def elevation(skeleton, q, side: str) -> float:
    """Shoulder elevation (degrees): the angle between the upper arm (shoulder → elbow) and the trunk's
    downward axis (the chest segment reversed); about 9° hanging at rest, 90° held out sideways."""
    segments = skeleton.segments(np.asarray(q))
    upper = segments[skeleton.segment_index[f"upperarm_{side}"]]
    chest = segments[skeleton.segment_index["chest"]]
    u, down = upper[1] - upper[0], chest[0] - chest[1]
    return float(np.degrees(np.arccos(u @ down / np.linalg.norm(u) / np.linalg.norm(down))))


def elevations(skeleton, result) -> np.ndarray:
    """(ticks + 1, 2): the defender's left and right shoulder elevation per tick, from the record."""
    return np.array([[elevation(skeleton, t["q"][1], s) for s in "lr"] for t in result.records])


def test_the_joint_groups_give_way_arms_most_legs_not_at_all(skeleton):
    c = Compliance.of(skeleton)
    arm, trunk, leg = (skeleton.segment_index[n] for n in ("upperarm_l", "chest", "shin_r"))
    assert c.press[arm] > c.press[trunk] > c.press[leg] == 0.0 and c.weight[leg] == 0.0
    assert c.sigma[arm] > c.sigma[trunk] > c.sigma[leg] == 0.0
    assert c.weight[arm] < 200.0 and c.weight[trunk] < 200.0  # below a drag's weight
    arm_dofs = {skeleton.dof_names[k] for k in np.flatnonzero(c.chain_dofs[arm])}
    assert arm_dofs == {"clavicle_l_protract", "clavicle_l_elevate", "shoulder_l_flex", "shoulder_l_abduct",
                        "shoulder_l_twist"}  # the pressed limb lets go, not the spine
    assert not c.chain_dofs[trunk].any()


def test_the_attacker_lifts_the_idle_defenders_arms(skeleton, lift):
    result = run_scenario(skeleton, lift, [], 6 * HZ, record=True, yielding=True)
    angles = elevations(skeleton, result)
    assert angles[0].max() < 12.0
    assert angles[-HZ // 2:].min() >= 45.0, angles[-1]  # both arms up, and held there
    assert result.min_clearance.min() >= -0.01 and result.min_self_clearance.min() >= -0.01
    assert result.max_jump.max() <= 0.5 and result.joint_violation.max() <= 1e-9
    assert result.min_floor.min() >= -1e-4 and result.finite and result.failures == 0
    rigid = run_scenario(skeleton, lift, [], 6 * HZ, record=True, yielding=False)  # the paper's rigid defender
    assert elevations(skeleton, rigid).max() < 15.0  # the same move against the old, rigid defender


def hand_travel(skeleton, result) -> float:
    """Largest distance (m) either of the defender's hands got from where it started."""
    first = skeleton.segments(np.asarray(result.records[0]["q"][1]))
    hands = [skeleton.end_effectors[h] for h in ("left_hand", "right_hand")]
    return max(float(np.linalg.norm(skeleton.segments(np.asarray(t["q"][1]))[hands, 1] - first[hands, 1], axis=1).max())
               for t in result.records)


def test_a_drag_holds_the_arms_down_against_the_lift(skeleton, lift, tmp_path):
    script = tmp_path / "hold.json"  # the player holds both hands where they hang
    script.write_text(json.dumps({"format": 1, "drags": [
        {"segment": f"hand_{s}", "fraction": 1.0, "start": 0.0, "duration": 0.1, "offset": [0, 0, 0], "hold": 10}
        for s in "lr"]}))
    held = run_scenario(skeleton, lift, load_script(script, skeleton), 6 * HZ, record=True, yielding=True)
    assert hand_travel(skeleton, held) < 0.02
    assert held.min_clearance.min() >= -0.01 and held.failures == 0
    free = run_scenario(skeleton, lift, [], 6 * HZ, record=True, yielding=True)
    assert hand_travel(skeleton, free) > 0.3  # the same lift carries the hands of a defender nobody holds


@pytest.mark.parametrize("react_at, escapes", [(0.2, True), (3.0, False)])
def test_the_papers_escape_still_holds_against_the_yielding_defender(skeleton, react_at, escapes):
    move = load_move(Path(__file__).parent.parent / "shared" / "moves" / "rear_choke.json", skeleton)
    result = run_scenario(skeleton, move, kneel_script(skeleton, react_at), 10 * HZ, yielding=True,
                          ends=escape_rule(Settings()))
    neck = result.writhe[tangle_label(move.tangles[0])]
    assert bool(result.events) == escapes
    if escapes:
        assert neck.max() < 0.5 * move.tangles[0].writhe
    else:
        assert neck[int(react_at * HZ):].min() > 0.5 * move.tangles[0].writhe
    assert result.min_clearance.min() >= -0.01 and result.min_self_clearance.min() >= -0.01
    assert result.max_jump.max() <= 0.5 and result.min_floor.min() >= -1e-4 and result.failures == 0
