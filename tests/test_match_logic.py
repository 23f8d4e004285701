"""The rules of a match, driven headless (no sockets, simulated clock) with the real QPs and FSM."""

import math

import msgpack
import numpy as np
import pytest

from topowrestle.bots.brains import make_brain
from topowrestle.bots.client import poses
from topowrestle.control.simulate import start_configurations
from topowrestle.match import ErrorCode, JoinError, MatchLogic, MatchResult, Phase, Settings, build_logic
from topowrestle.match.headless import HeadlessMatch
from topowrestle.match.intents import DragMove, DragStart, IkMode, Pick, Ready, Rematch, Walk
from topowrestle.match.rules import MatchEnd
from topowrestle.net.protocol import Protocol

pytestmark = pytest.mark.unit

FAST = Settings(countdown_s=0.5, intermission_s=0.5, lock_hold_s=1.0, attack_stall_s=3.0)


@pytest.fixture(scope="module")
def logic() -> MatchLogic:
    logic = build_logic(FAST)
    assert logic.offers is not None, "these tests need the built FSM (shared/fsm.json)"
    return logic


@pytest.fixture()
def match(logic) -> HeadlessMatch:
    return HeadlessMatch(logic)


#: A hold a kneel escapes when it comes once the attack is under way (a tangle is undone).
ESCAPED_MOVE = "front_bear_hug"


def started(logic) -> HeadlessMatch:
    m = HeadlessMatch(logic)
    m.start()
    assert m.state.phase is Phase.FREE
    return m


def at_start_of(m: HeadlessMatch, move: str, attacker: int = 0) -> None:
    """Put ``attacker`` at ``move``'s start placement relative to the other wrestler."""
    q_att, q_def = start_configurations(m.logic.skeleton, m.logic.moves[move])
    m.place(q_att, q_def) if attacker == 0 else m.place(q_def, q_att)
    m.tick()


def launch(m: HeadlessMatch, move: str, seat: int = 0) -> None:
    at_start_of(m, move, seat)
    assert move in m.state.offered[seat], m.state.offered
    m.tick((seat, Pick(move)))
    assert m.state.phase is Phase.ATTACK and m.state.attack.attacker == seat


def snapshot_of(m: HeadlessMatch, seat) -> dict:
    return next(o.payload for o in reversed(m.sent) if o.kind == "snapshot" and o.to == seat)


def bot_intents(m: HeadlessMatch, brains: dict, protocol: Protocol) -> list:
    """Feed each seat's latest snapshot to its bot brain; its messages go through the real decoder."""
    intents = []
    for seat, brain in brains.items():
        snap = snapshot_of(m, seat)
        for type_, fields in brain.on_snapshot(snap, poses(snap, 20, 42)):
            spec, intent = protocol.decode(msgpack.packb({"type": type_, **fields}))
            assert spec.intent
            intents.append((seat, intent))
    return intents


# ---------------------------------------------------------------- seats and tokens
def test_a_seat_token_is_192_random_bits_and_only_its_hash_is_kept(match):
    a, b = match.join(), match.join()
    assert (a.seat, b.seat) == (0, 1)
    assert len(a.token) == len(b.token) == 32 and a.token != b.token
    assert len(bytes(a.token, "ascii")) * 6 >= 128
    assert a.token not in repr(match.state) and a.welcome["token"] == a.token


def test_resume_gives_the_seat_of_the_token_and_nothing_else(match):
    match.join()
    b = match.join()
    match.drop(1)
    assert match.reconnect(b.token).seat == 1
    with pytest.raises(JoinError) as err:
        match.reconnect("x" * 32)
    assert err.value.code is ErrorCode.BAD_TOKEN


@pytest.mark.parametrize("setup, request_, code", [
    (1, {"seat": 0}, ErrorCode.SEAT_TAKEN),
    (2, {}, ErrorCode.MATCH_FULL),
])
def test_joins_that_cannot_be_granted_are_refused_with_a_reason(match, setup, request_, code):
    for _ in range(setup):
        match.join()
    with pytest.raises(JoinError) as err:
        match.join(**request_)
    assert err.value.code is code


