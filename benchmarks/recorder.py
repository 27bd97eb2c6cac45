"""Recorder and player speed (bvs.record), measured side by side in one run.

1. Writing 2 x 1028x768 uint8 images + one float32 disparity map per round with
   BagWriter, compression none (raw), lz4 and zstd: messages/s and MB/s of
   message data.
2. The same through QueuedWriter fed at 15 rounds/s (the Recorder's path): values
   dropped (should be 0).
3. Round time of a system whose source sends those three values, without and with
   a Recorder (lz4): the overhead the round thread sees.
4. Player: frames/s replaying each file as fast as possible (read + decode).
5. Seek: opening a 10 000-message file (indexing) and seeking to its middle.

Run: .venv/bin/python benchmarks/recorder.py [--rounds N]
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import tempfile
import textwrap
import time
from pathlib import Path

import cv2
import numpy as np

import bvs
from bvs.record import Bag, BagWriter, QueuedWriter
from bvs.record.player import Timeline
from bvs.testing.scenes import ground_plane

H, W = 768, 1028


def frames(seed: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A textured stereo pair (compresses like a camera image, unlike pure noise) and
    a ground-plane disparity map."""
    rng = np.random.default_rng(seed)
    noise = rng.normal(0, 1, (H, W + 8)).astype(np.float32)
    tex = cv2.GaussianBlur(noise, (0, 0), 2.0)
    tex = ((tex - tex.min()) / np.ptp(tex) * 200 + rng.integers(0, 20, tex.shape)).astype(
        np.uint8)
    left, right = np.ascontiguousarray(tex[:, 8:]), np.ascontiguousarray(tex[:, :-8])
    disp = np.asarray(ground_plane((H, W)), np.float32)
    return left, right, disp


def write_speed(path: Path, compression: str, rounds: int) -> dict:
    left, right, disp = frames()
    t0 = time.perf_counter()
    with BagWriter(path, compression=compression) as w:
        for r in range(rounds):
            stamp = 10**18 + r * 66_666_667
            w.write("cap/out1", left, stamp, r + 1)
            w.write("cap/out2", right, stamp, r + 1)
            w.write("elas/outL", disp, stamp, r + 1)
        nbytes = w.stats.bytes
    dt = time.perf_counter() - t0
    n = 3 * rounds
    return {"msg_s": n / dt, "mb_s": nbytes / dt / 1e6, "size_mb": path.stat().st_size / 1e6,
            "round_ms": dt / rounds * 1000}


def queued_at_15fps(path: Path, compression: str, rounds: int) -> int:
    left, right, disp = frames()
    q = QueuedWriter(BagWriter(path, compression=compression), maxsize=64)
    t0 = time.perf_counter()
    for r in range(rounds):
        due = t0 + r / 15
        rest = due - time.perf_counter()
        if rest > 0:
            time.sleep(rest)
        stamp = 10**18 + r * 66_666_667
        for topic, v in (("cap/out1", left), ("cap/out2", right), ("elas/outL", disp)):
            q.put(topic, v, stamp, r + 1)
    q.close()
    return q.dropped


def player_speed(path: Path) -> float:
    with Bag(path) as bag:
        tl = Timeline(bag)
        t0 = time.perf_counter()
        n = 0
        while tl.next() is not None:
            n += 1
        return n / (time.perf_counter() - t0)


SOURCE = textwrap.dedent('''
    import bvs

    class Triple(bvs.Module):
        outL = bvs.Output(object)
        outR = bvs.Output(object)
        outD = bvs.Output(object)
        def execute(self):
            left, right, disp = self.info.config.payload
            self.outL.send(left.copy())
            self.outR.send(right.copy())
            self.outD.send(disp.copy())
''')


def round_times(tmp: Path, rounds: int, record: bool) -> float:
    mods = tmp / "mods"
    mods.mkdir(exist_ok=True)
    (mods / "Triple.py").write_text(SOURCE)
    body = "modules = src(Triple)\n"
    if record:
        body += ("modules += rec(Recorder).in1(src.outL).in2(src.outR).in3(src.outD)\n"
                 f"[rec]\nnumNodes = 3\nfile = {tmp / 'sys.mcap'}\nqueueSize = 256\n")
    conf = tmp / "b.conf"
    conf.write_text(f"[bvs]\nmodulePath = {mods}\n" + body)
    with bvs.BVS(config=conf, log=False) as s:
        s.config.payload = frames()  # read by the source (no file I/O in the loop)
        times = []
        for _ in range(rounds):
            t0 = time.perf_counter()
            s.step(1)
            times.append(time.perf_counter() - t0)
            time.sleep(max(0.0, 1 / 15 - times[-1]))   # 15 fps, as a camera would
    return statistics.median(times) * 1000


def seek_time(path: Path, n: int = 10_000) -> tuple[float, float]:
    with BagWriter(path, compression="lz4") as w:
        for i in range(n):
            w.write("cap/out1", np.full((32, 32), i % 256, np.uint8), 10**18 + i * 10**7, i + 1)
    t0 = time.perf_counter()
    bag = Bag(path)
    tl = Timeline(bag)
    t1 = time.perf_counter()
    mid = (bag.end_time - bag.start_time) / 2e9
    reps = 20
    t2 = time.perf_counter()
    for k in range(reps):
        bag._cache.clear()                      # a cold seek each time
        tl.seek(mid + (k % 2) * 0.5)
        tl.next()
    t3 = time.perf_counter()
    bag.close()
    return (t1 - t0) * 1000, (t3 - t2) / reps * 1000


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=45, help="rounds per write test")
    args = ap.parse_args()
    when = time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
          f"Python {platform.python_version()}; {when}")
    mb = (2 * H * W + 4 * H * W) / 1e6
    print(f"per round: 2 x {W}x{H} uint8 + {W}x{H} float32 ({mb:.1f} MB)")
    print()
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        print("| compression | messages/s | MB/s | ms/round | file MB | dropped at 15 fps "
              "(queued) | player frames/s |")
        print("|---|---|---|---|---|---|---|")
        for comp in ("none", "lz4", "zstd"):
            p = tmp / f"{comp}.mcap"
            r = write_speed(p, comp, args.rounds)
            dropped = queued_at_15fps(tmp / f"q-{comp}.mcap", comp, args.rounds)
            fps = player_speed(p)
            print(f"| {'raw' if comp == 'none' else comp} | {r['msg_s']:.0f} | {r['mb_s']:.0f} "
                  f"| {r['round_ms']:.1f} | {r['size_mb']:.1f} | {dropped} of "
                  f"{3 * args.rounds} | {fps:.1f} |")
        print()
        plain = round_times(tmp, args.rounds, record=False)
        rec = round_times(tmp, args.rounds, record=True)
        print(f"round time at 15 fps, median: {plain:.2f} ms without, {rec:.2f} ms with a "
              f"Recorder (lz4): overhead {rec - plain:+.2f} ms")
        open_ms, seek_ms = seek_time(tmp / "seek.mcap")
        print(f"10 000-message file: open + index {open_ms:.0f} ms, seek to the middle + "
              f"read one frame {seek_ms:.2f} ms")


if __name__ == "__main__":
    main()
