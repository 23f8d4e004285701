"""The match's pure parts as specifications: settings, scoring rules, the intent inbox, metrics."""

import dataclasses

import pytest

from topowrestle.match.inbox import Inbox
from topowrestle.match.intents import DragEnd, DragMove, DragStart, Pick, Walk
from topowrestle.match.metrics import Metrics
from topowrestle.match.rules import AttackClock, MatchEnd, Verdict, match_result
from topowrestle.match.settings import Settings, SettingsError

pytestmark = pytest.mark.unit

S = Settings()


# ---------------------------------------------------------------- settings
def test_defaults_are_the_documented_numbers():
    assert (S.tick_hz, S.snapshot_hz, S.max_message_bytes, S.rate_per_s, S.seat_hold_s) == (60, 30, 4096, 120, 30)
    assert S.dt == pytest.approx(1 / 60)


def test_every_setting_has_a_description():
    described = Settings.describe()
    assert len(described) == len(dataclasses.fields(Settings))
    assert all(doc for _, _, doc in described)


def test_overrides_convert_strings_to_each_fields_type():
    s = S.with_overrides({"tick_hz": "30", "max_drags": "3", "tick_in_thread": "off", "solver": "osqp"})
    assert (s.tick_hz, s.max_drags, s.tick_in_thread, s.solver) == (30.0, 3, False, "osqp")


@pytest.mark.parametrize("overrides, message", [
    ({"no_such": "1"}, "unknown setting"),
    ({"max_drags": "two"}, "cannot read"),
    ({"tick_hz": "0"}, "must lie in"),
    ({"snapshot_hz": "120"}, "snapshot_hz must not exceed tick_hz"),
    ({"seat_hold_s": "100"}, "empty_match_ttl_s must exceed seat_hold_s"),
    ({"tick_hz": "nan"}, "finite"),
    ({"escape_progress": "0.5"}, "escape_progress < engaged_progress"),
    ({"solver": "simplex"}, "solver must be one of"),
])
def test_bad_settings_are_refused_with_the_reason(overrides, message):
    with pytest.raises(SettingsError, match=message):
        S.with_overrides(overrides)


# ---------------------------------------------------------------- lock and escape
def feed(clock: AttackClock, progresses, dt=0.1, start=0.0, **kw):
    verdicts = []
    for k, p in enumerate(progresses):
        verdicts.append(clock.judge(p, start + (k + 1) * dt, S, **kw))
    return verdicts


def test_a_tangle_made_then_undone_is_an_escape_whatever_the_others_hold():
    """The paper's kneel ducks the neck out of a rear choke's arm while its arm × arm tangle stays made:
    the mean progress never falls, but the part of the hold the defender slipped out of ends it."""
    clock = AttackClock(0.0)
    formations = [(0.1, 1.0), (0.4, 1.0), (0.6, 1.0), (0.3, 1.0), (0.2, 1.0), (0.05, 1.0)]
    verdicts = [clock.judge(sum(f) / 2, 0.1 * (k + 1), S, f) for k, f in enumerate(formations)]
    assert verdicts[:-1] == [None] * 5 and verdicts[-1] is Verdict.ESCAPE_UNTANGLED
    assert min(sum(f) / 2 for f in formations) > S.escape_progress  # the mean alone would go on


def test_a_tangle_never_made_as_far_as_engaged_may_come_and_go():
    clock = AttackClock(0.0)
    formations = [(0.2, 0.6), (0.25, 0.8), (0.0, 0.9), (0.1, 0.95)]
    assert [clock.judge(sum(f) / 2, 0.1 * (k + 1), S, f) for k, f in enumerate(formations)] == [None] * 4


def test_holding_the_designed_state_for_lock_hold_s_is_a_lock():
    clock = AttackClock(0.0)
    verdicts = feed(clock, [0.5, 0.8, 0.95] + [0.95] * 30)
    first = verdicts.index(Verdict.LOCK)
    assert clock.lock_since == pytest.approx(0.3)
    assert (first + 1) * 0.1 == pytest.approx(0.3 + S.lock_hold_s)
    assert all(v is None for v in verdicts[:first])


