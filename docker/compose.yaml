# A local match:
#   docker compose -f docker/compose.yaml up                 # the game on http://localhost:8000
#   docker compose -f docker/compose.yaml --profile bots up  # + two bots playing each other; watch at
#                                                            #   http://localhost:8000/?match=demo&spectate=1
# The bots meet in the match with the fixed id "demo": both run `topowrestle bot --match demo --create`,
# which creates that match on the server unless it exists (POST /api/matches {"id": "demo"}, 409 if
# taken) and then takes its seat. tests/test_docker.py runs these very commands as local processes.
#
# A cluster (docs/scaling.md): Redis, a lobby process on :8100 and N game-server processes, all members
# of one match directory; any of them serves the lobby, matches go to the least-loaded one:
#   docker compose -f docker/compose.yaml --profile cluster up --scale game=3 redis lobby game
# They use the host's network (Linux): each game replica binds a free port and advertises it
# (--public-url ws://localhost:0), which the browser then reaches directly. SIGTERM (docker stop)
# drains a process: no new matches, running ones end first (stop_grace_period bounds it).
name: topowrestle

# Every service runs the same image; each says how to build it, so `up` never tries to pull it.
x-image: &image
  build:
    context: ..
    dockerfile: docker/Dockerfile
  image: topowrestle:local

services:
  server:
    <<: *image
    command: ["topowrestle", "serve", "--host", "0.0.0.0", "--port", "8000"]
    ports:
      - "8000:8000"
    volumes:
      - user-moves:/app/var  # the posture editor's saved holds and their FSM outlive the container
    healthcheck:
      test: ["CMD", "python", "-c",
             "import urllib.request, sys; sys.exit(urllib.request.urlopen('http://127.0.0.1:8000/healthz', timeout=2).status != 200)"]
      interval: 10s
      timeout: 3s
      start_period: 20s
      retries: 3
    restart: unless-stopped

  bot-attacker:
    <<: *image
    profiles: ["bots"]
    command: ["topowrestle", "bot", "--url", "http://server:8000", "--match", "demo", "--create",
              "--seat", "0", "--kind", "attacker", "--rematches", "1000"]
    depends_on:
      server:
        condition: service_healthy
    restart: on-failure

  bot-escaper:
    <<: *image
    profiles: ["bots"]
    command: ["topowrestle", "bot", "--url", "http://server:8000", "--match", "demo", "--create",
              "--seat", "1", "--kind", "escaper", "--rematches", "1000"]
    depends_on:
      server:
        condition: service_healthy
    restart: on-failure

  redis:
    image: redis:7.4-alpine
    profiles: ["cluster"]
    network_mode: host
    command: ["redis-server", "--port", "6390", "--bind", "127.0.0.1", "--save", "", "--appendonly", "no"]
    restart: unless-stopped

  lobby:
    <<: *image
    profiles: ["cluster"]
    network_mode: host
    command: ["topowrestle", "serve", "--host", "0.0.0.0", "--port", "8100", "--redis", "redis://127.0.0.1:6390/0",
              "--public-url", "ws://localhost:8100"]
    depends_on: [redis]
    stop_grace_period: 15m  # drain_timeout_s (900 s): running matches end before the process does
    restart: unless-stopped

  game:
    <<: *image
    profiles: ["cluster"]
    network_mode: host
    command: ["topowrestle", "serve", "--host", "0.0.0.0", "--port", "0", "--redis", "redis://127.0.0.1:6390/0",
              "--public-url", "ws://localhost:0"]
    depends_on: [redis]
    stop_grace_period: 15m
    restart: unless-stopped

volumes:
  user-moves:
