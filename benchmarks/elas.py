"""bvs.elas speed against OpenCV SGBM and parity against libelas, side by side.

Every timing is a ratio to OpenCV SGBM (MODE_SGBM_3WAY, numDisparities 128, blockSize 5,
P1 8*25, P2 32*25, cv2.setNumThreads(1)) measured in the same process, interleaved round
by round with our runs, so that both see the same load (the machine may be shared).

- speed: every pair of both oracle sets of 1028x768 or more (set 1: aloe, cones, urban1,
  urban2; set 2: the 12 sim pairs), ROBOTICS, ours on 1 and on 2 numba threads, next to
  libelas/SGBM from the data READMEs;
- the per-stage breakdown on one thread;
- a busy second core (a busy-loop subprocess), ours on 1 and 2 threads, and numba's
  OpenMP layer against TBB (fresh processes), alone and with the busy core;
- a 1028x768 pair (aloe resized) with and without subsampling, ROBOTICS and thesis;
- the first-call compile cost (cold and cached, in fresh processes);
- the parity table over both sets.

    .venv/bin/python benchmarks/elas.py [--write] [--quick]
    # --write: benchmarks/RESULTS-elas.md; --quick: 2 rounds, set-1 pairs only for speed
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from contextlib import contextmanager, nullcontext
from pathlib import Path

import cv2
import numba
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))
from bvs import elas  # noqa: E402
from bvs.elas.compare import parity  # noqa: E402

DATA = Path(os.environ.get("BVS_SHARED", ROOT.parent / "shared")) / "data" / "elas"
SET1 = ("aloe", "cones", "urban1", "urban2")
SIM = tuple(f"sim_{v}_{f}" for v in ("sidewalk", "street", "corridor", "alley", "ramp",
                                     "flower_box") for f in (30, 39))
SET2 = ("aloe_half", "cones_half") + SIM
#: libelas ROBOTICS / SGBM from the data READMEs (set 1: README; set 2: set2/timings.md)
LIBELAS_RATIO = {"aloe": 1.53, "cones": 1.57, "urban1": 1.36, "urban2": 1.42,
                 "sim_sidewalk_30": 1.54, "sim_sidewalk_39": 1.50, "sim_street_30": 1.41,
                 "sim_street_39": 1.45, "sim_corridor_30": 1.27, "sim_corridor_39": 1.19,
                 "sim_alley_30": 1.45, "sim_alley_39": 1.41, "sim_ramp_30": 1.45,
                 "sim_ramp_39": 1.47, "sim_flower_box_30": 1.56, "sim_flower_box_39": 1.55}
CONFIGS = {
    "robotics_pol1": elas.Params.robotics(),
    "robotics_pol0": elas.Params.robotics().replace(postprocess_only_left=False),
    "middlebury_pol0": elas.Params.middlebury(),
    "thesis_pol0": elas.Params.thesis(),
}
SET_CONFIGS = {"set1": ("robotics_pol1", "robotics_pol0", "middlebury_pol0"),
               "set2": ("robotics_pol0", "middlebury_pol0", "thesis_pol0")}
STAGES = ("descriptor", "support points", "triangulation", "planes", "grid vector", "rasterisation",
          "dense matching", "left/right check", "speckle removal", "gap interpolation",
          "adaptive mean", "median")


def root_of(name):
    return DATA if name in SET1 else DATA / "set2"


def load(name):
    r = root_of(name)
    left = cv2.imread(str(r / "images" / f"{name}_left.png"), cv2.IMREAD_GRAYSCALE)
    right = cv2.imread(str(r / "images" / f"{name}_right.png"), cv2.IMREAD_GRAYSCALE)
    return left, right


def sgbm():
    cv2.setNumThreads(1)
    return cv2.StereoSGBM_create(minDisparity=0, numDisparities=128, blockSize=5,
                                 P1=8 * 25, P2=32 * 25, mode=cv2.STEREO_SGBM_MODE_SGBM_3WAY)


def ms(fn):
    t0 = time.perf_counter()
    fn()
    return (time.perf_counter() - t0) * 1e3


def cpu_ms(fn):
    """Wall and process CPU milliseconds of ``fn()`` (CPU time is robust to other jobs)."""
    t0, c0 = time.perf_counter(), time.process_time()
    fn()
    return (time.perf_counter() - t0) * 1e3, (time.process_time() - c0) * 1e3


@contextmanager
def busy_core():
    """A busy-loop subprocess keeping one core busy for the block."""
    p = subprocess.Popen([sys.executable, "-c", "while True: pass"])
    try:
        time.sleep(0.3)
        yield
    finally:
        p.kill()
        p.wait()


def interleaved(left, right, rounds, matcher, stages=None):
    """Median ms of ours (1 thread), ours (2 threads) and SGBM, round by round, and the
    medians of the per-round ratios ``r1``, ``r2`` (wall) and ``rc`` (CPU, 1 thread)."""
    res = {"1": [], "2": [], "sgbm": [], "cpu1": [], "cpusgbm": [], "r1": [], "r2": [],
           "rc": []}
    per = []
    elas.match(left, right, threads=1)
    elas.match(left, right, threads=2)
    matcher.compute(left, right)
    for _ in range(rounds):
        t = {}
        wall, cpu = cpu_ms(lambda t=t: elas.match(left, right, threads=1, timings=t))
        res["1"].append(wall)
        res["cpu1"].append(cpu)
        per.append(t)
        res["2"].append(ms(lambda: elas.match(left, right, threads=2)))
        wall, cpu = cpu_ms(lambda: matcher.compute(left, right))
        res["sgbm"].append(wall)
        res["cpusgbm"].append(cpu)
        # ratios within a round: a slow spell of the shared machine (tens of ms, any
        # stage, either matcher) then cancels instead of shifting one median
        res["r1"].append(res["1"][-1] / wall)
        res["r2"].append(res["2"][-1] / wall)
        res["rc"].append(res["cpu1"][-1] / cpu)
    med = {k: float(np.median(v)) for k, v in res.items()}
    if stages is not None:
        stages.update({k: float(np.median([p.get(k, 0.0) for p in per])) for k in STAGES})
    return med


def speed_table(lines, pairs, rounds):
    matcher = sgbm()
    lines += ["| pair | size | ours 1 thread (ms) | ours 2 threads (ms) | SGBM 3-way 1 thread "
              "(ms) | ours 1 thr / SGBM | same, CPU time | ours 2 thr / SGBM | libelas / SGBM |",
              "|---|---|---|---|---|---|---|---|---|"]
    stages = {}
    r1, r2, rc = [], [], []
    for name in pairs:
        left, right = load(name)
        st = {} if name in SET1 else None
        m = interleaved(left, right, rounds, matcher, st)
        if st is not None:
            stages[name] = st
        r1.append(m["r1"])
        r2.append(m["r2"])
        rc.append(m["rc"])
        lines.append(f"| {name} | {left.shape[1]}x{left.shape[0]} | {m['1']:.0f} | "
                     f"{m['2']:.0f} | {m['sgbm']:.0f} | {r1[-1]:.2f} | {rc[-1]:.2f} | "
                     f"{r2[-1]:.2f} | {LIBELAS_RATIO[name]:.2f} |")
        print(lines[-1], flush=True)
    lines += ["", f"Ratio ranges: 1 thread {min(r1):.2f}-{max(r1):.2f} (median "
              f"{np.median(r1):.2f}; CPU time {min(rc):.2f}-{max(rc):.2f}, median "
              f"{np.median(rc):.2f}), 2 threads {min(r2):.2f}-{max(r2):.2f} (median "
              f"{np.median(r2):.2f}); goals 0.80 and 0.55.", ""]
    names = [n for n in SET1 if n in stages]
    lines += ["Per-stage breakdown, 1 thread (ms, median of the rounds; libelas aloe from "
              "the data README for comparison, its own machine):", "",
              "| stage | " + " | ".join(names) + " | libelas aloe |",
              "|---|" + "---|" * (len(names) + 1)]
    ref = {"dense matching": 153, "support points": 90, "adaptive mean": 36, "descriptor": 27,
           "left/right check": 20, "speckle removal": 17, "grid vector": 8.5,
           "triangulation": 6, "planes": 4.6, "gap interpolation": 2.3}
    for k in STAGES:
        if all(stages[n][k] == 0 for n in names):
            continue
        lines.append(f"| {k} | " + " | ".join(f"{stages[n][k]:.1f}" for n in names)
                     + f" | {ref.get(k, '')} |")
    return lines


def busy_table(lines, rounds):
    matcher = sgbm()
    lines += ["", "With a busy second core (busy-loop subprocess), ROBOTICS, median of "
              f"{rounds} interleaved rounds:", "",
              "| pair | ours 1 thr (ms) | ours 2 thr (ms) | SGBM (ms) | 1 thr / SGBM | "
              "2 thr / SGBM | 2 thr / 1 thr |", "|---|---|---|---|---|---|---|"]
    for name in ("urban2", "sim_street_30"):
        left, right = load(name)
        with busy_core():
            m = interleaved(left, right, rounds, matcher)
        lines.append(f"| {name} | {m['1']:.0f} | {m['2']:.0f} | {m['sgbm']:.0f} | "
                     f"{m['r1']:.2f} | {m['r2']:.2f} | "
                     f"{m['2'] / m['1']:.2f} |")
        print(lines[-1], flush=True)
    return lines


LAYER = """
import json, sys, time, numba, numpy as np, cv2
sys.path.insert(0, {src!r})
from bvs import elas
l = cv2.imread({left!r}, 0); r = cv2.imread({right!r}, 0)
cv2.setNumThreads(1)
sg = cv2.StereoSGBM_create(minDisparity=0, numDisparities=128, blockSize=5, P1=200, P2=800,
                           mode=cv2.STEREO_SGBM_MODE_SGBM_3WAY)
