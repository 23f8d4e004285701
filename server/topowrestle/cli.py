"""The ``topowrestle`` command: one entry point, one subcommand per job."""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence

#: Modules adding subcommands: each defines ``register(subparsers)``; a missing module is skipped.
PLUGIN_MODULES = ("topowrestle.fsm.cli", "topowrestle.match.cli", "topowrestle.cluster.cli", "topowrestle.replay.cli")


def _cmd_serve(args: argparse.Namespace) -> int:
    from topowrestle.match.settings import Settings, SettingsError
    from topowrestle.net.app import ListenError, serve

    if args.list_settings:
        for name, default, doc in Settings.describe():
            print(f"{name:24s} {default!s:>10}  {doc}")
        return 0
    overrides = {}
    for item in args.set or ():
        name, sep, value = item.partition("=")
        if not sep:
            print(f"topowrestle serve: --set takes NAME=VALUE, got {item!r}", file=sys.stderr)
            return 2
        overrides[name.strip()] = value.strip()
    for name in ("tick_hz", "snapshot_hz", "seat_hold_s", "max_matches"):
        if getattr(args, name) is not None:
            overrides[name] = str(getattr(args, name))
    try:
        settings = Settings().with_overrides(overrides)
    except SettingsError as exc:
        print(f"topowrestle serve: {exc}", file=sys.stderr)
        return 2
    cluster = None
    if args.redis is not None:
        from topowrestle.cluster.options import ClusterOptions

        public = args.public_url or f"ws://{'127.0.0.1' if args.host in ('0.0.0.0', '::') else args.host}:{args.port}"
        cluster = ClusterOptions(args.redis, public)
    elif args.public_url is not None:
        print("topowrestle serve: --public-url needs --redis (it is the address other processes hand out)",
              file=sys.stderr)
        return 2
    from topowrestle import kernels, warmup

    seconds = warmup.preload()  # a server that answers /healthz has its compiled kernels loaded
    if seconds > 2.0:  # a cold cache: say why the start took long, and how to pay it ahead
        print(f"topowrestle serve: compiled the numba kernels in {seconds:.1f} s (cache {kernels.cache_dir()}; "
              "`python -m topowrestle.warmup` does this ahead)", file=sys.stderr)
    try:
        serve(host=args.host, port=args.port, settings=settings, log_level=args.log_level, cluster=cluster)
    except ListenError as exc:
        print(f"topowrestle serve: {exc}", file=sys.stderr)
        return 1
    return 0


def _cmd_bench(args: argparse.Namespace) -> int:
    from topowrestle.benchmarks import run_all

    run_all(quick=args.quick, only=args.only, minutes=args.minutes)
    return 0


def _move_argument(spec: str, command: str):
    """Load the skeleton and the move ``--move`` names: (skeleton, Move, its file's absolute path or
    None), or None after printing why to stderr (the command then exits 2).

    A path (it names a file, or has a directory part or a .json suffix) is read from anywhere and need
    not be named after its move; anything else is a built-in move's name (an unknown one: the error
    lists the known ones)."""
    from pathlib import Path

    from topowrestle.body import load_skeleton
    from topowrestle.control.moves import MoveError, load_move, load_moves

    skeleton = load_skeleton()
    as_path = Path(spec)
    try:
        if as_path.suffix == ".json" or len(as_path.parts) > 1 or as_path.is_file():
            return skeleton, load_move(as_path, skeleton, match_name=False), str(as_path.resolve())
        moves = load_moves(skeleton)
    except MoveError as exc:
        print(f"topowrestle {command}: {exc}", file=sys.stderr)
        return None
    if spec not in moves:
        print(f"topowrestle {command}: unknown move {spec!r}; known: {', '.join(moves)} (or give a move file's path)",
              file=sys.stderr)
        return None
    return skeleton, moves[spec], None


