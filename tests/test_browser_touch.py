"""Touch play and the HUD's layout in real Chromium (issue 15).

On a phone (390 × 844, touch, mobile) the thumb stick turns and walks the wrestler — seen in the
snapshots — and a tap on a move icon picks it; the icons are tap-sized and the hints name no keys. At
the phone and the desktop (1280 × 800) sizes no two HUD panels overlap (the "Attack!" banner leaves
the score alone) and, on the desktop, the attack panel stays off the wrestlers' legs."""

from __future__ import annotations

import math
import time

import pytest

from browser.harness import (
    browser,  # noqa: F401 — fixtures are found by name in this module
    fresh_server,  # noqa: F401
    open_page,  # noqa: F401
    round_one_against_an_idle_bot,
    screenshot,
    segment_index,
    wait_until,
)

pytestmark = [pytest.mark.browser, pytest.mark.slow]

PHONE = {"viewport": {"width": 390, "height": 844}, "has_touch": True, "is_mobile": True}
DESKTOP = {"viewport": {"width": 1280, "height": 800}}
#: Every HUD element that can show at once (the connection notice is a full-screen modal: not one).
PANELS = ["#hud-role-panel", ".scoreboard", ".net", "#hud-attack", "#hud-moves", ".hud-actions", "#hud-hint",
          "#stick", "#banner", "#toast"]
#: Apple's and Google's smallest comfortable tap target, CSS pixels.
TAP_PX = 44


def boxes(tab) -> dict[str, tuple[float, float, float, float]]:
    """The visible HUD panels' bounding boxes (left, top, right, bottom; CSS pixels)."""
    return dict(tab.page.evaluate("""(selectors) => selectors.flatMap((s) => {
        const e = document.querySelector(s);
        if (!e || e.closest('[hidden]')) return [];
        const r = e.getBoundingClientRect();
        return r.width >= 1 && r.height >= 1 ? [[s, [r.left, r.top, r.right, r.bottom]]] : [];
      })""", PANELS))


def assert_no_overlap(tab, size: dict) -> dict:
    shown = boxes(tab)
    for name, (left, top, right, bottom) in shown.items():
        assert left >= -0.5 and top >= -0.5 and right <= size["width"] + 0.5 and bottom <= size["height"] + 0.5, \
            f"{name} leaves the screen: {shown[name]}"
    names = sorted(shown)
    for i, a in enumerate(names):
        for b in names[i + 1:]:
            (l1, t1, r1, b1), (l2, t2, r2, b2) = shown[a], shown[b]
            overlap = min(r1, r2) - max(l1, l2), min(b1, b2) - max(t1, t2)
            assert min(overlap) <= 0.5, f"{a} {shown[a]} overlaps {b} {shown[b]}"
    return shown


def me(tab) -> tuple[float, float, float]:
    """Your wrestler's root x, y (m) and heading (rad) in the newest snapshot."""
    return tuple(tab.match("m.latest.q[0].slice(0, 4)")[i] for i in (0, 1, 3))


def hold_stick(tab, cdp, steer, until, timeout: float = 8.0) -> None:
    """A thumb on the stick, as a person plays: down at its centre, then kept where ``steer()`` says
    ((dx, dy) in stick radii, y down; asked again every look at the wrestler) until ``until()``; lifted."""
    x0, y0, radius = tab.page.evaluate("""() => { const r = document.getElementById('stick').getBoundingClientRect();
        return [r.left + r.width / 2, r.top + r.height / 2, r.width / 2]; }""")
    cdp.send("Input.dispatchTouchEvent", {"type": "touchStart", "touchPoints": [{"x": x0, "y": y0}]})

    looks = [0]

    def look() -> bool:
        if until():
            return True
        if looks[0] > 3 and tab.match("m.connection.welcomed && m.stick.pointer === null"):
            # The stick let go (a starved page's link dropped and came back): touch it again, as a person would.
            cdp.send("Input.dispatchTouchEvent", {"type": "touchEnd", "touchPoints": []})
            cdp.send("Input.dispatchTouchEvent", {"type": "touchStart", "touchPoints": [{"x": x0, "y": y0}]})
        dx, dy = steer()
        looks[0] += 1  # a thumb is never quite still: a move of half a pixel each look (none is a no-op)
        x, y = x0 + dx * radius + 0.5 * (looks[0] % 2), y0 + dy * radius
        cdp.send("Input.dispatchTouchEvent", {"type": "touchMove", "touchPoints": [{"x": x, "y": y}]})
        return False

    try:
        wait_until(look, timeout, interval=0.05, what=lambda: f"the stick's effect ({me(tab)}, sent {walks(tab)[-4:]})")
    finally:
        cdp.send("Input.dispatchTouchEvent", {"type": "touchEnd", "touchPoints": []})
    wait_until(lambda: walks(tab) and walks(tab)[-1] == (0.0, 0.0, 0.0), 5,
               what=lambda: f"the stop to be sent ({walks(tab)[-3:]})")
    tab.page.wait_for_timeout(500)  # the stop reaches the server and snapshots come back


