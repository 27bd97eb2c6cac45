"""What the live GUI costs the rounds, measured side by side in one run.

1. A chain of 10 no-op modules whose first one sends a 1028x768 float32 map and a
   1028x768 BGR image every round (prepared arrays, so the round itself is ~10 us):
   round time without the GUI, and with the GUI open, 4 viewports of those outputs
   streaming (PNG and JPEG, each client at the page's 10 fps) and the live stream read.
2. The figure 4.1 pipeline (examples/ground_detection.conf) on a 1028x768 ``bvs sim``
   sample: the same comparison with viewports of cap.out1, calib.out2, elas.outL and
   ground.out1.
3. Viewport latency: a source at 20 rounds/s; from its send() (the value's stamp) to the
   encoded frame (``X-BVS-Rendered``), to the HTTP client having it, and to the frame
   shown by the page in headless Chromium (its image loaded), median.

The viewers run in a process of their own, as a browser would (4 long-polling clients at
10 fps asking for 440x330 frames as the page does, plus one reader of the live stream).

Without and with alternate (A B A B ...) so that drift of a shared machine hits both.
Run: .venv/bin/python benchmarks/gui.py [--quick]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import textwrap
import threading
import time
from pathlib import Path

import httpx

import bvs
from bvs.web.gui import start_gui
from bvs.web.gui_screenshot import figure_4_1_overrides

ROOT = Path(__file__).resolve().parents[1]

MODULES = textwrap.dedent('''
    import numpy as np
    import bvs

    _rng = np.random.default_rng(0)
    _DISP = [(_rng.random((768, 1028), np.float32) * 60 - 5) for _ in range(2)]
    _BGR = [_rng.integers(0, 256, (768, 1028, 3), dtype=np.uint8) for _ in range(2)]
    for a in _DISP + _BGR:
        a.flags.writeable = False

    class Big(bvs.Module):
        """Sends one of two prepared 1028x768 maps and images every round."""
        outDisp = bvs.Output(np.ndarray)
        outImage = bvs.Output(np.ndarray)

        def execute(self):
            i = self.info.round & 1
            self.outDisp.send(_DISP[i])
            self.outImage.send(_BGR[i])

    class Noop(bvs.Module):
        def execute(self):
            return bvs.Status.OK
''')


class _ViewerThreads:
    """Clients that stream views like the page does (long-poll, at most ``fps``), plus
    one reader of the live stream; record send->encoded and send->client latencies."""

    def __init__(self, base_url: str, token: str, views: list[str], fps: float) -> None:
        self.base_url, self.headers = base_url, {"Authorization": f"Bearer {token}"}
        self.period = 1.0 / fps
        self.stop = threading.Event()
        self.frames = 0
        self.encoded_ms: list[float] = []
        self.client_ms: list[float] = []
        self.threads = [threading.Thread(target=self._view, args=(v,), daemon=True)
                        for v in views] + [threading.Thread(target=self._events, daemon=True)]
        for t in self.threads:
            t.start()

    def _view(self, path: str) -> None:
        seq = 0
        with httpx.Client(base_url=self.base_url, headers=self.headers, timeout=30) as c:
            while not self.stop.is_set():
                t0 = time.perf_counter()
                r = c.get(f"/api/view/{path}?after={seq}&wait=2&w=440&h=330")
                now = time.time_ns()
                if r.status_code == 200 and int(r.headers["x-bvs-seq"]) > seq:
                    seq = int(r.headers["x-bvs-seq"])
                    self.frames += 1
                    stamp = int(r.headers["x-bvs-stamp"] or 0)
                    if stamp:
                        self.encoded_ms.append((int(r.headers["x-bvs-rendered"]) - stamp) / 1e6)
                        self.client_ms.append((now - stamp) / 1e6)
                rest = self.period - (time.perf_counter() - t0)
                if rest > 0:
                    self.stop.wait(rest)

    def _events(self) -> None:
        with httpx.stream("GET", self.base_url + "/api/events", headers=self.headers,
                          timeout=30) as r:
            for _ in r.iter_lines():
                if self.stop.is_set():
                    break


def _viewer_process(argv: list[str]) -> None:
    """``gui.py --viewer BASE_URL TOKEN FPS VIEW...``: stream until stdin closes, then print
    the frames and latencies as JSON (a process of its own, as a browser is)."""
    base, token, fps, *views = argv
    v = _ViewerThreads(base, token, views, float(fps))
    while v.frames < len(views):
        time.sleep(0.01)
    print("ready", flush=True)
    sys.stdin.read()
    v.stop.set()
    for t in v.threads:
        t.join(10)
    print(json.dumps({"frames": v.frames, "encoded_ms": v.encoded_ms,
                      "client_ms": v.client_ms}), flush=True)


class Viewers:
    """The viewer process for a GUI server: ``with Viewers(srv, views) as v: ...``; after the
    block, ``v.result`` holds its frames and latencies."""

    def __init__(self, srv, views: list[str], fps: float = 10.0,
                 system: bvs.BVS | None = None) -> None:
        self.args = [sys.executable, __file__, "--viewer", srv.base_url, srv.token, str(fps),
                     *views]
        self.system = system
        self.result: dict = {}

    def __enter__(self) -> Viewers:
        self.proc = subprocess.Popen(self.args, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                     text=True)
        self._ready = threading.Event()
        threading.Thread(target=self._read_ready, daemon=True).start()
        deadline = time.monotonic() + 60
        while not self._ready.is_set() and time.monotonic() < deadline:
            if self.system is not None and not self.system.running:
                self.system.step(1)     # every viewport needs a first frame
            else:
                time.sleep(0.01)
        return self

    def _read_ready(self) -> None:
        self.proc.stdout.readline()
        self._ready.set()

    def __exit__(self, *exc) -> None:
        out, _ = self.proc.communicate("", timeout=60)
        self.result = json.loads(out.strip().splitlines()[-1])


def _per_round(system: bvs.BVS, rounds: int) -> tuple[float, float, float]:
    """Wall and round-thread CPU seconds per round (every module runs in this thread), and
    the CPU seconds per wall second of the process's other threads (GUI, numba workers)."""
    t0, c0, p0 = time.perf_counter(), time.thread_time(), time.process_time()
    system.step(rounds)
    wall, mine = time.perf_counter() - t0, time.thread_time() - c0
    return wall / rounds, mine / rounds, (time.process_time() - p0 - mine) / wall


