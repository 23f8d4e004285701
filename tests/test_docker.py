"""What the containers run, without a Docker engine (there is none on the dev machines or in CI).

* The compose file's commands run as plain local processes: the server, then both bots of the ``bots``
  profile, to a match result — on 127.0.0.1 and an ephemeral port instead of 0.0.0.0:8000 and the
  ``server`` host name, and with a short single round (``--set`` overrides appended to the server's
  command) so the result comes in seconds rather than after three 90 s rounds.
* ``docker/Dockerfile``, ``docker/compose.yaml`` and ``.dockerignore`` are checked structurally: stages,
  non-root user, healthcheck on /healthz, port 8000, commands the real CLI parser accepts, no secrets,
  every COPY source present in the repository, the runtime image installing only runtime packages.
"""

from __future__ import annotations

import fnmatch
import json
import re
import shlex
import socket
import subprocess
import sys
import threading
import time
import urllib.error
import urllib.request
from importlib.metadata import PackageNotFoundError, distribution
from pathlib import Path

import pytest
import yaml
from packaging.requirements import Requirement

from topowrestle.cli import build_parser

pytestmark = [pytest.mark.process, pytest.mark.slow]

ROOT = Path(__file__).resolve().parents[1]
DOCKERFILE = ROOT / "docker" / "Dockerfile"
COMPOSE = ROOT / "docker" / "compose.yaml"
DOCKERIGNORE = ROOT / ".dockerignore"
DEV_ONLY = ROOT / "docker" / "requirements-dev-only.txt"
SECRET_WORDS = re.compile(r"TOKEN|SECRET|PASSWORD|PASSWD|API_?KEY|CREDENTIAL", re.IGNORECASE)
#: Appended to the server's command in the process test: one short round, quick countdowns.
FAST_MATCH = ["--set", "round_s=20", "--set", "max_rounds=1", "--set", "countdown_s=0.5",
              "--set", "intermission_s=0.5"]
MATCH_OVER = re.compile(r"^tick\s+\d+\s+match_over\s+(\{.*\})$")


# ---------------------------------------------------------------- parsing helpers
def dockerfile_instructions() -> list[tuple[str, str]]:
    """``(INSTRUCTION, arguments)`` in order, continuation lines joined, comments dropped."""
    logical, current = [], ""
    for raw in DOCKERFILE.read_text().splitlines():
        line = raw.strip()
        if not current and (not line or line.startswith("#")):
            continue
        if line.startswith("#"):
            continue
        if line.endswith("\\"):
            current += line[:-1] + " "
            continue
        logical.append(current + line)
        current = ""
    assert not current, "the Dockerfile ends in a continuation line"
    out = []
    for line in logical:
        instruction, _, args = line.partition(" ")
        out.append((instruction.upper(), args.strip()))
    return out


def stages() -> list[list[tuple[str, str]]]:
    result: list[list[tuple[str, str]]] = []
    for instruction, args in dockerfile_instructions():
        if instruction == "FROM":
            result.append([])
        assert result, "the Dockerfile must start with FROM"
        result[-1].append((instruction, args))
    return result


def exec_form(args: str) -> list[str]:
    """A CMD/HEALTHCHECK CMD in exec (JSON) form, or shell form split like a shell."""
    args = args.strip()
    return json.loads(args) if args.startswith("[") else shlex.split(args)


def compose() -> dict:
    return yaml.safe_load(COMPOSE.read_text())


def parse_cli(argv: list[str]):
    assert argv[0] == "topowrestle", argv
    return build_parser().parse_args(argv[1:])


def local_argv(argv: list[str]) -> list[str]:
    """A container's ``topowrestle ...`` command as a local process (the venv's interpreter)."""
    assert argv[0] == "topowrestle"
    return [sys.executable, "-m", "topowrestle", *argv[1:]]


def replace_option(argv: list[str], option: str, value: str) -> list[str]:
    assert option in argv, (option, argv)
    i = argv.index(option)
    return [*argv[: i + 1], value, *argv[i + 2:]]


def runtime_closure() -> set[str]:
    """Normalised names of topowrestle's runtime dependencies, transitively (from the installed metadata)."""
    seen: set[str] = set()

    def walk(name: str) -> None:
        key = normalise(name)
        if key in seen:
            return
        seen.add(key)
        try:
            requires = distribution(name).requires or []
        except PackageNotFoundError:
            return
        for spec in requires:
            req = Requirement(spec)
            if req.marker is None or req.marker.evaluate({"extra": ""}):
                walk(req.name)

    for spec in distribution("topowrestle").requires or []:
        req = Requirement(spec)
        if req.marker is None or req.marker.evaluate({"extra": ""}):
            walk(req.name)
    return seen


