"""Tune and check a ground detector with leave-one-video-out (LOVO) on `bvs sim` walks.

For every candidate setting (detector + parameters, the operating threshold included)
the per-video means of the eight figures are computed on the labelled frames; then for
each video the setting with the best objective (accuracy + F0.5 at the setting's own
fixed threshold) on the *other* videos is picked and its figures on the held-out video
are reported. The mean of those held-out figures is what docs/ground.md quotes; no
threshold is ever chosen on the frames it is reported on.

    .venv/bin/python benchmarks/ground_tune.py data/tune --stereo elas

Disparities are computed once and kept in out/ground_tune/disparity.
"""

from __future__ import annotations

import argparse
import itertools
import json
import sys
import time
from pathlib import Path

import numpy as np

from bvs.dataset import Dataset
from bvs.eval.detectors import camera_for, score_frame, shared_disparity
from bvs.eval.metrics import METRIC_KEYS, confusion_curve, frame_metrics
from bvs.ground import registry

ROOT = Path(__file__).resolve().parents[1]
SHOW = ("auc_roc", "f05_fixed", "acc_fixed", "f05_best", "acc_best")


def load(data: Path, stereo: str):
    ds = Dataset(data)
    frames = []
    for v in ds.videos:
        for f in ds.labelled(v):
            d = shared_disparity(ds, v, f, stereo, {}, ROOT / "out" / "ground_tune" /
                                 "disparity" / f"{data.name}_{stereo}")
            frames.append((v, f, d, ds.label(v, f)))
    return ds, frames


def per_video(name, params, frames, camera):
    det = registry.get(name)
    full = det.resolve(params)
    rows: dict[str, list[dict]] = {}
    for v, _, d, truth in frames:
        s = score_frame(name, full, d, truth, camera)
        m = frame_metrics(confusion_curve(s["critical"], s["positives"], s["pixels"]),
                          s["threshold"])
        rows.setdefault(v, []).append(m)
    return {v: {k: float(np.nanmean([m[k] for m in ms])) for k in METRIC_KEYS}
            for v, ms in rows.items()}


def objective(m):
    return m["acc_fixed"] + m["f05_fixed"]


def lovo(results: dict[str, dict[str, dict]], videos: list[str]):
    """Held-out figures per video and the setting picked for it."""
    held, picks = {}, {}
    for v in videos:
        def train(key, v=v):
            return np.mean([objective(results[key][w]) for w in videos if w != v])
        best = max(results, key=train)
        held[v], picks[v] = results[best][v], best
    return held, picks


def mean(rows):
    return {k: float(np.nanmean([r[k] for r in rows])) for k in METRIC_KEYS}


def grid(spec: dict[str, list]):
    keys = list(spec)
    for values in itertools.product(*(spec[k] for k in keys)):
        yield dict(zip(keys, values, strict=True))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("data")
    ap.add_argument("--stereo", default="elas")
    ap.add_argument("--detector", default="refined")
    ap.add_argument("--grid", action="append", default=[],
                    help="PARAM=v1,v2,... (python literals), repeatable")
    ap.add_argument("--json", help="write all per-video figures here")
    args = ap.parse_args()
    data = Path(args.data)
    t0 = time.perf_counter()
    ds, frames = load(data, args.stereo)
    camera = camera_for(data, args.detector)
    print(f"{len(frames)} frames of {len(ds.videos)} videos ({time.perf_counter() - t0:.0f} s "
          f"to load)", file=sys.stderr)
    base = per_video("thesis", {}, frames, None)
    spec = {}
    for g in args.grid:
        k, _, vals = g.partition("=")
        spec[k] = [eval(x) for x in vals.split(",")]   # noqa: S307 (a dev tool)
    results = {}
    for params in grid(spec):
        key = json.dumps(params, sort_keys=True)
        results[key] = per_video(args.detector, params, frames, camera)
        m = mean(results[key].values())
        print(f"{key:60s} " + " ".join(f"{k}={m[k]:.3f}" for k in SHOW), flush=True)
    held, picks = lovo(results, ds.videos)
    hm, bm = mean(held.values()), mean(base.values())
    print("thesis pi/8 :", " ".join(f"{k}={bm[k]:.3f}" for k in SHOW))
    print("LOVO held-out:", " ".join(f"{k}={hm[k]:.3f}" for k in SHOW))
    print("delta       :", " ".join(f"{k}={hm[k] - bm[k]:+.3f}" for k in SHOW))
    picked = {}
    for p in picks.values():
        picked[p] = picked.get(p, 0) + 1
    print("picked:", picked)
    best_all = max(results, key=lambda k: np.mean([objective(results[k][w])
                                                   for w in ds.videos]))
    print("best on all tune videos (the default to fix):", best_all)
    if args.json:
        Path(args.json).write_text(json.dumps({"thesis": base, "results": results,
                                               "held": held, "picks": picks}, indent=1))


if __name__ == "__main__":
    main()