def test_spectators_are_limited_and_get_no_token(logic):
    m = HeadlessMatch(MatchLogic(Settings(max_spectators=1), logic.skeleton, logic.moves, logic.offers))
    watcher = m.join(role="spectator")
    assert watcher.seat is None and watcher.token is None and watcher.welcome["role"] == "spectator"
    with pytest.raises(JoinError) as err:
        m.join(role="spectator")
    assert err.value.code is ErrorCode.MATCH_FULL


def test_welcome_carries_what_the_client_renders(match):
    w = match.join().welcome
    assert w["protocol"] == 1 and w["tick_hz"] == FAST.tick_hz and w["snapshot_hz"] == FAST.snapshot_hz
    assert len(w["skeleton"]["segments"]) == 20 and w["fsm"] is True
    names = {m["name"] for m in w["moves"]}
    assert {"rear_choke", "front_headlock", "arm_drag"} <= names
    assert next(m for m in w["moves"] if m["name"] == "arm_drag")["counter"] is True
    assert w["limits"]["max_message_bytes"] == 4096 and w["rules"]["seat_hold_s"] == 30


# ---------------------------------------------------------------- phases
def test_both_ready_start_a_countdown_with_frozen_wrestlers_then_the_round(match):
    match.join(), match.join()
    match.tick((0, Ready()))
    assert match.state.phase is Phase.WAITING
    match.tick((1, Ready()))
    assert match.state.phase is Phase.COUNTDOWN and match.state.round == 1
    q = match.state.duel.q(0)
    match.tick((0, Walk(1.0, 0.0, 0.0)))
    match.run(5)
    assert np.array_equal(match.state.duel.q(0), q)
    ticks = 7 + match.run(200, until=lambda s: s.phase is Phase.FREE)  # from the tick both were ready
    assert ticks * FAST.dt == pytest.approx(FAST.countdown_s, abs=1.5 * FAST.dt)
    assert [e["kind"] for e in match.events()][-3:] == ["match_started", "countdown", "round_started"]


def test_walking_moves_the_wrestler_in_its_own_frame(logic):
    m = started(logic)
    x0 = m.state.duel.q(0)[0]
    m.tick((0, Walk(0.5, 0.0, 0.0)))
    m.run(30)
    assert m.state.duel.q(0)[0] - x0 == pytest.approx(0.25, abs=0.08)  # facing +x, 0.5 m/s for 0.5 s


def test_walking_stops_at_the_arena_edge(logic):
    m = HeadlessMatch(MatchLogic(Settings(countdown_s=0.0, arena_half_extent_m=1.0), logic.skeleton, logic.moves,
                                 logic.offers))
    m.start()
    m.tick((1, Walk(-1.0, 0.0, 0.0)))  # seat 1 faces −x at x = 0.8: walking back goes toward +x
    m.run(60)
    assert m.state.duel.q(1)[0] <= 1.0 + 0.02


def test_a_drag_pulls_the_point_toward_the_target(logic):
    m = started(logic)
    hand = m.logic.skeleton.segment_index["hand_r"]
    start = m.state.duel.body(0).segments[hand, 1].copy()
    target = tuple(start + np.array([0.0, -0.2, 0.4]))
    m.tick((0, DragStart(0, hand, 1.0, target)))
    m.run(60)
    end = m.state.duel.body(0).segments[hand, 1]
    assert np.linalg.norm(end - np.array(target)) < 0.5 * np.linalg.norm(np.array(target) - start)
    assert [0, 0, hand] in snapshot_of(m, 0)["drags"]


def test_intents_the_game_cannot_apply_are_refused_to_their_sender_only(logic):
    m = started(logic)
    m.tick((0, DragMove(1, (0.0, 0.0, 1.0))), (1, Pick("rear_choke")), (1, Ready()), (0, IkMode(True)))
    assert {e["code"] for e in m.errors(0)} == {"unknown_drag", "not_attacker"}
    assert {e["code"] for e in m.errors(1)} == {"not_available", "wrong_phase"}
    assert not ErrorCode(m.errors(1)[0]["code"]).violation


