"""Frames per second of the ground-detection core (bvs.ground.detect + pixel mask),
single core, at the thesis resolution 1028x768 and at half resolution 514x384; and the
same for the registry's ``refined`` detector side by side with ``thesis`` (score + mask at
the default threshold, ``Detector.mask``).

Disparity maps: an analytic ground plane with boxes (all valid), and the same with 10 %
invalid pixels (ELAS-like holes), which takes the masked path. Also times the eval's
per-frame work (critical threshold + exact threshold sweep at block level).

    OMP_NUM_THREADS=1 .venv/bin/python benchmarks/ground.py
"""

from __future__ import annotations

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import cv2  # noqa: E402
import numpy as np  # noqa: E402

cv2.setNumThreads(1)   # refined uses cv2.resize: one core, as numpy

ROOT = Path(__file__).resolve().parents[1]

from bvs import ground  # noqa: E402
from bvs.eval.frame import frame_curve  # noqa: E402
from bvs.eval.metrics import frame_metrics  # noqa: E402
from bvs.ground import registry  # noqa: E402
from bvs.testing.scenes import add_box, ground_plane  # noqa: E402


def timeit(fn, min_time=0.5, repeats=5):
    """Calls per second: the best of ``repeats`` runs (the machine is shared)."""
    fn()
    best = 0.0
    for _ in range(repeats):
        n, t0 = 0, time.perf_counter()
        while True:
            fn()
            n += 1
            dt = time.perf_counter() - t0
            if dt >= min_time:
                break
        best = max(best, n / dt)
    return best


def scene(h, w, holes):
    d = ground_plane((h, w), focal=0.8 * w, pitch=0.4, roll=0.05)
    d = add_box(d, w // 3, w // 2, h // 3, int(h * 0.7))
    d = d + np.random.default_rng(0).normal(0, 0.2, d.shape).astype(np.float32)
    if holes:
        d[np.random.default_rng(1).random(d.shape) < 0.1] = -10.0
    return d.astype(np.float32)


def main():
    print(f"python {sys.version.split()[0]}, numpy {np.__version__}, {os.cpu_count()} CPUs "
          "(single-threaded)")
    print(f"{'map':>9} {'data':>12} {'detect+mask fps':>16} {'vs 500 fps':>11} "
          f"{'ms/frame':>9} {'eval frame fps':>15}")
    for h, w in ((768, 1028), (384, 514)):
        label = np.zeros((h, w), bool)
        label[h // 2:] = True
        for holes in (False, True):
            d = scene(h, w, holes)
            fps = timeit(lambda d=d: ground.detect(d, 32).mask)

            def ev(d=d, label=label):
                r = ground.detect(d, 32)
                c, _, _ = frame_curve(r.critical, label, 32)
                frame_metrics(c)

            efps = timeit(ev)
            kind = "10% invalid" if holes else "all valid"
            print(f"{w}x{h:<4} {kind:>12} {fps:>16.0f} {fps / 500:>10.2f}x {1000 / fps:>9.2f} "
                  f"{efps:>15.0f}")
    print()
    print("registry detectors, Detector.mask (score + mask at the default threshold)")
    print(f"{'map':>9} {'data':>12} {'thesis fps':>11} {'refined fps':>12} {'vs 100 fps':>11} "
          f"{'refined ms':>11}")
    thesis, refined = registry.get("thesis"), registry.get("refined")
    for h, w in ((768, 1028), (384, 514)):
        for holes in (False, True):
            d = scene(h, w, holes)
            # interleaved, best of 5 each: the machine is shared
            t_fps = timeit(lambda d=d: thesis.mask(d))
            r_fps = timeit(lambda d=d: refined.mask(d))
            kind = "10% invalid" if holes else "all valid"
            print(f"{w}x{h:<4} {kind:>12} {t_fps:>11.0f} {r_fps:>12.0f} {r_fps / 100:>10.2f}x "
                  f"{1000 / r_fps:>11.2f}")


if __name__ == "__main__":
    main()
