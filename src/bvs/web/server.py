"""Run a BVS web tool: uvicorn on a loopback socket, behind :mod:`bvs.web.security`.

:class:`WebServer` binds the socket first (so ``port=0`` yields the real port before the
policy is made), wraps the application in :class:`~bvs.web.security.SecurityMiddleware`
with a fresh per-session token, and runs uvicorn in a background thread. Socket limits:

* a connection must complete each request's headers within ``header_timeout`` seconds of
  connecting or of its previous response (uvicorn alone waits forever for the rest of a
  half-sent request);
* idle keep-alive connections close after ``keep_alive`` seconds (uvicorn's
  ``timeout_keep_alive``); headers larger than 64 KiB are refused by h11;
* the body deadline and size limit are the policy's (:attr:`Policy.body_timeout`,
  :attr:`Policy.max_body`).

Only loopback addresses are served unless ``allow_remote=True`` is passed explicitly, which
logs a warning.
"""

from __future__ import annotations

import asyncio
import ipaddress
import logging
import socket
import threading
from typing import Any

import uvicorn
from uvicorn.protocols.http.h11_impl import H11Protocol

from ..errors import BVSError
from .security import ASGIApp, Policy, SecurityMiddleware, new_token

log = logging.getLogger("bvs.web")

HEADER_LIMIT = 64 * 1024


def is_loopback(host: str) -> bool:
    """True when every address ``host`` resolves to is a loopback address.

    Raises
    ------
    BVSError
        When ``host`` does not resolve.
    """
    try:
        infos = socket.getaddrinfo(host, None)
    except OSError as exc:
        raise BVSError(f"--host {host}: cannot resolve ({exc})") from None
    return all(ipaddress.ip_address(i[4][0].split("%")[0]).is_loopback for i in infos)


def check_host(host: str, allow_remote: bool = False, what: str = "the web tool") -> None:
    """Refuse a non-loopback ``host`` unless ``allow_remote``; warn when allowed."""
    if is_loopback(host):
        return
    if not allow_remote:
        raise BVSError(f"--host {host}: {what} serves on loopback addresses only "
                       "(e.g. 127.0.0.1); binding elsewhere needs an explicit --allow-remote")
    log.warning("%s: serving on non-loopback address %s: anyone who can reach it and has "
                "the token URL can use it", what, host)


def _guarded_protocol(header_timeout: float) -> type[H11Protocol]:
    """uvicorn's h11 protocol with a deadline for each request's headers."""

    class GuardedH11(H11Protocol):
        _header_timer: asyncio.TimerHandle | None = None

        def _arm(self) -> None:
            if self._header_timer is None:
                self._header_timer = self.loop.call_later(header_timeout, self._expire)

        def _disarm(self) -> None:
            if self._header_timer is not None:
                self._header_timer.cancel()
                self._header_timer = None

        def _expire(self) -> None:
            self._header_timer = None
            if self._waiting() and not self.transport.is_closing():
                log.debug("closing connection from %s: request incomplete after %g s",
                          self.client, header_timeout)
                self.transport.close()

        def _waiting(self) -> bool:               # between requests: no cycle in progress
            return self.cycle is None or self.cycle.response_complete

        def connection_made(self, transport: Any) -> None:  # type: ignore[override]
            super().connection_made(transport)
            self._arm()                            # a silent new connection is closed too

        def data_received(self, data: bytes) -> None:
            super().data_received(data)
            if self._waiting():
                self._arm()                        # once per request: dribbling doesn't reset it
            else:
                self._disarm()

        def on_response_complete(self) -> None:
            self._disarm()                         # keep-alive timer covers the idle wait
            super().on_response_complete()

        def connection_lost(self, exc: Exception | None) -> None:
            self._disarm()
            super().connection_lost(exc)

    return GuardedH11


