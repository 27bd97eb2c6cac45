"""What the live GUI costs the rounds (issue 10), measured in one process on one system.

1. Render cost per frame and viewport kind: CPU time (``time.thread_time()``, and the
   process's, which adds OpenCV's helper threads) of rendering and encoding one 440x330
   frame of each figure 4.1 output, as the server does it (its reusable buffers), JPEG
   and PNG; and what that is of the render budget (bvs.web.gui_budget).
2. The figure 4.1 pipeline (examples/ground_detection.conf) on a 1028x768 ``bvs sim``
   sample, ONE system and ONE GUI server for the whole run, alternating blocks of
   ``--rounds`` rounds (A B, B A, A B, ...; ``--pairs`` pairs):
     A: 4 viewport clients streaming cap.out1, calib.out2, elas.outL and ground.out1 as
        the page does (long-poll, JPEG for images and colour maps after a first PNG, at
        most 10 fps or what X-BVS-Fps says, 440x330) plus one reader of the live stream;
     B: the clients paused and the GUI's taps given back (the server up, idle).
   Overhead = median over the pairs of (seconds per round in A / in B) - 1, with the
   interquartile range of those ratios; CPU per round of the round thread, and CPU of
   the GUI's event-loop thread, its worker (render) threads, the viewer process and
   the rest of this process (numba's workers, OpenCV's), per block. For comparison,
   blocks with no GUI server at all, before it starts and after it stops ("plain").
3. A chain of 10 no-op modules whose first one sends a 1028x768 float32 map and a BGR
   image every round (~10 us rounds): the same A/B blocks, overhead in us per round.
4. Viewport latency: a source at 20 rounds/s; from send() (the value's stamp) to the
   encoded frame, to the HTTP client, and to the frame shown in headless Chromium.

The viewers run in a process of their own, as a browser would.
Run: .venv/bin/python benchmarks/gui.py [--write] [--quick] [--sample DIR]
(--write: benchmarks/RESULTS-gui.md; --quick: a smoke run, few blocks).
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

import cv2
import httpx
import numpy as np

import bvs
from bvs.web import gui, gui_render
from bvs.web.gui import RENDER_SHARE, start_gui
from bvs.web.gui_budget import allocate
from bvs.web.gui_screenshot import figure_4_1_overrides

ROOT = Path(__file__).resolve().parents[1]
W, H = 440, 330                      # what the page asks for (gui.js VIEW_W x VIEW_H)
FIG41_VIEWS = ["cap/out1", "calib/out2", "elas/outL", "ground/out1"]
CHAIN_VIEWS = ["big/outDisp", "big/outImage", "big/outGrey", "big/outMask"]

MODULES = textwrap.dedent('''
    import numpy as np
    import bvs

    _rng = np.random.default_rng(0)
    _DISP = [(_rng.random((768, 1028), np.float32) * 60 - 5) for _ in range(2)]
    _BGR = [_rng.integers(0, 256, (768, 1028, 3), dtype=np.uint8) for _ in range(2)]
    _GREY = [b[:, :, 1].copy() for b in _BGR]
    _MASK = [d > 20 for d in _DISP]
    for a in _DISP + _BGR + _GREY + _MASK:
        a.flags.writeable = False

    class Big(bvs.Module):
        """Sends one of two prepared 1028x768 maps, images and masks every round."""
        outDisp = bvs.Output(np.ndarray)
        outImage = bvs.Output(np.ndarray)
        outGrey = bvs.Output(np.ndarray)
        outMask = bvs.Output(np.ndarray)

        def execute(self):
            i = self.info.round & 1
            self.outDisp.send(_DISP[i])
            self.outImage.send(_BGR[i])
            self.outGrey.send(_GREY[i])
            self.outMask.send(_MASK[i])

    class Noop(bvs.Module):
        def execute(self):
            return bvs.Status.OK
''')


# -- the viewer process (a browser's part) -------------------------------------------------


class _ViewerThreads:
    """Clients that stream views as the page does, plus one reader of the live stream;
    ``active`` cleared: they finish the request in flight and wait (the stream closes)."""

    def __init__(self, base_url: str, token: str, views: list[str], fps: float) -> None:
        self.base_url, self.headers = base_url, {"Authorization": f"Bearer {token}"}
        self.fps = fps
        self.stop = threading.Event()
        self.active = threading.Event()
        self.active.set()
        self.lock = threading.Lock()
        self.frames = 0
        self.seen: dict[str, int] = {}       # view -> frames
        self.busy: set[str] = set()          # clients with a request in flight
        self.encoded_ms: list[float] = []
        self.client_ms: list[float] = []
        self.fps_seen: dict[str, float] = {}
        self.threads = [threading.Thread(target=self._view, args=(v,), daemon=True)
                        for v in views] + [threading.Thread(target=self._events, daemon=True)]
        for t in self.threads:
            t.start()

    def _view(self, path: str) -> None:
        seq, kind, fps = 0, "", self.fps
        with httpx.Client(base_url=self.base_url, headers=self.headers, timeout=30) as c:
            while not self.stop.is_set():
                if not self.active.is_set():
                    with self.lock:
                        self.busy.discard(path)
                    self.active.wait(0.1)
                    continue
                with self.lock:
                    self.busy.add(path)
                t0 = time.perf_counter()
                ext = "jpg" if kind in ("image", "colormap") else "png"   # as gui.js does
                r = c.get(f"/api/view/{path}.{ext}?after={seq}&wait=2&w={W}&h={H}")
                now = time.time_ns()
                if r.status_code == 200 and int(r.headers["x-bvs-seq"]) > seq:
                    seq, kind = int(r.headers["x-bvs-seq"]), r.headers["x-bvs-kind"]
                    fps = float(r.headers.get("x-bvs-fps") or self.fps)
                    with self.lock:
                        self.frames += 1
                        self.seen[path] = self.seen.get(path, 0) + 1
                        self.fps_seen[path] = fps
                    stamp = int(r.headers["x-bvs-stamp"] or 0)
                    if stamp:
                        self.encoded_ms.append((int(r.headers["x-bvs-rendered"]) - stamp) / 1e6)
                        self.client_ms.append((now - stamp) / 1e6)
                rest = 1.0 / fps - (time.perf_counter() - t0)
                if rest > 0:
                    self.stop.wait(rest)

    def _events(self) -> None:
        while not self.stop.is_set():
            if not self.active.wait(0.1):
                continue
            with httpx.stream("GET", self.base_url + "/api/events", headers=self.headers,
                              timeout=30) as r:
                for _ in r.iter_lines():
                    if self.stop.is_set() or not self.active.is_set():
                        break

    def idle(self) -> bool:
        with self.lock:
            return not self.busy


def _viewer_process(argv: list[str]) -> None:
    """``gui.py --viewer BASE_URL TOKEN FPS VIEW...``: stream; stdin lines ``pause``,
    ``resume``, ``stat`` answer ``paused|streaming|stat CPU FRAMES`` (this process's CPU
    seconds so far, frames so far) once done; at EOF print the latencies as JSON."""
    base, token, fps, *views = argv
    v = _ViewerThreads(base, token, views, float(fps))

    def reply(word: str) -> None:
        print(f"{word} {time.process_time():.6f} {v.frames}", flush=True)

    def streaming() -> None:
        before = dict(v.seen)
        while any(v.seen.get(p, 0) <= before.get(p, 0) for p in views):
            time.sleep(0.005)
        reply("streaming")

    streaming()
    for line in sys.stdin:
        word = line.strip()
        if word == "pause":
            v.active.clear()
            while not v.idle():
                time.sleep(0.005)
            reply("paused")
        elif word == "resume":
            v.active.set()
            streaming()
        elif word == "stat":
            reply("stat")
    v.active.set()
    v.stop.set()
    for t in v.threads:
        t.join(10)
    print(json.dumps({"frames": v.frames, "encoded_ms": v.encoded_ms,
                      "client_ms": v.client_ms, "fps": v.fps_seen}), flush=True)


class Viewers:
    """The viewer process for a GUI server. While it waits for a reply it steps the system
    a round at a time if the system is not running (viewports need new values)."""

    def __init__(self, srv, views: list[str], system: bvs.BVS, fps: float = 10.0) -> None:
        self.system = system
        self.proc = subprocess.Popen([sys.executable, __file__, "--viewer", srv.base_url,
                                      srv.token, str(fps), *views], stdin=subprocess.PIPE,
                                     stdout=subprocess.PIPE, text=True)
        self.result: dict = {}
        self.cpu, self.frames = self._wait_reply()

    def _wait_reply(self) -> tuple[float, int]:
        got: list[str] = []
        t = threading.Thread(target=lambda: got.append(self.proc.stdout.readline()),
                             daemon=True)
        t.start()
        t.join(0.05)                  # a quick answer needs no rounds
        deadline = time.monotonic() + 120
        while t.is_alive() and time.monotonic() < deadline:
            if not self.system.running:
                self.system.step(1)
            else:
                time.sleep(0.01)
        t.join(1)
        if not got or not got[0].strip():
            raise RuntimeError("the viewer process did not answer")
        _, cpu, frames = got[0].split()
        return float(cpu), int(frames)

    def command(self, word: str) -> tuple[float, int]:
        """``pause``, ``resume`` or ``stat``; (viewer CPU seconds, frames) once done."""
        self.proc.stdin.write(word + "\n")
        self.proc.stdin.flush()
        self.cpu, self.frames = self._wait_reply()
        return self.cpu, self.frames

    def close(self) -> dict:
        out, _ = self.proc.communicate("", timeout=120)
        self.result = json.loads(out.strip().splitlines()[-1])
        return self.result


# -- measuring blocks ----------------------------------------------------------------------


def _thread_cpu() -> dict[str, float]:
    """CPU seconds so far of this process's Python threads, summed by group."""
    out = {"loop": 0.0, "workers": 0.0}
    for t in threading.enumerate():
        if t.ident is None:
            continue
        group = "loop" if t.name == "bvs gui" else "workers" if t.name.startswith("AnyIO") \
            else None
        if group is None:
            continue
        try:
            out[group] += time.clock_gettime(time.pthread_getcpuclockid(t.ident))
        except (OSError, AttributeError):
            pass
    return out


