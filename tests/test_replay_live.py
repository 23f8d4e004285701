"""Replays for real (issue 19's acceptance): ``topowrestle serve`` on a loopback port with its replay
database in a temporary directory, bots playing over websockets, the HTTP API and the command line
reading back what was recorded — compared with what a spectator saw, within the quantisation."""

from __future__ import annotations

import asyncio
import json
import sqlite3
import subprocess
import sys
import time
import urllib.request

import msgpack
import numpy as np
import pytest

from topowrestle.bots import BotReport, GameClient, play, run_bot
from topowrestle.net.live import LiveServer
from topowrestle.replay.codec import ANGLE_STEP_RAD, POSITION_STEP_M

pytestmark = [pytest.mark.process, pytest.mark.slow]

RULES = {"countdown_s": 0.5, "intermission_s": 0.5, "lock_hold_s": 1.5, "points_to_win": 1, "max_rounds": 1,
         "round_s": 60, "attack_stall_s": 4, "replay_operator_token": "op-secret"}
MATCH_DEADLINE_S = 150
TOKEN = RULES["replay_operator_token"]


def deadline() -> float:
    return time.monotonic() + MATCH_DEADLINE_S


@pytest.fixture(scope="module")
def db(tmp_path_factory):
    return tmp_path_factory.mktemp("replays") / "replays.sqlite"


@pytest.fixture(scope="module")
def server(db):
    with LiveServer({**RULES, "replay_db": db}) as live:
        yield live
        assert live.alive(), live.log()
        assert "Traceback" not in live.log(), live.log()


def http(server: LiveServer, method: str, path: str, headers: dict | None = None) -> tuple[int, bytes, dict]:
    req = urllib.request.Request(server.base_url + path, method=method, headers=headers or {})
    try:
        with urllib.request.urlopen(req, timeout=60) as response:
            return response.status, response.read(), dict(response.headers)
    except urllib.error.HTTPError as err:
        return err.code, err.read(), dict(err.headers)


def frames_of(server: LiveServer, replay_id: int) -> list[dict]:
    status, body, headers = http(server, "GET", f"/api/replays/{replay_id}/frames")
    assert status == 200 and headers["content-type"].startswith("application/msgpack")
    unpacker = msgpack.Unpacker(raw=False)
    unpacker.feed(body)
    messages = list(unpacker)
    assert messages[-1]["type"] == "end"
    frames = [f for m in messages[:-1] for f in m["frames"]]
    assert messages[-1]["frames"] == len(frames)
    return frames


def replay_of(server: LiveServer, match_id: str, status: str = "finished", timeout: float = 15.0) -> dict:
    """The newest replay of ``match_id`` once it has ``status`` (the writer flushes once a second)."""
    end = time.monotonic() + timeout
    while True:
        rows = server.get(f"/api/replays?match={match_id}")["replays"]
        if rows and rows[0]["status"] == status:
            return rows[0]
        assert time.monotonic() < end, f"no {status} replay of {match_id}: {rows}"
        time.sleep(0.2)


async def bot_match(server: LiveServer, attacker: str = "attacker", defender: str = "idle"):
    """Two bots play one match while a spectator records every snapshot by tick; (match id, snapshots,
    attacker report)."""
    mid = server.create_match()["id"]
    watcher = await GameClient.join(server.ws_url, mid, role="spectator")
    seen: dict[int, dict] = {}

    def record(message: dict) -> None:
        if message["type"] == "snapshot":
            seen[message["tick"]] = message

    report, _, _ = await asyncio.gather(
        run_bot(server.ws_url, mid, seat=0, kind=attacker, deadline=deadline()),
        run_bot(server.ws_url, mid, seat=1, kind=defender, deadline=deadline()),
        play(watcher, None, BotReport(None, "spectator"), deadline=deadline(), on_message=record))
    await watcher.close()
    return mid, seen, report


def wrapped(a: np.ndarray) -> np.ndarray:
    return np.abs(np.angle(np.exp(1j * a)))


def assert_same_pose(frame: dict, snapshot: dict, linear: np.ndarray) -> None:
    q_rec = np.frombuffer(frame["q"], "<f4").astype(float)
    q_live = np.frombuffer(snapshot["q"], "<f4").astype(float)
    d = q_rec - q_live
    # Within the quantisation (half a step) plus float32 rounding of the values on both wires.
    assert np.abs(d[linear]).max() <= POSITION_STEP_M / 2 + 1e-5
    assert wrapped(d[~linear]).max() <= ANGLE_STEP_RAD / 2 + 1e-5
    seg_rec = np.frombuffer(frame["segments"], "<f4")
    seg_live = np.frombuffer(snapshot["segments"], "<f4")
    assert np.abs(seg_rec - seg_live).max() < 2e-3  # metres: ≤ 0.5 mm at the root + angle steps along limbs


# ---------------------------------------------------------------- a bot match, recorded and read back
@pytest.fixture(scope="module")
def played(server):
    mid, seen, report = asyncio.run(bot_match(server))
    assert report.result == {"winner": 0, "reason": "points", "score": [1, 0]}, report.kinds()
    return mid, seen, replay_of(server, mid)


