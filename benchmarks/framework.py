"""Framework overhead, measured side by side in one run.

1. Per-round overhead of a chain of 10 no-op modules: single-threaded, and in
   2 pools (5 modules each, so each round crosses the barrier once per pool).
2. Handing a 1028x768 uint8 image through a chain of 10 pass-through modules,
   against a plain chain of 10 Python function calls doing the same work, and
   against a 64x48 image (the handoff must not depend on the image size).

Run: .venv/bin/python benchmarks/framework.py
"""

from __future__ import annotations

import os
import platform
import statistics
import tempfile
import textwrap
import time

import numpy as np

import bvs

MODULES = textwrap.dedent('''
    import bvs

    class Noop(bvs.Module):
        def execute(self):
            return bvs.Status.OK

    class Source(bvs.Module):
        out = bvs.Output(object)
        def execute(self):
            self.out.send(self.info.config.payload)

    class Pass(bvs.Module):
        inValue = bvs.Input(object)
        out = bvs.Output(object)
        def execute(self):
            value = self.inValue.receive()
            if value is None:
                return bvs.Status.NOINPUT
            self.out.send(value)
''')


def _system(tmp: str, specs: list[str], parallelism: str = "any") -> bvs.BVS:
    cfg = bvs.Config.from_string("[bvs]\nlogSystem = off\n", name=os.path.join(tmp, "b.conf"))
    cfg.set(f"bvs.modulePath={tmp}")
    cfg.set(f"bvs.parallelism={parallelism}")
    cfg._entries[("bvs", "modules")] = bvs.config.Entry(specs, os.path.join(tmp, "b.conf"), 1)
    return bvs.BVS(config=cfg, log=False)


def _time_rounds(system: bvs.BVS, rounds: int, repeats: int = 5) -> float:
    """Median seconds per round."""
    system.step(50)  # warm up
    samples = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        system.step(rounds)
        samples.append((time.perf_counter() - t0) / rounds)
    return statistics.median(samples)


def _plain_chain(x, n: int = 10):
    def f(v):
        return v
    for _ in range(n):
        x = f(x)
    return x


def _time_plain(x, repeats: int = 5, loops: int = 20000) -> float:
    samples = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(loops):
            _plain_chain(x)
        samples.append((time.perf_counter() - t0) / loops)
    return statistics.median(samples)


def main() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        with open(os.path.join(tmp, "Noop.py"), "w") as fh:
            fh.write(MODULES)
        for name in ("Source", "Pass"):
            with open(os.path.join(tmp, f"{name}.py"), "w") as fh:
                fh.write(MODULES)

        print(f"machine: {platform.machine()}, {os.cpu_count()} cores, "
              f"Python {platform.python_version()}, numpy {np.__version__}")
        noop = [f"m{i}(Noop)" for i in range(10)]
        with _system(tmp, noop) as s:
            single = _time_rounds(s, 20000)
        pooled_specs = [f"[a]m{i}(Noop)" for i in range(5)] + [f"[b]m{i}(Noop)"
                                                               for i in range(5, 10)]
        with _system(tmp, pooled_specs) as s:
            pooled = _time_rounds(s, 3000)
        print("\n1. chain of 10 no-op modules")
        print(f"   single-threaded: {single * 1e6:8.2f} us/round = "
              f"{single * 1e6 / 10:6.2f} us per module per round")
        print(f"   2 pools        : {pooled * 1e6:8.2f} us/round "
              f"(barrier and wake-ups {max(0.0, pooled - single) * 1e6:.1f} us/round more)")

        print("\n2. image handoff through 10 pass-through modules (main pool)")
        rows = []
        for shape in ((768, 1028), (48, 64)):
            img = np.zeros(shape, np.uint8)
            chain = ["src(Source)", "p0(Pass).inValue(src.out)"] + [
                f"p{i}(Pass).inValue(p{i - 1}.out)" for i in range(1, 10)]
            with _system(tmp, chain) as s:
                s.config.payload = img
                per_round = _time_rounds(s, 20000)
                last = s.module("p9").out.value
                assert last is img, "the handoff copied the image"
            plain = _time_plain(img)
            rows.append((shape, per_round, plain))
            print(f"   {shape[1]}x{shape[0]}: BVS {per_round * 1e6:7.2f} us/round "
                  f"({per_round * 1e6 / 11:5.2f} us per module), plain 10 calls "
                  f"{plain * 1e6:6.2f} us, ratio {per_round / plain:6.1f}x")
        big, small = rows[0][1], rows[1][1]
        print(f"   size independence: 1028x768 / 64x48 round time = {big / small:.2f}")


if __name__ == "__main__":
    main()
