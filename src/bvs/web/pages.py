"""What every page of :mod:`bvs.web` answers alike: files, static files and JSON errors.

The label tool and the live GUI both answer through these.
"""

from __future__ import annotations

from pathlib import Path

from starlette.exceptions import HTTPException
from starlette.requests import Request
from starlette.responses import JSONResponse, Response

__all__ = ["MEDIA_TYPES", "file_response", "http_error", "json_error", "static_file"]

#: Media type by file ending; anything else is ``application/octet-stream``.
MEDIA_TYPES = {".html": "text/html; charset=utf-8", ".js": "text/javascript; charset=utf-8",
               ".css": "text/css; charset=utf-8", ".png": "image/png", ".svg": "image/svg+xml"}


def json_error(status: int, message: str, **extra: object) -> JSONResponse:
    """The answer to a failed request: ``{"error": message, **extra}`` with ``status``."""
    return JSONResponse({"error": message, **extra}, status)


def file_response(path: Path, cache: bool = False) -> Response:
    """The bytes of ``path`` with its media type; a 404 error when it cannot be read.

    Parameters
    ----------
    path : pathlib.Path
        The file to send.
    cache : bool
        Let the browser keep it an hour (``private``); else ``no-store``.
    """
    try:
        data = path.read_bytes()
    except OSError:
        return json_error(404, f"cannot read {path.name}")
    headers = {"Cache-Control": "private, max-age=3600" if cache else "no-store"}
    return Response(data, media_type=MEDIA_TYPES.get(path.suffix, "application/octet-stream"),
                    headers=headers)


def static_file(directory: Path, name: str) -> Response:
    """The file ``name`` directly in ``directory``; a 404 error for an empty or hidden name
    or one with a path separator (nothing outside ``directory`` is ever sent)."""
    if not name or "/" in name or "\\" in name or name.startswith("."):
        return json_error(404, f"no static file {name!r}")
    return file_response(directory / name)


async def http_error(request: Request, exc: Exception) -> Response:
    """Starlette exception handler for :class:`HTTPException`: the JSON error answer, naming
    the path for a 404 and the method and path for a 405."""
    assert isinstance(exc, HTTPException)
    msg = exc.detail
    if exc.status_code == 404:
        msg = f"no such page {request.url.path}"
    elif exc.status_code == 405:
        msg = f"cannot {request.method} {request.url.path}"
    return JSONResponse({"error": msg}, exc.status_code, headers=exc.headers)
