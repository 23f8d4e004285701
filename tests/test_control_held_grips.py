"""Grips that hold: once a grip is closed, the defender's step keeps the gripped landmark in the
attacker's hand (a soft task below a drag's weight), so the hand carries the limb, and a drag still
wins over it."""

from pathlib import Path

import numpy as np
import pytest

from topowrestle.control import load_move
from topowrestle.control.duel import GRIP_CLOSED, GRIP_RELEASE, Duel
from topowrestle.control.simulate import start_configurations

pytestmark = [pytest.mark.unit, pytest.mark.slow]

HZ = 60
DATA = Path(__file__).parent / "data" / "moves"


@pytest.fixture
def gripped(skeleton):
    """The hammerlock test move (right hand on the defender's right wrist) held for 4 s, grip closed."""
    move = load_move(DATA / "hammerlock_wrist.json", skeleton)
    duel = Duel(skeleton, *start_configurations(skeleton, move))
    duel.set_roles(0, move)
    for _ in range(4 * HZ):
        duel.tick()
    (grip,) = move.grips
    assert list(duel.held) == [0], "the grip closed"
    assert grip.reach(skeleton, duel.body(0).pose, duel.body(1).pose) <= GRIP_CLOSED
    return duel, grip


def points(skeleton, duel, grip):
    """(the attacker's gripping hand point, the defender's gripped landmark), world metres."""
    hand = duel.body(0).segments[skeleton.end_effectors[grip.hand], 1].copy()
    return hand, grip.landmark(skeleton, duel.body(1).pose)


def test_the_gripped_wrist_follows_the_hand(skeleton, gripped):
    duel, grip = gripped
    hand0, wrist0 = points(skeleton, duel, grip)
    move = np.array([-0.1, 0.0, 0.25])  # the attacker lifts its hand back and up (a drag of its own)
    segment = skeleton.end_effectors[grip.hand]
    for k in range(2 * HZ):
        duel.set_drag(0, 1, segment, 1.0, hand0 + min(1.0, k / HZ) * move)
        duel.tick()
    hand, wrist = points(skeleton, duel, grip)
    moved = hand - hand0
    assert np.linalg.norm(moved) > 0.2
    along = float((wrist - wrist0) @ moved / np.linalg.norm(moved))
    assert along >= 0.6 * np.linalg.norm(moved), (wrist - wrist0, moved)  # the wrist came along
    assert list(duel.held) == [0] and grip.reach(skeleton, duel.body(0).pose, duel.body(1).pose) <= GRIP_CLOSED


def test_a_drag_beats_the_grip(skeleton, gripped):
    duel, grip = gripped
    _, wrist0 = points(skeleton, duel, grip)
    target = wrist0 + np.array([0.4, 0.0, 0.2])  # the defender pulls its held wrist forward and up
    segment = skeleton.segment_index[grip.target]
    for k in range(2 * HZ):
        duel.set_drag(1, 1, segment, grip.fraction, wrist0 + min(1.0, k / (HZ / 2)) * (target - wrist0))
        duel.tick()
    _, wrist = points(skeleton, duel, grip)
    assert np.linalg.norm(wrist - target) < 0.03  # the drag (200) wins over the grip (120)
    assert all(w.failures == 0 for w in duel.wrestlers)


def test_a_grip_pulled_apart_lets_go(skeleton, gripped):
    """Yanked open beyond GRIP_RELEASE — the defender pulls its wrist away at a drag's full speed
    (2.5 m/s), faster than the attacker's hand follows (1.2 m/s) — the grip no longer holds it."""
    duel, grip = gripped
    _, wrist0 = points(skeleton, duel, grip)
    segment = skeleton.segment_index[grip.target]
    for _ in range(HZ):
        duel.set_drag(1, 1, segment, grip.fraction, wrist0 + np.array([0.9, 0.0, 0.0]))
        duel.tick()
        if not duel.held:
            break
    assert not duel.held
    assert grip.reach(skeleton, duel.body(0).pose, duel.body(1).pose) > GRIP_RELEASE