def compare(system: bvs.BVS, views: list[str], rounds: int, pairs: int) -> dict:
    """Median seconds per round without and with the GUI and its viewers, alternating."""
    without, with_gui, frames = [], [], 0
    for _ in range(pairs):
        without.append(_per_round(system, rounds))
        srv = start_gui(system)
        try:
            with Viewers(srv, views, system=system) as v:
                with_gui.append(_per_round(system, rounds))
            frames += v.result["frames"]
        finally:
            srv.shutdown()
    return {"without": statistics.median(w for w, _, _ in without),
            "with": statistics.median(w for w, _, _ in with_gui),
            "cpu_without": statistics.median(c for _, c, _ in without),
            "cpu_with": statistics.median(c for _, c, _ in with_gui), "frames": frames,
            # CPU of the other threads (the GUI's; numba's workers in both)
            "gui_cpu": statistics.median(g for _, _, g in with_gui)
            - statistics.median(g for _, _, g in without),
            "without_all": [w for w, _, _ in without],
            "with_all": [w for w, _, _ in with_gui]}


def _system(tmp: str, specs: list[str], extra: str = "") -> bvs.BVS:
    body = "[bvs]\nmodulePath = .\nlogSystem = off\n" + "".join(
        f"modules {'=' if i == 0 else '+='} {s}\n" for i, s in enumerate(specs)) + extra
    path = Path(tmp) / "b.conf"
    path.write_text(body)
    return bvs.BVS(config=str(path), log=False)


def latency(tmp: str, samples: int) -> tuple[float, float, int]:
    with _system(tmp, ["big(Big)"], "minRoundTime = 50\n") as s:
        srv = start_gui(s)
        try:
            s.run(block=False)
            with Viewers(srv, ["big/outDisp.jpg"], fps=100) as v:
                time.sleep(samples / 20)                    # 20 values a second
            s.pause()
        finally:
            srv.shutdown()
    r = v.result
    return statistics.median(r["encoded_ms"]), statistics.median(r["client_ms"]), \
        len(r["encoded_ms"])


def browser_latency(tmp: str, seconds: float) -> tuple[float, int] | None:
    """Median ms from send() to the frame shown in headless Chromium (None: no browser)."""
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        return None
    from bvs.web.gui_screenshot import BROWSER_ARGS, CHROMIUM

    if not Path(CHROMIUM).is_file():
        return None
    got: dict[str, float] = {}
    with _system(tmp, ["big(Big)"], "minRoundTime = 50\n") as s:
        srv = start_gui(s)
        try:
            s.run(block=False)
            with sync_playwright() as pw:
                b = pw.chromium.launch(executable_path=CHROMIUM, headless=True,
                                       args=BROWSER_ARGS)
                page = b.new_page(viewport={"width": 1200, "height": 900})
                page.goto(srv.url)
                page.wait_for_selector("#app[data-state=ready]")
                page.click('.port.out[data-key="big.outDisp"]')
                vp = page.locator('.viewport[data-key="big.outDisp"]')
                end = time.monotonic() + seconds
                while time.monotonic() < end:
                    shown, ms = vp.get_attribute("data-shown"), vp.get_attribute("data-latency")
                    if shown and ms:
                        got[shown] = float(ms)
                    time.sleep(0.01)
                b.close()
            s.pause()
        finally:
            srv.shutdown()
    return (statistics.median(got.values()), len(got)) if got else None