# ---------------------------------------------------------------- the FSM in play
def test_close_enough_the_fsm_offers_moves_and_the_first_pick_attacks(logic):
    m = started(logic)
    assert m.state.offered == ((), ())
    at_start_of(m, "rear_choke")
    assert m.state.phase is Phase.ENGAGED
    assert "rear_choke" in m.state.offered[0] and m.state.offered[1] == ()  # behind: only seat 0 can attack
    m.run(2)  # the next snapshot shows the offers
    assert snapshot_of(m, 0)["moves"] == list(m.state.offered[0])
    assert snapshot_of(m, 1)["moves"] == [] and snapshot_of(m, "spectators")["moves"] == []
    m.tick((1, Pick("rear_choke")), (0, Pick("rear_choke")))
    assert m.state.attack.attacker == 0 and m.state.attack.move == "rear_choke"
    assert [e["code"] for e in m.errors(1)] == ["not_available"]
    started_event = m.events("move_started")[-1]
    assert (started_event["seat"], started_event["move"], started_event["counter"]) == (0, "rear_choke", False)
    assert m.state.duel.tracked is not None  # the Duel tracks the FSM's next targets


def test_against_an_idle_defender_the_attacker_locks_and_scores(logic):
    m = started(logic)
    launch(m, "rear_choke")
    m.run(1200, until=lambda s: s.phase is not Phase.ATTACK)
    assert [e["kind"] for e in m.events()][-2:] == ["lock", "round_over"]
    assert m.state.score == [1, 0] and m.state.phase is Phase.ROUND_OVER
    assert m.events("round_over")[-1]["reason"] == "lock"
    progress = [o.payload["progress"] for o in m.sent if o.kind == "snapshot" and o.to == 0 and
                o.payload["progress"] is not None]
    assert progress[-1] >= FAST.lock_progress and progress[0] < 0.5


def test_a_defender_who_ducks_out_escapes_and_the_attack_ends(logic):
    m = started(logic)
    launch(m, "front_headlock")  # the kneeling escape bot ducks its head out of the headlock
    escaper = make_brain("escaper", 1, logic.welcome(m.state, 1, None, m.now), react_progress=0.0, level="hard")
    protocol = Protocol(FAST, 20, tuple(logic.moves))
    m.run(900, until=lambda s: s.phase is not Phase.ATTACK, each=lambda s: bot_intents(m, {1: escaper}, protocol))
    escape = m.events("escape")
    assert escape and escape[-1]["seat"] == 1 and m.state.phase is Phase.FREE
    assert m.state.escapes == [0, 1] and m.state.score == [0, 0]
    m.run(3)
    assert m.state.offered == ((), ())  # cooling down: no new attack right away


@pytest.mark.parametrize("escape_progress", [0.12, 0.05])
def test_the_escape_point_follows_the_escape_progress_setting(logic, escape_progress):
    # The attack clock alone judges: nothing in the Duel ends the attack at a threshold of its own. What
    # it judges is the hold's progress and each tangle's formation: an attack under way is escaped once
    # either falls back below the setting (a tangle: once it was made to engaged_progress).
    settings = Settings(**{**FAST.as_dict(), "escape_progress": escape_progress, "attack_stall_s": 60.0})
    m = started(MatchLogic(settings, logic.skeleton, logic.moves, logic.offers))
    launch(m, ESCAPED_MOVE)
    attack = m.state.attack
    escaper = make_brain("escaper", 1, logic.welcome(m.state, 1, None, m.now), react_progress=0.3, level="hard")
    protocol = Protocol(settings, 20, tuple(logic.moves))
    held = []  # tick by tick: the least of the progress and of the tangles made so far, as the clock judged

    def escaped(s) -> bool:
        clock = attack.clock
        made = [f for f, peak in zip(clock.formation, clock.tangle_peaks, strict=True)
                if peak >= settings.engaged_progress]
        held.append(min([clock.progress, *made]) if clock.peak >= settings.engaged_progress or made else None)
        return s.phase is not Phase.ATTACK

    m.run(900, until=escaped, each=lambda s: bot_intents(m, {1: escaper}, protocol))
    assert m.events("escape")[-1]["reason"] == "untangled" and m.state.escapes == [0, 1]
    under_way = [h for h in held if h is not None]
    assert under_way[-1] < escape_progress <= min(under_way[:-1])


