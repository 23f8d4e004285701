"""``topowrestle replay``: the replay database from the shell.

    topowrestle replay list                      # newest first: id, players, moves, result, duration
    topowrestle replay export ID -o FILE.json    # the `topowrestle sim --record` format

``--db PATH`` names another database than the server's default (the ``replay_db`` setting).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


def _store(args: argparse.Namespace):
    from topowrestle.match.settings import Settings
    from topowrestle.replay import ReplayStore

    path = Path(args.db or Settings().replay_db)
    if not path.is_file():
        print(f"topowrestle replay: no replay database at {path}", file=sys.stderr)
        return None
    return ReplayStore(path)


def _cmd_list(args: argparse.Namespace) -> int:
    store = _store(args)
    if store is None:
        return 2
    rows, _ = store.page(args.limit)
    for r in rows:
        names = " vs ".join(p.get("name") or "?" for p in r["players"]) or "?"
        result = r["result"] or {}
        print(f"{r['id']:>6}  {r['status']:<11} {r['duration_s']:7.1f} s  {names:<32} "
              f"{','.join(r['moves']) or '-':<32} winner {result.get('winner')} ({result.get('reason')})")
    return 0


def _cmd_export(args: argparse.Namespace) -> int:
    from topowrestle.body import load_skeleton
    from topowrestle.replay.views import export_record

    store = _store(args)
    if store is None:
        return 2
    out = Path(args.out)
    if not out.parent.is_dir():
        print(f"topowrestle replay: no directory {str(out.parent)!r} for {str(out)!r}", file=sys.stderr)
        return 2
    try:
        ticks = export_record(store, load_skeleton(), args.id, out)
    except KeyError:
        print(f"topowrestle replay: there is no replay {args.id} in {store.path}", file=sys.stderr)
        return 2
    print(f"replay {args.id}: {ticks} frames -> {out}")
    return 0


def register(subparsers) -> None:
    """Add ``topowrestle replay`` (called by ``topowrestle.cli``)."""
    replay = subparsers.add_parser("replay", help="list recorded matches, export one as a sim record")
    sub = replay.add_subparsers(dest="replay_command", metavar="ACTION", required=True)
    listing = sub.add_parser("list", help="recorded matches, newest first")
    listing.add_argument("--limit", type=int, default=20, help="how many (default: %(default)s)")
    export = sub.add_parser("export", help="write a replay in the `topowrestle sim --record` format (JSON)")
    export.add_argument("id", type=int, help="the replay's id (GET /api/replays, or `replay list`)")
    export.add_argument("-o", "--out", required=True, metavar="FILE", help="where to write the record")
    for p in (listing, export):
        p.add_argument("--db", metavar="PATH", help="the replay database (default: the replay_db setting)")
    listing.set_defaults(func=_cmd_list)
    export.set_defaults(func=_cmd_export)