def block(system: bvs.BVS, rounds: int) -> dict[str, float]:
    """Step ``rounds`` rounds: wall and CPU seconds per round of the round thread (this
    one), CPU shares of a core of the GUI's loop and worker threads and the rest."""
    g0 = _thread_cpu()
    t0, c0, p0 = time.perf_counter(), time.thread_time(), time.process_time()
    system.step(rounds)
    wall, mine, proc = (time.perf_counter() - t0, time.thread_time() - c0,
                        time.process_time() - p0)
    g1 = _thread_cpu()
    loop, workers = g1["loop"] - g0["loop"], g1["workers"] - g0["workers"]
    return {"s": wall / rounds, "cpu": mine / rounds, "wall": wall, "loop": loop / wall,
            "workers": max(0.0, workers) / wall,
            "other": max(0.0, proc - mine - loop - workers) / wall}


def _q(xs: list[float]) -> tuple[float, float, float]:
    """(median, first quartile, third quartile)."""
    if len(xs) < 2:
        return (xs[0], xs[0], xs[0]) if xs else (float("nan"),) * 3
    q1, _, q3 = statistics.quantiles(xs, n=4, method="inclusive")
    return statistics.median(xs), q1, q3


def compare(system: bvs.BVS, views: list[str], rounds: int, pairs: int,
            plain_blocks: int) -> dict:
    """Plain blocks (no server), then ``pairs`` A/B pairs on one server, then plain again."""
    plain = [block(system, rounds) for _ in range(plain_blocks)]
    srv = start_gui(system)
    a_blocks: list[dict] = []
    b_blocks: list[dict] = []
    try:
        v = Viewers(srv, views, system)
        cpu_mark, frames_mark = v.cpu, v.frames
        streaming = True
        for i in range(pairs):
            for phase in ("AB" if i % 2 == 0 else "BA"):
                if phase == "A" and not streaming:
                    cpu_mark, frames_mark = v.command("resume")
                    streaming = True
                elif phase == "B" and streaming:
                    v.command("pause")
                    srv.gui.reap(0)              # give the taps back: the server idles
                    streaming = False
                    cpu_mark, frames_mark = v.cpu, v.frames
                b = block(system, rounds)
                if phase == "A":
                    cpu, frames = v.command("stat")       # CPU and frames of the block
                    b["viewer"] = (cpu - cpu_mark) / b["wall"]
                    b["fps"] = (frames - frames_mark) / b["wall"] / len(views)
                    cpu_mark, frames_mark = v.cpu, v.frames
                    a_blocks.append(b)
                else:
                    b["viewer"] = 0.0
                    b_blocks.append(b)
        v.command("resume")
        budget = srv.gui.budget.report(lambda k: f"{k[0]}.{k[1]}")
        v.close()
    finally:
        srv.shutdown()
    plain += [block(system, rounds) for _ in range(plain_blocks)]
    ratios = [a["s"] / b["s"] for a, b in zip(a_blocks, b_blocks)]
    cpu_ratios = [a["cpu"] / b["cpu"] for a, b in zip(a_blocks, b_blocks)]
    return {"a": a_blocks, "b": b_blocks, "plain": plain, "ratios": ratios,
            "cpu_ratios": cpu_ratios, "budget": budget, "latency": v.result}


