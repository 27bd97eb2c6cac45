"""Milliseconds per frame of the guidance core (bvs.guide.advise), one core, 1028x768.

Target (issue 12): <= 5 ms per 1028x768 frame. Scenes: analytic ray-cast walks
(bvs.testing.guide_scenes) with disparity noise (sigma 0.2 px) and, in a second run,
10 % invalid pixels (ELAS-like holes). The pixels are sampled on a grid about 256 columns
wide (stride 4 at 1028x768), see bvs.guide.advice.SAMPLE_COLUMNS. Each figure is the
median and the best of ``--repeats`` timed calls after one warm-up (numba compiles once,
cached), and the median CPU time of the calling thread: on a shared machine the wall time
includes waiting for a core, the CPU time does not (the figure to hold against 5 ms).

    OMP_NUM_THREADS=1 NUMBA_NUM_THREADS=1 .venv/bin/python benchmarks/guide.py
"""

from __future__ import annotations

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import argparse  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

from bvs.guide import advise  # noqa: E402
from bvs.testing import guide_scenes as gs  # noqa: E402

SCENES = {
    "flat": lambda **kw: gs.flat(**kw),
    "wall 3 m": lambda **kw: gs.wall(3.0, **kw),
    "left box": lambda **kw: gs.left_obstacle(2.5, **kw),
    "turning path": lambda **kw: gs.turning_path(1.0, **kw),
}


def frames(shape, focal, holes):
    rng = np.random.default_rng(0)
    for name, make in SCENES.items():
        r = gs.render_scene(make(shape=shape, focal=focal, pitch_deg=22.0, roll_deg=3.0))
        d = r.disparity + rng.normal(0, 0.2, r.disparity.shape).astype(np.float32)
        d[r.disparity <= 0] = -10.0
        if holes:
            d[rng.random(d.shape) < 0.1] = -10.0
        yield name, d.astype(np.float32), r.accessible.astype(np.uint8) * 255, r.camera


def time_ms(fn, repeats):
    """Median wall time, median CPU time of this thread, best wall time (ms)."""
    fn()
    wall, cpu = [], []
    for _ in range(repeats):
        c0, t0 = time.thread_time(), time.perf_counter()
        fn()
        wall.append((time.perf_counter() - t0) * 1e3)
        cpu.append((time.thread_time() - c0) * 1e3)
    return float(np.median(wall)), float(np.median(cpu)), float(np.min(wall))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=100)
    args = ap.parse_args(argv)
    print(f"python {sys.version.split()[0]}, numpy {np.__version__}, {os.cpu_count()} CPUs "
          f"(single-threaded), load {os.getloadavg()[0]:.1f}")
    print(f"{'size':>9} {'scene':>13} {'holes':>6} {'wall median':>12} {'CPU median':>11} "
          f"{'wall best':>10}  (ms)")
    worst = 0.0
    for (w, h, f) in ((1028, 768, 800.0), (514, 384, 400.0)):
        for holes in (False, True):
            for name, d, m, cam in frames((h, w), f, holes):
                prev = advise(d, m, cam)
                med, cpu, best = time_ms(lambda d=d, m=m, cam=cam, prev=prev:
                                         advise(d, m, cam, previous=prev), args.repeats)
                if w == 1028:
                    worst = max(worst, cpu)
                print(f"{w}x{h:<4} {name:>13} {'10 %' if holes else '-':>6} {med:12.2f} "
                      f"{cpu:11.2f} {best:10.2f}")
    print(f"worst median CPU time at 1028x768: {worst:.2f} ms per frame (target <= 5 ms)")


if __name__ == "__main__":
    main()