def test_the_attacker_may_switch_move_mid_way(logic):
    m = started(logic)
    launch(m, "front_headlock")
    m.run(120, until=lambda s: "front_bear_hug" in s.offered[0])
    assert "front_bear_hug" in m.state.offered[0]
    m.tick((0, Pick("front_bear_hug")))
    switched = m.events("move_switched")[-1]
    assert (switched["previous"], switched["move"]) == ("front_headlock", "front_bear_hug")
    assert m.state.attack.move == "front_bear_hug" and m.state.attack.attacker == 0


def test_a_defender_holding_a_counter_can_take_over_the_attack(logic):
    m = started(logic)
    launch(m, "front_headlock")
    m.run(120, until=lambda s: "arm_drag" in s.offered[1])
    assert "arm_drag" in m.state.offered[1]
    m.tick((1, Pick("arm_drag")))
    event = m.events("move_started")[-1]
    assert (event["seat"], event["move"], event["counter"]) == (1, "arm_drag", True)
    assert m.state.attack.attacker == 1 and m.state.duel.attacker == 1


def test_ik_mode_is_the_attackers_during_its_attack(logic):
    m = started(logic)
    launch(m, "rear_choke")
    m.tick((1, IkMode(True)), (0, IkMode(True)))
    assert [e["code"] for e in m.errors(1)] == ["not_attacker"]
    event = m.events("ik_mode")[-1]
    assert (event["seat"], event["on"]) == (0, True)
    assert m.state.attack.ik and m.state.duel.wrestlers[0].ik_mode
    m.run(2)
    assert snapshot_of(m, 0)["ik"] is True
    m.tick((0, IkMode(False)))
    assert not m.state.duel.wrestlers[0].ik_mode


# ---------------------------------------------------------------- drops, resumes, forfeits
def test_a_dropped_player_pauses_the_round_and_resumes_where_it_was(logic):
    m = started(logic)
    launch(m, "rear_choke")
    m.run(20)
    frozen = (m.state.clock, m.state.duel.q(0).copy(), m.state.attack.clock.progress, m.state.tick)
    m.drop(1)
    assert m.events("player_away")[-1]["seat"] == 1 and m.state.paused
    m.run(60)
    m.wait(10.0)
    m.run(5)
    assert m.state.clock == frozen[0] and np.array_equal(m.state.duel.q(0), frozen[1])
    assert m.state.attack.clock.progress == frozen[2] and m.state.tick == frozen[3] + 65
    snap = snapshot_of(m, 0)
    assert snap["paused"] and 0 < snap["players"][1]["forfeit_in"] <= FAST.seat_hold_s - 10


def test_both_ready_while_one_was_away_starts_the_match_on_its_return(match):
    # A page whose link drops for a moment in the waiting room (the heartbeat notices within 1.5 s):
    # the other's Ready comes meanwhile; the match starts once it is back, nobody presses Ready again.
    a, _ = match.join(), match.join()
    match.tick((0, Ready()))
    match.drop(0)
    match.tick((1, Ready()))
    assert match.state.phase is Phase.WAITING  # not without seat 0
    match.reconnect(a.token)
    match.tick()
    assert match.state.phase is Phase.COUNTDOWN and match.events("match_started")


def test_resume_within_the_hold_continues_the_attack(logic):
    m = HeadlessMatch(logic)
    _, b = m.start()
    launch(m, "rear_choke")
    m.run(20)
    clock, progress = m.state.clock, m.state.attack.clock.progress
    m.drop(1)
    m.wait(FAST.seat_hold_s - 1)
    m.run(3)
    assert m.reconnect(b.token).seat == 1 and not m.state.paused
    assert m.events("player_back")[-1]["seat"] == 1
    assert m.state.attack.clock.progress == progress
    m.run(5)
    assert m.state.clock == pytest.approx(clock + 5 * FAST.dt)
    m.run(1200, until=lambda s: s.phase is not Phase.ATTACK)
    assert m.events("lock")


def test_after_the_hold_the_seat_is_forfeited_and_the_other_player_wins(logic):
    m = HeadlessMatch(logic)
    _, b = m.start()
    m.drop(1)
    m.wait(FAST.seat_hold_s)
    m.tick()
    assert [e["kind"] for e in m.events()][-2:] == ["seat_forfeited", "match_over"]
    assert m.state.result == MatchResult(0, MatchEnd.FORFEIT, (0, 0))
    with pytest.raises(JoinError) as err:
        m.reconnect(b.token)
    assert err.value.code is ErrorCode.BAD_TOKEN


