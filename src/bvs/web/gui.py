"""The live GUI of a running system (``bvs run CONF --gui``, the shell's ``gui``).

A Starlette app served through :mod:`bvs.web` (token, Host/Origin checks, JSON-only
state changes). It reads the system only through the public client API:
:meth:`bvs.BVS.tap` for data, :meth:`bvs.BVS.system_description` for the graph and the
statistics, and the shell's command interpreter (:class:`bvs.shell.Shell`) for the
controls, so a button does exactly what the shell command does and answers its message.
Rendering and encoding happen in the server's threads (:mod:`bvs.web.gui_render`),
never on the round thread. See ``docs/gui.md`` for the HTTP API.

Endpoints (all but the page need ``Authorization: Bearer TOKEN``):

* ``GET /api/system``: :meth:`~bvs.BVS.system_description` (``"round"``, ``"modules"``,
  ``"connections"``, ``"pools"``, ``"statistics"`` ...) plus ``"gui": {"fps", "views",
  "budget"}``.
* ``GET /api/view/MODULE/OUTPUT.png`` (or ``.jpg``): the output's latest committed value,
  rendered; 404 JSON for an unknown module or output, 204 while it has no value. Query:
  ``after=SEQ&wait=S`` waits up to S seconds (at most 10) for a value newer than SEQ;
  ``w``, ``h`` the largest size; ``mode`` one of image, colormap, mask, text. Headers
  ``X-BVS-Round``, ``X-BVS-Seq``, ``X-BVS-Stamp``, ``X-BVS-Kind``, ``X-BVS-Text``
  (percent-encoded), ``X-BVS-Range`` (colormap ``lo,hi``), ``X-BVS-Shape``, ``X-BVS-Fps``
  (the rate the render budget, :mod:`bvs.web.gui_budget`, gives this kind of frame).
* ``POST /api/command`` ``{"command": "step 3"}``: any shell command line; answers
  ``{"command", "message", "round", "state"}``.
* ``GET /api/events``: Server-Sent Events: ``stats`` (5 a second; ``?interval=S``),
  ``system`` (when modules, pools or connections change) and ``log`` (log lines).
"""

from __future__ import annotations

import asyncio
import collections
import itertools
import json
import logging
import os
import sys
import threading
import time
import urllib.parse
import webbrowser
from pathlib import Path
from typing import TYPE_CHECKING, Any

import anyio
from starlette.applications import Starlette
from starlette.exceptions import HTTPException
from starlette.requests import Request
from starlette.responses import JSONResponse, Response, StreamingResponse
from starlette.routing import Route

from ..errors import BVSError
from ..tap import Tap, TapTimeout, describe_system, jsonable, statistics
from . import gui_render
from .gui_budget import SHARE, RenderBudget
from .pages import file_response, http_error, json_error, static_file
from .security import json_body
from .server import WebServer

if TYPE_CHECKING:
    from ..framework import BVS
    from ..shell.commands import Shell

log = logging.getLogger("bvs.gui")

STATIC = Path(__file__).resolve().parent / "static" / "gui"
#: Default frames per second of a viewport (server side; the page keeps to it too).
FPS = 10.0
#: Statistics events per second on the live stream.
STATS_RATE = 5.0
#: A view no request asked for in this many seconds gives its tap back.
IDLE_VIEW_S = 10.0
#: Renders/encodings at once (more viewports wait for one of these, never the rounds).
RENDER_THREADS = 2
#: Share of one core the viewports' frames (rendering and serving) may use; above it,
#: frame rates go down (:mod:`bvs.web.gui_budget`).
RENDER_SHARE = SHARE
MAX_WAIT_S = 10.0
MAX_COMMAND = 10_000
#: Niceness of the server's threads (Linux): on a busy machine the rounds (ELAS' workers
#: included) get the CPU first, the viewports what is left.
SERVER_NICE = 10
_niced = threading.local()