def test_a_bot_match_is_listed_with_players_moves_result_and_duration(server, played):
    mid, seen, row = played
    listing = server.get("/api/replays")
    assert listing["replays"][0]["id"] == row["id"]  # newest first
    assert row["match_id"] == mid and row["status"] == "finished"
    assert [p["name"] for p in row["players"]] == ["attacker bot", "idle bot"]
    assert row["result"] == {"winner": 0, "reason": "points", "score": [1, 0]}
    assert row["moves"] and all(isinstance(m, str) for m in row["moves"])
    started = min(t for t, s in seen.items() if s["phase"] == "countdown")
    assert row["duration_s"] == pytest.approx((row["last_tick"] - row["first_tick"]) / 60, abs=1e-3)
    assert row["first_tick"] <= started + 2 and row["duration_s"] > 1.0
    assert row["links"] == {"watch": f"/?replay={row['id']}", "frames": f"/api/replays/{row['id']}/frames",
                            "thumbnail": f"/api/replays/{row['id']}/thumbnail.png"}


def test_the_replay_has_its_events_and_timeline_markers(server, played):
    _, _, row = played
    detail = server.get(f"/api/replays/{row['id']}")
    kinds = [e["kind"] for e in detail["events"]]
    assert kinds[0] == "match_started" and kinds[-1] == "match_over"
    assert {"countdown", "round_started", "move_started", "lock"} <= set(kinds)
    lock = next(m for m in detail["markers"] if m["kind"] == "lock")
    assert lock["seat"] == 0 and lock["move"] in row["moves"]
    assert lock["time"] == pytest.approx((lock["tick"] - row["first_tick"]) / 60, abs=1e-3)
    times = [m["time"] for m in detail["markers"]]
    assert times == sorted(times) and times[-1] <= row["duration_s"] + 0.1


def test_the_frames_decode_to_the_poses_and_hud_the_spectator_saw(server, played):
    _, seen, row = played
    frames = frames_of(server, row["id"])
    assert len(frames) == row["frames"]
    ticks = [f["tick"] for f in frames]
    assert ticks == sorted(ticks) and set(np.diff(ticks)) == {2}  # every snapshot (60 Hz ticks, 30 Hz snapshots)
    from topowrestle.body import load_skeleton

    linear = np.array([n in ("root_x", "root_y", "root_z") for n in load_skeleton().dof_names] * 2)
    common = [f for f in frames if f["tick"] in seen]
    assert len(common) >= 0.9 * len(frames)
    for f in common:
        live = seen[f["tick"]]
        assert_same_pose(f, live, linear)
        for key in ("phase", "round", "score", "attacker", "move", "progress", "lock", "clock", "tangles"):
            assert f[key] == live[key], key
        assert f["time"] == pytest.approx((f["tick"] - row["first_tick"]) / 60, abs=1e-5)
    assert any(f["phase"] == "attack" and f["progress"] for f in frames)


