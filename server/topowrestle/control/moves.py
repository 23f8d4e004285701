"""Designed attacks (the paper's Fig. 4): a start placement and a set of tangles with target (w, c, d).

A move file is JSON under ``shared/moves/`` (format documented in ``shared/moves/README.md``)::

    {"format": 1, "name": "rear_choke", "display_name": "Rear-choke hold",
     "start": {"relation": "behind", "distance": 0.42},
     "tangles": [{"attacker": "right_arm", "defender": "neck_head",
                  "writhe": 0.8, "center": [0.1, 0.0], "density": 0.6}]}

``relation`` places the attacker relative to the defender's root frame: ``behind`` (same heading,
``distance`` metres back), ``front`` (facing it), ``left`` / ``right`` (at its side, facing it) — the
table is ``control/placement.py``. Every range and name rule is ``control/move_format.py``'s.
``"counter": true`` marks a move the defender launches mid-attack (an FSM counter, docs/fsm.md).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

from topowrestle import SHARED_DIR
from topowrestle.body import Skeleton
from topowrestle.control.move_format import (
    CENTER,
    DENSITY,
    DISTANCE,
    MAX_DISPLAY_CHARS,
    MOVE_FORMAT,
    NAME_PATTERN,
    RELATIONS,
    TANGLES,
    WRITHE,
)
from topowrestle.control.placement import Placement
from topowrestle.control.tasks import Tangle

MOVES_DIR = SHARED_DIR / "moves"


class MoveError(ValueError):
    """A move definition is invalid; the message says which field and why."""


@dataclass(frozen=True)
class Move:
    """A designed attack: ``tangles`` are the chain pairs it twists and their goal coordinates."""

    name: str
    display_name: str
    start: Placement
    tangles: tuple[Tangle, ...]
    description: str = ""
    counter: bool = False  # launched by the defender mid-attack only (an FSM counter)

    def to_dict(self) -> dict:
        """The move file's fields (``counter`` only when true)."""
        data = {
            "format": MOVE_FORMAT,
            "name": self.name,
            "display_name": self.display_name,
            "description": self.description,
            "start": {"relation": self.start.relation, "distance": self.start.distance},
            "tangles": [
                {"attacker": t.attacker_chain, "defender": t.defender_chain, "writhe": t.writhe,
                 "center": list(t.center), "density": t.density}
                for t in self.tangles
            ],
        }
        if self.counter:
            data["counter"] = True
        return data


def _number(value, field: str, lo: float, hi: float) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise MoveError(f"{field} must be a finite number, got {value!r}")
    if not lo <= value <= hi:
        raise MoveError(f"{field} must lie in [{lo}, {hi}], got {value}")
    return float(value)


def parse_move(data: dict, skeleton: Skeleton) -> Move:
    """Validate a move definition (a decoded JSON object) against the skeleton's chains."""
    if not isinstance(data, dict):
        raise MoveError("a move must be a JSON object")
    if data.get("format") != MOVE_FORMAT:
        raise MoveError(f"format must be {MOVE_FORMAT}, got {data.get('format')!r}")
    name = data.get("name")
    if not isinstance(name, str) or not NAME_PATTERN.match(name):
        raise MoveError(f"name must match {NAME_PATTERN.pattern} (lower case, digits, _), got {name!r}")
    display = data.get("display_name")
    if not isinstance(display, str) or not 0 < len(display.strip()) <= MAX_DISPLAY_CHARS:
        raise MoveError(f"display_name must be a non-empty string of at most {MAX_DISPLAY_CHARS} characters")
    start = data.get("start")
    if not isinstance(start, dict) or start.get("relation") not in RELATIONS:
        raise MoveError(f"start.relation must be one of {RELATIONS}")
    placement = Placement(start["relation"], _number(start.get("distance"), "start.distance", *DISTANCE))
    raw_tangles = data.get("tangles")
    if not isinstance(raw_tangles, list) or not TANGLES[0] <= len(raw_tangles) <= TANGLES[1]:
        raise MoveError(f"tangles must be a list of {TANGLES[0]} to {TANGLES[1]} tangles")
    tangles, seen = [], set()
    for k, raw in enumerate(raw_tangles):
        where = f"tangles[{k}]"
        if not isinstance(raw, dict):
            raise MoveError(f"{where} must be an object")
        pair = (raw.get("attacker"), raw.get("defender"))
        for role, chain in zip(("attacker", "defender"), pair, strict=True):
            if chain not in skeleton.chains:
                raise MoveError(f"{where}.{role} must be one of {sorted(skeleton.chains)}, got {chain!r}")
        chains = (str(pair[0]), str(pair[1]))  # (chain names: strings)
        if chains in seen:
            raise MoveError(f"{where} repeats the chain pair {chains}")
        seen.add(chains)
        center = raw.get("center")
        if not isinstance(center, list | tuple) or len(center) != 2:
            raise MoveError(f"{where}.center must be two numbers")
        tangles.append(Tangle(
            chains[0], chains[1],
            _number(raw.get("writhe"), f"{where}.writhe", *WRITHE),
            (_number(center[0], f"{where}.center[0]", *CENTER), _number(center[1], f"{where}.center[1]", *CENTER)),
            _number(raw.get("density"), f"{where}.density", *DENSITY),
        ))
    description = data.get("description", "")
    if not isinstance(description, str):
        raise MoveError("description must be a string")
    counter = data.get("counter", False)
    if not isinstance(counter, bool):
        raise MoveError(f"counter must be true or false, got {counter!r}")
    return Move(name, display.strip(), placement, tuple(tangles), description, counter)


def load_move(path: Path, skeleton: Skeleton) -> Move:
    """Load and validate one move file; the file's stem must equal the move's name."""
    try:
        data = json.loads(Path(path).read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise MoveError(f"cannot read move {path}: {exc}") from exc
    move = parse_move(data, skeleton)
    if move.name != Path(path).stem:
        raise MoveError(f"{path}: the file name must be {move.name}.json")
    return move


def load_moves(skeleton: Skeleton, directory: Path | None = None) -> dict[str, Move]:
    """Every move in ``directory`` (default ``shared/moves``), by name, sorted by name."""
    directory = Path(directory) if directory is not None else MOVES_DIR
    return {m.name: m for m in (load_move(p, skeleton) for p in sorted(directory.glob("*.json")))}
