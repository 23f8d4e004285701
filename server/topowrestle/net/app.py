"""The FastAPI application: web client, lobby HTTP API, the ``/ws`` endpoint, health and metrics.

Routes (details in ``shared/protocol.md``):

* ``POST /api/matches`` — create a match (optionally with a server-hosted bot in one seat) → its id,
  the websocket path and join links for both seats and for spectators;
* ``GET /api/matches`` — open matches (a seat free); ``GET /api/matches/{id}`` — one match's status;
* ``GET /api/skeleton``, ``GET /api/moves`` — the data the client renders;
* ``GET /healthz``; ``GET /metrics`` (Prometheus text); ``WS /ws`` — players and spectators;
* the posture editor: ``GET /api/editor``, ``GET|POST /api/editor/moves`` (save a user move),
  ``POST /api/editor/rebuild`` and ``GET /api/editor/rebuild[/{id}]`` (the FSM rebuild job),
  ``WS /ws/editor`` (live solve of a draft);
* ``/`` — the built web client (``client_web/dist``) or a placeholder page.

This layer validates and forwards; rules live in ``topowrestle.match``.
"""

from __future__ import annotations

import contextlib
import socket
import sys

from fastapi import FastAPI, HTTPException, Request, WebSocket
from fastapi.responses import FileResponse, JSONResponse, PlainTextResponse
from fastapi.staticfiles import StaticFiles
from pydantic import BaseModel, ConfigDict, Field

from topowrestle import REPO_ROOT, __version__
from topowrestle.bots.brains import BotKind
from topowrestle.cluster.options import ClusterOptions
from topowrestle.match.errors import ErrorCode
from topowrestle.match.manager import ServerFullError
from topowrestle.match.metrics import CONTENT_TYPE as METRICS_CONTENT_TYPE
from topowrestle.match.settings import Settings
from topowrestle.net.editor_routes import add_editor_routes
from topowrestle.net.protocol import MATCH_ID_PATTERN
from topowrestle.net.server import GameServer
from topowrestle.net.session import ClientSession, serve_capped

CLIENT_DIST = REPO_ROOT / "client_web" / "dist"
CLIENT_PLACEHOLDER = REPO_ROOT / "client_web" / "placeholder.html"
WS_PATH = "/ws"


class CreateMatch(BaseModel):
    """Body of ``POST /api/matches`` (all optional)."""

    model_config = ConfigDict(extra="forbid")
    bot: BotKind | None = Field(None, description="put a server-hosted bot of this kind in bot_seat")
    bot_seat: int = Field(1, ge=0, le=1, description="the bot's seat")
    bot_move: str | None = Field(None, max_length=48,
                                 description="the move the bot aims for (one of GET /api/moves, e.g. a hold just "
                                             "made in the posture editor); 422 unknown_move otherwise")
    id: str | None = Field(None, pattern=MATCH_ID_PATTERN.pattern,
                           description="a chosen match id (e.g. a fixed demo match); 409 if it is taken")


def _links(match_id: str, seats: tuple[int, ...]) -> dict[str, str]:
    links = {f"seat{s}": f"/?match={match_id}&seat={s}" for s in seats}
    links["spectate"] = f"/?match={match_id}&spectate=1"
    return links


def _ws_url(request: Request) -> str:
    """The websocket URL of this very server socket (for bots the server hosts itself)."""
    host, port = request.scope.get("server") or (request.url.hostname, request.url.port)
    if ":" in str(host):
        host = f"[{host}]"
    return f"ws://{host}:{port}{WS_PATH}"