def test_export_writes_the_sim_record_format(server, played, db, tmp_path):
    _, _, row = played
    out = tmp_path / "replay.json"
    done = subprocess.run([sys.executable, "-m", "topowrestle", "replay", "export", str(row["id"]), "-o", str(out),
                           "--db", str(db)], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    doc = json.loads(out.read_text())
    assert doc["format"] == "topowrestle-record" and doc["version"] == 1 and len(doc["dof_names"]) == 42
    assert doc["dt"] == pytest.approx(1 / 30) and doc["move"] == row["moves"][0]
    assert [t["tick"] for t in doc["ticks"]] == list(range(row["frames"]))
    frames = frames_of(server, row["id"])
    for t, f in zip(doc["ticks"][::50], frames[::50], strict=True):
        assert np.allclose(np.array(t["q"]).ravel(), np.frombuffer(f["q"], "<f4"), atol=1e-5)
    # A topowrestle tool reads it like a headless run's record: render draws the lock's frame.
    picture = tmp_path / "lock.png"
    drawn = subprocess.run([sys.executable, "-m", "topowrestle", "render", "--record", str(out), "--frame", "-2",
                            "-o", str(picture)], capture_output=True, text=True, timeout=120)
    assert drawn.returncode == 0, drawn.stderr
    assert picture.read_bytes().startswith(b"\x89PNG")
    listed = subprocess.run([sys.executable, "-m", "topowrestle", "replay", "list", "--db", str(db)],
                            capture_output=True, text=True, timeout=120)
    assert listed.returncode == 0 and f"{row['id']:>6}  finished" in listed.stdout, listed.stdout + listed.stderr
    assert "attacker bot vs idle bot" in listed.stdout
    missing = subprocess.run([sys.executable, "-m", "topowrestle", "replay", "export", "999999", "-o", str(out),
                              "--db", str(db)], capture_output=True, text=True, timeout=120)
    assert missing.returncode == 2 and "no replay 999999" in missing.stderr


def test_the_thumbnail_is_a_png_of_the_lock_and_is_cached(server, played):
    _, _, row = played
    status, png, headers = http(server, "GET", row["links"]["thumbnail"])
    assert status == 200 and headers["content-type"] == "image/png" and png.startswith(b"\x89PNG\r\n\x1a\n")
    width, height = int.from_bytes(png[16:20], "big"), int.from_bytes(png[20:24], "big")
    from topowrestle.render import IMAGE_SIZE, MARGIN
    from topowrestle.replay.thumbnail import SHRINK

    assert (width, height) == (IMAGE_SIZE[0] // SHRINK + 2 * MARGIN, IMAGE_SIZE[1] // SHRINK + 2 * MARGIN)
    assert http(server, "GET", row["links"]["thumbnail"])[1] == png  # the cache answers the same bytes


def test_delete_needs_the_operator_token(server, played):
    mid, _, _ = played
    row = replay_of(server, mid)
    path = f"/api/replays/{row['id']}"
    assert http(server, "DELETE", path)[0] == 401
    assert http(server, "DELETE", path, {"Authorization": "Bearer wrong"})[0] == 401
    assert server.get(path)["id"] == row["id"]
    status, body, _ = http(server, "DELETE", path, {"Authorization": f"Bearer {TOKEN}"})
    assert status == 200 and json.loads(body) == {"deleted": row["id"]}
    status, body, _ = http(server, "GET", path)
    assert status == 404 and json.loads(body)["detail"]["code"] == "replay_not_found"


# ---------------------------------------------------------------- two at once
def test_two_concurrent_matches_record_every_frame(server):
    async def both():
        return await asyncio.gather(bot_match(server), bot_match(server))

    for mid, seen, _ in asyncio.run(both()):
        row = replay_of(server, mid)
        ticks = [f["tick"] for f in frames_of(server, row["id"])]
        assert len(ticks) == row["frames"] and set(np.diff(ticks)) == {2}, "no frame lost between two"
        watched = {t for t in seen if row["first_tick"] <= t <= row["last_tick"]}
        assert watched <= set(ticks) and len(watched) >= 0.9 * len(ticks)
    metrics = server.metrics()
    assert metrics["topowrestle_replay_frames_dropped_total"] == 0
    assert metrics["topowrestle_replay_write_failures_total"] == 0
    assert metrics["topowrestle_replay_frames_written_total"] > 0


# ---------------------------------------------------------------- kill -9
def test_a_server_killed_mid_match_keeps_the_finished_matches_the_database_opens_and_retention_prunes(tmp_path):
    db = tmp_path / "replays.sqlite"
    rules = {**RULES, "round_s": 600, "points_to_win": 3, "max_rounds": 3}
    with LiveServer({**rules, "points_to_win": 1, "max_rounds": 1, "replay_db": db}) as first:
        done_mid, _, _ = asyncio.run(bot_match(first))
        finished = replay_of(first, done_mid)
        finished_frames = frames_of(first, finished["id"])
    with LiveServer({**rules, "replay_db": db}) as second:
        mid = second.create_match()["id"]

        async def until_recorded():
            bots = [asyncio.ensure_future(run_bot(second.ws_url, mid, seat=s, kind=k, deadline=deadline()))
                    for s, k in ((0, "attacker"), (1, "escaper"))]
            try:
                end = time.monotonic() + 60
                while time.monotonic() < end:
                    rows = second.get(f"/api/replays?match={mid}")["replays"]
                    if rows and rows[0]["frames"] >= 90:  # three flushed seconds
                        return rows[0]
                    await asyncio.sleep(0.2)
                raise AssertionError("the running match was not flushed")
            finally:
                second.proc.kill()  # SIGKILL: no shutdown, no last flush
                second.proc.wait(10)
                for b in bots:
                    b.cancel()
                await asyncio.gather(*bots, return_exceptions=True)

        running = asyncio.run(until_recorded())
    conn = sqlite3.connect(db)
    assert conn.execute("PRAGMA integrity_check").fetchone()[0] == "ok"
    status, frames = conn.execute("SELECT status, frames FROM replays WHERE id = ?", (running["id"],)).fetchone()
    assert status == "running" and frames >= running["frames"]
    conn.close()
    with LiveServer({**RULES, "replay_db": db}) as third:
        again = third.get(f"/api/replays/{finished['id']}")
        assert again["status"] == "finished" and again["frames"] == finished["frames"]
        assert frames_of(third, finished["id"]) == finished_frames
        cut = third.get(f"/api/replays/{running['id']}")
        assert cut["status"] == "interrupted" and cut["frames"] >= running["frames"]
        assert len(frames_of(third, running["id"])) == cut["frames"]
    # Retention: a server that keeps one replay prunes the database to its newest when it starts.
    with LiveServer({**RULES, "replay_db": db, "replay_keep": 1}) as fourth:
        assert [r["id"] for r in fourth.get("/api/replays")["replays"]] == [running["id"]]
        assert http(fourth, "GET", f"/api/replays/{finished['id']}")[0] == 404
