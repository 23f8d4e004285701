"""Replays in SQLite (stdlib ``sqlite3``): the schema, its migrations, and every read and write.

One database file (``replay_db``; default ``var/replays.sqlite``) in WAL mode: the writer thread
appends while HTTP requests read, neither blocking the other, and a process killed at any instant
leaves a database that opens (SQLite's journal replays or discards the last transaction; each
flush is one transaction). ``synchronous=NORMAL``: a power cut may lose the last flush, a crash of the
process loses nothing committed.

Schema (version in ``schema_version``; ``MIGRATIONS`` applied in order, each in its own
transaction, on every open):

* ``replays`` — one row per match played (``match_started`` … ``match_over``): the match id, start
  and end (Unix seconds), status (``running``, ``finished``; ``interrupted`` for a row a previous
  process left running), players, result, moves used, duration (s), frame count, bytes stored, and
  (version 3) the rules the match was played with (as its welcome states them);
* ``chunks`` — the frames, about one second per row (``topowrestle.replay.codec``);
* ``events`` — the match's events in order (tick, kind, the event as JSON);
* ``thumbnails`` — the rendered highlight picture (PNG), a cache filled on first request.

Connections are made per thread (``sqlite3`` objects are not shared across threads): the writer
keeps one, every reader opens its own (``ReplayStore.reader``).
"""

from __future__ import annotations

import contextlib
import json
import sqlite3
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

#: (version, statements): applied in order to a database whose ``schema_version`` is lower.
MIGRATIONS: tuple[tuple[int, tuple[str, ...]], ...] = (
    (1, (
        """CREATE TABLE replays (
               id INTEGER PRIMARY KEY AUTOINCREMENT,
               match_id TEXT NOT NULL,
               started_at REAL NOT NULL,
               ended_at REAL,
               status TEXT NOT NULL DEFAULT 'running',
               players TEXT NOT NULL DEFAULT '[]',
               result TEXT,
               moves TEXT NOT NULL DEFAULT '[]',
               duration_s REAL NOT NULL DEFAULT 0,
               frames INTEGER NOT NULL DEFAULT 0,
               bytes INTEGER NOT NULL DEFAULT 0,
               tick_hz REAL NOT NULL,
               snapshot_hz REAL NOT NULL,
               first_tick INTEGER,
               last_tick INTEGER)""",
        """CREATE TABLE chunks (
               replay_id INTEGER NOT NULL REFERENCES replays(id) ON DELETE CASCADE,
               seq INTEGER NOT NULL,
               first_tick INTEGER NOT NULL,
               frames INTEGER NOT NULL,
               data BLOB NOT NULL,
               PRIMARY KEY (replay_id, seq))""",
        """CREATE TABLE events (
               replay_id INTEGER NOT NULL REFERENCES replays(id) ON DELETE CASCADE,
               seq INTEGER NOT NULL,
               tick INTEGER NOT NULL,
               kind TEXT NOT NULL,
               data TEXT NOT NULL,
               PRIMARY KEY (replay_id, seq))""",
    )),
    (2, (
        "CREATE INDEX replays_by_start ON replays (started_at DESC, id DESC)",
        "CREATE INDEX replays_by_match ON replays (match_id, id DESC)",
        """CREATE TABLE thumbnails (
               replay_id INTEGER PRIMARY KEY REFERENCES replays(id) ON DELETE CASCADE,
               png BLOB NOT NULL)""",
    )),
    (3, (
        "ALTER TABLE replays ADD COLUMN rules TEXT NOT NULL DEFAULT '{}'",
    )),
)
SCHEMA_VERSION = MIGRATIONS[-1][0]

#: The columns a listing returns (and their JSON-encoded ones).
SUMMARY_COLUMNS = ("id", "match_id", "started_at", "ended_at", "status", "players", "result", "moves", "duration_s",
                   "frames", "bytes", "tick_hz", "snapshot_hz", "first_tick", "last_tick", "rules")
JSON_COLUMNS = ("players", "result", "moves", "rules")


class StoreError(RuntimeError):
    """The replay database cannot be opened or migrated (a newer schema, a file that is no database)."""


@dataclass(frozen=True)
class Retention:
    """Keep at most ``keep`` replays (newest first) and none older than ``max_age_s`` seconds."""

    keep: int
    max_age_s: float