def _cmd_render(args: argparse.Namespace) -> int:
    from pathlib import Path

    from topowrestle.render import render_hold, write_png

    if (args.move is None) == (args.record is None):
        print("topowrestle render: give --move NAME|PATH or --record FILE", file=sys.stderr)
        return 2
    if args.record is not None:
        return _render_record(args)
    loaded = _move_argument(args.move, "render")
    if loaded is None:
        return 2
    skeleton, move, move_path = loaded
    out = Path(args.out if args.out is not None else f"{move.name}.png")
    if not out.parent.is_dir():
        print(f"topowrestle render: no directory {str(out.parent)!r} for {str(out)!r}", file=sys.stderr)
        return 2
    write_png(out, render_hold(skeleton, move, args.ticks, dt=1.0 / args.hz, move_path=move_path))
    print(f"{move.name}: front, side and top views after {args.ticks} ticks against an idle defender -> {out}")
    return 0


def _render_record(args: argparse.Namespace) -> int:
    """``render --record FILE``: one tick of a record (a headless run's or an exported replay's) to PNG."""
    import json
    from pathlib import Path

    from topowrestle.body import load_skeleton
    from topowrestle.render import RecordError, render_record, write_png

    source = Path(args.record)
    out = Path(args.out if args.out is not None else f"{source.stem}.png")
    try:
        image = render_record(load_skeleton(), json.loads(source.read_text()), args.frame)
    except (OSError, json.JSONDecodeError, RecordError) as exc:
        print(f"topowrestle render: {source}: {exc}", file=sys.stderr)
        return 2
    write_png(out, image)
    print(f"{source}: frame {args.frame} -> {out}")
    return 0


def _cmd_shapes(args: argparse.Namespace) -> int:
    import json

    from topowrestle.control.moves import MoveError, load_moves
    from topowrestle.control.shapes import check_shape_frames
    from topowrestle.control.simulate import idle_hold, last_frames

    if args.move is not None:
        loaded = _move_argument(args.move, "shapes")
        if loaded is None:
            return 2
        skeleton, move, move_path = loaded
        runs = [(move, move_path)]
    else:
        from topowrestle.body import load_skeleton

        skeleton = load_skeleton()
        try:
            runs = [(m, None) for m in load_moves(skeleton).values()]
        except MoveError as exc:
            print(f"topowrestle shapes: {exc}", file=sys.stderr)
            return 2
    dt = 1.0 / args.hz
    report, all_pass = [], True
    for move, move_path in runs:
        if not move.shape:
            report.append({"move": move.name, "ticks": args.ticks, "checks": []})
            if not args.json:
                print(f"{move.name}: no shape checks")
            continue
        frames = last_frames(idle_hold(skeleton, move, args.ticks, dt, move_path))
        results = check_shape_frames(skeleton, move, frames)
        passed = sum(r.passed for r in results)
        all_pass &= passed == len(results)
        report.append({"move": move.name, "ticks": args.ticks, "checks": [r.to_dict() for r in results]})
        if args.json:
            continue
        print(f"{move.name}: {passed}/{len(results)} checks pass (every frame of the last {len(frames)} of "
              f"{args.ticks} ticks, idle defender)")
        for r in results:
            unit = "°" if r.unit == "deg" else " cm"
            failing = f", fails on {r.failed_frames}/{r.frames} frames" if r.failed_frames else ""
            print(f"  {'pass' if r.passed else 'FAIL'}  {r.says}: {r.measured:+.1f}{unit} (needs {r.needed}{failing})")
    if args.json:
        print(json.dumps(report, indent=1))
    return 0 if all_pass else 1


