"""The replay package in process, on real SQLite files: the codec's quantisation, the schema's
migrations, retention, the recorder fed with a headless match's real messages, a failing write, and
the HTTP API's answers to bad input."""

from __future__ import annotations

import math
import sqlite3
import time

import numpy as np
import pytest

from topowrestle.match import Settings, build_logic
from topowrestle.match.headless import HeadlessMatch
from topowrestle.match.metrics import Metrics
from topowrestle.replay import Frame, Quantiser, ReplayFormatError, ReplayStore, ReplayWriter, Retention, StoreError
from topowrestle.replay.codec import ANGLE_STEP_RAD, POSITION_STEP_M, decode_chunk, encode_chunk
from topowrestle.replay.store import MIGRATIONS, SCHEMA_VERSION, connect, migrate, transaction

pytestmark = pytest.mark.unit


def wrapped(a):
    return np.abs(np.angle(np.exp(1j * np.asarray(a))))


# ---------------------------------------------------------------- codec
def test_poses_come_back_within_half_a_step_also_across_the_angle_wrap(skeleton):
    quantiser = Quantiser(skeleton.dof_names)
    rng = np.random.default_rng(7)
    base = np.stack([skeleton.placed(-0.8, 0.1, 0.0), skeleton.placed(0.8, -0.1, math.pi)])
    frames = []
    for k in range(45):
        q = base + 0.02 * k * rng.standard_normal(base.shape)
        q[:, 3] = 3.1 + 0.01 * k + 2 * math.pi * (k % 3)  # yaw turning through ±π, unwrapped as sent
        frames.append(Frame(2 * k, q, {"phase": "free", "k": k}))
    decoded = decode_chunk(quantiser, encode_chunk(quantiser, frames))
    linear = quantiser.linear
    for f, g in zip(frames, decoded, strict=True):
        assert g.tick == f.tick and g.hud == f.hud
        assert np.abs(g.q[:, linear] - f.q[:, linear]).max() <= POSITION_STEP_M / 2 + 1e-12
        assert wrapped(g.q[:, ~linear] - f.q[:, ~linear]).max() <= ANGLE_STEP_RAD / 2 + 1e-12
        assert np.all((g.q[:, ~linear] >= -math.pi) & (g.q[:, ~linear] < math.pi))


def test_a_damaged_chunk_is_a_clear_error(skeleton):
    quantiser = Quantiser(skeleton.dof_names)
    blob = encode_chunk(quantiser, [Frame(1, np.zeros((2, skeleton.dof)), {})])
    with pytest.raises(ReplayFormatError, match="cannot be decoded"):
        decode_chunk(quantiser, blob[:-5])
    with pytest.raises(ReplayFormatError, match="dofs"):
        decode_chunk(Quantiser(skeleton.dof_names[:10]), blob)


# ---------------------------------------------------------------- schema
def test_a_new_database_is_at_the_latest_schema_in_wal_mode(tmp_path):
    store = ReplayStore(tmp_path / "sub" / "r.sqlite")
    with store.reader() as conn:
        assert [r[0] for r in conn.execute("SELECT version FROM schema_version ORDER BY version")] == [
            v for v, _ in MIGRATIONS]
        assert conn.execute("PRAGMA journal_mode").fetchone()[0] == "wal"
        assert migrate(conn) == SCHEMA_VERSION  # already there: nothing applied


def test_an_older_database_is_migrated_in_order_and_keeps_its_rows(tmp_path):
    path = tmp_path / "old.sqlite"
    conn = connect(path)
    conn.execute("CREATE TABLE schema_version (version INTEGER NOT NULL)")
    with transaction(conn):
        for statement in MIGRATIONS[0][1]:
            conn.execute(statement)
        conn.execute("INSERT INTO schema_version VALUES (1)")
        conn.execute("INSERT INTO replays (match_id, started_at, tick_hz, snapshot_hz) VALUES ('m1', 100, 60, 30)")
    conn.close()
    store = ReplayStore(path)
    assert store.get(1)["match_id"] == "m1" and store.get(1)["rules"] == {}  # version 3's column, defaulted
    with store.reader() as c:
        assert c.execute("SELECT max(version) FROM schema_version").fetchone()[0] == SCHEMA_VERSION
        assert c.execute("SELECT count(*) FROM thumbnails").fetchone()[0] == 0  # version 2's table


