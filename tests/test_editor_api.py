"""The posture editor's HTTP API against a real server (``topowrestle serve`` on a loopback port, its
user library in a temporary directory): names and values are validated with clear codes, built-in
moves are never touched, concurrent saves lose nothing and never leave a partial file, and a failing
rebuild is reported while the FSM in use stays."""

from __future__ import annotations

import hashlib
import json
import time
import urllib.error
import urllib.request
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

from topowrestle.body import load_skeleton
from topowrestle.control import move_format
from topowrestle.control.moves import MOVES_DIR, load_moves
from topowrestle.editor.library import ERROR_STATUS
from topowrestle.net.live import LiveServer

pytestmark = pytest.mark.process

TANGLE = {"attacker": "right_arm", "defender": "neck_head", "writhe": 0.38, "center": [0.05, 0.05], "density": -0.4}


def a_move(name: str = "one_arm_choke", **changes) -> dict:
    move = {"name": name, "display_name": "One-arm choke", "start": {"relation": "behind", "distance": 0.3},
            "tangles": [dict(TANGLE)]}
    move.update(changes)
    return move


def post_raw(server: LiveServer, path: str, data: bytes) -> tuple[int, dict]:
    """POST ``data`` as it is (e.g. JSON with NaN, which json.dumps would refuse to write)."""
    req = urllib.request.Request(server.base_url + path, data=data, method="POST",
                                 headers={"content-type": "application/json"})
    try:
        with urllib.request.urlopen(req, timeout=20) as response:
            return response.status, json.loads(response.read())
    except urllib.error.HTTPError as err:
        return err.code, json.loads(err.read() or b"{}")


def save(server: LiveServer, move: dict, replace: bool | None = None) -> tuple[int, dict]:
    body = {"move": move} if replace is None else {"move": move, "replace": replace}
    return server.request("POST", "/api/editor/moves", body, timeout=20)


def wait_for_job(server: LiveServer, job_id: str, timeout: float = 120) -> dict:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        job = server.get(f"/api/editor/rebuild/{job_id}")["job"]
        if job["state"] != "running":
            return job
        time.sleep(0.2)
    pytest.fail(f"rebuild {job_id} still running after {timeout} s")


