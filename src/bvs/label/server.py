"""The labelling tool's web app (Starlette, served through :mod:`bvs.web`).

The page (``/``, ``/static/*``) is public; every ``/api/*`` request needs the session token
as ``Authorization: Bearer TOKEN`` (the page reads it from ``#token=`` in the URL the tool
prints) and passes the checks of :mod:`bvs.web.security` (Host, Origin, JSON only).

Endpoints (``V`` = video name, ``N`` = frame number, both as query parameters):

* ``GET /api/frames``: frames to label and progress
  ``{"frames": [{"video", "frame", "labelled"}], "videos": {V: {"labelled", "total"}},
  "labelled", "total", "start", "step"}``.
* ``GET /api/frame?video=V&frame=N``: ``{"video", "frame", "width", "height",
  "polygons" (list or null), "has_mask"}``; the label's version is the ``ETag`` header.
* ``GET /api/image?video=V&frame=N``: the left image (PNG).
* ``GET /api/mask?video=V&frame=N``: the saved mask (PNG), 404 when unlabelled.
* ``POST /api/save?video=V&frame=N`` with JSON ``{"polygons": [...], "version": ETAG,
  "overwrite": bool}``: rasterises with :func:`bvs.label.mask.label_mask`, writes mask and
  JSON as one unit (:mod:`bvs.label.store`) and answers ``{"ok", "pixels", "dropped",
  "labelled", "total", "videos", "version"}``. 409 with ``"conflict": "stale"`` and
  ``"reload": true`` when ``version`` is not the label's current version (someone else
  saved the frame since it was loaded; omit ``version`` to write unconditionally); 409
  with ``"conflict": "foreign"`` when a mask exists without polygons JSON and
  ``"overwrite"`` is not true.

Errors are answered as ``{"error": message}`` with status 400, 401, 403, 404, 409, 413,
415 or 500 (500 only for a dataset fault on the server side, e.g. an unreadable image).
"""

from __future__ import annotations

import logging
import threading
from pathlib import Path
from typing import Any

import numpy as np
from starlette.applications import Starlette
from starlette.exceptions import HTTPException
from starlette.requests import Request
from starlette.responses import JSONResponse, Response
from starlette.routing import Route

from ..errors import BVSError
from ..web import WebServer, json_body
from ..web.pages import file_response, http_error, static_file
from . import dataset as ds
from . import store
from .mask import LabelError, connected_to_bottom, normalize_polygons, rasterize_polygons

log = logging.getLogger("bvs.label")

STATIC = Path(__file__).resolve().parent / "static"
MAX_BODY = 8 * 1024 * 1024


class _HTTPError(Exception):
    def __init__(self, status: int, message: str, **extra: Any):
        super().__init__(message)
        self.status = status
        self.extra = extra