def test_a_newer_schema_or_a_file_that_is_no_database_is_refused(tmp_path):
    path = tmp_path / "new.sqlite"
    conn = sqlite3.connect(path)
    conn.execute("CREATE TABLE schema_version (version INTEGER NOT NULL)")
    conn.execute("INSERT INTO schema_version VALUES (?)", (SCHEMA_VERSION + 1,))
    conn.commit()
    conn.close()
    with pytest.raises(StoreError, match="schema version"):
        ReplayStore(path)
    junk = tmp_path / "junk.sqlite"
    junk.write_bytes(b"not a database at all" * 100)
    with pytest.raises(StoreError, match="cannot open"):
        ReplayStore(junk)


# ---------------------------------------------------------------- retention
def test_retention_prunes_by_count_and_by_age_but_never_a_recording(tmp_path):
    store = ReplayStore(tmp_path / "r.sqlite")
    now = 1_000_000.0
    with store.reader() as conn, transaction(conn):
        ids = [ReplayStore.begin(conn, f"m{k}", now - 86400 * k, [], 60.0, 30.0) for k in range(6)]
        ReplayStore.add_event(conn, ids[5], 0, {"tick": 1, "kind": "match_started"})
    with store.reader() as conn, transaction(conn):  # older than 3.5 days: m4, m5 (m5 is still recording)
        pruned = ReplayStore.prune(conn, Retention(keep=100, max_age_s=3.5 * 86400), now, keep_ids=frozenset({ids[5]}))
        assert pruned == 1
    assert store.get(ids[4]) is None and store.get(ids[5]) is not None
    with store.reader() as conn, transaction(conn):  # keep the newest 2: m0, m1 (and the recording m5)
        assert ReplayStore.prune(conn, Retention(keep=2, max_age_s=1e9), now, keep_ids=frozenset({ids[5]})) == 2
    assert [r["match_id"] for r in store.page(10)[0]] == ["m5", "m1", "m0"]
    with store.reader() as conn:
        assert conn.execute("SELECT count(*) FROM events").fetchone()[0] == 1  # deleted replays' events went too


# ---------------------------------------------------------------- the recorder with a real match's messages
@pytest.fixture(scope="module")
def logic():
    return build_logic(Settings(countdown_s=0.2))


def feed(m: HeadlessMatch, recorder, start: int) -> int:
    """Give the recorder what the runner would (messages to everyone / the spectators) since ``start``."""
    for message in m.sent[start:]:
        if message.to in ("all", "spectators"):
            recorder.observe(message)
    return len(m.sent)


def forfeited_match(logic, recorder, ticks: int = 60) -> HeadlessMatch:
    m = HeadlessMatch(logic)
    m.start()
    m.run(ticks)
    m.leave(1)
    m.tick()
    feed(m, recorder, 0)
    return m


def writer(tmp_path, metrics=None, keep=100) -> ReplayWriter:
    store = ReplayStore(tmp_path / "r.sqlite")
    w = ReplayWriter(store, load_dofs(), 60.0, 30.0, Retention(keep, 1e9), metrics or Metrics(), flush_s=0.05)
    w.attach()  # flush() on this thread (the writer thread does the same)
    return w


def load_dofs():
    from topowrestle.body import load_skeleton

    return load_skeleton().dof_names


