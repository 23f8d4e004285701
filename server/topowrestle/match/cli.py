"""``topowrestle bot``: run one bot against a server from the shell.

    topowrestle bot --url http://127.0.0.1:8000 --match ID --seat 1 --kind escaper
    topowrestle bot --url http://127.0.0.1:8000 --kind attacker      # creates a match, prints its links
    topowrestle bot --match demo --create --seat 0 --kind attacker   # creates match "demo" unless it exists

The bot speaks the documented protocol only (``shared/protocol.md``); it prints the match's events
as they happen and exits when the match is over (0), or when it is refused or disconnected (1).
"""

from __future__ import annotations

import argparse
import asyncio
import json
import sys
import urllib.error
import urllib.request
from urllib.parse import urlsplit, urlunsplit


def websocket_url(url: str) -> str:
    """``http(s)://host:port[/ws]`` or ``ws(s)://host:port[/ws]`` → the ``/ws`` websocket URL."""
    parts = urlsplit(url if "://" in url else f"http://{url}")
    scheme = {"http": "ws", "https": "wss", "ws": "ws", "wss": "wss"}.get(parts.scheme)
    if scheme is None:
        raise ValueError(f"--url must be http(s):// or ws(s)://, got {url!r}")
    return urlunsplit((scheme, parts.netloc, parts.path if parts.path not in ("", "/") else "/ws", "", ""))


def http_url(url: str) -> str:
    parts = urlsplit(url if "://" in url else f"http://{url}")
    scheme = {"ws": "http", "wss": "https"}.get(parts.scheme, parts.scheme)
    return urlunsplit((scheme, parts.netloc, "", "", ""))


def _create_match(url: str, match_id: str | None = None) -> dict | None:
    """``POST /api/matches`` (with the chosen ``match_id``, if any) → the reply; None if that id is taken."""
    body = json.dumps({} if match_id is None else {"id": match_id}).encode()
    request = urllib.request.Request(http_url(url) + "/api/matches", data=body, method="POST",
                                     headers={"content-type": "application/json"})
    try:
        with urllib.request.urlopen(request, timeout=10) as response:
            return json.loads(response.read())
    except urllib.error.HTTPError as exc:
        if exc.code == 409 and match_id is not None:
            return None  # somebody (the other bot) created it first: just join it
        raise


def _print_event(message: dict) -> None:
    if message["type"] == "event":
        fields = {k: v for k, v in message.items() if k not in ("type", "kind", "tick", "_received")}
        print(f"tick {message['tick']:>6}  {message['kind']:<18} {json.dumps(fields)}", flush=True)
    elif message["type"] == "error":
        print(f"error: {message['code']}: {message['message']}", file=sys.stderr, flush=True)


def _cmd_bot(args: argparse.Namespace) -> int:
    from topowrestle.bots import ServerRefused, run_bot

    try:
        ws_url = websocket_url(args.url)
    except ValueError as exc:
        print(f"topowrestle bot: {exc}", file=sys.stderr)
        return 2
    match_id = args.match
    if (match_id is None or args.create) and args.token is None:
        try:
            created = _create_match(args.url, match_id)
        except OSError as exc:
            print(f"topowrestle bot: cannot create a match on {http_url(args.url)}: {exc}", file=sys.stderr)
            return 1
        if created is not None:
            match_id = created["id"]
            base = http_url(args.url)
            print(f"created match {match_id}: " + ", ".join(f"{k} {base}{v}" for k, v in created["links"].items()),
                  flush=True)
        else:
            print(f"match {match_id} exists: joining it", flush=True)
    try:
        report = asyncio.run(run_bot(ws_url, match_id, seat=args.seat, kind=args.kind, name=args.name or "",
                                     token=args.token, rematches=args.rematches, on_message=_print_event,
                                     prefer=args.move, level=args.level))
    except ServerRefused as exc:
        print(f"topowrestle bot: refused: {exc}", file=sys.stderr)
        return 1
    except OSError as exc:
        print(f"topowrestle bot: cannot connect to {ws_url}: {exc}", file=sys.stderr)
        return 1
    if report.result is None:
        print(f"topowrestle bot: disconnected (close code {report.close_code})", file=sys.stderr)
        return 1
    print(f"seat {report.seat} ({report.kind}): match over — {json.dumps(report.result)}; "
          f"{report.snapshots} snapshots", flush=True)
    return 0


def register(subparsers) -> None:
    """Add ``topowrestle bot`` (called by ``topowrestle.cli``)."""
    from topowrestle.bots.brains import BOT_KINDS, BOT_LEVELS, DEFAULT_LEVEL

    bot = subparsers.add_parser("bot", help="play one seat of a match with a bot (idle, attacker, escaper, sparring)")
    bot.add_argument("--url", default="http://127.0.0.1:8000", help="the server (default: %(default)s)")
    bot.add_argument("--match", help="match id (default: create a new match and print its links)")
    bot.add_argument("--create", action="store_true",
                     help="with --match ID: create the match under that id first, unless it exists (two bots "
                          "started with the same --match ID --create meet there)")
    bot.add_argument("--seat", type=int, choices=(0, 1), help="seat to ask for (default: the first free one)")
    bot.add_argument("--kind", choices=BOT_KINDS, default="attacker", help="behaviour (default: %(default)s)")
    bot.add_argument("--level", choices=BOT_LEVELS, default=DEFAULT_LEVEL,
                     help="how humanly it plays: reaction time, misses, escape (default: %(default)s)")
    bot.add_argument("--name", help="display name (default: '<kind> bot')")
    bot.add_argument("--token", help="resume a held seat with its token instead of joining")
    bot.add_argument("--rematches", type=int, default=0, help="rematches to ask for after the match")
    bot.add_argument("--move", help="attacker/sparring: aim for this move only (e.g. one made in the posture editor)")
    bot.set_defaults(func=_cmd_bot)