def lower_thread_priority(nice: int | None = None) -> None:
    """Make the calling thread (only it; Linux) ``nice`` steps less urgent (default
    :data:`SERVER_NICE`, read at the call), once per thread.

    Elsewhere, and where the OS refuses, nothing happens."""
    if getattr(_niced, "done", False):
        return
    _niced.done = True
    if nice is None:
        nice = SERVER_NICE
    if not sys.platform.startswith("linux") or nice <= 0:
        return  # elsewhere PRIO_PROCESS with a thread id would not mean the thread
    try:
        tid = threading.get_native_id()
        os.setpriority(os.PRIO_PROCESS, tid, max(os.getpriority(os.PRIO_PROCESS, tid), nice))
    except OSError:  # a sandbox may refuse; the GUI works all the same
        pass


def gui_line(server: WebServer) -> str:
    """``BVS GUI: http://127.0.0.1:PORT/#token=TOKEN``, the line ``bvs run --gui`` prints."""
    return f"BVS GUI: {server.url}"


class LogBuffer(logging.Handler):
    """The last log lines of the ``bvs`` loggers, numbered, for the live stream."""

    def __init__(self, size: int = 1000) -> None:
        super().__init__(logging.DEBUG)
        self.lines: collections.deque[dict[str, Any]] = collections.deque(maxlen=size)
        self._seq = itertools.count(1)
        self.last = 0

    def emit(self, record: logging.LogRecord) -> None:
        try:
            msg = record.getMessage()
            if record.exc_info:
                msg += "\n" + logging.Formatter().formatException(record.exc_info)
        except Exception:  # a bad format string must not break the caller's logging
            msg = str(record.msg)
        n = next(self._seq)
        self.lines.append({"seq": n, "time": record.created, "level": record.levelname,
                           "logger": record.name, "message": msg})
        self.last = n

    def after(self, seq: int) -> list[dict[str, Any]]:
        return [e for e in list(self.lines) if e["seq"] > seq]


class _View:
    """One tapped output, shared by every viewport of it; keeps only the newest frame."""

    def __init__(self, tap: Tap) -> None:
        self.tap = tap
        self.used = time.monotonic()
        #: (fmt, mode, w, h) -> (seq, time, encoded bytes, headers): the last frame encoded
        self.frames: dict[tuple, tuple[int, float, bytes, dict[str, str]]] = {}
        #: (mode, w, h) -> (seq, Rendered): a PNG and a JPEG of one value render it once
        self.rendered: dict[tuple, tuple[int, gui_render.Rendered]] = {}
        #: (mode, w, h) -> scratch arrays reused by every render of that size
        self.buffers: dict[tuple, dict] = {}
        self.lock = threading.Lock()
        #: (sequence number awaited past, future) of requests waiting for a newer value;
        #: touched only in the server's event loop.
        self.waiters: list[tuple[int, asyncio.Future]] = []