def test_dropping_below_the_lock_progress_restarts_the_lock_timer():
    clock = AttackClock(0.0)
    feed(clock, [0.95] * 10)  # held 0.9 s
    assert clock.held_for(1.0) > 0
    feed(clock, [0.89], start=1.0)  # one tick just below lock_progress: the timer restarts
    assert clock.lock_since is None
    feed(clock, [0.9], start=1.1)
    assert clock.lock_since == pytest.approx(1.2)


def test_wobbling_across_the_lock_progress_never_locks():
    clock = AttackClock(0.0)
    verdicts = feed(clock, [0.95, 0.87, 0.95, 0.88] * 10)
    assert Verdict.LOCK not in verdicts


def test_an_attack_under_way_that_falls_back_to_untangled_is_escaped():
    clock = AttackClock(0.0)
    verdicts = feed(clock, [0.2, 0.4, 0.5, 0.3, 0.1])
    assert verdicts[-1] is Verdict.ESCAPE_UNTANGLED and verdicts[:-1] == [None] * 4


def test_low_progress_before_the_attack_got_going_is_not_an_escape():
    assert feed(AttackClock(0.0), [0.0, 0.05, 0.1, 0.2]) == [None] * 4


def test_the_escape_point_follows_escape_progress():
    # The Duel used to end an attack below a fixed 0.12 itself; now escape_progress alone decides.
    lower = Settings(escape_progress=0.05)
    clock = AttackClock(0.0)
    verdicts = [clock.judge(p, k / 60, lower) for k, p in enumerate([0.2, 0.4, 0.5, 0.3, 0.1, 0.06, 0.04])]
    assert verdicts[:-1] == [None] * 6 and verdicts[-1] is Verdict.ESCAPE_UNTANGLED
    assert feed(AttackClock(0.0), [0.2, 0.4, 0.5, 0.3, 0.1])[-1] is Verdict.ESCAPE_UNTANGLED  # default 0.12
    higher = Settings(escape_progress=0.25)
    clock = AttackClock(0.0)
    assert [clock.judge(p, k / 60, higher) for k, p in enumerate([0.4, 0.5, 0.3, 0.2])][-1] is Verdict.ESCAPE_UNTANGLED


def test_an_attack_that_stops_progressing_is_escaped_after_attack_stall_s():
    clock = AttackClock(0.0)
    steps = int(S.attack_stall_s / 0.1) + 2
    verdicts = feed(clock, [0.5] + [0.5] * steps)
    stalled = verdicts.index(Verdict.ESCAPE_STALLED)
    assert stalled * 0.1 == pytest.approx(S.attack_stall_s, abs=0.11)


def test_steady_progress_never_stalls():
    progresses = [min(0.89, 0.03 * k) for k in range(30)]  # +0.03 per 0.1 s, short of the lock
    assert Verdict.ESCAPE_STALLED not in feed(AttackClock(0.0), progresses)


def test_a_held_lock_does_not_stall():
    verdicts = feed(AttackClock(0.0), [0.95] * 100)
    assert Verdict.ESCAPE_STALLED not in verdicts and Verdict.LOCK in verdicts


# ---------------------------------------------------------------- match result
@pytest.mark.parametrize("score, rounds, expected", [
    ((2, 0), 2, (0, MatchEnd.POINTS)),
    ((1, 2), 3, (1, MatchEnd.POINTS)),
    ((1, 0), 3, (0, MatchEnd.ROUNDS)),
    ((1, 1), 3, (None, MatchEnd.ROUNDS)),
    ((1, 0), 1, None),
    ((0, 0), 2, None),
])
def test_match_result(score, rounds, expected):
    assert match_result(score, rounds, S) == expected


# ---------------------------------------------------------------- inbox
T = (0.0, 0.0, 1.0)


