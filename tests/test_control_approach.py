"""Walking in before wrapping: an attack begun away from its start placement first brings the
attacker's root there (the tangles ramp in only as it is reached), with the trunk upright on the way."""

import math

import numpy as np
import pytest

from topowrestle.control.duel import APPROACH_NEAR, APPROACH_TURN, Duel
from topowrestle.control.limits import UprightTrunk
from topowrestle.control.tasks import tangle_block

pytestmark = [pytest.mark.unit, pytest.mark.slow]

HZ = 60
#: The stated bound on the spine's forward flexion while walking in (rad per joint, ~17°).
MAX_FLEX = UprightTrunk.max_flex


def far_start(skeleton, move, distance: float = 1.0, turned: float = 0.0) -> Duel:
    """The defender at the origin facing +x; the attacker ``distance`` metres from it (pelvis to pelvis)
    along the move's start direction, heading the start's heading plus ``turned`` rad."""
    q_def = skeleton.neutral()
    x, y, heading = move.start.attacker_root(q_def[:2], q_def[3])
    direction = np.array([x, y]) / math.hypot(x, y)
    duel = Duel(skeleton, skeleton.placed(*(direction * distance), heading + turned), q_def)
    duel.set_roles(0, move)
    return duel


@pytest.mark.parametrize("name, turned", [("front_bear_hug", 0.0), ("rear_choke", 0.6)])
def test_the_attacker_reaches_its_placement_before_it_wraps(skeleton, moves, name, turned):
    move = moves[name]
    duel = far_start(skeleton, move, turned=turned)
    flex = [skeleton.dof_names.index(n) for n in ("lumbar_flex", "thorax_flex")]
    assert duel.placement_error()[0] > 0.5 and duel.approach_scale() == 0.0
    reached, rose, worst_flex = None, None, 0.0
    for k in range(4 * HZ):
        duel.tick()
        error, turn = duel.placement_error()
        if reached is None:
            worst_flex = max(worst_flex, float(duel.q(0)[flex].max()))
            if error <= APPROACH_NEAR and abs(turn) <= APPROACH_TURN:
                reached = k
        writhe = max(abs(tangle_block(skeleton, duel.pair.T, t).sum() / t.writhe) for t in move.tangles)
        if rose is None and writhe > 0.15:
            rose = k
    assert reached is not None and rose is not None
    assert reached < rose, f"the writhe rose at tick {rose}, the placement was reached at tick {reached}"
    assert reached <= 1.2 * HZ  # ~0.6 m at ≤ 1.2 m/s
    assert worst_flex <= MAX_FLEX + 1e-9  # no folding in half on the way
    # ... and the hold is then made as from the placement itself
    for t in move.tangles:
        assert abs(tangle_block(skeleton, duel.pair.T, t).sum() - t.writhe) <= 0.1 * abs(t.writhe) + 0.02
    assert all(w.failures == 0 for w in duel.wrestlers)


def test_the_feet_walk_with_the_root(skeleton, moves):
    """Walking in is a walk: the planted feet come along (they are not left behind a metre away)."""
    duel = far_start(skeleton, moves["rear_choke"])
    for _ in range(HZ):
        duel.tick()
    q = duel.q(0)
    feet = duel.body(0).segments[[skeleton.end_effectors["left_foot"], skeleton.end_effectors["right_foot"]]]
    assert np.abs(feet[..., :2].mean(axis=(0, 1)) - q[:2]).max() < 0.12


def test_an_attack_already_under_way_is_not_walked_back(skeleton, moves):
    """A switch or an FSM state mid-hold: the tangles are already there, so the attack goes on from
    where the attacker stands, even off its start placement."""
    move = moves["rear_choke"]
    duel = far_start(skeleton, move, distance=0.3)
    for _ in range(3 * HZ):
        duel.tick()
    held = [tangle_block(skeleton, duel.pair.T, t).sum() for t in move.tangles]
    duel.set_roles(0, move)  # the attack restarts where it stands
    duel.tick()
    assert duel.approach_scale() == 1.0
    assert all(abs(tangle_block(skeleton, duel.pair.T, t).sum() - w) < 0.05
               for t, w in zip(move.tangles, held, strict=True))
