#!/usr/bin/env python3
"""Retake the README's screenshots (docs/screenshots/): the lobby, and a hold in progress against the
attacker bot, seen by the defending player, at a desktop size (1280×800); the lobby and a match at a
phone size (390×844, touch). Uses the browser-test harness (live server on a free
loopback port, Debian's Chromium); run after `make client`:

    .venv/bin/python scripts/take-screenshots.py
"""

from __future__ import annotations

import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "tests"))

from playwright.sync_api import sync_playwright  # noqa: E402

from browser.harness import CHROMIUM, CHROMIUM_ARGS, SERVER_SETTINGS, start_server, stop_server, wait_until  # noqa: E402

OUT = REPO / "docs" / "screenshots"
SIZE = {"width": 1280, "height": 800}
PHONE = {"width": 390, "height": 844}


def main() -> int:
    OUT.mkdir(parents=True, exist_ok=True)
    server = start_server(SERVER_SETTINGS)
    try:
        with sync_playwright() as playwright:
            browser = playwright.chromium.launch(executable_path=str(CHROMIUM), headless=True, args=CHROMIUM_ARGS)
            page = browser.new_page(viewport=SIZE)
            page.goto(server.base_url)
            page.fill("#player-name", "Ana")
            page.wait_for_timeout(1500)  # the open-matches list
            page.screenshot(path=str(OUT / "lobby.png"))
            match = server.create_match(**{"bot": "attacker", "bot_seat": 1})
            page.goto(server.base_url + match["links"]["seat0"])
            page.click("#hud-ready")

            def hold_under_way():
                return page.evaluate("() => { const s = window.topowrestle.match.latest;"
                                     " return s && s.phase === 'attack' && s.progress > 0.45; }")

            wait_until(hold_under_way, 90, what="the bot's hold to get under way")
            page.wait_for_timeout(2500)  # let the attack banner fade
            page.screenshot(path=str(OUT / "hold.png"))
            phone = browser.new_context(viewport=PHONE, has_touch=True, is_mobile=True).new_page()
            phone.goto(server.base_url)
            phone.wait_for_timeout(1500)
            phone.screenshot(path=str(OUT / "lobby-phone.png"))
            easy = server.create_match(**{"bot": "sparring", "bot_seat": 1, "bot_level": "easy"})
            phone.goto(server.base_url + easy["links"]["seat0"])
            wait_until(lambda: phone.evaluate("() => Boolean(window.topowrestle.match?.latest)"), 30,
                       what="the match on the phone")
            phone.tap("#hud-ready")
            wait_until(lambda: phone.evaluate("() => window.topowrestle.match.latest.phase !== 'waiting'"), 30,
                       what="the round on the phone")
            phone.wait_for_timeout(4000)
            phone.screenshot(path=str(OUT / "match-phone.png"))
            browser.close()
    finally:
        stop_server(server)
    print(f"wrote {', '.join(str(OUT / n) for n in ('lobby.png', 'hold.png', 'lobby-phone.png', 'match-phone.png'))}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
