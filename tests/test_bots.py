"""Bots: their navigation and escape, and ``topowrestle bot`` playing a match from the shell."""

import math
import random
import subprocess
import sys

import numpy as np
import pytest

from topowrestle.bots.brains import (
    ESCAPE_DRAGS,
    FRONT_ESCAPE_DRAGS,
    LEVELS,
    REAR_ESCAPE_DRAGS,
    TORSO_ESCAPE_DRAGS,
    Brain,
    Level,
    Reactions,
    behind,
    make_brain,
    placement,
    walk_toward,
)
from topowrestle.bots.client import Poses
from topowrestle.match import Settings, build_logic
from topowrestle.match.cli import http_url, websocket_url
from topowrestle.match.headless import HeadlessMatch
from topowrestle.net.live import LiveServer

pytestmark = pytest.mark.unit


@pytest.mark.parametrize("relation, expected", [
    ("behind", (-0.5, 0.0, 0.0)), ("front", (0.5, 0.0, math.pi)),
    ("left", (0.0, 0.5, -math.pi / 2)), ("right", (0.0, -0.5, math.pi / 2)),
])
def test_placement_follows_the_move_files_convention(relation, expected):
    x, y, heading = placement(relation, 0.5, (0.0, 0.0, 0.0))
    assert (x, y) == pytest.approx(expected[:2], abs=1e-12)
    assert math.cos(heading - expected[2]) == pytest.approx(1.0)


def simulate_walk(start, goal, obstacle, steps=600, dt=1 / 30):
    """Integrate the walk intents kinematically; the closest approach to the obstacle and the end."""
    x, y, h = start
    closest = math.inf
    for _ in range(steps):
        forward, left, turn = walk_toward((x, y, h), goal, obstacle, 0.6, 1.5)
        x += (math.cos(h) * forward - math.sin(h) * left) * dt
        y += (math.sin(h) * forward + math.cos(h) * left) * dt
        h += turn * dt
        closest = min(closest, math.hypot(x - obstacle[0], y - obstacle[1]))
    return (x, y, h), closest


def test_the_walk_reaches_a_placement_behind_the_opponent_by_going_around_it():
    opponent = (0.8, 0.0, math.pi)
    goal = placement("behind", 0.3, opponent)
    end, closest = simulate_walk((-0.8, 0.0, 0.0), goal, opponent[:2])
    assert math.hypot(end[0] - goal[0], end[1] - goal[1]) < 0.06
    assert math.cos(end[2] - goal[2]) > 0.98
    assert closest > 0.28  # circled at a distance until the last approach


def test_the_escaper_kneels_with_two_ramped_drags_only_when_attacked():
    logic = build_logic(Settings())
    m = HeadlessMatch(logic)
    welcome = m.join().welcome
    brain = make_brain("escaper", 1, welcome, level="hard")  # kneels from progress 0.25, one reaction later
    segments = np.stack([logic.skeleton.segments(logic.skeleton.neutral())] * 2)
    poses = Poses(segments, np.zeros((2, 42)))
    calm = {"phase": "free", "paused": False, "attacker": None, "progress": None, "clock": 1.0, "moves": []}
    assert brain.on_snapshot(calm, poses) == []
    attacked = {**calm, "phase": "attack", "attacker": 0, "progress": 0.4}
    assert brain.on_snapshot(attacked, poses) == [], "a person needs a reaction time to start escaping"
    starts = brain.on_snapshot({**attacked, "clock": 1.0 + LEVELS["hard"].reaction_s}, poses)
    assert [t for t, _ in starts] == ["drag_start"] * len(ESCAPE_DRAGS)
    moved = brain.on_snapshot({**attacked, "clock": 1.3 + 1.0}, poses)
    pelvis = next(f for t, f in moved if f["drag"] == 0)
    grab = np.array(starts[0][1]["target"])
    assert np.allclose(np.array(pelvis["target"]) - grab, ESCAPE_DRAGS[0][2], atol=1e-6)  # heading 0: world = body
    assert [t for t, _ in brain.on_snapshot(calm, poses)] == ["drag_end"] * len(ESCAPE_DRAGS)


