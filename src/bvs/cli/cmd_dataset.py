"""``bvs dataset import|check``: datasets in the thesis layout (section 4.2)."""

from __future__ import annotations

import argparse

from .lazy import Choices, Help, HelpFormatter


def _sources() -> tuple[str, ...]:
    from ..eval.sources import sources  # the one list: stereo registry + dataset maps

    return sources()


def register(subparsers) -> None:
    # descriptions are not %-formatted by argparse (help strings are): single % here
    p = subparsers.add_parser("dataset", help="import or check a dataset in the thesis layout",
                              description="Datasets in the Flower-Box layout: DIR/img/VIDEO/"
                              "frame_%05d.png (+R), DIR/meta/section/VIDEO/frame_%05d.png, ...")
    sub = p.add_subparsers(dest="dataset_command", metavar="ACTION")
    imp = sub.add_parser("import", help="extract a stereo video pair into the layout",
                         description="Extract the frames of a left and a right video into "
                         "DIR/img/NAME/frame_%05d.png and frame_%05dR.png.")
    imp.add_argument("left_video", help="video file of the left camera")
    imp.add_argument("right_video", help="video file of the right camera")
    imp.add_argument("--out", required=True, help="dataset folder DIR")
    imp.add_argument("--name", required=True,
                     help="video name: one plain folder name under img/ (no path separator)")
    imp.add_argument("--start", type=int, default=0,
                     help="number of the first frame (default 0; >= 0)")
    imp.add_argument("--grey", action="store_true", help="store 8-bit grey images")
    imp.add_argument("--max-frames", type=int, default=None, metavar="N",
                     help="import at most N frame pairs (default: until the shorter video ends)")
    imp.add_argument("--force", action="store_true",
                     help="replace the images of an existing video NAME (labels are kept)")
    imp.set_defaults(func=_import)
    chk = sub.add_parser("check", help="report videos, frame and label counts, and problems",
                         description="Report what a dataset holds and every problem `bvs "
                         "eval` would stop on: missing or unreadable (truncated) images, "
                         "left/right and label size mismatches, non-binary labels, a video "
                         "list that is not UTF-8. Exit 0 when there are none, 1 otherwise.",
                         formatter_class=HelpFormatter)
    chk.add_argument("directory", metavar="DIR", help="dataset folder")
    chk.add_argument("--stereo", choices=Choices(_sources), default=None, metavar="SOURCE",
                     help=Help("also require what `bvs eval --stereo SOURCE` needs",
                               lambda: "also require what `bvs eval --stereo SOURCE` needs ("
                               + ", ".join(_sources()) + ")"))
    chk.add_argument("--video", dest="videos", action="append", default=None,
                     metavar="NAME", help="only this video (repeatable)")
    chk.add_argument("--json", action="store_true",
                     help="print the report as JSON on stdout (for scripts)")
    chk.set_defaults(func=_check)
    p.set_defaults(func=lambda args: (p.print_help(), 2)[1])


def _import(args: argparse.Namespace) -> int:
    from ..dataset import import_videos

    n = import_videos(args.left_video, args.right_video, args.out, args.name, start=args.start,
                      grey=args.grey, max_frames=args.max_frames, force=args.force)
    print(f"{n} frame pairs written to {args.out}")
    return 0


def _check(args: argparse.Namespace) -> int:
    from ..dataset import check
    from .jsonout import emit, stdout_to_stderr

    with stdout_to_stderr(args.json):
        report = check(args.directory, stereo=args.stereo, videos=args.videos)
    if args.json:
        emit(report.to_dict())
    else:
        print(report.format())
    return 0 if report.ok else 1
