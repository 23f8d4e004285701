"""The move library: built-in moves (``shared/moves``, read-only at run time) and user moves saved by the
posture editor (``Settings.user_dir``/moves).

Every way in is validated the same way: ``parse_draft`` checks a draft (placement + tangles) for the
live editor and for a save; ``MoveLibrary.save`` adds the name rules and writes the file atomically.

Names: ``[a-z][a-z0-9_]{0,47}`` (the move format's pattern, ``control/move_format.py``, which also
rules out path separators, ``..`` and hidden files), not the name of a built-in move (never
overwritten), and not an existing user move unless ``replace`` is asked for. Saves are serialised by
a lock and written to a temporary file in the same directory, fsynced and renamed over the target
(``os.replace``): a reader — the FSM rebuild, another save, a crash — sees the old file or the new
one, never a partial one.
"""

from __future__ import annotations

import json
import threading
from pathlib import Path

from topowrestle.body import Skeleton
from topowrestle.control.limits import WritheBound
from topowrestle.control.move_format import (
    MAX_DESCRIPTION_CHARS,
    MAX_DISPLAY_CHARS,
    MAX_NAME_CHARS,
    MOVE_FORMAT,
    NAME_PATTERN,
    WRITHE,
)
from topowrestle.control.moves import MOVES_DIR, Move, MoveError, load_moves, parse_move
from topowrestle.files import write_atomically
from topowrestle.fsm.relation import ENGAGE_DISTANCE

#: σ of eq. (7): each element of a tangle's writhe matrix is bounded by it, so a chain pair of
#: n1 × n2 segments reaches at most σ·n1·n2 of writhe.
SIGMA = WritheBound().sigma
#: Fields a saved move may have (``format`` optional): anything else is refused, not silently dropped.
MOVE_FIELDS = frozenset({"format", "name", "display_name", "description", "start", "tangles", "grips",
                         "designed_posture", "shape"})
DRAFT_FIELDS = frozenset({"start", "tangles", "grips", "designed_posture", "shape"})

#: HTTP status of each library error code (documented in shared/protocol.md §10).
ERROR_STATUS = {
    "invalid_name": 422,  # not [a-z][a-z0-9_]{0,47}: empty, too long, upper case, path separators, ".."
    "builtin_move": 409,  # the name of a built-in move: those are never overwritten
    "move_exists": 409,  # a user move of that name exists and replace was not asked for
    "invalid_move": 422,  # a field is missing, of the wrong type, not finite or out of range
    "library_full": 507,  # max_user_moves reached
    "too_large": 413,  # the request body is larger than MAX_BODY_BYTES
    "library_unavailable": 503,  # the user library directory cannot be written (permissions, disk full)
    "move_not_found": 404,  # no user move of that name (to delete)
}
#: Largest save request: a six-tangle move with grips, a full description and a designed posture of
#: every joint of both bodies is under 8 KiB.
MAX_BODY_BYTES = 16384


class LibraryError(Exception):
    """A refused save: ``code`` (a key of ``ERROR_STATUS``), its HTTP ``status`` and a message for people."""

    def __init__(self, code: str, message: str) -> None:
        super().__init__(message)
        self.code, self.message, self.status = code, message, ERROR_STATUS[code]


def writhe_limit(skeleton: Skeleton, attacker_chain: str, defender_chain: str) -> float:
    """The largest |writhe| a chain pair can reach under the σ bound (and the move format's bound)."""
    n1, n2 = len(skeleton.chains[attacker_chain]), len(skeleton.chains[defender_chain])
    return min(WRITHE[1], SIGMA * n1 * n2)


def parse_draft(data: object, skeleton: Skeleton, name: str = "draft", display_name: str = "Draft",
                description: str = "") -> Move:
    """A draft ``{"start": {relation, distance}, "tangles": [...]}`` (optionally ``grips``, a
    ``designed_posture`` and ``shape`` checks, as in a move file) as a ``Move``; ``MoveError`` saying
    which field is wrong otherwise. Besides the move format's rules (``parse_move``) a draft must start
    within the FSM's engage distance and ask each chain pair for a writhe it can reach."""
    if not isinstance(data, dict):
        raise MoveError("a draft must be an object with start and tangles")
    extra = sorted(set(data) - DRAFT_FIELDS)
    if extra:
        raise MoveError(f"unknown field {extra[0]!r}")
    move = parse_move({"format": MOVE_FORMAT, "name": name, "display_name": display_name,
                       "description": description, **data}, skeleton)
    if move.start.distance > ENGAGE_DISTANCE:
        raise MoveError(f"start.distance must be at most {ENGAGE_DISTANCE} m (the FSM's engage distance), "
                        f"got {move.start.distance}")
    for k, t in enumerate(move.tangles):
        limit = writhe_limit(skeleton, t.attacker_chain, t.defender_chain)
        if abs(t.writhe) > limit + 1e-9:
            raise MoveError(f"tangles[{k}].writhe must lie in [{-limit:g}, {limit:g}] for {t.attacker_chain} × "
                            f"{t.defender_chain} (σ = {SIGMA} per segment pair), got {t.writhe}")
    return move