def connect(path: Path) -> sqlite3.Connection:
    """A connection to ``path`` with this store's pragmas (WAL, foreign keys, a busy timeout)."""
    conn = sqlite3.connect(path, timeout=10.0, isolation_level=None, check_same_thread=True)
    conn.row_factory = sqlite3.Row
    conn.execute("PRAGMA journal_mode=WAL")
    conn.execute("PRAGMA synchronous=NORMAL")
    conn.execute("PRAGMA foreign_keys=ON")
    return conn


@contextlib.contextmanager
def transaction(conn: sqlite3.Connection) -> Iterator[sqlite3.Connection]:
    """BEGIN IMMEDIATE … COMMIT (ROLLBACK on an exception)."""
    conn.execute("BEGIN IMMEDIATE")
    try:
        yield conn
    except BaseException:
        conn.execute("ROLLBACK")
        raise
    conn.execute("COMMIT")


def migrate(conn: sqlite3.Connection) -> int:
    """Bring the schema to ``SCHEMA_VERSION``; the version it was at. Raises ``StoreError`` for a newer one."""
    conn.execute("CREATE TABLE IF NOT EXISTS schema_version (version INTEGER NOT NULL)")
    row = conn.execute("SELECT max(version) FROM schema_version").fetchone()
    found = int(row[0] or 0)
    if found > SCHEMA_VERSION:
        raise StoreError(f"the replay database has schema version {found}; this server knows up to {SCHEMA_VERSION}")
    for version, statements in MIGRATIONS:
        if version <= found:
            continue
        with transaction(conn):
            for statement in statements:
                conn.execute(statement)
            conn.execute("INSERT INTO schema_version (version) VALUES (?)", (version,))
    return found


def _summary(row: sqlite3.Row) -> dict:
    out = {k: row[k] for k in SUMMARY_COLUMNS}
    for k in JSON_COLUMNS:
        out[k] = None if out[k] is None else json.loads(out[k])
    return out


