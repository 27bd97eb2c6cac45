"""``bvs eval DATASET``: the thesis evaluation (figures 4.12–4.15) of a dataset."""

from __future__ import annotations

import argparse
import os

from .common import positive_int
from .jsonout import emit, stdout_to_stderr
from .lazy import Choices, Help, HelpFormatter


def _sources() -> tuple[str, ...]:
    """``--stereo`` values (bvs.eval.sources imports the evaluation and the matchers)."""
    from ..eval.sources import sources

    return sources()


def _stereo_help() -> str:
    from ..stereo import registry

    elas = registry.get("elas")
    return (f"disparity source: a matcher ({', '.join(registry.names())}; ELAS with its "
            f"default preset {elas.default_preset}, as bvs stereo and the StereoELAS "
            "module), precomputed (meta/disparities) or gt (meta/gt_disparity); default elas")


def _set_help() -> str:
    from ..ground import PARAMETERS as GROUND
    from ..stereo import registry

    return ("a setting in the config syntax (repeatable): ground.NAME ("
            + ", ".join(g.name for g in GROUND) + "; or the GroundDetector option "
            "names), or the matcher's parameters: "
            + ", ".join(f"{s}.NAME" for s in registry.sections())
            + ", e.g. ground.block_size=16, elas.disp_max=128")


def _detector_help() -> str:
    from ..ground import registry

    return (f"ground detector(s) of bvs.ground.registry ({', '.join(registry.names())}; "
            "default thesis); several are evaluated on the same frames and disparities into "
            "OUTDIR/NAME plus a comparison (see docs/ground.md); their parameters: --set "
            "ground.NAME.PARAM=VALUE")


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "eval", help="evaluate the accessible-section detection on a labelled dataset",
        description="Runs the ground detection on every labelled frame of DATASET (thesis "
        "layout, see `bvs dataset check`) and writes results.json, table.md, table.csv, "
        "plots/roc_pr_grid.png and examples/ to OUTDIR.", formatter_class=HelpFormatter)
    p.add_argument("dataset", metavar="DATASET",
                   help="dataset folder in the thesis layout (see docs/eval.md)")
    # The matchers' and detectors' data is read when used or shown (see .lazy).
    p.add_argument("--stereo", choices=Choices(_sources), default="elas", metavar="SOURCE",
                   help=Help("disparity source: a matcher, precomputed or gt; default elas",
                             _stereo_help))
    p.add_argument("--set", dest="assignments", action="append", default=[],
                   metavar="SECTION.NAME=VALUE",
                   help=Help("a setting in the config syntax (repeatable): ground.NAME or "
                             "the matcher's parameters", _set_help))
    p.add_argument("--detector", default="thesis", metavar="NAME[,NAME...]",
                   help=Help("ground detector(s) of bvs.ground.registry; default thesis",
                             _detector_help))
    p.add_argument("--workers", type=positive_int, default=max(1, min(4, os.cpu_count() or 1)),
                   help="processes of the local Dask cluster, 1: in this process "
                   "(default: min(4, CPUs))")
    p.add_argument("--scheduler", metavar="tcp://HOST:PORT",
                   help="run on this existing Dask scheduler instead of a local cluster "
                   "(DATASET and OUTDIR on a path every worker shares)")
    p.add_argument("--video", dest="videos", action="append", default=None,
                   help="only this video (repeatable)")
    p.add_argument("--no-cache", action="store_true", help="recompute every frame")
    p.add_argument("--no-plots", action="store_true", help="skip plots and examples")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--out", required=True, metavar="OUTDIR",
                   help="output folder (results, tables, plots, cache)")
    p.add_argument("--json", action="store_true",
                   help="print a JSON results summary on stdout instead of the x̄ table")
    p.add_argument("--guidance", action="store_true",
                   help="also compare the guidance advice (free distance, heading, blocked) "
                   "with the advice from ground-truth disparity and labels: OUTDIR/"
                   "guidance.md (see docs/guidance.md, Evaluation)")
    p.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    from ..eval import evaluate, parse_settings

    kwargs = parse_settings(args.assignments, args.stereo)
    if args.scheduler:
        kwargs["scheduler"] = args.scheduler
    names = [n.strip() for n in args.detector.split(",") if n.strip()] or ["thesis"]
    if args.guidance and len(names) > 1:
        from ..errors import BVSError

        raise BVSError(f"--guidance takes one --detector, got {args.detector}")
    if len(names) > 1:
        from ..eval.compare import run_cli

        return run_cli(args, names, kwargs)
    kwargs["detector"] = names[0]
    if args.guidance:
        kwargs["guidance"] = True
    with stdout_to_stderr(args.json):   # only the JSON document goes to stdout
        res = evaluate(args.dataset, args.out, stereo=args.stereo, workers=args.workers,
                       videos=args.videos, cache=not args.no_cache, plots=not args.no_plots,
                       progress=not args.quiet, **kwargs)
    from ..eval.summary import summary, summary_text

    if args.json:
        out = summary(res, args.out, plots=not args.no_plots)
        if "guidance" in res:
            out["guidance"] = res["guidance"]
        emit(out)
    else:
        print(summary_text(res, args.out))
        if "guidance" in res:
            from ..eval.guidance import guidance_text

            print(guidance_text(res["guidance"], args.out))
    return 0
