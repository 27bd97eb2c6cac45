"""The one HTTP security layer of every BVS web tool (an ASGI middleware).

A BVS web tool serves a page to a browser on the same machine. Other users and other web
pages on that machine must not be able to read its data or change its state, so every
request passes these checks, in this order, before the application sees it:

1. **Host** must name the loopback address and port the server bound (``127.0.0.1:PORT``,
   ``localhost:PORT``, ``[::1]:PORT``, plus the bound host and :attr:`Policy.extra_hosts`).
   A DNS-rebinding page (``evil.example`` resolving to 127.0.0.1) sends its own name: 400.
2. **Origin**, when sent, must be this server's own origin (``http://HOST:PORT`` for one of
   the hosts above); anything else, ``null`` included, is 403. API requests a browser marks
   ``Sec-Fetch-Site: cross-site`` or ``same-site`` (another port on localhost is
   "same-site") are 403 as well.
3. **Token**: every path that is not public (:attr:`Policy.public`, the static page assets)
   needs ``Authorization: Bearer TOKEN`` with the per-session token: missing is 401, wrong
   is 403 (compared in constant time). The token travels to the page in the URL fragment
   (``#token=...``), which browsers never send to a server or put in a ``Referer``.
4. **State-changing methods** (POST, PUT, PATCH, DELETE) must be ``application/json``
   (415 otherwise). A cross-origin HTML form or a "simple" ``fetch`` cannot send that type
   without a CORS preflight, and a preflight gets no CORS grant here.
5. **Bodies** are bounded: a ``Content-Length`` that is not a plain decimal is 400, one over
   :attr:`Policy.max_body` is 413 (before reading), a chunked body is counted while read;
   the whole body must arrive within :attr:`Policy.body_timeout` seconds (408 otherwise, so
   a short ``Content-Length`` cannot hold a request open). A JSON body is parsed here:
   invalid JSON or nesting deeper than :attr:`Policy.max_json_depth` is 400. The parsed
   value is handed to the application (:func:`json_body`), so it never parses twice.

Every response gets ``X-Content-Type-Options: nosniff``, ``Referrer-Policy: no-referrer``,
``X-Frame-Options: DENY`` and the policy's ``Content-Security-Policy``; API responses get
``Cache-Control: no-store`` unless they set their own. Refusals are JSON
``{"error": message}``.

WebSocket connections (for live views) pass the Host and Origin checks (an Origin is
required: browsers always send one) and carry the token as the subprotocol
``bvs-token.TOKEN`` (browsers cannot set headers on a WebSocket) or as a Bearer header.

Socket-level limits (header timeout, keep-alive timeout, header size) are set where the
server is started, in :mod:`bvs.web.server`.
"""

from __future__ import annotations

import asyncio
import hmac
import json
import secrets
from collections.abc import Awaitable, Callable, MutableMapping
from dataclasses import dataclass, field
from typing import Any

Scope = MutableMapping[str, Any]
Message = MutableMapping[str, Any]
Receive = Callable[[], Awaitable[Message]]
Send = Callable[[Message], Awaitable[None]]
ASGIApp = Callable[[Scope, Receive, Send], Awaitable[None]]

#: Methods that change state: JSON only, body bounded and parsed by the layer.
UNSAFE_METHODS = frozenset({"POST", "PUT", "PATCH", "DELETE"})
#: Host names that mean "this machine" (with the bound port appended).
LOOPBACK_NAMES = ("127.0.0.1", "localhost", "[::1]")
#: Subprotocol prefix a page uses to send the token on a WebSocket.
WS_TOKEN_PREFIX = "bvs-token."
_JSON_KEY = "bvs.json"
_DEFAULT_CSP = ("default-src 'self'; img-src 'self' blob: data:; connect-src 'self'; "
                "frame-ancestors 'none'; base-uri 'none'; form-action 'self'")


def new_token() -> str:
    """A fresh random per-session token (256 bits, URL-safe).

    Examples
    --------
    >>> len(new_token()) >= 43 and new_token() != new_token()
    True
    """
    return secrets.token_urlsafe(32)


