"""The replay viewer in real headless Chromium against a live server (issue 19's acceptance): a
spectator tab sees a bot match end and is offered its replay; the replay opens, the lock marker is
on the timeline, a click on it jumps there and the HUD shows the lock; speed, camera, scrubbing and
the share link work; the lobby lists the match with its thumbnail.

Screenshots land in test-artifacts/browser/.
"""

from __future__ import annotations

import asyncio
import time
from concurrent.futures import ThreadPoolExecutor

import pytest

from browser.harness import assert_not_blank, browser, new_tab, screenshot, wait_until  # noqa: F401
from topowrestle.bots import run_bot
from topowrestle.net.live import LiveServer

pytestmark = [pytest.mark.browser, pytest.mark.slow]

RULES = {"countdown_s": 0.5, "intermission_s": 0.5, "lock_hold_s": 1.5, "points_to_win": 1, "max_rounds": 1,
         "round_s": 60, "attack_stall_s": 4}


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    db = tmp_path_factory.mktemp("replays") / "replays.sqlite"
    with LiveServer({**RULES, "replay_db": db}) as live:
        yield live
        assert live.alive(), live.log()


@pytest.fixture(scope="module")
def watched(browser, server):  # noqa: F811
    """A spectator tab watches two bots play a match to its end; (tab, match id)."""
    contexts: list = []
    tab = new_tab(browser, contexts)
    mid = server.create_match()["id"]
    tab.page.goto(f"{server.base_url}/?match={mid}&spectate=1")
    wait_until(lambda: tab.page.evaluate("() => window.topowrestle.match?.welcomeMessage !== null"), 30,
               what="the spectator's welcome")
    end = time.monotonic() + 150

    async def bots():
        return await asyncio.gather(run_bot(server.ws_url, mid, seat=0, kind="attacker", deadline=end),
                                    run_bot(server.ws_url, mid, seat=1, kind="idle", deadline=end))

    # (Playwright's sync API owns this thread's event loop: the bots get a thread of their own.)
    with ThreadPoolExecutor(1) as pool:
        attacker, _ = pool.submit(lambda: asyncio.run(bots())).result()
    assert attacker.result is not None and attacker.result["reason"] == "points", attacker.kinds()
    yield tab, mid
    for context in contexts:
        context.close()


def replay(tab, expression: str):
    return tab.page.evaluate(f"() => {{ const r = window.topowrestle.replay; return {expression}; }}")


def test_the_end_of_a_match_offers_its_replay_and_the_lock_marker_shows_the_lock(watched, server):
    tab, mid = watched
    tab.page.wait_for_selector("#hud-watch-replay", timeout=30_000)
    tab.page.click("#hud-watch-replay")
    row = server.get(f"/api/replays?match={mid}")["replays"][0]
    wait_until(lambda: f"replay={row['id']}" in tab.page.url, 10, what="the replay's URL")
    wait_until(lambda: replay(tab, "r && r.loaded"), 60, what="the frames loaded")
    assert replay(tab, "r.frames.length") == row["frames"]
    lock = tab.page.locator(".replay-marker.lock")
    assert lock.count() == 1
    marker = next(m for m in server.get(f"/api/replays/{row['id']}")["markers"] if m["kind"] == "lock")
    replay(tab, "r.clock.pause()")
    tab.page.evaluate("() => { document.getElementById('banner').textContent = ''; }")  # (playback's own banners)
    lock.click()
    assert replay(tab, "r.clock.playing") is False
    assert abs(replay(tab, "r.clock.time") - marker["time"]) < 0.05
    wait_until(lambda: "Lock!" in tab.page.text_content("#banner"), 5, what="the lock banner")
    shot = screenshot(tab, "replay-lock")  # (while the banner shows)
    assert tab.page.is_visible("#hud-attack"), "the attack panel of that instant"
    assert int(tab.text("#hud-attack-pct").split()[0]) >= 90
    lock_bar = tab.page.evaluate("() => document.getElementById('hud-lock').style.width")
    assert float(lock_bar.rstrip("%")) >= 90, lock_bar  # held almost lock_hold_s
    assert "attacks" in tab.text("#hud-phase")
    assert_not_blank(shot)
    assert not [e for e in tab.errors if "favicon" not in e], tab.errors


def test_speed_camera_scrub_and_share(watched):
    tab, _ = watched
    tab.page.select_option("#replay-speed", "4")
    assert replay(tab, "r.clock.speed") == 4
    # Play and pause at 1×: at 4× a short match's replay can end (and stop by itself) within the second.
    tab.page.select_option("#replay-speed", "1")
    replay(tab, "r.clock.seek(0)")
    if replay(tab, "r.clock.playing"):
        tab.page.click("#replay-play")
    assert replay(tab, "r.clock.playing") is False
    tab.page.click("#replay-play")
    tab.page.wait_for_timeout(1000)
    played = replay(tab, "r.clock.time")
    tab.page.click("#replay-play")
    assert replay(tab, "r.clock.playing") is False
    assert played > 0, played  # (the clock's speed arithmetic is unit-tested: test/replay-model.test.js)
    before = replay(tab, "r.stage.camera.position.toArray()")
    tab.page.select_option("#replay-view", "1")
    tab.page.wait_for_timeout(300)
    assert replay(tab, "r.stage.camera.position.toArray()") != before
    tab.page.evaluate("() => { const s = document.getElementById('replay-scrub'); s.value = '2.5';"
                      " s.dispatchEvent(new Event('input')); }")
    assert abs(replay(tab, "r.clock.time") - 2.5) < 1e-6
    tab.page.click("#replay-share")
    link = tab.page.get_attribute("#replay-share", "data-link")
    assert link.endswith("&t=2.5") and "?replay=" in link


def test_the_lobby_lists_the_match_with_its_thumbnail(watched, server):
    tab, mid = watched
    row = server.get(f"/api/replays?match={mid}")["replays"][0]
    tab.page.goto(server.base_url)
    item = tab.page.locator(f"#replay-list li[data-replay='{row['id']}']")
    item.wait_for(timeout=30_000)
    assert "attacker bot vs idle bot" in item.inner_text() and "won 1–0" in item.inner_text()
    wait_until(lambda: tab.page.evaluate(
        f"() => document.querySelector(\"#replay-list li[data-replay='{row['id']}'] img\")?.naturalWidth") > 0,
        60, what="the thumbnail")
    item.locator("button").click()
    wait_until(lambda: replay(tab, "r && r.frames.length > 0"), 60, what="the replay from the lobby")
