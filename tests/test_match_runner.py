"""The match loop: fixed step without drift, overruns counted, and isolation between matches.

The schedule itself (rate, drift, catch-up, overruns, snapshot rate) is checked on a ``VirtualClock``:
exact figures, no wall time. The tests with real threads check what only real threads show (a
failing or slow tick does not stop another match, the tick gate, hooks waiting for a tick) by
relations that hold on any machine; the achieved rates on this one are ``make bench`` figures.
"""

import asyncio
import itertools
import threading
import time
from concurrent.futures import ThreadPoolExecutor

import pytest

from topowrestle.match import MatchLogic, Settings, build_logic
from topowrestle.match.clock import VirtualClock
from topowrestle.match.manager import MatchManager
from topowrestle.match.metrics import Metrics
from topowrestle.match.runner import MatchRunner

SETTINGS = Settings(tick_error_reset=10)

pytestmark = pytest.mark.unit


@pytest.fixture(scope="module")
def logic() -> MatchLogic:
    return build_logic(SETTINGS)


class FailingLogic(MatchLogic):
    """Every tick raises (as a solver exception would); counts the recoveries (per instance)."""

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self.recovered = 0

    def tick(self, state, intents, now):
        raise RuntimeError("solver exploded")

    def recover(self, state):
        self.recovered += 1


class SlowLogic(MatchLogic):
    """Every tick takes 50 ms of wall time (3 tick intervals at 60 Hz), like a pathological QP."""

    def tick(self, state, intents, now):
        time.sleep(0.05)
        return super().tick(state, intents, now)


