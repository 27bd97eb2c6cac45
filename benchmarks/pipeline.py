"""The thesis figure 4.1 pipeline at 1028x768: frames per second, per-module breakdown.

capture (image mode) -> rectify (CalibrationCV) -> StereoELAS (thesis preset) ->
GroundDetector -> video writer (MJPG), on a ``bvs sim`` sample at scale 1.0, in one
process, side by side:

- single pool (``examples/ground_detection.conf``) against pipelined over pools
  (``examples/ground_detection_threaded.conf``), each with and without the capture's
  read-ahead and the writer's thread (``video.prefetch``, ``video_writer.writeQueue``),
  each with and without ELAS subsampling;
- ELAS's own time on the same rectified frames (the pair the pipeline's ELAS is about
  to match, taken from its inputs between rounds), measured in the same run, alone in
  the main thread (the floor of the pipelined period: issue 14 asks period <= 1.10 x);
- GroundDetector with all outputs connected against out1 only (what figure 4.1 reads);
- "+mem": the same configs with the capture replaced by the sample's frames decoded
  once and sent from memory, a camera without PNG decoding (optimistic: a real camera
  still converts its frames, about 1-2 ms);
- "pipelined+rig": the threaded example with the sample's calibration made that of a
  real rig (lens distortion, rectifying rotations), so that CalibrationCV remaps every
  pixel: the sample's own calibration is the identity, which CalibrationCV passes on
  without remapping (a real camera's is not);
- "pipelined@stereo": the threaded example with rectification back in ELAS' pool (the
  earlier layout, image and disparity in step) against the shipped one, rectification
  beside the capture in the main pool (GroundDetector matches the overlay image, a round
  ahead, by capture stamp).

Per-module figures are the framework's statistics (``info.modules[id].total_ms /
rounds``, wall clock) over the measured rounds, and each module's CPU time in its
``execute()`` (its pool thread's clock, so load-independent up to cache effects).
The sample loops (``video.loop``), so the number of rounds does not depend on the
number of frames.

Run: .venv/bin/python benchmarks/pipeline.py [--repeats 2] [--elas-threads N]
(the sample is generated under data/pipeline by ``bvs sim`` when missing).
"""

from __future__ import annotations

import argparse
import glob
import os
import platform
import re
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"
SINGLE = EXAMPLES / "ground_detection.conf"
THREADED = EXAMPLES / "ground_detection_threaded.conf"
MODULES = ("cap", "calib", "elas", "ground", "vid")


def _args(argv=None) -> argparse.Namespace:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--data", default=str(ROOT / "data" / "pipeline"),
                    help="bvs sim sample (generated when missing)")
    ap.add_argument("--frames", type=int, default=40, help="frames to generate when missing")
    ap.add_argument("--rounds", type=int, default=16, help="measured rounds per variant")
    ap.add_argument("--warmup", type=int, default=4, help="rounds before measuring")
    ap.add_argument("--elas-threads", type=int, default=-1,
                    help="ELAS's threads option (elas.threads) in every variant and alone "
                         "(0: automatic; default: the configs' own setting)")
    ap.add_argument("--numba-threads", type=int, default=0,
                    help="NUMBA_NUM_THREADS for the whole process (0: numba's default)")
    ap.add_argument("--repeats", type=int, default=3, help="interleaved repeats (medians)")
    ap.add_argument("--alone", type=int, default=6, help="pairs ELAS matches alone")
    ap.add_argument("--chunk", type=int, default=4,
                    help="rounds between two ELAS-alone samples")
    ap.add_argument("--only", default="",
                    help="comma-separated variants: single, single+io, pipelined-io, "
                         "pipelined, pipelined+rig, single+mem, pipelined+mem, pipelined@stereo, "
                         "pipelined@stereo+mem")
    return ap.parse_args(argv)


