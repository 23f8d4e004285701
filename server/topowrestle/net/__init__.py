"""The network layer: FastAPI app, websocket sessions, wire protocol, per-client limits."""