def create_app(settings: Settings | None = None, server: GameServer | None = None,
               cluster: ClusterOptions | None = None) -> FastAPI:
    """Build the app around a ``GameServer`` (a new one from ``settings`` unless given); with ``cluster``,
    the process joins that cluster (``topowrestle.cluster``) and the lobby routes answer for all of it."""
    game = server or GameServer(settings)
    node = None
    if cluster is not None:
        from topowrestle.cluster.node import ClusterNode

        node = ClusterNode(game, cluster)

    @contextlib.asynccontextmanager
    async def lifespan(_app: FastAPI):
        await game.start()
        if node is not None:
            await node.start()
        try:
            yield
        finally:
            if node is not None:
                await node.stop()
            await game.stop()

    app = FastAPI(title="topowrestle", version=__version__, docs_url="/api/docs", openapi_url="/api/openapi.json",
                  lifespan=lifespan)
    app.state.game = game
    app.state.cluster = node
    skeleton_spec = game.logic.skeleton.spec

    @app.get("/healthz")
    def healthz() -> dict:
        return {"status": "ok", "version": __version__, "matches": len(game.manager.matches),
                "connections": game.connections, "fsm": game.logic.offers is not None}

    @app.get("/metrics", response_class=PlainTextResponse)
    def metrics() -> PlainTextResponse:
        return PlainTextResponse(game.metrics.render(), media_type=METRICS_CONTENT_TYPE)

    @app.get("/api/skeleton")
    def skeleton() -> JSONResponse:
        return JSONResponse(skeleton_spec)

    @app.get("/api/moves")
    def moves() -> JSONResponse:
        # game.logic is read per request: after an FSM rebuild it is the new catalogue.
        return JSONResponse({"moves": game.logic.catalogue, "fsm": game.logic.offers is not None})

    async def create_here(request: Request, body: CreateMatch) -> dict:
        """Create the match ``body`` asks for in this process (the cluster's placement target too)."""
        if body.bot_move is not None and (body.bot is None or body.bot_move not in game.logic.moves):
            message = ("bot_move needs a bot" if body.bot is None
                       else f"there is no move {body.bot_move!r} in this server's catalogue")
            raise HTTPException(422, detail={"code": ErrorCode.UNKNOWN_MOVE.value, "message": message})
        if body.bot is not None and len(game.bots) >= game.settings.max_bots:
            raise HTTPException(503, detail={"code": ErrorCode.SERVER_FULL.value, "message": "no bot available"})
        if body.id is not None and game.manager.get(body.id) is not None:
            raise HTTPException(409, detail={"code": "match_exists",
                                             "message": f"there already is a match {body.id!r}"})
        try:
            runner = game.manager.create(body.id)
        except ServerFullError as exc:
            raise HTTPException(503, detail={"code": exc.code.value, "message": exc.message}) from None
        human_seats = (0, 1) if body.bot is None else (1 - body.bot_seat,)
        if body.bot is not None:
            game.spawn_bot(_ws_url(request), runner.id, body.bot_seat, body.bot, body.bot_move)
        return {"id": runner.id, "ws": WS_PATH, "links": _links(runner.id, human_seats),
                "bot": None if body.bot is None else {"kind": body.bot, "seat": body.bot_seat,
                                                      "move": body.bot_move},
                "status": await runner.status()}

    if node is not None:  # cluster mode: these lobby routes answer for every process (they come first)
        from topowrestle.cluster.routes import add_cluster_routes

        add_cluster_routes(app, node, CreateMatch, create_here)

    @app.post("/api/matches", status_code=201)
    async def create_match(request: Request, body: CreateMatch | None = None) -> dict:
        return await create_here(request, body or CreateMatch())

    @app.get("/api/matches")
    def list_matches() -> dict:
        return {"matches": game.manager.open_matches()}

    @app.get("/api/matches/{match_id}")
    async def match_status(match_id: str) -> dict:
        runner = game.manager.get(match_id)
        if runner is None:
            raise HTTPException(404, detail={"code": ErrorCode.MATCH_NOT_FOUND.value,
                                             "message": f"there is no match {match_id!r}"})
        return await runner.status()

    @app.websocket(WS_PATH)
    async def websocket(ws: WebSocket) -> None:
        await serve_capped(ws, game, "connections", game.settings.max_connections, "too many connections",
                           ClientSession)

    add_editor_routes(app, game)

    if (CLIENT_DIST / "index.html").is_file():
        app.mount("/", StaticFiles(directory=CLIENT_DIST, html=True), name="client")
    else:

        @app.get("/", include_in_schema=False)
        def placeholder() -> FileResponse:
            return FileResponse(CLIENT_PLACEHOLDER)

    return app


def uvicorn_config(app: FastAPI, settings: Settings, host: str, port: int, **extra):
    """uvicorn configured from ``settings``: frame-size cap, keepalive, no compression (binary poses)."""
    import uvicorn

    return uvicorn.Config(app, host=host, port=port, ws="websockets-sansio", ws_max_size=settings.max_frame_bytes,
                          ws_ping_interval=settings.keepalive_interval_s, ws_ping_timeout=settings.keepalive_timeout_s,
                          ws_per_message_deflate=False, lifespan="on", **extra)


def listening_socket(host: str, port: int, settings: Settings) -> socket.socket:
    """The server's listening socket, bound, with ``SO_SNDBUF = send_buffer_bytes``.

    Accepted connections inherit the send buffer size (Linux, BSD, macOS), which also switches off the
    kernel's send-buffer autotuning: on loopback that would otherwise queue megabytes — seconds of
    stale snapshots — for a client that stopped reading before its send ever blocks.
    """
    family, kind, proto, _, address = socket.getaddrinfo(host, port, type=socket.SOCK_STREAM)[0]
    sock = socket.socket(family, kind, proto)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF, settings.send_buffer_bytes)
    sock.bind(address)
    sock.listen(2048)
    sock.setblocking(False)
    return sock


class ListenError(OSError):
    """The server could not open its listening socket (address in use, bad host, no permission)."""


def serve(host: str = "127.0.0.1", port: int = 8000, settings: Settings | None = None,
          log_level: str = "info", cluster: ClusterOptions | None = None) -> None:
    """Run the server with uvicorn until interrupted; prints the address to open."""
    import uvicorn

    settings = settings or Settings()
    # Process-wide, set explicitly rather than inherited: how long the tick thread may keep the GIL while
    # the event loop waits for it (and the reverse). It bounds the socket latency a running tick adds.
    sys.setswitchinterval(settings.gil_switch_interval_s)
    try:
        sock = listening_socket(host, port, settings)
    except OSError as exc:
        raise ListenError(f"cannot listen on {host}:{port}: {exc.strerror or exc}") from exc
    port = sock.getsockname()[1]  # the real one when port 0 asked for any free port
    if cluster is not None:  # a public URL with port 0 (scaled replicas) means the port just bound
        cluster = cluster.on_port(port)
    app = create_app(settings, cluster=cluster)
    print(f"topowrestle {__version__}: open http://{host}:{port}  (Ctrl+C to stop; tick {settings.tick_hz:g} Hz, "
          f"snapshots {settings.snapshot_hz:g} Hz)", flush=True)
    config = uvicorn_config(app, settings, host, port, log_level=log_level)
    if cluster is None:
        uvicorn.Server(config).run(sockets=[sock])
    else:  # SIGTERM drains (no new matches, running ones end) before the shutdown
        from topowrestle.cluster.node import DrainingServer

        print(f"  cluster: {cluster.redis_url}, this process {app.state.cluster.id} at {app.state.cluster.ws_url}",
              flush=True)
        DrainingServer(config, app.state.cluster).run(sockets=[sock])