class WebServer:
    """One web tool's server: bound socket, token, security layer, uvicorn thread.

    Parameters
    ----------
    app : ASGI application
        The tool (a Starlette app); it is wrapped in the security layer.
    host : str
        Address to bind; loopback only unless ``allow_remote``.
    port : int
        TCP port; 0 picks a free one.
    token : str, optional
        The session token (default: a fresh random one).
    allow_remote : bool
        Permit a non-loopback ``host`` (logs a warning).
    name : str
        Used in messages and the thread name.
    header_timeout, keep_alive : float
        Socket timeouts in seconds (see the module docstring).
    **policy : Any
        Further :class:`~bvs.web.security.Policy` fields (``public``, ``max_body``,
        ``max_json_depth``, ``body_timeout``, ``extra_hosts``, ``content_security_policy``).

    Attributes
    ----------
    base_url : str
        ``http://127.0.0.1:PORT`` (no trailing slash).
    url : str
        The URL to open: ``http://127.0.0.1:PORT/#token=TOKEN``.
    token, host, port, policy
        As used.
    """

    def __init__(self, app: ASGIApp, *, host: str = "127.0.0.1", port: int = 0,
                 token: str | None = None, allow_remote: bool = False, name: str = "bvs-web",
                 header_timeout: float = 10.0, keep_alive: float = 5.0, **policy: Any):
        check_host(host, allow_remote, name)
        family = socket.AF_INET6 if ":" in host else socket.AF_INET
        sock = socket.socket(family, socket.SOCK_STREAM)
        try:
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            # inherited by the accepted connections: without it a response's body waits
            # behind its headers for the client's delayed ACK (~40 ms a request, Nagle)
            sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            sock.bind((host, port))
            sock.listen(128)
        except OSError as exc:
            sock.close()
            raise BVSError(f"{name}: cannot listen on {host}:{port} ({exc.strerror or exc})") \
                from None
        self._sock = sock
        self.host = host
        self.port = int(sock.getsockname()[1])
        self.token = token or new_token()
        self.policy = Policy(token=self.token, port=self.port, host=host, **policy)
        self.app = SecurityMiddleware(app, self.policy)
        shown = f"[{host}]" if ":" in host else host
        if host in ("0.0.0.0", "::"):
            shown = "127.0.0.1"
        self.base_url = f"http://{shown}:{self.port}"
        self.url = f"{self.base_url}/#token={self.token}"
        self.name = name
        config = uvicorn.Config(
            self.app, http=_guarded_protocol(header_timeout), lifespan="off",
            log_config=None, log_level="warning", access_log=False, server_header=False,
            timeout_keep_alive=max(1, round(keep_alive)), timeout_graceful_shutdown=2,
            limit_concurrency=64, h11_max_incomplete_event_size=HEADER_LIMIT)
        self._server = uvicorn.Server(config)
        self._thread: threading.Thread | None = None
        self._closed = False

    def headers(self) -> dict[str, str]:
        """The ``Authorization`` header a client of this server sends."""
        return {"Authorization": f"Bearer {self.token}"}

    # -- lifecycle ----------------------------------------------------------------------
    def start(self, timeout: float = 10.0) -> WebServer:
        """Serve in a daemon thread; returns once uvicorn accepts connections."""
        if self._thread is not None:
            return self
        self._thread = threading.Thread(target=self._run, name=self.name, daemon=True)
        self._thread.start()
        waited = 0.0
        while not self._server.started:
            if not self._thread.is_alive():
                raise BVSError(f"{self.name}: server failed to start (see the log)")
            if waited > timeout:
                raise BVSError(f"{self.name}: server did not start within {timeout:g} s")
            self._thread.join(0.02)
            waited += 0.02
        return self

    def _run(self) -> None:
        try:
            self._server.run(sockets=[self._sock])
        except Exception:
            log.exception("%s: server stopped with an error", self.name)

    def wait(self) -> None:
        """Block until :meth:`shutdown` from another thread (or KeyboardInterrupt)."""
        while self._thread is not None and self._thread.is_alive():
            self._thread.join(0.5)

    def serve_forever(self) -> None:
        """Start, block until interrupted, then shut down (KeyboardInterrupt propagates)."""
        self.start()
        try:
            self.wait()
        finally:
            self.shutdown()

    def shutdown(self, timeout: float = 5.0) -> None:
        """Stop serving, close open connections and the socket (idempotent)."""
        if self._closed:
            return
        self._closed = True
        self._server.should_exit = True
        if self._thread is not None:
            self._thread.join(timeout)
            if self._thread.is_alive():
                self._server.force_exit = True
                self._thread.join(timeout)
        self._sock.close()

    def __enter__(self) -> WebServer:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.shutdown()


def serve(app: ASGIApp, **kwargs: Any) -> WebServer:
    """Start ``app`` behind the security layer in a background thread.

    Takes the arguments of :class:`WebServer`; returns it started (``.url``,
    ``.shutdown()``).
    """
    return WebServer(app, **kwargs).start()