def _system(tmp: str, specs: list[str], extra: str = "") -> bvs.BVS:
    body = "[bvs]\nmodulePath = .\nlogSystem = off\n" + "".join(
        f"modules {'=' if i == 0 else '+='} {s}\n" for i, s in enumerate(specs)) + extra
    path = Path(tmp) / "b.conf"
    path.write_text(body)
    return bvs.BVS(config=str(path), log=False)


# -- render cost per kind ------------------------------------------------------------------


def render_costs(values: dict[str, np.ndarray], n: int) -> list[dict]:
    """Median CPU ms of one 440x330 frame per value and format, as the server renders it."""
    rows = []
    time.sleep(1.0)   # numba's (TBB's) workers spin a while after the rounds: let them sleep
    for name, value in values.items():
        kind = gui_render.render(value, W, H).kind
        row = {"name": name, "what": gui_render.describe(value), "kind": kind}
        for fmt in ("jpg", "png"):
            buffers: dict = {}
            t, p = [], []
            for _ in range(n):
                c0, p0 = time.thread_time(), time.process_time()
                gui_render.encode(gui_render.render(value, W, H, None, buffers).image, fmt)
                t.append(time.thread_time() - c0)
                p.append(time.process_time() - p0)
            row[fmt] = (statistics.median(t) * 1e3, statistics.median(p) * 1e3)
            row[fmt + "_kib"] = len(gui_render.encode(
                gui_render.render(value, W, H).image, fmt)) / 1024
        row["page"] = "jpg" if kind in ("image", "colormap") else "png"
        rows.append(row)
    return rows


