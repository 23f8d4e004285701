"""The lobby's HTTP API for the whole cluster (registered before the single-process routes, which
they take the place of), plus ``GET /api/cluster`` and the placement target ``POST /api/cluster/matches``.

* ``POST /api/matches`` — placed on the least-loaded live process; the answer's ``ws`` is that
  process's absolute websocket URL (503 ``cluster_unavailable`` while Redis is down, 503
  ``cluster_full`` when no process can take it);
* ``GET /api/matches`` — open matches of every live process (each with its ``ws`` and ``process``);
* ``GET /api/matches/{id}`` — the match's status from whichever process runs it, with ``ws`` and
  ``process``; 404 ``match_not_found`` with a ``reason``: ``unknown`` or ``process_gone``;
* ``POST /api/cluster/matches`` — create the match on this very process (what placement calls; 503
  ``draining`` after ``SIGTERM``);
* ``GET /api/cluster`` — every live process: URLs, load, draining, its match ids.

This layer validates and forwards: placement, lookup and drain are ``ClusterNode``'s.
"""

# (no `from __future__ import annotations`: FastAPI reads the routes' body_model annotations at runtime)
from collections.abc import Awaitable, Callable
from typing import Any

from fastapi import FastAPI, HTTPException, Request
from pydantic import BaseModel

from topowrestle.cluster.directory import DirectoryUnavailableError
from topowrestle.cluster.node import ClusterNode, PlacementError
from topowrestle.match.errors import ErrorCode

#: Creates a match on this process from a validated body; the bot's websocket URL comes from the request.
CreateHere = Callable[[Request, Any], Awaitable[dict[str, Any]]]


def _unavailable(exc: DirectoryUnavailableError) -> HTTPException:
    return HTTPException(503, detail={"code": "cluster_unavailable",
                                      "message": f"the match directory cannot be reached ({exc})"})


def add_cluster_routes(app: FastAPI, node: ClusterNode, body_model: type[BaseModel], create_here: CreateHere) -> None:
    """Register the cluster routes on ``app`` (before its single-process lobby routes)."""
    game = node.game

    async def here(request: Request, body: BaseModel) -> dict[str, Any]:
        if node.draining:
            raise HTTPException(503, detail={"code": "draining",
                                             "message": "this process is draining: it takes no new matches"})
        return await node.local_answer(await create_here(request, body))

    @app.post("/api/matches", status_code=201)
    async def place_match(request: Request, body: body_model | None = None) -> dict:  # type: ignore[valid-type]
        checked = body or body_model()
        try:
            return await node.place(checked.model_dump(exclude_none=True), lambda: here(request, checked))
        except PlacementError as exc:
            raise HTTPException(exc.status, detail=exc.detail) from None

    @app.post("/api/cluster/matches", status_code=201, include_in_schema=False)
    async def create_match_here(request: Request, body: body_model | None = None) -> dict:  # type: ignore[valid-type]
        return await here(request, body or body_model())

    @app.get("/api/matches")
    async def list_matches() -> dict:
        try:
            return {"matches": await node.open_matches()}
        except DirectoryUnavailableError as exc:
            raise _unavailable(exc) from None

    @app.get("/api/matches/{match_id}")
    async def match_status(match_id: str) -> dict:
        runner = game.manager.get(match_id)
        if runner is not None:
            return {**await runner.status(), "ws": node.ws_url, "process": node.id}
        try:
            lookup = await node.find(match_id)
        except DirectoryUnavailableError as exc:
            raise _unavailable(exc) from None
        if lookup.process is not None:
            status = await node.peer_status(lookup)
            if status is not None:
                return status
            reason, message = "process_gone", f"the process running match {match_id!r} does not answer"
        elif lookup.reason == "process_gone":
            message = (f"match {match_id!r} ran on process {lookup.process_id}, which left the cluster "
                       "(stopped or failed): the match is gone")
            reason = lookup.reason
        else:
            reason, message = lookup.reason, f"there is no match {match_id!r}"
        raise HTTPException(404, detail={"code": ErrorCode.MATCH_NOT_FOUND.value, "message": message,
                                         "reason": reason})

    @app.get("/api/cluster")
    async def cluster() -> dict:
        try:
            return await node.overview()
        except DirectoryUnavailableError as exc:
            raise _unavailable(exc) from None
