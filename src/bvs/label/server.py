"""The labelling tool's HTTP server (standard library ``http.server``, loopback only).

Endpoints (``V`` = video name, ``N`` = frame number, both as query parameters):

* ``GET /`` and ``GET /static/FILE``: the browser UI.
* ``GET /api/frames``: frames to label and progress
  ``{"frames": [{"video", "frame", "labelled"}], "videos": {V: {"labelled", "total"}},
  "labelled", "total", "start", "step"}``.
* ``GET /api/frame?video=V&frame=N``: ``{"video", "frame", "width", "height",
  "polygons" (list or null), "has_mask"}``.
* ``GET /api/image?video=V&frame=N``: the left image (PNG).
* ``GET /api/mask?video=V&frame=N``: the saved mask (PNG), 404 when unlabelled.
* ``POST /api/save?video=V&frame=N`` with JSON ``{"polygons": [...], "overwrite": bool}``:
  rasterises with :func:`bvs.label.mask.label_mask`, writes mask and JSON atomically and
  answers ``{"ok", "pixels", "dropped", "labelled", "total"}``. A mask that exists without
  polygons JSON (made by another tool) is only replaced with ``"overwrite": true``
  (else 409).

Errors are answered as ``{"error": message}`` with status 400, 404, 409, 413 or 500.
"""

from __future__ import annotations

import ipaddress
import json
import logging
import socket
import threading
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path
from typing import Any
from urllib.parse import parse_qs, urlsplit

import numpy as np

from ..errors import BVSError
from . import dataset as ds
from .mask import LabelError, connected_to_bottom, normalize_polygons, rasterize_polygons

log = logging.getLogger("bvs.label")

STATIC = Path(__file__).resolve().parent / "static"
MAX_BODY = 8 * 1024 * 1024
_TYPES = {".html": "text/html; charset=utf-8", ".js": "text/javascript; charset=utf-8",
          ".css": "text/css; charset=utf-8", ".png": "image/png", ".svg": "image/svg+xml"}


class _HTTPError(Exception):
    def __init__(self, status: int, message: str):
        super().__init__(message)
        self.status = status


def check_loopback(host: str) -> None:
    """Raise BVSError unless ``host`` names a loopback address."""
    try:
        infos = socket.getaddrinfo(host, None)
    except OSError as exc:
        raise BVSError(f"--host {host}: cannot resolve ({exc})") from None
    for info in infos:
        if not ipaddress.ip_address(info[4][0].split("%")[0]).is_loopback:
            raise BVSError(f"--host {host}: the labelling tool serves on loopback addresses "
                           "only (e.g. 127.0.0.1)")


