# topowrestle: the game server with the built web client, for a local match.
#   docker build -f docker/Dockerfile -t topowrestle .        (from the repository root)
#   docker compose -f docker/compose.yaml up                  (see docker/compose.yaml)
# Nothing secret is baked in: the server needs no credentials.

# ---- stage 1: the web client (Vite) -> /client_web/dist
FROM node:20-slim AS client
WORKDIR /client_web
COPY client_web/package.json client_web/package-lock.json ./
RUN npm ci --no-audit --no-fund --loglevel=error
COPY client_web/index.html client_web/vite.config.js client_web/placeholder.html ./
COPY client_web/src ./src
RUN npm run build

# ---- stage 2: the Python runtime (runtime dependencies only, pinned by requirements.lock)
FROM python:3.11-slim AS runtime
ENV PYTHONDONTWRITEBYTECODE=1 \
    PYTHONUNBUFFERED=1 \
    PIP_DISABLE_PIP_VERSION_CHECK=1 \
    PYTHONPATH=/app/server
WORKDIR /app
COPY requirements.lock docker/requirements-dev-only.txt /tmp/
# requirements.lock minus the dev-only packages listed in docker/requirements-dev-only.txt.
RUN grep -v '^[[:space:]]*\(#\|$\)' /tmp/requirements-dev-only.txt | sed 's/.*/^&==/' > /tmp/dev-only.grep \
    && grep -v -i -f /tmp/dev-only.grep /tmp/requirements.lock > /tmp/requirements-runtime.txt \
    && pip install --no-cache-dir -r /tmp/requirements-runtime.txt \
    && rm /tmp/requirements.lock /tmp/requirements-dev-only.txt /tmp/dev-only.grep /tmp/requirements-runtime.txt
# The package runs in place from the repository layout (REPO_ROOT = /app: shared/ and client_web/dist
# beside server/), so no install: a `topowrestle` command runs `python -m topowrestle`.
RUN printf '#!/bin/sh\nexec python -m topowrestle "$@"\n' > /usr/local/bin/topowrestle \
    && chmod 755 /usr/local/bin/topowrestle \
    && useradd --create-home --uid 10001 --shell /usr/sbin/nologin topowrestle
COPY server ./server
COPY shared ./shared
COPY client_web/placeholder.html ./client_web/placeholder.html
COPY --from=client /client_web/dist ./client_web/dist
# The posture editor's user move library (Settings.user_dir = REPO_ROOT/var), writable by the server.
# The compiled numba kernels live beside it, not in it (compose mounts a volume on /app/var).
ENV TOPOWRESTLE_NUMBA_CACHE=/app/numba-cache
RUN mkdir -p /app/var /app/numba-cache && chown topowrestle /app/var /app/numba-cache
USER topowrestle
# Compile the hot path's kernels at build time, so the server starts warm (numba recompiles once into
# the same writable cache if the image runs on a CPU of another kind than the build machine's).
RUN python -m topowrestle.warmup
EXPOSE 8000
HEALTHCHECK --interval=10s --timeout=3s --start-period=20s --retries=3 \
    CMD ["python", "-c", "import urllib.request, sys; sys.exit(urllib.request.urlopen('http://127.0.0.1:8000/healthz', timeout=2).status != 200)"]
CMD ["topowrestle", "serve", "--host", "0.0.0.0", "--port", "8000"]
