#!/usr/bin/env python3
"""Regenerate the pictures of every built-in move's hold (docs/holds/): one ``<move>.png`` per move in
shared/moves (front, side and top views after 600 ticks against an idle defender, the same picture
as ``topowrestle render --move NAME``) and ``contact-sheet.png`` tiling them all at half size.
Run after a move or the controller changes (``make holds`` does this):

    .venv/bin/python scripts/render-holds.py [--ticks N]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from topowrestle.body import load_skeleton
from topowrestle.control.moves import load_moves
from topowrestle.render import contact_sheet, render_hold, write_png

OUT = Path(__file__).resolve().parents[1] / "docs" / "holds"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ticks", type=int, default=600, help="ticks simulated per move (default: %(default)s)")
    args = parser.parse_args()
    OUT.mkdir(parents=True, exist_ok=True)
    skeleton = load_skeleton()
    moves = load_moves(skeleton)
    for stale in set(OUT.glob("*.png")) - {OUT / f"{name}.png" for name in moves} - {OUT / "contact-sheet.png"}:
        stale.unlink()  # a move that no longer exists loses its picture
    pictures = []
    for name, move in moves.items():
        picture = render_hold(skeleton, move, args.ticks)
        write_png(OUT / f"{name}.png", picture)
        pictures.append(picture)
        print(f"  {name:20s} -> {OUT / f'{name}.png'}", file=sys.stderr)
    write_png(OUT / "contact-sheet.png", contact_sheet(pictures))
    print(f"wrote {len(pictures)} pictures and the contact sheet to {OUT}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