@dataclass(frozen=True)
class Policy:
    """What one server accepts.

    Parameters
    ----------
    token : str
        The per-session token; API requests send ``Authorization: Bearer TOKEN``.
    port : int
        The port the server is bound to (part of every accepted Host and Origin).
    host : str
        The address bound (``127.0.0.1`` unless told otherwise).
    public : tuple of str
        Paths served without the token: exact paths, or prefixes ending in ``*``
        (default: ``/``, ``/index.html``, ``/favicon.ico``, ``/static/*``). Never data.
    max_body : int
        Largest request body in bytes (413 above).
    max_json_depth : int
        Deepest nesting of arrays/objects accepted in a JSON body (400 above).
    body_timeout : float
        Seconds the whole request body may take to arrive (408 after).
    extra_hosts : tuple of str
        More ``host:port`` values to accept in Host/Origin (e.g. a machine name when bound
        to a non-loopback address on purpose).
    content_security_policy : str or None
        Sent on every response unless the response sets its own; None sends none.
    """

    token: str
    port: int
    host: str = "127.0.0.1"
    public: tuple[str, ...] = ("/", "/index.html", "/favicon.ico", "/static/*")
    max_body: int = 8 * 1024 * 1024
    max_json_depth: int = 64
    body_timeout: float = 10.0
    extra_hosts: tuple[str, ...] = ()
    content_security_policy: str | None = _DEFAULT_CSP
    hosts: frozenset[str] = field(init=False, repr=False)
    origins: frozenset[str] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        if not self.token:
            raise ValueError("Policy: the token must not be empty")
        bound = f"[{self.host}]" if ":" in self.host and not self.host.startswith("[") \
            else self.host
        names = {n for n in (*LOOPBACK_NAMES, bound) if n not in ("0.0.0.0", "[::]")}
        hosts = {f"{n}:{self.port}".lower() for n in names}
        if self.port == 80:
            hosts |= {n.lower() for n in names}
        hosts |= {h.lower() for h in self.extra_hosts}
        object.__setattr__(self, "hosts", frozenset(hosts))
        object.__setattr__(self, "origins", frozenset(f"http://{h}" for h in hosts))

    def is_public(self, path: str) -> bool:
        """True when ``path`` may be served without the token (static page assets)."""
        for p in self.public:
            if p.endswith("*") and path.startswith(p[:-1]) or path == p:
                return True
        return False

    def token_ok(self, presented: str | None) -> bool:
        """Constant-time comparison with the session token."""
        return presented is not None and hmac.compare_digest(
            presented.encode("utf-8", "surrogateescape"), self.token.encode("utf-8"))


class Refused(Exception):
    """A request the layer refuses: HTTP status and a one-line reason."""

    def __init__(self, status: int, message: str, headers: dict[str, str] | None = None):
        super().__init__(message)
        self.status = status
        self.headers = headers or {}


def json_depth(value: Any) -> int:
    """Nesting depth of a parsed JSON value (scalars 0, ``[]`` 1, ``[[1]]`` 2), iteratively.

    Examples
    --------
    >>> json_depth(1), json_depth([]), json_depth({"a": [1, {"b": 2}]})
    (0, 1, 3)
    """
    deepest, stack = 0, [(value, 0)]
    while stack:
        v, d = stack.pop()
        if isinstance(v, dict):
            v = list(v.values())
        elif not isinstance(v, list):
            continue
        deepest = max(deepest, d + 1)
        stack.extend((c, d + 1) for c in v if isinstance(c, (list, dict)))
    return deepest


def parse_json(body: bytes, max_depth: int) -> Any:
    """Parse a request body; :class:`Refused` (400) when invalid or nested too deeply."""
    try:
        value = json.loads(body.decode("utf-8"))
    except UnicodeDecodeError:
        raise Refused(400, "request body is not JSON: not UTF-8") from None
    except RecursionError:
        raise Refused(400, f"request body is not JSON we accept: nested deeper than "
                           f"{max_depth} levels") from None
    except ValueError as exc:
        raise Refused(400, f"request body is not JSON: {exc}") from None
    if json_depth(value) > max_depth:
        raise Refused(400, f"request body is not JSON we accept: nested deeper than "
                           f"{max_depth} levels")
    return value


