"""The posture editor's websocket (``/ws/editor``) against a real server: the draft is solved live and
streamed, invalid drafts are refused with a reason and the session goes on, sessions and message rates
are capped, and a solving editor leaves a running match's loop on time."""

from __future__ import annotations

import asyncio
import math
import time

import msgpack
import numpy as np
import pytest
from websockets.asyncio.client import connect
from websockets.exceptions import ConnectionClosed

from topowrestle.net.live import LiveServer

pytestmark = pytest.mark.process

DRAFT = {"start": {"relation": "behind", "distance": 0.3},
         "tangles": [{"attacker": "right_arm", "defender": "neck_head", "writhe": 0.38, "center": [0.05, 0.05],
                      "density": -0.4}]}


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    with LiveServer({"user_dir": tmp_path_factory.mktemp("library"), "max_editor_sessions": 2,
                     "editor_rate_per_s": 20}) as live:
        yield live


def editor_url(server: LiveServer) -> str:
    return f"ws://127.0.0.1:{server.port}/ws/editor"


async def receive(ws, kind: str, timeout: float = 15.0) -> dict:
    """The next message of type ``kind`` (others are skipped)."""
    deadline = time.monotonic() + timeout
    while True:
        message = msgpack.unpackb(await asyncio.wait_for(ws.recv(), max(0.01, deadline - time.monotonic())))
        if message["type"] == kind:
            return message


async def send(ws, message: dict) -> None:
    await ws.send(msgpack.packb(message))


async def test_the_draft_is_solved_live_and_streamed_with_its_writhe_matrix(server):
    async with connect(editor_url(server)) as ws:
        welcome = await receive(ws, "editor_welcome")
        assert welcome["chains"]["right_arm"] == 4 and welcome["chains"]["neck_head"] == 2
        assert welcome["ranges"]["distance"] == [0.2, 0.9] and welcome["ranges"]["sigma"] == 0.2
        assert welcome["editor_hz"] == 30.0 and welcome["ws"] == "/ws/editor"
        await send(ws, {"type": "draft", "seq": 7, "move": DRAFT, "selected": 0})
        first = await receive(ws, "editor_frame")
        assert first["seq"] == 7 and first["selected"] == 0 and not first["settled"]
        assert len(first["segments"]) == 2 * 20 * 2 * 3 * 4 and len(first["q"]) == 2 * 42 * 4
        frames, started = [first], time.monotonic()
        while not frames[-1]["stopped"]:
            frames.append(await receive(ws, "editor_frame"))
        seconds = time.monotonic() - started
        last = frames[-1]
        (tangle,) = last["tangles"]
        assert tangle["target"] == [0.38, 0.05, 0.05, -0.4]
        assert tangle["current"][0] == pytest.approx(0.38, abs=0.03), "the attacker QP reached the writhe"
        assert last["progress"] > 0.9 and last["tick"] == welcome["settle_ticks"]
        assert last["settled"] and last["misses"] == [], "every coordinate within tolerance of its target"
        matrix = last["matrix"]
        values = np.frombuffer(bytes(matrix["values"]), "<f4").reshape(matrix["rows"], matrix["cols"])
        target = np.frombuffer(bytes(matrix["target"]), "<f4").reshape(4, 2)
        assert (matrix["rows"], matrix["cols"]) == (4, 2)
        assert float(values.sum()) == pytest.approx(tangle["current"][0], abs=1e-3)
        assert float(target.sum()) == pytest.approx(0.38, abs=1e-5)
        assert np.abs(values).max() <= 0.2 + 1e-3, "σ bound (eq. 7)"
        # Real time: 240 builder ticks at 60 Hz ≈ 4 s of solving at ~30 frames per second.
        rate = (len(frames) - 1) / seconds
        print(f"editor: {len(frames)} frames in {seconds:.2f} s = {rate:.1f} Hz, "
              f"{np.median([f['solve_ms'] for f in frames]):.1f} ms of solve per frame")
        assert 15 < rate < 40
        # Settled: no more frames until the draft changes.
        with pytest.raises(TimeoutError):
            await receive(ws, "editor_frame", timeout=0.6)
        # A change of the selected tangle and a reset solve again from the placement.
        two = {**DRAFT, "tangles": [*DRAFT["tangles"], {**DRAFT["tangles"][0], "attacker": "left_arm",
                                                        "writhe": -0.25, "center": [0.0, 0.0], "density": 0.0}]}
        await send(ws, {"type": "draft", "seq": 8, "move": two, "selected": 1})
        frame = await receive(ws, "editor_frame")
        assert frame["seq"] == 8 and frame["selected"] == 1 and len(frame["tangles"]) == 2
        await send(ws, {"type": "reset"})
        await asyncio.sleep(0.3)
        frame = await receive(ws, "editor_frame")
        assert frame["tick"] < 30, "reset starts the solve over"