class LabelServer:
    """A running labelling server; create it with :func:`serve`.

    Attributes
    ----------
    url : str
        ``http://HOST:PORT/``.
    root : pathlib.Path
        The dataset folder.
    frames : list of Frame
        The frames to label.
    """

    def __init__(self, root: Path, host: str, port: int, start: int, step: int):
        self.root = root
        self.start = start
        self.step = step
        self.frames = ds.list_frames(root, start, step)
        self._index = {(f.video, f.number): f for f in self.frames}
        self._lock = threading.Lock()
        check_loopback(host)
        family = socket.AF_INET6 if ":" in host else socket.AF_INET

        class _Server(ThreadingHTTPServer):
            address_family = family
            daemon_threads = True

        handler = type("Handler", (_Handler,), {"app": self})
        self.httpd = _Server((host, port), handler)
        h, p = self.httpd.server_address[:2]
        self.host, self.port = h, p
        shown = f"[{h}]" if ":" in h else h
        self.url = f"http://{shown}:{p}/"
        self._thread: threading.Thread | None = None
        self._closed = False

    # -- lifecycle -----------------------------------------------------------------------
    def start_background(self) -> LabelServer:
        self._thread = threading.Thread(target=self.httpd.serve_forever, args=(0.05,),
                                        name="bvs-label",
                                        daemon=True)
        self._thread.start()
        return self

    def wait(self) -> None:
        """Block until :meth:`shutdown` (or KeyboardInterrupt)."""
        while self._thread is not None and self._thread.is_alive():
            self._thread.join(0.5)

    def shutdown(self) -> None:
        """Stop serving and close the socket (idempotent)."""
        if self._closed:
            return
        self._closed = True
        if self._thread is not None:
            self.httpd.shutdown()
        self.httpd.server_close()
        if self._thread is not None:
            self._thread.join(5)

    def __enter__(self) -> LabelServer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.shutdown()

    # -- application ---------------------------------------------------------------------
    def frame(self, query: dict[str, list[str]]) -> ds.Frame:
        video = query.get("video", [None])[0]
        number = query.get("frame", [None])[0]
        if video is None or number is None:
            raise _HTTPError(400, "query parameters 'video' and 'frame' are required")
        try:
            n = int(number)
        except ValueError:
            raise _HTTPError(400, f"frame must be an integer, not {number!r}") from None
        f = self._index.get((video, n))
        if f is None:
            raise _HTTPError(404, f"video {video!r} frame {n} is not a frame to label "
                                  f"(start {self.start}, step {self.step})")
        return f

    def progress(self) -> dict[str, Any]:
        frames, videos = [], {}
        for f in self.frames:
            done = ds.mask_path(self.root, f).is_file()
            frames.append({"video": f.video, "frame": f.number, "labelled": done})
            v = videos.setdefault(f.video, {"labelled": 0, "total": 0})
            v["total"] += 1
            v["labelled"] += int(done)
        return {"dataset": str(self.root), "start": self.start, "step": self.step,
                "frames": frames, "videos": videos,
                "labelled": sum(v["labelled"] for v in videos.values()),
                "total": len(frames)}

    def frame_info(self, f: ds.Frame) -> dict[str, Any]:
        h, w = ds.image_size(ds.image_path(self.root, f))
        return {"video": f.video, "frame": f.number, "width": w, "height": h,
                "polygons": ds.read_polygons(self.root, f),
                "has_mask": ds.mask_path(self.root, f).is_file()}

    def save(self, f: ds.Frame, body: Any) -> dict[str, Any]:
        if not isinstance(body, dict) or "polygons" not in body:
            raise _HTTPError(400, "request body must be a JSON object with 'polygons'")
        try:
            polygons = normalize_polygons(body["polygons"])
        except LabelError as exc:
            raise _HTTPError(400, str(exc)) from None
        h, w = ds.image_size(ds.image_path(self.root, f))
        with self._lock:
            mp = ds.mask_path(self.root, f)
            if (mp.is_file() and not ds.polygons_path(self.root, f).is_file()
                    and body.get("overwrite") is not True):
                raise _HTTPError(409, f"{mp} exists without polygons JSON; send "
                                      "'overwrite': true to replace it")
            raw = rasterize_polygons((h, w), polygons)
            mask = connected_to_bottom(raw)
            ds.write_label(self.root, f, mask, polygons)
        prog = self.progress()
        return {"ok": True, "video": f.video, "frame": f.number,
                "pixels": int(np.count_nonzero(mask)),
                "dropped": int(np.count_nonzero(raw) - np.count_nonzero(mask)),
                "labelled": prog["labelled"], "total": prog["total"],
                "videos": prog["videos"]}


