"""Shape checks (control/shapes.py): every check kind on constructed poses, passing and failing, and the
parser's errors naming the field."""

import json
import math

import numpy as np
import pytest

from topowrestle.control.move_format import LANDMARKS, spec
from topowrestle.control.moves import MoveError, parse_move
from topowrestle.control.shapes import (
    ShapeError,
    check_shape,
    check_shape_frames,
    parse_check,
    parse_shape,
    part_points,
)

pytestmark = pytest.mark.unit


def q_of(skeleton, x=0.0, y=0.0, yaw=0.0, **joints):
    """A standing configuration at (x, y) facing yaw, with the given joint angles (rad)."""
    q = skeleton.placed(x, y, yaw)
    for name, value in joints.items():
        q[skeleton.dof_names.index(name)] = value
    return q


def one(skeleton, check: dict, q_att, q_def):
    """Evaluate one raw check: its ShapeResult."""
    (result,) = check_shape(skeleton, [parse_check({**check, "says": "test"})], q_att, q_def)
    return result


def test_every_landmark_lies_on_the_skeleton(skeleton):
    for name, points in LANDMARKS.items():
        for segment, fraction, offset in points:
            assert segment in skeleton.segment_index, name
            assert 0.0 <= fraction <= 1.0 and len(offset) == 3, name
        pts, radii = part_points(skeleton, skeleton.pose(skeleton.neutral()), name)
        assert pts.shape == (len(points), 3) and np.all(np.isfinite(pts))
        assert len(radii) == max(1, len(points) - 1)


def test_landmarks_are_where_their_names_say_at_rest(skeleton):
    pose = skeleton.pose(skeleton.neutral())  # facing +x, left +y, up +z

    def at(name):
        return part_points(skeleton, pose, name)[0].mean(axis=0)

    assert at("throat")[0] > at("back_of_neck")[0] + 0.09  # the throat in front, 10 cm apart
    assert at("face")[0] > at("back_of_head")[0]
    assert at("chest")[0] > at("upper_back")[0] and at("belly")[0] > at("small_of_back")[0]
    assert at("left_shoulder")[1] > 0 > at("right_shoulder")[1]
    # The armpit is on the body side of the upper arm, below the shoulder.
    assert 0 < at("left_armpit")[1] < at("left_shoulder")[1] and at("left_armpit")[2] < at("left_shoulder")[2]
    assert 0 > at("right_armpit")[1] > at("right_shoulder")[1]
    assert at("head")[2] > at("neck")[2] > at("chest")[2] > at("waist")[2] > at("left_knee")[2]
    assert at("left_wrist")[2] < at("left_elbow")[2] < at("left_shoulder")[2]


def test_near_measures_surface_gaps_and_passes_within_its_bound(skeleton):
    q_def = skeleton.neutral()
    close, far = q_of(skeleton, -0.30), q_of(skeleton, -0.60)  # behind the defender
    check = {"check": "near", "part": {"attacker": "trunk"}, "to": {"defender": "trunk"}, "within_cm": 5}
    # Trunk axes 0.30 m apart, radii 0.13 (chest) each: a 4 cm gap; 0.60 m: 34 cm.
    near, away = one(skeleton, check, close, q_def), one(skeleton, check, far, q_def)
    assert near.passed and near.measured == pytest.approx(4.0, abs=0.01)
    assert not away.passed and away.measured == pytest.approx(34.0, abs=0.01)
    # A spot: the distance to the point itself (the defender's throat to the attacker's own chest spot).
    spot = one(skeleton, {"check": "near", "part": {"defender": "throat"}, "to": {"defender": "back_of_neck"},
                          "within_cm": 11}, close, q_def)
    assert spot.passed and spot.measured == pytest.approx(10.0, abs=0.01)
    assert spot.needed == "≤ 11 cm" and spot.unit == "cm"