@pytest.mark.parametrize("other, expected", [
    ((-0.3, 0.0, 0.0), True),  # a behind placement
    ((-0.3, 0.25, 0.5), True),  # behind, a little to the left, turned: still behind
    ((0.0, 0.3, -math.pi / 2), False),  # at the left side
    ((0.3, 0.0, math.pi), False),  # in front
])
def test_behind_means_within_45_degrees_of_straight_back(other, expected):
    assert behind((0.0, 0.0, 0.0), other) is expected
    turned = (1.0, 2.0, math.pi / 2)  # the same, with both turned a quarter and moved
    x, y, h = other
    assert behind(turned, (1.0 - y, 2.0 + x, h + math.pi / 2)) is expected


@pytest.mark.parametrize("move, attacker_x, attacker_y, escape", [
    ("rear_choke", -0.3, 0.0, "dive"),  # round the neck, from behind: dives forward
    ("rear_headlock", -0.3, 0.0, "dive"),
    ("front_headlock", 0.3, 0.0, "back"),  # round the neck, from the front: sits back out
    ("rear_choke", 0.3, 0.0, "back"),  # (the same tangles, the attacker in front: sits back)
    ("side_headlock", 0.0, 0.3, "kneel"),  # round the neck, from the side: kneels
    ("rear_bear_hug", -0.3, 0.0, "slip"),  # round the chest from behind: slips down, an arm raised
    ("front_bear_hug", 0.3, 0.0, "kneel"),  # (round the chest from the front: kneels)
    ("full_nelson", -0.3, 0.0, "kneel"),  # the arms from behind: kneels
])
def test_the_escaper_picks_its_escape_by_what_is_caught_and_where_the_attacker_stands(move, attacker_x, attacker_y,
                                                                                      escape):
    logic = build_logic(Settings())
    brain = make_brain("escaper", 1, HeadlessMatch(logic).join().welcome, react_progress=0.3)
    skeleton = logic.skeleton
    q = np.zeros((2, 42))
    q[0, 0], q[0, 1] = attacker_x, attacker_y  # the attacker (seat 0) 0.3 m behind, in front or at the side
    poses = Poses(np.stack([skeleton.segments(skeleton.neutral())] * 2), q)
    attacked = {"phase": "attack", "paused": False, "attacker": 0, "move": move, "progress": 0.3, "clock": 1.0,
                "moves": []}
    drags = {"dive": REAR_ESCAPE_DRAGS, "back": FRONT_ESCAPE_DRAGS, "slip": TORSO_ESCAPE_DRAGS,
             "kneel": ESCAPE_DRAGS}[escape]
    starts = brain.on_snapshot(attacked, poses)
    assert [t for t, _ in starts] == ["drag_start"] * len(drags) and brain.escapes_started == [1.0]
    moved = brain.on_snapshot({**attacked, "clock": 2.0}, poses)
    for (_, start), (_, drag), (_, _, offset) in zip(starts, moved, drags, strict=True):
        assert np.allclose(np.array(drag["target"]) - start["target"], offset, atol=1e-6)
    assert REAR_ESCAPE_DRAGS[1][2][0] > ESCAPE_DRAGS[1][2][0]  # the head goes further forward than a kneel's
    assert FRONT_ESCAPE_DRAGS[1][2][0] < 0 < ESCAPE_DRAGS[1][2][0]  # sitting back: the head goes backward


def test_a_scripted_escape_trigger_starts_the_kneel_the_tick_the_attack_reaches_it():
    logic = build_logic(Settings())
    brain = make_brain("escaper", 1, HeadlessMatch(logic).join().welcome, react_progress=0.5, level="easy")
    skeleton = logic.skeleton
    poses = Poses(np.stack([skeleton.segments(skeleton.neutral())] * 2), np.zeros((2, 42)))
    attacked = {"phase": "attack", "paused": False, "attacker": 0, "progress": 0.45, "clock": 1.0, "moves": []}
    assert brain.on_snapshot(attacked, poses) == []  # short of its trigger (easy's own is 0.6)
    starts = brain.on_snapshot({**attacked, "progress": 0.5, "clock": 1.02}, poses)
    assert [t for t, _ in starts] == ["drag_start"] * len(ESCAPE_DRAGS)


def first_pick_delay(level: str, seed: int, shown_at: float = 2.0, moves=("rear_choke",)) -> float:
    """Game seconds between an offer first shown (snapshots at 30 Hz) and the attacker bot's pick of it."""
    welcome = {"moves": [{"name": "rear_choke", "counter": False, "relation": "behind", "distance": 0.3}],
               "limits": {"max_walk_speed": 1.0, "max_turn_rate": 2.0}}
    brain = make_brain("attacker", 0, welcome, level=level, seed=seed)
    poses = Poses(np.zeros((2, 1, 2, 3)), np.zeros((2, 42)))
    for k in range(600):
        clock = shown_at + k / 30
        out = brain.on_snapshot({"phase": "engaged", "paused": False, "attacker": None, "progress": None,
                                 "clock": clock, "moves": list(moves)}, poses)
        picks = [f["move"] for t, f in out if t == "pick"]
        if picks:
            assert picks == ["rear_choke"]
            return clock - shown_at
    raise AssertionError("the bot never picked")