class ReplayStore:
    """The replay database at ``path`` (created, with its directory, if missing)."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            with contextlib.closing(connect(self.path)) as conn:
                migrate(conn)
        except (OSError, sqlite3.Error) as exc:
            raise StoreError(f"cannot open the replay database {self.path}: {exc}") from exc

    @contextlib.contextmanager
    def reader(self) -> Iterator[sqlite3.Connection]:
        """A connection of the calling thread for reads, closed after the block."""
        conn = connect(self.path)
        try:
            yield conn
        finally:
            conn.close()

    # ------------------------------------------------------------------ writes (the writer thread's connection)
    @staticmethod
    def begin(conn: sqlite3.Connection, match_id: str, started_at: float, players: list, tick_hz: float,
              snapshot_hz: float, rules: dict | None = None) -> int:
        """A new ``running`` replay; its id. ``rules``: the match's rules as a welcome states them."""
        cur = conn.execute("INSERT INTO replays (match_id, started_at, players, tick_hz, snapshot_hz, rules) "
                           "VALUES (?, ?, ?, ?, ?, ?)",
                           (match_id, started_at, json.dumps(players), tick_hz, snapshot_hz, json.dumps(rules or {})))
        assert cur.lastrowid is not None
        return cur.lastrowid

    @staticmethod
    def append(conn: sqlite3.Connection, replay_id: int, seq: int, first_tick: int, last_tick: int, frames: int,
               blob: bytes, duration_s: float, players: list) -> None:
        conn.execute("INSERT INTO chunks (replay_id, seq, first_tick, frames, data) VALUES (?, ?, ?, ?, ?)",
                     (replay_id, seq, first_tick, frames, blob))
        conn.execute("UPDATE replays SET frames = frames + ?, bytes = bytes + ?, duration_s = ?, players = ?, "
                     "first_tick = coalesce(first_tick, ?), last_tick = ? WHERE id = ?",
                     (frames, len(blob), duration_s, json.dumps(players), first_tick, last_tick, replay_id))

    @staticmethod
    def add_event(conn: sqlite3.Connection, replay_id: int, seq: int, event: dict) -> None:
        conn.execute("INSERT INTO events (replay_id, seq, tick, kind, data) VALUES (?, ?, ?, ?, ?)",
                     (replay_id, seq, int(event["tick"]), str(event["kind"]), json.dumps(event)))

    @staticmethod
    def finish(conn: sqlite3.Connection, replay_id: int, result: dict | None, moves: list[str], ended_at: float,
               status: str = "finished") -> None:
        conn.execute("UPDATE replays SET status = ?, result = ?, moves = ?, ended_at = ? WHERE id = ?",
                     (status, None if result is None else json.dumps(result), json.dumps(moves), ended_at, replay_id))

    @staticmethod
    def note_moves(conn: sqlite3.Connection, replay_id: int, moves: list[str]) -> None:
        conn.execute("UPDATE replays SET moves = ? WHERE id = ?", (json.dumps(moves), replay_id))

    @staticmethod
    def mark_interrupted(conn: sqlite3.Connection) -> int:
        """Rows a previous process left ``running`` (it was killed): ``interrupted``; how many."""
        return conn.execute("UPDATE replays SET status = 'interrupted' WHERE status = 'running'").rowcount

    @staticmethod
    def prune(conn: sqlite3.Connection, retention: Retention, now: float | None = None,
              keep_ids: frozenset[int] = frozenset()) -> int:
        """Delete replays beyond ``retention`` (never those in ``keep_ids``: still recording); how many."""
        now = time.time() if now is None else now
        cutoff = now - retention.max_age_s
        doomed = [r[0] for r in conn.execute(
            "SELECT id FROM replays WHERE started_at < ? OR id NOT IN "
            "(SELECT id FROM replays ORDER BY started_at DESC, id DESC LIMIT ?)", (cutoff, retention.keep))
                  if r[0] not in keep_ids]
        for replay_id in doomed:
            conn.execute("DELETE FROM replays WHERE id = ?", (replay_id,))  # chunks, events: ON DELETE CASCADE
        return len(doomed)

    # ------------------------------------------------------------------ reads
    def page(self, limit: int, before: int | None = None, match_id: str | None = None) -> tuple[list[dict], int | None]:
        """Up to ``limit`` replays, newest first, older than replay id ``before`` (the previous page's
        cursor), optionally of one match; and the cursor of the next page (None: no more)."""
        where: list[str] = []
        args: list[object] = []
        if before is not None:
            where.append("id < ?")
            args.append(before)
        if match_id is not None:
            where.append("match_id = ?")
            args.append(match_id)
        sql = (f"SELECT {', '.join(SUMMARY_COLUMNS)} FROM replays {'WHERE ' + ' AND '.join(where) if where else ''} "
               "ORDER BY id DESC LIMIT ?")
        with self.reader() as conn:
            rows = [_summary(r) for r in conn.execute(sql, (*args, limit + 1))]
        more = len(rows) > limit
        rows = rows[:limit]
        return rows, (rows[-1]["id"] if more and rows else None)

    def get(self, replay_id: int) -> dict | None:
        """One replay's summary, or None."""
        with self.reader() as conn:
            row = conn.execute(f"SELECT {', '.join(SUMMARY_COLUMNS)} FROM replays WHERE id = ?",
                               (replay_id,)).fetchone()
        return None if row is None else _summary(row)

    def events(self, replay_id: int) -> list[dict]:
        with self.reader() as conn:
            return [json.loads(r[0]) for r in conn.execute(
                "SELECT data FROM events WHERE replay_id = ? ORDER BY seq", (replay_id,))]

    def chunks(self, replay_id: int) -> Iterator[bytes]:
        """The replay's chunk blobs in order, read one at a time (a long replay is never held whole)."""
        with self.reader() as conn:
            seqs = [r[0] for r in conn.execute("SELECT seq FROM chunks WHERE replay_id = ? ORDER BY seq",
                                               (replay_id,))]
            for seq in seqs:
                row = conn.execute("SELECT data FROM chunks WHERE replay_id = ? AND seq = ?",
                                   (replay_id, seq)).fetchone()
                if row is not None:  # (deleted meanwhile: the stream ends early)
                    yield bytes(row[0])

    def delete(self, replay_id: int) -> bool:
        with self.reader() as conn, transaction(conn):
            return conn.execute("DELETE FROM replays WHERE id = ?", (replay_id,)).rowcount > 0

    def thumbnail(self, replay_id: int) -> bytes | None:
        with self.reader() as conn:
            row = conn.execute("SELECT png FROM thumbnails WHERE replay_id = ?", (replay_id,)).fetchone()
        return None if row is None else bytes(row[0])

    def save_thumbnail(self, replay_id: int, png: bytes) -> None:
        with self.reader() as conn, transaction(conn):
            if conn.execute("SELECT 1 FROM replays WHERE id = ?", (replay_id,)).fetchone() is not None:
                conn.execute("INSERT OR REPLACE INTO thumbnails (replay_id, png) VALUES (?, ?)", (replay_id, png))
