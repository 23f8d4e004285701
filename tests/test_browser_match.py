"""The web client in real headless Chromium against a live server (issue 6's acceptance): two tabs
share one match; one drags a segment and the server's pose follows the pointer, the other picks an
offered attack and both HUDs show the roles and the paper's colours.

Screenshots land in test-artifacts/browser/.
"""

from __future__ import annotations

import pytest

from browser.harness import (
    HAND_R,
    Spectator,
    assert_not_blank,
    assert_pulled_toward_target,
    browser,  # noqa: F401 — fixtures are found by name in this module
    grab,
    joined,
    live_server,  # noqa: F401
    new_tab,
    pick_an_offered_move,
    point_on,
    press,
    screenshot,
    segment_index,
    sent,
    wait_until,
)

pytestmark = [pytest.mark.browser, pytest.mark.slow]


@pytest.fixture(scope="module")
def two_players(browser, live_server):  # noqa: F811
    """Tab A creates a match in the lobby and enters it; tab B opens the share link."""
    contexts: list = []
    a, b = new_tab(browser, contexts), new_tab(browser, contexts)
    a.page.goto(live_server.base_url)
    a.page.click("#create-match")
    a.page.wait_for_selector("#share:not([hidden])")
    link = a.page.input_value("#share-link")
    a.page.click("#enter-match")
    b.page.goto(link)
    joined(a)
    joined(b)
    match_id = a.match("m.link.matchId")
    with Spectator(live_server.ws_url, match_id) as spectator:
        yield a, b, spectator
    for context in contexts:
        context.close()


def test_both_tabs_join_one_match_in_different_seats(two_players):
    a, b, _ = two_players
    assert a.match("m.link.matchId") == b.match("m.link.matchId")
    assert (a.match("m.seat"), b.match("m.seat")) == (0, 1)
    wait_until(lambda: b.text("#hud-name-0") != "—" and a.text("#hud-name-1") != "—", 10, what="both names")
    assert a.text("#hud-name-0") == "You" and b.text("#hud-name-1") == "You"


def test_dragging_a_segment_pulls_the_servers_pose_toward_the_pointer(two_players):
    a, _, spectator = two_players
    hand = segment_index(a, HAND_R)
    before = point_on(spectator.latest()[1], 0, hand, 0.5)
    x, y = grab(a, 0, hand)
    for step in range(1, 11):  # up and toward the camera's right: ~0.7 m at this zoom
        a.page.mouse.move(x + 6 * step, y - 11 * step)
        a.page.wait_for_timeout(40)
    starts = sent(a, "drag_start")
    assert starts and starts[-1]["segment"] == hand and 0.0 <= starts[-1]["fraction"] <= 1.0
    assert sent(a, "drag_move"), "moving the pointer streams drag_move targets"
    assert a.match("m.wrestlers[0].highlights.size") >= 1, "the dragged segment is highlighted"
    assert_pulled_toward_target(spectator, a, 0, hand, 0.5, before)
    a.page.mouse.up()
    wait_until(lambda: sent(a, "drag_end"), 20, what="drag_end on release")


def test_picking_an_offered_attack_makes_that_player_the_attacker_on_both_huds(two_players):
    a, b, _ = two_players
    for tab in (a, b):
        if tab.page.locator("#hud-ready").is_visible():
            press(tab, "#hud-ready")
    wait_until(lambda: b.match("m.latest.phase") in ("free", "engaged"), 30, what="the round to start")
    move = pick_an_offered_move(b)
    wait_until(lambda: a.text("#hud-role") == "Defender", 15, what="A's HUD to say Defender")
    shots = [screenshot(a, "two-players-defender"), screenshot(b, "two-players-attacker")]
    assert sent(b, "pick")[-1]["move"] == move
    title = b.match(f"m.catalogue.get({move!r}).display_name")
    assert title in b.text("#hud-phase") and title in a.text("#hud-phase")
    assert b.page.locator("#hud-attack").is_visible() and a.page.locator("#hud-attack").is_visible()
    assert title in a.text("#hud-attack-name")
    # The paper's colours follow the roles: attacker yellow, defender purple.
    colors = a.match("m.welcomeMessage.skeleton.colors")
    painted = a.match("[m.wrestlers[0].baseColor.getHexString(), m.wrestlers[1].baseColor.getHexString()]")
    assert painted == [colors["defender"].lstrip("#"), colors["attacker"].lstrip("#")]
    for shot in shots:
        assert_not_blank(shot)
    assert not a.errors and not b.errors, a.errors + b.errors


