#!/usr/bin/env python3
"""Retake the README's screenshots (docs/screenshots/): the lobby, and a hold in progress against the
attacker bot, seen by the defending player. Uses the browser-test harness (live server on a free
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
            browser.close()
    finally:
        stop_server(server)
    print(f"wrote {OUT / 'lobby.png'} and {OUT / 'hold.png'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
