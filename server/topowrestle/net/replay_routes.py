"""The replay HTTP API (``shared/protocol.md`` §11): list, one replay, its frames (streamed), its
thumbnail, and the operator's delete. Thin: validation and status codes here, the work in
``topowrestle.replay``."""

from __future__ import annotations

import asyncio
import hmac

from fastapi import FastAPI, Header, HTTPException, Query
from fastapi.responses import Response, StreamingResponse

from topowrestle.replay import Quantiser
from topowrestle.replay.views import detail_payload, frame_stream, summary_payload

#: Largest page of ``GET /api/replays``.
MAX_PAGE = 100
#: Replay ids are SQLite row ids: positive 63-bit integers.
MAX_ID = 2**63 - 1


def _not_found(replay_id: int) -> HTTPException:
    return HTTPException(404, detail={"code": "replay_not_found", "message": f"there is no replay {replay_id}"})


def _disabled() -> HTTPException:
    return HTTPException(404, detail={"code": "replays_disabled",
                                      "message": "this server does not record replays (replay_enabled is off)"})


def _replay_id(text: str) -> int:
    """A path's replay id: a positive decimal integer, else a 422 ``bad_replay_id``."""
    if not (text.isascii() and text.isdigit()) or not 1 <= int(text) <= MAX_ID:
        raise HTTPException(422, detail={"code": "bad_replay_id",
                                         "message": f"a replay id is a positive integer, got {text[:40]!r}"})
    return int(text)


def add_replay_routes(app: FastAPI, game) -> None:
    """Add the replay routes to ``app`` for the ``GameServer`` ``game``."""
    skeleton = game.logic.skeleton
    quantiser = Quantiser(skeleton.dof_names)

    def store():
        if game.replays is None:
            raise _disabled()
        return game.replays

    def row_of(text: str) -> dict:
        replay_id = _replay_id(text)
        row = store().get(replay_id)
        if row is None:
            raise _not_found(replay_id)
        return row

    @app.get("/api/replays")
    def list_replays(limit: int = Query(20, ge=1, le=MAX_PAGE, description="replays per page"),
                     before: int | None = Query(None, ge=1, le=MAX_ID,
                                                description="the previous page's next_before cursor"),
                     match: str | None = Query(None, max_length=64, description="only this match's replays")) -> dict:
        rows, cursor = store().page(limit, before, match)
        return {"replays": [summary_payload(r) for r in rows], "next_before": cursor}

    @app.get("/api/replays/{replay_id}")
    def get_replay(replay_id: str) -> dict:
        return detail_payload(store(), row_of(replay_id))

    @app.get("/api/replays/{replay_id}/frames")
    def get_frames(replay_id: str) -> StreamingResponse:
        row = row_of(replay_id)
        return StreamingResponse(frame_stream(store(), skeleton, quantiser, row), media_type="application/msgpack",
                                 headers={"cache-control": "no-store"})

    @app.get("/api/replays/{replay_id}/thumbnail.png")
    async def get_thumbnail(replay_id: str) -> Response:
        row = await asyncio.to_thread(row_of, replay_id)
        assert game.thumbnails is not None  # (made with the store)
        png = await game.thumbnails.png(row)
        if png is None:
            raise HTTPException(404, detail={"code": "no_frames", "message": f"replay {row['id']} has no frames yet"})
        # A running replay's highlight may still change; a finished one's never does.
        cache = "max-age=86400" if row["status"] != "running" else "no-store"
        return Response(png, media_type="image/png", headers={"cache-control": cache})

    @app.delete("/api/replays/{replay_id}")
    def delete_replay(replay_id: str, authorization: str | None = Header(None)) -> dict:
        token = game.settings.replay_operator_token
        if not token:
            raise HTTPException(403, detail={"code": "delete_disabled", "message": "deleting replays is disabled: "
                                                                                   "no replay_operator_token is set"})
        scheme, _, given = (authorization or "").partition(" ")
        if scheme.lower() != "bearer" or not hmac.compare_digest(given.strip().encode(), token.encode()):
            raise HTTPException(401, detail={"code": "bad_operator_token",
                                             "message": "DELETE needs 'Authorization: Bearer <replay_operator_token>'"},
                                headers={"WWW-Authenticate": "Bearer"})
        row = row_of(replay_id)
        if row["status"] == "running":
            raise HTTPException(409, detail={"code": "replay_running",
                                             "message": f"replay {row['id']} is still being recorded"})
        if not store().delete(row["id"]):
            raise _not_found(row["id"])
        return {"deleted": row["id"]}