def fig41_values(system: bvs.BVS) -> dict[str, np.ndarray]:
    outs = [("cap", "out1"), ("calib", "out2"), ("elas", "outL"), ("ground", "out1"),
            ("ground", "outMask")]
    taps = [system.tap(m, o) for m, o in outs]
    try:
        system.step(2)
        return {f"{m}.{o}": t.latest()[1] for (m, o), t in zip(outs, taps)
                if isinstance(t.latest()[1], np.ndarray)}
    finally:
        for t in taps:
            t.close()


# -- latency ---------------------------------------------------------------------------------


def latency(tmp: str, seconds: float) -> tuple[float, float, int]:
    with _system(tmp, ["big(Big)"], "minRoundTime = 50\n") as s:
        srv = start_gui(s)
        try:
            s.run(block=False)
            v = Viewers(srv, ["big/outDisp"], s, fps=100)
            time.sleep(seconds)                   # 20 values a second
            r = v.close()
            s.pause()
        finally:
            srv.shutdown()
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


# -- report ----------------------------------------------------------------------------------


def _pct(x: float) -> str:
    return f"{100 * x:+.1f} %"


def overhead_lines(r: dict, unit: float, label: str, us: bool) -> list[str]:
    a = [x["s"] for x in r["a"]]
    b = [x["s"] for x in r["b"]]
    plain = [x["s"] for x in r["plain"]]
    med, q1, q3 = _q(r["ratios"])
    cmed, cq1, cq3 = _q(r["cpu_ratios"])
    diffs = [(x - y) * 1e6 for x, y in zip(a, b)]
    dmed, dq1, dq3 = _q(diffs)
    u = "us" if us else "ms"
    f = (lambda s: f"{s * 1e6:.2f}") if us else (lambda s: f"{s * 1e3:.1f}")

    gui_cpu = statistics.median((x["loop"] + x["workers"] + x["viewer"]) * x["s"]
                                for x in r["a"])
    pipe_cpu = statistics.median(x["cpu"] + x["other"] * x["s"] for x in r["b"])

    def share(blocks: list[dict], key: str) -> str:
        return f"{100 * statistics.median(x[key] for x in blocks):.1f} %"

    lines = [
        f"| {label}: blocks of {unit:g} rounds, {len(r['ratios'])} A/B pairs | value |",
        "|---|---|",
        f"| round time, A (GUI + 4 viewports streaming), median | {f(statistics.median(a))} "
        f"{u}/round |",
        f"| round time, B (server up, no client), median | {f(statistics.median(b))} "
        f"{u}/round |"]
    if us:
        lines.append(f"| **overhead, median of the per-pair A - B (IQR)** | "
                     f"**{dmed:+.2f} us/round** ({dq1:+.2f} to {dq3:+.2f}) |")
    lines += [
        f"| **overhead, median of the per-pair A/B - 1 (IQR)** | **{_pct(med - 1)}** "
        f"({_pct(q1 - 1)} to {_pct(q3 - 1)}) |",
        f"| per-pair A/B - 1, all | {', '.join(f'{100 * (x - 1):+.1f}' for x in r['ratios'])} |",
        f"| round-thread CPU per round, A/B - 1, median (IQR) | {_pct(cmed - 1)} "
        f"({_pct(cq1 - 1)} to {_pct(cq3 - 1)}) |",
        f"| round-thread CPU per round, A / B, median | "
        f"{f(statistics.median(x['cpu'] for x in r['a']))} / "
        f"{f(statistics.median(x['cpu'] for x in r['b']))} {u} |",
        f"| GUI event-loop thread, A / B (share of one core) | {share(r['a'], 'loop')} / "
        f"{share(r['b'], 'loop')} |",
        f"| GUI worker (render) threads, A / B | {share(r['a'], 'workers')} / "
        f"{share(r['b'], 'workers')} |",
        f"| viewer process (the browser's part), A | {share(r['a'], 'viewer')} |",
        f"| rest of the process (numba's, OpenCV's threads), A / B | "
        f"{share(r['a'], 'other')} / {share(r['b'], 'other')} |",
        f"| the GUI's CPU per round in A (loop + workers + viewer), median; against the "
        f"pipeline's own CPU per round (round thread + rest) | {f(gui_cpu)} {u} "
        f"({100 * gui_cpu / pipe_cpu:.1f} %) |",
        f"| frames per viewport per second, A, median | "
        f"{statistics.median(x['fps'] for x in r['a']):.1f} |",
        f"| render budget at the end ({100 * r['budget']['share']:g} % of a core): "
        f"rendering used, HTTP per frame, event loop; fps given | "
        f"{100 * r['budget']['used']:.1f} %, {r['budget']['http_ms']:.2f} ms, "
        f"{100 * r['budget']['loop_share']:.1f} %; "
        + ", ".join(f"{k} {v:g}" for k, v in sorted(r["budget"]["fps"].items())) + " |",
        f"| plain: no GUI server at all ({len(plain)} blocks before and after), median "
        f"(range) | {f(statistics.median(plain))} ({f(min(plain))}-{f(max(plain))}) "
        f"{u}/round |",
        f"| A against plain (the old separate-run figure) | "
        f"{_pct(statistics.median(a) / statistics.median(plain) - 1)} |",
        f"| spread of the B blocks (min-max) | {f(min(b))}-{f(max(b))} {u}/round |"]
    return lines


