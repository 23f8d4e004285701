"""Designed posture as the shape of the hold: the attacker is pulled toward its designed joint angles
only once its tangles have mostly made the hold, and the defender is held toward its designed posture
as the attack progresses (the full nelson raises the defender's arms), below a drag."""

import dataclasses

import numpy as np
import pytest

from topowrestle.control.duel import SHAPE_FROM, Duel
from topowrestle.control.simulate import run_scenario, start_configurations, tangle_label

pytestmark = [pytest.mark.unit, pytest.mark.slow]

HZ = 60


def elevation(skeleton, q, side: str) -> float:
    """Shoulder elevation (degrees): the upper arm against the trunk's downward axis (~9° at rest)."""
    segments = skeleton.segments(np.asarray(q))
    upper = segments[skeleton.segment_index[f"upperarm_{side}"]]
    chest = segments[skeleton.segment_index["chest"]]
    u, down = upper[1] - upper[0], chest[0] - chest[1]
    return float(np.degrees(np.arccos(u @ down / np.linalg.norm(u) / np.linalg.norm(down))))


def hands_behind_neck(skeleton, q_att, q_def) -> bool:
    """Both attacker hands behind the defender's neck (≥ 5 cm behind its axis, in the defender's frame,
    within 12 cm of its mid-plane), at or above shoulder height and below the top of the head."""
    d = skeleton.segments(np.asarray(q_def))
    heading = float(q_def[3])
    forward = np.array([np.cos(heading), np.sin(heading), 0.0])
    left = np.array([-np.sin(heading), np.cos(heading), 0.0])
    neck = d[skeleton.segment_index["neck"]].mean(axis=0)
    shoulders = min(d[skeleton.segment_index[f"upperarm_{s}"], 0, 2] for s in "lr")
    top = d[skeleton.segment_index["head"], 1, 2]
    a = skeleton.segments(np.asarray(q_att))
    for h in ("left_hand", "right_hand"):
        p = a[skeleton.end_effectors[h], 1]
        if not ((p - neck) @ forward < -0.05 and abs((p - neck) @ left) < 0.12 and shoulders <= p[2] <= top):
            return False
    return True


def test_the_full_nelson_raises_the_defenders_arms(skeleton, moves):
    move = moves["full_nelson"]
    assert move.designed_posture is not None and move.grips
    result = run_scenario(skeleton, move, [], 10 * HZ, record=True)
    q_att, q_def = (np.array(q) for q in result.records[-1]["q"])
    assert min(elevation(skeleton, q_def, s) for s in "lr") >= 45.0  # held up: 9° at rest
    assert hands_behind_neck(skeleton, q_att, q_def)
    for tangle in move.tangles:
        assert abs(result.writhe[tangle_label(tangle)][-1] - tangle.writhe) <= 0.1 * abs(tangle.writhe)
    assert result.min_clearance.min() >= -0.01 and result.min_self_clearance.min() >= -0.01
    assert result.failures == 0 and result.finite


def test_without_its_tangles_the_posture_and_grips_do_not_make_the_hold(skeleton, moves):
    """Topology stays the driver: the same move with its tangles taken out — designed posture and grips
    kept — leaves both wrestlers where they stand."""
    move = moves["full_nelson"]
    alone = dataclasses.replace(move, tangles=())
    result = run_scenario(skeleton, alone, [], 5 * HZ, record=True)
    a1, d1 = (np.array(q) for q in result.records[-1]["q"])
    assert max(elevation(skeleton, d1, s) for s in "lr") < 15.0  # the arms were not raised
    assert not hands_behind_neck(skeleton, a1, d1)  # no reach for it
    T = [np.asarray(result.records[k]["q"]) for k in (0, -1)]
    assert np.abs(T[1][0][6:] - T[0][0][6:]).max() < 0.15  # the attacker's joints barely moved


def test_a_drag_beats_the_hold_on_the_defender(skeleton, moves):
    """Once the nelson holds the arms up, the defender's player drags its right hand down to its hip:
    the hold on its posture is dropped while it drags and the hand goes where it is dragged."""
    move = moves["full_nelson"]
    duel = Duel(skeleton, *start_configurations(skeleton, move))
    duel.set_roles(0, move)
    for _ in range(6 * HZ):
        duel.tick()
    held = elevation(skeleton, duel.q(1), "r")
    assert held >= 90.0  # raised above the shoulder by the hold
    hand = skeleton.end_effectors["right_hand"]
    start = duel.body(1).segments[hand, 1].copy()
    target = np.array([0.05, -0.3, 0.8])
    for k in range(3 * HZ):
        duel.set_drag(1, 1, hand, 1.0, start + min(1.0, k / HZ) * (target - start))
        duel.tick()
    assert np.linalg.norm(duel.body(1).segments[hand, 1] - target) < 0.05
    # The arm comes down from above the shoulder to below it. Not to hanging: the attacker's arm still
    # hooked under the armpit keeps the elbow out to the side, hand on the hip (~56°, from 105°).
    assert elevation(skeleton, duel.q(1), "r") < min(75.0, held - 30.0)
    assert all(w.failures == 0 for w in duel.wrestlers)


def test_the_shape_waits_for_the_tangles(skeleton, moves):
    """The attacker's designed-posture pull is gated by the tangles' progress: until the attack is
    SHAPE_FROM of the way, the attacker moves exactly as with the pull switched off (the designed
    posture removed); after, it differs. (The front bear hug: against this rigid defender, whose hanging
    arms close its armpits, the full nelson's tangles alone stall at half their writhe.)"""
    move = moves["front_bear_hug"]
    plain = dataclasses.replace(move, designed_posture=None, grips=())
    shaped = dataclasses.replace(move, grips=())
    duels = []
    for m in (plain, shaped):
        duel = Duel(skeleton, *start_configurations(skeleton, m), yielding=False)
        duel.set_roles(0, m)
        duels.append(duel)
    ticks = 0
    while duels[0].progress() < SHAPE_FROM:
        for duel in duels:
            duel.tick()
        ticks += 1
        assert ticks < 3 * HZ
    assert np.abs(duels[0].q(0) - duels[1].q(0)).max() < 1e-9
    assert ticks > 3  # the tangles alone made that much of the hold
    for _ in range(2 * HZ):
        for duel in duels:
            duel.tick()
    assert np.abs(duels[0].q(0) - duels[1].q(0)).max() > 0.02
