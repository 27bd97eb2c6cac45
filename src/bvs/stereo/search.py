"""How many disparities a pair needs: a quick estimate to check a matcher's search range.

OpenCV's matchers search ``minDisparity .. minDisparity + numDisparities - 1`` only; a
pair with larger disparities comes out wrong without any error (the default 64 ruins
the full-size Middlebury cones, whose disparities reach about 105). The estimate: SGBM
3-way on the pair downscaled to at most :data:`ESTIMATE_WIDTH` pixels wide, searching a
third of that width (the largest disparity a usable stereo pair has, by the usual rule
of thumb), then the 99th percentile of its valid disparities scaled back to full size.
It takes a few milliseconds and errs high by about one downscaled pixel.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from .matchers import match, to_gray

__all__ = ["ESTIMATE_WIDTH", "estimate_max_disparity", "search_range_warning"]

ESTIMATE_WIDTH = 320


def estimate_max_disparity(left: np.ndarray, right: np.ndarray) -> float | None:
    """The largest disparity (px, full size) the pair shows, or None when the quick
    match finds too little texture to tell.

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> right = (rng.random((120, 400)) * 255).astype(np.uint8)
    >>> left = np.roll(right, 90, axis=1)          # true disparity 90
    >>> 85 <= estimate_max_disparity(left, right) <= 100
    True
    """
    gl, gr = to_gray(left, "left image"), to_gray(right, "right image")
    h, w = gl.shape
    s = min(1.0, ESTIMATE_WIDTH / w)
    if s < 1.0:
        size = (max(1, round(w * s)), max(1, round(h * s)))
        gl = cv2.resize(gl, size, interpolation=cv2.INTER_AREA)
        gr = cv2.resize(gr, size, interpolation=cv2.INTER_AREA)
    sw = gl.shape[1]
    nd = 16 * max(1, math.ceil(sw / 3 / 16))
    if sw <= nd + 8 or gl.shape[0] < 8:
        return None
    textured = np.abs(cv2.Sobel(gl, cv2.CV_16S, 1, 0, ksize=3)) >= 16
    d = match(gl, gr, "sgbm3way", numDisparities=nd, blockSize=5)
    valid = d[(d >= 0) & textured]    # untextured pixels say nothing about the range
    if valid.size < 0.05 * d.size:
        return None
    return float(np.percentile(valid, 99)) / s


def search_range_warning(left: np.ndarray, right: np.ndarray, min_disparity: int,
                         num_disparities: int, section: str = "sgbm") -> str | None:
    """A one-line warning when ``numDisparities`` stops short of the estimated largest
    disparity of the pair, else None."""
    top = estimate_max_disparity(left, right)
    last = min_disparity + num_disparities - 1
    if top is None or top <= last:
        return None
    need = 16 * math.ceil((math.ceil(top) + 1 - min_disparity) / 16)
    return (f"numDisparities={num_disparities} searches disparities {min_disparity}.."
            f"{last}, but this pair has disparities up to about {top:.0f} (quick estimate); "
            f"set {section}.numDisparities={need} or more")
