"""The paper's scenarios, headless, with the real QP solver (paper §4.4, §5; Figs. 7–10)."""

import json
import subprocess
import sys

import numpy as np
import pytest

from topowrestle.control.simulate import dive_script, kneel_script, run_scenario, tangle_label
from topowrestle.match.rules import escape_rule
from topowrestle.match.settings import Settings

pytestmark = [pytest.mark.unit, pytest.mark.slow]

HZ = 60
TEN_SECONDS = 10 * HZ




def assert_physically_sound(result) -> None:
    """What must hold in every scenario: no pass-through, no overlap, limits, floor, finite, no failure."""
    assert result.finite
    assert result.max_jump.max() < 0.5, "a T_ij changed by a whole crossing in one tick: pass-through"
    assert result.min_clearance.min() >= -0.005, "capsules of the two bodies interpenetrate"
    assert result.min_self_clearance.min() >= -0.01, "a body passes through itself"
    assert result.joint_violation.max() <= 1e-9
    assert result.min_floor.min() >= -1e-4, "something went below the floor (0.1 mm: linearisation)"
    assert result.failures == 0


@pytest.mark.parametrize("move_name", ["rear_choke", "full_nelson"])
def test_attacker_reaches_and_holds_the_hold_against_an_idle_defender(skeleton, moves, move_name):
    move = moves[move_name]
    result = run_scenario(skeleton, move, [], TEN_SECONDS, ends=escape_rule(Settings()))
    for tangle in move.tangles:
        writhe = result.writhe[tangle_label(tangle)]
        # within 0.15, or a quarter of a smaller goal (an absolute 0.15 would count a ±0.15 goal as
        # "reached" at the untangled start)
        within = np.abs(writhe - tangle.writhe) <= min(0.15, 0.25 * abs(tangle.writhe))
        first = int(np.argmax(within))
        assert within.any() and within[first:].all(), f"{tangle_label(tangle)} not reached, or not held"
        assert first < TEN_SECONDS - HZ  # reached with at least a second of holding left
    assert not result.events
    assert_physically_sound(result)


def test_attack_targets_move_gradually(skeleton, moves):
    result = run_scenario(skeleton, moves["rear_choke"], [], HZ)
    for writhe in result.writhe.values():
        assert np.abs(np.diff(writhe)).max() < 0.03  # the commanded writhe moves ≤ 0.35/s ≈ 0.006 per tick


def test_defender_who_kneels_as_the_choke_closes_escapes(skeleton, moves):
    move = moves["rear_choke"]
    result = run_scenario(skeleton, move, kneel_script(skeleton, react_at=0.2), TEN_SECONDS,
                          ends=escape_rule(Settings()))
    neck = move.tangles[0]
    assert result.writhe[tangle_label(neck)].max() < 0.5 * neck.writhe
    assert [event for _, event in result.events] == ["escaped"]
    assert_physically_sound(result)


def test_defender_who_kneels_too_late_stays_in_the_choke(skeleton, moves):
    move = moves["rear_choke"]
    result = run_scenario(skeleton, move, kneel_script(skeleton, react_at=3.0), TEN_SECONDS,
                          ends=escape_rule(Settings()))
    neck = result.writhe[tangle_label(move.tangles[0])]
    assert neck[3 * HZ:].min() > 0.5 * move.tangles[0].writhe  # never let go once the kneel starts
    assert abs(neck[-1] - move.tangles[0].writhe) <= 0.15
    assert not result.events
    assert_physically_sound(result)


def test_defender_who_dives_forward_out_of_the_rear_choke_escapes_where_a_kneel_is_wrapped_again(skeleton, moves):
    # 1 s into the choke (about when the escaping bot reacts in a match): kneeling straight down leaves the
    # neck under the attacker's arm, which wraps it again; diving forward takes it out of reach.
    move = moves["rear_choke"]
    neck = tangle_label(move.tangles[0])
    kneel = run_scenario(skeleton, move, kneel_script(skeleton, react_at=1.0), TEN_SECONDS,
                         ends=escape_rule(Settings()))
    assert not kneel.events
    assert kneel.writhe[neck][-1] > 0.9 * move.tangles[0].writhe
    dive = run_scenario(skeleton, move, dive_script(skeleton, react_at=1.0), TEN_SECONDS,
                        ends=escape_rule(Settings()))
    assert [event for _, event in dive.events] == ["escaped"]
    # Out of the arm (under a quarter of its goal) once the dive is down; the attacker's arm gets back to
    # about half the goal and no further, short of the designed state the lock needs: the stall rule.
    lock = Settings().lock_progress * move.tangles[0].writhe
    assert dive.writhe[neck][HZ:2 * HZ].min() < 0.25 * move.tangles[0].writhe
    assert dive.writhe[neck][2 * HZ:].max() < lock < kneel.writhe[neck][2 * HZ:].max()
    assert_physically_sound(dive)