def test_leaving_mid_match_forfeits_at_once(logic):
    m = started(logic)
    m.leave(0)
    assert m.state.result.winner == 1 and m.state.result.reason == "forfeit"
    assert not m.state.seats[0].taken


def test_a_seat_dropped_while_waiting_is_freed_after_the_hold(match):
    match.join(), match.join()
    match.drop(0)
    assert not match.state.paused
    match.wait(FAST.seat_hold_s)
    match.tick()
    assert not match.state.seats[0].taken and match.join().seat == 0


# ---------------------------------------------------------------- rounds, match, rematch
def test_rounds_time_out_as_draws_and_the_match_ends_after_max_rounds_then_rematch(logic):
    quick = MatchLogic(Settings(countdown_s=0.1, intermission_s=0.1, round_s=1.0, max_rounds=2), logic.skeleton,
                       logic.moves, logic.offers)
    m = HeadlessMatch(quick)
    m.start()
    m.run(600, until=lambda s: s.phase is Phase.OVER)
    rounds = m.events("round_over")
    assert [(r["round"], r["winner"], r["reason"]) for r in rounds] == [(1, None, "timeout"), (2, None, "timeout")]
    assert m.state.result == MatchResult(None, MatchEnd.ROUNDS, (0, 0))
    m.tick((0, Rematch()))
    assert m.state.phase is Phase.OVER
    m.tick((1, Rematch()))
    assert m.state.phase is Phase.COUNTDOWN and m.state.round == 1 and m.state.result is None


def test_two_locks_win_the_match(logic):
    m = started(logic)
    for expected_round in (1, 2):
        m.run(200, until=lambda s: s.phase is Phase.FREE)
        assert m.state.round == expected_round
        launch(m, "rear_choke")
        m.run(1200, until=lambda s: s.phase is not Phase.ATTACK)
    assert m.state.phase is Phase.OVER and m.state.result == MatchResult(0, MatchEnd.POINTS, (2, 0))


# ---------------------------------------------------------------- snapshots
def test_snapshots_come_at_the_snapshot_rate_and_differ_only_in_moves(logic):
    m = started(logic)
    at_start_of(m, "rear_choke")
    before = len(m.sent)
    m.run(60)
    snaps = [o for o in m.sent[before:] if o.kind == "snapshot"]
    assert len(snaps) == 3 * 30  # seat 0, seat 1, spectators; 30 per second
    seat0, seat1, spectators = snaps[-3:]
    assert (seat0.to, seat1.to, spectators.to) == (0, 1, "spectators")
    assert seat0.payload["moves"] and seat1.payload["moves"] == [] and spectators.payload["moves"] == []
    strip = lambda p: {k: v for k, v in p.items() if k != "moves"}  # noqa: E731
    assert strip(seat0.payload) == strip(seat1.payload) == strip(spectators.payload)
    segments = np.frombuffer(seat0.payload["segments"], "<f4").reshape(2, 20, 2, 3)
    q = np.frombuffer(seat0.payload["q"], "<f4").reshape(2, 42)
    np.testing.assert_allclose(segments[1], m.state.duel.body(1).segments, atol=1e-5)
    np.testing.assert_allclose(q[0], m.state.duel.q(0), atol=1e-5)


def test_without_an_fsm_rounds_run_but_nothing_can_be_picked(logic):
    m = HeadlessMatch(MatchLogic(FAST, logic.skeleton, logic.moves, None))
    m.start()
    at_start_of(m, "rear_choke")
    m.tick((0, Pick("rear_choke")))
    assert m.state.phase is Phase.FREE and m.errors(0)[-1]["code"] == "fsm_unavailable"
    assert m.join(role="spectator").welcome["fsm"] is False


def test_recover_puts_the_wrestlers_back_at_their_start(logic):
    m = started(logic)
    launch(m, "rear_choke")
    m.logic.recover(m.state)
    assert m.state.attack is None and m.state.phase is Phase.FREE
    assert m.state.duel.q(1)[0] == pytest.approx(FAST.start_distance_m / 2)
    assert m.state.duel.q(1)[3] == pytest.approx(math.pi)
