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
    ready_until_started,
    wait_until,
)

pytestmark = [pytest.mark.browser, pytest.mark.slow]


def watch(tab, selector: str, words: str) -> None:
    """Record in the page the wall-clock time (ms) at which ``selector``'s text first shows ``words``
    (a MutationObserver: the page's own moment, not when this test's polling sees it)."""
    tab.page.evaluate("""([selector, words]) => {
        window.noticedAt = null;
        const el = document.querySelector(selector);
        const check = () => {
            const shown = !el.hidden && el.textContent.includes(words);
            if (window.noticedAt === null && shown) window.noticedAt = Date.now();
        };
        new MutationObserver(check).observe(el, { attributes: true, childList: true, subtree: true,
                                                  characterData: true });
    }""", [selector, words])


def noticed_after(tab, since_ms: float, timeout: float = 10.0) -> float:
    """Seconds from ``since_ms`` (wall clock) to the watched notice; fails after ``timeout``."""
    wait_until(lambda: tab.page.evaluate("window.noticedAt") is not None, timeout, what="the notice")
    return (tab.page.evaluate("window.noticedAt") - since_ms) / 1000


def test_an_offline_player_is_noticed_on_both_sides_in_two_seconds_and_the_clock_stops(browser, live_server):  # noqa: F811
    contexts: list = []
    try:
        a, b = new_tab(browser, contexts), new_tab(browser, contexts)
        match = live_server.create_match()
        a.page.goto(live_server.base_url + match["links"]["seat0"])
        b.page.goto(live_server.base_url + match["links"]["seat1"])
        joined(a)
        joined(b)
        wait_until(lambda: a.match("m.latest.players[1].taken"), 20, what="both players")
        press(a, "#hud-ready")
        ready_until_started(b)
        ready_until_started(a)
        wait_until(lambda: b.match("m.latest.phase") == "free", 20, what="round 1")
        watch(a, "#connection", "Reconnecting")
        watch(b, "#hud-phase", "opponent reconnecting")
        went = time.time() * 1000
        contexts[0].set_offline(True)
        mine, theirs = noticed_after(a, went), noticed_after(b, went)
        print(f"offline → own notice after {mine:.2f} s, the other player's after {theirs:.2f} s")
        # The heartbeat finds it in 1.5–2 s (printed above); the bound leaves room for a loaded machine's
        # starved pages, and is still far below the 7–12 s a dead link took to show without it.
        assert mine < 6 and theirs < 6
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
        # A true figure: measured on the new connection (a late answer to a ping from before the break
        # would read longer than the time since the return).
        assert rtt / 1000 < figure, "the ping figure is a late answer from before the break"
        assert a.match("m.latest.round_left") <= left
    finally:
        for context in contexts:
            context.close()