@pytest.mark.parametrize("level", ["easy", "normal", "hard"])
def test_a_bot_picks_an_offer_only_after_a_human_reaction_time(level):
    spec = LEVELS[level]
    delays = [first_pick_delay(level, seed) for seed in range(40)]
    assert min(delays) >= max(0.3, spec.reaction_s - spec.jitter_s) - 1e-9  # never faster than a person
    if spec.miss_chance == 0:
        assert max(delays) <= spec.reaction_s + spec.jitter_s + 1 / 30 + 1e-9
    else:  # some offers go unnoticed at the first glance and are picked one reaction later or more
        assert max(delays) > spec.reaction_s + spec.jitter_s + 1 / 30
    assert np.mean(delays) >= spec.reaction_s - 0.05


def test_easy_is_slower_than_normal_is_slower_than_hard():
    means = {level: np.mean([first_pick_delay(level, seed) for seed in range(40)]) for level in LEVELS}
    assert means["easy"] > means["normal"] > means["hard"]
    assert not LEVELS["easy"].counters and LEVELS["easy"].escape_depth < 1 <= LEVELS["hard"].escape_depth
    assert LEVELS["easy"].escape_progress > LEVELS["normal"].escape_progress > LEVELS["hard"].escape_progress


def test_an_offer_that_goes_away_is_reacted_to_afresh_when_it_comes_back():
    reactions = Reactions(Level(0.5, 0.0, 0.0, 0.3, 1.0, True), random.Random(1))
    assert reactions.ready(["a"], 0.0) == []
    assert reactions.ready(["a"], 0.49) == []
    assert reactions.ready(["a", "b"], 0.5) == ["a"]  # b just appeared: its own reaction time
    assert reactions.ready(["b"], 0.6) == []  # a went away
    assert reactions.ready(["a", "b"], 1.0) == ["b"]
    assert reactions.ready(["a", "b"], 1.1) == ["b"]
    assert reactions.ready(["a", "b"], 1.5) == ["a", "b"]


def test_unknown_bot_kinds_and_levels_are_refused():
    with pytest.raises(ValueError, match="unknown bot kind"):
        make_brain("ninja", 0, {})
    with pytest.raises(ValueError, match="unknown bot level"):
        make_brain("attacker", 0, {}, level="godlike")
    assert Brain(0, {"moves": [{"name": "a", "counter": True}, {"name": "b", "counter": False}]}).catalogue == [
        {"name": "b", "counter": False}]


@pytest.mark.parametrize("url, ws, http", [
    ("http://127.0.0.1:8000", "ws://127.0.0.1:8000/ws", "http://127.0.0.1:8000"),
    ("https://example.org", "wss://example.org/ws", "https://example.org"),
    ("ws://h:1/ws", "ws://h:1/ws", "http://h:1"),
    ("h:1", "ws://h:1/ws", "http://h:1"),
])
def test_bot_urls(url, ws, http):
    assert websocket_url(url) == ws and http_url(url) == http


@pytest.mark.process
@pytest.mark.slow
def test_the_bot_command_plays_a_match_to_its_end():
    with LiveServer({"countdown_s": 0.5, "lock_hold_s": 1.0, "points_to_win": 1, "max_rounds": 1}) as server:
        match_id = server.create_match()["id"]
        command = [sys.executable, "-m", "topowrestle", "bot", "--url", server.base_url, "--match", match_id]
        idle = subprocess.Popen([*command, "--seat", "1", "--kind", "idle"], stdout=subprocess.PIPE, text=True)
        attacker = subprocess.run([*command, "--seat", "0", "--kind", "attacker"], capture_output=True, text=True,
                                  timeout=180)
        idle_out = idle.communicate(timeout=60)[0]
    assert attacker.returncode == 0 and idle.returncode == 0, attacker.stderr
    assert "move_started" in attacker.stdout and "lock" in attacker.stdout
    assert 'match over — {"winner": 0, "reason": "points", "score": [1, 0]}' in attacker.stdout
    assert "match over" in idle_out