@pytest.mark.parametrize("move, says", [
    ({**DRAFT, "tangles": [{**DRAFT["tangles"][0], "writhe": math.nan}]}, "finite"),
    ({**DRAFT, "tangles": [{**DRAFT["tangles"][0], "writhe": math.inf}]}, "finite"),
    ({**DRAFT, "tangles": [{**DRAFT["tangles"][0], "writhe": 1.7}]}, "[-1.6, 1.6]"),
    ({**DRAFT, "tangles": [{**DRAFT["tangles"][0], "defender": "tail"}]}, "defender must be one of"),
    ({**DRAFT, "tangles": [{**DRAFT["tangles"][0], "center": [0.0, 0.7]}]}, "center[1] must lie in"),
    ({**DRAFT, "start": {"relation": "behind", "distance": 1.3}}, "engage distance"),
    ({**DRAFT, "name": "x"}, "unknown field 'name'"),
])
async def test_invalid_drafts_are_refused_with_bad_field_and_the_session_goes_on(server, move, says):
    async with connect(editor_url(server)) as ws:
        await receive(ws, "editor_welcome")
        await send(ws, {"type": "draft", "seq": 1, "move": move})
        error = await receive(ws, "error")
        assert error["code"] == "bad_field" and says in error["message"], error
        await send(ws, {"type": "draft", "seq": 2, "move": DRAFT})
        assert (await receive(ws, "editor_frame"))["seq"] == 2


async def test_both_wrestlers_are_posed_by_drags_and_the_posture_saves_as_a_move(server):
    async with connect(editor_url(server)) as ws:
        welcome = await receive(ws, "editor_welcome")
        assert welcome["wrestlers"] == ["attacker", "defender"] and welcome["modes"] == ["tune", "pose"]
        await send(ws, {"type": "draft", "seq": 1, "move": DRAFT, "mode": "pose"})
        frame = await receive(ws, "editor_frame")
        assert frame["mode"] == "pose" and not frame["posed"] and frame["posture"] is None
        segments = np.frombuffer(bytes(frame["segments"]), "<f4").reshape(2, 20, 2, 3)
        hand = 13  # hand_r (shared/skeleton.json order; the defender's left hand is 9)
        defender_hand = segments[1, 9, 1]
        # Two messages per 0.12 s: within this server's 20 messages/s (a dropped release would leave a drag on).
        for target in ([0.0, -0.3, 1.45], [0.2, -0.15, 1.45], [0.2, 0.1, 1.45]):
            for _ in range(6):
                await send(ws, {"type": "pose_drag", "wrestler": "attacker", "drag": 0, "segment": hand,
                                "fraction": 1.0, "target": target})
                await send(ws, {"type": "pose_drag", "wrestler": "defender", "drag": 1, "segment": 9,
                                "fraction": 1.0, "target": [*(defender_hand[:2] + [0.2, 0.0]), 1.3]})
                await asyncio.sleep(0.12)
        await send(ws, {"type": "pose_release", "wrestler": "attacker", "drag": 0})
        await send(ws, {"type": "pose_release", "wrestler": "defender", "drag": 1})
        frame = await receive(ws, "editor_frame")
        while not frame["stopped"]:
            frame = await receive(ws, "editor_frame")
        posed = np.frombuffer(bytes(frame["segments"]), "<f4").reshape(2, 20, 2, 3)
        assert posed[1, 9, 1, 2] > defender_hand[2] + 0.2, "the defender's hand was lifted by its drag"
        assert np.linalg.norm(posed[0, hand, 1] - segments[0, hand, 1]) > 0.3, "the attacker's hand moved"
        chains = frame["pairs"]["chains"]
        w = frame["pairs"]["coords"][chains.index("right_arm")][chains.index("neck_head")][0]
        assert w > 0.1, f"the posed arm wraps the neck (w = {w})"
        assert frame["posed"] and frame["posture_problem"] is None
        status, body = server.request("POST", "/api/editor/moves", {"move": {
            "format": 1, "name": "ws_posed", "display_name": "Posed over the wire", "start": DRAFT["start"],
            "tangles": [{"attacker": "right_arm", "defender": "neck_head"}], "designed_posture": frame["posture"]}})
        assert status == 201, body
        assert body["move"]["designed_posture"]["attacker"]["root"] == frame["posture"]["attacker"]["root"]
        assert body["move"]["tangles"] == [{"attacker": "right_arm", "defender": "neck_head"}]

        # Edited again: a reset undoes the pose, the saved posture puts it back.
        await send(ws, {"type": "reset"})
        frame = await receive(ws, "editor_frame")
        assert not frame["posed"]
        await send(ws, {"type": "load_posture", "posture": body["move"]["designed_posture"]})
        frame = await receive(ws, "editor_frame")
        while not frame["posed"]:
            frame = await receive(ws, "editor_frame")
        w_again = frame["pairs"]["coords"][chains.index("right_arm")][chains.index("neck_head")][0]
        assert w_again == pytest.approx(w, abs=0.02)


