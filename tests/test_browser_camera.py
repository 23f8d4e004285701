"""The camera in real Chromium (issue 15): it follows your wrestler walking backwards (and sideways),
resets with C and with its HUD button, never looks straight down nor from under the mat, and every
head has a nose that shows which way the wrestler looks."""

from __future__ import annotations

import math

import pytest

from browser.harness import (
    VIEWPORT,
    browser,  # noqa: F401 — fixtures are found by name in this module
    fresh_server,  # noqa: F401
    open_page,  # noqa: F401
    press,
    round_one_against_an_idle_bot,
    wait_until,
)

pytestmark = [pytest.mark.browser, pytest.mark.slow]


def on_screen(tab) -> tuple[float, float]:
    """Your wrestler's pelvis on screen, as a share of the viewport (0..1, 0..1)."""
    x, y = tab.match("(() => { const p = m.segmentOnScreen(m.seat, 0, 0); return [p.x, p.y]; })()")
    return x / VIEWPORT["width"], y / VIEWPORT["height"]


def polar(tab) -> float:
    return tab.match("m.stage.polarAngle()")


def orbit(tab, dy: float) -> None:
    """Drag empty sky (the top left of the view) vertically by ``dy`` pixels: an orbit, no limb."""
    mouse = tab.page.mouse
    mouse.move(60, 120)
    mouse.down()
    for k in range(1, 11):
        mouse.move(60, 120 + dy * k / 10)
        tab.page.wait_for_timeout(30)
    mouse.up()
    tab.page.wait_for_timeout(300)


def test_the_camera_follows_resets_clamps_and_heads_have_noses(fresh_server, open_page):  # noqa: F811
    tab = round_one_against_an_idle_bot(fresh_server, open_page)
    start = polar(tab)
    for key in ("s", "a"):  # backwards for 3 s, then sideways for 2 s: the wrestler stays in view
        tab.page.keyboard.down(key)
        for _ in range(10 if key == "s" else 7):
            tab.page.wait_for_timeout(300)
            x, y = on_screen(tab)
            assert 0.05 < x < 0.95 and 0.05 < y < 0.95, f"walking ({key}) left the wrestler at {x:.2f}, {y:.2f}"
        tab.page.keyboard.up(key)
    moved = tab.match("Math.hypot(m.latest.q[0][0] + 0.8, m.latest.q[0][1])")
    assert moved > 0.5, "the wrestler did walk away from its start"

    orbit(tab, 900)  # as far down as a drag goes: the camera stops short of straight down...
    assert polar(tab) >= tab.match("m.stage.controls.minPolarAngle") - 1e-3
    orbit(tab, -900)  # ...and of looking from under the mat
    assert polar(tab) <= tab.match("m.stage.controls.maxPolarAngle") + 1e-3
    assert abs(polar(tab) - start) > 0.1
    tab.page.keyboard.press("c")
    wait_until(lambda: abs(polar(tab) - start) < 0.05, 5,
               what=lambda: f"the camera back at its starting view ({polar(tab):.3f} vs {start:.3f})")
    orbit(tab, 300)
    press(tab, "#hud-camera")
    wait_until(lambda: abs(polar(tab) - start) < 0.05, 5, what="the reset button to work")

    heading, nose, head = tab.match("""[m.latest.q[0][3], m.noses[0].position.toArray(), (() => {
        const [a, b] = m.wrestlers[0].segment(m.noseIndex.head);
        return [(a[0] + b[0]) / 2, (a[1] + b[1]) / 2]; })()]""")
    ahead = (nose[0] - head[0]) * math.cos(heading) + (nose[1] - head[1]) * math.sin(heading)
    assert ahead > 0.05, "the nose is in front of the head, the way the wrestler faces"
    assert not tab.errors, tab.errors