def ms(f):
    t0 = time.perf_counter(); f(); return (time.perf_counter() - t0) * 1e3
elas.match(l, r); sg.compute(l, r)
out = {{"layer": numba.threading_layer(), "1": [], "2": [], "sgbm": []}}
for _ in range({rounds}):
    out["1"].append(ms(lambda: elas.match(l, r, threads=1)))
    out["2"].append(ms(lambda: elas.match(l, r, threads=2)))
    out["sgbm"].append(ms(lambda: sg.compute(l, r)))
print(json.dumps(out))
"""


def layer_table(lines, rounds):
    """numba's OpenMP layer against TBB, in fresh processes, alone and with a busy core."""
    r = root_of("urban2")
    code = LAYER.format(src=str(ROOT / "src"), left=str(r / "images" / "urban2_left.png"),
                        right=str(r / "images" / "urban2_right.png"), rounds=rounds)
    lines += ["", "Threading layer (urban2, fresh process per row, median of "
              f"{rounds} rounds; ratios to SGBM in the same process):", "",
              "| layer | load | 1 thr / SGBM | 2 thr / SGBM | 2 thr / 1 thr |",
              "|---|---|---|---|---|"]
    for layer in ("omp", "tbb"):
        for label in ("alone", "busy second core"):
            env = dict(os.environ, NUMBA_THREADING_LAYER=layer)
            ctx = busy_core() if label != "alone" else nullcontext()
            with ctx:
                p = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                                   text=True)
            if p.returncode != 0:
                lines.append(f"| {layer} | {label} | not available | | |")
                continue
            out = json.loads(p.stdout.strip().splitlines()[-1])
            m = {k: float(np.median(out[k])) for k in ("1", "2", "sgbm")}
            lines.append(f"| {out['layer']} | {label} | {m['1'] / m['sgbm']:.2f} | "
                         f"{m['2'] / m['sgbm']:.2f} | {m['2'] / m['1']:.2f} |")
            print(lines[-1], flush=True)
    return lines


