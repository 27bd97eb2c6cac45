"""``bvs sweep DATASET``: a detector at every combination of parameter grids, on Dask."""

from __future__ import annotations

import argparse
import os

from .common import positive_int
from .jsonout import emit, stdout_to_stderr
from .lazy import Choices, Help, HelpFormatter


def _sources() -> tuple[str, ...]:
    from ..eval.sources import sources

    return sources()


def _ranks() -> tuple[str, ...]:
    from ..eval.metrics import METRIC_KEYS
    from ..eval.sweep import RANK_ALIASES

    return (*RANK_ALIASES, *METRIC_KEYS)


def _rank_help() -> str:
    from ..eval.metrics import METRIC_KEYS
    from ..eval.sweep import RANK_ALIASES

    return ("ranking figure, x̄ over videos: "
            + ", ".join(f"{k} ({v})" for k, v in RANK_ALIASES.items())
            + " or a results.json key (" + ", ".join(METRIC_KEYS) + "); default acc_fixed")


def register(subparsers) -> None:
    # The evaluation's sources and metrics are read when used or shown (see .lazy).
    p = subparsers.add_parser(
        "sweep", help="evaluate a ground detector over parameter grids (Dask)",
        description="Evaluates --detector at every combination of the --grid axes on every "
        "labelled frame of DATASET, on a local Dask cluster (--workers) or an existing one "
        "(--scheduler), and writes sweep.md/csv/json ranked by --rank and "
        "plots/sweep_PARAM.png to OUTDIR. Reruns and interrupted sweeps reuse the per-frame "
        "cache (OUTDIR/cache, on a path every worker shares).", formatter_class=HelpFormatter)
    p.add_argument("dataset", metavar="DATASET", help="dataset folder in the thesis layout")
    p.add_argument("--detector", default="thesis", metavar="NAME",
                   help="a detector of bvs.ground.registry (default thesis)")
    p.add_argument("--grid", dest="grids", action="append", default=[], required=True,
                   metavar="SECTION.NAME=V1,V2,...",
                   help="one axis (repeatable): ground.NAME.PARAM, ground.PARAM (thesis) or "
                   "the matcher's elas.NAME etc., e.g. ground.thesis.block_size=16,32,64")
    p.add_argument("--set", dest="assignments", action="append", default=[],
                   metavar="SECTION.NAME=VALUE", help="a fixed setting (as bvs eval --set)")
    p.add_argument("--stereo", choices=Choices(_sources), default="elas", metavar="SOURCE",
                   help="disparity source, as bvs eval (default elas)")
    p.add_argument("--rank", "--metric", dest="metric", default="acc_fixed",
                   choices=Choices(_ranks), metavar="METRIC",
                   help=Help("ranking figure, x̄ over videos; default acc_fixed", _rank_help))
    p.add_argument("--workers", type=positive_int, default=max(1, min(4, os.cpu_count() or 1)),
                   help="processes of the local Dask cluster (default: min(4, CPUs))")
    p.add_argument("--scheduler", metavar="tcp://HOST:PORT",
                   help="an existing Dask scheduler instead of a local cluster")
    p.add_argument("--video", dest="videos", action="append", default=None,
                   help="only this video (repeatable)")
    p.add_argument("--no-cache", action="store_true", help="recompute every frame")
    p.add_argument("--no-plots", action="store_true", help="skip the plots")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--out", required=True, metavar="OUTDIR", help="output folder")
    p.add_argument("--json", action="store_true", help="print sweep.json on stdout")
    p.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    import sys

    from ..eval.aggregate import json_safe
    from ..eval.sweep import sweep, sweep_md

    with stdout_to_stderr(args.json):
        res = sweep(args.dataset, args.out, detector=args.detector, grids=args.grids,
                    assignments=args.assignments, stereo=args.stereo, metric=args.metric,
                    videos=args.videos, workers=args.workers, scheduler=args.scheduler,
                    cache=not args.no_cache, progress=not args.quiet,
                    plots=not args.no_plots)
    if args.json:
        emit(json_safe(res))
    else:
        print(sweep_md(res), end="")
    out = os.path.join(args.out, "")
    plots = "" if args.no_plots else f"; a plot per parameter in {os.path.join(out, 'plots')}"
    print(f"bvs sweep: sweep.md, sweep.csv and sweep.json in {out}{plots}", file=sys.stderr)
    return 0 if not res["failures"] else 1
