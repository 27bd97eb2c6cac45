"""bvs.web.pages: file answers and JSON errors shared by the web tools."""

from __future__ import annotations

import json

from starlette.applications import Starlette
from starlette.exceptions import HTTPException
from starlette.routing import Route
from starlette.testclient import TestClient

from bvs.web.pages import file_response, http_error, json_error, static_file


def _body(resp):
    return json.loads(resp.body)


def test_file_response_media_type_and_cache(tmp_path):
    (tmp_path / "a.js").write_text("x = 1;")
    r = file_response(tmp_path / "a.js")
    assert r.body == b"x = 1;" and r.media_type.startswith("text/javascript")
    assert r.headers["Cache-Control"] == "no-store"
    r = file_response(tmp_path / "a.js", cache=True)
    assert r.headers["Cache-Control"] == "private, max-age=3600"
    (tmp_path / "b.bin").write_bytes(b"\0")
    assert file_response(tmp_path / "b.bin").media_type == "application/octet-stream"


def test_unreadable_file_is_a_404_naming_it(tmp_path):
    r = file_response(tmp_path / "gone.png")
    assert r.status_code == 404 and _body(r) == {"error": "cannot read gone.png"}


def test_static_file_refuses_names_outside_the_folder(tmp_path):
    (tmp_path / "s").mkdir()
    (tmp_path / "s" / "ok.css").write_text("p {}")
    (tmp_path / "secret.txt").write_text("no")
    assert static_file(tmp_path / "s", "ok.css").body == b"p {}"
    for name in ("", "../secret.txt", "..\\secret.txt", ".hidden", "a/b.css"):
        r = static_file(tmp_path / "s", name)
        assert r.status_code == 404 and _body(r) == {"error": f"no static file {name!r}"}


def test_json_error_carries_extra_fields():
    r = json_error(409, "stale", reload=True)
    assert r.status_code == 409 and _body(r) == {"error": "stale", "reload": True}


def test_http_error_names_path_and_method():
    app = Starlette(routes=[Route("/only-post", lambda request: json_error(200, "x"),
                                  methods=["POST"])],
                    exception_handlers={HTTPException: http_error})
    c = TestClient(app)
    r = c.get("/nope")
    assert r.status_code == 404 and r.json() == {"error": "no such page /nope"}
    r = c.get("/only-post")
    assert r.status_code == 405 and r.json() == {"error": "cannot GET /only-post"}
