"""The HTTP application: static web client, health check and read-only game data.

The match websocket, lobby API and metrics arrive with the server issue; this module stays thin —
it validates and forwards, it never computes game state itself.
"""

from __future__ import annotations

import json

from fastapi import FastAPI
from fastapi.responses import FileResponse, JSONResponse
from fastapi.staticfiles import StaticFiles

from topowrestle import REPO_ROOT, SHARED_DIR, __version__

CLIENT_DIST = REPO_ROOT / "client_web" / "dist"
CLIENT_PLACEHOLDER = REPO_ROOT / "client_web" / "placeholder.html"


def create_app() -> FastAPI:
    """Build the FastAPI app (no global state: tests create as many as they like)."""
    app = FastAPI(title="topowrestle", version=__version__, docs_url="/api/docs", openapi_url="/api/openapi.json")
    skeleton_spec = json.loads((SHARED_DIR / "skeleton.json").read_text())

    @app.get("/healthz")
    def healthz() -> dict:
        return {"status": "ok", "version": __version__}

    @app.get("/api/skeleton")
    def skeleton() -> JSONResponse:
        return JSONResponse(skeleton_spec)

    if (CLIENT_DIST / "index.html").is_file():
        app.mount("/", StaticFiles(directory=CLIENT_DIST, html=True), name="client")
    else:

        @app.get("/", include_in_schema=False)
        def placeholder() -> FileResponse:
            return FileResponse(CLIENT_PLACEHOLDER)

    return app


def serve(host: str = "127.0.0.1", port: int = 8000) -> None:
    """Run the server with uvicorn until interrupted; prints the address to open."""
    import uvicorn

    print(f"topowrestle {__version__}: open http://{host}:{port}  (Ctrl+C to stop)", flush=True)
    uvicorn.run(create_app(), host=host, port=port, log_level="info", ws_per_message_deflate=False)
