"""The built FSM on disk: ``shared/fsm.json``, versioned, stamped with what it was built from.

Format (``"format": "topowrestle-fsm"``, ``"version": 1``), one JSON object::

    {"format": "topowrestle-fsm", "version": 1,
     "sources": {"skeleton": sha256 of shared/skeleton.json, "moves": {name: sha256 of the move file}},
     "threshold": 0.5, "engage_distance": 0.9, "dof_names": [...],
     "routes": [{"name": "head-left_hand", "segments": [names...], "signs": [±1...]}, ...],   # 10
     "moves": {name: {"move": <the move file's fields>, "counter": bool}},
     "nodes": [{"id", "relation", "kind", "tangles": [labels], "members": {move: [tangle indices]},
                "designed_for": [moves], "move", "base", "toward" (transit states only),
                "q_att": [dof], "q_def": [dof], "tangle_list": [100]}, ...],
     "edges": [{"from", "to", "move", "kind": "attack" | "counter", "targets": [tangle indices of move],
                "distance": L∞ between the two nodes' tangle lists}, ...]}

Tangle lists are row-major over (attacker route, defender route) in ``routes`` order. Floats are
rounded to 6 decimals (1 µm, 1 µrad), so a rebuild from the same sources gives the same bytes. A file
whose ``sources`` do not match the files now on disk is stale: ``read_fsm`` refuses it.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Sequence
from pathlib import Path
from typing import Protocol

from topowrestle import SHARED_DIR
from topowrestle.body import DEFAULT_SKELETON_PATH, Skeleton
from topowrestle.control.moves import MOVES_DIR, Move
from topowrestle.files import write_atomically
from topowrestle.fsm.plan import THRESHOLD
from topowrestle.fsm.relation import ENGAGE_DISTANCE
from topowrestle.fsm.routes import skeleton_routes


class BuiltGraph(Protocol):
    """What ``document`` reads of the builder's graph (``fsm.build.Graph``; named structurally so that
    this module, which the builder imports, does not import it back)."""

    nodes: dict
    edges: dict


FSM_FORMAT = "topowrestle-fsm"
FSM_VERSION = 1
DEFAULT_FSM_PATH = SHARED_DIR / "fsm.json"
DIGITS = 6


class FsmError(ValueError):
    """The FSM file is missing, malformed, of another version, or stale (its sources changed)."""


def _sha256(path: Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


#: One moves directory, or several (the built-in ``shared/moves`` and a user library): their files together.
MovesDirs = Path | str | Sequence[Path | str] | None


def moves_dirs(moves_dir: MovesDirs = None) -> tuple[Path, ...]:
    """``moves_dir`` as a tuple of directories (None: ``shared/moves`` alone)."""
    if moves_dir is None:
        return (MOVES_DIR,)
    if isinstance(moves_dir, str | Path):
        return (Path(moves_dir),)
    return tuple(Path(d) for d in moves_dir)


def move_files(moves_dir: MovesDirs = None) -> dict[str, Path]:
    """Every move file of the directories by move name (= file stem), sorted by name. A name found in two
    directories is an ``FsmError``: the FSM would not know which one it was built from."""
    found: dict[str, Path] = {}
    for directory in moves_dirs(moves_dir):
        for path in sorted(directory.glob("*.json")):
            if path.stem in found:
                raise FsmError(f"the move {path.stem!r} is defined twice: {found[path.stem]} and {path}")
            found[path.stem] = path
    return dict(sorted(found.items()))


def source_hashes(skeleton_path: Path | None = None, moves_dir: MovesDirs = None) -> dict:
    """SHA-256 of the skeleton file and of every move file (by move name = file stem) of ``moves_dir``."""
    skeleton_path = Path(skeleton_path or DEFAULT_SKELETON_PATH)
    return {"skeleton": _sha256(skeleton_path),
            "moves": {name: _sha256(p) for name, p in move_files(moves_dir).items()}}


def counter_flags(moves_dir: MovesDirs, moves: dict[str, Move]) -> set[str]:
    """Names of the moves whose file says ``"counter": true`` (an FSM-only field ``parse_move`` ignores)."""
    flagged = set()
    files = move_files(moves_dir)
    for name in moves:
        value = json.loads(files[name].read_text()).get("counter", False)
        if not isinstance(value, bool):
            raise FsmError(f"{name}.json: counter must be true or false, got {value!r}")
        if value:
            flagged.add(name)
    return flagged


def _round(values) -> list[float]:
    return [round(float(v), DIGITS) + 0.0 for v in values]  # + 0.0 turns −0.0 into 0.0


def document(skeleton: Skeleton, moves: dict[str, Move], counters: set[str], graph: BuiltGraph, sources: dict) -> dict:
    """The file's JSON object from a built graph."""
    nodes = []
    for node in graph.nodes.values():
        item = {"id": node.id, "relation": node.relation, "kind": node.kind, "tangles": list(node.tangles),
                "members": {m: list(s) for m, s in node.members.items()}, "designed_for": node.designed_for}
        if node.kind == "transit":
            item.update(move=node.move, base=node.base, toward=node.toward)
        posture = node.state.posture
        item.update(q_att=_round(posture.q_att), q_def=_round(posture.q_def), tangle_list=_round(node.state.L))
        nodes.append(item)
    edges = [{"from": e.source, "to": e.target, "move": e.move, "kind": e.kind, "targets": list(e.targets),
              "distance": round(e.distance, DIGITS)} for e in graph.edges.values()]
    return {
        "format": FSM_FORMAT, "version": FSM_VERSION, "sources": sources, "threshold": THRESHOLD,
        "engage_distance": ENGAGE_DISTANCE, "dof_names": list(skeleton.dof_names),
        "routes": [{"name": r.name, "segments": [skeleton.segment_names[s] for s in r.segments], "signs": list(r.signs)}
                   for r in skeleton_routes(skeleton)],
        "moves": {name: {"move": moves[name].to_dict(), "counter": name in counters} for name in sorted(moves)},
        "nodes": nodes, "edges": edges,
    }