def test_near_a_spot_is_measured_to_the_nearest_point_of_a_limb(skeleton):
    """A spot beside the middle of a limb is as far as its perpendicular distance, in either order (a
    degenerate segment given second to segment_distances is not projected: the spot goes first)."""
    q_def = skeleton.neutral()
    q_att = q_of(skeleton, -0.5)
    pose = skeleton.pose(q_def)
    mid = pose.segments[skeleton.segment_index["upperarm_l"]].mean(axis=0)
    elbow = part_points(skeleton, pose, "left_elbow")[0][0]
    forward = {"check": "near", "part": {"defender": "left_upper_arm"}, "to": {"defender": "left_elbow"},
               "within_cm": 1}
    backward = {"check": "near", "part": {"defender": "left_elbow"}, "to": {"defender": "left_upper_arm"},
                "within_cm": 1}
    # The elbow is the upper arm's end: −5 cm (inside the capsule by its radius) either way.
    assert one(skeleton, forward, q_att, q_def).measured == pytest.approx(-5.0, abs=1e-6)
    assert one(skeleton, backward, q_att, q_def).measured == pytest.approx(-5.0, abs=1e-6)
    # The shoulder spot (the upper arm's start) to the forearm: the upper arm's length minus the
    # forearm's radius, whichever end of the forearm lies nearest (its start, the elbow).
    far = {"check": "near", "part": {"defender": "left_forearm"}, "to": {"defender": "left_shoulder"},
           "within_cm": 1}
    assert one(skeleton, far, q_att, q_def).measured == pytest.approx(30.0 - 4.0, abs=1e-6)
    assert np.linalg.norm(mid - elbow) == pytest.approx(0.15)


def test_apart_is_the_same_gap_kept_open(skeleton):
    q_def = skeleton.neutral()
    check = {"check": "apart", "part": {"attacker": "trunk"}, "from": {"defender": "trunk"}, "by_cm": 10}
    close, far = one(skeleton, check, q_of(skeleton, -0.30), q_def), one(skeleton, check, q_of(skeleton, -0.60), q_def)
    assert not close.passed and close.measured == pytest.approx(4.0, abs=0.01)
    assert far.passed and far.measured == pytest.approx(34.0, abs=0.01) and far.needed == "≥ 10 cm"
    assert parse_check({**check, "says": "x"}).to_dict() == {**check, "says": "x"}


def test_near_between_the_attackers_own_hands(skeleton):
    q_def = skeleton.neutral()
    apart = q_of(skeleton, -0.5)
    check = {"check": "near", "part": {"attacker": "left_hand"}, "to": {"attacker": "right_hand"}, "within_cm": 3}
    result = one(skeleton, check, apart, q_def)
    assert not result.passed and result.measured > 20  # hanging at its sides
    # Both arms forward and crossed in: the hands meet in front of the body.
    together = q_of(skeleton, -0.5, shoulder_l_flex=1.5, shoulder_r_flex=1.5, shoulder_l_abduct=-0.3,
                    shoulder_r_abduct=-0.3)
    assert one(skeleton, check, together, q_def).measured < result.measured - 10


def test_side_is_in_the_defenders_heading_frame(skeleton):
    behind = {"check": "side", "part": {"attacker": "trunk"}, "is": "behind", "of": {"defender": "trunk"},
              "by_cm": 15}
    q_def = skeleton.neutral()
    result = one(skeleton, behind, q_of(skeleton, -0.4), q_def)
    assert result.passed and result.measured == pytest.approx(40.0, abs=0.01)
    assert not one(skeleton, behind, q_of(skeleton, 0.4, yaw=math.pi), q_def).passed  # in front instead
    # Turn the whole scene by 90°: the defender faces +y, so "behind" is −y.
    turned_def = q_of(skeleton, yaw=math.pi / 2)
    assert one(skeleton, behind, q_of(skeleton, 0.0, -0.4, math.pi / 2), turned_def).measured == pytest.approx(40.0)
    assert one(skeleton, {**behind, "is": "left_of"}, q_of(skeleton, -0.4, 0.0, math.pi / 2),
               turned_def).measured == pytest.approx(40.0)  # −x is its left now
    above = {"check": "side", "part": {"defender": "head"}, "is": "above", "of": {"defender": "left_shoulder"},
             "by_cm": 20, "at_most_cm": 30}
    assert one(skeleton, above, q_of(skeleton, -0.4), q_def).passed
    assert not one(skeleton, {**above, "at_most_cm": 22}, q_of(skeleton, -0.4), q_def).passed
    assert not one(skeleton, {**above, "is": "below"}, q_of(skeleton, -0.4), q_def).passed


