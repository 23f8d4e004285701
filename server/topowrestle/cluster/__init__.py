"""Cluster mode: several game-server processes behind one Redis match directory.

One process steps all its matches on one core, so a host runs more matches only with more processes,
and a match lives in its process's memory. In cluster mode (``topowrestle serve --redis URL
--public-url ws://HOST:PORT``) each process

* registers itself in the directory (``directory``): its public websocket URL, capacity and measured
  load (``load``), refreshed by a heartbeat under a TTL, so a dead process leaves within the TTL;
* lists its matches there, so any process finds any match (``GET /api/matches/{id}``);
* places new matches on the least-loaded live process (``node.ClusterNode.place``) and answers with that
  process's absolute websocket URL, which the client connects to;
* drains on ``SIGTERM``: no new matches, running ones play to their end, then it exits 0.

``routes`` adds the cluster-wide HTTP API, ``launch`` is ``topowrestle cluster`` (a local Redis and N
processes) and ``redis_server`` runs a throwaway ``redis-server`` (tests, benchmark, launcher).
Without ``--redis`` none of this is imported: one process, no Redis, as before.
"""
