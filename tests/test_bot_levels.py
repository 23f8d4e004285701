"""Bot levels in whole matches (headless, real QPs and FSM): a new player with human timing beats the
easy bot to holds and wins rounds; a passive player still loses to the hard one; the escaping bot gets
out of the holds from behind."""

from functools import partial

import pytest

from topowrestle.bots.brains import make_brain
from topowrestle.bots.trial import _brain_intents, _play, escape_trial, trial
from topowrestle.match import Settings, build_logic
from topowrestle.match.headless import HeadlessMatch
from topowrestle.match.intents import Ready
from topowrestle.net.protocol import Protocol

pytestmark = [pytest.mark.unit, pytest.mark.slow]


@pytest.fixture(scope="module")
def logic():
    logic = build_logic(Settings(countdown_s=1.0, intermission_s=1.0, round_s=60.0))
    assert logic.offers is not None, "these tests need the built FSM (shared/fsm.json)"
    return logic


def test_a_new_player_with_human_timing_wins_rounds_against_the_easy_bot(logic):
    result = trial(logic, "easy", seed=0)
    assert result.won >= 1, result.rounds
    assert result.reactions and min(result.reactions) >= 0.3  # its picks are human, never instant


def test_a_passive_player_loses_to_the_hard_bot(logic):
    result = trial(logic, "hard", seed=0, passive=True)
    assert result.won == 0 and result.rounds.count(1) == logic.settings.points_to_win, result.rounds


@pytest.mark.parametrize("move, level", [("rear_choke", "normal"), ("rear_choke", "hard"), ("rear_bear_hug", "hard"),
                                         ("front_headlock", "normal")])
def test_the_escaping_bot_gets_out_of_the_holds_round_the_neck_and_from_behind(logic, move, level):
    # An attacker bot walks in and picks the move; the escaper reacts with its level's human timing and
    # dives forward out of the choke (kneeling straight down instead, it was wrapped again: locked in
    # 10 of 10 tries at both levels, scripts/escape-trials.py), sits back out of the front headlock
    # (kneeling forward drove the head further under the arm: locked in 10 of 10 at both levels), and
    # slips down out of the rear bear hug with an arm raised (kneeling, its arms caught on the hug's:
    # locked in 10 of 10 at both levels once the attacker walked in to its placement).
    outcomes = []
    for seed in range(3):
        outcomes.append(escape_trial(logic, move, level, seed))
        if outcomes[-1].startswith("escaped"):
            break
    assert outcomes[-1].startswith("escaped"), outcomes


def test_walked_in_the_attacker_bot_makes_the_rear_headlock_against_an_idle_defender(logic):
    # The bot picks the move as soon as it is offered (~0.6 m and 1 rad off its placement) and the attack
    # walks it in. Released at the first tick within APPROACH_NEAR, its root stood 9.5 cm off with its
    # feet trailing 5 cm behind the pelvis, and the hold stalled at 0.28 (10 of 10 tries); walked on to
    # the placement with the feet back under it, it is made and locks, as from the placement headless.
    m = HeadlessMatch(logic)
    attacker = make_brain("attacker", 0, m.join(name="attacker").welcome, prefer="rear_headlock", seed=0)
    idle = make_brain("idle", 1, m.join(name="idle").welcome, seed=0)
    protocol = Protocol(logic.settings, logic.skeleton.n_segments, tuple(logic.moves))
    m.tick((0, Ready()), (1, Ready()))
    drivers = {b.seat: partial(_brain_intents, b, protocol, n_seg=logic.skeleton.n_segments) for b in (attacker, idle)}
    events = _play(m, protocol, drivers, [attacker, idle], int(25 * logic.settings.tick_hz),
                   lambda seen: any(e["kind"] in ("escape", "lock") for e in seen))
    ended = [(e["kind"], e.get("move")) for e in events if e["kind"] in ("escape", "lock")]
    assert ended == [("lock", "rear_headlock")], ended
