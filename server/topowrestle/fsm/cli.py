"""``topowrestle fsm build | show | check`` (registered by ``topowrestle.cli``)."""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from topowrestle.fsm.store import DEFAULT_FSM_PATH, FsmError


def _cmd_build(args: argparse.Namespace) -> int:
    from topowrestle.body import DEFAULT_SKELETON_PATH
    from topowrestle.control.moves import MOVES_DIR, MoveError
    from topowrestle.fsm.build import build_fsm
    from topowrestle.fsm.plan import BuildError
    from topowrestle.fsm.progress import describe, encode
    from topowrestle.fsm.store import write_fsm

    mode = "none" if args.quiet else args.progress

    def progress(record: dict) -> None:
        if mode == "json":
            print(encode(record), flush=True)
        elif mode == "text":
            print(describe(record), flush=True)

    try:
        doc = build_fsm(Path(args.skeleton or DEFAULT_SKELETON_PATH), args.moves or [MOVES_DIR], args.jobs,
                        progress)
    except (BuildError, MoveError, FsmError) as exc:
        failure = {"event": "error", "message": str(exc)}
        if mode == "json":
            progress(failure)  # (the record says it: no second copy on standard error)
        else:
            print(describe(failure), file=sys.stderr)
        return 1
    path = write_fsm(doc, args.out)
    progress({"event": "wrote", "path": str(path)})
    return 0


def _cmd_show(args: argparse.Namespace) -> int:
    from topowrestle.fsm.draw import render, to_dot
    from topowrestle.fsm.store import read_fsm

    try:
        dot = to_dot(read_fsm(args.fsm, check_sources=False))
        data = dot.encode() if args.format == "dot" else render(dot, args.format)
    except FsmError as exc:
        print(f"topowrestle fsm show: {exc}", file=sys.stderr)
        return 1
    if args.out:
        Path(args.out).write_bytes(data)
    else:
        sys.stdout.buffer.write(data)
    return 0


def _cmd_check(args: argparse.Namespace) -> int:
    from topowrestle.fsm.runtime import load_fsm

    try:
        fsm = load_fsm(args.fsm, moves_dir=args.moves)
    except FsmError as exc:
        print(f"topowrestle fsm check: {exc}", file=sys.stderr)
        return 1
    print(f"{args.fsm or DEFAULT_FSM_PATH}: up to date, {len(fsm.nodes)} states, {len(fsm.edges)} edges, "
          f"{len(fsm.move_names)} moves")
    return 0


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``fsm`` with its subcommands to the ``topowrestle`` command."""
    fsm = subparsers.add_parser("fsm", help="build, draw or check the wrestling FSM (shared/fsm.json)")
    sub = fsm.add_subparsers(dest="fsm_command", metavar="SUBCOMMAND", required=True)

    build = sub.add_parser("build", help="solve every move's postures and write the FSM file")
    build.add_argument("--out", type=Path, help=f"output file (default: {DEFAULT_FSM_PATH})")
    build.add_argument("--jobs", type=int, default=min(2, os.cpu_count() or 1),
                       help="moves solved in parallel (default: %(default)s)")
    build.add_argument("--moves", type=Path, action="append",
                       help="moves directory, repeat for several, e.g. shared/moves and a user library "
                            "(default: shared/moves)")
    build.add_argument("--skeleton", type=Path, help="skeleton file (default: shared/skeleton.json)")
    build.add_argument("--progress", choices=("text", "json", "none"), default="text",
                       help="progress on standard output: text lines, one JSON record per line "
                            "(topowrestle.fsm.progress), or none (default: %(default)s)")
    build.add_argument("--quiet", action="store_true", help="no progress output (as --progress none)")
    build.set_defaults(func=_cmd_build)

    show = sub.add_parser("show", help="draw the FSM (states by their tangles, edges by move)")
    show.add_argument("--format", choices=("dot", "svg", "png"), default="dot", help="default: %(default)s")
    show.add_argument("--out", type=Path, help="output file (default: standard output)")
    show.add_argument("--fsm", type=Path, help=f"FSM file (default: {DEFAULT_FSM_PATH})")
    show.set_defaults(func=_cmd_show)

    check = sub.add_parser("check", help="exit 1 if the FSM file is missing, malformed or stale")
    check.add_argument("--fsm", type=Path, help=f"FSM file (default: {DEFAULT_FSM_PATH})")
    check.add_argument("--moves", type=Path, action="append",
                       help="moves directory it must be fresh for, repeat for several (default: shared/moves)")
    check.set_defaults(func=_cmd_check)