@pytest.mark.parametrize("message, says", [
    ({"type": "pose_drag", "wrestler": "referee", "drag": 0, "segment": 13, "fraction": 1.0,
      "target": [0, 0, 1]}, "wrestler"),
    ({"type": "pose_drag", "wrestler": "attacker", "drag": 0, "segment": 20, "fraction": 1.0,
      "target": [0, 0, 1]}, "segment"),
    ({"type": "pose_drag", "wrestler": "attacker", "drag": 0, "segment": 13, "fraction": 1.0,
      "target": [0, math.nan, 1]}, "target"),
    ({"type": "pose_drag", "wrestler": "defender", "drag": 9, "segment": 13, "fraction": 1.0,
      "target": [0, 0, 1]}, "drag"),
    ({"type": "place", "x": 0.0, "y": 0.0, "yaw": 0.0}, "inside the defender"),
    ({"type": "place", "x": -3.0, "y": 0.0, "yaw": 0.0}, "x"),
    ({"type": "place", "x": -0.5, "y": 0.0}, "yaw"),
    ({"type": "draft", "seq": 3, "move": DRAFT, "mode": "dance"}, "mode"),
    ({"type": "load_posture", "posture": {"attacker": {"joints": {"elbow_r_flex": 9.0}}, "defender": {}}},
     "elbow_r_flex must lie in its range"),
    ({"type": "load_posture", "posture": {"attacker": {}, "defender": {}}}, "inside the defender"),
])
async def test_invalid_pose_messages_are_refused_and_the_session_goes_on(server, message, says):
    async with connect(editor_url(server)) as ws:
        await receive(ws, "editor_welcome")
        await send(ws, {"type": "draft", "seq": 1, "move": DRAFT, "mode": "pose"})
        await receive(ws, "editor_frame")
        await send(ws, message)
        error = await receive(ws, "error")
        assert error["code"] in ("bad_field", "unknown_segment") and says in error["message"], error
        await send(ws, {"type": "place", "x": -0.6, "y": 0.1, "yaw": 0.2})
        frame = await receive(ws, "editor_frame")
        while not frame["posed"]:
            frame = await receive(ws, "editor_frame")
        assert frame["posture"]["attacker"]["root"]["yaw"] == pytest.approx(0.2)


async def test_pose_messages_before_any_draft_are_refused(server):
    async with connect(editor_url(server)) as ws:
        await receive(ws, "editor_welcome")
        await send(ws, {"type": "place", "x": -0.6, "y": 0.0, "yaw": 0.0})
        error = await receive(ws, "error")
        assert error["code"] == "bad_field" and "draft first" in error["message"]
        await send(ws, {"type": "draft", "seq": 2, "move": DRAFT})
        assert (await receive(ws, "editor_frame"))["seq"] == 2


async def test_malformed_and_unknown_messages_get_their_codes(server):
    async with connect(editor_url(server)) as ws:
        await receive(ws, "editor_welcome")
        for frame, code in ((b"\xc1", "malformed"), (msgpack.packb({"type": "pick", "move": "x"}), "unknown_type"),
                            (msgpack.packb({"type": "draft", "seq": -1, "move": DRAFT}), "bad_field"),
                            (msgpack.packb({"type": "draft", "seq": 1, "move": DRAFT, "selected": 6}), "bad_field"),
                            (msgpack.packb({"type": "draft", "seq": 1, "move": [1]}), "bad_field")):
            await ws.send(frame)
            assert (await receive(ws, "error"))["code"] == code
        await ws.send("text")
        assert (await receive(ws, "error"))["code"] == "not_binary"
        await send(ws, {"type": "ping", "id": 5})
        assert (await receive(ws, "pong"))["id"] == 5