def test_between_passes_only_when_the_arm_goes_under_the_defenders_arm(skeleton):
    check = {"check": "between", "part": {"attacker": "left_arm"}, "gap": {"defender": "left"}}
    # The defender's left arm out sideways (90°); the attacker behind it reaches forward with its left
    # arm at armpit height, between that arm and the trunk.
    q_def = q_of(skeleton, shoulder_l_abduct=1.5)
    pose = skeleton.pose(q_def)
    shoulder = pose.segments[skeleton.segment_index["upperarm_l"], 0]
    attacker_shoulder = skeleton.pose(q_of(skeleton, -0.35, 0.0)).segments[skeleton.segment_index["upperarm_l"], 0]
    drop = attacker_shoulder[2] - shoulder[2] + 0.10  # reach 10 cm under the defender's shoulder
    under = q_of(skeleton, -0.35, 0.0, shoulder_l_flex=1.57, root_z=skeleton.neutral()[2] - drop)
    result = one(skeleton, check, under, q_def)
    assert result.passed and result.measured == 0.0 and result.needed == "through the gap"
    # The same reach with the defender's arm down at its side: the arm is outside, not under.
    down = one(skeleton, check, under, skeleton.neutral())
    assert not down.passed and down.measured > 0
    # Reaching over the shoulder: misses the gap by roughly its height above it.
    over = q_of(skeleton, -0.35, 0.0, shoulder_l_flex=1.57, root_z=skeleton.neutral()[2] - drop + 0.30)
    missed = one(skeleton, check, over, q_def)
    assert not missed.passed and 10 < missed.measured < 30
    # A tolerance lets a near miss pass.
    assert one(skeleton, {**check, "within_cm": 30}, over, q_def).passed


def test_angle_measures(skeleton):
    q_def = q_of(skeleton, shoulder_l_abduct=1.5, lumbar_flex=0.6, elbow_r_flex=1.2)
    q_att = q_of(skeleton, -0.6)
    elevation = {"check": "angle", "part": {"defender": "left_upper_arm"}, "measure": "elevation", "at_least_deg": 45}
    raised = one(skeleton, elevation, q_att, q_def)
    # The upper arm hangs from the shoulder, which the bent waist tilts: elevation ≈ 1.5 rad (86°) about x,
    # the forward lean about y does not change its angle from the vertical much.
    assert raised.passed and 70 < raised.measured < 100
    assert not one(skeleton, elevation, q_att, skeleton.neutral()).passed
    lean = {"check": "angle", "part": {"defender": "trunk"}, "measure": "lean_forward", "at_least_deg": 30}
    bent = one(skeleton, lean, q_att, q_def)
    assert bent.passed and bent.measured == pytest.approx(math.degrees(0.6) * 0.5 / 0.5, rel=0.25)
    back = one(skeleton, lean, q_att, q_of(skeleton, lumbar_flex=-0.4))
    assert not back.passed and back.measured < 0  # leaning back is negative
    upright = {"check": "angle", "part": {"attacker": "trunk"}, "measure": "lean", "at_most_deg": 45}
    assert one(skeleton, upright, q_att, q_def).measured == pytest.approx(0.0, abs=1e-6)
    folded = q_of(skeleton, -0.6, lumbar_flex=1.2, thorax_flex=0.8)  # 115° at the waist: folded in half
    result = one(skeleton, upright, folded, q_def)
    assert not result.passed and result.measured > 90 and result.needed == "≤ 45°"
    bend = {"check": "angle", "part": {"defender": "right_arm"}, "measure": "bend", "at_least_deg": 60,
            "at_most_deg": 80}
    elbow = one(skeleton, bend, q_att, q_def)
    assert elbow.passed and elbow.measured == pytest.approx(math.degrees(1.2), abs=0.5)
    assert elbow.needed == "60 to 80°"


def test_frames_pass_only_if_every_frame_passes_and_report_the_worst(skeleton):
    check = parse_check({"check": "side", "part": {"attacker": "trunk"}, "is": "behind", "of": {"defender": "trunk"},
                         "by_cm": 30, "says": "behind"})
    q_def = skeleton.neutral()
    frames = [(q_of(skeleton, -x), q_def) for x in (0.5, 0.4, 0.25, 0.45)]
    (result,) = check_shape_frames(skeleton, [check], frames)
    assert not result.passed and result.failed_frames == 1 and result.frames == 4
    assert result.measured == pytest.approx(25.0)
    (good,) = check_shape_frames(skeleton, [check], frames[:2])
    assert good.passed and good.measured == pytest.approx(40.0)  # the closest to failing
    assert json.loads(json.dumps(result.to_dict()))["passed"] is False