def to_the_marker(tab) -> tuple[float, float]:
    """The stick (turn, walk) that takes your wrestler to the floor marker's spot and heading; toward
    the bot while no marker shows."""
    x, y, heading = me(tab)
    spot = tab.match("m.placement && [m.placement.x, m.placement.y, m.placement.yaw]")
    if not spot:
        return max(-0.8, min(0.8, -1.5 * bearing(tab))), -1.0
    gap = math.hypot(spot[0] - x, spot[1] - y)
    off = math.remainder((math.atan2(spot[1] - y, spot[0] - x) if gap > 0.08 else spot[2]) - heading, math.tau)
    turn = max(-0.8, min(0.8, -1.5 * off))
    walk = -min(1.0, 0.3 + 2.0 * gap) if gap > 0.08 and abs(off) < 0.6 else 0.0
    return turn, walk


def within(seconds: float, condition):
    """``condition``, or true anyway once ``seconds`` have passed (a thumb that gives up, not a failure)."""
    end = time.monotonic() + seconds
    return lambda: condition() or time.monotonic() > end


def distance(tab) -> float:
    """Between the two roots (m), in the newest snapshot."""
    return tab.match("Math.hypot(m.latest.q[0][0] - m.latest.q[1][0], m.latest.q[0][1] - m.latest.q[1][1])")


def bearing(tab) -> float:
    """Where the bot stands seen from your wrestler: the angle (rad) off its heading, + to the left."""
    x, y, heading = me(tab)
    bx, by = tab.match("m.latest.q[1].slice(0, 2)")
    return math.remainder(math.atan2(by - y, bx - x) - heading, math.tau)


def offered(tab) -> bool:
    return tab.page.locator("#hud-moves .move-icon").count() > 0


def walks(tab) -> list[tuple[float, float, float]]:
    """The walk intents the page sent so far (Playwright hands over the frames it saw during a call)."""
    tab.page.wait_for_timeout(10)
    return [(s["forward"], s["left"], s["turn"]) for s in tab.sent if s.get("type") == "walk"]


