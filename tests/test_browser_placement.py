"""Where to stand, in real Chromium (issue 15 item 4): in free play near the idle bot the floor shows a
yellow marker with a hold's name, at exactly that hold's start placement relative to the bot's
wrestler (the server's own placement table, ``topowrestle.control.placement``), its label drawn over
the spot; the marker goes once the hold is offered (its icon shows instead) and stays gone during the
attack."""

from __future__ import annotations

import math

import pytest

from browser.harness import (
    browser,  # noqa: F401 — fixtures are found by name in this module
    fresh_server,  # noqa: F401
    open_page,  # noqa: F401
    pick_an_offered_move,
    round_one_against_an_idle_bot,
    screenshot,
    wait_until,
)
from topowrestle.control.placement import attacker_root

pytestmark = [pytest.mark.browser, pytest.mark.slow]

#: What the page shows of the marker: the chosen spot, the drawn ring, the label, the bot's root.
MARKER = """(() => {
    const label = document.querySelector('.placement-label');
    const r = label.getBoundingClientRect();
    const p = m.placement;
    const g = m.placementMarker.group;
    const q = m.latest.q[1];
    return {
        placement: p && {x: p.x, y: p.y, yaw: p.yaw, label: p.label, moves: p.moves.map((mv) => mv.name)},
        drawn: g.visible ? [g.position.x, g.position.y, g.rotation.z] : null,
        label: label.hidden ? null : {text: label.textContent, x: r.left + r.width / 2, y: r.bottom},
        spotOnScreen: p && m.stage.toClient({x: p.x, y: p.y, z: 0.25}),
        bot: [q[0], q[1], q[3]],
        offered: m.latest.moves.length,
        apart: Math.hypot(m.latest.q[0][0] - q[0], m.latest.q[0][1] - q[1]),
    };
})()"""


def marker(tab) -> dict:
    return tab.match(MARKER)


def test_the_floor_marker_shows_where_to_stand_for_a_hold(fresh_server, open_page):  # noqa: F811
    tab = round_one_against_an_idle_bot(fresh_server, open_page)
    # The round starts 1.6 m apart: the front holds' spot (0.4 m in front of the bot) is in reach.
    shown = wait_until(lambda: (lambda s: s if s["label"] and s["drawn"] else None)(marker(tab)), 10,
                       what=lambda: f"the placement marker ({marker(tab)})")
    names = shown["placement"]["moves"]
    first = tab.match(f"m.catalogue.get({names[0]!r})")
    assert not first["counter"], "a counter move never shows: it is never offered in free play"
    assert shown["label"]["text"].startswith(first["display_name"]), shown["label"]
    if len(names) > 1:
        assert shown["label"]["text"].endswith(f"+{len(names) - 1}"), shown["label"]

    # Where the server's placement table puts that move's attacker, relative to the bot's root now.
    x, y, heading = attacker_root(first["relation"], first["distance"], tuple(shown["bot"]))
    dx, dy, yaw = shown["drawn"]
    assert math.hypot(dx - x, dy - y) < 0.01, f"marker at ({dx:.3f}, {dy:.3f}), the placement at ({x:.3f}, {y:.3f})"
    assert abs(math.remainder(yaw - heading, math.tau)) < 0.01, "the arrow points the way the attacker faces"
    # The label sits over the spot on screen (its bottom centre at the spot, 0.25 m up).
    spot = shown["spotOnScreen"]
    assert math.hypot(shown["label"]["x"] - spot["x"], shown["label"]["y"] - spot["y"]) < 6, shown
    screenshot(tab, "placement-marker")

    # Walk in (short steps, back a little when too close, as a player would) until a hold is offered:
    # the marker goes while the icons show; then pick it, and the marker stays gone in the attack.
    for _ in range(60):
        now = marker(tab)  # one read: the offer and the marker of the same snapshot
        if now["offered"]:
            assert now["drawn"] is None and now["label"] is None, f"the marker hides beside an offer ({now})"
            break
        key = "s" if now["apart"] < 0.45 else "w"
        tab.page.keyboard.down(key)
        tab.page.wait_for_timeout(250)
        tab.page.keyboard.up(key)
        tab.page.wait_for_timeout(250)
    else:
        pytest.fail("walking up to the bot offered no hold")
    pick_an_offered_move(tab)
    wait_until(lambda: tab.match("m.latest.phase") == "attack", 10, what="the attack")
    for _ in range(5):
        now = marker(tab)
        assert now["drawn"] is None and now["label"] is None, f"no marker during the attack ({now})"
        tab.page.wait_for_timeout(200)
    assert not tab.errors, tab.errors