def main() -> None:
    if sys.argv[1:2] == ["--viewer"]:
        return _viewer_process(sys.argv[2:])
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="few blocks (a smoke run)")
    ap.add_argument("--write", action="store_true", help="write benchmarks/RESULTS-gui.md")
    ap.add_argument("--sample", type=Path, help="a 1028x768 bvs sim dataset to reuse")
    ap.add_argument("--rounds", type=int, help="figure 4.1 rounds per block (default 30)")
    ap.add_argument("--pairs", type=int, help="A/B pairs (default 10)")
    ap.add_argument("--nice", type=int, help="niceness of the GUI server's threads "
                    f"(default {gui.SERVER_NICE}, bvs.web.gui.SERVER_NICE)")
    ap.add_argument("--only", choices=["fig41", "chain"], help="run only this A/B part")
    args = ap.parse_args()
    if args.nice is not None:
        gui.SERVER_NICE = args.nice
    q = args.quick
    rounds = args.rounds or (6 if q else 30)
    pairs = args.pairs or (2 if q else 10)
    load0 = os.getloadavg()
    started = time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())
    cmd = "`.venv/bin/python benchmarks/gui.py" + "".join(
        f" {a}" for a in sys.argv[1:]) + "`"
    out: list[str] = ["# Live GUI overhead (issue 10)", "",
                      f"Machine: {platform.machine()}, {os.cpu_count()} CPUs (shared with "
                      f"other jobs), Python {platform.python_version()}, numpy "
                      f"{np.__version__}, OpenCV {cv2.__version__}. Date: {started}. "
                      f"Load average at the start: "
                      f"{', '.join(f'{x:.1f}' for x in load0)}.",
                      f"Command: {cmd}.", ""]

    def say(*lines: str) -> None:
        for line in lines:
            print(line, flush=True)
            out.append(line)

    with tempfile.TemporaryDirectory() as tmp:
        for name in ("Big", "Noop"):
            (Path(tmp) / f"{name}.py").write_text(MODULES)
        sample = args.sample
        if sample is None:
            from bvs.sim import generate

            sample = Path(tmp) / "sample"
            generate(sample, videos=["sidewalk"], frames=4, scale=1.0, seed=0, supersample=1,
                     progress=False)
        conf = ROOT / "examples" / "ground_detection.conf"
        if args.only in (None, "fig41"):
            fig41(args, conf, sample, tmp, rounds, pairs, say)
        if args.only in (None, "chain"):
            chain(tmp, q, say)
        if args.only is None:
            latencies(tmp, q, say)
    say("", f"Load average at the end: {', '.join(f'{x:.1f}' for x in os.getloadavg())}.",
        "", NOTES)
    if args.write:
        (ROOT / "benchmarks" / "RESULTS-gui.md").write_text("\n".join(out) + "\n")


