#!/usr/bin/env bash
# Installs the Debian packages the tests need, once: Chromium (Playwright drives this system browser;
# a browser download of Playwright's own fails on our machines, so the project never asks for one),
# Graphviz (`topowrestle fsm show --format svg|png`) and Redis (the cluster tests start a real
# redis-server). Idempotent and quick when they are there (CI runs it on every `make test`).
set -euo pipefail

CHROMIUM=${CHROMIUM:-/usr/bin/chromium}
missing=()
[ -x "$CHROMIUM" ] || missing+=(chromium fonts-dejavu-core)
command -v dot >/dev/null 2>&1 || missing+=(graphviz)
command -v redis-server >/dev/null 2>&1 || missing+=(redis-server)
[ ${#missing[@]} -eq 0 ] && exit 0

if [ "$(id -u)" -ne 0 ]; then
  if command -v sudo >/dev/null 2>&1 && sudo -n true 2>/dev/null; then
    exec sudo -n "$0" "$@"
  fi
  echo "install-system-packages: missing ${missing[*]}, and installing needs root;" >&2
  echo "  run: sudo apt-get update && sudo apt-get install -y ${missing[*]}" >&2
  exit 1
fi
echo ">> installing Debian packages for the tests (apt-get, once): ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
apt-get update -qq </dev/null
apt-get install -y -qq --no-install-recommends "${missing[@]}" </dev/null >/dev/null
test -x "$CHROMIUM" || { echo "install-system-packages: $CHROMIUM is still missing after apt-get" >&2; exit 1; }
command -v dot >/dev/null 2>&1 || { echo "install-system-packages: graphviz's dot is still missing" >&2; exit 1; }
command -v redis-server >/dev/null 2>&1 || { echo "install-system-packages: redis-server is still missing after apt-get" >&2; exit 1; }