def json_body(request: Any) -> Any:
    """The JSON body the layer parsed for this request (None for an empty body).

    Parameters
    ----------
    request : starlette.requests.Request
        A POST/PUT/PATCH/DELETE request that came through :class:`SecurityMiddleware`.
    """
    state = request.scope.get("state") or {}
    if _JSON_KEY not in state:
        raise RuntimeError("json_body: request did not pass bvs.web's SecurityMiddleware")
    return state[_JSON_KEY]


def _headers(scope: Scope) -> dict[str, list[str]]:
    out: dict[str, list[str]] = {}
    for k, v in scope.get("headers", []):
        out.setdefault(k.decode("latin-1").lower(), []).append(v.decode("latin-1"))
    return out


def _one(h: dict[str, list[str]], name: str) -> str | None:
    vals = h.get(name)
    if not vals:
        return None
    if len(vals) > 1:
        raise Refused(400, f"more than one {name} header")
    return vals[0].strip()


def _bearer(h: dict[str, list[str]]) -> str | None:
    auth = _one(h, "authorization")
    if auth is None:
        return None
    scheme, _, value = auth.partition(" ")
    return value.strip() if scheme.lower() == "bearer" else None


class SecurityMiddleware:
    """ASGI middleware applying a :class:`Policy` to every HTTP and WebSocket request.

    Parameters
    ----------
    app : ASGI application
        The tool's application (e.g. a ``starlette.applications.Starlette``).
    policy : Policy
        Token, bound port and limits.

    Examples
    --------
    >>> from starlette.applications import Starlette
    >>> from starlette.testclient import TestClient
    >>> app = SecurityMiddleware(Starlette(), Policy(token="t0k", port=8000))
    >>> c = TestClient(app, base_url="http://127.0.0.1:8000")
    >>> c.get("/api/x").status_code, c.get("/api/x", headers={"Host": "evil:8000"}).status_code
    (401, 400)
    """

    def __init__(self, app: ASGIApp, policy: Policy):
        self.app = app
        self.policy = policy

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        kind = scope["type"]
        if kind == "http":
            await self._http(scope, receive, send)
        elif kind == "websocket":
            await self._websocket(scope, receive, send)
        else:                                   # lifespan
            await self.app(scope, receive, send)

    # -- checks shared by HTTP and WebSocket ----------------------------------------------
    def _check_host_origin(self, h: dict[str, list[str]], need_origin: bool) -> None:
        pol = self.policy
        host = _one(h, "host")
        if host is None or host.lower() not in pol.hosts:
            raise Refused(400, f"Host {host!r} is not this server (use "
                               f"http://127.0.0.1:{pol.port}/)")
        origin = _one(h, "origin")
        if origin is None:
            if need_origin:
                raise Refused(403, "Origin header required")
        elif origin.lower() not in pol.origins:
            raise Refused(403, f"cross-origin request from {origin!r} refused")

    def _check_http(self, scope: Scope, h: dict[str, list[str]]) -> None:
        pol = self.policy
        method = scope["method"].upper()
        path = scope.get("path", "")
        public = pol.is_public(path)
        self._check_host_origin(h, need_origin=False)
        if not public:
            site = _one(h, "sec-fetch-site")
            if site is not None and site.lower() in ("cross-site", "same-site"):
                raise Refused(403, f"request from another site refused (Sec-Fetch-Site: "
                                   f"{site})")
            token = _bearer(h)
            if token is None:
                raise Refused(401, "missing token: open the URL the tool printed "
                                   "(http://127.0.0.1:PORT/#token=...)",
                              {"WWW-Authenticate": 'Bearer realm="bvs"'})
            if not pol.token_ok(token):
                raise Refused(403, "wrong token: open the URL the tool printed")
        length = _one(h, "content-length")
        if length is not None:
            if not (length.isascii() and length.isdigit()):
                raise Refused(400, f"bad Content-Length {length!r}")
            if int(length) > pol.max_body:
                raise Refused(413, f"request body over {pol.max_body} bytes")
        if method in UNSAFE_METHODS:
            ctype = (_one(h, "content-type") or "").split(";", 1)[0].strip().lower()
            if ctype != "application/json":
                raise Refused(415, f"{method} needs Content-Type: application/json, "
                                   f"not {ctype or 'none'!r}")

    # -- HTTP ---------------------------------------------------------------------------
    async def _http(self, scope: Scope, receive: Receive, send: Send) -> None:
        read = False
        try:
            h = _headers(scope)
            self._check_http(scope, h)
            if scope["method"].upper() in UNSAFE_METHODS:
                read = True
                body = await self._read_body(receive)
                if body is None:                # client went away
                    return
                value = parse_json(body, self.policy.max_json_depth) if body.strip() else None
                scope.setdefault("state", {})[_JSON_KEY] = value
                receive = _replay(body, receive)
        except Refused as exc:
            if not read and exc.status != 413:
                # Read (and drop) a pending body first, so that the client, still sending,
                # sees the answer instead of a connection reset.
                try:
                    await self._read_body(receive)
                except Refused:
                    pass
            await self._refuse(scope, send, exc)
            return
        await self.app(scope, receive, self._secure_send(scope, send))

    async def _read_body(self, receive: Receive) -> bytes | None:
        pol = self.policy
        chunks, size = [], 0

        async def read() -> bool:
            nonlocal size
            while True:
                msg = await receive()
                if msg["type"] == "http.disconnect":
                    return False
                part = msg.get("body", b"")
                size += len(part)
                if size > pol.max_body:
                    raise Refused(413, f"request body over {pol.max_body} bytes")
                chunks.append(part)
                if not msg.get("more_body", False):
                    return True

        try:
            complete = await asyncio.wait_for(read(), pol.body_timeout)
        except TimeoutError:
            raise Refused(408, f"request body did not arrive within {pol.body_timeout:g} s "
                               "(short Content-Length?)") from None
        return b"".join(chunks) if complete else None

    def _extra_headers(self, scope: Scope, have: set[bytes]) -> list[tuple[bytes, bytes]]:
        extra = [(b"x-content-type-options", b"nosniff"), (b"referrer-policy", b"no-referrer"),
                 (b"x-frame-options", b"DENY")]
        csp = self.policy.content_security_policy
        if csp:
            extra.append((b"content-security-policy", csp.encode("latin-1")))
        if not self.policy.is_public(scope.get("path", "")):
            extra.append((b"cache-control", b"no-store"))
        return [(k, v) for k, v in extra if k not in have]

    def _secure_send(self, scope: Scope, send: Send) -> Send:
        async def wrapped(message: Message) -> None:
            if message["type"] == "http.response.start":
                headers = list(message.get("headers", []))
                have = {k.lower() for k, _ in headers}
                message = {**message, "headers": headers + self._extra_headers(scope, have)}
            await send(message)
        return wrapped

    async def _refuse(self, scope: Scope, send: Send, exc: Refused) -> None:
        body = json.dumps({"error": str(exc)}).encode("utf-8")
        headers = [(b"content-type", b"application/json"),
                   (b"content-length", str(len(body)).encode()),
                   (b"connection", b"close")]
        headers += [(k.lower().encode("latin-1"), v.encode("latin-1"))
                    for k, v in exc.headers.items()]
        headers += self._extra_headers(scope, {k for k, _ in headers})
        await send({"type": "http.response.start", "status": exc.status, "headers": headers})
        await send({"type": "http.response.body", "body": body})

    # -- WebSocket ------------------------------------------------------------------------
    async def _websocket(self, scope: Scope, receive: Receive, send: Send) -> None:
        h = _headers(scope)
        try:
            self._check_host_origin(h, need_origin=True)
            token = _bearer(h)
            for p in scope.get("subprotocols", []):
                if p.startswith(WS_TOKEN_PREFIX):
                    token = p[len(WS_TOKEN_PREFIX):]
            if not self.policy.token_ok(token):
                raise Refused(403, "missing or wrong token")
        except Refused:
            msg = await receive()
            if msg["type"] == "websocket.connect":
                await send({"type": "websocket.close", "code": 1008})
            return
        await self.app(scope, receive, send)


def _replay(body: bytes, receive: Receive) -> Receive:
    """A ``receive`` that hands the buffered body to the app, then waits for disconnect."""
    sent = False

    async def replay() -> Message:
        nonlocal sent
        if not sent:
            sent = True
            return {"type": "http.request", "body": body, "more_body": False}
        return await receive()
    return replay


def secure(app: ASGIApp, policy: Policy) -> SecurityMiddleware:
    """Wrap an ASGI app in the security layer (``SecurityMiddleware(app, policy)``)."""
    return SecurityMiddleware(app, policy)
