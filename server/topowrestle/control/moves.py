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


A move may instead carry a ``designed_posture`` (both wrestlers' keyframe, paper §4.3;
``topowrestle.control.postures``): its tangles then name only their chains and their goals are
measured on that posture.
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
from topowrestle.control.postures import DesignedPosture, PostureError, parse_designed_posture, posture_goals
from topowrestle.control.shapes import ShapeCheck, ShapeError, parse_shape
from topowrestle.control.tasks import Grip, Tangle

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
    grips: tuple[Grip, ...] = ()  # contacts tracked beside the tangles (``GripTask``)
    #: The keyframe the tangles' goals were measured on (None: the goals were typed).
    designed_posture: DesignedPosture | None = None
    #: Geometric checks of what the hold must look like (``control/shapes.py``); () when the file has none.
    shape: tuple[ShapeCheck, ...] = ()

    def to_dict(self) -> dict:
        """The move file's fields (``counter`` only when true; with a designed posture the tangles name
        only their chains: the goals follow from the posture)."""
        data = self._typed_dict()
        if self.designed_posture is not None:
            data["designed_posture"] = self.designed_posture.to_dict()
            data["tangles"] = [{"attacker": t.attacker_chain, "defender": t.defender_chain} for t in self.tangles]
        return data

    def _typed_dict(self) -> dict:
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
            **({"grips": [_grip_dict(g) for g in self.grips]} if self.grips else {}),
            **({"shape": [c.to_dict() for c in self.shape]} if self.shape else {}),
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
        pair = (raw.get("attacker"), raw.get("defender"))
        for role, chain in zip(("attacker", "defender"), pair, strict=True):
            if not isinstance(chain, str) or chain not in skeleton.chains:
                raise MoveError(f"{where}.{role} must be one of {sorted(skeleton.chains)}, got {chain!r}")
        chains = (str(pair[0]), str(pair[1]))  # (chain names: strings)
        if chains in (c for _, c in checked):
            raise MoveError(f"{where} repeats the chain pair {chains}")
        if designed is not None and set(raw) & GOAL_KEYS:
            raise MoveError(f"{where}: with a designed_posture the goals come from the posture; give only "
                            f"attacker and defender, not {sorted(set(raw) & GOAL_KEYS)}")
        checked.append((raw, chains))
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
    counter = data.get("counter", False)
    if not isinstance(counter, bool):
        raise MoveError(f"counter must be true or false, got {counter!r}")
    try:
        shape = parse_shape(data.get("shape", []))
    except ShapeError as exc:
        raise MoveError(str(exc)) from exc
    return Move(name, display.strip(), placement, tuple(tangles), description, counter,
                _parse_grips(data, skeleton), designed, shape)


MAX_GRIPS = 4
GRIP_OFFSET = 0.3  # metres, per coordinate


def _grip_dict(grip: Grip) -> dict:
    if grip.own:
        return {"hand": grip.hand, "to": {"attacker": grip.target}}
    return {"hand": grip.hand, "to": {"defender": grip.target, "fraction": grip.fraction, "offset": list(grip.offset)}}


def _parse_grips(data: dict, skeleton: Skeleton) -> tuple[Grip, ...]:
    """The optional ``grips`` list (format in ``shared/moves/README.md``, "Grips")."""
    raw_grips = data.get("grips", [])
    effectors = sorted(skeleton.end_effectors)
    if not isinstance(raw_grips, list) or len(raw_grips) > MAX_GRIPS:
        raise MoveError(f"grips must be a list of at most {MAX_GRIPS} grips")
    grips: list[Grip] = []
    for k, raw in enumerate(raw_grips):
        where = f"grips[{k}]"
        if not isinstance(raw, dict) or not isinstance(raw.get("to"), dict):
            raise MoveError(f'{where} must be an object {{"hand": ..., "to": {{...}}}}')
        hand, to = raw.get("hand"), raw["to"]
        if not isinstance(hand, str) or hand not in skeleton.end_effectors:
            raise MoveError(f"{where}.hand must be one of {effectors}, got {hand!r}")
        if any(g.hand == hand for g in grips):
            raise MoveError(f"{where}: {hand} already grips")
        if ("attacker" in to) == ("defender" in to):
            raise MoveError(f'{where}.to must name exactly one of "defender" (a segment) or "attacker" '
                            "(an end effector)")
        if "attacker" in to:
            other = to["attacker"]
            if not isinstance(other, str) or other not in skeleton.end_effectors or other == hand:
                raise MoveError(f"{where}.to.attacker must be one of {effectors} other than {hand}, got {other!r}")
            grips.append(Grip(hand, other, own=True))
            continue
        segment = to["defender"]
        if not isinstance(segment, str) or segment not in skeleton.segment_index:
            raise MoveError(f"{where}.to.defender must be one of the segments {sorted(skeleton.segment_index)}, "
                            f"got {segment!r}")
        fraction = _number(to.get("fraction", 0.5), f"{where}.to.fraction", 0.0, 1.0)
        offset = to.get("offset", [0.0, 0.0, 0.0])
        if not isinstance(offset, list | tuple) or len(offset) != 3:
            raise MoveError(f"{where}.to.offset must be three numbers (metres, in the segment's frame)")
        x, y, z = (_number(v, f"{where}.to.offset[{c}]", -GRIP_OFFSET, GRIP_OFFSET) for c, v in enumerate(offset))
        grips.append(Grip(hand, segment, fraction, (x, y, z)))
    return tuple(grips)


#: A tangle's typed goal fields (absent when a designed posture gives the goals).
GOAL_KEYS = {"writhe", "center", "density"}


def _typed_tangle(raw: dict, chains: tuple[str, str], where: str) -> Tangle:
    center = raw.get("center")
    if not isinstance(center, list | tuple) or len(center) != 2:
        raise MoveError(f"{where}.center must be two numbers")
    return Tangle(
        chains[0], chains[1],
        _number(raw.get("writhe"), f"{where}.writhe", *WRITHE),
        (_number(center[0], f"{where}.center[0]", *CENTER), _number(center[1], f"{where}.center[1]", *CENTER)),
        _number(raw.get("density"), f"{where}.density", *DENSITY),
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
