"""Designed attacks (the paper's Fig. 4): a start placement and a set of tangles with target (w, c, d).

A move file is JSON under ``shared/moves/`` (format documented in ``shared/moves/README.md``)::

    {"format": 1, "name": "rear_choke", "display_name": "Rear-choke hold",
     "start": {"relation": "behind", "distance": 0.42},
     "tangles": [{"attacker": "right_arm", "defender": "neck_head",
                  "writhe": 0.8, "center": [0.1, 0.0], "density": 0.6}]}

``relation`` places the attacker relative to the defender's root frame: ``behind`` (same heading,
``distance`` metres back), ``front`` (facing it), ``left`` / ``right`` (at its side, facing it).

A move may instead carry a ``designed_posture`` (both wrestlers' keyframe, paper §4.3;
``topowrestle.control.postures``): its tangles then name only their chains and their goals are
measured on that posture.
"""

from __future__ import annotations

import json
import math
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from topowrestle import SHARED_DIR
from topowrestle.body import Skeleton
from topowrestle.control.postures import DesignedPosture, PostureError, parse_designed_posture, posture_goals
from topowrestle.control.tasks import Tangle

MOVES_DIR = SHARED_DIR / "moves"
MOVE_FORMAT = 1
NAME_PATTERN = re.compile(r"^[a-z][a-z0-9_]{0,47}$")
RELATIONS = ("behind", "front", "left", "right")


class MoveError(ValueError):
    """A move definition is invalid; the message says which field and why."""


@dataclass(frozen=True)
class Placement:
    """Where the attacker starts, relative to the defender's root frame."""

    relation: str
    distance: float

    def attacker_root(self, defender_xy: np.ndarray, defender_heading: float) -> tuple[float, float, float]:
        """World (x, y, heading) of the attacker's root for a defender at ``defender_xy``, facing
        ``defender_heading`` (rad)."""
        forward = np.array([math.cos(defender_heading), math.sin(defender_heading)])
        left = np.array([-forward[1], forward[0]])
        offset, turn = {
            "behind": (-forward, 0.0),
            "front": (forward, math.pi),
            "left": (left, -math.pi / 2),
            "right": (-left, math.pi / 2),
        }[self.relation]
        x, y = np.asarray(defender_xy, float) + self.distance * offset
        return float(x), float(y), float(defender_heading + turn)


@dataclass(frozen=True)
class Move:
    """A designed attack: ``tangles`` are the chain pairs it twists and their goal coordinates."""

    name: str
    display_name: str
    start: Placement
    tangles: tuple[Tangle, ...]
    description: str = ""
    #: The keyframe the tangles' goals were measured on (None: the goals were typed).
    designed_posture: DesignedPosture | None = None

    def to_dict(self) -> dict:
        if self.designed_posture is not None:  # the goals follow from the posture: only chains are written
            return {**self._typed_dict(), "designed_posture": self.designed_posture.to_dict(),
                    "tangles": [{"attacker": t.attacker_chain, "defender": t.defender_chain} for t in self.tangles]}
        return self._typed_dict()

    def _typed_dict(self) -> dict:
        return {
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
    if not isinstance(display, str) or not 0 < len(display.strip()) <= 40:
        raise MoveError("display_name must be a non-empty string of at most 40 characters")
    start = data.get("start")
    if not isinstance(start, dict) or start.get("relation") not in RELATIONS:
        raise MoveError(f"start.relation must be one of {RELATIONS}")
    placement = Placement(start["relation"], _number(start.get("distance"), "start.distance", 0.2, 1.5))
    raw_tangles = data.get("tangles")
    if not isinstance(raw_tangles, list) or not 1 <= len(raw_tangles) <= 6:
        raise MoveError("tangles must be a list of 1 to 6 tangles")
    designed = None
    if "designed_posture" in data:
        try:
            designed = parse_designed_posture(data["designed_posture"], skeleton)
        except PostureError as exc:
            raise MoveError(str(exc)) from exc
    checked: list[tuple[dict, tuple[str, str]]] = []
    for k, raw in enumerate(raw_tangles):
        where = f"tangles[{k}]"
        if not isinstance(raw, dict):
            raise MoveError(f"{where} must be an object")
        chains = (raw.get("attacker"), raw.get("defender"))
        for role, chain in zip(("attacker", "defender"), chains, strict=True):
            if chain not in skeleton.chains:
                raise MoveError(f"{where}.{role} must be one of {sorted(skeleton.chains)}, got {chain!r}")
        if chains in (c for _, c in checked):
            raise MoveError(f"{where} repeats the chain pair {chains}")
        if designed is not None and set(raw) & GOAL_KEYS:
            raise MoveError(f"{where}: with a designed_posture the goals come from the posture; give only "
                            f"attacker and defender, not {sorted(set(raw) & GOAL_KEYS)}")
        checked.append((raw, (str(chains[0]), str(chains[1]))))
    if designed is None:
        tangles = [_typed_tangle(raw, chains, f"tangles[{k}]") for k, (raw, chains) in enumerate(checked)]
    else:
        pairs = [chains for _, chains in checked]
        try:
            goals = posture_goals(skeleton, designed, pairs)
        except PostureError as exc:
            raise MoveError(str(exc)) from exc
        tangles = [Tangle(a, d, g.writhe, g.center, g.density) for (a, d), g in zip(pairs, goals, strict=True)]
    description = data.get("description", "")
    if not isinstance(description, str):
        raise MoveError("description must be a string")
    return Move(name, display.strip(), placement, tuple(tangles), description, designed)


#: A tangle's typed goal fields (absent when a designed posture gives the goals).
GOAL_KEYS = {"writhe", "center", "density"}


def _typed_tangle(raw: dict, chains: tuple[str, str], where: str) -> Tangle:
    center = raw.get("center")
    if not isinstance(center, list | tuple) or len(center) != 2:
        raise MoveError(f"{where}.center must be two numbers")
    return Tangle(
        chains[0], chains[1],
        _number(raw.get("writhe"), f"{where}.writhe", -3.0, 3.0),
        (_number(center[0], f"{where}.center[0]", -0.5, 0.5), _number(center[1], f"{where}.center[1]", -0.5, 0.5)),
        _number(raw.get("density"), f"{where}.density", -math.pi / 4, math.pi / 4),
    )


def load_move(path: Path, skeleton: Skeleton, match_name: bool = True) -> Move:
    """Load and validate one move file; the file's stem must equal the move's name (a library's rule;
    ``match_name=False`` for a variant tried from anywhere, ``topowrestle sim --move PATH``)."""
    try:
        data = json.loads(Path(path).read_text())
    except (OSError, json.JSONDecodeError, UnicodeDecodeError, RecursionError) as exc:
        raise MoveError(f"cannot read move {path}: {exc}") from exc
    try:
        move = parse_move(data, skeleton)
    except MoveError as exc:
        raise MoveError(f"{path}: {exc}") from exc
    if match_name and move.name != Path(path).stem:
        raise MoveError(f"{path}: the file name must be {move.name}.json")
    return move


def load_moves(skeleton: Skeleton, directory: Path | None = None) -> dict[str, Move]:
    """Every move in ``directory`` (default ``shared/moves``), by name, sorted by name."""
    directory = Path(directory) if directory is not None else MOVES_DIR
    return {m.name: m for m in (load_move(p, skeleton) for p in sorted(directory.glob("*.json")))}