class GuiApp:
    """The GUI's state and handlers; :func:`start_gui` serves it.

    Parameters
    ----------
    system : BVS
        The running system.
    shell : Shell, optional
        The command interpreter to use (the terminal's, so both share one state);
        default: a new one.
    fps : float
        Largest frame rate of one viewport.
    on_quit : callable, optional
        Called (in a server thread) after the ``quit`` command; default: quit the
        system in a thread of its own.
    render_share : float
        Share of one core the viewports' frames may use (:data:`RENDER_SHARE`);
        beyond it their frame rates go down (see :mod:`bvs.web.gui_budget`).
    """

    def __init__(self, system: BVS, shell: Shell | None = None, fps: float = FPS,
                 on_quit: Any = None, max_width: int = 640, max_height: int = 480,
                 render_share: float = RENDER_SHARE) -> None:
        from ..shell.commands import Shell

        self.system = system
        self.shell = shell if shell is not None else Shell(system)
        self.fps = float(fps)
        self.budget = RenderBudget(render_share, self.fps)
        #: (time, event-loop CPU seconds, view requests) when the loop's CPU per request
        #: was last measured (see _account_request)
        self._loop_mark: tuple[float, float, int, float] | None = None
        self._view_requests = 0
        #: the event loop's CPU seconds in work that does not grow with the frame rate
        #: (the live stream, the wake-up poller): not put down to the frames
        self._fixed_cpu = 0.0
        self._cpu_clock = time.thread_time
        self.max_width, self.max_height = max_width, max_height
        self.on_quit = on_quit if on_quit is not None else self._quit_system
        self.closing = False
        self.views: dict[tuple[str, str], _View] = {}
        self._views_lock = threading.Lock()
        self._command_lock = threading.Lock()
        self._render_limiter: anyio.CapacityLimiter | None = None
        self._poller: asyncio.Task | None = None
        self.logs = LogBuffer()
        logging.getLogger("bvs").addHandler(self.logs)
        self.server: WebServer | None = None

    def _quit_system(self) -> None:
        threading.Thread(target=self.system.quit, name="bvs-gui-quit", daemon=True).start()

    # -- views ----------------------------------------------------------------------------

    def known_view(self, module_id: str, output: str) -> _View | None:
        """The view of ``module_id.output`` if it is tapped and current (never blocks)."""
        v = self.views.get((module_id, output))
        if v is None:
            return None
        h = self.system.modules.get(module_id)
        port = h.instance.outputs.get(output) if h is not None else None
        if port is None or v.tap.port is not port or v.tap.closed:
            return None
        v.used = time.monotonic()
        return v

    def view(self, module_id: str, output: str) -> _View:
        """The view of ``module_id.output`` (tapping it on first use); BVSError if unknown."""
        key = (module_id, output)
        known = self.known_view(module_id, output)
        if known is not None:
            return known
        with self._views_lock:
            v = self.views.get(key)
        if v is not None:  # the module was unloaded (and maybe loaded again)
            self._drop(key, v)
        tap = self.system.tap(module_id, output)     # BVSError: no such module or output
        with self._views_lock:
            v = self.views.setdefault(key, _View(tap))
        if v.tap is not tap:
            tap.close()
        return v

    def _drop(self, key: tuple[str, str], v: _View) -> None:
        with self._views_lock:
            if self.views.get(key) is v:
                del self.views[key]
        try:
            v.tap.close()
        except Exception:  # a system that has quit, a stuck module: the tap is gone anyway
            pass

    def reap(self, idle_s: float = IDLE_VIEW_S) -> None:
        """Give back the taps of views no request asked for in ``idle_s`` seconds."""
        now = time.monotonic()
        with self._views_lock:
            idle = [(k, v) for k, v in self.views.items() if now - v.used > idle_s]
        for k, v in idle:
            self._drop(k, v)

    def frame(self, v: _View, fmt: str, mode: str | None, w: int, h: int) -> \
            tuple[bytes, dict[str, str]] | None:
        """The encoded newest value of a view (None: no value yet). A frame kind (format,
        mode, size) renders at most at the rate the render budget gives it (``fps`` when
        rendering stays within its share of a core), the newest value only; in between,
        the last frame is answered again. A value is rendered once per mode and size and
        encoded once per format, however many viewports ask; the CPU time it took is
        charged to the budget."""
        smp = v.tap.sample()
        if smp is None:
            return None
        key = (fmt, mode, w, h)
        bkey = (v.tap.module_id, v.tap.output, *key)
        with v.lock:
            cached = v.frames.get(key)
            now = self.budget.clock()
            if cached is not None and (cached[0] == smp.seq
                                       or now - cached[1] < self.budget.period(bkey)):
                return cached[2], cached[3]
            cpu0 = time.thread_time()
            rkey = (mode, w, h)
            done = v.rendered.get(rkey)
            if done is not None and done[0] == smp.seq:
                r = done[1]
            else:
                r = gui_render.render(smp.value, w, h, mode, v.buffers.setdefault(rkey, {}))
                v.rendered[rkey] = (smp.seq, r)
            data = gui_render.encode(r.image, fmt)
            self.budget.charge(bkey, time.thread_time() - cpu0)
            headers = {"X-BVS-Round": str(smp.round), "X-BVS-Seq": str(smp.seq),
                       "X-BVS-Stamp": "" if smp.stamp is None else str(smp.stamp),
                       "X-BVS-Kind": r.kind, "X-BVS-Text": urllib.parse.quote(r.text[:500]),
                       "X-BVS-Shape": "x".join(map(str, r.shape or ())),
                       "X-BVS-Range": "" if r.range is None else f"{r.range[0]:.6g},"
                                                                  f"{r.range[1]:.6g}",
                       "X-BVS-Rendered": str(time.time_ns())}
            v.frames[key] = (smp.seq, now, data, headers)
            return data, headers

    def cached_frame(self, v: _View, fmt: str, mode: str | None, w: int, h: int) -> \
            tuple[bytes, dict[str, str]] | None:
        """The frame already encoded for the view's newest value, if any (never blocks:
        a second viewport of one output gets it without a trip to a worker thread)."""
        cached = v.frames.get((fmt, mode, w, h))
        if cached is not None and cached[0] == v.tap.seq:
            return cached[2], cached[3]
        return None

    def next_frame_at(self, v: _View, fmt: str, mode: str | None, w: int, h: int) -> float:
        """Time (the budget's clock) from which this frame kind may render again."""
        cached = v.frames.get((fmt, mode, w, h))
        if cached is None:
            return 0.0
        return cached[1] + self.budget.period((v.tap.module_id, v.tap.output, fmt, mode, w, h))

    def _account_request(self) -> None:
        """In the event loop, per view request: every second or so, the loop's CPU time
        per view request becomes the budget's per-frame overhead. All of the loop's work
        is put down to the viewports (a bound, not an estimate) except the live stream's
        and the wake-up poller's, which cost the same at any frame rate: charged per
        frame, they would lower the rates, which would raise the cost per frame, and so
        on down to the budget's floor."""
        self._view_requests += 1
        now, cpu, fixed = self.budget.clock(), self._cpu_clock(), self._fixed_cpu
        mark = self._loop_mark
        if mark is None:
            self._loop_mark = (now, cpu, self._view_requests, fixed)
            return
        t0, c0, n0, f0 = mark
        n = self._view_requests - n0
        if now - t0 < 1.0 or (n < 5 and now - t0 < 10.0):
            return
        per_frame = max(0.0, (cpu - c0) - (fixed - f0)) / max(1, n)
        old = self.budget.overhead
        self.budget.set_overhead(per_frame if old == 0 else 0.5 * (old + per_frame),
                                 (cpu - c0) / (now - t0))
        self._loop_mark = (now, cpu, self._view_requests, fixed)

    def _frame_niced(self, v: _View, fmt: str, mode: str | None, w: int, h: int) -> \
            tuple[bytes, dict[str, str]] | None:
        lower_thread_priority()  # a server worker thread: the rounds come first
        return self.frame(v, fmt, mode, w, h)

    # -- commands -------------------------------------------------------------------------

    def command(self, line: str) -> dict[str, Any]:
        """Run one shell command line; the shell's message and where the system is."""
        with self._command_lock:
            message = self.shell.execute(line)
            done = self.shell.done
        if done:
            self.on_quit()
        return {"command": line, "message": message, "round": self.system.info.round,
                "state": self.system.control.state.value, "quit": done}

    # -- routes ---------------------------------------------------------------------------

    def asgi(self) -> Starlette:
        """The Starlette app (serve it through :class:`bvs.web.WebServer`)."""

        def index(request: Request) -> Response:
            return file_response(STATIC / "index.html")

        def static(request: Request) -> Response:
            return static_file(STATIC, request.path_params["name"])

        def system(request: Request) -> Response:
            d = describe_system(self.system)
            d["gui"] = {"fps": self.fps, "stats_rate": STATS_RATE,
                        "views": sorted(f"{m}.{o}" for m, o in list(self.views)),
                        "budget": self.budget.report(lambda k: f"{k[0]}.{k[1]}")}
            return JSONResponse(d)

        async def view(request: Request) -> Response:
            mid, name = request.path_params["module"], request.path_params["output"]
            out, _, fmt = name.rpartition(".")
            if fmt not in ("png", "jpg") or not out:
                return json_error(404, f"no view {mid}/{name}: ask for OUTPUT.png or OUTPUT.jpg")
            q = request.query_params
            try:
                after = int(q.get("after", "-1"))
                wait = min(MAX_WAIT_S, max(0.0, float(q.get("wait", "0"))))
                w = max(16, min(4096, int(q.get("w", self.max_width))))
                h = max(16, min(4096, int(q.get("h", self.max_height))))
            except ValueError:
                return json_error(400, "after, w and h must be integers and wait a number")
            mode = q.get("mode") or None
            if mode is not None and mode not in gui_render.KINDS:
                return json_error(400, f"mode must be one of {', '.join(gui_render.KINDS)}")
            v = self.known_view(mid, out)
            if v is None:      # tapping happens between rounds: wait in a worker thread
                try:
                    v = await anyio.to_thread.run_sync(self.view, mid, out)
                except TapTimeout as exc:  # a module stuck in execute(): try again later
                    return json_error(503, str(exc))
                except BVSError as exc:
                    return json_error(404, str(exc))
            bkey = (mid, out, fmt, mode, w, h)
            self._account_request()
            self.budget.asked(bkey, v.tap.seq)
            if after >= 0 and wait > 0:
                clock = self.budget.clock
                end = clock() + wait
                if v.tap.seq <= after:
                    await self._wait_newer(v, after, wait)
                # the budget: hold the request until this frame kind may render again,
                # rather than answer the old frame (the client would only ask again)
                delay = min(self.next_frame_at(v, fmt, mode, w, h), end) - clock()
                if delay > 0:
                    await asyncio.sleep(delay)
            got = self.cached_frame(v, fmt, mode, w, h)
            if got is None:
                if self._render_limiter is None:
                    self._render_limiter = anyio.CapacityLimiter(RENDER_THREADS)
                lower_thread_priority()  # the event loop's thread
                got = await anyio.to_thread.run_sync(self._frame_niced, v, fmt, mode, w, h,
                                                     limiter=self._render_limiter)
            if got is None:
                return Response(status_code=204, headers={"Cache-Control": "no-store"})
            data, headers = got
            return Response(data, media_type="image/png" if fmt == "png" else "image/jpeg",
                            headers={**headers, "Cache-Control": "no-store",
                                     "X-BVS-Fps": f"{self.budget.fps(bkey):.3g}"})

        async def command(request: Request) -> Response:
            body = json_body(request)
            if not isinstance(body, dict) or not isinstance(body.get("command"), str):
                return json_error(400, 'the body must be {"command": "a shell command line"}')
            line = body["command"].strip()
            if len(line) > MAX_COMMAND:
                return json_error(413, f"a command line is at most {MAX_COMMAND} characters")
            reply = await anyio.to_thread.run_sync(self.command, line)
            return JSONResponse(reply)

        async def events(request: Request) -> Response:
            try:
                interval = max(0.05, float(request.query_params.get("interval",
                                                                    1 / STATS_RATE)))
                log_after = int(request.query_params.get("log", max(0, self.logs.last - 100)))
            except ValueError:
                return json_error(400, "interval must be a number and log an integer")
            return StreamingResponse(self._stream(interval, log_after),
                                     media_type="text/event-stream",
                                     headers={"Cache-Control": "no-store",
                                              "X-Accel-Buffering": "no"})

        routes = [Route("/", index), Route("/index.html", index),
                  Route("/static/gui/{name:path}", static),
                  Route("/api/system", system),
                  Route("/api/view/{module}/{output}", view),
                  Route("/api/command", command, methods=["POST"]),
                  Route("/api/events", events)]
        return Starlette(routes=routes, exception_handlers={HTTPException: http_error})

    async def _wait_newer(self, v: _View, after: int, timeout: float) -> None:
        """Wait until the view has a value past ``after`` (or ``timeout`` s): one poller
        for all waiting requests, so a hundred waiting viewports cost one check a tick."""
        fut = asyncio.get_running_loop().create_future()
        entry = (after, fut)
        v.waiters.append(entry)
        if self._poller is None or self._poller.done():
            self._poller = asyncio.create_task(self._poll_views())
        try:
            await asyncio.wait_for(fut, timeout)
        except TimeoutError:
            pass
        finally:
            if entry in v.waiters:
                v.waiters.remove(entry)

    async def _poll_views(self, tick: float = 0.01) -> None:
        """Wake the requests whose view got a newer value; ends when none waits."""
        while not self.closing:
            cpu0 = self._cpu_clock()
            with self._views_lock:
                views = [v for v in self.views.values() if v.waiters]
            if not views:
                return
            for v in views:
                seq = v.tap.seq
                for after, fut in list(v.waiters):
                    if seq > after and not fut.done():
                        fut.set_result(None)
            self._fixed_cpu += self._cpu_clock() - cpu0
            await asyncio.sleep(tick)
        for v in list(self.views.values()):
            for _, fut in list(v.waiters):
                if not fut.done():
                    fut.set_result(None)

    async def _stream(self, interval: float, log_after: int):
        """The live stream: statistics, graph changes and log lines as SSE events."""
        yield "retry: 1000\n\n"
        shape = None
        while not self.closing:
            cpu0 = self._cpu_clock()
            events = []
            stats = statistics(self.system)
            now_shape = _graph_shape(self.system)
            if now_shape != shape:
                shape = now_shape
                events.append(_event("system", describe_system(self.system)))
            events.append(_event("stats", stats))
            lines = self.logs.after(log_after)
            if lines:
                log_after = lines[-1]["seq"]
                events.append(_event("log", lines))
            closed = self.system.closed
            if closed:
                events.append(_event("quit", {"round": stats["round"]}))
            self._fixed_cpu += self._cpu_clock() - cpu0
            for e in events:
                yield e
            if closed:
                return
            await asyncio.sleep(interval)

    def close(self) -> None:
        """End the streams, give back every tap, detach the log handler."""
        self.closing = True
        logging.getLogger("bvs").removeHandler(self.logs)
        with self._views_lock:
            views = list(self.views.items())
        for k, v in views:
            self._drop(k, v)


