"""The HTTP app and the command line, run for real (uvicorn on a free loopback port)."""

import json
import socket
import subprocess
import sys
import time
import urllib.request

import pytest

from topowrestle.cli import build_parser

pytestmark = pytest.mark.process


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def get_json(url: str) -> dict:
    with urllib.request.urlopen(url, timeout=5) as response:
        return json.loads(response.read())


@pytest.fixture()
def live_server():
    port = free_port()
    proc = subprocess.Popen([sys.executable, "-m", "topowrestle", "serve", "--port", str(port)],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    base = f"http://127.0.0.1:{port}"
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline:
        try:
            get_json(base + "/healthz")
            break
        except OSError:
            if proc.poll() is not None:
                pytest.fail(f"server exited early:\n{proc.stdout.read()}")
            time.sleep(0.1)
    else:
        proc.kill()
        pytest.fail("server did not answer /healthz within 30 s")
    yield base, proc
    proc.terminate()
    proc.wait(timeout=10)


def test_serve_prints_its_address_and_answers_health_checks(live_server):
    base, proc = live_server
    assert get_json(base + "/healthz")["status"] == "ok"
    proc.terminate()
    out = proc.communicate(timeout=10)[0]
    assert f"open {base}" in out


def test_serves_the_skeleton_and_a_page(live_server):
    base, _ = live_server
    spec = get_json(base + "/api/skeleton")
    assert 6 + sum(len(j["dofs"]) for j in spec["joints"]) == 42
    with urllib.request.urlopen(base + "/", timeout=5) as response:
        assert response.status == 200
        assert "topowrestle" in response.read().decode()


def test_cli_lists_its_subcommands():
    help_text = build_parser().format_help()
    for command in ("serve", "bench"):
        assert command in help_text
    with pytest.raises(SystemExit) as exc:
        build_parser().parse_args(["no-such-command"])
    assert exc.value.code == 2


def test_serve_on_a_busy_port_says_so_and_exits():
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        proc = subprocess.run([sys.executable, "-m", "topowrestle", "serve", "--port", str(port)],
                              capture_output=True, text=True, timeout=60)
    assert proc.returncode == 1
    assert f"cannot listen on 127.0.0.1:{port}" in proc.stderr and "Traceback" not in proc.stderr


def test_serve_refuses_an_impossible_port():
    proc = subprocess.run([sys.executable, "-m", "topowrestle", "serve", "--port", "99999"],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2 and "outside [0, 65535]" in proc.stderr