def test_defender_who_dives_too_late_stays_in_the_choke(skeleton, moves):
    move = moves["rear_choke"]
    result = run_scenario(skeleton, move, dive_script(skeleton, react_at=3.0), TEN_SECONDS,
                          ends=escape_rule(Settings()))
    assert not result.events
    assert abs(result.writhe[tangle_label(move.tangles[0])][-1] - move.tangles[0].writhe) <= 0.15
    assert_physically_sound(result)


def test_osqp_backend_runs_the_same_scenario(skeleton, moves):
    move = moves["full_nelson"]
    result = run_scenario(skeleton, move, [], 4 * HZ, solver="osqp")
    for tangle in move.tangles:
        assert abs(result.writhe[tangle_label(tangle)][-1] - tangle.writhe) <= 0.15
    assert_physically_sound(result)


def test_dragging_defender_follows_the_pointer_under_the_sigma_bound(skeleton, moves, tmp_path):
    script = tmp_path / "wave.json"
    script.write_text(json.dumps({"format": 1, "drags": [
        {"segment": "hand_r", "fraction": 1.0, "start": 0.0, "duration": 1.0, "offset": [0.3, -0.2, 0.6],
         "hold": 5.0}]}))
    from topowrestle.control.simulate import load_script

    result = run_scenario(skeleton, moves["full_nelson"], load_script(script, skeleton), 3 * HZ, record=True)
    first, last = (np.array(result.records[k]["q"][1]) for k in (0, -1))
    start = skeleton.end_effector(skeleton.pose(first), "right_hand")
    end = skeleton.end_effector(skeleton.pose(last), "right_hand")
    offset = np.array([0.3, -0.2, 0.6])
    assert np.linalg.norm(end - (start + offset)) < np.linalg.norm(offset) * 0.5
    assert_physically_sound(result)


@pytest.mark.process
def test_sim_command_reports_json_and_records_every_tick(tmp_path):
    record = tmp_path / "rec.json"
    out = subprocess.run([sys.executable, "-m", "topowrestle", "sim", "--move", "rear_choke", "--defender", "idle",
                          "--ticks", "30", "--json", "--record", str(record)],
                         capture_output=True, text=True, timeout=120, check=True).stdout
    summary = json.loads(out)
    assert summary["ticks"] == 30 and set(summary["tangles"]) == {"right_arm:neck_head", "right_arm:right_arm"}
    for key in ("min_clearance_m", "max_abs_T", "solver_failures", "tick_ms"):
        assert key in summary
    doc = json.loads(record.read_text())
    assert doc["format"] == "topowrestle-record" and len(doc["dof_names"]) == 42
    assert [t["tick"] for t in doc["ticks"]] == list(range(31))
    assert all(len(t["q"]) == 2 and len(t["q"][0]) == 42 for t in doc["ticks"])


@pytest.mark.process
@pytest.mark.parametrize("args, message", [
    (["--move", "no_such_move"], "unknown move"),
    (["--move", "rear_choke", "--defender", "drag-script"], "--defender takes"),
    (["--move", "rear_choke", "--defender", "drag-script", "/nonexistent.json"], "cannot read drag script"),
    (["--move", "rear_choke", "--ticks", "0"], "outside [1, 1000000]"),
    (["--move", "rear_choke", "--ticks", "many"], "is not an integer"),
    (["--move", "rear_choke", "--hz", "0"], "outside [1.0, 1000.0]"),
    (["--move", "rear_choke", "--defender", "kneel", "--react-at", "-1"], "outside [0.0, 3600.0]"),
])
def test_sim_command_rejects_bad_arguments_clearly(args, message):
    proc = subprocess.run([sys.executable, "-m", "topowrestle", "sim", *args], capture_output=True, text=True,
                          timeout=60)
    assert proc.returncode == 2 and message in proc.stderr