def _graph_shape(system: BVS) -> tuple:
    """What a ``system`` event reports: modules, pools, connections and option values
    (so that a ``set`` from the terminal shows in the page's forms too)."""
    return tuple((h.spec.id, h.pool, h.spec.library,
                  tuple(f"{p.source.module.id}.{p.source.name}" if p.source is not None
                        and p.source.module is not None else "" for p in
                        list(h.instance.inputs.values())),
                  tuple(h.instance.outputs), repr(h.instance.options()))
                 for h in list(system.modules.values()))


def _event(name: str, data: Any) -> str:
    return f"event: {name}\ndata: {json.dumps(jsonable(data) if name == 'log' else data)}\n\n"


class GuiServer(WebServer):
    """The GUI's :class:`~bvs.web.WebServer`; ``gui`` is its :class:`GuiApp`. Stops by
    itself once the system has quit (shell, GUI, Ctrl-C, SIGTERM)."""

    def __init__(self, gui: GuiApp, **kwargs: Any) -> None:
        super().__init__(gui.asgi(), name="bvs gui", **kwargs)
        self.gui = gui
        gui.server = self
        self._watch: threading.Thread | None = None

    def start(self, timeout: float = 10.0) -> GuiServer:
        super().start(timeout)
        if self._watch is None:
            self._watch = threading.Thread(target=self._watch_system, name="bvs-gui-watch",
                                           daemon=True)
            self._watch.start()
        return self

    def _watch_system(self) -> None:
        while not self._closed:
            if self.gui.system.closed:
                time.sleep(0.3)  # the streams tell their pages the system has quit
                self.shutdown()
                return
            self.gui.reap()
            time.sleep(0.2)

    def shutdown(self, timeout: float = 5.0) -> None:
        """Stop the streams, give the taps back, stop serving (idempotent)."""
        self.gui.close()
        super().shutdown(timeout)