def normalise(name: str) -> str:
    return re.sub(r"[-_.]+", "-", name).lower()


def lock_names() -> list[str]:
    return [line.split("==")[0].strip() for line in (ROOT / "requirements.lock").read_text().splitlines()
            if "==" in line and not line.lstrip().startswith("#")]


def dev_only_names() -> list[str]:
    return [line.strip() for line in DEV_ONLY.read_text().splitlines() if line.strip() and not line.startswith("#")]


# ---------------------------------------------------------------- Dockerfile
def test_dockerfile_builds_the_client_with_node_then_runs_on_slim_python():
    built = stages()
    assert len(built) >= 2
    client_from = built[0][0][1].split()
    assert client_from[0].startswith("node:20") and client_from[-2].upper() == "AS"
    client_runs = " ".join(a for i, a in built[0] if i == "RUN")
    assert "npm ci" in client_runs and "npm run build" in client_runs
    runtime_from = built[-1][0][1].split()[0]
    assert runtime_from.startswith("python:3.11") and "slim" in runtime_from
    copies = [a for i, a in built[-1] if i == "COPY"]
    assert any(a.startswith(f"--from={client_from[-1]} ") and "dist" in a for a in copies), copies


def test_the_runtime_stage_runs_as_a_non_root_user_with_a_healthcheck_on_port_8000():
    runtime = stages()[-1]
    users = [a for i, a in runtime if i == "USER"]
    assert users and users[-1].split(":")[0] not in ("root", "0")
    assert [a for i, a in runtime if i == "EXPOSE"] == ["8000"]
    (health,) = [a for i, a in runtime if i == "HEALTHCHECK"]
    probe = exec_form(health.split(" CMD ", 1)[1])
    assert "http://127.0.0.1:8000/healthz" in " ".join(probe)
    (cmd,) = [a for i, a in runtime if i == "CMD"]
    args = parse_cli(exec_form(cmd))
    assert (args.command, args.host, args.port) == ("serve", "0.0.0.0", 8000)


def test_the_image_compiles_the_kernels_at_build_time_into_a_cache_the_server_can_write():
    runtime = stages()[-1]
    envs = " ".join(a for i, a in runtime if i == "ENV")
    cache = re.search(r"TOPOWRESTLE_NUMBA_CACHE=(\S+)", envs)
    assert cache, "the runtime stage must point the kernel cache at a fixed directory"
    steps = [(i, a) for i, a in runtime if i in ("RUN", "USER", "COPY")]
    (warm,) = [k for k, (i, a) in enumerate(steps) if i == "RUN" and "topowrestle.warmup" in a]
    # compiled as the user that runs the server (so it may also write there), after the sources are in
    user = [a for i, a in steps[:warm] if i == "USER"]
    assert user and user[-1] not in ("root", "0")
    assert any(i == "COPY" and a.startswith("server ") for i, a in steps[:warm])
    made = " ".join(a for i, a in steps[:warm] if i == "RUN")
    assert cache.group(1) in made and "chown topowrestle" in made
    # not under /app/var, which compose mounts as a volume (it would hide the build-time cache)
    assert not cache.group(1).startswith("/app/var")


def test_the_dockerfile_copies_files_that_exist_and_bakes_in_no_secrets():
    for instruction, args in dockerfile_instructions():
        if instruction in ("ENV", "ARG", "LABEL"):
            keys = re.findall(r"([A-Za-z_][A-Za-z0-9_]*)=", args) or [args.split()[0]]
            assert not [k for k in keys if SECRET_WORDS.search(k)], args
        if instruction in ("COPY", "ADD"):
            assert instruction == "COPY", "use COPY (ADD fetches URLs and unpacks archives)"
            parts = args.split()
            if any(p.startswith("--from=") for p in parts):
                continue
            sources = [p for p in parts if not p.startswith("--")][:-1]
            assert sources
            for source in sources:
                assert source not in (".", "./"), "copy named paths, not the whole context"
                assert not Path(source).name.startswith(".env"), source
                assert (ROOT / source).exists(), f"COPY {source}: not in the repository"
                assert not ignored(source), f"COPY {source}: excluded by .dockerignore"


def ignored(path: str) -> bool:
    """Whether ``path`` (or a folder above it) matches a .dockerignore pattern (``**/`` = at any depth)."""
    patterns = [p.strip() for p in DOCKERIGNORE.read_text().splitlines() if p.strip() and not p.startswith("#")]
    parts = Path(path).parts
    for end in range(1, len(parts) + 1):
        for pattern in patterns:
            anywhere = pattern.startswith("**/")
            starts = range(end) if anywhere else (0,)
            if any(fnmatch.fnmatch("/".join(parts[s:end]), pattern.removeprefix("**/")) for s in starts):
                return True
    return False