def ensure_sample(data: Path, frames: int) -> int:
    """Generate the sidewalk walk with ``bvs sim`` when missing; return its frame count."""
    left = sorted(glob.glob(str(data / "img" / "sidewalk" / "frame_[0-9][0-9][0-9][0-9][0-9].png")))
    if not left:
        bvs_cmd = Path(sys.executable).parent / "bvs"
        cmd = [str(bvs_cmd), "sim", str(data), "--videos", "sidewalk", "--frames", str(frames),
               "--no-progress"]
        print("generating the sample:", " ".join(cmd), flush=True)
        subprocess.run(cmd, check=True)
        left = sorted(glob.glob(str(data / "img" / "sidewalk" /
                                    "frame_[0-9][0-9][0-9][0-9][0-9].png")))
    return len(left)


def overrides(data: Path, out: Path, n_frames: int, subsampling: bool, io_threads: bool | None
              ) -> list[str]:
    pat = str(data / "img" / "{FOLDER}" / "frame_{FRAME}")
    sets = [f"video.imageFiles={pat}.png,{pat}R.png", "video.folder=sidewalk",
            f"video.counterEnd={n_frames - 1}", "video.loop=on", f"calib.directory={data}",
            f"video_writer.videoFiles={out}", f"elas.subsampling={'on' if subsampling else 'off'}"]
    if io_threads is not None:
        sets += [f"video.prefetch={2 if io_threads else 0}",
                 f"video_writer.writeQueue={2 if io_threads else 0}"]
    return sets


def _thread_cpu() -> dict[str, float]:
    """CPU seconds of every Python thread of this process, by thread name."""
    out = {}
    for t in threading.enumerate():
        try:
            out[t.name] = time.clock_gettime(time.pthread_getcpuclockid(t.ident))
        except (OSError, TypeError, AttributeError):  # ended meanwhile, or no such clock
            pass
    return out


def _add_delta(acc: dict, before: dict, after: dict) -> None:
    for k, v in after.items():
        acc[k] = acc.get(k, 0.0) + v - before.get(k, v)


def _time_modules(system) -> dict[str, float]:
    """Count each module's CPU seconds in execute() (its pool thread's clock, so waiting
    for a core or the GIL is not counted, nor the capture's read-ahead and the writer's
    threads: those are in the per-thread figures) into the returned dict, by module id."""
    acc: dict[str, float] = {}
    for h in system.control.handles():
        def timed(run=h.execute, mid=h.instance.id):
            t = time.thread_time()
            try:
                return run()
            finally:
                acc[mid] = acc.get(mid, 0.0) + time.thread_time() - t
        h.execute = timed      # the handle's cached bound execute(), what the pools call
    return acc