@pytest.mark.parametrize(("raw", "message"), [
    ({"check": "touch"}, "shape[0].check must be one of"),
    ({"check": "near", "part": {"attacker": "right_hand"}, "to": {"defender": "neck"}, "within_cm": 3},
     "shape[0].says must say"),
    ({"check": "near", "part": {"attacker": "right_hand"}, "within_cm": 3, "says": "x"}, "needs ['to']"),
    ({"check": "near", "part": {"attacker": "right_hand"}, "to": {"defender": "neck"}, "within_cm": 3, "says": "x",
      "by_cm": 2}, "unknown key(s) ['by_cm']"),
    ({"check": "near", "part": {"attacker": "right_fist"}, "to": {"defender": "neck"}, "within_cm": 3, "says": "x"},
     "shape[0].part.attacker must be one of the body parts"),
    ({"check": "near", "part": {"referee": "head"}, "to": {"defender": "neck"}, "within_cm": 3, "says": "x"},
     'shape[0].part must be {"attacker": PART}'),
    ({"check": "near", "part": {"attacker": "head"}, "to": {"defender": "neck"}, "within_cm": "3", "says": "x"},
     "shape[0].within_cm must be a finite number"),
    ({"check": "near", "part": {"attacker": "head"}, "to": {"defender": "neck"}, "within_cm": 900, "says": "x"},
     "shape[0].within_cm must lie in"),
    ({"check": "apart", "part": {"attacker": "head"}, "to": {"defender": "neck"}, "by_cm": 3, "says": "x"},
     "needs ['from']"),
    ({"check": "side", "part": {"attacker": "head"}, "is": "beside", "of": {"defender": "neck"}, "by_cm": 0,
      "says": "x"}, "shape[0].is must be one of"),
    ({"check": "side", "part": {"attacker": "head"}, "is": "above", "of": {"defender": "neck"}, "by_cm": 5,
      "at_most_cm": 2, "says": "x"}, "at_most_cm (2) must not be below by_cm (5)"),
    ({"check": "between", "part": {"attacker": "right_hand"}, "gap": {"attacker": "left"}, "says": "x"},
     'shape[0].gap must be {"defender": "left"}'),
    ({"check": "between", "part": {"attacker": "throat"}, "gap": {"defender": "left"}, "says": "x"},
     "needs a capsule part"),
    ({"check": "angle", "part": {"defender": "trunk"}, "measure": "lean", "says": "x"},
     "needs at_least_deg and/or at_most_deg"),
    ({"check": "angle", "part": {"defender": "trunk"}, "measure": "twist", "at_least_deg": 3, "says": "x"},
     "shape[0].measure must be one of"),
    ({"check": "angle", "part": {"defender": "left_forearm"}, "measure": "bend", "at_least_deg": 3, "says": "x"},
     "bend needs a part of two segments or more"),
])
def test_parser_errors_name_the_field(raw, message):
    with pytest.raises(ShapeError) as info:
        parse_shape([raw])
    assert message in str(info.value)


def test_a_move_file_carries_its_checks_and_writes_them_back(skeleton, moves):
    data = moves["rear_choke"].to_dict()
    raw = {"check": "near", "part": {"attacker": "right_forearm"}, "to": {"defender": "throat"}, "within_cm": 3.0,
           "says": "the forearm across the throat"}
    move = parse_move({**data, "shape": [raw]}, skeleton)
    assert move.shape == parse_shape([raw])
    assert move.to_dict()["shape"] == [raw]
    assert parse_move(move.to_dict(), skeleton) == move  # round trip
    without = {key: value for key, value in data.items() if key != "shape"}
    assert parse_move(without, skeleton).shape == () and "shape" not in parse_move(without, skeleton).to_dict()
    with pytest.raises(MoveError, match=r"shape\[1\]\.says"):
        parse_move({**data, "shape": [raw, {**raw, "says": ""}]}, skeleton)
    with pytest.raises(MoveError, match="shape must be a list"):
        parse_move({**data, "shape": {"check": "near"}}, skeleton)


def test_the_served_format_lists_the_vocabulary(skeleton):
    shape = spec(skeleton)["shape"]
    assert set(shape["parts"]) == set(LANDMARKS)
    assert "throat" in shape["point_parts"] and "left_arm" in shape["capsule_parts"]
    assert shape["kinds"] == ["near", "apart", "side", "between", "angle"]
    assert json.loads(json.dumps(shape)) == shape
