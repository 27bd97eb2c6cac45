"""The viewports' render budget: a share of one core, and the frame rates that fit in it.

Rendering a viewport's frame (scaling, colour-mapping, encoding) and serving it run in the
GUI server's threads, beside the system's rounds. So that a GUI with many viewports,
large values or PNG frames never takes more than a bounded part of the machine, the
server measures the CPU time of every frame it renders (``time.thread_time()`` in the
rendering thread) and of its event loop per request (:meth:`RenderBudget.set_overhead`),
and gives each viewport a frame rate such that, together, its frames stay within
``share`` of one core (:data:`SHARE`, 5 %):

* every frame kind (output, format, mode, size) asked for in the last ``active_s``
  seconds takes part; its cost is the median CPU time of its last 9 renders (a cold
  first render or a rare slow one does not throttle it) plus the HTTP handling of one
  frame, and it needs that cost times its rate: the full rate (:data:`bvs.web.gui.FPS`),
  or the rate its output gets new values at if that is lower (a kind renders only new
  values);
* the share is filled from the cheapest need up (water-filling): a kind that needs less
  than an equal part keeps the full rate and leaves the rest to the others; the costly
  ones share what is left equally, i.e. run slower;
* a rate never drops below ``min_fps`` (a viewport always moves); only there can
  rendering exceed the share (e.g. a hundred costly viewports at once).

Pure bookkeeping (no web, no rendering); the clock is injectable for tests. The GUI puts
its event loop's CPU down to the view requests, all but the live stream's and the
wake-up poller's, which do not grow with the frame rate. Not
counted: OpenCV's helper threads (the decimation of a large value is split across them;
small next to the encoding), and the browser.

Examples
--------
>>> rates = allocate({"a": 0.001, "b": 0.004}, share=0.03, fps=10.0)
>>> {k: round(r, 3) for k, r in rates.items()}   # a needs 1 %: 10 fps; b gets the 2 % left
{'a': 10.0, 'b': 5.0}
"""

from __future__ import annotations

import collections
import statistics
import threading
import time
from collections.abc import Callable, Hashable
from typing import Any

#: Share of one core the viewports' frames (rendering and serving) may use.
SHARE = 0.05
#: The lowest frame rate the budget gives a viewport.
MIN_FPS = 0.5


def allocate(costs: dict[Hashable, float], share: float, fps: float,
             min_fps: float = MIN_FPS,
             wanted: dict[Hashable, float] | None = None) -> dict[Hashable, float]:
    """Frame rates for frame kinds of the given CPU seconds per frame within ``share``.

    Parameters
    ----------
    costs : dict
        CPU seconds one frame of each kind costs (0 or unknown: free).
    share : float
        CPU seconds per second all of them may use together.
    fps : float
        The rate a kind gets when the share allows (the largest).
    min_fps : float
        The smallest rate given.
    wanted : dict, optional
        Frames per second a kind would render at most (its output's rate of new
        values) where below ``fps``.

    Returns
    -------
    dict
        Frames per second per kind, in ``[min(min_fps, fps), fps]``.
    """
    wanted = wanted or {}
    need = {k: min(fps, wanted.get(k, fps)) * c for k, c in costs.items()}
    rates: dict[Hashable, float] = {}
    left, n = share, len(costs)
    for key, cost in sorted(costs.items(), key=lambda kv: need[kv[0]]):
        part = left / n if n else 0.0
        if need[key] <= part:
            rates[key] = fps
            left -= need[key]
        else:
            rates[key] = max(min(fps, min_fps), part / cost)
            left -= part
        n -= 1
    return rates