def test_a_recorded_match_has_every_spectator_snapshot_its_events_and_result(tmp_path, logic):
    w = writer(tmp_path)
    rec = w.recorder("headless")
    m = forfeited_match(logic, rec)
    w.flush()
    row = w.store.page(5)[0][0]
    assert row["status"] == "finished" and row["result"] == {"winner": 0, "reason": "forfeit", "score": [0, 0]}
    events = w.store.events(row["id"])
    assert events[0]["kind"] == "match_started" and events[-1]["kind"] == "match_over"
    kinds = [msg.payload.get("kind") for msg in m.sent]
    sent = m.sent[kinds.index("match_started"):kinds.index("match_over")]  # what was sent in between, in order
    expected = [msg.payload["tick"] for msg in sent if msg.to == "spectators" and msg.payload["type"] == "snapshot"]
    with w.store.reader() as conn:
        blobs = [r[0] for r in conn.execute("SELECT data FROM chunks WHERE replay_id = ?", (row["id"],))]
    frames = [f for b in blobs for f in decode_chunk(w.quantiser, b)]
    assert [f.tick for f in frames] == expected and row["frames"] == len(expected)
    assert row["players"][0]["name"] == "A"


def test_retention_runs_after_each_match(tmp_path, logic):
    w = writer(tmp_path, keep=2)
    for _ in range(3):
        forfeited_match(logic, w.recorder("m"), ticks=10)
        w.flush()
    assert len(w.store.page(10)[0]) == 2


def test_a_failing_write_is_counted_and_recording_goes_on(tmp_path, logic, caplog):
    metrics = Metrics()
    w = writer(tmp_path, metrics)
    rec = w.recorder("headless")
    m = HeadlessMatch(logic)
    m.start()
    seen = feed(m, rec, 0)
    w.flush()  # the replay row exists
    with w.store.reader() as conn:
        conn.execute("ALTER TABLE chunks RENAME TO chunks_away")  # another hand breaks the schema
    m.run(30)
    seen = feed(m, rec, seen)
    with caplog.at_level("ERROR", logger="topowrestle.replay"):
        w.flush()
    assert w.write_failures.get() == 1 and "a write failed" in caplog.text
    with w.store.reader() as conn:
        conn.execute("ALTER TABLE chunks_away RENAME TO chunks")
    m.run(30)
    feed(m, rec, seen)
    w.flush()
    assert w.write_failures.get() == 1 and w.store.page(1)[0][0]["frames"] > 0


def test_a_full_buffer_drops_frames_and_counts_them(tmp_path, logic):
    w = writer(tmp_path)
    rec = w.recorder("headless")
    rec.buffer_frames = 10
    m = HeadlessMatch(logic)
    m.start()
    m.run(60)  # 30 snapshots, 10 fit
    feed(m, rec, 0)
    assert w.frames_dropped.get() > 0
    w.flush()
    assert w.store.page(1)[0][0]["frames"] == 10


# ---------------------------------------------------------------- HTTP: bad input
@pytest.fixture(scope="module")
def client(tmp_path_factory):
    from fastapi.testclient import TestClient

    from topowrestle.net.app import create_app

    db = tmp_path_factory.mktemp("api") / "r.sqlite"
    store = ReplayStore(db)
    with store.reader() as conn, transaction(conn):
        for k in range(5):
            ReplayStore.begin(conn, f"m{k}", time.time() - 100 + k, [], 60.0, 30.0)  # (younger than the age limit)
    with TestClient(create_app(Settings(replay_db=str(db)))) as c:
        yield c


@pytest.mark.parametrize("path, status, code", [
    ("/api/replays/abc", 422, "bad_replay_id"), ("/api/replays/0", 422, "bad_replay_id"),
    ("/api/replays/-3", 422, "bad_replay_id"), ("/api/replays/1e3", 422, "bad_replay_id"),
    (f"/api/replays/{2**70}", 422, "bad_replay_id"), ("/api/replays/٣", 422, "bad_replay_id"),
    ("/api/replays/999/frames", 404, "replay_not_found"), ("/api/replays/999", 404, "replay_not_found"),
    ("/api/replays/x/thumbnail.png", 422, "bad_replay_id"), ("/api/replays/1/thumbnail.png", 404, "no_frames"),
])
def test_bad_replay_ids_get_clear_json_errors(client, path, status, code):
    response = client.get(path)
    assert response.status_code == status and response.json()["detail"]["code"] == code


