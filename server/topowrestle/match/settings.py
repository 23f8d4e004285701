"""Every limit and rule of the game server, named, with its unit, in one frozen object.

Nothing relies on a framework default: the network layer configures uvicorn from these fields
(frame size, keepalive, compression), the match layer reads its rates, timers and rules from them.
``topowrestle serve --set NAME=VALUE`` overrides any field; ``Settings.describe()`` lists them all.
"""

from __future__ import annotations

import dataclasses
import math
import os
from dataclasses import dataclass, field
from pathlib import Path

from topowrestle import REPO_ROOT
from topowrestle.control.qp import DEFAULT_SOLVER, SOLVERS


class SettingsError(ValueError):
    """A setting has an unknown name, a value of the wrong type or one outside its range."""


#: The environment variable that moves the user move library's default place (a container volume; the
#: test suite points it at a temporary directory so a developer's own moves never leak into tests).
USER_DIR_ENV = "TOPOWRESTLE_USER_DIR"
DEFAULT_USER_DIR = os.environ.get(USER_DIR_ENV) or str(REPO_ROOT / "var")


def _setting(default, doc: str, lo: float | None = None, hi: float | None = None):
    return field(default=default, metadata={"doc": doc, "lo": lo, "hi": hi})


#: String settings for which empty means "unset".
MAY_BE_EMPTY = frozenset({"replay_operator_token"})


