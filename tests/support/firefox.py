"""Headless Firefox (Debian package ``firefox-esr``) driven over its Marionette protocol,
for checking the web pages in a second engine. Playwright's Firefox is a build of its
own that cannot be installed offline, and Debian has no geckodriver; Marionette is
Firefox's own remote protocol: length-prefixed JSON over a loopback TCP socket.

Without firefox-esr the test skips, unless BVS_REQUIRE_FIREFOX=1 is set, in which case
it fails. Use it from a fixture::

    @pytest.fixture(scope="module")
    def firefox():
        with headless_firefox() as ff:
            yield ff
"""

from __future__ import annotations

import json
import os
import shutil
import socket
import subprocess
import tempfile
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import pytest

# Quiet, offline profile: no update checks, telemetry or safe-browsing lists (the network
# is closed here), no first-run pages.
PREFS = {
    "browser.shell.checkDefaultBrowser": False,
    "app.update.enabled": False,
    "datareporting.policy.dataSubmissionEnabled": False,
    "toolkit.telemetry.enabled": False,
    "network.captive-portal-service.enabled": False,
    "network.connectivity-service.enabled": False,
    "browser.safebrowsing.malware.enabled": False,
    "browser.safebrowsing.phishing.enabled": False,
    "browser.startup.homepage_override.mstone": "ignore",
    "browser.aboutwelcome.enabled": False,
}


def firefox_binary() -> str | None:
    return shutil.which("firefox-esr") or shutil.which("firefox")


def need_firefox() -> str:
    """The Firefox binary; skip (or fail, with BVS_REQUIRE_FIREFOX=1) when there is none."""
    binary = firefox_binary()
    if binary:
        return binary
    why = "firefox-esr not found (install it with: apt-get install -y firefox-esr)"
    if os.environ.get("BVS_REQUIRE_FIREFOX") == "1":
        pytest.fail(why + " (required by BVS_REQUIRE_FIREFOX)")
    pytest.skip(why)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Marionette:
    """A WebDriver session in one Firefox over Marionette (the commands the tests need)."""

    def __init__(self, sock: socket.socket) -> None:
        self.sock = sock
        self.stream = sock.makefile("rb")
        self.next_id = 0
        self._read()                                    # the server's hello

    def _read(self) -> Any:
        size = b""
        while (c := self.stream.read(1)) != b":":
            if not c:
                raise ConnectionError("marionette closed the connection")
            size += c
        return json.loads(self.stream.read(int(size)))

    def command(self, name: str, **params: Any) -> Any:
        self.next_id += 1
        data = json.dumps([0, self.next_id, name, params]).encode()
        self.sock.sendall(str(len(data)).encode() + b":" + data)
        _, _, error, result = self._read()
        if error:
            raise AssertionError(f"{name}: {error.get('error')}: {error.get('message')}")
        return result

    def navigate(self, url: str) -> None:
        self.command("WebDriver:Navigate", url=url)

    def script(self, body: str, *args: Any) -> Any:
        """Run ``body`` (a function body; ``arguments`` holds ``args``) in the page."""
        return self.command("WebDriver:ExecuteScript", script=body, args=list(args))["value"]

    def until(self, body: str, timeout: float = 20.0, what: str = "condition") -> Any:
        """Poll the script ``body`` until it returns something truthy; return that."""
        deadline = time.monotonic() + timeout
        while not (value := self.script(body)):
            if time.monotonic() > deadline:
                raise AssertionError(f"timed out waiting for {what} in Firefox")
            time.sleep(0.1)
        return value


@contextmanager
def headless_firefox(start_timeout: float = 60.0) -> Iterator[Marionette]:
    """Start headless Firefox with a fresh profile and yield a Marionette session."""
    binary = need_firefox()
    port = _free_port()
    with tempfile.TemporaryDirectory(prefix="bvs-firefox-") as tmp:
        profile = Path(tmp) / "profile"
        profile.mkdir()
        prefs = {**PREFS, "marionette.port": port}
        (profile / "user.js").write_text(
            "".join(f"user_pref({json.dumps(k)}, {json.dumps(v)});\n" for k, v in prefs.items()))
        env = dict(os.environ, MOZ_HEADLESS="1", HOME=tmp)
        proc = subprocess.Popen([binary, "--marionette", "--headless", "--no-remote",
                                 "--profile", str(profile), "about:blank"], env=env,
                                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        try:
            deadline = time.monotonic() + start_timeout
            while True:
                try:
                    sock = socket.create_connection(("127.0.0.1", port), timeout=2)
                    break
                except OSError:
                    if proc.poll() is not None or time.monotonic() > deadline:
                        raise AssertionError("Firefox did not open its Marionette port") \
                            from None
                    time.sleep(0.2)
            sock.settimeout(60)
            with sock:
                ff = Marionette(sock)
                ff.command("WebDriver:NewSession", capabilities={})
                yield ff
                ff.command("WebDriver:DeleteSession")
        finally:
            proc.terminate()
            try:
                proc.wait(15)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait(10)
