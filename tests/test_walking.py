"""Walking in the free phase (``Duel`` walk intents): a turn stays made once the wrestler stops.

The feet's anchors turn with the root (``Duel._tasks``); anchors that only slid left the turn in the
twisted legs, which unwound it within half a second of stopping: nobody could face a new way, so a
bot going round to a placement behind its opponent never stood there long enough to pick the hold.
"""

import math

import numpy as np
import pytest

from topowrestle.control.duel import Duel

pytestmark = pytest.mark.unit


def run(duel: Duel, seconds: float, forward: float = 0.0, left: float = 0.0, turn: float = 0.0) -> None:
    for _ in range(round(seconds / duel.dt)):
        duel.set_walk(0, forward, left, turn, max_speed=1.0, max_turn=2.0)
        duel.tick()


def foot_heading(duel: Duel) -> float:
    """The direction (rad) from heel to toe of wrestler 0's left foot, in the floor plane."""
    heel, toe = duel.body(0).segments[duel.feet[0]][:, :2]
    return math.atan2(*(toe - heel)[::-1])


@pytest.mark.parametrize(("forward", "turn"), [(0.0, 1.5), (0.0, -1.5), (0.4, 1.0)])
def test_a_turn_stays_made_once_the_wrestler_stops(skeleton, forward, turn):
    duel = Duel(skeleton, skeleton.placed(0.0, 0.0, 0.0), skeleton.placed(3.0, 0.0, math.pi))
    foot_before = foot_heading(duel)
    for _ in range(3):  # three turns in a row: each one adds up (more than the legs could twist)
        run(duel, 1.0, forward=forward, turn=turn)
        turned = float(duel.q(0)[3])
        run(duel, 1.0)  # stand still
        assert abs(float(duel.q(0)[3]) - turned) < 0.05, "the heading sprang back once the turn stopped"
    assert abs(float(duel.q(0)[3])) > 3.0 * abs(turn) * 0.8  # ≈ 3 s of turning at the asked rate
    twist = math.remainder(foot_heading(duel) - foot_before - float(duel.q(0)[3]), math.tau)
    assert abs(twist) < 0.15, "the feet turned with the body"
    assert np.all(np.isfinite(duel.q(0)))
