"""One-off figures: is each built-in hold made in a match against an idle defender (headless)?

For every attack move (or those named), ``--seeds`` matches of one attack each: an attacker bot aiming
for that move only walks to its start placement and picks it, the defender is an ``idle`` bot that
stands still. Prints each match's outcome (``lock``, or the escape rule that ended the attack) and the
attack's highest progress, and per move how many locked.

    .venv/bin/python scripts/idle-survey.py --seeds 3
    .venv/bin/python scripts/idle-survey.py --seeds 3 --moves side_headlock hammerlock
"""

from __future__ import annotations

import argparse
from functools import partial

from topowrestle.bots.brains import make_brain
from topowrestle.bots.trial import _brain_intents, _play
from topowrestle.match import Settings, build_logic
from topowrestle.match.headless import HeadlessMatch
from topowrestle.match.intents import Ready
from topowrestle.net.protocol import Protocol


def survey(logic, move: str, seed: int, seconds: float = 25.0) -> tuple[str, float]:
    """(outcome, peak progress) of one attack of ``move`` against an idle defender."""
    m = HeadlessMatch(logic)
    attacker = make_brain("attacker", 0, m.join(name="attacker").welcome, prefer=move, seed=seed)
    idle = make_brain("idle", 1, m.join(name="idle").welcome, seed=seed)
    protocol = Protocol(logic.settings, logic.skeleton.n_segments, tuple(logic.moves))
    m.tick((0, Ready()), (1, Ready()))
    drivers = {b.seat: partial(_brain_intents, b, protocol, n_seg=logic.skeleton.n_segments) for b in (attacker, idle)}
    peak = 0.0
    tick = m.tick

    def watched(*intents):
        nonlocal peak
        out = tick(*intents)
        if m.state.attack is not None:
            peak = max(peak, m.state.attack.clock.progress)
        return out

    m.tick = watched
    events = _play(m, protocol, drivers, [attacker, idle], int(seconds * logic.settings.tick_hz),
                   lambda seen: any(e["kind"] in ("escape", "lock") for e in seen))
    ended = [e for e in events if e["kind"] in ("escape", "lock")]
    if not ended:
        return "no attack", peak
    return ("lock" if ended[0]["kind"] == "lock" else f"escaped ({ended[0].get('reason')})"), peak


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--moves", nargs="*", help="moves to try (default: every attack move)")
    args = parser.parse_args()
    logic = build_logic(Settings(countdown_s=1.0, intermission_s=1.0))
    names = args.moves or sorted(name for name, move in logic.moves.items() if not move.counter)
    for name in names:
        locked = 0
        for seed in range(1, args.seeds + 1):
            outcome, peak = survey(logic, name, seed)
            locked += outcome == "lock"
            print(f"{name} seed {seed}: {outcome}, peak progress {peak:.2f}", flush=True)
        print(f"== {name}: {locked} of {args.seeds} locked", flush=True)


if __name__ == "__main__":
    main()
