"""``bvs stereo LEFT RIGHT -o OUT``: disparity maps of one rectified pair.

Any matcher of the stereo registry (:mod:`bvs.stereo.registry`): ELAS (``--method
elas``, the default, with the thesis settings as its default preset, like the StereoELAS
module and ``bvs eval``) or OpenCV's. ``--set SECTION.NAME=VALUE`` sets a parameter in
the config's grammar (``elas.disp_max=128``, ``sgbm.numDisparities=128``). Writes
``OUT.npz`` with float32 ``D1`` (left) and ``D2`` (right) maps, invalid = -10, or a
colour-mapped PNG of ``D1`` with a colour bar.
"""

from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np

from ..config import convert, parse_value
from ..errors import BVSError, ConfigError
from .lazy import Choices, Help, HelpFormatter


def _range(text: str) -> tuple[float, float]:
    """``--range LO,HI`` through the config's value parser."""
    try:
        lo, hi = convert(parse_value(text, "--range"), list[float], "--range")
    except (ConfigError, ValueError):
        raise argparse.ArgumentTypeError(f"expected LO,HI (two numbers), got {text!r}") from None
    if not lo < hi:
        raise argparse.ArgumentTypeError(f"LO must be below HI, got {text!r}")
    return lo, hi


def _registry():
    from ..stereo import registry  # imports ELAS (numba): only when its data is used

    return registry


def _method_help() -> str:
    registry = _registry()
    return "matcher (default elas). " + "; ".join(f"{n}: {registry.get(n).doc}"
                                                  for n in registry.names())


def _preset_help() -> str:
    elas = _registry().get("elas")
    presets = "; ".join(f"{k}: {v}" for k, v in elas.presets.items())
    return (f"ELAS parameter preset (default {elas.default_preset}, as the StereoELAS "
            f"module and bvs eval). {presets}")


def _set_help() -> str:
    sections = ", ".join(f"{s}.NAME" for s in _registry().sections())
    return (f"a matcher parameter ({sections}; repeatable), in the config syntax, e.g. "
            "elas.disp_max=128 or sgbm.numDisparities=128")


def register(subparsers) -> None:
    # The registry's names, presets and sections are read when used (lazy.Choices) or
    # shown (lazy.Help): building the parser imports no matcher.
    p = subparsers.add_parser(
        "stereo", help="disparity maps of a rectified stereo pair (ELAS, SGBM, BM)",
        formatter_class=HelpFormatter,
        description="Computes the left (D1) and right (D2) disparity maps of a rectified "
        "pair and writes them to OUT: an .npz with float32 D1/D2 (invalid = -10) or a "
        "colour-mapped .png of D1 with a colour bar. Prints the matching time (the "
        "matcher alone, without reading and writing files).")
    p.add_argument("left", metavar="LEFT", help="left image file")
    p.add_argument("right", metavar="RIGHT", help="right image file")
    p.add_argument("--method", choices=Choices(lambda: _registry().names()), default="elas",
                   metavar="METHOD", help=Help("matcher (default elas)", _method_help))
    p.add_argument("--preset", choices=Choices(lambda: tuple(_registry().get("elas").presets)),
                   default=None, metavar="PRESET",
                   help=Help("ELAS parameter preset", _preset_help))
    p.add_argument("--set", dest="assignments", action="append", default=[],
                   metavar="SECTION.NAME=VALUE",
                   help=Help("a matcher parameter (repeatable), in the config syntax",
                             _set_help))
    p.add_argument("--range", type=_range, default=None, metavar="LO,HI",
                   help="disparities mapped to the PNG's colour range (default: the valid "
                   "range of the map)")
    p.add_argument("-o", "--out", required=True, metavar="OUT", help="output .npz or .png")
    p.set_defaults(func=_run)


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


def _warn(text: str) -> None:
    print(f"bvs stereo: warning: {text}", file=sys.stderr)


def _run(args: argparse.Namespace) -> int:
    import cv2

    from ..stereo import colour, search

    method = _registry().get(args.method)
    out = args.out
    ext = os.path.splitext(out)[1].lower()
    if ext not in (".npz", ".png"):
        raise BVSError(f"-o {out!r}: the output must end in .npz or .png")
    parent = os.path.dirname(os.path.abspath(out))
    if not os.path.isdir(parent):
        raise BVSError(f"-o {out!r}: directory {parent!r} does not exist")
    if args.preset is not None and not method.presets:
        raise BVSError(f"--preset is for elas; {method.name} has no presets")
    params = method.parse(args.assignments)
    left = _read(args.left, "LEFT", method.grey)
    right = _read(args.right, "RIGHT", method.grey)
    if left.shape != right.shape:
        raise BVSError(f"LEFT {args.left!r} is {left.shape[1]}x{left.shape[0]} but RIGHT "
                       f"{args.right!r} is {right.shape[1]}x{right.shape[0]}: a rectified "
                       "pair has equal sizes")
    if "numDisparities" in method.params.names():
        full = {**method.params.defaults(), **params}
        warning = search.search_range_warning(left, right, full["minDisparity"],
                                              full["numDisparities"], method.section)
        if warning:
            _warn(f"{method.name}: {warning}")
    compiling = method.compile_pending is not None and method.compile_pending()
    if compiling:
        print(method.compile_message, file=sys.stderr, flush=True)
    preset = method.preset_name(args.preset)
    t0 = time.perf_counter()
    try:
        d1, d2 = method.match_pair(left, right, preset, **params)
    except ValueError as exc:   # ELAS refuses images or parameter combinations
        raise BVSError(f"{method.name}: {exc}") from None
    ms = (time.perf_counter() - t0) * 1e3
    label = f"{method.name} ({preset})" if preset else method.name
    shown = ""
    if ext == ".npz":
        np.savez_compressed(out, D1=d1.astype(np.float32), D2=d2.astype(np.float32))
    else:
        img, (lo, hi) = colour.picture(d1, args.range)
        if not cv2.imwrite(out, img):
            raise BVSError(f"-o {out!r}: cannot write the PNG")
        shown = f", colours {lo:.1f}..{hi:.1f} px"
    h, w = left.shape[:2]
    note = " (including the one-time compile)" if compiling else ""
    print(f"{label}: {w}x{h}, matching time {ms:.0f} ms{note}, density "
          f"{100 * float((d1 >= 0).mean()):.1f} %{shown} -> {out}")
    return 0
