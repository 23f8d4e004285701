"""An FSM built from several move directories (built-in + user library), its freshness check, which FSM a
server loads, and the bots' ``prefer`` option — the parts of the posture editor below the network."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest

from topowrestle.body import DEFAULT_SKELETON_PATH, load_skeleton
from topowrestle.bots.brains import Brain
from topowrestle.control.moves import MOVES_DIR
from topowrestle.editor.library import MoveLibrary
from topowrestle.fsm import FsmError, load_fsm
from topowrestle.fsm.build import build_fsm
from topowrestle.fsm.plan import BuildError
from topowrestle.fsm.store import move_files, read_fsm, source_hashes, write_fsm
from topowrestle.match import Settings, build_logic
from topowrestle.match.manager import load_logic

pytestmark = [pytest.mark.unit, pytest.mark.slow]

ONE_ARM_CHOKE = {"name": "one_arm_choke", "display_name": "One-arm choke",
                 "start": {"relation": "behind", "distance": 0.3},
                 "tangles": [{"attacker": "right_arm", "defender": "neck_head", "writhe": 0.38,
                              "center": [0.05, 0.05], "density": -0.4}]}


@pytest.fixture()
def two_dirs(tmp_path):
    """A small "built-in" directory (full_nelson) and a user library holding one saved move."""
    builtin = tmp_path / "builtin"
    builtin.mkdir()
    shutil.copy(MOVES_DIR / "full_nelson.json", builtin)
    library = MoveLibrary(load_skeleton(), tmp_path / "user" / "moves", builtin_dir=builtin)
    library.save(ONE_ARM_CHOKE)
    return builtin, library.user_dir


def test_an_fsm_built_from_two_directories_is_fresh_for_both_and_stale_for_one(tmp_path, two_dirs):
    builtin, user = two_dirs
    records = []
    doc = build_fsm(DEFAULT_SKELETON_PATH, [builtin, user], jobs=1, progress=records.append)
    assert set(doc["sources"]["moves"]) == {"full_nelson", "one_arm_choke"}
    assert doc["sources"] == source_hashes(DEFAULT_SKELETON_PATH, [builtin, user])
    planned = [r for r in records if r["event"] == "planned"]
    assert [(r["done"], r["total"]) for r in planned] == [(1, 2), (2, 2)], "progress names each planned move"
    assert [r["move"] for r in planned] == ["full_nelson", "one_arm_choke"]
    path = write_fsm(doc, tmp_path / "fsm.json")
    assert not list(tmp_path.glob(".*partial")), "written atomically: no temporary file left"
    fsm = load_fsm(path, moves_dir=[builtin, user])
    assert set(fsm.move_names) == {"full_nelson", "one_arm_choke"}
    with pytest.raises(FsmError, match=r"stale.*one_arm_choke"):
        read_fsm(path, moves_dir=builtin)
    logic = load_logic(Settings(), load_skeleton(), path, (builtin, user))
    assert [m["name"] for m in logic.catalogue] == ["full_nelson", "one_arm_choke"]


def test_a_move_name_in_two_directories_is_refused_before_any_planning(tmp_path, two_dirs):
    builtin, user = two_dirs
    shutil.copy(builtin / "full_nelson.json", user)
    with pytest.raises(FsmError, match="defined twice"):
        move_files([builtin, user])
    with pytest.raises(BuildError, match=r"full_nelson.*defined twice"):
        build_fsm(DEFAULT_SKELETON_PATH, [builtin, user], jobs=1, progress=lambda record: None)


def test_without_user_moves_or_their_fsm_the_server_uses_the_shared_fsm(tmp_path):
    builtin = sorted(p.stem for p in MOVES_DIR.glob("*.json"))
    empty = build_logic(Settings(user_dir=str(tmp_path)))
    assert empty.offers is not None and [m["name"] for m in empty.catalogue] == builtin
    MoveLibrary(load_skeleton(), Settings(user_dir=str(tmp_path)).user_moves_dir).save(ONE_ARM_CHOKE)
    (tmp_path / "fsm.json").write_text(json.dumps({"format": "topowrestle-fsm", "version": 1}))  # not usable
    unbuilt = build_logic(Settings(user_dir=str(tmp_path)))
    assert unbuilt.offers is not None and [m["name"] for m in unbuilt.catalogue] == builtin


def test_a_bot_with_prefer_aims_for_that_move_only():
    welcome = {"moves": [{"name": "rear_choke", "counter": False, "relation": "behind", "distance": 0.3},
                         {"name": "mine", "counter": False, "relation": "left", "distance": 0.5}],
               "limits": {"max_walk_speed": 1.0, "max_turn_rate": 2.0}}
    assert [m["name"] for m in Brain(0, welcome, prefer="mine").catalogue] == ["mine"]
    assert [m["name"] for m in Brain(0, welcome, prefer="absent").catalogue] == ["rear_choke", "mine"]
    snapshot = {"phase": "engaged", "paused": False, "attacker": None, "clock": 5.0, "moves": ["rear_choke"],
                "players": [{"taken": True}, {"taken": True}]}
    assert Brain(0, welcome, prefer="mine").on_snapshot(snapshot, None) == [], "never picks another move"
    picked = Brain(0, welcome, prefer="mine").on_snapshot({**snapshot, "moves": ["rear_choke", "mine"]}, None)
    assert picked == [("pick", {"move": "mine"})]
    assert Brain(0, welcome).on_snapshot(snapshot, None) == [("pick", {"move": "rear_choke"})]


#: From the front, the left arm round the defender's torso: solving it also crosses the attacker's arms
#: with the defender's (incidental tangles), which releasing the one designed tangle leaves in place.
FRONT_ARM_WRAP = {"name": "front_arm_wrap", "display_name": "Front arm wrap",
                  "start": {"relation": "front", "distance": 0.35},
                  "tangles": [{"attacker": "left_arm", "defender": "torso", "writhe": 0.3, "center": [0.0, 0.0],
                               "density": 0.0}]}


def built_beside(tmp_path, builtin_move: str, user_move: dict):
    """The FSM of one built-in move and one user move (as saved by the editor); and the build's records."""
    builtin = tmp_path / "builtin"
    builtin.mkdir()
    shutil.copy(MOVES_DIR / f"{builtin_move}.json", builtin)
    library = MoveLibrary(load_skeleton(), tmp_path / "user" / "moves", builtin_dir=builtin)
    library.save(user_move)
    records: list[dict] = []
    doc = build_fsm(DEFAULT_SKELETON_PATH, [builtin, library.user_dir], jobs=2, progress=records.append)
    return load_fsm(write_fsm(doc, tmp_path / "fsm.json"), moves_dir=[builtin, library.user_dir]), records


