"""Browser-test harness: a live server, Debian's Chromium driven by Playwright, a spectator that
records the server's own poses, frame capture and screenshot checks.

Imported by ``tests/test_browser*.py`` (fixtures defined here are used by importing them). The
browser is the system one (``/usr/bin/chromium``, installed by ``scripts/install-system-packages.sh``);
Playwright never downloads one. Everything talks to 127.0.0.1 only.
"""

from __future__ import annotations

import asyncio
import math
import os
import struct
import threading
import time
import zlib
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path

import msgpack
import pytest

from topowrestle.net.live import LiveServer

REPO = Path(__file__).resolve().parents[2]
CLIENT_DIST = REPO / "client_web" / "dist" / "index.html"
ARTIFACTS = REPO / "test-artifacts" / "browser"
CHROMIUM = Path(os.environ.get("CHROMIUM", "/usr/bin/chromium"))
#: Flags that make headless Chromium work on our machines: no sandbox as root, software WebGL
#: (SwiftShader) without a GPU, and no background traffic to anywhere.
CHROMIUM_ARGS = [
    "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run", "--disable-background-networking",
    "--disable-component-update", "--disable-sync", "--enable-unsafe-swiftshader",
]
VIEWPORT = {"width": 1024, "height": 640}
#: Server settings for the tests: a short countdown; rounds, and the time a hold needs to lock, long
#: enough that an attack is still under way while the test looks at it.
SERVER_SETTINGS = {"countdown_s": "1.0", "round_s": "300", "intermission_s": "1.0", "lock_hold_s": "30",
                   "attack_stall_s": "60"}


def start_server(settings: dict[str, str]) -> LiveServer:
    """``topowrestle serve`` on a free loopback port (``topowrestle.net.live``), up once /healthz answers."""
    try:
        return LiveServer(settings).__enter__()
    except RuntimeError as exc:
        pytest.fail(str(exc))


def stop_server(server: LiveServer) -> None:
    server.__exit__(None, None, None)


def _served(tmp_path_factory) -> Iterator[LiveServer]:
    if not CLIENT_DIST.is_file():
        pytest.fail("the web client is not built: run `make client` (or `make test`, which builds it)")
    server = start_server(SERVER_SETTINGS)
    yield server
    stop_server(server)


@pytest.fixture(scope="module")
def live_server(tmp_path_factory) -> Iterator[LiveServer]:
    """One server for a module's tests that share a match."""
    yield from _served(tmp_path_factory)


@pytest.fixture()
def fresh_server(tmp_path_factory) -> Iterator[LiveServer]:
    """A server of the test's own: a server-hosted bot keeps its match (and its simulation) alive,
    so tests with bots do not share one and slow each other down."""
    yield from _served(tmp_path_factory)


@pytest.fixture(scope="module")
def browser():
    if not CHROMIUM.is_file():
        pytest.fail(f"{CHROMIUM} is missing: run scripts/install-system-packages.sh (make test does)")
    from playwright.sync_api import sync_playwright

    with sync_playwright() as playwright:
        # Playwright gives every launch a fresh, temporary user-data-dir.
        chromium = playwright.chromium.launch(executable_path=str(CHROMIUM), headless=True, args=CHROMIUM_ARGS)
        yield chromium
        chromium.close()


@dataclass
class Page:
    """A browser tab with what it logged and every frame it sent over the match websocket."""

    page: object
    errors: list[str] = field(default_factory=list)
    sent: list[dict] = field(default_factory=list)

    def match(self, expression: str):
        """Evaluate ``expression`` with ``m`` bound to the page's live match view."""
        return self.page.evaluate(f"() => {{ const m = window.topowrestle.match; return {expression}; }}")

    def text(self, selector: str) -> str:
        return self.page.locator(selector).inner_text()


