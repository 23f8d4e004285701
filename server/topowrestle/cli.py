"""The ``topowrestle`` command: one entry point, one subcommand per job."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence


def _cmd_serve(args: argparse.Namespace) -> int:
    from topowrestle.net.app import serve

    serve(host=args.host, port=args.port)
    return 0


def _cmd_bench(args: argparse.Namespace) -> int:
    from topowrestle.benchmarks import run_all

    run_all(quick=args.quick, only=args.only)
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="topowrestle",
        description="Two-player online wrestling driven by topology coordinates (Ho & Komura).",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)

    serve = sub.add_parser("serve", help="run the game server (web client, HTTP API, websockets)")
    serve.add_argument("--host", default="127.0.0.1", help="interface to listen on (default: %(default)s)")
    serve.add_argument("--port", type=int, default=8000, help="TCP port (default: %(default)s)")
    serve.set_defaults(func=_cmd_serve)

    bench = sub.add_parser("bench", help="run the benchmarks and print their figures")
    bench.add_argument("--quick", action="store_true", help="fewer repetitions (a smoke run)")
    bench.add_argument("--only", action="append", metavar="NAME", help="run only the named benchmark(s)")
    bench.set_defaults(func=_cmd_bench)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    sys.exit(main())