@dataclass(frozen=True)
class Settings:
    """The server's limits (network, per client, per match) and the game's rules.

    Times are seconds, rates per second, sizes bytes, distances metres.
    """

    # ---------------------------------------------------------------- simulation clock
    tick_hz: float = _setting(60.0, "simulation ticks per second (fixed step)", 1.0, 240.0)
    snapshot_hz: float = _setting(30.0, "snapshots per second sent to every client (≤ tick_hz)", 1.0, 240.0)
    max_catchup_ticks: int = _setting(3, "a loop this many ticks behind schedule re-anchors it (ticks skipped, "
                                         "counted) instead of running late ticks back to back", 1, 600)
    tick_in_thread: bool = _setting(True, "run the numeric tick in a worker thread so the event loop keeps "
                                          "serving sockets while a match computes")
    tick_on_grid: bool = _setting(False, "start every match's schedule on one tick_hz grid of the monotonic clock, "
                                         "so all matches fall due together and the event loop wakes once per tick "
                                         "for all of them instead of once per match (each wake-up costs CPU)")
    tick_threads: int = _setting(4, "worker threads for the ticks of all matches (see tick_gate_wait_s)", 1, 64)
    tick_gate_wait_s: float = _setting(1 / 60, "ticks of different matches take turns (one at a time: in parallel "
                                               "they only fight over the GIL); a tick waits at most this long for "
                                               "another match's tick before running alongside it, so one slow "
                                               "match cannot hold up the others", 0.0, 10.0)
    gil_switch_interval_s: float = _setting(0.005, "sys.setswitchinterval of the server process: how long a thread "
                                                   "keeps the GIL while another one waits for it (the event loop "
                                                   "and the tick thread take turns)", 0.0001, 0.1)
    tick_error_reset: int = _setting(30, "consecutive failing ticks after which the round is reset to its "
                                         "start placement", 1, 100000)
    solver: str = _setting(DEFAULT_SOLVER, "QP backend of both wrestlers (topowrestle.control.qp.SOLVERS)")

    # ---------------------------------------------------------------- server capacity
    max_matches: int = _setting(64, "matches one process holds at once; creating more answers 503", 1, 10000)
    max_connections: int = _setting(512, "open websockets per process; more are closed with 1013", 1, 100000)
    max_spectators: int = _setting(16, "spectators per match", 0, 1000)
    max_bots: int = _setting(16, "server-hosted bots ('play against a bot') per process", 0, 1000)
    empty_match_ttl_s: float = _setting(60.0, "a match nobody is connected to is disposed after this long "
                                              "(must exceed seat_hold_s)", 1.0, 86400.0)
    reap_interval_s: float = _setting(1.0, "how often idle matches are looked for", 0.05, 60.0)

    # ---------------------------------------------------------------- inbound messages
    max_message_bytes: int = _setting(4096, "largest inbound message; larger ones get an error", 64, 65536)
    max_frame_bytes: int = _setting(65536, "largest frame the websocket layer accepts at all; larger ones "
                                           "close the connection with 1009", 1024, 16 * 1024 * 1024)
    rate_per_s: float = _setting(120.0, "inbound messages per second per client (token-bucket refill)", 1.0, 10000.0)
    rate_burst: float = _setting(120.0, "token-bucket capacity: messages a client may send at once", 1.0, 10000.0)
    violation_burst: float = _setting(20.0, "protocol violations tolerated in a burst before close 1008", 1.0, 10000.0)
    violation_refill_per_s: float = _setting(1.0, "violations forgiven per second", 0.0, 1000.0)
    input_queue_len: int = _setting(64, "queued intents per seat and tick; more are dropped (counted)", 1, 10000)
    heartbeat_timeout_s: float = _setting(1.5, "a client that pings (the web client does, every 0.5 s) and then "
                                                "sends nothing for this long is taken as gone at once: its seat is "
                                                "held and a running match pauses for both", 0.2, 600.0)
    hello_timeout_s: float = _setting(10.0, "a connection must send join or resume within this time", 0.1, 600.0)
    max_name_chars: int = _setting(24, "longest player display name", 1, 200)

    # ---------------------------------------------------------------- outbound messages
    outgoing_queue_len: int = _setting(64, "queued reliable messages (events, errors, replies) per client; a "
                                           "client that lets it overflow is dropped", 1, 100000)
    send_stall_s: float = _setting(3.0, "a client that takes none of the bytes written to it (or "
                                        "whose send stays blocked) this long is dropped", 0.05, 600.0)
    send_buffer_bytes: int = _setting(65536, "kernel send buffer of every connection (SO_SNDBUF, no autotuning): "
                                             "bounds the stale data queued for a slow client, so newer "
                                             "snapshots replace unsent ones and a stalled client is noticed",
                                      4096, 16 * 1024 * 1024)
    close_timeout_s: float = _setting(1.0, "how long a close frame may take to go out before giving up", 0.05, 60.0)
    keepalive_interval_s: float = _setting(10.0, "websocket ping interval (protocol-level keepalive)", 0.5, 600.0)
    keepalive_timeout_s: float = _setting(10.0, "a ping unanswered this long closes the connection", 0.5, 600.0)

    # ---------------------------------------------------------------- seats
    seat_hold_s: float = _setting(30.0, "a dropped player's seat is held this long for a resume", 0.1, 3600.0)

    # ---------------------------------------------------------------- arena and intents
    arena_half_extent_m: float = _setting(4.0, "drag targets and wrestler roots stay within |x|, |y| ≤ this", 1.0,
                                          100.0)
    arena_floor_m: float = _setting(-0.1, "lowest drag target height", -10.0, 0.0)
    arena_ceiling_m: float = _setting(3.0, "highest drag target height", 0.5, 100.0)
    max_drags: int = _setting(2, "simultaneous drags per player (drag ids 0 … max_drags − 1)", 1, 16)
    max_walk_speed: float = _setting(1.0, "largest |forward|, |left| walk intent, m/s", 0.1, 10.0)
    max_turn_rate: float = _setting(2.0, "largest |turn| walk intent, rad/s", 0.1, 20.0)
    start_distance_m: float = _setting(1.6, "distance between the roots at the start of a round", 0.5, 6.0)

    # ---------------------------------------------------------------- rules
    countdown_s: float = _setting(3.0, "countdown before a round starts (wrestlers frozen)", 0.0, 60.0)
    round_s: float = _setting(90.0, "round length; a round without a lock is a draw", 1.0, 3600.0)
    intermission_s: float = _setting(3.0, "pause after a round before the next countdown", 0.0, 60.0)
    points_to_win: int = _setting(2, "locks that win the match", 1, 100)
    max_rounds: int = _setting(3, "rounds after which the higher score wins (equal: draw)", 1, 100)
    lock_progress: float = _setting(0.9, "attack progress (0..1) counted as the hold's designed state", 0.1, 1.0)
    lock_hold_s: float = _setting(3.0, "how long the designed state must be held to score a lock", 0.0, 3600.0)
    engaged_progress: float = _setting(0.3, "progress from which an attack counts as under way", 0.0, 1.0)
    escape_progress: float = _setting(0.12, "an attack under way that falls back below this is escaped",
                                      0.0, 1.0)
    attack_stall_s: float = _setting(5.0, "an attack whose progress has not risen for this long (short of the "
                                          "designed state) is escaped: the defender holds it off", 0.5, 600.0)
    stall_progress_step: float = _setting(0.02, "a rise of the attack's peak progress smaller than this does not "
                                                "restart the attack_stall_s clock", 0.0, 1.0)
    escape_cooldown_s: float = _setting(1.0, "after an escape no new attack may start for this long", 0.0, 60.0)
    offer_min_s: float = _setting(1.0, "an offered attack stays shown at least this long once shown (while "
                                       "the would-be attacker stays within offer_near_m of its placement)", 0.0, 30.0)
    offer_hold_s: float = _setting(0.5, "an offered attack the FSM no longer locates stays shown this long (no "
                                        "flicker while the bodies stay near its placement)", 0.0, 30.0)
    offer_near_m: float = _setting(0.2, "how far the would-be attacker's root may move (relative to the opponent) "
                                        "while an offer is held for it", 0.0, 5.0)
    offer_near_rad: float = _setting(0.6, "how far it may turn (relative to the opponent) while an offer is held",
                                     0.0, 3.2)
    counter_min_s: float = _setting(1.2, "a counter offered to the defender stays shown at least this long during "
                                         "the attack (long enough to read and click)", 0.0, 30.0)

    # ---------------------------------------------------------------- posture editor and move library
    user_dir: str = _setting(DEFAULT_USER_DIR, "the user move library: moves/ holds the moves saved by the "
                                               "posture editor, fsm.json the FSM built from the built-in moves "
                                               f"(shared/moves) and those (default: ${USER_DIR_ENV} or <repo>/var)")
    max_user_moves: int = _setting(200, "moves the user library may hold; saving more answers 507", 0, 100000)
    max_editor_sessions: int = _setting(4, "posture-editor websockets per process; more are closed with 1013",
                                        0, 1000)
    editor_hz: float = _setting(30.0, "posture-editor frames per second (each steps the attacker QP 60 Hz ticks "
                                      "for its share of real time, like the FSM builder)", 1.0, 60.0)
    editor_rate_per_s: float = _setting(40.0, "inbound posture-editor messages per second (token bucket; "
                                              "capacity = one second's worth)", 1.0, 1000.0)
    editor_idle_s: float = _setting(300.0, "a posture-editor connection that sends nothing this long is closed",
                                    1.0, 86400.0)
    rebuild_jobs: int = _setting(2, "processes of an FSM rebuild (moves solved in parallel)", 1, 64)
    rebuild_nice: int = _setting(10, "niceness of the FSM rebuild processes: matches keep the CPU first", 0, 19)
    rebuild_timeout_s: float = _setting(600.0, "an FSM rebuild running longer than this is stopped and fails",
                                        5.0, 86400.0)

    # ---------------------------------------------------------------- cluster mode (serve --redis)
    cluster_heartbeat_s: float = _setting(1.0, "how often a process rewrites its record and matches in the Redis "
                                               "directory", 0.05, 60.0)
    cluster_ttl_s: float = _setting(3.0, "a process record expires this long after its last heartbeat: a dead "
                                         "process leaves the directory within it (> cluster_heartbeat_s)",
                                    0.1, 300.0)
    drain_timeout_s: float = _setting(900.0, "on SIGTERM a cluster process takes no new matches and waits this "
                                             "long at most for its running matches to end, then exits",
                                      0.0, 86400.0)

    # ---------------------------------------------------------------- replays (topowrestle.replay)
    replay_enabled: bool = _setting(True, "record every match played (poses at the snapshot rate, events, result) "
                                          "into the replay database")
    replay_db: str = _setting(str(Path(DEFAULT_USER_DIR) / "replays.sqlite"),
                              f"the replay database (SQLite, WAL mode; default: replays.sqlite in ${USER_DIR_ENV} "
                              "or <repo>/var)")
    replay_keep: int = _setting(1000, "replays kept, newest first; older ones are deleted (on start and after "
                                      "each match)", 1, 10_000_000)
    replay_max_age_days: float = _setting(30.0, "replays older than this are deleted (on start and after each "
                                                "match)", 0.0001, 36500.0)
    replay_flush_s: float = _setting(1.0, "how often the replay writer stores what the matches recorded: a killed "
                                          "server loses at most this much of a running match", 0.05, 60.0)
    replay_buffer_frames: int = _setting(900, "frames a match may have waiting for the replay writer (30 s at "
                                              "30 Hz); more are dropped and counted, the match goes on", 30, 1_000_000)
    replay_operator_token: str = _setting("", "the bearer token that may DELETE /api/replays/{id}; empty (the "
                                              "default): nobody may delete")

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if isinstance(f.default, bool):
                if not isinstance(value, bool):
                    raise SettingsError(f"{f.name} must be true or false, got {value!r}")
                continue
            if isinstance(f.default, str):
                if not isinstance(value, str) or (not value and f.name not in MAY_BE_EMPTY):
                    raise SettingsError(f"{f.name} must be a non-empty string")
                continue
            kind = int if isinstance(f.default, int) else float
            if isinstance(value, bool) or not isinstance(value, int | float) or (kind is int and
                                                                                 not isinstance(value, int)):
                raise SettingsError(f"{f.name} must be {'an integer' if kind is int else 'a number'}, got {value!r}")
            if not math.isfinite(value):
                raise SettingsError(f"{f.name} must be finite")
            lo, hi = f.metadata["lo"], f.metadata["hi"]
            if (lo is not None and value < lo) or (hi is not None and value > hi):
                raise SettingsError(f"{f.name} must lie in [{lo}, {hi}], got {value}")
        if self.solver not in SOLVERS:
            raise SettingsError(f"solver must be one of {', '.join(sorted(SOLVERS))}, got {self.solver!r}")
        if self.snapshot_hz > self.tick_hz:
            raise SettingsError("snapshot_hz must not exceed tick_hz")
        if self.max_message_bytes > self.max_frame_bytes:
            raise SettingsError("max_message_bytes must not exceed max_frame_bytes")
        if self.cluster_ttl_s <= self.cluster_heartbeat_s:
            raise SettingsError("cluster_ttl_s must exceed cluster_heartbeat_s")
        if self.empty_match_ttl_s <= self.seat_hold_s:
            raise SettingsError("empty_match_ttl_s must exceed seat_hold_s (a held seat keeps its match)")
        if not self.escape_progress < self.engaged_progress <= self.lock_progress:
            raise SettingsError("need escape_progress < engaged_progress ≤ lock_progress")

    @property
    def dt(self) -> float:
        """Seconds per tick."""
        return 1.0 / self.tick_hz

    def with_overrides(self, overrides: dict[str, str]) -> Settings:
        """A copy with fields set from strings (``--set NAME=VALUE``), converted to each field's type."""
        known = {f.name: f for f in dataclasses.fields(self)}
        values: dict[str, object] = {}
        for name, text in overrides.items():
            if name not in known:
                raise SettingsError(f"unknown setting {name!r}; known: {', '.join(sorted(known))}")
            default = known[name].default
            try:
                if isinstance(default, bool):
                    if text.lower() not in ("true", "false", "1", "0", "yes", "no", "on", "off"):
                        raise ValueError(text)
                    values[name] = text.lower() in ("true", "1", "yes", "on")
                elif isinstance(default, int):
                    values[name] = int(text)
                elif isinstance(default, float):
                    values[name] = float(text)
                else:
                    values[name] = text
            except ValueError as exc:
                raise SettingsError(f"{name}: cannot read {text!r} as {type(default).__name__}") from exc
        return dataclasses.replace(self, **values)  # type: ignore[arg-type]  # (each value of its field's type)

    @classmethod
    def describe(cls) -> list[tuple[str, object, str]]:
        """(name, default, description) of every setting, in declaration order."""
        return [(f.name, f.default, f.metadata["doc"]) for f in dataclasses.fields(cls)]

    @property
    def user_moves_dir(self) -> Path:
        """Where the posture editor saves moves (``user_dir``/moves)."""
        return Path(self.user_dir) / "moves"

    @property
    def user_fsm_path(self) -> Path:
        """The FSM of built-in + user moves (``user_dir``/fsm.json), beside the user moves, not among them."""
        return Path(self.user_dir) / "fsm.json"

    def as_dict(self) -> dict[str, object]:
        return dataclasses.asdict(self)
