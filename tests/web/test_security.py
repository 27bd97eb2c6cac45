"""The web security layer: token, Host, Origin, content type, malformed requests.

First through Starlette's TestClient (the middleware alone), then against a real uvicorn
server on loopback with raw sockets (every read bounded by a socket timeout), for what only
a real socket shows: half-sent requests, short and negative ``Content-Length``.
"""

from __future__ import annotations

import logging
import socket
import time

import pytest
from starlette.applications import Starlette
from starlette.requests import Request
from starlette.responses import JSONResponse, PlainTextResponse
from starlette.routing import Route, WebSocketRoute
from starlette.testclient import TestClient
from starlette.websockets import WebSocket, WebSocketDisconnect

from bvs.errors import BVSError
from bvs.web import Policy, WebServer, check_host, json_body, json_depth, secure, serve

TOKEN = "s3cret-token-for-tests"
PORT = 8765
BASE = f"http://127.0.0.1:{PORT}"
AUTH = {"Authorization": f"Bearer {TOKEN}"}
JSON = {**AUTH, "Content-Type": "application/json"}
STATE = {"writes": []}


def _page(request: Request):
    return PlainTextResponse("<html>page</html>", media_type="text/html")


def _data(request: Request):
    return JSONResponse({"secret": 42})


def _write(request: Request):
    STATE["writes"].append(json_body(request))
    return JSONResponse({"ok": True})


async def _ws(ws: WebSocket):
    await ws.accept(subprotocol="bvs" if "bvs" in ws.scope["subprotocols"] else None)
    await ws.send_json({"hello": 1})
    await ws.close()


def make_app() -> Starlette:
    return Starlette(routes=[Route("/", _page), Route("/static/app.js", _page),
                             Route("/api/data", _data),
                             Route("/api/write", _write, methods=["POST", "PUT", "DELETE"]),
                             WebSocketRoute("/api/live", _ws)])


@pytest.fixture
def client():
    STATE["writes"].clear()
    return TestClient(secure(make_app(), Policy(token=TOKEN, port=PORT)), base_url=BASE)


# -- token ------------------------------------------------------------------------------
def test_page_is_public_data_needs_token(client):
    assert client.get("/").status_code == 200
    assert client.get("/static/app.js").status_code == 200
    r = client.get("/api/data")
    assert r.status_code == 401 and "token" in r.json()["error"]
    assert r.headers["www-authenticate"].startswith("Bearer")
    assert client.get("/api/data", headers={"Authorization": "Bearer wrong"}).status_code == 403
    assert client.get("/api/data", headers={"Authorization": f"Basic {TOKEN}"}).status_code \
        == 401
    assert client.get("/api/data?token=" + TOKEN).status_code == 401   # header only
    r = client.get("/api/data", headers=AUTH)
    assert r.status_code == 200 and r.json() == {"secret": 42}


def test_unknown_paths_need_the_token_too(client):
    assert client.get("/secret.txt").status_code == 401
    assert client.get("/static/../api/data").status_code in (401, 404)


def test_write_without_token_does_nothing(client):
    assert client.post("/api/write", json={"wipe": True}).status_code == 401
    assert client.post("/api/write", json={"wipe": True},
                       headers={"Authorization": "Bearer x"}).status_code == 403
    assert STATE["writes"] == []


# -- Host and Origin --------------------------------------------------------------------
@pytest.mark.parametrize("host", ["evil.example", f"evil.example:{PORT}", "127.0.0.1",
                                  "127.0.0.1:1", f"127.0.0.2:{PORT}", f"localhost.evil:{PORT}",
                                  ""])
def test_foreign_host_refused(client, host):
    """DNS rebinding: a page of evil.example resolving to 127.0.0.1 sends its own Host."""
    for path in ("/api/data", "/"):
        r = client.get(path, headers={**AUTH, "Host": host})
        assert r.status_code == 400, (path, host)
        assert "Host" in r.json()["error"]


@pytest.mark.parametrize("host", [f"127.0.0.1:{PORT}", f"localhost:{PORT}", f"[::1]:{PORT}",
                                  f"LOCALHOST:{PORT}"])
def test_loopback_hosts_accepted(client, host):
    assert client.get("/api/data", headers={**AUTH, "Host": host}).status_code == 200


@pytest.mark.parametrize("origin", ["http://evil.example", f"http://127.0.0.1:{PORT + 1}",
                                    f"https://127.0.0.1:{PORT}", "null",
                                    f"http://localhost.evil:{PORT}"])
def test_foreign_origin_refused(client, origin):
    r = client.post("/api/write", json={"wipe": True}, headers={**JSON, "Origin": origin})
    assert r.status_code == 403 and "cross-origin" in r.json()["error"]
    assert client.get("/api/data", headers={**AUTH, "Origin": origin}).status_code == 403
    assert client.get("/", headers={"Origin": origin}).status_code == 403
    assert STATE["writes"] == []