def fig41(args: argparse.Namespace, conf: Path, sample: Path, tmp: str, rounds: int,
          pairs: int, say) -> None:
    """Parts 1 and 2: render costs of the figure 4.1 outputs, then the A/B blocks."""
    q = args.quick
    with bvs.BVS(config=str(conf), overrides=figure_4_1_overrides(sample.resolve(),
                                                                   Path(tmp)),
                 log=False) as s:
        values = fig41_values(s)
        costs = render_costs(values, 20 if q else 60)
        say("## 1. Render cost per frame (440x330, server's code path, median)", "",
            "| output | value | kind | JPEG: thread / process CPU | PNG: thread / process "
            "CPU | JPEG / PNG size | page asks |", "|---|---|---|---|---|---|---|")
        for c in costs:
            say(f"| {c['name']} | {c['what']} | {c['kind']} | {c['jpg'][0]:.2f} / "
                f"{c['jpg'][1]:.2f} ms | {c['png'][0]:.2f} / {c['png'][1]:.2f} ms | "
                f"{c['jpg_kib']:.0f} / {c['png_kib']:.0f} KiB | {c['page']} |")
        page = {c["name"]: c[c["page"]][0] / 1e3 for c in costs
                if c["name"] in {v.replace("/", ".") for v in FIG41_VIEWS}}
        per_s = sum(page.values()) * 10
        pngs = {c["name"]: c["png"][0] / 1e3 for c in costs if c["name"] in page}
        rates = allocate(pngs, RENDER_SHARE, 10.0)
        say("", f"Rendering the 4 viewports as the page asks for them, at 10 fps: "
            f"{100 * per_s:.1f} % of a core (budget {100 * RENDER_SHARE:g} %, which also "
            f"pays the HTTP handling); were they all PNG, rendering alone would get "
            + ", ".join(f"{k} {v:.1f} fps" for k, v in rates.items()) + ".", "")

        say("## 2. Figure 4.1 at 1028x768 (examples/ground_detection.conf)", "")
        s.step(3)
        r = compare(s, FIG41_VIEWS, rounds, pairs, 1 if q else 3)
        say(*overhead_lines(r, rounds, "figure 4.1", us=False))
        med = _q(r["ratios"])[0] - 1
        say("", f"Target <= 5 %: median {_pct(med)} -> "
            f"{'met' if med <= 0.05 else 'NOT met'} in this run.", "")


