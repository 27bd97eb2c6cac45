"""Rendering speed of ``bvs sim``: stereo frames per second at 514x384 and 1028x768.

Run: ``.venv/bin/python benchmarks/sim.py [--frames N] [--videos a,b]``.

A stereo frame is what :func:`bvs.sim.render_frame` does: both views, ground-truth
disparity of both, the label and the camera response; "+write" adds the PNG files that
:func:`bvs.sim.generate` writes (left, right, uint16 disparity, label every 5th frame).
Rows run with the default anti-aliasing (``supersample=2``: 2x2 rays per pixel) unless
they say otherwise; "supersample 1" (one ray per pixel) and "supersample 3" measure its
cost side by side.
The JIT-compiling first frame is excluded. Every frame is timed on its own and the median
is reported (robust to other processes on a shared machine), with the 90th percentile.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

import numba
import numpy as np

from bvs.sim import render_frame
from bvs.sim.frame import SUPERSAMPLE
from bvs.sim.writer import _write_all, disparity_png


def per_frame_times(videos, frames, scale, raw=False, write=False, supersample=SUPERSAMPLE):
    render_frame(videos[0], 0, scale=scale, raw=raw, supersample=supersample)  # warm up
    times = []
    with tempfile.TemporaryDirectory() as d:
        for v in videos:
            for k in range(30, 30 + frames):
                t = time.perf_counter()
                f = render_frame(v, k, scale=scale, raw=raw, supersample=supersample)
                if write:
                    p = Path(d)
                    files = [(p / "l.png", f.left), (p / "r.png", f.right),
                             (p / "d.png", disparity_png(f.disparity))]
                    if k % 5 == 0:
                        files.append((p / "s.png", f.label))
                    _write_all(files)
                times.append(time.perf_counter() - t)
    return np.array(times)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--frames", type=int, default=20)
    ap.add_argument("--videos", default="sidewalk,street,corridor,alley")
    a = ap.parse_args()
    videos = a.videos.split(",")
    print(f"numba threads {numba.get_num_threads()}, load average {os.getloadavg()[0]:.2f}; "
          f"videos {videos}, {a.frames} frames each")
    print("| size | mode | median s/frame | frames/s (median) | p90 s/frame |")
    print("|---|---|---|---|---|")
    med = {}
    for scale, label in ((0.5, "514x384"), (1.0, "1028x768")):
        for mode, kw in (("render", {}), ("render, supersample 1", {"supersample": 1}),
                         ("render, supersample 3", {"supersample": 3}),
                         ("render+write", {"write": True}), ("raw render", {"raw": True})):
            n = a.frames if mode in ("render", "render+write") else max(a.frames // 2, 1)
            t = per_frame_times(videos, n, scale, **kw)
            m = float(np.median(t))
            med[(label, mode)] = m
            print(f"| {label} | {mode} | {m:.3f} | {1 / m:.1f} | {np.percentile(t, 90):.3f} |")
    for label in ("514x384", "1028x768"):
        one = med[(label, "render, supersample 1")]
        print(f"{label}: supersample 2 / 1 render time {med[(label, 'render')] / one:.2f}, "
              f"3 / 1 {med[(label, 'render, supersample 3')] / one:.2f}")
    print(f"ratio 1028x768 / 514x384 render time: "
          f"{med[('1028x768', 'render')] / med[('514x384', 'render')]:.2f} (pixels: 4.0)")
    print(f"load average after: {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
