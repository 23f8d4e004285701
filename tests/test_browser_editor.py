"""Issue 7's acceptance in real headless Chromium: a new hold is authored with the posture editor's
sliders (the paper's Fig. 4), saved, the FSM rebuilt with its progress shown, and a bot match then
offers the new move and completes it (a lock) — without restarting the server, while a match created
before the rebuild keeps its catalogue. A server restarted on the same user library offers it too.

Issue 14's: a hold posed by dragging both wrestlers with the real mouse, its tangle picked from the
table of every chain pair, saved with its designed posture, and offered in a bot match.

Screenshots land in test-artifacts/browser/.
"""

from __future__ import annotations

import asyncio
import json
import time
from concurrent.futures import ThreadPoolExecutor

import pytest

from browser.harness import (
    assert_not_blank,
    browser,  # noqa: F401 — fixtures are found by name in this module
    joined,
    open_page,  # noqa: F401
    ready_until_started,
    screenshot,
    wait_until,
)
from topowrestle.bots import run_bot
from topowrestle.bots.client import GameClient
from topowrestle.net.live import LiveServer

NAME, TITLE = "one_arm_choke", "One-arm choke"
#: Short rounds so the bot match ends soon after the lock; matches outlive the rebuild unattended.
SETTINGS = {"countdown_s": 0.5, "lock_hold_s": 1.0, "points_to_win": 1, "max_rounds": 1, "empty_match_ttl_s": 600}


def run_async(coroutine):
    """Run a coroutine to its end in a thread of its own (Playwright's sync API owns this thread's loop)."""
    with ThreadPoolExecutor(1) as pool:
        return pool.submit(asyncio.run, coroutine).result()


def editor(tab, expression: str):
    return tab.page.evaluate(f"() => {{ const e = window.topowrestle.editor; return {expression}; }}")


def slide(tab, key: str, presses: int) -> None:
    """Move a slider with the keyboard, as a user would: one arrow key press per step (0.01)."""
    tab.page.focus(f"#ed-{key}")
    for _ in range(abs(presses)):
        tab.page.keyboard.press("ArrowRight" if presses > 0 else "ArrowLeft")


async def bot_match(server: LiveServer, match_id: str, name: str = NAME) -> tuple:
    offered: list[tuple[str, ...]] = []

    def seen(message: dict) -> None:
        if message["type"] == "snapshot" and message["moves"]:
            offered.append(tuple(message["moves"]))

    idle = asyncio.create_task(run_bot(server.ws_url, match_id, seat=1, kind="idle", deadline=time.monotonic() + 120))
    attacker = await run_bot(server.ws_url, match_id, seat=0, kind="attacker", prefer=name, on_message=seen,
                             deadline=time.monotonic() + 120)
    await idle
    return attacker, offered


async def catalogue_of(server: LiveServer, match_id: str) -> list[str]:
    client = await GameClient.join(server.ws_url, match_id, role="spectator")
    try:
        return [m["name"] for m in client.welcome["moves"]]
    finally:
        await client.close()