def main() -> None:
    if sys.argv[1:2] == ["--viewer"]:
        return _viewer_process(sys.argv[2:])
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="fewer rounds (a smoke run)")
    ap.add_argument("--sample", type=Path, help="a 1028x768 bvs sim dataset to reuse")
    args = ap.parse_args()
    q = args.quick
    print(f"machine: {platform.machine()}, {os.cpu_count()} cores, "
          f"Python {platform.python_version()}, load average "
          f"{', '.join(f'{x:.1f}' for x in os.getloadavg())}")
    with tempfile.TemporaryDirectory() as tmp:
        for name in ("Big", "Noop"):
            (Path(tmp) / f"{name}.py").write_text(MODULES)

        print("\n1. chain of 10 no-op modules (the first sends 1028x768 map + image)")
        views = ["big/outDisp.jpg", "big/outDisp.png", "big/outImage.jpg", "big/outImage.png"]
        with _system(tmp, ["big(Big)"] + [f"n{i}(Noop)" for i in range(9)]) as s:
            s.step(200)
            r = compare(s, views, 2000 if q else 20000, 2 if q else 5)
        d = (r["with"] - r["without"]) * 1e6
        print(f"   without GUI: {r['without'] * 1e6:8.2f} us/round   with GUI + 4 viewports: "
              f"{r['with'] * 1e6:8.2f} us/round   overhead {d:+.2f} us/round "
              f"(target <= 20 us; {r['frames']} frames streamed)")
        print("   runs without: " + ", ".join(f"{x * 1e6:.2f}" for x in r["without_all"])
              + " | with: " + ", ".join(f"{x * 1e6:.2f}" for x in r["with_all"]))
        print(f"   round-thread CPU time: {r['cpu_without'] * 1e6:.2f} -> "
              f"{r['cpu_with'] * 1e6:.2f} us/round "
              f"({(r['cpu_with'] - r['cpu_without']) * 1e6:+.2f} us); the GUI's threads used "
              f"{100 * r['gui_cpu']:.0f} % of a core")

        print("\n2. figure 4.1 pipeline at 1028x768 (examples/ground_detection.conf)")
        sample = args.sample
        if sample is None:
            from bvs.sim import generate

            sample = Path(tmp) / "sample"
            generate(sample, videos=["sidewalk"], frames=4, scale=1.0, seed=0, supersample=1,
                     progress=False)
        conf = ROOT / "examples" / "ground_detection.conf"
        views = ["cap/out1.png", "calib/out2.jpg", "elas/outL.png", "ground/out1.jpg"]
        with bvs.BVS(config=str(conf), overrides=figure_4_1_overrides(sample.resolve(),
                                                                       Path(tmp)),
                     log=False) as s:
            s.step(2)
            r = compare(s, views, 3 if q else 6, 2 if q else 5)
        pct = 100 * (r["with"] / r["without"] - 1)
        print(f"   without GUI: {r['without'] * 1e3:8.1f} ms/round   with GUI + 4 viewports: "
              f"{r['with'] * 1e3:8.1f} ms/round   overhead {pct:+.1f} % (target <= 5 %; "
              f"{r['frames']} frames streamed)")
        print("   runs without: " + ", ".join(f"{x * 1e3:.1f}" for x in r["without_all"])
              + " | with: " + ", ".join(f"{x * 1e3:.1f}" for x in r["with_all"]))
        print(f"   round-thread CPU time: {r['cpu_without'] * 1e3:.1f} -> "
              f"{r['cpu_with'] * 1e3:.1f} ms/round "
              f"({100 * (r['cpu_with'] / r['cpu_without'] - 1):+.1f} %); the GUI's threads used "
              f"{100 * r['gui_cpu']:.0f} % of a core")

        print("\n3. viewport latency (1028x768 float32 map, colour-mapped to a 440x330 JPEG)")
        enc, client, n = latency(tmp, 20 if q else 100)
        print(f"   send() -> encoded frame: median {enc:.1f} ms;  send() -> HTTP client: "
              f"median {client:.1f} ms  ({n} frames)")
        page = browser_latency(tmp, 3 if q else 8)
        if page is None:
            print("   send() -> shown in the page: no Chromium/playwright, not measured")
        else:
            print(f"   send() -> shown in headless Chromium (image decoded): median "
                  f"{page[0]:.1f} ms  ({page[1]} frames)")


if __name__ == "__main__":
    main()