class _Handler(BaseHTTPRequestHandler):
    app: LabelServer
    server_version = "bvs-label/1"

    def log_message(self, format: str, *args: Any) -> None:  # noqa: A002
        log.debug("%s %s", self.address_string(), format % args)

    # -- responses -----------------------------------------------------------------------
    def _send(self, status: int, body: bytes, ctype: str, cache: bool = False) -> None:
        self.send_response(status)
        self.send_header("Content-Type", ctype)
        self.send_header("Content-Length", str(len(body)))
        self.send_header("Cache-Control", "max-age=3600" if cache else "no-store")
        self.send_header("X-Content-Type-Options", "nosniff")
        self.end_headers()
        if self.command != "HEAD":
            self.wfile.write(body)

    def _json(self, obj: Any, status: int = 200) -> None:
        self._send(status, json.dumps(obj).encode("utf-8"), "application/json")

    def _file(self, path: Path, cache: bool = False) -> None:
        try:
            data = path.read_bytes()
        except OSError:
            raise _HTTPError(404, f"cannot read {path.name}") from None
        self._send(200, data, _TYPES.get(path.suffix, "application/octet-stream"), cache)

    def _guard(self, fn) -> None:
        try:
            fn()
        except _HTTPError as exc:
            self._json({"error": str(exc)}, exc.status)
        except BVSError as exc:
            self._json({"error": str(exc)}, 500)
        except Exception as exc:  # keep serving; report it
            log.exception("label server error")
            self._json({"error": f"internal error: {exc}"}, 500)

    # -- routes --------------------------------------------------------------------------
    def do_GET(self) -> None:
        self._guard(self._get)

    def do_HEAD(self) -> None:
        self._guard(self._get)

    def do_POST(self) -> None:
        self._guard(self._post)

    def _get(self) -> None:
        url = urlsplit(self.path)
        q = parse_qs(url.query)
        app = self.app
        if url.path in ("/", "/index.html"):
            self._file(STATIC / "index.html")
        elif url.path.startswith("/static/"):
            name = url.path[len("/static/"):]
            if not name or "/" in name or "\\" in name or name.startswith("."):
                raise _HTTPError(404, f"no static file {name!r}")
            self._file(STATIC / name)
        elif url.path == "/api/frames":
            self._json(app.progress())
        elif url.path == "/api/frame":
            self._json(app.frame_info(app.frame(q)))
        elif url.path == "/api/image":
            self._file(ds.image_path(app.root, app.frame(q)), cache=True)
        elif url.path == "/api/mask":
            f = app.frame(q)
            if not ds.mask_path(app.root, f).is_file():
                raise _HTTPError(404, f"{f.video} {f.name}: no mask yet")
            self._file(ds.mask_path(app.root, f))
        else:
            raise _HTTPError(404, f"no such page {url.path}")

    def _post(self) -> None:
        url = urlsplit(self.path)
        if url.path != "/api/save":
            raise _HTTPError(404, f"cannot POST to {url.path}")
        f = self.app.frame(parse_qs(url.query))
        try:
            length = int(self.headers.get("Content-Length", ""))
        except ValueError:
            raise _HTTPError(411, "Content-Length required") from None
        if length > MAX_BODY:
            raise _HTTPError(413, f"request body over {MAX_BODY} bytes")
        raw = self.rfile.read(length)
        try:
            body = json.loads(raw.decode("utf-8"))
        except (UnicodeDecodeError, ValueError) as exc:
            raise _HTTPError(400, f"request body is not JSON: {exc}") from None
        self._json(self.app.save(f, body))


def serve(dataset: str | Path, port: int = 0, host: str = "127.0.0.1", start: int = 30,
          step: int = 5) -> LabelServer:
    """Start the labelling server in a background thread.

    Parameters
    ----------
    dataset : path
        Dataset folder (see :mod:`bvs.label.dataset`).
    port : int
        TCP port; 0 picks a free one.
    host : str
        Loopback address to bind (anything else is refused).
    start, step : int
        Frames ``start, start + step, ...`` are labelled (thesis 4.2.2: 30 and 5).

    Returns
    -------
    LabelServer
        With ``.url`` and ``.shutdown()``.
    """
    root = Path(dataset)
    if not root.is_dir():
        raise BVSError(f"{root}: dataset folder not found")
    return LabelServer(root, host, port, start, step).start_background()