def test_same_origin_and_no_origin_accepted(client):
    for origin in (BASE, f"http://localhost:{PORT}", None):
        h = {**JSON, **({"Origin": origin} if origin else {})}
        assert client.post("/api/write", json={"n": 1}, headers=h).status_code == 200
    assert STATE["writes"] == [{"n": 1}] * 3


@pytest.mark.parametrize("site, code", [("cross-site", 403), ("same-site", 403),
                                        ("same-origin", 200), ("none", 200)])
def test_sec_fetch_site(client, site, code):
    """Another port on localhost is "same-site" for a browser: refused for API requests."""
    assert client.get("/api/data", headers={**AUTH, "Sec-Fetch-Site": site}).status_code \
        == code
    assert client.get("/", headers={"Sec-Fetch-Site": site}).status_code == 200


# -- content type and bodies ------------------------------------------------------------
@pytest.mark.parametrize("ctype", ["text/plain", "application/x-www-form-urlencoded",
                                   "multipart/form-data; boundary=x", None,
                                   "application/jsonx"])
@pytest.mark.parametrize("method", ["POST", "PUT", "DELETE"])
def test_state_change_needs_json(client, method, ctype):
    h = {**AUTH, **({"Content-Type": ctype} if ctype else {})}
    r = client.request(method, "/api/write", content=b'{"wipe": true}', headers=h)
    assert r.status_code == 415 and "application/json" in r.json()["error"]
    assert STATE["writes"] == []


def test_json_with_charset_accepted(client):
    h = {**AUTH, "Content-Type": "application/json; charset=utf-8"}
    assert client.post("/api/write", content=b'{"a": [1, 2]}', headers=h).status_code == 200
    assert STATE["writes"] == [{"a": [1, 2]}]


@pytest.mark.parametrize("body, msg", [
    (b"{not json", "not JSON"),
    (b"\xff\xfe", "UTF-8"),
    (b"[" * 100_000, "deeper"),
    (b"[" * 100_000 + b"]" * 100_000, "deeper"),
    (b'{"a":' * 65 + b"1" + b"}" * 65, "deeper"),
])
def test_malformed_json_is_400(client, body, msg):
    r = client.post("/api/write", content=body, headers=JSON)
    assert r.status_code == 400 and msg in r.json()["error"]
    assert STATE["writes"] == []


def test_json_depth_limit_is_inclusive(client):
    body = b"[" * 64 + b"]" * 64
    assert client.post("/api/write", content=body, headers=JSON).status_code == 200
    assert json_depth(STATE["writes"][0]) == 64


def test_body_too_large(client):
    app = secure(make_app(), Policy(token=TOKEN, port=PORT, max_body=1000))
    c = TestClient(app, base_url=BASE)
    r = c.post("/api/write", content=b"[" + b"1," * 600 + b"1]", headers=JSON)
    assert r.status_code == 413

    def chunks():                       # no Content-Length: counted while read
        for _ in range(100):
            yield b" " * 100
    r = c.post("/api/write", content=chunks(), headers=JSON)
    assert r.status_code == 413
    assert STATE["writes"] == []


def test_security_headers(client):
    r = client.get("/api/data", headers=AUTH)
    assert r.headers["x-content-type-options"] == "nosniff"
    assert r.headers["x-frame-options"] == "DENY"
    assert r.headers["referrer-policy"] == "no-referrer"
    assert "frame-ancestors 'none'" in r.headers["content-security-policy"]
    assert r.headers["cache-control"] == "no-store"
    assert client.get("/api/data").headers["x-frame-options"] == "DENY"   # refusals too


# -- WebSocket --------------------------------------------------------------------------
def test_websocket_needs_origin_and_token(client):
    host = {"Host": f"127.0.0.1:{PORT}"}         # the WebSocket test session ignores base_url
    ok = {**host, "Origin": BASE}
    with client.websocket_connect("/api/live", headers=dict(ok),  # (it adds to the dict)
                                  subprotocols=["bvs", "bvs-token." + TOKEN]) as ws:
        assert ws.receive_json() == {"hello": 1}
        assert ws.accepted_subprotocol == "bvs"
    for headers, protos in [(ok, []), (ok, ["bvs-token.wrong"]),
                            (host, ["bvs-token." + TOKEN]),
                            ({**host, "Origin": "http://evil.example"}, ["bvs-token." + TOKEN]),
                            ({"Origin": BASE}, ["bvs-token." + TOKEN])]:
        with pytest.raises(WebSocketDisconnect):
            with client.websocket_connect("/api/live", headers=dict(headers),
                                          subprotocols=protos):
                pass


# -- policy and binding -----------------------------------------------------------------
def test_policy_public_paths_and_hosts():
    p = Policy(token="t", port=5000, public=("/", "/assets/*"))
    assert p.is_public("/") and p.is_public("/assets/x.js")
    assert not p.is_public("/api/x") and not p.is_public("/index.html")
    assert "localhost:5000" in p.hosts and "127.0.0.1:5000" in p.hosts
    assert "http://[::1]:5000" in p.origins and "127.0.0.1" not in p.hosts
    with pytest.raises(ValueError):
        Policy(token="", port=1)