def test_dockerignore_keeps_local_state_and_secrets_out_of_the_build_context():
    for path in (".git", ".venv", "client_web/node_modules", "client_web/dist", ".env", "server/x/__pycache__"):
        assert ignored(path), path
    for path in ("server/topowrestle/cli.py", "shared/fsm.json", "client_web/src/main.js", "requirements.lock"):
        assert not ignored(path), path


def test_the_image_installs_the_lock_minus_exactly_the_dev_only_packages():
    """requirements.lock stays the one source of pins; docker/requirements-dev-only.txt lists what the
    image leaves out, and that must be exactly what topowrestle does not need at run time."""
    lock = {normalise(n) for n in lock_names()}
    dev_only = {normalise(n) for n in dev_only_names()}
    assert dev_only <= lock, dev_only - lock
    runtime = runtime_closure()
    assert not dev_only & runtime, f"needed at run time: {dev_only & runtime}"
    assert lock - dev_only <= runtime, f"in the lock, not needed at run time, not dev-only: {lock - dev_only - runtime}"
    # The Dockerfile's own filter (grep -v -i -f of '^NAME==' lines) gives the same set.
    patterns = [re.compile(f"^{re.escape(n)}==", re.IGNORECASE) for n in dev_only_names()]
    kept = {normalise(n) for n in lock_names() if not any(p.match(f"{n}==") for p in patterns)}
    assert kept == lock - dev_only
    run = " ".join(a for i, a in stages()[-1] if i == "RUN")
    assert "requirements-dev-only.txt" in run and "grep -v -i -f" in run and "pip install" in run


# ---------------------------------------------------------------- compose file
def test_compose_serves_on_8000_with_a_healthcheck_and_a_bots_profile():
    services = compose()["services"]
    assert set(services) == {"server", "bot-attacker", "bot-escaper", "redis", "lobby", "game"}
    server = services["server"]
    assert "profiles" not in server
    assert server["build"]["dockerfile"] == "docker/Dockerfile"
    assert (COMPOSE.parent / server["build"]["context"] / server["build"]["dockerfile"]).resolve() == DOCKERFILE
    assert [str(p) for p in server["ports"]] == ["8000:8000"]
    assert "/healthz" in " ".join(server["healthcheck"]["test"])
    args = parse_cli(server["command"])
    assert (args.command, args.host, args.port) == ("serve", "0.0.0.0", 8000)
    seats = set()
    for name in ("bot-attacker", "bot-escaper"):
        bot = services[name]
        assert bot["profiles"] == ["bots"]
        assert bot["depends_on"]["server"]["condition"] == "service_healthy"
        args = parse_cli(bot["command"])
        assert args.command == "bot" and args.url == "http://server:8000"
        assert args.match == "demo" and args.create and args.token is None
        seats.add(args.seat)
    assert seats == {0, 1}
    assert {parse_cli(services[n]["command"]).kind for n in ("bot-attacker", "bot-escaper")} == {"attacker", "escaper"}


def test_compose_has_a_cluster_profile_of_redis_a_lobby_and_scalable_game_servers():
    services = compose()["services"]
    cluster = {name for name, s in services.items() if s.get("profiles") == ["cluster"]}
    assert cluster == {"redis", "lobby", "game"}
    redis_args = services["redis"]["command"]
    assert redis_args[0] == "redis-server" and redis_args[redis_args.index("--port") + 1] == "6390"
    for name in ("lobby", "game"):
        service = services[name]
        args = parse_cli(service["command"])
        assert args.command == "serve" and args.redis == "redis://127.0.0.1:6390/0" and args.host == "0.0.0.0"
        assert service["network_mode"] == "host" and "redis" in service["depends_on"]
        assert service["build"]["dockerfile"] == "docker/Dockerfile"
        assert service["stop_grace_period"] == "15m"  # room for the drain (drain_timeout_s = 900 s)
    lobby, game = (parse_cli(services[n]["command"]) for n in ("lobby", "game"))
    assert (lobby.port, lobby.public_url) == (8100, "ws://localhost:8100")
    # --scale game=N: no fixed port, no container name; each replica advertises the port it bound.
    assert (game.port, game.public_url) == (0, "ws://localhost:0")
    assert "ports" not in services["game"] and "container_name" not in services["game"]


def test_compose_bakes_in_no_secrets():
    text = COMPOSE.read_text()
    assert "env_file" not in text and ".env" not in text
    for service in compose()["services"].values():
        environment = service.get("environment") or {}
        keys = environment if isinstance(environment, dict) else [e.split("=")[0] for e in environment]
        assert not [k for k in keys if SECRET_WORDS.search(k)]
    assert "secrets" not in compose()


