"""The lobby's open list (protocol.md §1): only matches waiting to start with a free seat; a finished
or abandoned match leaves it. One default name per player ("Player 2"), as the web client says it."""

import pytest

from topowrestle.match import Settings, build_logic
from topowrestle.match.headless import HeadlessMatch

pytestmark = pytest.mark.unit


@pytest.fixture(scope="module")
def logic():
    return build_logic(Settings(countdown_s=0.5))


def test_a_waiting_match_with_a_free_seat_is_open(logic):
    m = HeadlessMatch(logic)
    m.join()
    summary = logic.summary(m.state, m.now)
    assert summary["open"] and summary["players"][0]["name"] == "Player 1"


def test_a_finished_match_leaves_the_open_list_even_with_free_seats(logic):
    m = HeadlessMatch(logic)
    m.start()
    m.leave(1)  # the other wins by forfeit; its seat is free again
    assert m.state.result is not None and m.state.result.reason.value == "forfeit"
    assert not all(s.taken for s in m.state.seats), "a seat is free..."
    assert not logic.summary(m.state, m.now)["open"], "...yet nobody is invited into a finished match"
    m.leave(0)  # and once both are gone
    assert not logic.summary(m.state, m.now)["open"]
