"""``bvs sim OUTDIR``: render synthetic stereo walks with exact ground truth."""

from __future__ import annotations

import argparse
import logging

from ..errors import BVSError
from .common import positive_int


def register(sub) -> None:
    p = sub.add_parser(
        "sim", help="render synthetic stereo walks (thesis dataset layout, exact ground truth)",
        description="Render procedural stereo walks into OUTDIR in the Flower-Box layout: "
        "img/VIDEO/frame_%05d[R].png, meta/section (every 5th frame from 30), "
        "meta/gt_disparity (uint16, 256*d), videos.txt and calib.yml.")
    p.add_argument("outdir", metavar="OUTDIR", nargs="?", help="dataset directory to write")
    p.add_argument("--videos", default=None, metavar="NAMES",
                   help="comma-separated video names (folder or display names) or 'all' "
                   "(default); --list shows them")
    p.add_argument("--frames", default=None, metavar="N|thesis",
                   help="frames per video at 15 fps (default 90), or 'thesis' for the lengths "
                   "of the Flower-Box videos (137-884); without --videos and --frames all 20 "
                   "videos x 90 frames are rendered, announced with a size and time estimate")
    p.add_argument("--scale", type=float, default=1.0,
                   help="image scale: 1 = 1028x768 as in the thesis (fx 800; default), "
                   "0.5 = 514x384")
    p.add_argument("--seed", type=int, default=0, help="seed (same seed, same bytes)")
    p.add_argument("--raw", action="store_true",
                   help="render unrectified views with lens distortion and a slightly rotated "
                   "right camera; calib.yml holds the true calibration")
    p.add_argument("--supersample", type=positive_int, default=2, metavar="N",
                   help="anti-aliasing: N x N rays per pixel, averaged (default 2; 1 = off); "
                   "ground truth comes from the pixel-centre ray")
    p.add_argument("--list", action="store_true", help="list the videos and exit")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def run(args) -> int:
    from ..sim import SCENES, generate

    if args.list:
        for name, info in SCENES.items():
            print(f"{name:18s} {info.display:18s} {info.thesis_frames:4d}  {info.description}")
        return 0
    if not args.outdir:
        raise BVSError("OUTDIR is required (the dataset directory to write)")
    videos = "all" if args.videos is None else args.videos
    frames = "90" if args.frames is None else args.frames
    _announce(videos, frames, args)
    names = generate(args.outdir, videos=videos, frames=frames, scale=args.scale,
                     seed=args.seed, raw=args.raw, supersample=args.supersample,
                     progress=not args.no_progress)
    print(f"wrote {len(names)} video(s) ({frames} frames each) to {args.outdir}")
    _warn_unlabelled(videos, frames)
    return 0


def _warn_unlabelled(videos: str, frames: str) -> None:
    """A sample without a single labelled frame cannot be evaluated: say so now, not at
    ``bvs eval``'s "no labels for video"."""
    from ..sim import SCENES
    from ..sim.writer import frame_counts, parse_videos

    counts = frame_counts(parse_videos(videos), frames)
    if not any(SCENES[name].guidance or n > 30 for name, n in counts.items()):
        logging.getLogger("bvs.sim").warning(
            "no frame is labelled (labels are written for frames 30, 35, ...), so `bvs eval` "
            "cannot use this sample; render --frames 31 or more to evaluate it")


def _announce(videos: str, frames: str, args: argparse.Namespace) -> None:
    """Warn before a big render: the default (20 videos x 90 frames) or >= 1000 frames."""
    from ..sim.estimate import BIG_RENDER_FRAMES, estimate
    from ..sim.writer import frame_counts, parse_videos

    names = parse_videos(videos)
    total = sum(frame_counts(names, frames).values())
    defaulted = args.videos is None and args.frames is None
    if not defaulted and total < BIG_RENDER_FRAMES:
        return
    est = estimate(total, args.scale, args.supersample, args.raw)
    what = (f"no --videos/--frames given: rendering all {len(names)} videos x {frames} "
            "frames" if defaulted else f"rendering {len(names)} video(s)")
    logging.getLogger("bvs.sim").warning(
        "%s = %s (rough, 2-core figures); for a quick look use e.g. --videos sidewalk "
        "--frames 90 --scale 0.5", what, est.text())