def start_gui(system: BVS, *, shell: Shell | None = None, host: str = "127.0.0.1",
              port: int = 0, allow_remote: bool = False, open_browser: bool = False,
              fps: float = FPS, on_quit: Any = None, token: str | None = None,
              render_share: float = RENDER_SHARE) -> GuiServer:
    """Serve the live GUI of ``system`` in background threads.

    Parameters
    ----------
    system : BVS
        The system (running or not).
    shell : Shell, optional
        The shell whose commands the GUI runs (default: a new one).
    host, port : str, int
        Address to bind (loopback unless ``allow_remote``, which logs a warning); port 0
        picks a free one.
    open_browser : bool
        Open the URL in the default browser.
    fps : float
        Largest frame rate of a viewport.
    on_quit : callable, optional
        What the GUI's ``quit`` does after the shell's (default: quit the system).
    render_share : float
        Share of one core the viewports' frames may use (:data:`RENDER_SHARE`).

    Returns
    -------
    GuiServer
        ``.url`` (with the token), ``.headers()``, ``.shutdown()``; :func:`gui_line` is
        the line to print.
    """
    server = GuiServer(GuiApp(system, shell, fps, on_quit, render_share=render_share),
                       host=host, port=port,
                       allow_remote=allow_remote, token=token).start()
    if open_browser:
        try:
            webbrowser.open(server.url)
        except Exception as exc:  # no browser: the printed line is enough
            log.warning("cannot open a browser: %s", exc)
    return server


