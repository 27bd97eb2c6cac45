"""Rendering speed of ``bvs sim``: stereo frames per second at 514x384 and 1028x768.

Run: ``.venv/bin/python benchmarks/sim.py [--frames N] [--videos a,b]``. A stereo frame
is both views, ground-truth disparity of both, the label and the camera response
(``render_frame``); "with writing" adds the PNG files of :func:`bvs.sim.generate`.
The first (JIT-compiling) frame is excluded from the timings.
"""

from __future__ import annotations

import argparse
import tempfile
import time

import numba

from bvs.sim import generate, render_frame


def bench_render(videos, frames, scale, raw=False):
    render_frame(videos[0], 0, scale=scale, raw=raw)  # warm up (JIT, rays)
    t = time.perf_counter()
    n = 0
    for v in videos:
        for k in range(frames):
            render_frame(v, 30 + k, scale=scale, raw=raw)
            n += 1
    return n / (time.perf_counter() - t)


def bench_generate(videos, frames, scale):
    with tempfile.TemporaryDirectory() as d:
        generate(d, videos=videos[:1], frames=1, scale=scale, progress=False)
        t = time.perf_counter()
        generate(d, videos=videos, frames=frames, scale=scale, progress=False)
        return len(videos) * frames / (time.perf_counter() - t)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--frames", type=int, default=20)
    ap.add_argument("--videos", default="sidewalk,street,corridor")
    a = ap.parse_args()
    videos = a.videos.split(",")
    print(f"numba threads: {numba.get_num_threads()}; videos {videos}, {a.frames} frames each")
    rows = []
    for scale, label in ((0.5, "514x384"), (1.0, "1028x768")):
        r = bench_render(videos, a.frames, scale)
        g = bench_generate(videos, a.frames, scale)
        raw = bench_render(videos, max(a.frames // 2, 1), scale, raw=True)
        rows.append((label, r, g, raw))
    print("| size | render fps | render+write fps | raw fps | s/frame |")
    print("|---|---|---|---|---|")
    for label, r, g, raw in rows:
        print(f"| {label} | {r:.1f} | {g:.1f} | {raw:.1f} | {1 / g:.3f} |")
    print(f"ratio 514x384 / 1028x768 (render): {rows[0][1] / rows[1][1]:.2f}")


if __name__ == "__main__":
    main()
