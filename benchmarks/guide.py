"""Milliseconds per frame of the guidance core (bvs.guide.advise), one core, 1028x768.

Target (issue 12): <= 5 ms per 1028x768 frame. Scenes: analytic ray-cast walks
(bvs.testing.guide_scenes) with disparity noise (sigma 0.2 px) and, in a second run,
10 % invalid pixels (ELAS-like holes). The pixels are sampled on a grid about 256 columns
wide (stride 4 at 1028x768), see bvs.guide.advice.SAMPLE_COLUMNS. Each figure is the
median and the best of ``--repeats`` timed calls after one warm-up (numba compiles once,
cached), and the median CPU time of the calling thread: on a shared machine the wall time
includes waiting for a core, the CPU time does not (the figure to hold against 5 ms).

    OMP_NUM_THREADS=1 NUMBA_NUM_THREADS=1 .venv/bin/python benchmarks/guide.py

With ``--sim DIR`` it instead compares, on the videos of a ``bvs sim`` dataset, the
smoothed advice from four (disparity, mask) pairs: ground-truth disparity with the thesis
detector's section of it (the reference), ELAS (thesis preset) with the detector's section
of the ELAS map (the real chain), and the two crossings; it prints the blocked frames and
the median free-distance and heading differences to the reference. This is an informal
look, not ``bvs eval --guidance``.
"""

from __future__ import annotations

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import argparse  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402

import cv2  # noqa: E402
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


def sim_study(root, videos):
    from bvs import elas, ground
    from bvs.dataset import Dataset, layout
    from bvs.guide import Camera

    ds = Dataset(root)
    cam = Camera.from_calibration(f"{root}/calib.yml")
    for video in videos or ds.videos:
        frames = []
        f = 0
        while layout.left_path(ds.root, video, f).is_file():
            left, right = (cv2.imread(str(p), cv2.IMREAD_GRAYSCALE) for p in (
                layout.left_path(ds.root, video, f), layout.right_path(ds.root, video, f)))
            d = elas.match(left, right, "thesis")[0]
            gt = ds.gt_disparity(video, f)
            frames.append((d, ground.accessible_section(d), gt, ground.accessible_section(gt)))
            f += 1
        pairs = {"gt + detector(gt) [ref]": (2, 3), "elas + detector(elas)": (0, 1),
                 "elas + detector(gt)": (0, 3), "gt + detector(elas)": (2, 1)}
        runs = {}
        for name, (i, j) in pairs.items():
            prev, free, head, blocked = None, [], [], 0
            for fr in frames:
                prev = advise(fr[i], fr[j], cam, previous=prev)
                free.append(prev.free_distance_m)
                head.append(prev.heading_deg)
                blocked += prev.blocked
            runs[name] = (np.array(free), np.array(head), blocked)
        ref_free, ref_head, _ = runs["gt + detector(gt) [ref]"]
        acc = [np.mean([fr[k].mean() for fr in frames]) for k in (1, 3)]
        print(f"{video}: {len(frames)} frames; accessible fraction elas {acc[0]:.2f}, "
              f"gt {acc[1]:.2f}")
        for name, (free, head, blocked) in runs.items():
            rel = np.median(np.abs(free - ref_free) / np.maximum(ref_free, 0.1))
            dh = np.median(np.abs(head - ref_head))
            print(f"  {name:24s} blocked {blocked:3d}  median free {np.median(free):5.2f} m  "
                  f"free rel. diff {rel:4.2f}  heading diff {dh:4.1f}")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=100)
    ap.add_argument("--sim", metavar="DIR", help="compare advice sources on a bvs sim dataset")
    ap.add_argument("--videos", default="", help="with --sim: comma-separated videos")
    args = ap.parse_args(argv)
    if args.sim:
        sim_study(args.sim, [v for v in args.videos.split(",") if v])
        return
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