def test_a_hold_authored_with_the_sliders_is_saved_rebuilt_and_locked_in_a_bot_match(open_page, tmp_path):  # noqa: F811
    with LiveServer({"user_dir": tmp_path, **SETTINGS}) as server:
        before = server.create_match()["id"]  # running before the rebuild: must keep its catalogue
        tab = open_page()
        tab.page.goto(server.base_url)
        tab.page.click("#open-editor")
        wait_until(lambda: editor(tab, "e && e.frames > 0"), 30, what="the first solved frame")
        assert tab.page.input_value("#ed-relation") == "behind"

        # Add a tangle and take it away again; the sliders edit the selected one.
        tab.page.click("#ed-add")
        assert tab.page.locator("#ed-tangles li").count() == 2
        tab.page.locator("#ed-tangles li").nth(1).locator(".ed-remove").click()
        assert tab.page.locator("#ed-tangles li").count() == 1
        slide(tab, "writhe", 38)
        slide(tab, "c1", 5)
        slide(tab, "c2", 5)
        slide(tab, "density", -40)
        assert editor(tab, "e.draft.tangles") == [{"attacker": "right_arm", "defender": "neck_head", "writhe": 0.38,
                                                    "center": [0.05, 0.05], "density": -0.4}]
        labels = [tab.text(f"#ed-{key}-value") for key in ("writhe", "c1", "c2", "density")]
        assert labels == ["0.38", "0.05", "0.05", "-0.40"]

        def solved():
            frame = editor(tab, "e.frame && {seq: e.frame.seq, w: e.frame.tangles[0].current[0], s: e.frame.settled}")
            return frame and frame["seq"] == editor(tab, "e.seq") and abs(frame["w"] - 0.38) < 0.03 and frame["s"]

        wait_until(solved, 90, what=lambda: "the server's attacker QP to reach the targets and settle: "
                                            f"{tab.text('#ed-status')!r} {editor(tab, 'e.frame && e.frame.tangles')}")
        assert "settled" in tab.text("#ed-status")
        assert editor(tab, "[e.frame.matrix.rows, e.frame.matrix.cols]") == [4, 2], "right arm × neck heat map"
        shot = screenshot(tab, "editor-authored-hold")

        # Saving under a built-in name is refused with a clear message; then the real save and rebuild.
        tab.page.fill("#ed-display", TITLE)
        assert tab.page.input_value("#ed-name") == NAME, "the file name follows the display name"
        tab.page.fill("#ed-name", "rear_choke")
        tab.page.click("#ed-save")
        wait_until(lambda: "built-in" in tab.text("#ed-message"), 10, what="the built-in name refusal")
        tab.page.fill("#ed-name", NAME)
        started = time.monotonic()
        tab.page.click("#ed-save")
        wait_until(lambda: tab.page.locator("#ed-rebuild").is_visible(), 10, what="the rebuild progress")
        wait_until(lambda: "now offered in new matches" in tab.text("#ed-message"), 600,
                   what=lambda: f"the rebuild to succeed: {tab.text('#ed-message')!r} {tab.text('#ed-log')[-300:]!r}")
        rebuild_s = time.monotonic() - started
        print(f"save + FSM rebuild + swap: {rebuild_s:.1f} s")
        assert tab.page.evaluate("document.getElementById('ed-progress').style.width") == "100%"
        assert "moves offered in new matches" in tab.text("#ed-log")
        screenshot(tab, "editor-rebuilt")
        assert_not_blank(shot)
        assert not tab.errors, tab.errors

        # The move is offered in new matches — no restart — and a bot match completes it.
        assert NAME in [m["name"] for m in server.get("/api/moves")["moves"]]
        match_id = server.create_match()["id"]
        report, offered = run_async(bot_match(server, match_id))
        assert any(NAME in moves for moves in offered), "the FSM offered the new move"
        # Only the new hold is tried (a first try may stall short of the lock and be tried again).
        started_moves = [e["move"] for e in report.events if e["kind"] == "move_started"]
        assert started_moves and set(started_moves) == {NAME}, started_moves
        assert "lock" in report.kinds(), report.kinds()
        assert report.result == {"winner": 0, "reason": "points", "score": [1, 0]}

        old, new = run_async(catalogue_of(server, before)), run_async(catalogue_of(server, match_id))
        assert NAME not in old and NAME in new, "a running match keeps the catalogue it was created with"

        # "Play it against a bot": a new match whose bot tries the new hold on the player.
        tab.page.locator("#ed-message button").click()  # (scrolled into view in the editor's panel)
        joined(tab)
        ready_until_started(tab)  # (pressed again while it shows, as a person would)
        wait_until(lambda: tab.match("m.latest.phase === 'attack' && m.latest.attacker === 1 && m.latest.move"),
                   60, what=lambda: f"the bot to attack: {tab.match('[m.latest.phase, m.latest.move]')}")
        assert tab.match("m.latest.move") == NAME
        assert not tab.errors, tab.errors

    with LiveServer({"user_dir": tmp_path}) as restarted:  # the user FSM file is loaded at start
        assert NAME in [m["name"] for m in restarted.get("/api/moves")["moves"]]