def test_a_hold_that_also_wraps_the_defenders_arms_still_builds_within_the_half_rule(tmp_path):
    fsm, _ = built_beside(tmp_path, "front_bear_hug", FRONT_ARM_WRAP)
    assert set(fsm.move_names) == {"front_bear_hug", "front_arm_wrap"}
    # The step from the untangled state is the attack's own approach: transit states along it, and
    # every edge of the move obeys the rule between the stored lists.
    edges = [e for e in fsm.edges if e.move == "front_arm_wrap" and e.kind == "attack"]
    transit = [n for n in fsm.nodes.values() if n.kind == "transit" and n.move == "front_arm_wrap"]
    assert transit and edges
    lists = {nid: np.array(node.tangle_list) for nid, node in fsm.nodes.items()}
    assert max(np.abs(lists[e.source] - lists[e.target]).max() for e in edges) < 0.5
    start = next(n.id for n in fsm.nodes.values() if n.kind == "untangled" and n.relation == "front")
    goal = next(n.id for n in fsm.nodes.values() if "front_arm_wrap" in n.designed_for)
    seen, frontier = {start}, [start]
    while frontier:
        frontier = [e.target for e in edges if e.source in frontier and e.target not in seen]
        seen.update(frontier)
    assert goal in seen, "the designed state is reachable from the untangled one"


#: From behind: the right arm hooks the defender's right arm, the left arm wraps the torso with the rear
#: bear hug's own goal (−0.3) — so the FSM would merge that state with a posture of rear_bear_hug's.
#: (Against the yielding defender a −0.25 wrap merges without breaking the rule: no replan to test.)
REAR_HOOK = {"name": "rear_hook", "display_name": "Rear hook", "start": {"relation": "behind", "distance": 0.3},
             "tangles": [{"attacker": "right_arm", "defender": "right_arm", "writhe": 0.3, "center": [0.0, 0.0],
                          "density": 0.0},
                         {"attacker": "left_arm", "defender": "torso", "writhe": -0.3, "center": [0.0, 0.0],
                          "density": 0.0}]}


def test_a_hold_whose_states_break_the_rule_once_merged_is_planned_again_on_its_own(tmp_path):
    fsm, records = built_beside(tmp_path, "rear_bear_hug", REAR_HOOK)
    assert {"event": "replan", "moves": ["rear_hook"]} in records, records
    lists = {nid: np.array(node.tangle_list) for nid, node in fsm.nodes.items()}
    assert max(np.abs(lists[e.source] - lists[e.target]).max() for e in fsm.edges if e.kind == "attack") < 0.5
    # planned again, its tangled states are its own; the untangled state is still shared
    shared = [n for n in fsm.nodes.values() if {"rear_hook", "rear_bear_hug"} <= set(n.members)]
    assert [n.kind for n in shared] == ["untangled"]