# -- the shell's ``gui`` command and ``bvs run --gui`` ------------------------------------

_servers: list[GuiServer] = []
_servers_lock = threading.Lock()


def _wake(shell: Shell) -> None:
    """After the GUI's ``quit``: end the terminal's prompt too (the shell is done)."""
    if shell.wake is not None:
        shell.wake()


def start_gui_for_shell(shell: Shell, **kwargs: Any) -> GuiServer:
    """The GUI of the shell's system, sharing the shell (started once; the shell's ``gui``
    command and ``bvs run --gui``). Keyword arguments as :func:`start_gui`."""
    srv = shell.gui
    if srv is not None and not srv._closed:
        return srv
    srv = start_gui(shell.system, shell=shell, on_quit=lambda: _wake(shell), **kwargs)
    shell.gui = srv
    with _servers_lock:
        _servers.append(srv)
    return srv


def stop_guis(system: BVS) -> None:
    """Shut down every GUI server started for ``system`` by the shell or ``bvs run``."""
    with _servers_lock:
        mine = [s for s in _servers if s.gui.system is system]
        _servers[:] = [s for s in _servers if s.gui.system is not system]
    for s in mine:
        s.shutdown()


def gui_requested(args: Any) -> bool:
    """Whether ``bvs run``'s flags ask for the GUI (any of the ``--gui*`` flags)."""
    return bool(getattr(args, "gui", False) or getattr(args, "gui_port", None) is not None
                or getattr(args, "gui_host", None) or getattr(args, "gui_open", False)
                or getattr(args, "gui_cpu", None) is not None)


