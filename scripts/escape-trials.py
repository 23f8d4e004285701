"""One-off figures: how often an escaping bot gets out of each built-in hold (headless).

For every attack move (or those named), ``--tries`` matches of one attack each: an attacker bot walks to
the move's start placement and picks it, the escaping bot kneels out (dives forward out of a neck hold
from behind, sits back out of one from the front, slips down out of arms round the torso from behind)
with its level's human timing (``topowrestle.bots.trial.escape_trial``; each try draws other
reaction times). Prints each try's outcome and, per move, how many escaped by untangling, by the stall
rule, how many ended so before the escaper had moved (the attacker did not make the hold), and how many
locked.

    .venv/bin/python scripts/escape-trials.py --tries 10
    .venv/bin/python scripts/escape-trials.py --tries 10 --level hard --moves rear_choke full_nelson
"""

from __future__ import annotations

import argparse
from collections import Counter

from topowrestle.bots.trial import escape_trial
from topowrestle.match import Settings, build_logic


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--tries", type=int, default=10)
    parser.add_argument("--level", default="normal", choices=["easy", "normal", "hard"])
    parser.add_argument("--moves", nargs="*", help="moves to try (default: every attack move)")
    args = parser.parse_args()
    logic = build_logic(Settings(countdown_s=1.0, intermission_s=1.0))
    names = args.moves or sorted(name for name, move in logic.moves.items() if not move.counter)
    for name in names:
        outcomes = Counter()
        for seed in range(args.tries):
            outcome = escape_trial(logic, name, args.level, seed)
            outcomes[outcome] += 1
            print(f"{name} try {seed}: {outcome}", flush=True)
        summary = ", ".join(f"{n} {what}" for what, n in sorted(outcomes.items()))
        print(f"== {name}: {summary} (of {args.tries}, escaper level {args.level})", flush=True)


if __name__ == "__main__":
    main()
