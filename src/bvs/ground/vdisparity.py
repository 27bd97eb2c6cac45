"""``vdisparity``: the ground profile in the v-disparity image (Labayrade, Aubert and
Tarel 2002).

R. Labayrade, D. Aubert, J.-P. Tarel, "Real time obstacle detection in stereovision on
non flat road geometry through 'v-disparity' representation", IEEE Intelligent Vehicle
Symposium 2002. Each image row ``v`` is turned into a histogram of its disparities; in
this *v-disparity image* the ground is a slanted line ``d = a·v + b`` (a plane seen by a
camera without roll) and upright obstacles are vertical segments. As in the paper the
v-disparity image is binarised (cells with at least ``min_votes`` pixels) and the ground
profile is the strongest line found by a Hough transform, restricted here to the
ground-like slopes ``a`` in ``[min_slope, max_slope]`` (disparity per row; 0 is the
vertical of an obstacle) so that a large obstacle cannot be taken for the ground. The
score of a pixel is its distance ``|d - (a·v + b)|`` to the profile in disparity pixels
(invalid disparities: ``+inf``); pixels within ``threshold`` are accessible. Single line
only: the paper's piecewise profile for non-flat roads is not implemented.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..parameters import Param, ParamSet
from .registry import Detector, Output, register

__all__ = ["PARAMETERS", "ground_profile", "v_disparity"]

PARAMETERS = ParamSet("vdisparity parameter", (
    Param("threshold", float, 3.0, "accessible within this many disparity px of the profile",
          low=0.0),
    Param("bin", float, 1.0, "disparity bin width of the v-disparity image, px", low=0.01),
    Param("min_votes", int, 3, "a v-disparity cell with fewer pixels is empty", low=1),
    Param("min_slope", float, 0.02, "smallest ground slope, disparity px per row", low=0.0),
    Param("max_slope", float, 1.0, "largest ground slope, disparity px per row", low=0.0),
    Param("slopes", int, 100, "slope steps of the Hough transform", low=2),
))


def v_disparity(disparity: np.ndarray, bin: float = 1.0) -> np.ndarray:
    """The v-disparity image: per row, the count of pixels in each disparity bin.

    Returns an ``(H, n_bins)`` int array; bin ``k`` holds ``k·bin <= d < (k+1)·bin``.

    Examples
    --------
    >>> v_disparity(np.array([[0.5, 1.5, -1.0], [1.2, 1.7, 2.0]]), 1.0).tolist()
    [[1, 1, 0], [0, 2, 1]]
    """
    d = np.asarray(disparity, dtype=np.float64)
    h = d.shape[0]
    ok = np.isfinite(d) & (d >= 0)
    k = np.floor(np.where(ok, d, 0) / bin).astype(np.int64)
    n = int(k[ok].max()) + 1 if ok.any() else 1
    rows = np.broadcast_to(np.arange(h)[:, None], d.shape)
    return np.bincount((rows * n + k)[ok], minlength=h * n).reshape(h, n)


def ground_profile(vdisp: np.ndarray, bin: float = 1.0, min_votes: int = 3,
                   min_slope: float = 0.02, max_slope: float = 1.0, slopes: int = 100
                   ) -> tuple[float, float]:
    """The ground line ``d = a·v + b`` of a v-disparity image by a Hough transform.

    Every cell with ``>= min_votes`` pixels votes once (the paper's binarised image) for
    each slope ``a`` of ``slopes`` steps in ``[min_slope, max_slope]`` and the intercept
    ``b = d - a·v`` (binned at ``bin``); the cell of most votes wins, then ``b`` is the
    mean intercept of its voters. ``(nan, nan)`` when no cell votes.

    Examples
    --------
    >>> v = np.arange(100)
    >>> vd = v_disparity(np.tile((0.3 * v + 2)[:, None], (1, 8)))
    >>> a, b = ground_profile(vd)
    >>> round(a, 2), abs(b - 2) < 1
    (0.3, True)
    """
    rows, cols = np.nonzero(np.asarray(vdisp) >= min_votes)
    if rows.size == 0:
        return float("nan"), float("nan")
    d = (cols + 0.5) * bin
    a_grid = np.linspace(min_slope, max_slope, slopes)
    b = d[None, :] - a_grid[:, None] * rows[None, :]          # (slopes, cells)
    lo = float(b.min())
    idx = np.floor((b - lo) / bin).astype(np.int64)
    nb = int(idx.max()) + 1
    acc = np.zeros((slopes, nb), np.int64)
    np.add.at(acc, (np.repeat(np.arange(slopes), rows.size), idx.ravel()), 1)
    i, j = np.unravel_index(int(np.argmax(acc)), acc.shape)
    voters = idx[i] == j
    return float(a_grid[i]), float(b[i][voters].mean())


def _score(disparity: np.ndarray, p: dict[str, Any], *, image=None, camera=None,
           state=None) -> Output:
    d = np.asarray(disparity, dtype=np.float64)
    a, b = ground_profile(v_disparity(d, p["bin"]), p["bin"], p["min_votes"],
                          p["min_slope"], p["max_slope"], p["slopes"])
    ok = np.isfinite(d) & (d >= 0)
    if not np.isfinite(a):
        return Output(pixels=np.full(d.shape, np.inf), extra=(a, b))
    v = np.arange(d.shape[0], dtype=np.float64)[:, None]
    score = np.where(ok, np.abs(d - (a * v + b)), np.inf)
    return Output(pixels=score, extra=(a, b))


VDISPARITY = register(Detector(
    "vdisparity", PARAMETERS, _score, "threshold",
    summary="Hough line of the ground profile in the v-disparity image; score = distance "
    "to it in disparity px",
    reference="Labayrade, Aubert, Tarel, IEEE IV 2002"))