def test_inbox_keeps_arrival_order_across_seats():
    inbox = Inbox(8)
    inbox.put(0, Pick("a"))
    inbox.put(1, Pick("b"))
    inbox.put(0, Pick("c"))
    assert [(s, i.move) for s, i in inbox.drain()] == [(0, "a"), (1, "b"), (0, "c")]
    assert inbox.drain() == []


def test_later_drag_moves_and_walks_supersede_queued_ones():
    inbox = Inbox(8)
    inbox.put(0, DragStart(0, 3, 0.5, T))
    for z in (1.1, 1.2, 1.3):
        inbox.put(0, DragMove(0, (0.0, 0.0, z)))
        inbox.put(0, Walk(z, 0.0, 0.0))
    items = [i for _, i in inbox.drain()]
    assert items == [DragStart(0, 3, 0.5, T), DragMove(0, (0.0, 0.0, 1.3)), Walk(1.3, 0.0, 0.0)]


def test_drag_moves_are_not_coalesced_across_an_end_of_that_drag():
    inbox = Inbox(8)
    inbox.put(0, DragMove(0, T))
    inbox.put(0, DragEnd(0))
    inbox.put(0, DragStart(0, 1, 0.0, T))
    inbox.put(0, DragMove(0, (1.0, 0.0, 1.0)))
    assert [type(i).__name__ for _, i in inbox.drain()] == ["DragMove", "DragEnd", "DragStart", "DragMove"]


def test_a_seat_over_its_queue_limit_loses_the_newest_intents_only():
    inbox = Inbox(3)
    assert all(inbox.put(0, Pick(str(k))) for k in range(3))
    assert not inbox.put(0, Pick("overflow"))
    assert inbox.put(1, Pick("other seat"))
    assert [i.move for _, i in inbox.drain()] == ["0", "1", "2", "other seat"]


def test_discard_forgets_one_seat_and_keeps_coalescing_the_other():
    inbox = Inbox(8)
    inbox.put(0, Walk(1.0, 0.0, 0.0))
    inbox.put(1, Walk(0.5, 0.0, 0.0))
    inbox.discard(0)
    inbox.put(1, Walk(0.7, 0.0, 0.0))
    assert inbox.drain() == [(1, Walk(0.7, 0.0, 0.0))]


# ---------------------------------------------------------------- metrics
def test_metrics_render_in_the_prometheus_text_format_labelled_by_process():
    from prometheus_client.parser import text_string_to_metric_families

    m = Metrics(process="game-1")
    m.invalid_messages.inc("bad_field")
    m.invalid_messages.inc("bad_field")
    m.tick_seconds.observe(0.003)
    m.tick_seconds.observe(0.5)
    m.gauge("topowrestle_things", "Things.", lambda: {("a",): 2.0}, ("kind",))
    text = m.render()
    assert "# TYPE topowrestle_invalid_messages_total counter" in text
    samples = {(s.name, tuple(sorted(s.labels.items()))): s.value
               for family in text_string_to_metric_families(text) for s in family.samples}
    assert samples[("topowrestle_invalid_messages_total", (("code", "bad_field"), ("process", "game-1")))] == 2
    assert m.invalid_messages.get("bad_field") == 2 and m.invalid_messages.get("other") == 0
    assert samples[("topowrestle_tick_duration_seconds_bucket", (("le", "0.003"), ("process", "game-1")))] == 1
    assert samples[("topowrestle_tick_duration_seconds_bucket", (("le", "+Inf"), ("process", "game-1")))] == 2
    assert samples[("topowrestle_tick_duration_seconds_count", (("process", "game-1"),))] == 2
    assert samples[("topowrestle_things", (("kind", "a"), ("process", "game-1")))] == 2
    assert samples[("topowrestle_ticks_total", (("process", "game-1"),))] == 0  # exposed before the first tick
    assert all(labels and dict(labels)["process"] == "game-1" for _, labels in samples)