def chain(tmp: str, q: bool, say) -> None:
    """Part 3: the A/B blocks on the 10-module chain."""
    say("## 3. Chain of 10 no-op modules (the first sends 1028x768 map, image, grey, "
        "mask)", "")
    chain_rounds = 20000 if q else 150000    # ~2 s blocks: several frames each
    with _system(tmp, ["big(Big)"] + [f"n{i}(Noop)" for i in range(9)]) as s:
        s.step(200)
        r = compare(s, CHAIN_VIEWS, chain_rounds, 2 if q else 10, 1 if q else 2)
    say(*overhead_lines(r, chain_rounds, "chain", us=True))
    d = _q([(a["s"] - b["s"]) * 1e6 for a, b in zip(r["a"], r["b"])])[0]
    say("", f"Target <= 20 us/round: median {d:+.2f} us -> "
        f"{'met' if d <= 20 else 'NOT met'}.", "")


def latencies(tmp: str, q: bool, say) -> None:
    """Part 4: send() -> frame latencies."""
    say("## 4. Viewport latency (1028x768 float32 map -> 440x330 frame, 20 values/s)",
        "")
    enc, client, n = latency(tmp, 2 if q else 5)
    say(f"- send() -> encoded frame: median {enc:.1f} ms; send() -> HTTP client: median "
        f"{client:.1f} ms ({n} frames)")
    page_ms = browser_latency(tmp, 3 if q else 8)
    if page_ms is None:
        say("- send() -> shown in the page: no Chromium/playwright, not measured")
    else:
        say(f"- send() -> shown in headless Chromium (image loaded): median "
            f"{page_ms[0]:.1f} ms ({page_ms[1]} frames)")


NOTES = """Method. One process, one system, one GUI server for the A/B part: the blocks A (the
viewer process streams 4 viewports as the page does and reads the live stream) and B
(viewers paused, the GUI's taps given back, the server idle) alternate in pairs whose
order alternates (AB, BA, ...), so that drift of a shared machine hits both; each pair's
ratio compares neighbours in time, and the median and interquartile range of those
ratios are what is reported (the "plain" blocks, without any server, are the old way of
comparing separate runs). The rounds run in this thread (``BVS.step``), so "round-thread
CPU" is every module's own CPU (numba's ELAS workers are in "rest"). Thread CPU from
``pthread_getcpuclockid``; the viewer's from its own ``process_time``. The server's
threads run at niceness 10 (``--nice``) and rendering keeps to the render budget
(docs/gui.md).

Reading it. The wall-time ratio is the target's figure, and only a quiet machine settles
it: where other jobs share the 2 cores, whole blocks swing by tens of percent either way
(see the B spread and the per-pair list), and the IQR shows it. Figures that do not
depend on the load: the round thread's CPU per round (A against B: the GUI adds no work
to the rounds), and the GUI's own CPU per round (its server threads and the viewer
process): on a machine whose cores the pipeline alone saturated, the rounds would slow
by about that share; with a core to spare it fits beside them."""

if __name__ == "__main__":
    main()
