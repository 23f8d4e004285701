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
* replays: ``GET /api/replays``, ``GET|DELETE /api/replays/{id}``, ``GET /api/replays/{id}/frames`` and
  ``…/thumbnail.png`` (``net/replay_routes.py``);
* ``/`` — the built web client (``client_web/dist``) or a placeholder page.

This layer validates and forwards; rules live in ``topowrestle.match``.
"""

from __future__ import annotations

import contextlib
import math
import socket
import sys

from fastapi import FastAPI, HTTPException, Request, WebSocket
from fastapi.exceptions import RequestValidationError
from fastapi.responses import FileResponse, JSONResponse, PlainTextResponse
from fastapi.staticfiles import StaticFiles
from pydantic import BaseModel, ConfigDict, Field
from uvicorn.protocols.websockets.websockets_sansio_impl import WebSocketsSansIOProtocol

from topowrestle import REPO_ROOT, __version__
from topowrestle.bots.brains import DEFAULT_LEVEL, BotKind, BotLevel
from topowrestle.cluster.options import ClusterOptions
from topowrestle.editor.library import MAX_BODY_BYTES
from topowrestle.match.errors import ErrorCode
from topowrestle.match.manager import ServerFullError
from topowrestle.match.metrics import CONTENT_TYPE as METRICS_CONTENT_TYPE
from topowrestle.match.settings import Settings
from topowrestle.net.base import TRANSPORT_KEY, serve_capped
from topowrestle.net.editor_routes import add_editor_routes
from topowrestle.net.protocol import MATCH_ID_PATTERN
from topowrestle.net.replay_routes import add_replay_routes
from topowrestle.net.server import GameServer
from topowrestle.net.session import ClientSession

CLIENT_DIST = REPO_ROOT / "client_web" / "dist"
CLIENT_PLACEHOLDER = REPO_ROOT / "client_web" / "placeholder.html"
WS_PATH = "/ws"


class CreateMatch(BaseModel):
    """Body of ``POST /api/matches`` (all optional)."""

    model_config = ConfigDict(extra="forbid", strict=True)  # strict: bot_seat "1", true or 1.0 is a 422
    bot: BotKind | None = Field(None, description="put a server-hosted bot of this kind in bot_seat")
    bot_seat: int = Field(1, ge=0, le=1, description="the bot's seat")
    bot_level: BotLevel = Field(DEFAULT_LEVEL, description="how humanly the bot plays: its reaction time, misses "
                                                          "and escape (easy, normal, hard)")
    bot_move: str | None = Field(None, max_length=48,
                                 description="the move the bot aims for (one of GET /api/moves, e.g. a hold just "
                                             "made in the posture editor); 422 unknown_move otherwise")
    id: str | None = Field(None, pattern=MATCH_ID_PATTERN.pattern,
                           description="a chosen match id (e.g. a fixed demo match); 409 if it is taken")


#: How deep ``json_safe`` copies an echoed input; deeper containers are elided (a body may nest far).
ECHO_DEPTH = 8


def json_safe(value: object, depth: int = 0) -> object:
    """``value`` (validation errors: decoded JSON, raw bytes, exceptions in ``ctx``) as strict JSON can
    carry it: NaN and ±Infinity (also 1e400, which parses as Infinity) as their names, bytes decoded
    and lone surrogates escaped (``\\ud800``, ``\\x80``), other objects as their text, containers
    deeper than ``ECHO_DEPTH`` as ``"…"``."""
    if value is None or isinstance(value, bool | int):
        return value
    if isinstance(value, float):
        return value if math.isfinite(value) else repr(value)
    if isinstance(value, bytes | bytearray):
        value = bytes(value).decode("utf-8", "backslashreplace")
    if isinstance(value, dict | list | tuple):
        if depth >= ECHO_DEPTH:
            return "…"
        if isinstance(value, dict):
            return {str(json_safe(k, depth)): json_safe(v, depth + 1) for k, v in value.items()}
        return [json_safe(v, depth + 1) for v in value]
    return str(value).encode("utf-8", "backslashreplace").decode("utf-8")


async def invalid_request(_request: Request, exc: Exception) -> JSONResponse:
    """FastAPI's 422 ``{"detail": [errors]}``, made JSON-safe: the default handler fails (a 500) echoing
    an input that holds NaN, Infinity, a lone surrogate or bytes that are not UTF-8. Registered for
    ``RequestValidationError`` only (Starlette's handler type names the base class)."""
    assert isinstance(exc, RequestValidationError)
    return JSONResponse({"detail": json_safe(exc.errors())}, status_code=422)


class BodyLimit:
    """ASGI middleware: an HTTP request body above ``limit`` bytes is a 413 ``too_large`` — told by its
    Content-Length before anything is read, or (chunked) as soon as the bytes received pass the limit."""

    def __init__(self, app, limit: int = MAX_BODY_BYTES) -> None:
        self.app, self.limit = app, limit

    def _too_large(self) -> HTTPException:
        return HTTPException(413, detail={"code": "too_large",
                                          "message": f"a request body is at most {self.limit} bytes"})

    async def __call__(self, scope, receive, send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        length = dict(scope["headers"]).get(b"content-length", b"0")
        if not length.isdigit() or int(length) > self.limit:
            refusal = self._too_large()
            await JSONResponse({"detail": refusal.detail}, refusal.status_code)(scope, receive, send)
            return
        received = 0

        async def counted():
            nonlocal received
            message = await receive()
            received += len(message.get("body", b""))
            if received > self.limit:
                raise self._too_large()  # FastAPI passes an HTTPException raised while it reads the body on
            return message

        await self.app(scope, counted, send)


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
    app.add_exception_handler(RequestValidationError, invalid_request)
    app.add_middleware(BodyLimit)
    app.state.cluster = node
    skeleton_spec = game.logic.skeleton.spec

    @app.get("/healthz")
    def healthz() -> dict:
        return {"status": "ok", "version": __version__, "matches": len(game.manager.matches),
                "connections": game.connections.open, "fsm": game.logic.offers is not None}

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
            game.spawn_bot(_ws_url(request), runner.id, body.bot_seat, body.bot, body.bot_move, body.bot_level)
        return {"id": runner.id, "ws": WS_PATH, "links": _links(runner.id, human_seats),
                "bot": None if body.bot is None else {"kind": body.bot, "seat": body.bot_seat,
                                                      "move": body.bot_move, "level": body.bot_level},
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
        await serve_capped(ws, game.connections, game.metrics, "too many connections",
                           lambda: ClientSession(ws, game.settings, game.metrics, lambda: game.protocol,
                                                 game.manager).run())

    add_editor_routes(app, game)
    add_replay_routes(app, game)

    if (CLIENT_DIST / "index.html").is_file():
        app.mount("/", StaticFiles(directory=CLIENT_DIST, html=True), name="client")
    else:

        @app.get("/", include_in_schema=False)
        def placeholder() -> FileResponse:
            return FileResponse(CLIENT_PLACEHOLDER)

    return app


class WebSocketProtocol(WebSocketsSansIOProtocol):
    """uvicorn's websocket protocol with two changes:

    * it hands its asyncio transport to the app in the connection's scope (``scope[TRANSPORT_KEY]``):
      the writer measures on it whether the peer still takes what is sent (``SendProgress``);
    * a text message that is not UTF-8 closes with 1007 (RFC 6455 §8.1) quietly — uvicorn's own logs a
      traceback each time, which lets any client flood the log.
    """

    def handle_connect(self, event) -> None:
        super().handle_connect(event)
        if getattr(self, "scope", None) is not None:  # (no scope: the handshake was refused)
            self.scope[TRANSPORT_KEY] = self.transport  # type: ignore[literal-required]  # (our own key)

    def send_receive_event_to_app(self) -> None:
        if self.curr_msg_data_type == "text" and not self.close_sent:
            try:
                b"".join(self.frames).decode()
            except UnicodeDecodeError:
                self.frames = []
                self.conn.send_close(1007, "invalid UTF-8")
                self.handle_parser_exception()
                return
        super().send_receive_event_to_app()


def uvicorn_config(app: FastAPI, settings: Settings, host: str, port: int, **extra):
    """uvicorn configured from ``settings``: frame-size cap, keepalive, no compression (binary poses)."""
    import uvicorn

    return uvicorn.Config(app, host=host, port=port, ws=WebSocketProtocol, ws_max_size=settings.max_frame_bytes,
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