def run_variant(conf: Path, sets: list[str], rounds: int, warmup: int, elas=None,
                pairs: list | None = None, chunk: int = 4) -> dict:
    """Period (ms per round, wall clock), per-module ms per round (the framework's
    statistics) and CPU ms per round (process, and per Python thread) over ``rounds``.

    With ``elas`` (a StereoELAS module) and ``pairs``, every ``chunk`` rounds the paused
    system waits while ELAS matches the pair on the pipeline's ELAS inputs (the frames
    being processed; ``pairs`` when it has none) alone in this thread, so ELAS's own
    time is sampled on the same frames and at the same moments as the period: under a
    drifting load (a shared machine) the ratio of the two stays meaningful.
    """
    import bvs

    with bvs.BVS(config=str(conf), overrides=sets, log=False) as system:
        module_cpu = _time_modules(system)
        system.step(warmup)                 # ELAS compiles / loads its cache, files open
        before = {m: (s.total_ms, s.rounds) for m, s in system.info.modules.items()}
        cpu_before = dict(module_cpu)
        wall, alone, alone_cpu, ratios, done = 0.0, [], [], [], 0
        cpu, threads = 0.0, {}
        while done < rounds:
            n = min(chunk, rounds - done)
            th0, c0, t0 = _thread_cpu(), time.process_time(), time.perf_counter()
            system.step(n)
            dt = (time.perf_counter() - t0) * 1e3 / n
            cpu += time.process_time() - c0
            _add_delta(threads, th0, _thread_cpu())
            wall += dt * n
            done += n
            if elas is not None:
                piped = system.module("elas")
                left, right = piped.inL.peek(), piped.inR.peek()   # read-only: safe to share
                if left is None or right is None:
                    left, right = pairs[(done // chunk) % len(pairs)]
                th0, c0, t0 = _thread_cpu(), time.process_time(), time.perf_counter()
                elas.compute(left, right, want_right=False)
                own = (time.perf_counter() - t0) * 1e3
                others = {}  # prefetch / writer threads working meanwhile are not ELAS
                _add_delta(others, th0, _thread_cpu())
                main = threading.main_thread().name
                alone_cpu.append((time.process_time() - c0
                                  - sum(v for k, v in others.items() if k != main)) * 1e3)
                alone.append(own)
                ratios.append(dt / own)
        mods = {}
        for m, s in system.info.modules.items():
            t, r = before.get(m, (0.0, 0))
            mods[m] = (s.total_ms - t) / max(1, s.rounds - r)
        pools = {m: s.pool or "main" for m, s in system.info.modules.items()}
        mods_cpu = {m: (v - cpu_before.get(m, 0.0)) * 1e3 / rounds
                    for m, v in module_cpu.items()}
    med = statistics.median
    return {"period_ms": wall / rounds, "modules": mods, "pools": pools,
            "modules_cpu_ms": mods_cpu,
            "cpu_ms": cpu * 1e3 / rounds,
            "threads_ms": {k: v * 1e3 / rounds for k, v in threads.items() if v > 0},
            "alone_ms": med(alone) if alone else float("nan"),
            "alone_cpu_ms": med(alone_cpu) if alone_cpu else float("nan"),
            "ratio": med(ratios) if ratios else float("nan")}


def rectified_pairs(data: Path, n: int) -> list:
    """The first ``n`` frames of the sample, read and rectified as the pipeline does."""
    import cv2

    from bvs.calib import load_calibration, rectify_maps, rectify_pair

    maps = rectify_maps(load_calibration(data / "calib.yml"))
    pairs = []
    for k in range(n):
        base = data / "img" / "sidewalk" / f"frame_{k:05d}"
        left = cv2.imread(f"{base}.png", cv2.IMREAD_GRAYSCALE)
        right = cv2.imread(f"{base}R.png", cv2.IMREAD_GRAYSCALE)
        pairs.append(rectify_pair(left, right, maps))
    return pairs


def elas_module(subsampling: bool, threads: int = -1):
    """A standalone StereoELAS as the pipeline configures it (thesis preset)."""
    from bvs.modules.StereoELAS import StereoELAS

    opts = {"threads": threads} if threads >= 0 else {}
    elas = StereoELAS("elas", preset="thesis", subsampling=subsampling, **opts)
    elas.setup()
    return elas


def elas_maps(elas, pairs: list) -> list:
    """Left disparity maps of the pairs (for the GroundDetector measurement)."""
    return [elas.compute(left, right, want_right=False)[0] for left, right in pairs]


def ground_outputs(maps: list, images: list) -> tuple[float, float]:
    """GroundDetector CPU ms per round: every output read, and out1 (figure 4.1) alone."""
    from bvs.modules.GroundDetector import GroundDetector
    from bvs.testing import feed, listen

    def timed(names):
        g = GroundDetector("ground", blockSize=32, maxDeviation=0.3927, minValidFraction=0.5)
        src, img = feed(g, "in"), feed(g, "inImage")
        for n in names:
            listen(g, n)
        times = []
        for k, (d, im) in enumerate(zip(maps, images)):
            img.send(im, stamp=k + 1)     # the disparity's frame: the overlay is drawn on it
            src.send(d, stamp=k + 1)
            t0 = time.process_time()  # CPU time: steadier than the wall clock under load
            g.execute()
            times.append((time.process_time() - t0) * 1e3)
        return statistics.median(times)

    every = timed(("out1", "outMask", "outScore", "outAngles"))
    only = timed(("out1",))
    return every, only


def main(argv=None) -> int:
    a = _args(argv)
    if a.numba_threads > 0:
        os.environ["NUMBA_NUM_THREADS"] = str(a.numba_threads)  # before numba is imported
    import numba

    import bvs  # noqa: F401

    data = Path(a.data).resolve()
    n_frames = ensure_sample(data, a.frames)
    print(f"# machine: {platform.machine()}, {os.cpu_count()} cores, Python "
          f"{platform.python_version()}, numba {numba.__version__} "
          f"({numba.config.NUMBA_NUM_THREADS} threads), ELAS threads option "
          f"{a.elas_threads if a.elas_threads >= 0 else 'as configured'}, load average "
          f"{' '.join(f'{x:.1f}' for x in os.getloadavg())}")
    print(f"# date: {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}; sample {data} "
          f"({n_frames} frames, 1028x768); {a.rounds} rounds per variant after {a.warmup}, "
          f"{a.repeats} interleaved repeats; ELAS alone sampled every {a.chunk} rounds")
    only = {v for v in a.only.split(",") if v}
    variants = [v for v in VARIANTS if not only or v[0] in only]
    pairs = rectified_pairs(data, a.alone)
    samples: dict = {}
    with tempfile.TemporaryDirectory(prefix="bvs-pipeline-") as tmp:
        for rep in range(a.repeats):
            for sub in (False, True):
                elas = elas_module(sub, a.elas_threads)
                maps = elas_maps(elas, pairs)             # also compiles / loads the cache
                for name, conf, io, mem, layout in variants:
                    out = Path(tmp) / f"{name}-{int(sub)}.avi"
                    sets = overrides(data, out, n_frames, sub, io)
                    if layout:
                        conf = layout_config(conf, Path(tmp), name.split("+")[0], *layout)
                    if mem:
                        conf, extra = memory_config(conf, Path(tmp), data, min(n_frames, 12))
                        sets = [x for x in sets if not x.startswith("video.")] + extra
                    if name.endswith("+rig"):
                        sets.append(f"calib.directory={rig_calibration(data, Path(tmp))}")
                    if a.elas_threads >= 0:
                        sets.append(f"elas.threads={a.elas_threads}")
                    r = run_variant(conf, sets, a.rounds, a.warmup, elas, pairs, a.chunk)
                    samples.setdefault((name, sub), []).append(r)
                    print(f"  [{rep + 1}/{a.repeats}] {name:13s} subsampling="
                          f"{'on ' if sub else 'off'} {r['period_ms']:7.1f} ms/round "
                          f"{1e3 / r['period_ms']:5.1f} fps, ELAS alone {r['alone_ms']:.0f} ms, "
                          f"ratio {r['ratio']:.2f}; "
                          + " ".join(f"{m}={r['modules'].get(m, 0):.1f}" for m in MODULES),
                          flush=True)
                every, only1 = ground_outputs(maps, [p[0] for p in pairs])
                samples.setdefault(("ground-outputs", sub), []).append((every, only1))
    _table(samples, [v[0] for v in variants])
    print(f"\nnumba threading layer: {numba.threading_layer()}")
    return 0


#: The threaded example with rectification in ELAS' pool (the earlier layout).
CALIB_AT_STEREO = ("modules += calib(", "modules += [stereo]calib(")

VARIANTS = [  # name, config, read-ahead and writer threads, frames from memory, layout edit
    ("single", SINGLE, False, False, None),
    ("single+io", SINGLE, True, False, None),
    ("pipelined-io", THREADED, False, False, None),
    ("pipelined", THREADED, True, False, None),
    ("pipelined+rig", THREADED, True, False, None),
    ("pipelined@stereo", THREADED, True, False, CALIB_AT_STEREO),
    ("single+mem", SINGLE, True, True, None),
    ("pipelined+mem", THREADED, True, True, None),
    ("pipelined@stereo+mem", THREADED, True, True, CALIB_AT_STEREO),
]


def rig_calibration(data: Path, tmp: Path) -> Path:
    """A folder with ``calib.yml``: the sample's calibration with a real rig's lens
    distortion and rectifying rotations (about 1 degree), whose maps move every pixel."""
    import cv2
    import numpy as np

    from bvs.calib import is_identity_map, load_calibration, rectify_maps, save_calibration

    folder = tmp / "rig"
    folder.mkdir(exist_ok=True)
    c = load_calibration(data / "calib.yml")
    dist = np.array([[-0.08, 0.02, 0.0005, -0.0003, 0.0]])
    c.dist_coeffs_1, c.dist_coeffs_2 = dist.copy(), dist * 0.9
    c.R1 = cv2.Rodrigues(np.array([0.01, -0.015, 0.005]))[0]
    c.R2 = cv2.Rodrigues(np.array([0.01, -0.012, -0.004]))[0]
    save_calibration(folder / "calib.yml", c)
    maps = rectify_maps(load_calibration(folder / "calib.yml"))
    if is_identity_map(*maps[:2]) or is_identity_map(*maps[2:]):
        raise SystemExit("pipelined+rig: the rig's maps came out as the identity")
    return folder


def layout_config(conf: Path, tmp: Path, name: str, old: str, new: str) -> Path:
    """``conf`` with the module line ``old`` replaced by ``new``, written under ``tmp``
    (the ``examples`` paths are overridden, so the folder does not matter)."""
    text = conf.read_text()
    if old not in text:
        raise SystemExit(f"{conf}: no {old!r} to replace for the {name} variant")
    out = tmp / f"{name.replace('@', '-at-')}.conf"
    out.write_text(text.replace(old, new))
    return out

#: A camera without decoding: the sample's frames decoded once, sent round after round.
MEMORY_CAPTURE = '''
import time

import numpy as np

import bvs


class MemoryCapture(bvs.Module):
    """Stereo frames from an .npz file (left, right), sent in a loop."""

    frames = bvs.Option(str, "", "npz file with arrays left and right")

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.add_output("out1", np.ndarray)
        self.add_output("out2", np.ndarray)
        self.k = 0

    def setup(self):
        with np.load(self.frames) as z:
            self.left, self.right = list(z["left"]), list(z["right"])

    def execute(self):
        k = self.k % len(self.left)
        self.k += 1
        stamp = time.time_ns()         # one capture stamp for the pair, as CaptureCV's
        self.out1.send(self.left[k], stamp=stamp)   # read-only after send: reused arrays
        self.out2.send(self.right[k], stamp=stamp)
'''


def memory_config(conf: Path, tmp: Path, data: Path, n: int) -> tuple[Path, list[str]]:
    """``conf`` with the capture replaced by :data:`MEMORY_CAPTURE` on the sample's first
    ``n`` frames (grey, as ``readColor = off`` reads them); returns it and its overrides."""
    import cv2
    import numpy as np

    lib = tmp / "MemoryCapture.py"
    if not lib.exists():
        lib.write_text(MEMORY_CAPTURE)
        names = [data / "img" / "sidewalk" / f"frame_{k:05d}" for k in range(n)]
        np.savez(tmp / "frames.npz",
                 left=np.stack([cv2.imread(f"{b}.png", cv2.IMREAD_GRAYSCALE) for b in names]),
                 right=np.stack([cv2.imread(f"{b}R.png", cv2.IMREAD_GRAYSCALE) for b in names]))
    out = tmp / f"mem-{conf.name}"
    text = conf.read_text().replace("cap(CaptureCV.video)", "cap(MemoryCapture.memory)")
    # the capture's [video] section has no reader now (the config check would say so)
    text = re.sub(r"^\[video\]\n(?:(?!\[).*\n?)*", "", text, flags=re.M)
    out.write_text(text)
    return out, [f"bvs.modulePath={tmp}", f"memory.frames={tmp / 'frames.npz'}"]


def _table(samples: dict, names: list[str]) -> None:
    med = statistics.median
    print()
    print("Medians over the repeats. ELAS alone: the pair on the pipeline's ELAS inputs")
    print("matched alone (paused system) after every few rounds; ratio: median of period /")
    print("ELAS alone over those samples.")
    print()
    print("| variant | subsampling | period ms | fps | ELAS alone ms | ratio | "
          + " | ".join(f"{m} ms" for m in MODULES) + " |")
    print("|---|---|---|---|---|---|" + "---|" * len(MODULES))
    for sub in (False, True):
        for n in names:
            rs = samples[(n, sub)]
            p = med(r["period_ms"] for r in rs)
            own = med(r["alone_ms"] for r in rs)
            ratio = med(r["ratio"] for r in rs)
            pools = rs[0]["pools"]
            cells = [f"{med(r['modules'].get(m, 0.0) for r in rs):.1f}"
                     + ("" if pools.get(m) == "main" else f" [{pools.get(m)}]")
                     for m in MODULES]
            print(f"| {n} | {'on' if sub else 'off'} | {p:.1f} | {1e3 / p:.1f} | {own:.1f} | "
                  f"{ratio:.2f} | " + " | ".join(cells) + " |")
    print()
    print("CPU per round (process CPU time / rounds, load-independent up to cache effects):")
    print("'other' is CPU outside the Python threads (numba's workers); 'bound' is the")
    print("period these CPU figures allow on two free cores: max(busiest thread, total/2).")
    print()
    print("| variant | subsampling | CPU ms/round | ELAS alone CPU ms | busiest thread ms | "
          "bound ms | bound / ELAS alone CPU | threads (ms/round) |")
    print("|---|---|---|---|---|---|---|---|")
    for sub in (False, True):
        for n in names:
            rs = samples[(n, sub)]
            cpu = med(r["cpu_ms"] for r in rs)
            own = med(r["alone_cpu_ms"] for r in rs)
            names_t = sorted({k for r in rs for k in r["threads_ms"]})
            th = {k: med(r["threads_ms"].get(k, 0.0) for r in rs) for k in names_t}
            th["other"] = max(0.0, cpu - sum(th.values()))
            busiest = max(v for k, v in th.items() if k != "other")
            bound = max(busiest, cpu / 2)
            cells = ", ".join(f"{k.replace('bvs-pool-', 'pool ')} {v:.0f}"
                              for k, v in th.items() if v >= 0.5)
            print(f"| {n} | {'on' if sub else 'off'} | {cpu:.1f} | {own:.1f} | {busiest:.1f} | "
                  f"{bound:.1f} | {bound / own:.2f} | {cells} |")
    print()
    print("CPU ms per module and round: CPU time of the module's execute() on its pool's")
    print("thread (not waiting for a core); decoding ahead and encoding behind are the")
    print("read/write threads' (bvs-read-cap, bvs-write-vid), ELAS' second thread is in")
    print("'other' above.")
    print()
    print("| variant | subsampling | " + " | ".join(f"{m} CPU ms" for m in MODULES)
          + " | read-ahead thread | writer thread |")
    print("|---|---|" + "---|" * (len(MODULES) + 2))
    for sub in (False, True):
        for n in names:
            rs = samples[(n, sub)]
            cells = [f"{med(r['modules_cpu_ms'].get(m, 0.0) for r in rs):.2f}" for m in MODULES]
            cells += [f"{med(r['threads_ms'].get(t, 0.0) for r in rs):.1f}"
                      for t in ("bvs-read-cap", "bvs-write-vid")]
            print(f"| {n} | {'on' if sub else 'off'} | " + " | ".join(cells) + " |")
    print()
    for sub in (False, True):
        gs = samples[("ground-outputs", sub)]
        print(f"GroundDetector alone (CPU), subsampling {'on' if sub else 'off'}: every output "
              f"connected {med(g[0] for g in gs):.2f} ms, out1 only (figure 4.1) "
              f"{med(g[1] for g in gs):.2f} ms")


if __name__ == "__main__":
    sys.exit(main())
