"""The network layer: FastAPI app, websocket sessions, wire protocol, per-client limits.

* ``app`` — the FastAPI application and its HTTP routes; ``editor_routes`` — the posture editor's;
* ``server`` — ``GameServer``, the objects one process shares (it hands sessions narrow interfaces);
* ``base`` — ``SocketSession``: reader, limits, violation budget, writer and close of every websocket;
* ``session`` — the game socket (``ClientSession``); ``editor`` — the posture editor's (``EditorSession``);
* ``protocol`` — the schema-driven decoder; ``limits`` — token buckets; ``outbox`` — bounded outbox;
* ``live`` — a real server process for tests and benchmarks.

Close codes are ``topowrestle.match.errors.CloseCode`` (one enum for the server).
"""
