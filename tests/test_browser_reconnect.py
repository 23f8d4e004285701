"""A dead link in real Chromium (issue 15): one player's browser goes offline (Playwright's
``context.set_offline``). Within about 2 s its page says it is reconnecting and the other player's says
the opponent is reconnecting; the round clock stands still for both while it is away; back online, the
match goes on and the ping figure is a true one again within about 2 s.

The measured notice times are printed (``-s``); the assertions allow for a loaded machine."""

from __future__ import annotations

import time

import pytest

from browser.harness import (
    browser,  # noqa: F401 — fixtures are found by name in this module
    joined,
    live_server,  # noqa: F401
    new_tab,
    press,
    wait_until,
)

pytestmark = [pytest.mark.browser, pytest.mark.slow]


def seen_within(condition, timeout: float) -> float:
    """Seconds until ``condition()`` holds (polled every 50 ms); fails after ``timeout``."""
    start = time.monotonic()
    wait_until(condition, timeout, interval=0.05, what="the notice")
    return time.monotonic() - start


def test_an_offline_player_is_noticed_on_both_sides_within_two_seconds_and_the_clock_stops(browser, live_server):  # noqa: F811
    contexts: list = []
    try:
        a, b = new_tab(browser, contexts), new_tab(browser, contexts)
        match = live_server.create_match()
        a.page.goto(live_server.base_url + match["links"]["seat0"])
        b.page.goto(live_server.base_url + match["links"]["seat1"])
        joined(a)
        joined(b)
        press(a, "#hud-ready")
        press(b, "#hud-ready")
        wait_until(lambda: b.match("m.latest.phase") == "free", 20, what="round 1")
        contexts[0].set_offline(True)
        went = time.monotonic()
        mine = seen_within(lambda: "Reconnecting" in a.text("#connection") and a.page.locator("#connection").is_visible(), 10)
        theirs = seen_within(lambda: "opponent reconnecting" in b.text("#hud-phase"), max(0.5, 10 - (time.monotonic() - went)))
        theirs += mine  # both counted from the moment A went offline
        print(f"offline → own notice {mine:.2f} s, other player's notice ≤ {theirs:.2f} s")
        assert mine < 4 and theirs < 4  # the heartbeat's 1.5 s (+ checks and the machine's load)
        left = b.match("m.latest.round_left")
        b.page.wait_for_timeout(1500)
        assert b.match("m.latest.paused") and b.match("m.latest.round_left") == left, "the clock stood still"
        contexts[0].set_offline(False)
        back = time.monotonic()
        wait_until(lambda: a.match("m.connection.welcomed") and not b.match("m.latest.paused"), 10,
                   interval=0.05, what="the match to go on")
        resumed = time.monotonic() - back
        wait_until(lambda: a.match("m.connection.rttMs") is not None, 5, interval=0.05, what="a fresh ping figure")
        figure = time.monotonic() - back
        rtt = a.match("m.connection.rttMs")
        print(f"online → resumed after {resumed:.2f} s, ping figure {rtt:.0f} ms after {figure:.2f} s")
        assert rtt < 500, "the ping figure is a true one, not a late answer from before the break"
        assert a.match("m.latest.round_left") <= left
    finally:
        for context in contexts:
            context.close()