def thesis_resolution(lines, rounds):
    left, right = load("aloe")
    left = cv2.resize(left, (1028, 768), interpolation=cv2.INTER_AREA)
    right = cv2.resize(right, (1028, 768), interpolation=cv2.INTER_AREA)
    matcher = sgbm()
    lines += ["", f"1028x768 (aloe resized, the thesis camera resolution), median of {rounds}, "
              "default threads, interleaved with SGBM:", "",
              "| configuration | ms | fps | / SGBM |", "|---|---|---|---|"]
    s_all = []
    for label, kw in (("ROBOTICS", {}), ("ROBOTICS, subsampling", {"subsampling": True}),
                      ("thesis", {"params": "thesis"}),
                      ("thesis, subsampling", {"params": "thesis", "subsampling": True})):
        kw = dict(kw)
        params = kw.pop("params", None)
        elas.match(left, right, params, **kw)
        t, s = [], []
        for _ in range(rounds):
            t.append(ms(lambda params=params, kw=kw: elas.match(left, right, params, **kw)))
            s.append(ms(lambda: matcher.compute(left, right)))
        t, s = float(np.median(t)), float(np.median(s))
        s_all.append(s)
        lines.append(f"| {label} | {t:.0f} | {1000 / t:.1f} | {t / s:.2f} |")
    s = float(np.median(s_all))
    lines.append(f"| SGBM 3-way, 1 thread | {s:.0f} | {1000 / s:.1f} | 1.00 |")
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
        for label in ("cold (empty cache)", "warm (cache filled)"):
            e = dict(env, NUMBA_CACHE_DIR=tmp)
            r = subprocess.run([sys.executable, "-c", COMPILE], env=e, capture_output=True,
                               text=True, check=True)
            out[label] = r.stdout.split()
    lines += ["", "First call in a fresh process (import s, first two matches s):", ""]
    lines += [f"- {k}: import {v[0]} s, first calls {v[1]} s" for k, v in out.items()]
    return lines


