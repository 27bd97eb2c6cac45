"""``bvs eval DATASET``: the thesis evaluation (figures 4.12–4.15) of a dataset."""

from __future__ import annotations

import argparse
import os


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "eval", help="evaluate the accessible-section detection on a labelled dataset",
        description="Runs the ground detection on every labelled frame of DATASET (thesis "
        "layout, see `bvs dataset check`) and writes results.json, table.md, table.csv, "
        "plots/roc_pr_grid.png and examples/ to OUTDIR.")
    p.add_argument("dataset", metavar="DATASET")
    p.add_argument("--stereo", choices=("elas", "sgbm", "precomputed", "gt"), default="elas",
                   help="disparity source (default elas, the thesis' StereoELAS settings)")
    p.add_argument("--set", dest="assignments", action="append", default=[],
                   metavar="SECTION.NAME=VALUE",
                   help="ground.block_size=16, ground.max_deviation=0.4, "
                   "ground.min_valid_fraction=0.5, elas.<param>=..., sgbm.<param>=...")
    p.add_argument("--workers", type=int, default=max(1, min(4, os.cpu_count() or 1)),
                   help="parallel processes (default: min(4, CPUs))")
    p.add_argument("--video", dest="videos", action="append", default=None,
                   help="only this video (repeatable)")
    p.add_argument("--no-cache", action="store_true", help="recompute every frame")
    p.add_argument("--no-plots", action="store_true", help="skip plots and examples")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--out", required=True, metavar="OUTDIR")
    p.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    from ..eval import evaluate, parse_settings

    kwargs = parse_settings(args.assignments, args.stereo)
    res = evaluate(args.dataset, args.out, stereo=args.stereo, workers=args.workers,
                   videos=args.videos, cache=not args.no_cache, plots=not args.no_plots,
                   progress=not args.quiet, **kwargs)
    m = res["overall"]["mean"]
    print(f"{res['config']['frames']} frames in {len(res['videos'])} videos: "
          f"AUC-ROC {m['auc_roc']:.3f}  AUC-PR {m['auc_pr']:.3f}  F0.5 {m['f05_fixed']:.3f}  "
          f"F1 {m['f1_fixed']:.3f}  accuracy {m['acc_fixed']:.3f}  -> {args.out}/table.md")
    return 0
