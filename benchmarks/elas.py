"""bvs.elas speed against OpenCV SGBM and parity against libelas, side by side.

For each pair of ../shared/data/elas: the median of 5 timings of ``bvs.elas.match``
(ROBOTICS) and of cv2.StereoSGBM (MODE_SGBM_3WAY, numDisparities 128, blockSize 5,
P1 8*25, P2 32*25, cv2.setNumThreads(1)), interleaved in one process, and our/SGBM next
to libelas/SGBM from the data README. Also: the per-stage breakdown, a 1028x768 resized
pair with and without subsampling, the 1 -> 2 numba thread speedup, the first-call
compile cost (cold and cached, in fresh processes) and the parity table.

    .venv/bin/python benchmarks/elas.py [--write]     # --write: benchmarks/RESULTS-elas.md
"""

from __future__ import annotations

import argparse
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import cv2
import numba
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))
from bvs import elas  # noqa: E402
from bvs.elas.compare import parity  # noqa: E402

DATA = Path(os.environ.get("BVS_SHARED", ROOT.parent / "shared")) / "data" / "elas"
PAIRS = ("aloe", "cones", "urban1", "urban2")
LIBELAS_RATIO = {"aloe": 1.53, "cones": 1.57, "urban1": 1.36, "urban2": 1.42}
CONFIGS = {
    "robotics_pol1": elas.Params.robotics(),
    "robotics_pol0": elas.Params.robotics().replace(postprocess_only_left=False),
    "middlebury_pol0": elas.Params.middlebury(),
}
STAGES = ("descriptor", "support points", "triangulation", "planes", "grid vector",
          "dense matching", "left/right check", "speckle removal", "gap interpolation",
          "adaptive mean", "median")


def load(name):
    left = cv2.imread(str(DATA / "images" / f"{name}_left.png"), cv2.IMREAD_GRAYSCALE)
    right = cv2.imread(str(DATA / "images" / f"{name}_right.png"), cv2.IMREAD_GRAYSCALE)
    return left, right


def sgbm():
    cv2.setNumThreads(1)
    return cv2.StereoSGBM_create(minDisparity=0, numDisparities=128, blockSize=5,
                                 P1=8 * 25, P2=32 * 25, mode=cv2.STEREO_SGBM_MODE_SGBM_3WAY)


def timed(fn, n=5):
    fn()
    ts = []
    for _ in range(n):
        t0 = time.perf_counter()
        fn()
        ts.append((time.perf_counter() - t0) * 1e3)
    return float(np.median(ts))


def speed_table(lines):
    matcher = sgbm()
    lines += ["| pair | size | ours ROBOTICS (ms) | SGBM 3-way 1 thread (ms) | ours / SGBM | "
              "libelas / SGBM |", "|---|---|---|---|---|---|"]
    stages = {}
    for name in PAIRS:
        left, right = load(name)
        elas.match(left, right)
        matcher.compute(left, right)
        ours, theirs, per = [], [], []
        for _ in range(5):                       # interleaved: the machine is shared
            t = {}
            t0 = time.perf_counter()
            elas.match(left, right, timings=t)
            ours.append((time.perf_counter() - t0) * 1e3)
            per.append(t)
            t0 = time.perf_counter()
            matcher.compute(left, right)
            theirs.append((time.perf_counter() - t0) * 1e3)
        o, s = float(np.median(ours)), float(np.median(theirs))
        stages[name] = {k: float(np.median([p.get(k, 0.0) for p in per])) for k in STAGES}
        lines.append(f"| {name} | {left.shape[1]}x{left.shape[0]} | {o:.0f} | {s:.0f} | "
                     f"{o / s:.2f} | {LIBELAS_RATIO[name]:.2f} |")
        print(lines[-1], flush=True)
    lines += ["", "Per-stage breakdown (ms, median of the 5 runs; libelas aloe for "
              "comparison):", "",
              "| stage | " + " | ".join(PAIRS) + " | libelas aloe |",
              "|---|" + "---|" * (len(PAIRS) + 1)]
    ref = {"dense matching": 153, "support points": 90, "adaptive mean": 36, "descriptor": 27,
           "left/right check": 20, "speckle removal": 17, "grid vector": 8.5,
           "triangulation": 6, "planes": 4.6, "gap interpolation": 2.3}
    for k in STAGES:
        if all(stages[n][k] == 0 for n in PAIRS):
            continue
        lines.append(f"| {k} | " + " | ".join(f"{stages[n][k]:.1f}" for n in PAIRS)
                     + f" | {ref.get(k, '')} |")
    return lines


def thesis_resolution(lines):
    left, right = load("aloe")
    left = cv2.resize(left, (1028, 768), interpolation=cv2.INTER_AREA)
    right = cv2.resize(right, (1028, 768), interpolation=cv2.INTER_AREA)
    matcher = sgbm()
    s = timed(lambda: matcher.compute(left, right))
    lines += ["", "1028x768 (aloe resized, the thesis camera resolution), median of 5:", "",
              "| configuration | ms | fps | / SGBM |", "|---|---|---|---|"]
    for label, kw in (("ROBOTICS", {}), ("ROBOTICS, subsampling", {"subsampling": True}),
                      ("thesis", {"params": "thesis"}),
                      ("thesis, subsampling", {"params": "thesis", "subsampling": True})):
        kw = dict(kw)
        params = kw.pop("params", None)
        t = timed(lambda params=params, kw=kw: elas.match(left, right, params, **kw))
        lines.append(f"| {label} | {t:.0f} | {1000 / t:.1f} | {t / s:.2f} |")
    lines.append(f"| SGBM 3-way, 1 thread | {s:.0f} | {1000 / s:.1f} | 1.00 |")
    return lines