# ---------------------------------------------------------------- the compose commands, run as processes
def free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def http_json(url: str, body: dict | None = None) -> tuple[int, dict]:
    data = None if body is None else json.dumps(body).encode()
    request = urllib.request.Request(url, data=data, method="GET" if body is None else "POST",
                                     headers={"content-type": "application/json"})
    try:
        with urllib.request.urlopen(request, timeout=5) as response:
            return response.status, json.loads(response.read())
    except urllib.error.HTTPError as exc:
        return exc.code, json.loads(exc.read())


class Process:
    """A child process whose output lines are collected by a thread (stderr merged into stdout)."""

    def __init__(self, argv: list[str]):
        self.argv = argv
        self.lines: list[str] = []
        self.proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, cwd=ROOT)
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self) -> None:
        for line in self.proc.stdout:
            self.lines.append(line.rstrip("\n"))

    def output(self) -> str:
        return "\n".join(self.lines)

    def stop(self) -> None:
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(timeout=5)
        self._reader.join(timeout=5)


@pytest.fixture(scope="module")
def compose_server():
    """The compose ``server`` command on 127.0.0.1 and a free port (plus FAST_MATCH), healthy."""
    port = free_port()
    argv = compose()["services"]["server"]["command"]
    argv = replace_option(replace_option(argv, "--host", "127.0.0.1"), "--port", str(port))
    server = Process([*local_argv(argv), *FAST_MATCH, "--log-level", "warning"])
    base = f"http://127.0.0.1:{port}"
    deadline = time.monotonic() + 60
    while True:  # compose: the bots wait for `condition: service_healthy`
        assert server.proc.poll() is None, server.output()
        try:
            if http_json(base + "/healthz")[1]["status"] == "ok":
                break
        except OSError:
            pass
        assert time.monotonic() < deadline, "the server never became healthy:\n" + server.output()
        time.sleep(0.2)
    try:
        yield base
    finally:
        server.stop()


def test_the_compose_bots_meet_in_the_demo_match_and_play_it_to_a_result(compose_server):
    services = compose()["services"]
    bots = {}
    try:
        for name in ("bot-attacker", "bot-escaper"):  # started together: they race to create "demo"
            argv = replace_option(services[name]["command"], "--url", compose_server)
            bots[name] = Process(local_argv(argv))
        results = {}
        deadline = time.monotonic() + 120
        while len(results) < len(bots) and time.monotonic() < deadline:
            for name, bot in bots.items():
                found = [MATCH_OVER.match(line) for line in bot.lines]
                found = [m for m in found if m]
                if found:
                    results[name] = json.loads(found[0].group(1))
                elif bot.proc.poll() is not None:
                    pytest.fail(f"{name} exited early ({bot.proc.returncode}):\n{bot.output()}")
            time.sleep(0.2)
        outputs = {name: bot.output() for name, bot in bots.items()}
        assert len(results) == 2, f"no match result in time:\n{outputs}"
        status, match = http_json(compose_server + "/api/matches/demo")
    finally:
        for bot in bots.values():
            bot.stop()
    created = [n for n, out in outputs.items() if "created match demo: " in out]
    joined = [n for n, out in outputs.items() if "match demo exists: joining it" in out]
    assert len(created) == 1 and len(joined) == 1, outputs
    assert "spectate http://127.0.0.1:" in outputs[created[0]] and "/?match=demo&spectate=1" in outputs[created[0]]
    attacker, escaper = results["bot-attacker"], results["bot-escaper"]
    assert attacker == escaper, results  # the same match, the same result
    assert attacker["winner"] in (0, 1, None) and attacker["reason"] and len(attacker["score"]) == 2
    assert "move_started" in outputs["bot-attacker"]  # they did wrestle
    assert status == 200 and match["id"] == "demo"


def test_a_match_can_be_created_under_a_chosen_id_once(compose_server):
    status, created = http_json(compose_server + "/api/matches", {"id": "named-match_1"})
    assert status == 201 and created["id"] == "named-match_1"
    assert created["links"]["spectate"] == "/?match=named-match_1&spectate=1"
    status, refused = http_json(compose_server + "/api/matches", {"id": "named-match_1"})
    assert status == 409 and refused["detail"]["code"] == "match_exists"
    for bad in ("", "has space", "x" * 33, "a/b"):
        assert http_json(compose_server + "/api/matches", {"id": bad})[0] == 422, bad
    status, random_id = http_json(compose_server + "/api/matches", {})
    assert status == 201 and random_id["id"] != "named-match_1"