@pytest.fixture(scope="module")
def user_dir(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("library")


@pytest.fixture(scope="module")
def server(user_dir):
    with LiveServer({"user_dir": user_dir}) as live:
        yield live


def user_files(user_dir: Path) -> list[str]:
    moves = user_dir / "moves"
    return sorted(p.name for p in moves.iterdir()) if moves.is_dir() else []


# ---------------------------------------------------------------------------------------------- the format
def test_the_move_format_is_served_once_and_is_the_one_saves_are_held_to(server, user_dir):
    spec = server.get("/api/moves/format")
    assert spec == move_format.spec(load_skeleton())
    assert server.get("/api/editor")["format"] == spec
    assert set(spec["chains"]) == set(load_skeleton().chains) and spec["relations"] == list(move_format.RELATIONS)
    hi, longest, display = spec["ranges"]["center"][1], spec["max_name_chars"], spec["max_display_chars"]
    edge = a_move("e" * longest, display_name="d" * display, tangles=[{**TANGLE, "center": [hi, -hi]}])
    status, body = save(server, edge)
    assert status == 201, body
    for past in (a_move("past_center", tangles=[{**TANGLE, "center": [hi + 0.01, 0.0]}]),
                 a_move("past_display", display_name="d" * (display + 1)), a_move("e" * (longest + 1))):
        status, body = save(server, past)
        assert status == 422, past
    assert user_files(user_dir) == [f"{'e' * longest}.json"]
    assert server.request("DELETE", f"/api/editor/moves/{'e' * longest}")[0] == 200


# ---------------------------------------------------------------------------------------------- names
@pytest.mark.parametrize("name, says", [
    ("../escape", "path separators"), ("a/b", "path separators"), ("a\\b", "path separators"), ("..", "path"),
    ("", "needs a name"), ("Choke", "lower-case"), ("UPPER", "lower-case"), ("1abc", "lower-case"),
    ("_hidden", "lower-case"), ("a" * 49, "at most 48"), ("x.json", "lower-case"), (42, "needs a name"),
    (None, "needs a name"),
])
def test_invalid_names_are_refused_with_invalid_name_and_nothing_is_written(server, user_dir, name, says):
    status, body = save(server, a_move(name))
    assert status == 422 and body["detail"]["code"] == "invalid_name", body
    assert says in body["detail"]["message"]
    assert not [f for f in user_files(user_dir) if not f.startswith("ok_")]


def test_a_built_in_name_is_refused_and_the_built_in_file_is_untouched(server, user_dir):
    builtin = MOVES_DIR / "rear_choke.json"
    before = hashlib.sha256(builtin.read_bytes()).hexdigest()
    for replace in (False, True):
        status, body = save(server, a_move("rear_choke"), replace=replace)
        assert status == 409 and body["detail"]["code"] == "builtin_move", body
    assert hashlib.sha256(builtin.read_bytes()).hexdigest() == before
    assert "rear_choke.json" not in user_files(user_dir)


# ---------------------------------------------------------------------------------------------- values
def _tangle(**changes) -> list[dict]:
    return [{**TANGLE, **changes}]


@pytest.mark.parametrize("move, says", [
    (a_move(tangles=_tangle(writhe=5.0)), "writhe must lie in [-3.0, 3.0]"),
    (a_move(tangles=_tangle(writhe=1.7)), "writhe must lie in [-1.6, 1.6]"),  # beyond σ·4·2 for arm × neck
    (a_move(tangles=_tangle(center=[0.6, 0.0])), "center[0] must lie in"),
    (a_move(tangles=_tangle(center=[0.1])), "center must be two numbers"),
    (a_move(tangles=_tangle(density=1.0)), "density must lie in"),
    (a_move(tangles=_tangle(writhe="0.4")), "writhe must be a finite number"),
    (a_move(tangles=_tangle(writhe=True)), "writhe must be a finite number"),
    (a_move(tangles=_tangle(defender="tail")), "defender must be one of"),
    (a_move(tangles=_tangle(attacker=None)), "attacker must be one of"),
    (a_move(tangles=[TANGLE, TANGLE]), "repeats the chain pair"),
    (a_move(tangles=[]), "1 to 6 tangles"),
    (a_move(tangles=[{**TANGLE, "defender": d} for d in ("left_arm", "right_arm", "neck_head", "torso", "left_leg",
                                                          "right_leg")] + [{**TANGLE, "attacker": "left_arm"}]),
     "1 to 6 tangles"),
    (a_move(start={"relation": "behind", "distance": 1.2}), "engage distance"),
    (a_move(start={"relation": "behind", "distance": 0.1}), "start.distance must lie in"),
    (a_move(start={"relation": "above", "distance": 0.3}), "start.relation must be one of"),
    (a_move(start=None), "start.relation"),
    (a_move(display_name=""), "display_name"),
    (a_move(display_name="x" * 41), "display_name"),
    (a_move(display_name="tab\there"), "display_name"),
    (a_move(description=7), "description"),
    (a_move(format=2), "format must be 1"),
    (a_move(counter=True), "no field 'counter'"),
    ({**a_move(), "path": "/etc/passwd"}, "no field 'path'"),
    ("a string", "must be a JSON object"),
])
def test_invalid_values_are_refused_with_invalid_move_saying_which_field(server, user_dir, move, says):
    status, body = save(server, move)
    assert status == 422 and body["detail"]["code"] == "invalid_move", body
    assert says in body["detail"]["message"]
    assert "one_arm_choke.json" not in user_files(user_dir)


@pytest.mark.parametrize("literal", ["NaN", "Infinity", "-Infinity"])
def test_non_finite_numbers_are_refused(server, user_dir, literal):
    text = json.dumps({"move": a_move()}).replace('"writhe": 0.38', f'"writhe": {literal}')
    assert literal in text
    status, body = post_raw(server, "/api/editor/moves", text.encode())
    assert status == 422 and body["detail"]["code"] == "invalid_move"
    assert "finite" in body["detail"]["message"]
    assert "one_arm_choke.json" not in user_files(user_dir)


@pytest.mark.parametrize("data, says", [
    (b"{not json", "must be JSON"), (b"[1, 2]", '{"move"'), (b'{"mov": {}}', '{"move"'),
    (b'{"move": ' + b"[" * 4000 + b"]" * 4000 + b"}", "must be JSON"),  # nested past Python's recursion limit
    (json.dumps({"move": a_move(), "replace": "yes"}).encode(), "replace must be true or false"),
    (json.dumps({"move": a_move(), "force": True}).encode(), "no field 'force'"),
])
def test_malformed_requests_are_refused(server, data, says):
    status, body = post_raw(server, "/api/editor/moves", data)
    assert status == 422 and body["detail"]["code"] == "invalid_move" and says in body["detail"]["message"], body


def test_an_oversized_request_is_refused_with_too_large(server):
    status, body = save(server, a_move(description="x" * 20000))
    assert status == 413 and body["detail"]["code"] == "too_large"


def test_every_library_error_code_has_its_documented_status():
    assert ERROR_STATUS == {"invalid_name": 422, "builtin_move": 409, "move_exists": 409, "invalid_move": 422,
                            "library_full": 507, "too_large": 413, "library_unavailable": 503,
                            "move_not_found": 404}


# ---------------------------------------------------------------------------------------------- saving
def test_a_saved_move_is_listed_and_needs_a_rebuild_before_it_is_offered(server, user_dir):
    status, body = save(server, a_move("ok_listed", description="from the test"))
    assert status == 201 and body["rebuild_needed"] and not body["offered"]
    assert body["move"]["tangles"] == [TANGLE]
    listed = server.get("/api/editor/moves")
    assert "ok_listed" in [m["name"] for m in listed["moves"]]
    assert "ok_listed" not in [m["name"] for m in server.get("/api/moves")["moves"]]
    assert "ok_listed" in server.get("/api/editor")["user"]
    status, body = save(server, a_move("ok_listed"))
    assert status == 409 and body["detail"]["code"] == "move_exists"
    status, body = save(server, a_move("ok_listed", display_name="Renamed"), replace=True)
    assert status == 201
    saved = json.loads((user_dir / "moves" / "ok_listed.json").read_text())
    assert saved["display_name"] == "Renamed" and saved["format"] == 1


def test_concurrent_saves_lose_nothing_and_never_leave_a_partial_file(server, user_dir):
    distinct = [a_move(f"ok_many_{k}", tangles=_tangle(writhe=round(0.01 * k, 2))) for k in range(16)]
    contested = [a_move("ok_contested", tangles=_tangle(writhe=round(0.02 * k, 2))) for k in range(8)]
    replaced = [a_move("ok_replaced", tangles=_tangle(writhe=round(0.03 * k, 2))) for k in range(8)]
    jobs = [(m, None) for m in distinct + contested] + [(m, True) for m in replaced]
    with ThreadPoolExecutor(len(jobs)) as pool:
        results = list(pool.map(lambda job: save(server, *job), jobs))
    assert all(status == 201 for status, _ in results[:16]), results[:16]
    contested_results = results[16:24]
    assert sum(status == 201 for status, _ in contested_results) == 1
    assert all(body["detail"]["code"] == "move_exists" for status, body in contested_results if status != 201)
    assert all(status == 201 for status, _ in results[24:])
    files = user_files(user_dir)
    assert not [f for f in files if not f.endswith(".json")], f"temporary files left: {files}"
    moves = load_moves(load_skeleton(), user_dir / "moves")  # every file parses and names itself
    assert {f"ok_many_{k}" for k in range(16)} | {"ok_contested", "ok_replaced"} <= set(moves)
    for k in range(16):
        assert moves[f"ok_many_{k}"].tangles[0].writhe == pytest.approx(0.01 * k)
    assert moves["ok_replaced"].tangles[0].writhe in [round(0.03 * k, 2) for k in range(8)]
    winner = next(body["move"] for status, body in contested_results if status == 201)
    assert moves["ok_contested"].to_dict()["tangles"] == winner["tangles"]


def test_a_user_move_can_be_deleted_but_a_built_in_one_never(server, user_dir):
    assert save(server, a_move("ok_deleted"))[0] == 201
    status, body = server.request("DELETE", "/api/editor/moves/ok_deleted")
    assert status == 200 and body == {"deleted": "ok_deleted", "offered": False, "rebuild_needed": True}
    assert "ok_deleted.json" not in user_files(user_dir)
    assert "ok_deleted" not in server.get("/api/editor")["user"]
    status, body = server.request("DELETE", "/api/editor/moves/ok_deleted")
    assert status == 404 and body["detail"]["code"] == "move_not_found"
    builtin = MOVES_DIR / "rear_choke.json"
    digest = hashlib.sha256(builtin.read_bytes()).hexdigest()
    status, body = server.request("DELETE", "/api/editor/moves/rear_choke")
    assert status == 409 and body["detail"]["code"] == "builtin_move"
    assert hashlib.sha256(builtin.read_bytes()).hexdigest() == digest
    for bad in ("Rear_Choke", "x.json", "_hidden", "a" * 49, "a..b"):  # ("a/b" is another route: 405)
        status, body = server.request("DELETE", f"/api/editor/moves/{bad}")
        assert status == 422 and body["detail"]["code"] == "invalid_name", (bad, body)


# ---------------------------------------------------------------------------------------------- rebuilds
def test_a_failing_rebuild_is_reported_and_the_fsm_in_use_stays(tmp_path):
    # A hand-made file the builder cannot read (the API would never write one): the build must fail.
    (tmp_path / "moves").mkdir()
    (tmp_path / "moves" / "broken.json").write_text('{"format": 1, "name": "broken", ')
    with LiveServer({"user_dir": tmp_path}) as live:
        before = live.get("/api/moves")
        assert before["fsm"] and "broken" not in [m["name"] for m in before["moves"]]
        status, started = live.request("POST", "/api/editor/rebuild", {})
        assert status == 202 and started["job"]["state"] == "running"
        status, again = live.request("POST", "/api/editor/rebuild", {})
        assert status == 409 and again["detail"]["code"] == "rebuild_running"
        assert again["detail"]["job"]["id"] == started["job"]["id"]
        job = wait_for_job(live, started["job"]["id"])
        assert job["state"] == "failed" and "cannot read move" in job["error"] and "broken" in job["error"]
        # the build's records became text lines: none of its JSON reaches the log
        assert job["log"][-1] == f"failed: {job['error']}" and not any(line.startswith("{") for line in job["log"])
        assert live.get("/api/editor/rebuild")["job"]["id"] == job["id"]
        assert live.get("/api/moves") == before
        assert live.get("/healthz")["fsm"] is True
        assert not (tmp_path / "fsm.json").exists()
        assert [p.name for p in tmp_path.iterdir()] == ["moves"], "the rebuild's work directory is removed"
        status, missing = live.request("GET", "/api/editor/rebuild/nope")
        assert status == 404 and missing["detail"]["code"] == "job_not_found"

        # The way out of a library the builder refuses: delete the move, and the next rebuild succeeds.
        status, body = live.request("DELETE", "/api/editor/moves/broken")
        assert status == 200 and body["deleted"] == "broken"
        status, started = live.request("POST", "/api/editor/rebuild", {})
        job = wait_for_job(live, started["job"]["id"])
        assert job["state"] == "succeeded" and job["user_moves"] == [], job
        built = len(before["moves"])
        assert job["done"] == job["total"] == built and job["progress"] == 1.0
        assert f"building the FSM from {built} moves" in "\n".join(job["log"]) and "wrote the new FSM" in job["log"]
        assert sorted(job["moves"]) == sorted(m["name"] for m in before["moves"])


def test_a_full_or_unwritable_library_refuses_with_its_code(tmp_path):
    from topowrestle.editor.library import LibraryError, MoveLibrary

    full = MoveLibrary(load_skeleton(), tmp_path / "moves", max_user_moves=1)
    full.save(a_move("ok_first"))
    with pytest.raises(LibraryError) as refused:
        full.save(a_move("ok_second"))
    assert refused.value.code == "library_full" and refused.value.status == 507
    full.save(a_move("ok_first", display_name="Again"), replace=True)  # replacing does not need room
    blocker = tmp_path / "a_file"
    blocker.write_text("not a directory")
    with pytest.raises(LibraryError) as refused:
        MoveLibrary(load_skeleton(), blocker / "moves").save(a_move("ok_x"))
    assert refused.value.code == "library_unavailable" and refused.value.status == 503
