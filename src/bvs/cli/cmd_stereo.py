"""``bvs stereo LEFT RIGHT -o OUT``: disparity maps of one rectified pair.

ELAS (``--method elas``, the default) or OpenCV's matchers (``sgbm``, ``sgbm3way``,
``bm`` through :func:`bvs.stereo.match_pair`). Writes ``OUT.npz`` with float32 ``D1``
(left) and ``D2`` (right) maps, invalid = -10, or a colour-mapped PNG of ``D1``.
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

from ..errors import BVSError
from ..ground.visualise import colour_disparity

METHODS = ("elas", "sgbm", "sgbm3way", "bm")


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "stereo", help="disparity maps of a rectified stereo pair (ELAS, SGBM, BM)",
        description="Computes the left (D1) and right (D2) disparity maps of a rectified "
        "pair and writes them to OUT: an .npz with float32 D1/D2 (invalid = -10) or a "
        "colour-mapped .png of D1. Prints the time taken.")
    p.add_argument("left", metavar="LEFT", help="left image file")
    p.add_argument("right", metavar="RIGHT", help="right image file")
    p.add_argument("--method", choices=METHODS, default="elas",
                   help="matcher (default elas; sgbm/sgbm3way/bm are OpenCV's)")
    p.add_argument("--preset", choices=("robotics", "middlebury", "thesis"),
                   default="robotics", help="ELAS parameter preset (default robotics)")
    p.add_argument("--set", dest="assignments", action="append", default=[],
                   metavar="PARAM=VALUE",
                   help="a matcher parameter (repeatable), e.g. disp_max=128 for ELAS or "
                   "numDisparities=128 for SGBM")
    p.add_argument("-o", "--out", required=True, metavar="OUT", help="output .npz or .png")
    p.set_defaults(func=_run)


def _parse(assignments: list[str]) -> dict[str, object]:
    out: dict[str, object] = {}
    for text in assignments:
        name, sep, value = text.partition("=")
        if not sep or not name.strip():
            raise BVSError(f"--set {text!r}: expected PARAM=VALUE")
        value = value.strip()
        for kind in (int, float):
            try:
                out[name.strip()] = kind(value)
                break
            except ValueError:
                continue
        else:
            out[name.strip()] = value
    return out


def _read(path: str, what: str, grey: bool) -> np.ndarray:
    import cv2

    if not os.path.isfile(path):
        raise BVSError(f"{what} image {path!r} does not exist")
    img = cv2.imread(path, cv2.IMREAD_GRAYSCALE if grey else cv2.IMREAD_UNCHANGED)
    if img is None:
        raise BVSError(f"{what} image {path!r} cannot be read as an image")
    if img.dtype != np.uint8:
        img = (img >> 8).astype(np.uint8) if img.dtype == np.uint16 else \
            np.clip(img, 0, 255).astype(np.uint8)
    return img


def _run(args: argparse.Namespace) -> int:
    import cv2

    out = args.out
    ext = os.path.splitext(out)[1].lower()
    if ext not in (".npz", ".png"):
        raise BVSError(f"-o {out!r}: the output must end in .npz or .png")
    parent = os.path.dirname(os.path.abspath(out))
    if not os.path.isdir(parent):
        raise BVSError(f"-o {out!r}: directory {parent!r} does not exist")
    grey = args.method in ("elas", "bm")
    left = _read(args.left, "LEFT", grey)
    right = _read(args.right, "RIGHT", grey)
    if left.shape != right.shape:
        raise BVSError(f"LEFT {args.left!r} is {left.shape[1]}x{left.shape[0]} but RIGHT "
                       f"{args.right!r} is {right.shape[1]}x{right.shape[0]}: a rectified "
                       "pair has equal sizes")
    params = _parse(args.assignments)
    t0 = time.perf_counter()
    if args.method == "elas":
        from .. import elas

        try:
            d1, d2 = elas.match(left, right, args.preset, **params)
        except ValueError as exc:
            raise BVSError(f"elas: {exc}") from None
        label = f"elas ({args.preset})"
        dmax = elas.resolve_params(args.preset, **params).disp_max
    else:
        from .. import stereo

        d1, d2 = stereo.match_pair(left, right, args.method, **params)
        label = args.method
        dmax = None
    ms = (time.perf_counter() - t0) * 1e3
    if ext == ".npz":
        np.savez_compressed(out, D1=d1.astype(np.float32), D2=d2.astype(np.float32))
    elif not cv2.imwrite(out, colour_disparity(d1, dmax)):
        raise BVSError(f"-o {out!r}: cannot write the PNG")
    h, w = left.shape[:2]
    print(f"{label}: {w}x{h} in {ms:.0f} ms, density {100 * float((d1 >= 0).mean()):.1f} % "
          f"-> {out}")
    return 0