def new_tab(browser, contexts: list, **context_options) -> Page:
    """A fresh tab in its own browser context (own storage, like another player's browser);
    ``context_options`` go to Playwright's ``new_context`` (e.g. a phone's viewport and touch)."""
    context = browser.new_context(**{"viewport": VIEWPORT, **context_options})
    contexts.append(context)
    tab = Page(context.new_page())
    tab.page.set_default_timeout(30_000)
    tab.page.on("pageerror", lambda error: tab.errors.append(str(error)))
    tab.page.on("console", lambda m: tab.errors.append(m.text) if m.type == "error" else None)
    tab.page.on("websocket", lambda ws: ws.on("framesent", lambda payload: tab.sent.append(_decode(payload))))
    return tab


@pytest.fixture()
def open_page(browser) -> Iterator[Callable[..., Page]]:
    """Factory of fresh tabs for one test; their contexts are closed after it."""
    contexts: list = []
    yield lambda **options: new_tab(browser, contexts, **options)
    for context in contexts:
        context.close()


def _decode(payload) -> dict:
    try:
        return msgpack.unpackb(payload if isinstance(payload, bytes) else payload.encode(), raw=False)
    except Exception:  # a frame we cannot read is recorded as such, not raised inside a Playwright callback
        return {"type": "<undecodable>"}


def wait_until(condition: Callable[[], object], timeout: float = 30.0, interval: float = 0.1,
               what: str | Callable[[], str] = "") -> object:
    """Poll ``condition`` until it is truthy; its value. Fails the test after ``timeout`` seconds,
    saying ``what`` it waited for (a callable is asked only then, for the state at that moment)."""
    deadline = time.monotonic() + timeout
    while True:
        value = condition()
        if value:
            return value
        if time.monotonic() > deadline:
            said = what() if callable(what) else what
            pytest.fail(f"timed out after {timeout:g} s waiting for {said or condition}")
        time.sleep(interval)


class Spectator:
    """A protocol-level spectator (the bots' GameClient) in a thread, keeping the newest snapshots."""

    def __init__(self, ws_url: str, match_id: str) -> None:
        self.ws_url, self.match_id = ws_url, match_id
        self.snapshots: list[tuple[dict, object]] = []  # (snapshot, Poses)
        self.ready = threading.Event()
        self.stopping = False
        self.thread = threading.Thread(target=lambda: asyncio.run(self._run()), daemon=True)

    async def _run(self) -> None:
        from topowrestle.bots.client import GameClient, poses

        client = await GameClient.join(self.ws_url, self.match_id, role="spectator")
        self.ready.set()
        try:
            while not self.stopping:
                try:
                    message = await client.recv(timeout=0.5)
                except TimeoutError:
                    continue
                if message["type"] == "snapshot":
                    self.snapshots.append((message, poses(message, client.n_segments, client.dof)))
                    del self.snapshots[:-300]
        finally:
            await client.ws.close()

    def __enter__(self) -> Spectator:
        self.thread.start()
        if not self.ready.wait(15):
            pytest.fail("the spectator could not join")
        return self

    def __exit__(self, *exc) -> None:
        self.stopping = True
        self.thread.join(timeout=5)

    def latest(self):
        wait_until(lambda: self.snapshots, 10, what="a snapshot")
        return self.snapshots[-1]


# ---------------------------------------------------------------------------------------------- screenshots
def screenshot(page: Page, name: str) -> Path:
    """Save a screenshot of the tab under test-artifacts/browser/ and return its path."""
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    path = ARTIFACTS / f"{name}.png"
    page.page.screenshot(path=str(path))
    return path