def check_name(name: object) -> str:
    """``name`` if it is a valid new move name, else ``LibraryError("invalid_name")`` saying why."""
    if not isinstance(name, str) or not name:
        raise LibraryError("invalid_name", "the move needs a name (lower case letters, digits and _)")
    if "/" in name or "\\" in name or ".." in name or "\x00" in name:
        raise LibraryError("invalid_name", "a move name must not contain path separators or '..'")
    if len(name) > MAX_NAME_CHARS:
        raise LibraryError("invalid_name", f"a move name has at most {MAX_NAME_CHARS} characters, got {len(name)}")
    if not NAME_PATTERN.match(name):
        raise LibraryError("invalid_name", "a move name starts with a lower-case letter and has only lower-case "
                                           f"letters, digits and _ ({NAME_PATTERN.pattern}), got {name!r}")
    return name


class MoveLibrary:
    """Built-in and user moves. Thread-safe: saves hold a lock (HTTP handlers may run in threads)."""

    def __init__(self, skeleton: Skeleton, user_dir: Path, builtin_dir: Path = MOVES_DIR,
                 max_user_moves: int = 200) -> None:
        self.skeleton = skeleton
        self.builtin_dir = Path(builtin_dir)
        self.user_dir = Path(user_dir)
        self.max_user_moves = max_user_moves
        self._lock = threading.Lock()

    @property
    def dirs(self) -> tuple[Path, Path]:
        """(built-in, user) move directories, the order the FSM is built from."""
        return self.builtin_dir, self.user_dir

    def builtin_names(self) -> list[str]:
        return sorted(p.stem for p in self.builtin_dir.glob("*.json"))

    def user_names(self) -> list[str]:
        return sorted(p.stem for p in self.user_dir.glob("*.json")) if self.user_dir.is_dir() else []

    def user_moves(self) -> dict[str, Move]:
        """Every user move by name (validated as the FSM builder will read them)."""
        return load_moves(self.skeleton, self.user_dir) if self.user_dir.is_dir() else {}

    def validate(self, data: object) -> Move:
        """A move to save (the move file's fields) as a ``Move``; ``LibraryError`` otherwise."""
        if not isinstance(data, dict):
            raise LibraryError("invalid_move", "the move must be a JSON object")
        extra = sorted(set(data) - MOVE_FIELDS)
        if extra:
            raise LibraryError("invalid_move", f"a move has no field {extra[0]!r}")
        if data.get("format", MOVE_FORMAT) != MOVE_FORMAT:
            raise LibraryError("invalid_move", f"format must be {MOVE_FORMAT}")
        name = check_name(data.get("name"))
        display, description = data.get("display_name"), data.get("description", "")
        if not isinstance(description, str) or len(description) > MAX_DESCRIPTION_CHARS:
            raise LibraryError("invalid_move", f"description must be a string of at most {MAX_DESCRIPTION_CHARS} "
                                               "characters")
        if not isinstance(display, str) or not 0 < len(display.strip()) <= MAX_DISPLAY_CHARS \
                or not display.isprintable():
            raise LibraryError("invalid_move", f"display_name must be 1 to {MAX_DISPLAY_CHARS} printable characters")
        try:
            return parse_draft({k: data[k] for k in DRAFT_FIELDS if k in data}, self.skeleton, name, display,
                               description)
        except MoveError as exc:
            raise LibraryError("invalid_move", str(exc)) from None

    def save(self, data: object, replace: bool = False) -> Move:
        """Validate and write a user move; ``replace`` allows overwriting a *user* move of that name.

        Raises ``LibraryError``: invalid_name, invalid_move, builtin_move, move_exists, library_full."""
        move = self.validate(data)
        if move.name in self.builtin_names():
            raise LibraryError("builtin_move", f"{move.name!r} is a built-in move; choose another name")
        text = json.dumps(move.to_dict(), indent=2, ensure_ascii=False, allow_nan=False) + "\n"
        with self._lock:
            target = self.user_dir / f"{move.name}.json"
            if target.exists() and not replace:
                raise LibraryError("move_exists", f"there already is a user move {move.name!r} (save with replace "
                                                  "to overwrite it)")
            if not target.exists() and len(self.user_names()) >= self.max_user_moves:
                raise LibraryError("library_full", f"the user library holds {self.max_user_moves} moves already")
            try:
                self.user_dir.mkdir(parents=True, exist_ok=True)
                write_atomically(target, text)
            except OSError as exc:
                raise LibraryError("library_unavailable", f"the user move library cannot be written: "
                                                          f"{exc.strerror or exc}") from None
        return move


    def delete(self, name: object) -> str:
        """Remove the user move ``name`` (its name); built-in moves are never removed.

        Raises ``LibraryError``: invalid_name, builtin_move, move_not_found, library_unavailable. The FSM
        in use still offers the move until the next rebuild."""
        name = check_name(name)
        if name in self.builtin_names():
            raise LibraryError("builtin_move", f"{name!r} is a built-in move: only user moves can be deleted")
        with self._lock:
            try:
                (self.user_dir / f"{name}.json").unlink()
            except FileNotFoundError:
                raise LibraryError("move_not_found", f"there is no user move {name!r}") from None
            except OSError as exc:
                raise LibraryError("library_unavailable", f"the user move library cannot be written: "
                                                          f"{exc.strerror or exc}") from None
        return name
