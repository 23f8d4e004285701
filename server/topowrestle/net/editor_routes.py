"""HTTP routes and the websocket of the posture editor (shared/protocol.md §10).

* ``GET /api/editor`` — the move format, chains, relations, slider ranges, rates (as
  ``editor_welcome``), the built-in and user move names, the moves offered now and the latest rebuild job;
* ``GET /api/moves/format`` — the move format alone (``control.move_format.spec``);
* ``GET /api/editor/moves`` — the user moves; ``POST /api/editor/moves`` — save one (``MoveLibrary``);
* ``POST /api/editor/rebuild`` — start the FSM rebuild (202 + job; 409 while one runs);
  ``GET /api/editor/rebuild`` (latest job) and ``GET /api/editor/rebuild/{id}`` — poll it;
* ``WS /ws/editor`` — ``EditorSession``.

Errors answer ``{"detail": {"code", "message"}}`` like the lobby API. Nothing here touches a running
match: saves write user files, a rebuild swaps the logic of *new* matches only.
"""

from __future__ import annotations

import asyncio
import json

from fastapi import FastAPI, HTTPException, Request, WebSocket

from topowrestle.control import move_format
from topowrestle.editor.library import ERROR_STATUS, MAX_BODY_BYTES, LibraryError
from topowrestle.editor.rebuild import RebuildError
from topowrestle.net.base import serve_capped
from topowrestle.net.editor import EDITOR_WS_PATH, EditorSession, editor_info
from topowrestle.net.server import GameServer

SAVE_FIELDS = frozenset({"move", "replace"})
#: Every ``detail.code`` these routes answer with (documented in shared/protocol.md §10).
HTTP_CODES = (*ERROR_STATUS, "rebuild_running", "job_not_found")


def _refuse(status: int, code: str, message: str, **extra) -> HTTPException:
    return HTTPException(status, detail={"code": code, "message": message, **extra})


async def _save_body(request: Request) -> tuple[object, bool]:
    """(move, replace) from a save request's JSON body; ``LibraryError`` for anything else."""
    raw = await request.body()
    if len(raw) > MAX_BODY_BYTES:
        raise LibraryError("too_large", f"a save request is at most {MAX_BODY_BYTES} bytes, got {len(raw)}")
    try:
        body = json.loads(raw)
    except (ValueError, UnicodeDecodeError, RecursionError):  # (RecursionError: nested a thousand deep)
        raise LibraryError("invalid_move", "the request body must be JSON: {\"move\": {...}}") from None
    if not isinstance(body, dict) or "move" not in body:
        raise LibraryError("invalid_move", "the request body must be {\"move\": {...}, \"replace\": false}")
    extra = sorted(set(body) - SAVE_FIELDS)
    if extra:
        raise LibraryError("invalid_move", f"the request has no field {extra[0]!r}")
    replace = body.get("replace", False)
    if not isinstance(replace, bool):
        raise LibraryError("invalid_move", "replace must be true or false")
    return body["move"], replace


def add_editor_routes(app: FastAPI, game: GameServer) -> None:
    """Register the editor's routes on ``app``."""
    library, rebuilder = game.library, game.rebuilder

    def offered() -> list[str]:
        return [entry["name"] for entry in game.logic.catalogue]

    @app.get("/api/editor")
    def editor() -> dict:
        latest = rebuilder.latest
        return {**editor_info(game.settings, game.logic.skeleton), "builtin": library.builtin_names(),
                "user": library.user_names(), "offered": offered(), "fsm": game.logic.offers is not None,
                "rebuild": latest.as_dict() if latest is not None else None}

    @app.get("/api/moves/format")
    def moves_format() -> dict:
        return move_format.spec(game.logic.skeleton)

    @app.get("/api/editor/moves")
    def user_moves() -> dict:
        try:
            moves = library.user_moves()
        except ValueError as exc:  # a hand-edited file that does not parse: say which
            raise _refuse(500, "invalid_move", str(exc)) from None
        return {"moves": [m.to_dict() for m in moves.values()], "offered": offered()}

    @app.post("/api/editor/moves", status_code=201)
    async def save_move(request: Request) -> dict:
        try:
            data, replace = await _save_body(request)
            # In a thread: the save fsyncs, and its lock may be held by a concurrent save.
            move = await asyncio.to_thread(library.save, data, replace)
        except LibraryError as exc:
            raise _refuse(exc.status, exc.code, exc.message) from None
        return {"move": move.to_dict(), "offered": move.name in offered(), "rebuild_needed": True}

    @app.delete("/api/editor/moves/{name}")
    async def delete_move(name: str) -> dict:
        try:
            deleted = await asyncio.to_thread(library.delete, name)
        except LibraryError as exc:
            raise _refuse(exc.status, exc.code, exc.message) from None
        return {"deleted": deleted, "offered": deleted in offered(), "rebuild_needed": True}

    @app.post("/api/editor/rebuild", status_code=202)
    async def start_rebuild() -> dict:
        try:
            job = rebuilder.start()
        except RebuildError as exc:
            raise _refuse(exc.status, exc.code, exc.message,
                          job=exc.job.as_dict() if exc.job is not None else None) from None
        return {"job": job.as_dict()}

    @app.get("/api/editor/rebuild")
    def latest_rebuild() -> dict:
        return {"job": rebuilder.latest.as_dict() if rebuilder.latest is not None else None}

    @app.get("/api/editor/rebuild/{job_id}")
    def rebuild_status(job_id: str) -> dict:
        job = rebuilder.jobs.get(job_id)
        if job is None:
            raise _refuse(404, "job_not_found", f"there is no rebuild job {job_id!r}")
        return {"job": job.as_dict()}

    @app.websocket(EDITOR_WS_PATH)
    async def editor_socket(ws: WebSocket) -> None:
        await serve_capped(ws, game.editor_sessions, game.metrics, "too many editor sessions",
                           lambda: EditorSession(ws, game.settings, game.metrics, game.editor).run())