@pytest.mark.parametrize("query", ["limit=0", "limit=101", "limit=x", "before=0", "before=abc", "match=" + "x" * 65])
def test_bad_pages_are_422(client, query):
    response = client.get(f"/api/replays?{query}")
    assert response.status_code == 422 and response.json()["detail"]


def test_pages_go_newest_first_with_a_cursor(client):
    first = client.get("/api/replays?limit=2").json()
    assert [r["match_id"] for r in first["replays"]] == ["m4", "m3"] and first["next_before"] == 4
    second = client.get(f"/api/replays?limit=2&before={first['next_before']}").json()
    assert [r["match_id"] for r in second["replays"]] == ["m2", "m1"]
    last = client.get(f"/api/replays?limit=2&before={second['next_before']}").json()
    assert [r["match_id"] for r in last["replays"]] == ["m0"] and last["next_before"] is None


def test_delete_is_refused_while_no_operator_token_is_set(client):
    response = client.delete("/api/replays/1", headers={"Authorization": "Bearer "})
    assert response.status_code == 403 and response.json()["detail"]["code"] == "delete_disabled"
    assert client.get("/api/replays/1").status_code == 200


def test_without_recording_the_routes_say_so(tmp_path):
    from fastapi.testclient import TestClient

    from topowrestle.net.app import create_app

    with TestClient(create_app(Settings(replay_enabled=False, replay_db=str(tmp_path / "never.sqlite")))) as c:
        response = c.get("/api/replays")
        assert response.status_code == 404 and response.json()["detail"]["code"] == "replays_disabled"
    assert not (tmp_path / "never.sqlite").exists()


def test_render_refuses_a_record_it_cannot_draw(skeleton):
    from topowrestle.render import RecordError, render_record

    good = {"format": "topowrestle-record", "dof_names": list(skeleton.dof_names),
            "ticks": [{"tick": 0, "time": 0.0, "attacker": 1, "q": [skeleton.neutral().tolist()] * 2}]}
    for bad, why in [({"format": "x"}, "not a topowrestle record"), ({**good, "dof_names": ["a"]}, "dof_names"),
                     ({**good, "ticks": [{"q": [[0.0]], "attacker": 0}]}, "2 × 42"),
                     ({**good, "ticks": [{"q": good["ticks"][0]["q"], "attacker": 5}]}, "attacker 0 or 1")]:
        with pytest.raises(RecordError, match=why):
            render_record(skeleton, bad)
    with pytest.raises(RecordError, match="outside"):
        render_record(skeleton, good, frame=3)


def test_starting_the_writer_marks_what_a_killed_server_left_running_and_prunes(tmp_path):
    store = ReplayStore(tmp_path / "r.sqlite")
    now = time.time()
    with store.reader() as conn, transaction(conn):
        old = ReplayStore.begin(conn, "old", now - 90 * 86400, [], 60.0, 30.0)
        left = ReplayStore.begin(conn, "left", now - 60, [], 60.0, 30.0)
    w = ReplayWriter(store, load_dofs(), 60.0, 30.0, Retention(100, 30 * 86400), Metrics(), flush_s=0.05)
    w.start()  # the real thread
    try:
        assert store.get(old) is None
        assert store.get(left)["status"] == "interrupted"
    finally:
        w.stop()


def test_a_broken_replay_database_leaves_the_game_running_without_recording(tmp_path, caplog):
    from fastapi.testclient import TestClient

    from topowrestle.net.app import create_app

    junk = tmp_path / "junk.sqlite"
    junk.write_bytes(b"this is no database" * 200)
    with caplog.at_level("ERROR", logger="topowrestle.net"), TestClient(create_app(Settings(replay_db=str(junk)))) as c:
        assert c.get("/healthz").json()["status"] == "ok"
        assert c.post("/api/matches").status_code == 201
        assert c.get("/api/replays").json()["detail"]["code"] == "replays_disabled"
    assert "replays are not recorded" in caplog.text
    assert junk.read_bytes() == b"this is no database" * 200  # left as it was