def write_fsm(doc: dict, path: Path | None = None) -> Path:
    """Write the document: the header pretty-printed, one line per node and per edge (readable diffs).

    Atomic: written to a temporary file beside ``path`` and renamed over it, so a server loading the
    FSM while it is rebuilt reads the old file or the new one, never half of one."""
    path = Path(path or DEFAULT_FSM_PATH)
    head = {k: v for k, v in doc.items() if k not in ("nodes", "edges")}
    lines = json.dumps(head, indent=1, ensure_ascii=False)[:-2]  # reopen the object after its last member
    body = [lines + ",", ' "nodes": [']
    body.append(",\n".join("  " + json.dumps(n, ensure_ascii=False) for n in doc["nodes"]))
    body.append(' ],\n "edges": [')
    body.append(",\n".join("  " + json.dumps(e, ensure_ascii=False) for e in doc["edges"]))
    body.append(" ]\n}\n")
    write_atomically(path, "\n".join(body))
    return path


def read_fsm(path: Path | None = None, skeleton_path: Path | None = None, moves_dir: MovesDirs = None,
             check_sources: bool = True) -> dict:
    """Load and validate the file; FsmError if it is missing, malformed, another version or stale (its
    sources differ from the skeleton and the move files of ``moves_dir``, one directory or several)."""
    path = Path(path or DEFAULT_FSM_PATH)
    hint = "run `topowrestle fsm build` (or `make setup`)"
    try:
        doc = json.loads(path.read_text())
    except FileNotFoundError:
        raise FsmError(f"{path} does not exist: {hint}") from None
    except (OSError, json.JSONDecodeError) as exc:
        raise FsmError(f"cannot read {path}: {exc}") from exc
    if not isinstance(doc, dict) or doc.get("format") != FSM_FORMAT:
        raise FsmError(f"{path} is not a topowrestle FSM file")
    if doc.get("version") != FSM_VERSION:
        raise FsmError(f"{path} has version {doc.get('version')!r}, this code reads {FSM_VERSION}: {hint}")
    for key in ("sources", "routes", "moves", "nodes", "edges"):
        if key not in doc:
            raise FsmError(f"{path} is malformed: no {key!r}")
    if check_sources:
        now = source_hashes(skeleton_path, moves_dir)
        if doc["sources"] != now:
            changed = sorted({*now["moves"], *doc["sources"].get("moves", {})} - {
                name for name, sha in now["moves"].items() if doc["sources"].get("moves", {}).get(name) == sha})
            if now["skeleton"] != doc["sources"].get("skeleton"):
                changed.insert(0, "skeleton.json")
            raise FsmError(f"{path} is stale (changed since it was built: {', '.join(changed)}): {hint}")
    return doc
