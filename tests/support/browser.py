"""Headless Chromium (Debian package ``chromium``) through playwright, for the end-to-end
tests of the web pages.

Without /usr/bin/chromium or playwright the test skips, unless BVS_REQUIRE_BROWSER=1 or
BVS_REQUIRE_SHARED=1 is set, in which case it fails. Use it from a fixture::

    @pytest.fixture(scope="module")
    def browser():
        with headless_chromium() as b:
            yield b
"""

from __future__ import annotations

import os
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path

import pytest

CHROMIUM = "/usr/bin/chromium"
ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
        "--disable-background-networking", "--disable-component-update", "--disable-sync"]
#: Stands in for DNS rebinding: a foreign name that resolves to 127.0.0.1.
REBIND = "rebind.test"


def need(ok: bool, why: str) -> None:
    """Skip (or, when a browser is required, fail) with ``why`` unless ``ok``."""
    if ok:
        return
    if "1" in (os.environ.get("BVS_REQUIRE_BROWSER"), os.environ.get("BVS_REQUIRE_SHARED")):
        pytest.fail(why + " (required by BVS_REQUIRE_BROWSER/BVS_REQUIRE_SHARED)")
    pytest.skip(why + " (install it with: apt-get install -y chromium)")


@contextmanager
def headless_chromium() -> Iterator:
    """A launched playwright Chromium browser in which :data:`REBIND` resolves to 127.0.0.1."""
    need(Path(CHROMIUM).is_file(), f"{CHROMIUM} not found")
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        need(False, "python package playwright not installed")
    with sync_playwright() as pw:
        b = pw.chromium.launch(executable_path=CHROMIUM, headless=True,
                               args=ARGS + [f"--host-resolver-rules=MAP {REBIND} 127.0.0.1"])
        yield b
        b.close()


def serve_html(html: bytes) -> ThreadingHTTPServer:
    """A foreign site for the cross-origin tests: an HTTP server on 127.0.0.1 (another port,
    so another origin than the tool) answering every GET with ``html``, in a daemon thread.
    Its page is ``http://127.0.0.1:{server.server_address[1]}/``; stop it with
    ``shutdown()`` and ``server_close()``."""

    class Page(BaseHTTPRequestHandler):
        def do_GET(self):
            self.send_response(200)
            self.send_header("Content-Type", "text/html")
            self.send_header("Content-Length", str(len(html)))
            self.end_headers()
            self.wfile.write(html)

        def log_message(self, *a):
            pass

    server = ThreadingHTTPServer(("127.0.0.1", 0), Page)
    threading.Thread(target=server.serve_forever, daemon=True).start()
    return server
