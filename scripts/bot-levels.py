"""One-off figures: how a new player with human timing fares against each bot level (headless).

See ``topowrestle.bots.trial`` for the scripted player. Prints every match's round winners and, per
level, the share of matches in which the new player won at least one round.

    .venv/bin/python scripts/bot-levels.py --matches 10 --levels easy hard
    .venv/bin/python scripts/bot-levels.py --matches 10 --levels hard --passive
"""

from __future__ import annotations

import argparse

from topowrestle.bots.trial import trial
from topowrestle.match import Settings, build_logic


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--matches", type=int, default=10)
    parser.add_argument("--levels", nargs="+", default=["easy", "normal", "hard"])
    parser.add_argument("--passive", action="store_true", help="the new player never picks")
    parser.add_argument("--round-s", type=float, default=60.0)
    args = parser.parse_args()
    logic = build_logic(Settings(countdown_s=1.0, intermission_s=1.0, round_s=args.round_s))
    for level in args.levels:
        results = [trial(logic, level, seed, args.passive) for seed in range(args.matches)]
        for seed, result in enumerate(results):
            print(f"{level} seed {seed}: round winners {result.rounds}", flush=True)
        reactions = [t for r in results for t in r.reactions]
        mean = sum(reactions) / len(reactions) if reactions else float("nan")
        print(f"== {level}: the {'passive' if args.passive else 'new'} player won ≥ 1 round in "
              f"{sum(r.won > 0 for r in results)}/{len(results)} matches ({sum(r.won for r in results)} rounds of "
              f"{sum(len(r.rounds) for r in results)}); its picks came {mean:.2f} s (mean) after the offer showed",
              flush=True)


if __name__ == "__main__":
    main()
