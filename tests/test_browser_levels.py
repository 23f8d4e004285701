"""A new player against the easy bot in real Chromium (issue 15's acceptance): with human timing — at
least 300 ms between an offer showing and its key being pressed, walking and turning with the keys — it
wins a round. The rate over many runs is measured by running this test repeatedly (see docs/bots.md)."""

from __future__ import annotations

import math
import random
import time

import pytest

from browser.harness import (
    browser,  # noqa: F401 — fixtures are found by name in this module
    joined,
    open_page,  # noqa: F401
    press,
    ready_until_started,
    start_server,
    stop_server,
    wait_until,
)

pytestmark = [pytest.mark.browser, pytest.mark.slow]

#: Ordinary rules (a 3 s lock), three rounds always played, short pauses.
RULES = {"countdown_s": "1.0", "intermission_s": "1.0", "round_s": "60", "points_to_win": "3", "max_rounds": "3"}
HUMAN_REACTION_S = (0.35, 0.6)  # seeing the icon → pressing its key


def step_toward_the_opponent(tab) -> None:
    """What a person does with W/S and Q/E for a moment: turn to face the opponent while walking up to
    it, back off when too close."""
    x, y, h, ox, oy = tab.match("[m.latest.q[m.seat][0], m.latest.q[m.seat][1], m.latest.q[m.seat][3], "
                                "m.latest.q[1 - m.seat][0], m.latest.q[1 - m.seat][1]]")
    bearing = math.remainder(math.atan2(oy - y, ox - x) - h, math.tau)
    distance = math.hypot(ox - x, oy - y)
    keys = (["q" if bearing > 0 else "e"] if abs(bearing) > 0.2 else []) + (
        ["s"] if distance < 0.45 else ["w"] if abs(bearing) < 0.8 and distance > 0.6 else [])
    for key in keys:
        tab.page.keyboard.down(key)
    tab.page.wait_for_timeout(200)
    for key in keys:
        tab.page.keyboard.up(key)


def play_as_a_new_player(tab, seconds: float, rng: random.Random) -> tuple[list[int], list[float]]:
    """Play until seat 0 scores (a rematch after a lost match, once): walk up, pick an offer a human
    reaction after it shows, do nothing when attacked. → (score, reaction times in s)."""
    icons = tab.page.locator("#hud-moves .move-icon")
    reactions: list[float] = []
    deadline = time.monotonic() + seconds
    score = [0, 0]
    rematched = False
    while time.monotonic() < deadline:
        phase, score = tab.match("[m.latest.phase, m.latest.score]")
        if score[0] >= 1:
            break
        if phase == "over":  # lost the first match 0–3: a new player asks for a rematch, once
            if rematched:
                break
            rematched = True
            press(tab, "#hud-rematch")
            wait_until(lambda: tab.match("m.latest.phase") != "over", 30, what="the rematch")
            continue
        if phase not in ("free", "engaged"):
            tab.page.wait_for_timeout(200)
            continue
        if icons.count() == 0:
            step_toward_the_opponent(tab)
            continue
        seen = time.monotonic()  # the icon is on screen: read it, reach for the key
        tab.page.wait_for_timeout(1000 * rng.uniform(*HUMAN_REACTION_S))
        if icons.count():
            reactions.append(time.monotonic() - seen)
            tab.page.keyboard.press("1")
        tab.page.wait_for_timeout(600)
    return score, reactions


def test_a_new_player_with_human_timing_wins_a_round_against_the_easy_bot(open_page):  # noqa: F811
    server = start_server(RULES)
    try:
        match = server.create_match(bot="sparring", bot_seat=1, bot_level="easy")
        assert match["bot"]["level"] == "easy"
        tab = open_page()
        tab.page.goto(server.base_url + match["links"]["seat0"])
        joined(tab)
        ready_until_started(tab)
        score, reactions = play_as_a_new_player(tab, 420, random.Random())
        assert reactions and min(reactions) >= 0.3, (reactions, tab.match("[m.latest.phase, m.latest.round]"))
        assert score[0] >= 1, f"the new player won no round (score {score}, picks after {reactions} s)"
        assert not tab.errors, tab.errors
    finally:
        stop_server(server)
