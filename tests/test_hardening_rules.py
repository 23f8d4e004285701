"""Match rules a client written from shared/protocol.md relies on, driven headless with the real QPs and
FSM: counter-only moves are never offered or accepted as switches; the lock timer runs only at the
progress snapshots show."""

import msgpack
import pytest

from topowrestle.bots.brains import make_brain
from topowrestle.bots.client import poses
from topowrestle.control.simulate import start_configurations
from topowrestle.match import MatchLogic, Phase, Settings, build_logic
from topowrestle.match.headless import HeadlessMatch
from topowrestle.match.intents import Pick
from topowrestle.net.protocol import Protocol

pytestmark = [pytest.mark.unit, pytest.mark.slow]

FAST = Settings(countdown_s=0.5, intermission_s=0.5, lock_hold_s=1.0, attack_stall_s=3.0)
RULES = Settings(countdown_s=0.5, intermission_s=0.5)


@pytest.fixture(scope="module")
def logic() -> MatchLogic:
    logic = build_logic(FAST)
    assert logic.offers is not None, "these tests need the built FSM (shared/fsm.json)"
    return logic


@pytest.fixture(scope="module")
def default_rules() -> MatchLogic:
    """The default lock/escape rules (lock_hold_s 3 s, attack_stall_s 5 s), short pauses."""
    return build_logic(RULES)


def bot_intents(m: HeadlessMatch, brains: dict, protocol: Protocol) -> list:
    """Feed each seat's latest snapshot to its bot brain; its messages go through the real decoder."""
    intents = []
    for seat, brain in brains.items():
        snap = next(o.payload for o in reversed(m.sent) if o.kind == "snapshot" and o.to == seat)
        pose = poses(snap, m.logic.skeleton.n_segments, len(snap["q"]) // 8)
        for type_, fields in brain.on_snapshot(snap, pose):
            _, intent = protocol.decode(msgpack.packb({"type": type_, **fields}))
            intents.append((seat, intent))
    return intents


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
        offered |= set(m.state.offered[0])
        defender |= set(m.state.offered[1])
    assert offered and not offered & counters, offered
    assert defender & counters  # still the defender's: a counter is launched by the one attacked


def test_a_counter_only_move_picked_by_the_attacker_is_refused_not_switched(logic):
    m = attacking(logic, "front_headlock")
    m.run(150, until=lambda s: "double_underhook" in s.offered[1])
    m.tick((0, Pick("double_underhook")), (0, Pick("arm_drag")))
    assert not m.events("move_switched")
    assert m.state.attack.move == "front_headlock" and m.state.attack.attacker == 0
    assert [e["code"] for e in m.errors(0)] == ["not_available"]  # one per code and tick (protocol.md §7)
    T = m.state.duel.pair.T  # seat 0 attacks: its segments are the rows
    assert logic.offers.switch("front_headlock", "double_underhook", T) is None
    assert logic.offers.switch("front_headlock", "arm_drag", T) is None


@pytest.mark.parametrize(("move", "react"), [("front_headlock", 0.9), ("rear_bear_hug", 0.9)])
def test_the_lock_timer_runs_only_while_the_snapshot_progress_is_at_the_lock_threshold(default_rules, move, react):
    """An attack launched from its start placement against the escaper bot, which starts kneeling out
    once progress reaches ``react``: the attack wobbles just under the designed state. Every snapshot
    with the lock timer running shows progress ≥ lock_progress, and a lock comes only after
    lock_hold_s of such snapshots (before issue 16 a hysteresis kept timing at 0.87 and scored)."""
    m = attacking(default_rules, move)
    protocol = Protocol(RULES, default_rules.skeleton.n_segments, tuple(default_rules.moves))
    escaper = make_brain("escaper", 1, default_rules.welcome(m.state, 1, None, m.now), react_progress=react)
    m.run(int(12 * RULES.tick_hz), until=lambda s: s.phase is not Phase.ATTACK,
          each=lambda s: bot_intents(m, {1: escaper}, protocol))
    assert m.events("lock") or m.events("escape"), "the attack neither locked nor was escaped"
    snaps = [o.payload for o in m.sent if o.kind == "snapshot" and o.to == "spectators"]
    timed = [s for s in snaps if s["lock"]]
    assert timed, "the attack never reached the designed state"
    assert all(s["progress"] >= RULES.lock_progress for s in timed), sorted(s["progress"] for s in timed)[:5]
    for lock in m.events("lock"):
        before = [s for s in snaps if lock["tick"] - RULES.lock_hold_s * RULES.tick_hz <= s["tick"] < lock["tick"]]
        assert before and all(s["progress"] >= RULES.lock_progress for s in before)
