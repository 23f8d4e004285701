"""Every HTTP endpoint of a real server fuzzed with hypothesis — bodies (JSON with NaN, Infinity, huge
numbers, lone surrogates, deep nesting; raw bytes; wrong types), headers and path parameters: the
answer is never a 5xx (but the documented 503/507 capacity refusals), always JSON where the API says
JSON, and the server's log holds no traceback."""

import http.client
import json
import urllib.parse

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from topowrestle.net.live import LiveServer

pytestmark = [pytest.mark.process, pytest.mark.slow]

#: (method, path template) of every HTTP route; {param} parts are fuzzed.
ROUTES = [("GET", "/healthz"), ("GET", "/metrics"), ("GET", "/api/skeleton"), ("GET", "/api/moves"),
          ("GET", "/api/moves/format"),
          ("POST", "/api/matches"), ("GET", "/api/matches"), ("GET", "/api/matches/{match_id}"),
          ("GET", "/api/editor"), ("GET", "/api/editor/moves"), ("POST", "/api/editor/moves"),
          ("DELETE", "/api/editor/moves/{name}"), ("POST", "/api/editor/rebuild"), ("GET", "/api/editor/rebuild"),
          ("GET", "/api/editor/rebuild/{job_id}"), ("GET", "/api/openapi.json"), ("GET", "/"),
          ("GET", "/api/replays"), ("GET", "/api/replays/{replay_id}"), ("DELETE", "/api/replays/{replay_id}"),
          ("GET", "/api/replays/{replay_id}/frames"), ("GET", "/api/replays/{replay_id}/thumbnail.png")]
#: Capacity refusals the API documents (max_matches / max_bots; the user library full).
CAPACITY = {503, 507}


@pytest.fixture(scope="module")
def server():
    # One rebuild process, nice 19: a fuzzed POST /api/editor/rebuild does start (at most) one rebuild.
    with LiveServer({"max_bots": 2, "max_matches": 32, "rebuild_jobs": 1, "rebuild_nice": 19,
                     "max_user_moves": 5}) as live:
        yield live
        assert live.alive(), live.log()
        assert "Traceback" not in live.log(), live.log()
        assert " 500 " not in live.log(), live.log()


def test_the_route_table_is_every_http_route_of_the_app():
    from topowrestle.net.app import create_app

    app = create_app()
    served = {(method, route.path) for route in app.routes for method in (getattr(route, "methods", None) or ())
              if method != "HEAD" and not route.path.startswith(("/docs", "/redoc", "/api/docs"))}
    assert served - {("GET", "/")} <= set(ROUTES), served - set(ROUTES)


# ---------------------------------------------------------------- strategies
def _json_text(value) -> str:
    return json.dumps(value, allow_nan=True)


scalars = st.one_of(st.none(), st.booleans(), st.integers(-(2**70), 2**70),
                    st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=40),
                    st.sampled_from(["idle", "attacker", "escaper", "sparring", "demo", "front_headlock", ""]))
values = st.recursive(scalars, lambda inner: st.one_of(st.lists(inner, max_size=4),
                                                       st.dictionaries(st.text(max_size=12), inner, max_size=4)),
                      max_leaves=12)
field_names = st.sampled_from(["bot", "bot_seat", "bot_move", "id", "move", "replace", "name", "tangles", "start",
                               "display_name", "format", "\ud800", ""])
# Raw JSON texts that no encoder writes: lone surrogates escaped, 1e400, nesting past any limit.
raw_json = st.one_of(
    st.builds(lambda k, v: f'{{"{k}": {v}}}', st.sampled_from(["bot_seat", "id", "bot", "move", "\\ud800"]),
              st.sampled_from(["NaN", "Infinity", "-Infinity", "1e400", '"\\udfff"', '"\\ud800x"', "[" * 40 + "]" * 40,
                               '{"name": "\\ud83d"}', "true", '"1"', "1.0"])),
    st.integers(1, 3000).map(lambda n: "[" * n + "]" * n),
    st.integers(1, 3000).map(lambda n: '{"a":' * n + "1" + "}" * n),
)
bodies = st.one_of(
    st.none(),
    st.builds(lambda d: _json_text(d).encode(), st.dictionaries(field_names, values, max_size=5)),
    st.builds(lambda v: _json_text(v).encode(), values),
    raw_json.map(str.encode),
    st.binary(max_size=200),
    st.builds(lambda m, r: _json_text({"move": m, "replace": r}).encode(), values, values),
)
header_values = st.text(st.characters(min_codepoint=32, max_codepoint=255, exclude_characters="\x7f"), max_size=40)
content_types = st.sampled_from(["application/json", "application/json; charset=utf-8", "text/plain", "",
                                 "multipart/form-data; boundary=x", "application/x-www-form-urlencoded",
                                 "application/json; charset=latin-1"])
path_params = st.one_of(st.text(max_size=40), st.sampled_from(["..", "../..", "%00", "%ff%fe", "a%2Fb", "é", " ",
                                                               "front_headlock", "x" * 300]))


def _fill(template: str, param: str) -> str:
    if "{" not in template:
        return template
    head = template.split("{", 1)[0]
    if param.startswith("%") or param in ("..", "../.."):
        return head + param  # as written: percent-escapes and dot segments reach the router raw
    return head + urllib.parse.quote(param, safe="")


def request(server: LiveServer, method: str, path: str, body: bytes | None, headers: dict) -> tuple[int, bytes, str]:
    conn = http.client.HTTPConnection("127.0.0.1", server.port, timeout=30)
    try:
        conn.putrequest(method, path, skip_accept_encoding=True)
        for name, value in headers.items():
            conn.putheader(name, value.encode("latin-1"))
        if body is not None:
            conn.putheader("Content-Length", str(len(body)))
        conn.endheaders(body)
        response = conn.getresponse()
        return response.status, response.read(), response.getheader("content-type") or ""
    finally:
        conn.close()


def check(status: int, payload: bytes, content_type: str, what: str) -> None:
    assert status < 500 or status in CAPACITY, f"{what}: {status} {payload[:300]!r}"
    if content_type.startswith("application/json") and payload:  # (HEAD: headers only)
        json.loads(payload, parse_constant=lambda c: pytest.fail(f"{what}: {c} in a JSON reply"))


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture,
                                                                  HealthCheck.too_slow])
@given(route=st.sampled_from(ROUTES), param=path_params, body=bodies, content_type=content_types,
       extra=st.dictionaries(st.sampled_from(["X-Fuzz", "Accept", "Origin", "Cookie", "Transfer-Encoding-Junk",
                                              "If-None-Match", "Range", "Accept-Language"]), header_values,
                             max_size=3))
def test_every_endpoint_answers_fuzzed_requests_without_a_server_error(server, route, param, body, content_type,
                                                                       extra):
    method, template = route
    path = _fill(template, param)
    headers = {**extra, **({"Content-Type": content_type} if content_type else {})}
    status, payload, kind = request(server, method, path, body, headers)
    check(status, payload, kind, f"{method} {path} {body!r:.200}")


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(method=st.sampled_from(["PUT", "PATCH", "OPTIONS", "TRACE", "HEAD", "DELETE", "POST", "GET"]),
       route=st.sampled_from(ROUTES), body=bodies)
def test_wrong_methods_are_refused_cleanly(server, method, route, body):
    path = _fill(route[1], "x")
    status, payload, kind = request(server, method, path, body, {"Content-Type": "application/json"})
    check(status, payload, kind, f"{method} {path}")
