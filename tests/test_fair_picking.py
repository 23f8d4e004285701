"""Fair picking (protocol.md §6): offers that do not flicker, counters up long enough to read and click."""

import math

import numpy as np
import pytest

from topowrestle.control.simulate import start_configurations
from topowrestle.match import Phase, Settings, build_logic
from topowrestle.match.headless import HeadlessMatch
from topowrestle.match.intents import Pick
from topowrestle.match.offers import OfferMemory, relative_root

pytestmark = pytest.mark.unit

HERE = (0.5, 0.0, 0.0)


def test_an_offer_located_once_is_shown_for_the_minimum_time_then_goes():
    memory = OfferMemory()
    assert memory.update(0, ["a"], 0.0, HERE, min_s=1.0, hold_s=0.5, near_m=0.2, near_rad=0.6) == ("a",)
    shown = [memory.update(0, [], t / 30, HERE, 1.0, 0.5, 0.2, 0.6) for t in range(1, 45)]
    assert all(s == ("a",) for s in shown[:29]) and all(s == () for s in shown[30:])


def test_a_flickering_offer_stays_up_and_keeps_its_place():
    memory = OfferMemory()
    seen = []
    for k in range(120):  # the FSM locates "b" every third tick only, "a" from tick 10 on
        located = (["a"] if k >= 10 else []) + (["b"] if k % 3 == 0 else [])
        seen.append(memory.update(0, located, k / 30, HERE, 1.0, 0.5, 0.2, 0.6))
    assert all("b" in s for s in seen)
    assert all(s == ("b", "a") for s in seen[10:]), "an offer keeps the place (key) it was first shown in"


@pytest.mark.parametrize("where", [(0.8, 0.0, 0.0), (0.5, 0.25, 0.0), (0.5, 0.0, 1.0)])
def test_an_offer_is_held_only_while_the_attacker_stays_near_where_it_was_offered(where):
    memory = OfferMemory()
    memory.update(0, ["a"], 0.0, HERE, 1.0, 0.5, 0.2, 0.6)
    assert memory.update(0, [], 0.1, (0.6, 0.1, 0.3), 1.0, 0.5, 0.2, 0.6) == ("a",)  # near: held
    assert memory.update(0, [], 0.2, where, 1.0, 0.5, 0.2, 0.6) == ()  # walked or turned away: gone at once


def test_the_two_seats_have_their_own_memories():
    memory = OfferMemory()
    memory.update(0, ["a"], 0.0, HERE, 1.0, 0.5)
    assert memory.update(1, [], 0.0, HERE, 1.0, 0.5) == ()
    memory.forget()
    assert memory.update(0, [], 0.1, HERE, 1.0, 0.5) == ()


def test_relative_root_is_in_the_defenders_frame():
    q_d = np.array([1.0, 2.0, 0.0, math.pi / 2])
    q_a = np.array([1.0, 1.5, 0.0, math.pi / 2])  # half a metre behind a defender facing +y
    forward, left, turn = relative_root(q_a, q_d)
    assert (forward, left, turn) == pytest.approx((-0.5, 0.0, 0.0), abs=1e-12)


# ---------------------------------------------------------------- in a match (real QPs and FSM)
@pytest.fixture(scope="module")
def logic():
    logic = build_logic(Settings(countdown_s=0.5, intermission_s=0.5, lock_hold_s=3.0, attack_stall_s=5.0))
    assert logic.offers is not None, "these tests need the built FSM (shared/fsm.json)"
    return logic


def started(logic, move: str) -> HeadlessMatch:
    m = HeadlessMatch(logic)
    m.start()
    m.place(*start_configurations(logic.skeleton, logic.moves[move]))
    m.tick()
    assert move in m.state.offered[0]
    return m


def test_walking_away_from_the_placement_takes_the_offer_away_at_once(logic):
    m = started(logic, "rear_choke")
    q_att, q_def = start_configurations(logic.skeleton, logic.moves["rear_choke"])
    q_att = q_att.copy()
    q_att[0] -= 1.0  # a metre further back: far out of the FSM's reach and of offer_near_m
    m.place(q_att, q_def)
    m.tick()
    assert "rear_choke" not in m.state.offered[0] and m.state.phase is Phase.FREE


def test_a_counter_stays_offered_at_least_counter_min_s_unless_the_attack_ends(logic):
    m = started(logic, "front_headlock")
    m.tick((0, Pick("front_headlock")))
    assert m.state.phase is Phase.ATTACK
    m.run(150, until=lambda s: "arm_drag" in s.offered[1])
    first = m.state.clock
    assert "arm_drag" in m.state.offered[1]
    settings = logic.settings
    while m.state.attack is not None and m.state.clock + settings.dt < first + settings.counter_min_s - 1e-6:
        m.tick()
        if m.state.attack is not None:
            assert "arm_drag" in m.state.offered[1], f"{m.state.clock - first:.2f} s after it was shown"
    m.tick((1, Pick("arm_drag")))  # picked near the end of its minimum time: still taken
    if m.state.attack is not None:
        assert m.state.attack.attacker == 1 and m.events("move_started")[-1]["counter"] is True


def test_the_first_pick_received_wins_and_the_other_is_told(logic):
    m = started(logic, "front_headlock")
    assert m.state.offered[1], "face to face, both have a hold in reach"
    m.tick((0, Pick("front_headlock")), (1, Pick(m.state.offered[1][0])))  # one tick, seat 0's received first
    assert [e["seat"] for e in m.events("move_started")] == [0] and m.state.attack.attacker == 0
    assert [e["code"] for e in m.errors(1)] == ["not_available"]  # not taken as a counter
