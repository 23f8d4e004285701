"""Progress of ``topowrestle fsm build`` as structured records, and their human-readable lines.

The builder reports each step as a record (a JSON object with an ``event``); ``topowrestle fsm build``
prints them as text for a terminal, or one JSON object per line with ``--progress json`` — what the
editor's rebuild (``editor/rebuild.py``) reads, so nothing has to be scraped out of text. Events:

* ``start`` — ``moves`` (how many), ``counters`` (how many of them are counters), ``jobs``;
* ``planned`` — one move's states are solved: ``done`` / ``total`` moves so far, ``move``, ``states``,
  ``seconds``;
* ``replan`` — ``moves`` planned again with transit states into the untangled state;
* ``built`` — ``states``, ``shared`` (states of several moves), ``edges``, ``counter_edges``, ``seconds``;
* ``wrote`` — ``path`` of the written file;
* ``error`` — ``message``: the build failed (the command exits 1).
"""

from __future__ import annotations

import json
from collections.abc import Callable

#: Receives each record as the build goes.
Progress = Callable[[dict], None]
EVENTS = ("start", "planned", "replan", "built", "wrote", "error")


def describe(record: dict) -> str:
    """The terminal's line for a record."""
    event = record["event"]
    if event == "start":
        return (f"building the FSM from {record['moves']} moves ({record['counters']} counters), "
                f"{record['jobs']} job(s)")
    if event == "planned":
        return (f"  [{record['done']}/{record['total']}] {record['move']}: {record['states']} states in "
                f"{record['seconds']:.1f} s")
    if event == "replan":
        return f"  planning again with transit states into the untangled state: {', '.join(record['moves'])}"
    if event == "built":
        return (f"  {record['states']} states ({record['shared']} shared by several moves), {record['edges']} edges, "
                f"{record['counter_edges']} counter edges, {record['seconds']:.1f} s")
    if event == "wrote":
        return f"wrote {record['path']}"
    if event == "error":
        return f"topowrestle fsm build: {record['message']}"
    raise ValueError(f"unknown progress event {event!r}")


def encode(record: dict) -> str:
    """One JSON line (no newline) for ``--progress json``."""
    return json.dumps(record, ensure_ascii=False, allow_nan=False)


def decode(line: str) -> dict | None:
    """The record of one output line, or None when the line is not a record (a warning, a traceback)."""
    try:
        record = json.loads(line)
    except ValueError:
        return None
    return record if isinstance(record, dict) and record.get("event") in EVENTS else None
