"""Each built-in move's shape checks hold on its simulated hold: idle defender, 600 ticks, every frame of
the last second (``simulate.idle_hold``, the hold ``topowrestle render`` draws and ``topowrestle
shapes`` checks). Also the ``topowrestle shapes`` command's report and exit status."""

import json
import subprocess
import sys

import pytest

from topowrestle.control.moves import MOVES_DIR
from topowrestle.control.shapes import check_shape_frames
from topowrestle.control.simulate import idle_hold, last_frames

MOVE_NAMES = sorted(p.stem for p in MOVES_DIR.glob("*.json"))


@pytest.mark.unit
@pytest.mark.slow
@pytest.mark.parametrize("name", MOVE_NAMES)
def test_the_hold_looks_like_its_name(skeleton, moves, name):
    move = moves[name]
    assert move.shape, f"{name} has no shape checks"
    results = check_shape_frames(skeleton, move, last_frames(idle_hold(skeleton, move, 600)))
    failed = [f"{r.says}: {r.measured:+.1f} {r.unit} (needs {r.needed}, fails on {r.failed_frames}/{r.frames} "
              "frames)" for r in results if not r.passed]
    assert not failed, f"{name}: " + "; ".join(failed)


@pytest.mark.unit
def test_every_built_in_move_has_checks_and_an_upright_attacker(moves):
    for name, move in moves.items():
        assert len(move.shape) >= 3, name
        assert any(c.kind == "angle" and c.measure == "lean" and c.part.role == "attacker" and c.hi <= 45
                   for c in move.shape), f"{name}: no 'trunk not folded in half' check"


@pytest.mark.process
@pytest.mark.slow
def test_the_command_reports_each_check_and_fails_when_one_fails(tmp_path):
    """`topowrestle shapes --move` on a move whose hands cannot be 2 cm apart in 30 ticks (they start at
    its sides) and whose attacker does stand behind: one FAIL, one pass, exit status 1, JSON alike."""
    data = json.loads((MOVES_DIR / "rear_choke.json").read_text())
    data["shape"] = [
        {"check": "side", "part": {"attacker": "trunk"}, "is": "behind", "of": {"defender": "trunk"}, "by_cm": 15,
         "says": "the attacker stands behind"},
        {"check": "near", "part": {"attacker": "left_hand"}, "to": {"attacker": "right_hand"}, "within_cm": 2,
         "says": "the hands are locked"},
    ]
    path = tmp_path / "variant.json"
    path.write_text(json.dumps(data))
    cmd = [sys.executable, "-m", "topowrestle", "shapes", "--move", str(path), "--ticks", "30"]
    text = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert text.returncode == 1, text.stderr
    assert "rear_choke: 1/2 checks pass" in text.stdout
    assert "  pass  the attacker stands behind" in text.stdout and "  FAIL  the hands are locked" in text.stdout
    report = json.loads(subprocess.run([*cmd, "--json"], capture_output=True, text=True, timeout=300).stdout)
    assert [c["passed"] for c in report[0]["checks"]] == [True, False]
    assert report[0]["checks"][1]["frames"] == 31  # the last second is longer than the run: the start and every tick
    bad = subprocess.run([sys.executable, "-m", "topowrestle", "shapes", "--move", "no_such_move"],
                         capture_output=True, text=True, timeout=300)
    assert bad.returncode == 2 and "unknown move 'no_such_move'" in bad.stderr