def start_gui_from_args(shell: Shell, args: Any, out: Any = None) -> GuiServer | None:
    """Start the GUI as ``bvs run``'s flags ask and print :func:`gui_line` (None: not asked).

    Raises
    ------
    BVSError
        When the port cannot be bound or the host is not an address of this machine.
    """
    import sys

    if not gui_requested(args):
        return None
    host = args.gui_host or "127.0.0.1"
    from .server import is_loopback

    try:
        remote = not is_loopback(host)
    except BVSError as exc:  # the web layer names its own --host
        raise BVSError(str(exc).replace("--host", "--gui-host", 1)) from None
    if remote:
        print(f"bvs run: warning: --gui-host {host}: the GUI is reachable from other "
              "machines; anyone who has the token URL can control this system",
              file=sys.stderr, flush=True)
    cpu = getattr(args, "gui_cpu", None)
    srv = start_gui_for_shell(shell, host=host, port=args.gui_port or 0, allow_remote=remote,
                              open_browser=args.gui_open,
                              render_share=RENDER_SHARE if cpu is None else cpu / 100.0)
    print(gui_line(srv), file=out or sys.stdout, flush=True)
    return srv


def run_until_quit(system: BVS, shell: Shell, rounds: int | None = None) -> None:
    """``bvs run --no-shell --gui``: run in the background until the GUI's ``quit``, a
    stop (SHUTDOWN drain, signal) or, with ``rounds``, that many rounds. A pause from the
    GUI keeps the process (and the page) alive."""
    system.run(rounds=rounds, block=False)
    while not shell.done and not system.stopped:
        if rounds is not None and not system.running and system.info.round >= rounds:
            break
        time.sleep(0.05)
