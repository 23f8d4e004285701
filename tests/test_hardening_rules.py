"""Match rules a client written from shared/protocol.md relies on, driven headless with the real QPs and
FSM: counter-only moves are never offered or accepted as switches."""

import pytest

from topowrestle.control.simulate import start_configurations
from topowrestle.match import MatchLogic, Phase, Settings, build_logic
from topowrestle.match.headless import HeadlessMatch
from topowrestle.match.intents import Pick

FAST = Settings(countdown_s=0.5, intermission_s=0.5, lock_hold_s=1.0, attack_stall_s=3.0)


@pytest.fixture(scope="module")
def logic() -> MatchLogic:
    logic = build_logic(FAST)
    assert logic.offers is not None, "these tests need the built FSM (shared/fsm.json)"
    return logic


def attacking(logic: MatchLogic, move: str) -> HeadlessMatch:
    """A started match where seat 0 has launched ``move`` against an idle seat 1."""
    m = HeadlessMatch(logic)
    m.start()
    q_att, q_def = start_configurations(logic.skeleton, logic.moves[move])
    m.place(q_att, q_def)
    m.tick()
    m.tick((0, Pick(move)))
    assert m.state.phase is Phase.ATTACK and m.state.attack.move == move
    return m


@pytest.mark.parametrize("move", ["front_headlock", "front_bear_hug"])  # the paths that hold counters' states
def test_counter_only_moves_are_never_offered_to_the_attacker_as_switches(logic, move):
    counters = {name for name in logic.moves if logic.offers.is_counter(name)}
    assert counters >= {"arm_drag", "double_underhook"}
    m = attacking(logic, move)
    offered, defender = set(), set()
    for _ in range(150):
        m.tick()
        if m.state.attack is None:
            break
        offered |= set(m.state.offers[0])
        defender |= set(m.state.offers[1])
    assert offered and not offered & counters, offered
    assert defender & counters  # still the defender's: a counter is launched by the one attacked


def test_a_counter_only_move_picked_by_the_attacker_is_refused_not_switched(logic):
    m = attacking(logic, "front_headlock")
    m.run(150, until=lambda s: "double_underhook" in s.offers[1])
    m.tick((0, Pick("double_underhook")), (0, Pick("arm_drag")))
    assert not m.events("move_switched")
    assert m.state.attack.move == "front_headlock" and m.state.attack.attacker == 0
    assert [e["code"] for e in m.errors(0)] == ["not_available"]  # one per code and tick (protocol.md §7)
    T = m.state.duel.pair.T  # seat 0 attacks: its segments are the rows
    assert logic.offers.switch("front_headlock", "double_underhook", T) is None
    assert logic.offers.switch("front_headlock", "arm_drag", T) is None