class LabelApp:
    """The labelling tool's state and handlers (no sockets; see :class:`LabelServer`).

    Parameters
    ----------
    root : pathlib.Path
        The dataset folder.
    start, step : int
        Frames ``start, start + step, ...`` are labelled.
    """

    def __init__(self, root: Path, start: int, step: int):
        self.root = root
        self.start = start
        self.step = step
        self.frames = ds.list_frames(root, start, step)
        self._index = {(f.video, f.number): f for f in self.frames}
        self._lock = threading.Lock()
        for p in ds.heal_labels(root):
            log.warning("%s: restored from its polygons (a save was interrupted)", p)

    # -- helpers -------------------------------------------------------------------------
    def frame(self, request: Request) -> ds.Frame:
        video = request.query_params.get("video")
        number = request.query_params.get("frame")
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
        """Frames to label, which are labelled, and counts per video."""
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

    def frame_info(self, f: ds.Frame) -> tuple[dict[str, Any], str]:
        """The frame's description and its label version."""
        ds.heal_label(self.root, f)
        h, w = ds.image_size(ds.image_path(self.root, f))
        info = {"video": f.video, "frame": f.number, "width": w, "height": h,
                "polygons": ds.read_polygons(self.root, f),
                "has_mask": ds.mask_path(self.root, f).is_file()}
        return info, ds.label_version(self.root, f)

    def save(self, f: ds.Frame, body: Any) -> dict[str, Any]:
        """Validate, rasterise and save a label; see the module docstring for the reply."""
        if not isinstance(body, dict) or "polygons" not in body:
            raise _HTTPError(400, "request body must be a JSON object with 'polygons'")
        try:
            polygons = normalize_polygons(body["polygons"])
        except LabelError as exc:
            raise _HTTPError(400, str(exc)) from None
        expect = body.get("version")
        if expect is not None and not isinstance(expect, str):
            raise _HTTPError(400, "'version' must be the string the frame was loaded with")
        if expect is not None:
            expect = expect.strip('"')
        h, w = ds.image_size(ds.image_path(self.root, f))
        raw = rasterize_polygons((h, w), polygons)
        mask = connected_to_bottom(raw)
        with self._lock:
            try:
                new = ds.write_label(self.root, f, mask, polygons, expect=expect,
                                     overwrite=body.get("overwrite") is True)
            except store.StaleLabel as exc:
                raise _HTTPError(409, f"{f.video} {f.name} was saved by someone else since "
                                      "you loaded it: reload the frame (r) to see their "
                                      "label, then edit and save again",
                                 conflict="stale", reload=True, version=exc.current) from None
            except store.ForeignMask as exc:
                raise _HTTPError(409, str(exc), conflict="foreign") from None
        prog = self.progress()
        return {"ok": True, "video": f.video, "frame": f.number,
                "pixels": int(np.count_nonzero(mask)),
                "dropped": int(np.count_nonzero(raw) - np.count_nonzero(mask)),
                "labelled": prog["labelled"], "total": prog["total"],
                "videos": prog["videos"], "version": new}

    # -- routes --------------------------------------------------------------------------
    def asgi(self) -> Starlette:
        """The Starlette app (to be served through :class:`bvs.web.WebServer`)."""
        def guard(fn):
            def endpoint(request: Request) -> Response:
                try:
                    return fn(request)
                except _HTTPError as exc:
                    return JSONResponse({"error": str(exc), **exc.extra}, exc.status)
                except BVSError as exc:
                    log.error("%s", exc)
                    return JSONResponse({"error": str(exc)}, 500)
            return endpoint

        def index(request: Request) -> Response:
            return file_response(STATIC / "index.html")

        def static(request: Request) -> Response:
            return static_file(STATIC, request.path_params["name"])

        def frames(request: Request) -> Response:
            return JSONResponse(self.progress())

        def frame(request: Request) -> Response:
            info, ver = self.frame_info(self.frame(request))
            return JSONResponse(info, headers={"ETag": f'"{ver}"'})

        def image(request: Request) -> Response:
            return file_response(ds.image_path(self.root, self.frame(request)), cache=True)

        def mask(request: Request) -> Response:
            f = self.frame(request)
            if not ds.mask_path(self.root, f).is_file():
                raise _HTTPError(404, f"{f.video} {f.name}: no mask yet")
            return file_response(ds.mask_path(self.root, f))

        def save(request: Request) -> Response:
            return JSONResponse(self.save(self.frame(request), json_body(request)))

        routes = [Route("/", guard(index)), Route("/index.html", guard(index)),
                  Route("/static/{name:path}", guard(static)),
                  Route("/api/frames", guard(frames)), Route("/api/frame", guard(frame)),
                  Route("/api/image", guard(image)), Route("/api/mask", guard(mask)),
                  Route("/api/save", guard(save), methods=["POST"])]
        return Starlette(routes=routes, exception_handlers={HTTPException: http_error})


class LabelServer:
    """A running labelling server; create it with :func:`serve`.

    Attributes
    ----------
    url : str
        The URL to open, with the session token: ``http://127.0.0.1:PORT/#token=TOKEN``.
    base_url : str
        ``http://127.0.0.1:PORT`` (API clients add ``headers()``).
    token : str
        The session token.
    root : pathlib.Path
        The dataset folder.
    frames : list of Frame
        The frames to label.
    """

    def __init__(self, root: Path, host: str, port: int, start: int, step: int,
                 allow_remote: bool = False, token: str | None = None):
        self.app = LabelApp(root, start, step)
        self.root, self.start, self.step, self.frames = root, start, step, self.app.frames
        self.web = WebServer(self.app.asgi(), host=host, port=port, token=token,
                             allow_remote=allow_remote, name="bvs label", max_body=MAX_BODY)
        self.host, self.port = self.web.host, self.web.port
        self.url, self.base_url, self.token = self.web.url, self.web.base_url, self.web.token

    def progress(self) -> dict[str, Any]:
        return self.app.progress()

    def headers(self) -> dict[str, str]:
        """``{"Authorization": "Bearer TOKEN"}`` for API clients."""
        return self.web.headers()

    def start_background(self) -> LabelServer:
        self.web.start()
        return self

    def wait(self) -> None:
        """Block until :meth:`shutdown` (or KeyboardInterrupt)."""
        self.web.wait()

    def shutdown(self) -> None:
        """Stop serving and close the socket (idempotent)."""
        self.web.shutdown()

    def __enter__(self) -> LabelServer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.shutdown()


def serve(dataset: str | Path, port: int = 0, host: str = "127.0.0.1", start: int = 30,
          step: int = 5, allow_remote: bool = False, token: str | None = None) -> LabelServer:
    """Start the labelling server in a background thread.

    Parameters
    ----------
    dataset : path
        Dataset folder (see :mod:`bvs.label.dataset`).
    port : int
        TCP port; 0 picks a free one.
    host : str
        Address to bind: loopback only, unless ``allow_remote``.
    start, step : int
        Frames ``start, start + step, ...`` are labelled (thesis 4.2.2: 30 and 5).
    allow_remote : bool
        Permit a non-loopback ``host`` (logs a warning).
    token : str, optional
        Session token (default: a fresh random one).

    Returns
    -------
    LabelServer
        With ``.url`` (token included), ``.headers()`` and ``.shutdown()``.
    """
    root = Path(dataset)
    if not root.is_dir():
        raise BVSError(f"{root}: dataset folder not found")
    return LabelServer(root, host, port, start, step, allow_remote, token).start_background()
