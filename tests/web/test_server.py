"""WebServer: binding, URL with token, start/stop (the checks are in test_security.py)."""

from __future__ import annotations

import socket
import urllib.error
import urllib.request

import pytest
from starlette.applications import Starlette
from starlette.responses import JSONResponse
from starlette.routing import Route

from bvs.errors import BVSError
from bvs.web import WebServer, is_loopback, serve


def make_app() -> Starlette:
    return Starlette(routes=[Route("/api/ping", lambda r: JSONResponse({"pong": True}))])


def fetch(srv, path, headers=None):
    req = urllib.request.Request(srv.base_url + path, headers=headers or {})
    with urllib.request.urlopen(req, timeout=10) as r:
        return r.status, r.read()


def test_url_carries_token_and_free_port():
    with WebServer(make_app(), port=0) as srv:
        assert srv.port > 0 and srv.base_url == f"http://127.0.0.1:{srv.port}"
        assert srv.url == f"{srv.base_url}/#token={srv.token}" and len(srv.token) >= 43
        assert fetch(srv, "/api/ping", srv.headers()) == (200, b'{"pong":true}')
        with pytest.raises(urllib.error.HTTPError) as ei:
            fetch(srv, "/api/ping")
        assert ei.value.code == 401
    with WebServer(make_app(), port=0) as other:
        assert other.token != srv.token                  # a fresh token per session


def test_given_port_and_token():
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    srv = serve(make_app(), port=port, token="fixed")
    try:
        assert srv.port == port and srv.url.endswith("/#token=fixed")
        assert fetch(srv, "/api/ping", {"Authorization": "Bearer fixed"})[0] == 200
        with pytest.raises(BVSError, match="cannot listen"):    # port taken
            WebServer(make_app(), port=port)
    finally:
        srv.shutdown()


def test_ipv6_loopback():
    if not socket.has_ipv6:
        pytest.skip("no IPv6")
    try:
        srv = serve(make_app(), host="::1", port=0)
    except BVSError as exc:
        pytest.skip(f"no IPv6 loopback here ({exc})")
    try:
        assert srv.base_url.startswith("http://[::1]:")
        assert fetch(srv, "/api/ping", srv.headers())[0] == 200
    finally:
        srv.shutdown()


def test_is_loopback():
    assert is_loopback("127.0.0.1") and is_loopback("localhost") and is_loopback("::1")
    assert not is_loopback("0.0.0.0") and not is_loopback("8.8.8.8")
    with pytest.raises(BVSError, match="cannot resolve"):
        is_loopback("no-such-host.invalid")


def test_shutdown_is_clean():
    srv = serve(make_app(), port=0)
    port = srv.port
    with socket.create_connection(("127.0.0.1", port), timeout=5):   # an idle client
        srv.shutdown()
    assert not srv._thread.is_alive()
    with pytest.raises(OSError):
        socket.create_connection(("127.0.0.1", port), timeout=2).close()
    srv.shutdown()                                                    # idempotent