def within_limits(cfg, r):
    if cfg.startswith("middlebury"):
        ok = r["agree1"] >= 99.0 and r["agree3"] >= 99.5
    else:
        ok = r["agree1"] >= 99.5
    return ok and abs(r["density"] - r["density_ref"]) <= 0.25 and r["valid_agree"] >= 99.5


def parity_table(lines):
    lines += ["", "Parity with libelas (our maps vs the reference .npz; %; D2 only where "
              "the reference post-processes it). Limits: agreement >= 99.5 (ROBOTICS, thesis) "
              "/ >= 99.0 and within-3px >= 99.5 (MIDDLEBURY), |density - ref| <= 0.25, "
              "valid/invalid >= 99.5.", "",
              "| set | pair | config | map | agree 1px | agree 3px | density | ref density | "
              "valid/invalid | pass |", "|---|---|---|---|---|---|---|---|---|---|"]
    for which, pairs in (("set1", SET1), ("set2", SET2)):
        for name in pairs:
            left, right = load(name)
            for cfg in SET_CONFIGS[which]:
                d = elas.match(left, right, CONFIGS[cfg])
                with np.load(root_of(name) / "reference" / f"{name}_{cfg}.npz") as z:
                    for i, key in enumerate(("D1",) if cfg.endswith("pol1") else ("D1", "D2")):
                        r = parity(d[i], z[key])
                        lines.append(
                            f"| {which} | {name} | {cfg} | {key} | {r['agree1']:.2f} | "
                            f"{r['agree3']:.2f} | {r['density']:.2f} | {r['density_ref']:.2f} | "
                            f"{r['valid_agree']:.2f} | "
                            f"{'yes' if within_limits(cfg, r) else 'NO'} |")
    return lines


NOTES = """Notes:

- The machine is shared with other engineers' jobs (see the load averages): absolute
  times are under load and vary from run to run; only the ratios, measured side by side
  in one process (SGBM interleaved round by round), mean something, and even they move
  by about +-0.1-0.2 under heavy load.
- Goals of issue 14: ours / SGBM <= 0.80 on one thread and <= 0.55 on two free cores,
  on every pair; compare the ratio ranges above (the CPU-time column is the steadier
  single-thread figure under load). "2 threads" has two free cores only when the load
  average above is low.
- omp vs tbb: with GNU OpenMP two threads are much slower than one once another process
  takes CPU (static slices wait for the busy core); TBB's work stealing does not. TBB is
  the layer bvs.elas chooses (bvs.elas.threads).
- The maps do not depend on the thread count or the threading layer (tests/elas).
- Parity: a map that misses a limit would be a strict xfail in tests/elas/test_parity.py
  with its figures; the limits are not loosened. None misses since the support-search
  rule of docs/elas.md's fourth pass."""


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--write", action="store_true", help="write benchmarks/RESULTS-elas.md")
    ap.add_argument("--quick", action="store_true", help="2 rounds, set-1 pairs only")
    args = ap.parse_args()
    if not DATA.exists():
        print(f"no reference data at {DATA}", file=sys.stderr)
        return 2
    rounds = 2 if args.quick else 9
    load1 = os.getloadavg()[0]
    elas.match(*load("urban2"))  # starts numba's threads: the layer is known from here on
    cmd = "`.venv/bin/python benchmarks/elas.py --write" + (" --quick" if args.quick else "") + "`"
    lines = ["# bvs.elas: speed and parity", "",
             f"Machine: {platform.machine()}, {os.cpu_count()} CPUs (shared with other jobs; "
             f"load average {load1:.1f} at the start), Python {platform.python_version()}, "
             f"numba {numba.__version__} (layer {numba.threading_layer()}, "
             f"{numba.config.NUMBA_NUM_THREADS} threads), OpenCV {cv2.__version__}. "
             f"Date: {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}.",
             f"Command: {cmd}.", "",
             f"Speed, ROBOTICS, median of {rounds} interleaved rounds per pair (the ratios: "
             "medians of the per-round ratios, ours and SGBM in the same round):", ""]
    speed_table(lines, SET1 if args.quick else SET1 + SIM, rounds)
    busy_table(lines, rounds)
    layer_table(lines, rounds)
    thesis_resolution(lines, rounds)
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