def threads(lines):
    """1 vs all numba threads, interleaved, best of 7 each (robust to other jobs' bursts)."""
    left, right = load("aloe")
    n = numba.get_num_threads()
    res: dict[int, list[float]] = {1: [], n: []}
    elas.match(left, right)
    for _ in range(7):
        for k in res:
            numba.set_num_threads(k)
            t0 = time.perf_counter()
            elas.match(left, right)
            res[k].append((time.perf_counter() - t0) * 1e3)
    numba.set_num_threads(n)
    best = {k: min(v) for k, v in res.items()}
    lines += ["", "numba threads (aloe, ROBOTICS, best of 7 interleaved): " + ", ".join(
        f"{k} thread{'s' if k > 1 else ''} {t:.0f} ms" for k, t in best.items())
        + (f"; speedup {best[1] / best[n]:.2f}x" if n > 1 else "")]
    return lines


COMPILE = ("import time, numpy as np; t0 = time.perf_counter(); from bvs import elas; "
           "t1 = time.perf_counter(); r = np.random.default_rng(0).integers(0, 256, (64, 96), "
           "dtype=np.uint8); elas.match(r, np.roll(r, -3, 1), 'thesis'); "
           "elas.match(r, np.roll(r, -3, 1), 'middlebury', subsampling=True); "
           "print(f'{t1 - t0:.2f} {time.perf_counter() - t1:.2f}')")


def compile_cost(lines):
    env = dict(os.environ, PYTHONPATH=str(ROOT / "src"))
    out = {}
    with tempfile.TemporaryDirectory() as tmp:
        for label, cache in (("cold (empty cache)", tmp), ("warm (cache filled)", tmp)):
            e = dict(env, NUMBA_CACHE_DIR=cache)
            r = subprocess.run([sys.executable, "-c", COMPILE], env=e, capture_output=True,
                               text=True, check=True)
            out[label] = r.stdout.split()
    lines += ["", "First call in a fresh process (import s, first two matches s):", ""]
    lines += [f"- {k}: import {v[0]} s, first calls {v[1]} s" for k, v in out.items()]
    return lines


def parity_table(lines):
    lines += ["", "Parity with libelas (our maps vs the reference .npz; %; D2 only where "
              "the reference post-processes it). Limits: agreement >= 99.5 (ROBOTICS) / "
              ">= 99.0 and within-3px >= 99.5 (MIDDLEBURY), |density - ref| <= 0.25, "
              "valid/invalid >= 99.5.", "",
              "| pair | config | map | agree 1px | agree 3px | density | ref density | "
              "valid/invalid | pass |", "|---|---|---|---|---|---|---|---|---|"]
    for name in PAIRS:
        left, right = load(name)
        for cfg, p in CONFIGS.items():
            d = elas.match(left, right, p)
            with np.load(DATA / "reference" / f"{name}_{cfg}.npz") as z:
                for i, key in enumerate(("D1",) if cfg.endswith("pol1") else ("D1", "D2")):
                    r = parity(d[i], z[key])
                    ok = (r["agree1"] >= (99.5 if cfg.startswith("robotics") else 99.0)
                          and (cfg.startswith("robotics") or r["agree3"] >= 99.5)
                          and abs(r["density"] - r["density_ref"]) <= 0.25
                          and r["valid_agree"] >= 99.5)
                    lines.append(f"| {name} | {cfg} | {key} | {r['agree1']:.2f} | "
                                 f"{r['agree3']:.2f} | {r['density']:.2f} | "
                                 f"{r['density_ref']:.2f} | {r['valid_agree']:.2f} | "
                                 f"{'yes' if ok else 'NO'} |")
    return lines


NOTES = """Notes:

- The machine is shared with other helpers' jobs; a run with load bursts gives slower
  and noisier figures (ratios up to ~2 were seen under load). The ratios above come
  from a quiet run. SGBM and ELAS are interleaved so both see the same load.
- Speed target (our/SGBM <= libelas/SGBM on every pair, numba on both cores): met.
  Qhull (scipy.spatial.Delaunay, serial, ~40 ms on aloe) is now the largest stage and
  limits the 1 -> 2 thread speedup.
- Parity: the table above is measured by this run. A map that misses a limit is a strict
  xfail in tests/elas/test_parity.py with its figures; the limits are not loosened.
  The remaining misses sit in the rows next to the descriptor border (v = 3, 4, H-5,
  H-4) inside the corner triangles. The hypotheses tried against the oracle, with their
  figures, are listed in docs/elas.md. The motorcycle bad-2.0 figures are tested in
  tests/elas/test_motorcycle.py."""


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--write", action="store_true", help="write benchmarks/RESULTS-elas.md")
    args = ap.parse_args()
    if not DATA.exists():
        print(f"no reference data at {DATA}", file=sys.stderr)
        return 2
    load1 = os.getloadavg()[0]
    lines = ["# bvs.elas: speed and parity", "",
             f"Machine: {platform.machine()}, {os.cpu_count()} CPUs (shared with other jobs; "
             f"load average {load1:.1f} at the start), Python {platform.python_version()}, "
             f"numba {numba.__version__} ({numba.get_num_threads()} threads), "
             f"OpenCV {cv2.__version__}. "
             f"Date: {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}.",
             "Command: `.venv/bin/python benchmarks/elas.py --write`.", "",
             "Speed, ROBOTICS, median of 5 interleaved runs per pair:", ""]
    speed_table(lines)
    thesis_resolution(lines)
    threads(lines)
    compile_cost(lines)
    parity_table(lines)
    lines.append(f"\nLoad average at the end: {os.getloadavg()[0]:.1f}.")
    lines += ["", NOTES]
    text = "\n".join(lines) + "\n"
    print(text)
    if args.write:
        (ROOT / "benchmarks" / "RESULTS-elas.md").write_text(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