def png_pixels(data: bytes) -> tuple[int, int, int, bytes]:
    """(width, height, channels, raw pixel bytes) of an 8-bit, non-interlaced PNG (what Chromium writes)."""
    assert data[:8] == b"\x89PNG\r\n\x1a\n", "not a PNG"
    pos, idat, header = 8, b"", None
    while pos < len(data):
        (length,) = struct.unpack(">I", data[pos:pos + 4])
        kind, body = data[pos + 4:pos + 8], data[pos + 8:pos + 8 + length]
        if kind == b"IHDR":
            header = struct.unpack(">IIBBBBB", body)
        elif kind == b"IDAT":
            idat += body
        pos += 12 + length
    width, height, depth, color, _, _, interlace = header
    assert depth == 8 and interlace == 0 and color in (2, 6), f"unsupported PNG (depth {depth}, colour {color})"
    channels = 3 if color == 2 else 4
    stride = width * channels
    raw = zlib.decompress(idat)
    out = bytearray(height * stride)
    prev = bytearray(stride)
    for y in range(height):
        f = raw[y * (stride + 1)]
        line = bytearray(raw[y * (stride + 1) + 1:(y + 1) * (stride + 1)])
        for x in range(stride):
            a = line[x - channels] if x >= channels else 0
            b = prev[x]
            c = prev[x - channels] if x >= channels else 0
            if f == 1:
                line[x] = (line[x] + a) & 0xFF
            elif f == 2:
                line[x] = (line[x] + b) & 0xFF
            elif f == 3:
                line[x] = (line[x] + (a + b) // 2) & 0xFF
            elif f == 4:
                p = a + b - c
                pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                line[x] = (line[x] + (a if pa <= pb and pa <= pc else b if pb <= pc else c)) & 0xFF
        out[y * stride:(y + 1) * stride] = line
        prev = line
    return width, height, channels, bytes(out)


def luminance_spread(path: Path, step: int = 4) -> tuple[float, int]:
    """(standard deviation of luminance, number of distinct colours) over a grid of pixels."""
    width, height, channels, pixels = png_pixels(path.read_bytes())
    values, colours = [], set()
    for y in range(0, height, step):
        for x in range(0, width, step):
            i = (y * width + x) * channels
            r, g, b = pixels[i], pixels[i + 1], pixels[i + 2]
            values.append(0.299 * r + 0.587 * g + 0.114 * b)
            colours.add((r >> 3, g >> 3, b >> 3))
    mean = sum(values) / len(values)
    return (sum((v - mean) ** 2 for v in values) / len(values)) ** 0.5, len(colours)


def assert_not_blank(path: Path) -> None:
    """A rendered match has a lit mat, two bodies and a HUD: plenty of contrast and colours."""
    spread, colours = luminance_spread(path)
    assert spread > 12 and colours > 60, f"{path.name} looks blank: luminance σ {spread:.1f}, {colours} colours"


# ---------------------------------------------------------------------------------------------- game steps
HAND_R = "hand_r"  # the paper's Fig. 9 drags a hand


def joined(tab) -> None:
    """Wait until the tab's match view has its welcome and a first snapshot."""
    wait_until(lambda: tab.match("Boolean(m && m.connection.welcomed && m.latest)"), 45, what="the match view")


def segment_index(tab, name: str) -> int:
    return tab.match(f"m.welcomeMessage.skeleton.segments.findIndex((s) => s.name === {name!r})")


def point_on(poses, seat: int, segment: int, fraction: float) -> tuple[float, float, float]:
    start, end = poses.segments[seat, segment]
    return tuple(float(s + fraction * (e - s)) for s, e in zip(start, end, strict=True))


def grab(tab, seat: int, segment: int, fraction: float = 0.5) -> tuple[float, float]:
    """Press the mouse on a segment of the tab's own wrestler; retried while the camera settles."""
    mouse = tab.page.mouse
    for _ in range(10):
        spot = tab.match(f"m.segmentOnScreen({seat}, {segment}, {fraction})")
        mouse.move(spot["x"], spot["y"])
        mouse.down()
        if tab.match("m.drag.segments()") == [segment]:
            return spot["x"], spot["y"]
        mouse.up()
        tab.page.wait_for_timeout(300)
    pytest.fail("could not grab the segment under the pointer")


def sent(tab, kind: str) -> list[dict]:
    """The messages of type ``kind`` the tab has sent. Playwright delivers its events (here: websocket
    frames) only while the test is inside a Playwright call, so it gets a moment to catch up first."""
    tab.page.wait_for_timeout(20)
    return [m for m in tab.sent if m.get("type") == kind]


def assert_pulled_toward_target(spectator: Spectator, tab, seat: int, segment: int, fraction: float,
                                before: tuple[float, float, float]) -> None:
    """The server's own pose (seen by a protocol-level spectator) moves the grabbed point toward the
    last target the page sent."""
    target = sent(tab, "drag_move")[-1]["target"]
    start_gap = math.dist(before, target)
    assert start_gap > 0.15, "the drag should ask for a visible movement"

    def closer():
        now = point_on(spectator.latest()[1], seat, segment, fraction)
        return math.dist(now, target) < 0.6 * start_gap

    wait_until(closer, 20, what=f"the grabbed point to approach {target} (from {start_gap:.2f} m away)")


def press(tab, selector: str) -> None:
    """Click a HUD button with the real mouse at its centre, without Playwright's stability wait
    (which counts animation frames, and frames are slow in software WebGL)."""
    wait_until(lambda: tab.page.locator(selector).is_visible(), 30, what=f"{selector} to show")
    box = tab.page.evaluate(f"""() => {{ const r = document.querySelector({selector!r}).getBoundingClientRect();
        return [r.left + r.width / 2, r.top + r.height / 2]; }}""")
    tab.page.mouse.click(*box)


def ready_until_started(tab, timeout: float = 30) -> None:
    """Press Ready (again while it shows: a press before the other player sat down may be lost) until
    the match has left the waiting phase."""
    def started() -> bool:
        if tab.match("m.latest && m.latest.phase") not in (None, "waiting"):
            return True
        if tab.page.locator("#hud-ready").is_visible():
            press(tab, "#hud-ready")
        return False

    wait_until(started, timeout, interval=1.0, what="the match to start")


def round_one_against_an_idle_bot(server: LiveServer, open_page: Callable[..., Page], **options) -> Page:
    """A new tab (``options`` for its browser context) in seat 0 of a new match against the idle bot,
    Ready pressed, once round 1 is in free play."""
    match = server.create_match(bot="idle", bot_seat=1)
    tab = open_page(**options)
    tab.page.goto(server.base_url + match["links"]["seat0"])
    joined(tab)
    wait_until(lambda: tab.match("m.latest && m.latest.players[1].taken"), 20, what="the bot")
    ready_until_started(tab)
    wait_until(lambda: tab.match("m.latest.round") == 1 and tab.match("m.latest.phase") == "free", 40,
               what=lambda: f"round 1 ({tab.match('m.latest.phase')})")
    return tab


def roots_apart(tab) -> float:
    return tab.match("Math.hypot(m.latest.q[0][0] - m.latest.q[1][0], m.latest.q[0][1] - m.latest.q[1][1])")


def pick_an_offered_move(tab, timeout: float = 60, by_key: bool = False) -> str:
    """Walk toward the opponent until the FSM offers a hold (the paper's Fig. 6 icons), click the
    first icon (or press its number key), and wait for the HUD to say Attacker. Offers come and go as
    the bodies move, so the walk is a series of short steps (back a little when too close) until a
    pick takes."""
    deadline = time.monotonic() + timeout
    icons = tab.page.locator("#hud-moves .move-icon")
    while time.monotonic() < deadline:
        if icons.count() == 0:
            key = "s" if roots_apart(tab) < 0.45 else "w"
            tab.page.keyboard.down(key)
            tab.page.wait_for_timeout(250)
            tab.page.keyboard.up(key)
            tab.page.wait_for_timeout(250)
            continue
        # A real mouse click where the icon is: Playwright's own click waits for animation frames to
        # prove the icon stable, and frames are slow in software WebGL.
        icon = tab.page.evaluate("""() => {
            const b = document.querySelector('#hud-moves .move-icon');
            if (!b) return null;
            const r = b.getBoundingClientRect();
            return {move: b.dataset.move, name: b.querySelector('.move-name').textContent,
                    x: r.left + r.width / 2, y: r.top + r.height / 2};
        }""")
        if icon is None:
            continue  # the offer went away
        assert icon["name"].strip(), "each icon shows the move's name"
        if by_key:
            tab.page.keyboard.press("1")
        else:
            tab.page.mouse.click(icon["x"], icon["y"])
        try:
            wait_until(lambda: tab.text("#hud-role") == "Attacker", 5, what="the HUD to say Attacker")
            return icon["move"]
        except pytest.fail.Exception:
            continue  # lost the race or the offer expired (not_available): try again
    pytest.fail("no offered move could be picked")