def _cmd_sim(args: argparse.Namespace) -> int:
    import json

    from topowrestle.control.simulate import (
        ScriptError,
        dive_script,
        kneel_script,
        load_script,
        run_scenario,
        write_record,
    )
    from topowrestle.match.rules import escape_rule
    from topowrestle.match.settings import Settings

    loaded = _move_argument(args.move, "sim")
    if loaded is None:
        return 2
    skeleton, move, move_path = loaded
    kind, *rest = args.defender
    if kind not in ("idle", "kneel", "dive", "drag-script") or (kind == "drag-script") != (len(rest) == 1) or \
            len(rest) > 1:
        print("topowrestle sim: --defender takes idle, kneel, dive, or drag-script FILE", file=sys.stderr)
        return 2
    try:
        script = {"idle": lambda: [], "kneel": lambda: kneel_script(skeleton, args.react_at),
                  "dive": lambda: dive_script(skeleton, args.react_at),
                  "drag-script": lambda: load_script(rest[0], skeleton)}[kind]()
    except ScriptError as exc:
        print(f"topowrestle sim: {exc}", file=sys.stderr)
        return 2

    def progress(tick: int, total: int) -> None:
        if not args.json and sys.stderr.isatty():
            print(f"\r  simulating: tick {tick}/{total}", end="", file=sys.stderr, flush=True)

    result = run_scenario(skeleton, move, script, args.ticks, dt=1.0 / args.hz, solver=args.solver,
                          record=args.record is not None, on_progress=progress, ends=escape_rule(Settings()),
                          move_path=move_path)
    if not args.json and sys.stderr.isatty():
        print(file=sys.stderr)
    if args.record:
        write_record(args.record, skeleton, result)
    summary = result.summary()
    if args.json:
        print(json.dumps(summary, indent=2))
        return 0
    article = "an" if kind[0] in "aeiou" else "a"
    print(f"{move.name}{f' ({move_path})' if move_path else ''} against {article} {kind} defender: {args.ticks} ticks "
          f"({summary['simulated_seconds']} s at {args.hz:g} Hz), solver {args.solver}")
    for label, c in summary["tangles"].items():
        print(f"  {label:24s} writhe {c['writhe']:+.3f} (target {c['target_writhe']:+.3f})  center "
              f"({c['center'][0]:+.3f}, {c['center'][1]:+.3f})  density {c['density']:+.3f} "
              f"(target {c['target_density']:+.3f})")
    ms = summary["tick_ms"]
    print(f"  min clearance {summary['min_clearance_m'] * 100:.1f} cm, max |T_ij| {summary['max_abs_T']:.3f}, "
          f"max per-tick change {summary['max_T_jump_per_tick']:.3f}, lowest point "
          f"{summary['lowest_point_m'] * 100:.1f} cm, solver failures {summary['solver_failures']}")
    print(f"  tick {ms['median']:.2f} ms median, {ms['p99']:.2f} ms p99")
    if args.record:
        print(f"  recorded {len(result.records)} frames to {args.record}")
    return 0