async def test_messages_beyond_the_rate_are_dropped_with_rate_limited(server):
    async with connect(editor_url(server)) as ws:
        await receive(ws, "editor_welcome")
        for k in range(40):  # editor_rate_per_s = 20 here: the bucket holds one second's worth
            await send(ws, {"type": "ping", "id": k})
        replies = []
        with pytest.raises(TimeoutError):
            while True:
                replies.append(msgpack.unpackb(await asyncio.wait_for(ws.recv(), 1.0)))
        codes = [m.get("code") for m in replies if m["type"] == "error"]
        assert "rate_limited" in codes and sum(m["type"] == "pong" for m in replies) <= 22


async def test_sessions_beyond_max_editor_sessions_are_closed_with_1013(server):
    async with connect(editor_url(server)) as one, connect(editor_url(server)) as two:
        await receive(one, "editor_welcome")
        await receive(two, "editor_welcome")
        async with connect(editor_url(server)) as third:
            error = msgpack.unpackb(await third.recv())
            assert error["type"] == "error" and error["code"] == "server_full"
            with pytest.raises(ConnectionClosed) as closed:
                await third.recv()
            assert closed.value.rcvd.code == 1013


async def test_an_idle_session_is_closed_with_4014(tmp_path):
    with LiveServer({"user_dir": tmp_path, "editor_idle_s": 1}) as live:
        async with connect(editor_url(live)) as ws:
            await receive(ws, "editor_welcome")
            error = await receive(ws, "error", timeout=5)
            assert error["code"] == "idle"
            with pytest.raises(ConnectionClosed) as closed:
                await ws.recv()
            assert closed.value.rcvd.code == 4014


async def test_a_solving_editor_leaves_a_running_match_on_time(server):
    status, created = server.request("POST", "/api/matches", {"bot": "idle"})  # a connected seat: simulated
    assert status == 201
    match_id = created["id"]
    async with connect(editor_url(server)) as a, connect(editor_url(server)) as b:
        for k, ws in enumerate((a, b)):
            await receive(ws, "editor_welcome")
            await send(ws, {"type": "draft", "seq": 1, "move": {**DRAFT, "start": {"relation": "behind",
                                                                                 "distance": 0.3 + 0.1 * k}}})
        frames = 0
        started = time.monotonic()
        while time.monotonic() - started < 3.5:
            await receive(a, "editor_frame")
            frames += 1
        loop = (await asyncio.to_thread(server.status, match_id))["loop"]
    print(f"match loop while two editors solve: {loop}")
    assert frames > 40
    # The achieved rate is a `make bench` figure on a shared machine; a match starved by the editors'
    # solves (ticks not taking turns at the gate) would not get a second's worth of ticks in 3.5 s.
    assert loop["ticks"] >= 60, loop


def test_protocol_md_documents_every_editor_message_field_and_code():
    from topowrestle import SHARED_DIR
    from topowrestle.body import load_skeleton
    from topowrestle.editor import EditorSolver, RebuildJob, parse_draft
    from topowrestle.match import Settings
    from topowrestle.net.editor import editor_info, editor_messages
    from topowrestle.net.editor_routes import HTTP_CODES

    doc = (SHARED_DIR / "protocol.md").read_text()
    editor = doc.split("## 10. Posture editor")[1]
    skeleton = load_skeleton()
    for spec in editor_messages(skeleton, Settings()):
        assert f"| `{spec.type}` |" in doc, spec.type
        for name in spec.fields:
            assert f"`{name}`" in editor, f"{spec.type}.{name}"
    for code in HTTP_CODES:
        assert f"| `{code}` |" in editor, code
    solver = EditorSolver(skeleton)
    solver.set_draft(parse_draft(DRAFT, skeleton), 0, 1)
    solver.advance(1)
    payloads = [solver.frame(), editor_info(Settings(), skeleton), RebuildJob("x", 0.0).as_dict()]
    for payload in payloads:
        for key in payload:
            assert f"`{key}`" in editor, key
    for key in payloads[0]["matrix"]:
        assert f"{key}" in editor, key
    for key in payloads[0]["pairs"]:
        assert f"`{key}`" in editor, key
