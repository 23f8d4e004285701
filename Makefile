# topowrestle — the two commands a newcomer needs are `make run` and `make test`.
# Every target sets up what it needs first; a second run only redoes what changed.

SHELL := /bin/bash
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
PY_STAMP := $(VENV)/.installed

HOST ?= 127.0.0.1
PORT ?= 8000

.PHONY: help setup run test test-quick lint bench holds clean client system-packages test-js kernels

help:
	@echo "make run    set up, then start the server on http://$(HOST):$(PORT)"
	@echo "make test   set up, then ruff, mypy and every test"
	@echo "make test-quick  the in-process tests that take seconds (pytest -m, see README)"
	@echo "make bench  set up, then print the benchmark figures"
	@echo "make holds  redraw docs/holds/ (every built-in move's simulated hold, and the contact sheet)"
	@echo "make client build the web client (npm ci once, then Vite) into client_web/dist"
	@echo "make clean  remove the virtualenv and build outputs"

# The virtualenv is rebuilt only when the lock file or the project metadata change.
$(PY_STAMP): requirements.lock pyproject.toml
	@test -x $(BIN)/python || { echo ">> creating $(VENV)"; $(PYTHON) -m venv $(VENV); }
	@echo ">> installing pinned Python dependencies (requirements.lock)"
	@$(BIN)/python -m pip install --quiet --disable-pip-version-check -r requirements.lock
	@$(BIN)/python -m pip install --quiet --disable-pip-version-check --no-deps --no-build-isolation -e .
	@touch $@

# The hot path's numba kernels, compiled once into var/numba-cache (~20 s cold; later processes load
# them in well under a second). numba recompiles by itself when a kernel's source changes; this stamp
# only makes `make setup` pay that once, before the tests or the FSM build would.
KERNEL_STAMP := var/numba-cache/.warm
$(KERNEL_STAMP): $(PY_STAMP) server/topowrestle/kernels.py server/topowrestle/warmup.py $(wildcard server/topowrestle/*/_*kernels.py)
	@echo ">> compiling the numba kernels (python -m topowrestle.warmup)"
	@$(BIN)/python -m topowrestle.warmup
	@touch $@

# The FSM is built from the designed moves and the skeleton (deterministic, ~15 s on two cores).
# A fresh clone's file times are arbitrary: the committed FSM is kept when its recorded source hashes
# match the files (`fsm check`), and rebuilt only when they do not.
shared/fsm.json: shared/skeleton.json $(wildcard shared/moves/*.json) | $(PY_STAMP) $(KERNEL_STAMP)
	@if $(BIN)/topowrestle fsm check >/dev/null 2>&1; then touch $@; else \
		echo ">> building the wrestling FSM (shared/fsm.json) from shared/moves"; \
		$(BIN)/topowrestle fsm build; fi

# The web client: npm ci installs exactly package-lock.json's versions (redone only when the package
# files change); Vite rebuilds client_web/dist, which the server serves, when a source changed.
CLIENT := client_web
NPM_STAMP := $(CLIENT)/node_modules/.installed
CLIENT_BUILD := $(CLIENT)/dist/index.html
CLIENT_SOURCES := $(CLIENT)/index.html $(CLIENT)/vite.config.js $(wildcard $(CLIENT)/src/*)

$(NPM_STAMP): $(CLIENT)/package.json $(CLIENT)/package-lock.json
	@command -v npm >/dev/null || { echo "make: npm (Node.js >= 20) is needed to build the web client" >&2; exit 1; }
	@echo ">> installing the web client's pinned npm packages (client_web/package-lock.json)"
	@cd $(CLIENT) && npm ci --no-audit --no-fund --loglevel=error
	@touch $@

$(CLIENT_BUILD): $(NPM_STAMP) $(CLIENT_SOURCES)
	@echo ">> building the web client (Vite -> client_web/dist)"
	@cd $(CLIENT) && npm run --silent build -- --logLevel warn

client: $(CLIENT_BUILD)

# The browser tests drive Debian's Chromium and `fsm show` needs Graphviz; the script installs them once.
system-packages:
	@scripts/install-system-packages.sh

test-js: $(NPM_STAMP)
	@cd $(CLIENT) && npx vitest run

kernels: $(KERNEL_STAMP)

setup: $(PY_STAMP) $(KERNEL_STAMP) shared/fsm.json client

run: setup
	@$(BIN)/topowrestle serve --host $(HOST) --port $(PORT)

# ruff on the code and tests; mypy on the package (configuration: [tool.mypy] in pyproject.toml).
lint: setup
	@$(BIN)/ruff check server tests
	@$(BIN)/mypy

test: lint test-js system-packages
	@$(BIN)/python -m pytest

# In-process tests only, none of the slow ones: a minute or so (markers in pyproject.toml).
QUICK := unit and not process and not browser and not slow
test-quick: setup
	@$(BIN)/python -m pytest -m "$(QUICK)"

bench: setup
	@OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1 MKL_NUM_THREADS=1 $(BIN)/topowrestle bench $(BENCH_ARGS)

holds: setup
	@$(BIN)/python scripts/render-holds.py

clean:
	rm -rf $(VENV) client_web/node_modules client_web/dist test-artifacts var/numba-cache
