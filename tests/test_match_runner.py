"""The match loop: fixed step without drift, overruns counted, and isolation between matches."""

import asyncio
import threading
import time
import typing
from concurrent.futures import ThreadPoolExecutor

import pytest

from topowrestle.match import MatchLogic, Settings, build_logic
from topowrestle.match.manager import MatchManager
from topowrestle.match.metrics import Metrics
from topowrestle.match.runner import MatchRunner

SETTINGS = Settings(tick_error_reset=10)


@pytest.fixture(scope="module")
def logic() -> MatchLogic:
    return build_logic(SETTINGS)


class FailingLogic(MatchLogic):
    """Every tick raises (as a solver exception would); counts the recoveries."""

    recovered = 0

    def tick(self, state, intents, now):
        raise RuntimeError("solver exploded")

    def recover(self, state):
        self.recovered += 1


class SlowLogic(MatchLogic):
    """Every tick takes 50 ms of wall time (3 tick intervals at 60 Hz), like a pathological QP."""

    def tick(self, state, intents, now):
        time.sleep(0.05)
        return super().tick(state, intents, now)


def clone(logic: MatchLogic, cls=MatchLogic, **settings) -> MatchLogic:
    return cls(Settings(**{**SETTINGS.as_dict(), **settings}), logic.skeleton, logic.moves, logic.offers)


async def run_for(seconds: float, *runners: MatchRunner) -> None:
    for r in runners:
        r.start()
    await asyncio.sleep(seconds)
    for r in runners:
        await r.dispose()


async def test_the_loop_keeps_a_fixed_rate_without_drift(logic):
    runner = MatchRunner("steady", logic, Metrics(), executor=None)
    started = time.monotonic()
    await run_for(2.0, runner)
    elapsed = time.monotonic() - started
    assert runner.stats.ticks == pytest.approx(elapsed * 60, abs=4)
    summary = runner.stats.summary()
    assert summary.tick_rate_hz == pytest.approx(60, rel=0.05) and summary.overruns == 0 and summary.skipped == 0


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
        good = MatchRunner("good", logic, metrics, pool)
        await run_for(1.5, slow, good)
    assert good.stats.summary().tick_rate_hz == pytest.approx(60, rel=0.1)
    assert slow.stats.ticks <= 35  # ~20 Hz: each tick takes 3 intervals
    assert slow.stats.overruns == slow.stats.ticks and slow.stats.skipped > 0
    assert metrics.tick_overruns.get() == slow.stats.overruns and metrics.ticks_skipped.get() == slow.stats.skipped


class CountingLogic(MatchLogic):
    """Records how many ticks run at the same moment (across matches sharing this logic)."""

    running = 0
    most = 0
    lock = threading.Lock()

    def tick(self, state, intents, now):
        with self.lock:
            CountingLogic.running += 1
            CountingLogic.most = max(CountingLogic.most, CountingLogic.running)
        try:
            time.sleep(0.002)  # long enough for the ticks of the other matches to come along
            return super().tick(state, intents, now)
        finally:
            with self.lock:
                CountingLogic.running -= 1


async def test_ticks_of_healthy_matches_take_turns_through_the_gate(logic):
    counting = clone(logic, CountingLogic, tick_gate_wait_s=5.0)  # no tick is slow: none may overtake
    gate = threading.Semaphore(1)
    with ThreadPoolExecutor(4) as pool:
        runners = [MatchRunner(f"m{k}", counting, Metrics(), pool, gate) for k in range(4)]
        await run_for(1.0, *runners)
    assert CountingLogic.most == 1
    assert all(r.stats.ticks >= 50 for r in runners)


async def test_a_slow_match_holds_the_others_up_by_at_most_the_gate_wait(logic):
    gate = threading.Semaphore(1)
    with ThreadPoolExecutor(4) as pool:
        slow = MatchRunner("slow", clone(logic, SlowLogic), Metrics(), pool, gate)
        good = MatchRunner("good", logic, Metrics(), pool, gate)
        await run_for(1.5, slow, good)
    assert good.stats.summary().tick_rate_hz >= 50  # each of its ticks waits ≤ tick_gate_wait_s (one tick)
    assert slow.stats.ticks <= 35


async def test_hooks_wait_for_a_running_tick(logic):
    slow = MatchRunner("slow", clone(logic, SlowLogic), Metrics(), ThreadPoolExecutor(1))
    slow.start()
    await asyncio.sleep(0.01)  # a tick is running in the worker thread

    class Recipient:
        messages: typing.ClassVar[list] = []

        def deliver(self, message):
            self.messages.append(message)

        def close(self, code, message):
            pass

    result = await slow.join(Recipient(), "player", None, "late")
    assert result.seat == 0 and Recipient.messages[0].payload["type"] == "welcome"
    await slow.dispose()
    slow.executor.shutdown()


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
