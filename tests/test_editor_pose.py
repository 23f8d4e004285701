"""Posing a hold in the editor (``editor/posing.py``, ``EditorSolver`` pose mode): both wrestlers follow
drags through the editor's Duel, a let-go limb stays, the measured designed posture reproduces the live
writhe of every chain pair and is accepted as a move file's, the attacker can be re-placed (never into
the defender), and "settled" means every coordinate within tolerance, naming the one that is not."""

from __future__ import annotations

import math

import numpy as np
import pytest

from topowrestle.control.postures import PostureError, parse_designed_posture, posture_writhe_matrix
from topowrestle.control.tasks import Tangle
from topowrestle.editor import parse_draft
from topowrestle.editor.library import MoveLibrary
from topowrestle.editor.posing import chain_pair_table, posture_dict, replaced_attacker
from topowrestle.editor.solver import TOLERANCE, EditorSolver, misses
from topowrestle.topology import TopologyCoordinates

START = {"relation": "behind", "distance": 0.3}
pytestmark = [pytest.mark.unit, pytest.mark.slow]  # seconds of QP solving per test

ARM_NECK = {"attacker": "right_arm", "defender": "neck_head", "writhe": 0.0, "center": [0.0, 0.0], "density": 0.0}


def posing(skeleton) -> EditorSolver:
    solver = EditorSolver(skeleton)
    solver.set_draft(parse_draft({"start": START, "tangles": [ARM_NECK]}, skeleton), 0, 1, "pose")
    return solver


