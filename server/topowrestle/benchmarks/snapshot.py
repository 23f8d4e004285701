"""Snapshot cost per client: building a tick's snapshots and encoding one as its msgpack frame.

A snapshot tick builds three payloads (seat 0, seat 1, spectators: identical but for ``moves``) and
the network layer encodes each once and shares the bytes among its recipients, so the encode of one
message bounds the per-client cost (target ≤ 50 µs per client). Measured in a live match (the
headless rules, no sockets) with the bodies closing a rear choke.
"""

from __future__ import annotations

from topowrestle.benchmarks import Row, time_calls
from topowrestle.body import load_skeleton
from topowrestle.control.simulate import start_configurations
from topowrestle.match.headless import HeadlessMatch
from topowrestle.match.manager import build_logic
from topowrestle.match.settings import Settings
from topowrestle.net.protocol import encode

TARGET_US = 50.0


def run(quick: bool) -> list[Row]:
    skeleton = load_skeleton()
    logic = build_logic(Settings(countdown_s=0.0), skeleton)
    match = HeadlessMatch(logic)
    match.start()
    move = logic.moves["rear_choke"]
    match.place(*start_configurations(skeleton, move))
    match.state.duel.set_roles(0, move)
    match.run(40)
    snapshots = [m for m in match.sent if m.payload["type"] == "snapshot"]
    payload = snapshots[-1].payload
    repeats = 500 if quick else 5000
    build_med, build_p99 = time_calls(lambda: logic.snapshots(match.state, match.now), repeats)
    enc_med, enc_p99 = time_calls(lambda: encode(payload), repeats)
    size = len(encode(payload))
    print(f"  build a tick's 3 snapshots: median {build_med * 1e3:.1f} µs, p99 {build_p99 * 1e3:.1f} µs")
    print(f"  encode one snapshot ({size} bytes, shared by its recipients): median {enc_med * 1e3:.1f} µs, "
          f"p99 {enc_p99 * 1e3:.1f} µs (target ≤ {TARGET_US:g} µs per client)")
    per_client = (build_med / 3 + enc_med)
    print(f"  per client (a third of the build + one encode): {per_client * 1e3:.1f} µs")
    return [Row("snapshot: build the tick's 3 payloads", build_med, build_p99),
            Row(f"snapshot: encode one message ({size} B)", enc_med, enc_p99, f"target ≤ {TARGET_US:g} µs per client"),
            Row("snapshot: per client (build / 3 + encode)", per_client, build_p99 / 3 + enc_p99)]