def test_a_saved_move_is_listed_edited_and_deleted_from_the_editor(open_page, tmp_path):  # noqa: F811
    saved = {"format": 1, "name": "side_crank", "display_name": "Side crank", "description": "mine",
             "start": {"relation": "left", "distance": 0.4},
             "tangles": [{"attacker": "left_arm", "defender": "neck_head", "writhe": -0.3, "center": [0.1, -0.1],
                          "density": 0.2}]}
    (tmp_path / "moves").mkdir()
    (tmp_path / "moves" / "side_crank.json").write_text(json.dumps(saved))
    with LiveServer({"user_dir": tmp_path}) as server:
        tab = open_page()
        tab.page.goto(server.base_url + "/?editor=1")
        row = tab.page.locator("#ed-library li[data-name=side_crank]")
        wait_until(lambda: row.count() == 1, 30, what="the saved move in the list")
        assert "Side crank" in row.inner_text()

        row.get_by_role("button", name="Edit").click()
        assert editor(tab, "e.draft") == {"start": saved["start"], "tangles": saved["tangles"]}
        assert tab.page.input_value("#ed-relation") == "left"
        assert tab.text("#ed-writhe-value") == "-0.30" and tab.text("#ed-c1-value") == "0.10"
        assert tab.page.input_value("#ed-name") == "side_crank" and tab.page.is_checked("#ed-replace")
        wait_until(lambda: editor(tab, "e.frame && e.frame.seq === e.seq"), 30, what="the edited draft solved")

        delete = row.get_by_role("button", name="Delete")
        delete.click()
        assert row.get_by_role("button", name="Really delete?").count() == 1, "a first click only asks"
        assert (tmp_path / "moves" / "side_crank.json").exists()
        row.get_by_role("button", name="Really delete?").click()
        wait_until(lambda: "no longer offered in new matches" in tab.text("#ed-message"), 600,
                   what=lambda: f"the rebuild after the delete: {tab.text('#ed-message')!r}")
        assert not (tmp_path / "moves" / "side_crank.json").exists()
        assert "None yet" in tab.text("#ed-library")
        assert "side_crank" not in [m["name"] for m in server.get("/api/moves")["moves"]]
        assert not tab.errors, tab.errors


def drag_limb(tab, wrestler: int, segment: int, targets: list[tuple[float, float, float]],
              fraction: float = 0.8) -> None:
    """Drag a point of a wrestler's segment (0 attacker, 1 defender) with the real mouse through world
    ``targets``: press on it where it is drawn, move the pointer over where each target is drawn, let
    go. The drag follows the pointer in the plane through the grabbed point facing the camera (as in a
    match): the caller views from where that plane holds the targets (a user orbits the camera so)."""
    mouse = tab.page.mouse
    name = ("attacker", "defender")[wrestler]
    for _ in range(10):
        spot = editor(tab, f"e.screenPoint({wrestler}, {segment}, {fraction})")
        mouse.move(spot["x"], spot["y"])
        mouse.down()
        if editor(tab, "[...e.poseDrags.values()].map((d) => [d.wrestler, d.segment])") == [[name, segment]]:
            break
        mouse.up()  # the other wrestler was nearer under the pointer: try again elsewhere along the segment
        fraction = 0.95 - (0.95 - fraction + 0.15) % 0.9
        tab.page.wait_for_timeout(200)
    else:
        pytest.fail(f"could not grab the {name}'s segment {segment}")
    for x, y, z in targets:
        to = editor(tab, f"e.stage.toClient({{x: {x}, y: {y}, z: {z}}})")
        mouse.move(to["x"], to["y"], steps=12)
        tab.page.wait_for_timeout(600)
    mouse.up()


def pair_writhe(tab, attacker: str, defender: str) -> float:
    return editor(tab, f"(() => {{ const p = e.frame.pairs; return p.coords[p.chains.indexOf({attacker!r})]"
                       f"[p.chains.indexOf({defender!r})][0]; }})()")