def test_a_phone_walks_and_turns_with_the_stick_and_taps_a_move_to_pick_it(fresh_server, open_page):  # noqa: F811
    tab = round_one_against_an_idle_bot(fresh_server, open_page, **PHONE)
    assert tab.page.evaluate("innerWidth") == 390, "the page is laid out for the phone's width"
    assert tab.page.locator("#stick").is_visible(), "a touch screen gets the stick"
    hint = tab.text("#hud-hint")
    assert "stick" in hint and "tap" in hint, hint
    assert not any(key in hint for key in ("W A S D", "Q E", "1–9")), f"keys named on a phone: {hint!r}"
    cdp = tab.page.context.new_cdp_session(tab.page)

    x, y, heading = me(tab)
    hold_stick(tab, cdp, lambda: (1.0, 0.0), lambda: me(tab)[2] < heading - 0.3, 15)  # right: turns clockwise
    right = me(tab)[2]
    assert right < heading - 0.25, f"heading {heading:.2f} → {right:.2f} rad"
    tab.page.wait_for_timeout(600)
    assert abs(me(tab)[2] - right) < 0.1, "the turn stays made once the thumb is off"
    hold_stick(tab, cdp, lambda: (-1.0, 0.0), lambda: me(tab)[2] > right + 0.2, 15)  # left: turns back
    assert any(t < 0 for _, _, t in walks(tab)) and any(t > 0 for _, _, t in walks(tab))

    # Up walks; the thumb leans toward the bot as a person steers, and
    # lets go once a hold is offered — or tries again, on a loaded machine the stop may come late.
    # As a person does: walk to the floor marker of the nearest hold (turn toward it, walk, turn to
    # the arrow's heading) until the hold is offered; the thumb lets go once it is.
    for _ in range(6):
        if offered(tab):
            break
        hold_stick(tab, cdp, lambda: to_the_marker(tab), within(12, lambda: offered(tab)), 15)
    x1, y1, _ = me(tab)
    assert math.hypot(x1 - x, y1 - y) > 0.3, f"the stick walked the wrestler only {math.hypot(x1 - x, y1 - y):.2f} m"
    assert any(f > 0 for f, _, _ in walks(tab)), walks(tab)
    wait_until(lambda: offered(tab), 5, what=lambda: f"an offer ({me(tab)}, {distance(tab):.2f} m apart)")
    icon = tab.page.evaluate("""() => { const e = document.querySelector('#hud-moves .move-icon');
        const r = e.getBoundingClientRect(); return [r.left, r.top, r.width, r.height, e.dataset.move,
        getComputedStyle(e.querySelector('kbd') || e).display]; }""")
    left, top, width, height, move, kbd = icon
    assert width >= TAP_PX and height >= TAP_PX, f"icon of {width:.0f} × {height:.0f} px"
    assert kbd == "none", "no key number on a phone"
    assert_no_overlap(tab, PHONE["viewport"])
    tab.page.touchscreen.tap(left + width / 2, top + height / 2)
    wait_until(lambda: tab.match("m.latest.phase === 'attack' && m.latest.attacker === 0 && m.latest.move"), 10,
               what=lambda: f"the tapped move to start ({tab.match('[m.latest.phase, m.latest.move]')})")
    assert tab.match("m.latest.move") == move
    wait_until(lambda: tab.page.locator("#banner").is_visible() and "Attack" in tab.text("#banner"), 5,
               what="the Attack! banner")
    tab.page.wait_for_timeout(300)  # its pop-in animation is over
    shown = assert_no_overlap(tab, PHONE["viewport"])
    assert {"#banner", ".scoreboard", "#hud-attack", "#stick"} <= set(shown), sorted(shown)
    screenshot(tab, "touch-phone-attack")
    assert not tab.errors, tab.errors


def test_the_desktop_hud_keeps_off_the_legs_and_no_panels_overlap(fresh_server, open_page):  # noqa: F811
    tab = round_one_against_an_idle_bot(fresh_server, open_page, **DESKTOP)
    assert not tab.page.locator("#stick").is_visible(), "no stick with a mouse"
    assert "W A S D" in tab.text("#hud-hint")
    def walking_in() -> bool:
        if not tab.match("m.keyboard.held.size"):  # (keys are let go when a starved page's link drops)
            tab.page.keyboard.up("w")
            tab.page.keyboard.down("w")
        return offered(tab)

    wait_until(walking_in, 30, interval=0.2, what=lambda: f"an offer ({tab.match('[m.latest.phase, m.latest.moves]')})")
    tab.page.keyboard.up("w")
    assert_no_overlap(tab, DESKTOP["viewport"])
    tab.page.keyboard.press("1")
    wait_until(lambda: tab.match("m.latest.phase === 'attack' && m.latest.attacker === 0"), 10, what="the attack")
    wait_until(lambda: tab.page.locator("#hud-attack").is_visible() and tab.page.locator("#banner").is_visible(), 5,
               what="the attack panel and the banner")
    tab.page.wait_for_timeout(300)
    shown = assert_no_overlap(tab, DESKTOP["viewport"])
    left, top, right, bottom = shown["#hud-attack"]
    legs = [segment_index(tab, name) for name in ("thigh_l", "shin_l", "foot_l", "thigh_r", "shin_r", "foot_r")]
    for seat in (0, 1):
        for segment in legs:
            for fraction in (0.0, 0.5, 1.0):
                p = tab.match(f"m.segmentOnScreen({seat}, {segment}, {fraction})")
                inside = left <= p["x"] <= right and top <= p["y"] <= bottom
                assert not inside, f"the attack panel covers wrestler {seat}'s leg at {p}"
    screenshot(tab, "touch-desktop-attack")
    assert not tab.errors, tab.errors
