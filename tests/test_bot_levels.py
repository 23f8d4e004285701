"""Bot levels in whole matches (headless, real QPs and FSM): a new player with human timing beats the
easy bot to holds and wins rounds; a passive player still loses to the hard one; the escaping bot gets
out of the holds from behind."""

import pytest

from topowrestle.bots.trial import escape_trial, trial
from topowrestle.match import Settings, build_logic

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


@pytest.mark.parametrize("move, level", [("rear_choke", "normal"), ("rear_choke", "hard"), ("rear_bear_hug", "hard")])
def test_the_escaping_bot_dives_out_of_the_holds_from_behind(logic, move, level):
    # An attacker bot walks behind and picks the move; the escaper reacts with its level's human timing
    # and dives forward out of the choke (kneeling straight down instead, it was wrapped again: locked in
    # 10 of 10 tries at both levels, scripts/escape-trials.py), kneels out of the bear hug.
    outcomes = []
    for seed in range(3):
        outcomes.append(escape_trial(logic, move, level, seed))
        if outcomes[-1].startswith("escaped"):
            break
    assert outcomes[-1].startswith("escaped"), outcomes
