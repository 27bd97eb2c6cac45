"""The one HTTP layer of BVS's web tools (``bvs label`` now, the live GUI next).

Build the tool as a Starlette app and hand it to :func:`serve`; see ``docs/web.md``::

    from starlette.applications import Starlette
    from bvs.web import serve, json_body

    srv = serve(Starlette(routes=[...]), port=0)   # 127.0.0.1, fresh token
    print(srv.url)                                  # http://127.0.0.1:PORT/#token=...
    srv.shutdown()
"""

from .security import Policy, Refused, SecurityMiddleware, json_body, json_depth, new_token, secure
from .server import WebServer, check_host, is_loopback, serve

__all__ = ["Policy", "Refused", "SecurityMiddleware", "WebServer", "check_host",
           "is_loopback", "json_body", "json_depth", "new_token", "secure", "serve"]