def _bounded(kind: type, lo: float, hi: float):
    """An argparse type: a number of ``kind`` within [lo, hi], with a clear message otherwise."""

    def parse(text: str):
        try:
            value = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not a{'n integer' if kind is int else ' number'}") from None
        if not lo <= value <= hi:
            raise argparse.ArgumentTypeError(f"{text} is outside [{lo}, {hi}]")
        return value

    return parse


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="topowrestle",
        description="Two-player online wrestling driven by topology coordinates (Ho & Komura).",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)

    serve = sub.add_parser("serve", help="run the game server (web client, HTTP API, websockets)")
    serve.add_argument("--host", default="127.0.0.1", help="interface to listen on (default: %(default)s)")
    serve.add_argument("--port", type=_bounded(int, 0, 65535), default=8000,
                       help="TCP port, 0 for any free one (default: %(default)s)")
    serve.add_argument("--tick-hz", dest="tick_hz", type=float, help="simulation ticks per second (default: 60)")
    serve.add_argument("--snapshot-hz", dest="snapshot_hz", type=float,
                       help="snapshots per second to each client (default: 30)")
    serve.add_argument("--seat-hold", dest="seat_hold_s", type=float, metavar="S",
                       help="seconds a dropped player's seat is held (default: 30)")
    serve.add_argument("--max-matches", dest="max_matches", type=int, help="matches at once (default: 64)")
    serve.add_argument("--set", action="append", metavar="NAME=VALUE",
                       help="override any server setting (repeatable; see --list-settings)")
    serve.add_argument("--list-settings", action="store_true", help="print every setting with its default and exit")
    serve.add_argument("--log-level", default="info", choices=("critical", "error", "warning", "info", "debug"),
                       help="uvicorn log level (default: %(default)s)")
    serve.add_argument("--redis", metavar="URL", help="cluster mode: join the match directory at this Redis URL "
                                                      "(redis://HOST:PORT/DB); default: one process, no Redis")
    serve.add_argument("--public-url", dest="public_url", metavar="URL",
                       help="cluster mode: this process's websocket address as clients reach it (ws://HOST:PORT, "
                            "wss://… behind TLS; default: ws://HOST:PORT of --host/--port)")
    serve.set_defaults(func=_cmd_serve)

    from topowrestle.control.qp import DEFAULT_SOLVER, SOLVERS

    sim = sub.add_parser("sim", help="run a move against a scripted defender, headless, and report")
    sim.add_argument("--move", required=True, metavar="NAME|PATH",
                     help="a built-in move's name (shared/moves) or the path of a move file anywhere")
    sim.add_argument("--defender", nargs="+", default=["idle"], metavar="KIND",
                     help="idle | kneel | dive | drag-script FILE (default: idle)")
    sim.add_argument("--react-at", type=_bounded(float, 0.0, 3600.0), default=0.2, metavar="S",
                     help="when the kneeling (diving) defender reacts, seconds (default: %(default)s)")
    sim.add_argument("--ticks", type=_bounded(int, 1, 1_000_000), default=600,
                     help="ticks to simulate, 1 to 1000000 (default: %(default)s)")
    sim.add_argument("--hz", type=_bounded(float, 1.0, 1000.0), default=60.0,
                     help="tick rate, 1 to 1000 Hz (default: %(default)s)")
    sim.add_argument("--solver", choices=sorted(SOLVERS), default=DEFAULT_SOLVER, help="QP backend")
    sim.add_argument("--json", action="store_true", help="print the report as JSON")
    sim.add_argument("--record", metavar="FILE", help="write both wrestlers' q for every tick (JSON)")
    sim.set_defaults(func=_cmd_sim)

    render = sub.add_parser("render", help="draw a move's simulated hold (front, side, top views) to PNG")
    render.add_argument("--move", metavar="NAME|PATH", help="a built-in move's name, or a move file's path")
    render.add_argument("--record", metavar="FILE", help="draw a tick of this record instead (sim --record, or "
                                                         "replay export: a recorded match)")
    render.add_argument("--frame", type=int, default=-1, help="with --record: the tick's index (default: the last)")
    render.add_argument("--ticks", type=_bounded(int, 1, 1_000_000), default=600,
                        help="ticks simulated against an idle defender before the picture (default: %(default)s)")
    render.add_argument("--hz", type=_bounded(float, 1.0, 1000.0), default=60.0,
                        help="tick rate, Hz (default: %(default)s)")
    render.add_argument("-o", "--out", metavar="FILE.png", help="where to write (default: NAME.png here)")
    render.set_defaults(func=_cmd_render)

    shapes = sub.add_parser("shapes", help="check what moves' simulated holds look like (their shape checks)")
    shapes.add_argument("--move", metavar="NAME|PATH",
                        help="a built-in move's name, or a move file's path (default: every built-in move)")
    shapes.add_argument("--ticks", type=_bounded(int, 1, 1_000_000), default=600,
                        help="ticks simulated against an idle defender; the checks must hold on every frame of "
                             "the last second (default: %(default)s)")
    shapes.add_argument("--hz", type=_bounded(float, 1.0, 1000.0), default=60.0,
                        help="tick rate, Hz (default: %(default)s)")
    shapes.add_argument("--json", action="store_true", help="print the results as JSON")
    shapes.set_defaults(func=_cmd_shapes)

    bench = sub.add_parser("bench", help="run the benchmarks and print their figures")
    bench.add_argument("--quick", action="store_true", help="fewer repetitions (a smoke run)")
    bench.add_argument("--only", action="append", metavar="NAME",
                       help="run only the named benchmark(s); the soak runs only when named (--only soak)")
    bench.add_argument("--minutes", type=float, metavar="N",
                       help="how long the soak runs (default 3, --quick 1, at most 10)")
    bench.set_defaults(func=_cmd_bench)

    # Layers that own their own subcommands register them here (each module: ``register(sub)``).
    for module_name in PLUGIN_MODULES:
        try:
            module = importlib.import_module(module_name)
        except ModuleNotFoundError as exc:
            if exc.name is None or not module_name.startswith(exc.name):
                raise
            continue
        module.register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    sys.exit(main())
