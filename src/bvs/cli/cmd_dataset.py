"""``bvs dataset import|check``: datasets in the thesis layout (section 4.2)."""

from __future__ import annotations

import argparse


def register(subparsers) -> None:
    p = subparsers.add_parser("dataset", help="import or check a dataset in the thesis layout",
                              description="Datasets in the Flower-Box layout: DIR/img/VIDEO/"
                              "frame_%%05d.png (+R), DIR/meta/section/VIDEO/frame_%%05d.png, ...")
    sub = p.add_subparsers(dest="dataset_command", metavar="ACTION")
    imp = sub.add_parser("import", help="extract a stereo video pair into the layout")
    imp.add_argument("left_video")
    imp.add_argument("right_video")
    imp.add_argument("--out", required=True, help="dataset folder DIR")
    imp.add_argument("--name", required=True, help="video name (folder under img/)")
    imp.add_argument("--start", type=int, default=0, help="number of the first frame (0)")
    imp.add_argument("--grey", action="store_true", help="store 8-bit grey images")
    imp.add_argument("--max-frames", type=int, default=None)
    imp.set_defaults(func=_import)
    chk = sub.add_parser("check", help="report videos, frame and label counts, and problems")
    chk.add_argument("directory")
    chk.add_argument("--stereo", choices=("elas", "sgbm", "precomputed", "gt"), default=None,
                     help="also require what `bvs eval --stereo` needs")
    chk.set_defaults(func=_check)
    p.set_defaults(func=lambda args: (p.print_help(), 2)[1])


def _import(args: argparse.Namespace) -> int:
    from ..dataset import import_videos

    n = import_videos(args.left_video, args.right_video, args.out, args.name, start=args.start,
                      grey=args.grey, max_frames=args.max_frames)
    print(f"{n} frame pairs written to {args.out}")
    return 0


def _check(args: argparse.Namespace) -> int:
    from ..dataset import check

    report = check(args.directory, stereo=args.stereo)
    print(report.format())
    return 0 if report.ok else 1