def test_a_hold_posed_by_dragging_both_wrestlers_is_saved_and_offered_in_a_bot_match(open_page, tmp_path):  # noqa: F811
    name, title = "posed_choke", "Posed choke"
    with LiveServer({"user_dir": tmp_path, **SETTINGS}) as server:
        tab = open_page()
        tab.page.goto(server.base_url + "/?editor=1")
        wait_until(lambda: editor(tab, "e && e.frames > 0"), 30, what="the first solved frame")
        tab.page.click("#ed-mode-pose")
        wait_until(lambda: editor(tab, "e.frame.mode === 'pose'"), 10, what="pose mode")
        assert tab.page.locator("#ed-pose").is_visible() and not tab.page.locator("#ed-coordinates").is_visible()
        assert tab.page.locator("#ed-pairs td").count() == 36, "every chain pair has its cell"

        # The attacker's right forearm round the front of the defender's neck (the defender stands at the
        # origin facing +x, the attacker behind it), then the defender's right hand pulled up.
        # A drag moves its point in the plane facing the camera, as in a match: from the defender's right
        # side (camera on −y) the attacker's right hand goes up and forward, then from the defender's
        # front (camera on +x) across it; then the defender's right hand is pulled up.
        hand_r = 13
        start = editor(tab, "e.wrestlers[0].segment(13)[1]")
        editor(tab, "e.stage.lookFrom({x: -0.654, y: -0.767}, {x: 0, y: 0})")
        drag_limb(tab, 0, hand_r, [(-0.2, -0.25, 1.1), (-0.05, -0.25, 1.42), (0.08, -0.25, 1.42)])
        editor(tab, "e.stage.lookFrom({x: 0.767, y: -0.654}, {x: 0, y: 0})")
        drag_limb(tab, 0, hand_r, [(0.1, -0.15, 1.42), (0.1, 0.0, 1.42), (0.1, 0.12, 1.42)], fraction=0.5)
        hand = editor(tab, "e.wrestlers[0].segment(13)[1]")
        assert hand[0] > 0.0 > start[0] and hand[2] > start[2] + 0.5, f"the attacker's hand went round in front: {hand}"
        defender_hand = editor(tab, "e.wrestlers[1].segment(13)[1]")
        editor(tab, "e.stage.lookFrom({x: -0.654, y: -0.767}, {x: 0, y: 0})")  # its right hand is nearest there
        drag_limb(tab, 1, hand_r, [(defender_hand[0] + 0.1, defender_hand[1], defender_hand[2] + 0.35)])
        wait_until(lambda: editor(tab, "e.wrestlers[1].segment(13)[1][2]") > defender_hand[2] + 0.15, 10,
                   what="the defender's hand to rise")
        wait_until(lambda: editor(tab, "e.frame.posed && e.frame.stopped"), 20, what="the posed bodies to rest")

        # The table highlights the tangled pairs: pick the one the posed right arm tangles most as the
        # move's tangle and unpick the draft's first (untangled) one.
        chains = editor(tab, "e.frame.pairs.chains")
        row = editor(tab, f"e.frame.pairs.coords[{chains.index('right_arm')}].map((c) => c[0])")
        defender = max((c for c in chains if c != "neck_head"), key=lambda c: abs(row[chains.index(c)]))
        print(f"posed: right arm × {defender} w = {row[chains.index(defender)]:.2f}; tangled: {tab.text('#ed-status')}")
        assert abs(row[chains.index(defender)]) >= 0.1, row
        cell = tab.page.locator(f"#ed-pairs td[data-attacker=right_arm][data-defender={defender}]")
        assert "tangled" in cell.get_attribute("class") and "picked" not in cell.get_attribute("class")
        cell.click()
        assert "picked" in cell.get_attribute("class")
        tab.page.locator("#ed-pairs td[data-attacker=right_arm][data-defender=neck_head]").click()
        assert editor(tab, "e.draft.tangles.map((t) => [t.attacker, t.defender])") == [["right_arm", defender]]
        screenshot(tab, "editor-posed-hold")

        tab.page.fill("#ed-display", title)
        assert tab.page.input_value("#ed-name") == name
        tab.page.click("#ed-save")
        # (A full rebuild takes minutes on a loaded 2-core machine: the holds re-authored from designed
        # postures solve many more states.)
        wait_until(lambda: "now offered in new matches" in tab.text("#ed-message"), 600,
                   what=lambda: f"the rebuild to succeed: {tab.text('#ed-message')!r} {tab.text('#ed-log')[-400:]!r}")
        saved = json.loads((tmp_path / "moves" / f"{name}.json").read_text())
        assert saved["tangles"] == [{"attacker": "right_arm", "defender": defender}]
        assert set(saved["designed_posture"]) == {"attacker", "defender"}
        assert saved["designed_posture"]["defender"]["joints"], "the defender's posed joints are saved too"
        assert not tab.errors, tab.errors

        match_id = server.create_match()["id"]
        report, offered = run_async(bot_match(server, match_id, name))
        assert any(name in moves for moves in offered), "the FSM offered the posed move"
        started_moves = [e["move"] for e in report.events if e["kind"] == "move_started"]
        assert started_moves and set(started_moves) == {name}, started_moves
        print(f"bot match with the posed hold: {report.kinds()}")


pytestmark = [pytest.mark.browser, pytest.mark.slow, pytest.mark.usefixtures("browser")]