def drag_to(solver: EditorSolver, wrestler: int, segment: str, targets, ticks: int = 80) -> None:
    """Pull the end of ``segment`` through ``targets`` (world metres), ``ticks`` ticks each, then let go."""
    k = solver.skeleton.segment_index[segment]
    for target in targets:
        for _ in range(ticks // 2):
            solver.drag(wrestler, 0, k, 1.0, np.asarray(target, float))
            solver.advance(2)
    solver.release(wrestler, 0)


@pytest.fixture(scope="module")
def posed(skeleton) -> EditorSolver:
    """The attacker's right hand pulled round the front of the defender's neck from behind, and the
    defender's left hand raised: a one-arm choke posed by hand."""
    solver = posing(skeleton)
    neck = solver.duel.body(1).segments[skeleton.segment_index["neck"]].mean(axis=0)
    drag_to(solver, 0, "hand_r", [neck + [0.0, -0.25, 0.0], neck + [0.15, -0.15, -0.02], neck + [0.15, 0.05, -0.02],
                                  neck + [0.12, 0.15, -0.02]])
    hand = solver.duel.body(1).segments[skeleton.segment_index["hand_l"], 1]
    drag_to(solver, 1, "hand_l", [hand + [0.2, 0.0, 0.5]])
    solver.let_go = solver.duel.body(1).segments[skeleton.segment_index["hand_l"], 1].copy()  # type: ignore[attr-defined]
    solver.advance(300)
    return solver


def test_drags_pose_both_wrestlers_and_a_let_go_limb_stays(skeleton, posed):
    frame = posed.frame()
    assert frame["mode"] == "pose" and frame["posed"] and frame["stopped"] and frame["settled"]
    table = dict(zip(frame["pairs"]["chains"], frame["pairs"]["coords"], strict=True))
    chains = frame["pairs"]["chains"]
    w = table["right_arm"][chains.index("neck_head")][0]
    assert w > 0.3, "the posed arm wraps the neck"
    raised = posed.duel.body(1).segments[skeleton.segment_index["hand_l"], 1]
    assert raised[2] > 1.0, f"the defender's hand was raised (z = {raised[2]:.2f} m)"
    drift = np.linalg.norm(raised - posed.let_go)
    assert drift < 0.03, f"a let-go hand stays where it was put (it moved {100 * drift:.1f} cm in 5 s)"
    assert frame["posture_problem"] is None
    assert len(frame["pairs"]["coords"]) == 6 and all(len(row) == 6 for row in frame["pairs"]["coords"])


def test_the_measured_posture_reproduces_every_chain_pair_and_saves_as_a_move(skeleton, posed, tmp_path):
    frame = posed.frame()
    posture = parse_designed_posture(frame["posture"], skeleton)
    live = np.array(frame["pairs"]["coords"])
    measured = chain_pair_table(skeleton, posture_writhe_matrix(skeleton, posture)).coords
    assert np.abs(live[..., 0] - measured[..., 0]).max() < 0.01, "the posture has the live writhes (rounding only)"
    move = MoveLibrary(skeleton, tmp_path).save({
        "format": 1, "name": "posed_choke", "display_name": "Posed choke", "start": START,
        "tangles": [{"attacker": "right_arm", "defender": "neck_head"}], "designed_posture": frame["posture"],
        "grips": [{"hand": "right_hand", "to": {"defender": "neck", "fraction": 0.5}}]})
    (goal,) = move.tangles
    assert goal.writhe == pytest.approx(live[1, 2, 0], abs=0.01) and move.designed_posture is not None
    assert move.grips[0].target == "neck"


def test_the_posture_is_in_the_defenders_frame_whatever_the_world_placement(skeleton):
    q_att, q_def = skeleton.placed(-0.3, 0.1, 0.2), skeleton.neutral()
    q_att[skeleton.dof_names.index("elbow_r_flex")] = 1.2
    here = posture_dict(skeleton, q_att, q_def)
    # Turn and move both bodies together: the posture relative to the defender does not change.
    turn, shift = 1.1, np.array([0.7, -0.4])
    moved = []
    for q in (q_att, q_def):
        q = q.copy()
        c, s = math.cos(turn), math.sin(turn)
        q[:2] = np.array([[c, -s], [s, c]]) @ q[:2] + shift
        q[3] += turn
        moved.append(q)
    assert posture_dict(skeleton, *moved) == here
    assert here["attacker"]["root"]["x"] == pytest.approx(-0.3) and here["attacker"]["joints"] == {"elbow_r_flex": 1.2}
    assert here["defender"]["joints"] == {}


def test_the_attacker_is_re_placed_with_its_pose_but_never_into_the_defender(skeleton, posed):
    q_att, q_def = posed.duel.q(0), posed.duel.q(1)
    q = replaced_attacker(skeleton, q_att, q_def, -0.6, 0.2, 0.5)
    placed = posture_dict(skeleton, q, q_def)["attacker"]
    assert (placed["root"]["x"], placed["root"]["y"], placed["root"]["yaw"]) == (-0.6, 0.2, 0.5)
    assert placed["joints"] == posture_dict(skeleton, q_att, q_def)["attacker"]["joints"]
    with pytest.raises(PostureError, match="inside the defender"):
        replaced_attacker(skeleton, q_att, q_def, 0.0, 0.0, 0.0)
    with pytest.raises(PostureError, match=r"within 1\.5 m"):
        replaced_attacker(skeleton, q_att, q_def, 1.4, 1.4, 0.0)


def test_place_in_the_solver_keeps_the_pose_and_a_new_start_does_not_undo_it(skeleton):
    solver = posing(skeleton)
    solver.place(-0.5, 0.0, 0.3)
    frame = solver.frame()
    assert frame["posed"] and frame["posture"]["attacker"]["root"]["yaw"] == pytest.approx(0.3)
    later = parse_draft({"start": {"relation": "left", "distance": 0.4}, "tangles": [ARM_NECK]}, skeleton)
    solver.set_draft(later, 0, 2, "pose")
    assert solver.frame()["posture"]["attacker"]["root"]["x"] == pytest.approx(-0.5, abs=0.01)
    solver.reset()
    assert not solver.frame()["posed"], "reset goes back to the start placement"


def test_tune_mode_steers_the_posed_attacker_from_its_pose(skeleton, posed):
    solver = EditorSolver(skeleton)
    solver.set_draft(parse_draft({"start": START, "tangles": [ARM_NECK]}, skeleton), 0, 1, "pose")
    solver.place(*[posed.frame()["posture"]["attacker"]["root"][k] for k in ("x", "y", "yaw")])
    start = solver.frame()["tangles"][0]["current"][0]
    goal = {**ARM_NECK, "writhe": 0.4, "center": [0.05, 0.05], "density": -0.4}
    solver.set_draft(parse_draft({"start": START, "tangles": [goal]}, skeleton), 0, 2, "tune")
    assert solver.posed, "tuning keeps the posed bodies"
    solver.advance(300)
    frame = solver.frame()
    assert frame["mode"] == "tune" and frame["stopped"]
    assert abs(frame["tangles"][0]["current"][0] - 0.4) < abs(start - 0.4)
    assert frame["settled"] == (not frame["misses"])


def test_settled_means_every_coordinate_within_tolerance_and_says_which_is_not(skeleton):
    tangle = Tangle("right_arm", "neck_head", 0.4, (0.0, 0.1), -0.68)
    assert misses(tangle, TopologyCoordinates(0.41, (0.02, 0.08), -0.6)) == []
    assert misses(tangle, TopologyCoordinates(0.4, (0.0, 0.1), 0.52)) == ["density 0.52 vs −0.68"]
    assert misses(tangle, TopologyCoordinates(0.4 + 2 * TOLERANCE["writhe"], (0.3, 0.1), -0.68)) == [
        "writhe 0.46 vs 0.40", "center (attacker) 0.30 vs 0.00"]
    # A writhe the attacker cannot reach from behind: the solve stops, unsettled, naming it.
    solver = EditorSolver(skeleton)
    solver.set_draft(parse_draft({"start": START, "tangles": [{**ARM_NECK, "writhe": 1.5}]}, skeleton), 0, 1)
    solver.advance(300)
    frame = solver.frame()
    assert frame["stopped"] and not frame["settled"]
    assert frame["misses"][0].startswith("right arm × neck head: writhe"), frame["misses"]


def test_bad_drags_are_refused_and_the_solver_goes_on(skeleton):
    solver = posing(skeleton)
    with pytest.raises(ValueError, match="segment"):
        solver.drag(0, 0, 99, 0.5, np.zeros(3))
    with pytest.raises(ValueError, match="finite"):
        solver.drag(1, 0, 3, 0.5, np.array([0.0, math.nan, 1.0]))
    solver.release(1, 3)  # letting go of nothing is no error
    solver.advance(2)
    assert solver.frame()["tick"] == 2


def test_a_drafts_shape_checks_pass_or_fail_on_the_posed_bodies(skeleton, posed):
    shape = [{"check": "near", "part": {"attacker": "right_hand"}, "to": {"defender": "head"}, "within_cm": 25,
              "says": "the right hand is at the defender's head"},
             {"check": "near", "part": {"attacker": "left_hand"}, "to": {"defender": "head"}, "within_cm": 5,
              "says": "the left hand is at the defender's head"}]
    draft = parse_draft({"start": START, "tangles": [ARM_NECK], "shape": shape}, skeleton)
    posed.set_draft(draft, 0, 9, "pose")
    near, far = posed.frame()["shape"]
    assert near["passed"] and near["says"] == shape[0]["says"] and near["measured"] <= 25
    assert not far["passed"] and far["measured"] > 5 and far["needed"] == "≤ 5 cm"
    posed.set_draft(parse_draft({"start": START, "tangles": [ARM_NECK]}, skeleton), 0, 10, "pose")
    assert posed.frame()["shape"] == []