def test_non_loopback_needs_explicit_argument(caplog):
    with pytest.raises(BVSError, match="loopback"):
        check_host("0.0.0.0")
    with pytest.raises(BVSError, match="--allow-remote"):
        WebServer(make_app(), host="0.0.0.0", port=0)
    with caplog.at_level(logging.WARNING, logger="bvs.web"):
        check_host("0.0.0.0", allow_remote=True)
    assert "non-loopback" in caplog.text
    check_host("127.0.0.1")
    check_host("localhost")


# -- a real server ----------------------------------------------------------------------
@pytest.fixture
def live():
    STATE["writes"].clear()
    srv = serve(make_app(), port=0, token=TOKEN, header_timeout=1.0, keep_alive=1.0,
                body_timeout=1.0, max_body=10_000)
    yield srv
    srv.shutdown()


def exchange(srv, data: bytes, wait: float = 8.0) -> bytes:
    """Send raw bytes; return everything the server sends until it closes (bounded)."""
    with socket.create_connection(("127.0.0.1", srv.port), timeout=wait) as s:
        s.sendall(data)
        out = b""
        while chunk := s.recv(65536):   # socket.timeout fails the test: no hang allowed
            out += chunk
        return out


def status_of(reply: bytes) -> int:
    return int(reply.split(b" ", 2)[1]) if reply.startswith(b"HTTP/1.1 ") else 0


def request(srv, method="GET", path="/api/data", headers=None, body=b"",
            length: str | None = None) -> bytes:
    h = {"Host": f"127.0.0.1:{srv.port}", "Connection": "close", **AUTH, **(headers or {})}
    if body or length is not None:
        h["Content-Length"] = length if length is not None else str(len(body))
    head = f"{method} {path} HTTP/1.1\r\n" + "".join(f"{k}: {v}\r\n" for k, v in h.items())
    return head.encode("latin-1") + b"\r\n" + body


def test_live_server_checks(live):
    assert live.url == f"http://127.0.0.1:{live.port}/#token={TOKEN}"
    assert status_of(exchange(live, request(live))) == 200
    no_token = request(live).replace(f"Authorization: Bearer {TOKEN}\r\n".encode(), b"")
    assert status_of(exchange(live, no_token)) == 401
    assert status_of(exchange(live, request(live, headers={"Host": "evil.example"}))) == 400
    foreign = {"Origin": "http://127.0.0.1:1", "Content-Type": "application/json"}
    assert status_of(exchange(live, request(live, "POST", "/api/write", foreign, b"{}"))) == 403
    plain = {"Content-Type": "text/plain"}
    assert status_of(exchange(live, request(live, "POST", "/api/write", plain, b"{}"))) == 415
    assert STATE["writes"] == []


JSONH = {"Content-Type": "application/json"}


@pytest.mark.parametrize("length, body, code", [
    ("-5", b"{}", 400),                 # negative
    ("abc", b"{}", 400),                # not a number
    ("+2", b"{}", 400),
    ("100", b"{}", 408),                # short: the rest never comes
    ("999999999", b"{}", 413),          # huge: refused before reading
    (None, b"[" * 20_000, 413),         # over max_body
    (None, b"[" * 5_000, 400),          # deep
    (None, b"{oops", 400),
])
def test_live_malformed_requests_are_4xx(live, length, body, code):
    reply = exchange(live, request(live, "POST", "/api/write", JSONH, body, length))
    assert status_of(reply) == code, reply[:200]
    assert STATE["writes"] == []
    assert status_of(exchange(live, request(live))) == 200      # still serving


def test_live_half_request_is_closed_by_timeout(live):
    """Headers that never finish: the server closes the socket (no hung connection)."""
    reply = exchange(live, b"GET /api/data HTTP/1.1\r\nHost: 127.0.0.1\r\n")
    assert reply == b""
    assert exchange(live, b"") == b""                        # a silent connection too


def test_live_dribbled_headers_do_not_reset_the_deadline(live):
    with socket.create_connection(("127.0.0.1", live.port), timeout=8) as s:
        s.sendall(b"GET /api/data HTTP/1.1\r\n")
        closed = False
        for _ in range(40):                                  # 40 x 0.2 s: bounded
            try:
                s.sendall(b"X")
            except OSError:
                closed = True
                break
            time.sleep(0.2)
        if not closed:
            s.settimeout(2)
            try:
                closed = s.recv(1) == b""
            except ConnectionError:
                closed = True
            except TimeoutError:                             # still open: the bug
                closed = False
    assert closed


def test_live_keep_alive_then_stall(live):
    """A second request on a kept-alive connection that stops half-way is closed too."""
    first = request(live).replace(b"Connection: close", b"Connection: keep-alive")
    with socket.create_connection(("127.0.0.1", live.port), timeout=8) as s:
        s.sendall(first)
        out = s.recv(65536)                                  # the first answer ...
        s.sendall(b"GET /api/data HTTP/1.1\r\nHost: 127.0.0.1")   # ... then half a request
        while chunk := s.recv(65536):
            out += chunk
    assert status_of(out) == 200 and out.count(b"HTTP/1.1 ") == 1
