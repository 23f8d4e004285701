"""One-off figures: is each built-in hold made in a match against an idle defender (headless)?

For every attack move (or those named), ``--seeds`` matches of one attack each: an attacker bot aiming
for that move only walks to its start placement and picks it, the defender is an ``idle`` bot that
stands still. Prints each match's outcome (``lock``, or the escape rule that ended the attack), the
attack's highest progress and the move's shape checks on the last second before the attack ended (as
``topowrestle shapes`` checks the headless hold), and per move how many locked.

    .venv/bin/python scripts/idle-survey.py --seeds 3
    .venv/bin/python scripts/idle-survey.py --seeds 3 --moves side_headlock hammerlock
    .venv/bin/python scripts/idle-survey.py --seeds 3 --lock-hold-s 8   # the shape of a hold held longer

A lock ends the attack ``lock_hold_s`` (3 s) after the hold is reached, before the QP has settled it as
``topowrestle shapes`` does (the last second of 10 s): ``--lock-hold-s`` lets it settle.
"""

from __future__ import annotations

import argparse
from functools import partial

from topowrestle.bots.brains import make_brain
from topowrestle.bots.trial import _brain_intents, _play
from topowrestle.control.shapes import check_shape_frames
from topowrestle.match import Settings, build_logic
from topowrestle.match.headless import HeadlessMatch
from topowrestle.match.intents import Ready
from topowrestle.net.protocol import Protocol


def survey(logic, move: str, seed: int, seconds: float = 40.0) -> tuple[str, float, list[str]]:
    """(outcome, peak progress, the shape checks failed over the attack's last second) of one attack of
    ``move`` against an idle defender."""
    m = HeadlessMatch(logic)
    attacker = make_brain("attacker", 0, m.join(name="attacker").welcome, prefer=move, seed=seed)
    idle = make_brain("idle", 1, m.join(name="idle").welcome, seed=seed)
    protocol = Protocol(logic.settings, logic.skeleton.n_segments, tuple(logic.moves))
    m.tick((0, Ready()), (1, Ready()))
    drivers = {b.seat: partial(_brain_intents, b, protocol, n_seg=logic.skeleton.n_segments) for b in (attacker, idle)}
    peak = 0.0
    frames: list = []
    tick = m.tick
    second = int(logic.settings.tick_hz)

    def watched(*intents):
        nonlocal peak
        attack = m.state.attack
        if attack is not None:  # (before the tick: the attack is cleared on the tick it ends)
            duel = m.state.duel
            frames.append((duel.q(attack.attacker).copy(), duel.q(attack.defender).copy()))
            del frames[:-second]
        out = tick(*intents)
        if m.state.attack is not None:
            peak = max(peak, m.state.attack.clock.progress)
        return out

    m.tick = watched
    events = _play(m, protocol, drivers, [attacker, idle], int(seconds * logic.settings.tick_hz),
                   lambda seen: any(e["kind"] in ("escape", "lock") for e in seen))
    ended = [e for e in events if e["kind"] in ("escape", "lock")]
    failed = [r.says for r in check_shape_frames(logic.skeleton, logic.moves[move], frames) if not r.passed] \
        if frames else ["(no attack)"]
    if not ended:
        return "no attack", peak, failed
    return ("lock" if ended[0]["kind"] == "lock" else f"escaped ({ended[0].get('reason')})"), peak, failed


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--moves", nargs="*", help="moves to try (default: every attack move)")
    parser.add_argument("--lock-hold-s", type=float, default=Settings().lock_hold_s,
                        help="seconds the hold must be held to lock (default: the match's)")
    args = parser.parse_args()
    logic = build_logic(Settings(countdown_s=1.0, intermission_s=1.0, lock_hold_s=args.lock_hold_s))
    names = args.moves or sorted(name for name, move in logic.moves.items() if not move.counter)
    for name in names:
        locked = shaped = 0
        n_checks = len(logic.moves[name].shape)
        for seed in range(1, args.seeds + 1):
            outcome, peak, failed = survey(logic, name, seed)
            locked += outcome == "lock"
            shaped += not failed
            print(f"{name} seed {seed}: {outcome}, peak progress {peak:.2f}, shape checks "
                  f"{n_checks - len(failed)}/{n_checks}", flush=True)
            for says in failed:
                print(f"    fails: {says}", flush=True)
        print(f"== {name}: {locked} of {args.seeds} locked, {shaped} of {args.seeds} pass every shape check",
              flush=True)


if __name__ == "__main__":
    main()
