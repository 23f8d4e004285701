"""The web client in real headless Chromium against a live server (issue 6's acceptance): one tab
plays a server-hosted bot from the lobby, touch drags work, and links that cannot work, a full match
and a lost connection are explained to the player.

Screenshots land in test-artifacts/browser/.
"""

from __future__ import annotations

import math

import pytest

from browser.harness import (
    HAND_R,
    Spectator,
    assert_not_blank,
    assert_pulled_toward_target,
    browser,  # noqa: F401 — fixtures are found by name in this module
    fresh_server,  # noqa: F401
    joined,
    open_page,  # noqa: F401
    pick_an_offered_move,
    point_on,
    press,
    screenshot,
    segment_index,
    sent,
    wait_until,
)

pytestmark = [pytest.mark.browser, pytest.mark.slow]


def test_play_against_a_bot_from_the_lobby(fresh_server, open_page):  # noqa: F811
    tab = open_page()
    tab.page.goto(fresh_server.base_url)
    assert_not_blank(screenshot(tab, "lobby"))
    tab.page.click("#play-bot")
    joined(tab)
    assert tab.match("m.seat") == 0
    wait_until(lambda: "bot" in tab.text("#hud-name-1"), 15, what="the bot's name on the scoreboard")
    press(tab, "#hud-ready")
    wait_until(lambda: tab.match("m.latest.round") == 1, 20, what="round 1")
    opponent = tab.match("[m.latest.poses[1][0], m.latest.poses[1][1]]")

    def bot_moved_or_attacked():
        now = tab.match("[m.latest.poses[1][0], m.latest.poses[1][1], m.latest.phase]")
        return now[2] == "attack" or math.dist(now[:2], opponent) > 0.15

    wait_until(bot_moved_or_attacked, 40, what="the bot to come at us")
    assert tab.text("#hud-round").startswith("Round 1")
    assert_not_blank(screenshot(tab, "against-a-bot"))
    assert not tab.errors, tab.errors


def test_touch_drags_move_the_wrestler(fresh_server, open_page):  # noqa: F811
    match = fresh_server.create_match(**{"bot": "idle", "bot_seat": 1})
    tab = open_page(has_touch=True)
    tab.page.goto(fresh_server.base_url + match["links"]["seat0"])
    joined(tab)
    hand = segment_index(tab, HAND_R)
    with Spectator(fresh_server.ws_url, match["id"]) as spectator:
        before = point_on(spectator.latest()[1], 0, hand, 0.5)
        cdp = tab.page.context.new_cdp_session(tab.page)
        spot = tab.match(f"m.segmentOnScreen(0, {hand}, 0.5)")
        touch = lambda kind, x, y: cdp.send("Input.dispatchTouchEvent", {  # noqa: E731
            "type": kind, "touchPoints": [] if kind == "touchEnd" else [{"x": x, "y": y, "id": 1}]})
        touch("touchStart", spot["x"], spot["y"])
        for step in range(1, 11):
            touch("touchMove", spot["x"] + 5 * step, spot["y"] - 10 * step)
            tab.page.wait_for_timeout(40)
        assert sent(tab, "drag_start"), "a finger on the wrestler starts a drag"
        assert_pulled_toward_target(spectator, tab, 0, hand, 0.5, before)
        touch("touchEnd", 0, 0)
        wait_until(lambda: sent(tab, "drag_end"), 20, what="drag_end when the finger lifts")
    assert not tab.errors, tab.errors


# ----------------------------------------------------------------------------------- telling the player what went wrong
def test_number_keys_pick_the_offered_moves(fresh_server, open_page):  # noqa: F811
    match = fresh_server.create_match(**{"bot": "idle", "bot_seat": 1})
    tab = open_page()
    tab.page.goto(fresh_server.base_url + match["links"]["seat0"])
    joined(tab)
    press(tab, "#hud-ready")
    wait_until(lambda: tab.match("m.latest.phase") in ("free", "engaged"), 30, what="the round to start")
    move = pick_an_offered_move(tab, by_key=True)
    assert sent(tab, "pick")[-1]["move"] == move
    assert not tab.errors, tab.errors


def test_a_link_to_a_match_that_does_not_exist_says_so_in_the_lobby(fresh_server, open_page):  # noqa: F811
    tab = open_page()
    tab.page.goto(fresh_server.base_url + "/?match=NoSuchMatch0&seat=1")
    tab.page.wait_for_selector("#lobby-notice:not([hidden])")
    assert "does not exist" in tab.text("#lobby-notice")
    tab.page.goto(fresh_server.base_url + "/?match=not*a*match")
    tab.page.wait_for_selector("#lobby-notice:not([hidden])")
    assert "broken" in tab.text("#lobby-notice")


def test_a_full_match_says_so_and_offers_to_watch(fresh_server, open_page):  # noqa: F811
    match = fresh_server.create_match(**{"bot": "idle", "bot_seat": 1})
    first = open_page()
    first.page.goto(fresh_server.base_url + match["links"]["seat0"])
    joined(first)
    second = open_page()
    second.page.goto(fresh_server.base_url + f"/?match={match['id']}")
    second.page.wait_for_selector("#lobby-notice:not([hidden])")
    assert "full" in second.text("#lobby-notice")
    second.page.click("#lobby-notice button")
    joined(second)
    assert second.text("#hud-role") == "Spectating"
    assert second.match("m.seat") is None


def test_a_lost_connection_is_shown_and_the_seat_resumed_with_its_token(fresh_server, open_page):  # noqa: F811
    match = fresh_server.create_match(**{"bot": "idle", "bot_seat": 1})
    tab = open_page()
    tab.page.goto(fresh_server.base_url + match["links"]["seat0"])
    joined(tab)
    token = tab.match("m.connection.token")
    # Record what the connection notice says while the link is down (it may be up only briefly).
    tab.page.evaluate("""() => {
        window.noticesSeen = [];
        const el = document.getElementById('connection');
        new MutationObserver(() => { if (!el.hidden) window.noticesSeen.push(el.textContent); })
            .observe(el, { attributes: true, childList: true, subtree: true });
    }""")
    tab.match("m.connection.socket.close()")  # the network drops it, as far as the page knows
    wait_until(lambda: tab.page.evaluate("window.noticesSeen.length"), 10, what="a lost-connection notice")
    assert "Reconnecting" in tab.page.evaluate("window.noticesSeen[0]")
    wait_until(lambda: tab.match("m.connection.welcomed") and tab.page.locator("#connection").is_hidden(), 20,
               what="the resumed connection")
    assert sent(tab, "resume")[-1]["token"] == token
    assert tab.match("m.seat") == 0
    status = fresh_server.get(f"/api/matches/{match['id']}")
    assert status["players"][0]["connected"]


def test_how_to_play_opens_with_h_and_closes_with_escape(fresh_server, open_page):  # noqa: F811
    tab = open_page()
    tab.page.goto(fresh_server.base_url)
    tab.page.keyboard.press("h")
    dialog = tab.page.locator("#help")
    assert dialog.is_visible()
    assert "How to play" in dialog.inner_text() and "1" in dialog.inner_text()
    tab.page.keyboard.press("Escape")
    assert dialog.is_hidden()
