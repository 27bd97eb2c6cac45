"""``bvs label DATASET``: label accessible sections in the browser (thesis 4.2.2)."""

from __future__ import annotations

import argparse
import signal
import webbrowser

from ..text import plural
from .common import non_negative_int, positive_int


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "label", help="label accessible sections in a browser",
        description="Serve the labelling tool on a loopback address. Click include/exclude "
                    "polygons per frame; saving writes meta/section/VIDEO/frame_%05d.png "
                    "(only the part connected to the bottom border) and the polygons as "
                    "frame_%05d.json beside it, as one unit. The printed URL carries a "
                    "per-session token (#token=...): only a page opened with it can read or "
                    "change labels. See docs/label.md for the keyboard shortcuts.")
    p.add_argument("dataset", metavar="DATASET", help="dataset folder (img/VIDEO/frame_%%05d.png)")
    p.add_argument("--port", type=int, default=0, help="TCP port (default 0: pick a free one)")
    p.add_argument("--host", default="127.0.0.1",
                   help="address to bind (default 127.0.0.1); loopback only unless "
                        "--allow-remote")
    p.add_argument("--allow-remote", action="store_true",
                   help="allow a --host that is not a loopback address (logs a warning: "
                        "anyone who can reach it and has the token URL can edit labels)")
    p.add_argument("--start", type=non_negative_int, default=30,
                   help="first frame to label (default 30)")
    p.add_argument("--step", type=positive_int, default=5,
                   help="label every STEP-th frame (default 5)")
    p.add_argument("--no-browser", action="store_true", help="do not open a browser")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ..errors import BVSError
    from ..label import serve

    server = serve(args.dataset, port=args.port, host=args.host, start=args.start,
                   step=args.step, allow_remote=args.allow_remote)
    prog = server.progress()
    if not server.frames:
        server.shutdown()
        raise BVSError(f"{args.dataset}: no frames to label (start {args.start}, "
                       f"step {args.step})")
    # SIGTERM stops the tool like Ctrl-C (saves are atomic, nothing is lost); Ctrl-C may
    # come as soon as the URL is out: be inside the try before printing it.
    previous = signal.signal(signal.SIGTERM, _interrupt)
    try:
        print(f"bvs label: {prog['labelled']}/{prog['total']} frames labelled in "
              f"{plural(len(prog['videos']), 'video')}", flush=True)
        print(f"bvs label: serving {server.url}  (Ctrl-C to stop; the URL carries this "
              "session's token)", flush=True)
        if not args.no_browser:
            webbrowser.open(server.url)
        server.wait()
    except KeyboardInterrupt:
        print("bvs label: stopped", flush=True)
    finally:
        signal.signal(signal.SIGTERM, previous)
        server.shutdown()
    return 0


def _interrupt(signum, frame) -> None:
    raise KeyboardInterrupt