class RenderBudget:
    """Per-kind render costs, measured CPU use and the frame rates that fit ``share``.

    Parameters
    ----------
    share : float
        Share of one core rendering may use (CPU seconds per second).
    fps : float
        Largest frame rate of a viewport.
    min_fps : float
        Smallest frame rate the budget gives.
    active_s : float
        A kind asked for within this many seconds takes part in the budget.
    window : float
        Seconds over which :meth:`used` measures the CPU spent.
    clock : callable
        Monotonic seconds (injectable for tests).

    Examples
    --------
    >>> t = [0.0]
    >>> b = RenderBudget(share=0.03, fps=10.0, clock=lambda: t[0])
    >>> b.asked("jpg"); b.charge("jpg", 0.006)   # 6 ms a frame: 10 fps would be 6 %
    >>> round(b.fps("jpg"), 2)
    5.0
    """

    def __init__(self, share: float = SHARE, fps: float = 10.0, min_fps: float = MIN_FPS,
                 active_s: float = 3.0, window: float = 2.0,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self.share, self.max_fps, self.min_fps = float(share), float(fps), float(min_fps)
        self.active_s, self.window = float(active_s), float(window)
        self.clock = clock
        #: key -> CPU seconds of its last renders
        self._costs: dict[Hashable, collections.deque[float]] = {}
        self._asked: dict[Hashable, float] = {}
        #: key -> recent (time, sequence number) of the output's value: its rate
        self._seqs: dict[Hashable, collections.deque[tuple[float, int]]] = {}
        self._spent: collections.deque[tuple[float, float]] = collections.deque()
        #: CPU seconds the server spends on one frame besides rendering it (the HTTP
        #: request in the event loop), added to every kind's cost: :meth:`set_overhead`
        self.overhead = 0.0
        self.loop_share = 0.0
        self._rates: dict[Hashable, float] | None = None
        self._rates_at = -1e18
        self._lock = threading.Lock()

    def asked(self, key: Hashable, seq: int | None = None) -> None:
        """A viewport asked for a frame of ``key`` now (it takes part in the budget);
        ``seq``: the sequence number of the output's newest value (gives its rate)."""
        now = self.clock()
        with self._lock:
            if key not in self._asked or now - self._asked[key] > self.active_s:
                self._rates = None      # a kind joins: share again
            self._asked[key] = now
            if seq is not None:
                h = self._seqs.setdefault(key, collections.deque(maxlen=8))
                if not h or now - h[-1][0] >= 0.5:   # a sample every half second
                    h.append((now, seq))

    def value_rate(self, key: Hashable) -> float | None:
        """New values per second of ``key``'s output over the last few seconds (None:
        not known yet)."""
        h = self._seqs.get(key)
        if not h or len(h) < 2 or h[-1][0] - h[0][0] < 0.5:
            return None
        return max(0.0, (h[-1][1] - h[0][1]) / (h[-1][0] - h[0][0]))

    def charge(self, key: Hashable, cpu_s: float) -> None:
        """A frame of ``key`` was rendered for ``cpu_s`` CPU seconds."""
        now = self.clock()
        cpu_s = max(0.0, float(cpu_s))
        with self._lock:
            self._costs.setdefault(key, collections.deque(maxlen=9)).append(cpu_s)
            self._spent.append((now, cpu_s))
            self._trim(now)
            self._rates = None

    def set_overhead(self, per_frame_s: float, loop_share: float | None = None) -> None:
        """The CPU seconds one frame costs besides its rendering (measured by the caller:
        its event loop's CPU per request), and the loop's share of a core (reported)."""
        with self._lock:
            self.overhead = max(0.0, float(per_frame_s))
            if loop_share is not None:
                self.loop_share = max(0.0, float(loop_share))
            self._rates = None

    def _trim(self, now: float) -> None:
        while self._spent and now - self._spent[0][0] > self.window:
            self._spent.popleft()

    def _active(self, now: float) -> dict[Hashable, float]:
        gone = [k for k, t in self._asked.items() if now - t > 60.0]
        for k in gone:      # forget kinds nobody asked for in a minute
            del self._asked[k]
            self._costs.pop(k, None)
            self._seqs.pop(k, None)
        return {k: self.cost(k) + self.overhead for k, t in self._asked.items()
                if now - t <= self.active_s}

    def cost(self, key: Hashable) -> float:
        """CPU seconds a frame of ``key`` costs: the median of its last renders (0: none)."""
        c = self._costs.get(key)
        return statistics.median(c) if c else 0.0

    def rates(self) -> dict[Hashable, float]:
        """Frames per second of every active kind (recomputed at most once a second
        unless a kind joins or a frame is charged)."""
        now = self.clock()
        with self._lock:
            if self._rates is None or now - self._rates_at > 1.0:
                active = self._active(now)
                wanted = {k: r for k in active if (r := self.value_rate(k)) is not None}
                self._rates = allocate(active, self.share, self.max_fps, self.min_fps, wanted)
                self._rates_at = now
            return self._rates

    def fps(self, key: Hashable) -> float:
        """The frame rate ``key`` may render at now (the largest for a new kind)."""
        return self.rates().get(key, self.max_fps)

    def period(self, key: Hashable) -> float:
        """Seconds between two frames of ``key`` (1 / :meth:`fps`)."""
        return 1.0 / self.fps(key)

    def used(self) -> float:
        """CPU seconds per second spent rendering over the last ``window`` seconds."""
        now = self.clock()
        with self._lock:
            self._trim(now)
            return sum(c for _, c in self._spent) / self.window

    def report(self, name: Callable[[Hashable], str] = str) -> dict[str, Any]:
        """``{"share", "used", "http_ms", "loop_share", "fps": {name: fps}, "limited"}`` for
        ``/api/system``: the budget, the share of a core rendering used, the HTTP CPU per
        frame (ms) and the event loop's share of a core, and each active kind's frame
        rate (by ``name(key)``; the largest where several kinds share a name)."""
        fps: dict[str, float] = {}
        for key, rate in self.rates().items():
            n = name(key)
            fps[n] = round(max(rate, fps.get(n, 0.0)), 2)
        return {"share": self.share, "used": round(self.used(), 4),
                "http_ms": round(self.overhead * 1e3, 3),
                "loop_share": round(self.loop_share, 4), "fps": fps,
                "limited": any(r < self.max_fps for r in fps.values())}