class CostlyLogic(MatchLogic):
    """Every tick costs ``cost`` seconds of a virtual clock (a slow tick, without the wall time)."""

    def __init__(self, *args, clock: VirtualClock, cost: float, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self.clock, self.cost = clock, cost

    def tick(self, state, intents, now):
        self.clock.spend(self.cost)
        return super().tick(state, intents, now)


def clone(logic: MatchLogic, cls=MatchLogic, extra: dict | None = None, **settings) -> MatchLogic:
    return cls(Settings(**{**SETTINGS.as_dict(), **settings}), logic.skeleton, logic.moves, logic.offers,
               **(extra or {}))


class Recipient:
    """A connection as the runner sees it: records what it is sent (per instance)."""

    def __init__(self) -> None:
        self.messages: list = []

    def deliver(self, message) -> None:
        self.messages.append(message)

    def close(self, code, message) -> None:
        pass


async def run_for(seconds: float, *runners: MatchRunner) -> None:
    for r in runners:
        r.start()
    await asyncio.sleep(seconds)
    for r in runners:
        await r.dispose()


async def run_virtually(clock: VirtualClock, seconds: float, *runners: MatchRunner) -> None:
    for r in runners:
        r.start()
    await clock.advance(seconds)
    for r in runners:
        await r.dispose()


async def test_the_loop_keeps_a_fixed_rate_without_drift(logic):
    clock = VirtualClock()
    runner = MatchRunner("steady", logic, Metrics(), executor=None, clock=clock)
    await run_virtually(clock, 10.0, runner)
    assert runner.stats.ticks in (600, 601)  # tick k at t0 + k/60: ten seconds hold 600 intervals
    summary = runner.stats.summary()
    assert summary.tick_rate_hz == pytest.approx(60, rel=1e-6) and summary.overruns == 0 and summary.skipped == 0
    assert summary.lag_ms_p99 == pytest.approx(0, abs=1e-6)


class RecordingLogic(MatchLogic):
    """Records when each match ticked (``now`` per match id)."""

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self.times: dict[str, list[float]] = {}

    def tick(self, state, intents, now):
        self.times.setdefault(state.id, []).append(now)
        return super().tick(state, intents, now)


@pytest.mark.parametrize("on_grid", [False, True])
async def test_tick_on_grid_makes_matches_started_apart_fall_due_together(logic, on_grid):
    recording = clone(logic, RecordingLogic, tick_on_grid=on_grid)
    clock = VirtualClock(sleepers=2, start=1000.0 + 1 / 150)  # off the 60 Hz grid
    first = MatchRunner("first", recording, Metrics(), executor=None, clock=clock)
    second = MatchRunner("second", recording, Metrics(), executor=None, clock=clock)
    first.start()
    await asyncio.sleep(0)  # its first tick, then it sleeps to its next deadline
    clock.spend(1 / 150)  # the second match is created 6.7 ms later
    await run_virtually(clock, 2.0, second)
    await first.dispose()
    dt = 1 / 60
    a, b = recording.times["first"][1:], recording.times["second"][1:]  # (the first ticks run at start)
    assert len(a) >= 110 and len(b) >= 110
    if on_grid:  # every later tick on the grid, the two matches' at the same instants
        assert all(abs(t / dt - round(t / dt)) < 1e-6 for t in a + b)
        assert set(map(lambda t: round(t / dt), a)) >= set(map(lambda t: round(t / dt), b[:-1]))
    else:  # each keeps its own phase: 6.7 ms apart
        assert abs((b[0] - a[0]) % dt - (1 / 150) % dt) < 1e-6


async def test_a_late_loop_catches_up_then_re_anchors_and_counts_what_it_skipped(logic):
    clock = VirtualClock()
    cost = 0.05  # three tick intervals per tick
    runner = MatchRunner("slow", clone(logic, CostlyLogic, extra={"clock": clock, "cost": cost}), Metrics(),
                         executor=None, clock=clock)
    await run_virtually(clock, 1.5, runner)
    ticks = runner.stats.ticks
    assert ticks == pytest.approx(1.5 / cost, abs=2)  # as many ticks as fit, one after the other
    assert runner.stats.overruns == ticks  # each is longer than dt
    # Each tick leaves the loop 2 intervals further behind; beyond max_catchup_ticks it re-anchors.
    assert runner.stats.skipped == pytest.approx(1.5 * 60 - ticks, abs=SETTINGS.max_catchup_ticks + 2)
    assert runner.metrics.tick_overruns.get() == ticks and runner.metrics.ticks_skipped.get() == runner.stats.skipped


async def test_snapshots_go_out_at_the_snapshot_rate(logic):
    clock = VirtualClock()
    runner = MatchRunner("snapshots", logic, Metrics(), executor=None, clock=clock)
    runner.start()
    player, spectator = Recipient(), Recipient()
    await runner.join(player, "player", None, "p")
    await runner.join(spectator, "spectator", None, "s")
    await clock.advance(4.0)
    await runner.dispose()
    for recipient in (player, spectator):
        stamps = [m.payload["time"] for m in recipient.messages if m.payload["type"] == "snapshot"]
        assert len(stamps) == pytest.approx(4.0 * SETTINGS.snapshot_hz, abs=1)
        gaps = {round(b - a, 9) for a, b in itertools.pairwise(stamps)}
        assert gaps == {round(1 / SETTINGS.snapshot_hz, 9)}  # evenly spaced: every second tick at 60/30 Hz


async def test_a_failing_tick_neither_stops_its_loop_nor_another_match(logic):
    metrics = Metrics()
    failing = clone(logic, FailingLogic)
    with ThreadPoolExecutor(2) as pool:
        bad = MatchRunner("bad", failing, metrics, pool)
        good = MatchRunner("good", logic, metrics, pool)
        await run_for(1.0, bad, good)
    assert bad.stats.errors >= 40 and metrics.tick_errors.get() == bad.stats.errors  # still looping
    assert failing.recovered >= 3  # every tick_error_reset failures in a row
    assert good.stats.ticks >= 50 and good.stats.errors == 0


async def test_a_slow_match_does_not_slow_another_when_ticks_run_in_threads(logic):
    metrics = Metrics()
    with ThreadPoolExecutor(2) as pool:
        slow = MatchRunner("slow", clone(logic, SlowLogic), metrics, pool)
        good = MatchRunner("good", logic, Metrics(), pool)  # its own figures: `metrics` counts the slow one's
        await run_for(1.5, slow, good)
    # Not held to the slow one's pace (each slow tick takes 3 intervals): the rates are `make bench` figures.
    assert good.stats.ticks > 1.5 * slow.stats.ticks
    assert slow.stats.ticks <= 35  # ~20 Hz: each tick takes 3 intervals
    assert slow.stats.overruns == slow.stats.ticks and slow.stats.skipped > 0
    assert metrics.tick_overruns.get() == slow.stats.overruns and metrics.ticks_skipped.get() == slow.stats.skipped


class CountingLogic(MatchLogic):
    """Records how many ticks run at the same moment (across the matches sharing this instance)."""

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self.running = self.most = 0
        self.lock = threading.Lock()

    def tick(self, state, intents, now):
        with self.lock:
            self.running += 1
            self.most = max(self.most, self.running)
        try:
            time.sleep(0.002)  # long enough for the ticks of the other matches to come along
            return super().tick(state, intents, now)
        finally:
            with self.lock:
                self.running -= 1


async def test_ticks_of_healthy_matches_take_turns_through_the_gate(logic):
    counting = clone(logic, CountingLogic, tick_gate_wait_s=5.0)  # no tick is slow: none may overtake
    gate = threading.Semaphore(1)
    with ThreadPoolExecutor(4) as pool:
        runners = [MatchRunner(f"m{k}", counting, Metrics(), pool, gate) for k in range(4)]
        await run_for(1.0, *runners)
    assert counting.most == 1
    assert all(r.stats.ticks >= 20 for r in runners)  # every match ticked (its rate: make bench)


async def test_a_slow_match_holds_the_others_up_by_at_most_the_gate_wait(logic):
    gate = threading.Semaphore(1)
    with ThreadPoolExecutor(4) as pool:
        slow = MatchRunner("slow", clone(logic, SlowLogic), Metrics(), pool, gate)
        good = MatchRunner("good", logic, Metrics(), pool, gate)
        await run_for(1.5, slow, good)
    # Each of its ticks waits at most tick_gate_wait_s (one interval), not the slow tick's three.
    assert good.stats.ticks > 1.5 * slow.stats.ticks
    assert slow.stats.ticks <= 35


class GatedLogic(MatchLogic):
    """A tick that holds until the test lets it finish; the order of ticks and joins is logged."""

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self.log: list[str] = []
        self.ticking = threading.Event()
        self.finish = threading.Event()

    def tick(self, state, intents, now):
        self.log.append("tick started")
        self.ticking.set()
        self.finish.wait(10)
        output = super().tick(state, intents, now)
        self.log.append("tick done")
        return output

    def join(self, state, role, seat, name, now):
        self.log.append("join")
        return super().join(state, role, seat, name, now)


async def test_hooks_wait_for_a_running_tick(logic):
    gated = clone(logic, GatedLogic)
    with ThreadPoolExecutor(1) as pool:
        runner = MatchRunner("gated", gated, Metrics(), pool)
        runner.start()
        assert await asyncio.to_thread(gated.ticking.wait, 10)  # the first tick runs in the worker thread
        recipient = Recipient()
        join = asyncio.create_task(runner.join(recipient, "player", None, "late"))
        await asyncio.sleep(0.2)
        assert not join.done() and recipient.messages == []  # held while the tick runs
        gated.finish.set()
        result = await join
        await runner.dispose()
    assert gated.log[:3] == ["tick started", "tick done", "join"]  # the hook ran after the tick, not during
    assert result.seat == 0 and recipient.messages[0].payload["type"] == "welcome"


async def test_the_manager_disposes_matches_nobody_joined_and_forgets_their_tokens(logic):
    manager = MatchManager(SETTINGS, logic)
    runner = manager.create()
    assert manager.get(runner.id) is runner and manager.open_matches()[0]["id"] == runner.id
    assert await manager.reap(time.monotonic()) == []
    assert await manager.reap(time.monotonic() + SETTINGS.empty_match_ttl_s + 1) == [runner.id]
    assert manager.get(runner.id) is None and runner.state.disposed
    await manager.stop()


async def test_the_manager_refuses_matches_beyond_its_limit(logic):
    from topowrestle.match.manager import ServerFullError

    manager = MatchManager(Settings(max_matches=2), logic)
    manager.create(), manager.create()
    with pytest.raises(ServerFullError):
        manager.create()
    await manager.stop()
