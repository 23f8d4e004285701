"""Network layer: the only part of topowrestle that knows FastAPI, uvicorn, websockets and msgpack."""
