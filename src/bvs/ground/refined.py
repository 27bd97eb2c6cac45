"""``refined``: the thesis detector with least-squares window gradients on a finer grid,
a magnitude check against the frame's ground and a noise-adaptive threshold (this
project; what each step gave is measured in docs/ground.md).

Steps, all at cell level after two passes over the map:

1. **Cells and windows.** The map is cut into cells (``cell`` px; by default the image
   width / 32, i.e. 16 px at 514x384 and 32 px at 1028x768, grid anchored at the
   bottom-left corner like the thesis' blocks). Every cell gets the disparity gradient
   ``g`` of the window of ``(2·radius + 1)²`` cells around it: a least-squares plane
   ``d = c + gx·x + gy·y`` over the *valid* pixels only (holes weigh nothing; the sums
   come from ``sub``-pixel sub-cells, two area resizes of the map).
2. **Score.** The thesis' angle deviation ``|θ - π/2|`` of ``g`` (``score = "angle"``),
   and at least ``magnitude·|ln(|g| / |g0|)|``, with ``|g0|`` the median gradient
   magnitude of the bottom ``prior_rows`` cell rows (where the thesis assumes the ground):
   a fronto-parallel face (``g ≈ 0``) is refused however its noisy angle falls.
   Windows with fewer than ``min_valid_fraction`` valid pixels score ``+inf``.
3. **Noise-adaptive threshold.** The score is divided by ``noise_floor`` plus the median
   score of the bottom rows (at most ``max_spread``), so ``threshold`` is in units of the
   frame's own scatter on the ground: strict on clean disparities, lenient on noisy ones.
   **Ground check:** unless the bottom ``ground_rows`` slope like ground
   (:func:`ground_visible`), nothing is accessible, so that a wall filling the view does
   not set the scale of its own scatter. Optionally (``plane``) also the cell's distance
   to the frame's ground plane in disparity space, in σ (:func:`plane_residual`).
4. **Upward search** from the bottom cell row as in thesis 4.1.4: the critical value of a
   cell is the running maximum of the score up its column; with ``tolerate`` = 1 a cell
   blocks only together with the cell above it.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..parameters import Param, ParamSet
from .gradient import block_grid
from .registry import BlockScore, Detector, Output, register

__all__ = ["PARAMETERS", "cell_moments", "window_gradients"]

PARAMETERS = ParamSet("refined parameter", (
    Param("threshold", float, 1.5, "accessible while the score stays at most this (in units "
          "of the bottom rows' spread, see noise_floor)", low=0.0),
    Param("cell", int, 0, "cell edge in pixels (the output resolution); 0: the image width "
          "/ 32 in multiples of 4 (16 at 514 px, 32 at 1028 px)", low=0),
    Param("radius", int, 2, "window = (2·radius + 1)² cells around each cell", low=0),
    Param("min_valid_fraction", float, 0.3, "windows with fewer valid disparities are "
          "obstacles", low=0.0, high=1.0),
    Param("prior_rows", int, 2, "bottom cell rows the ground gradient is taken from", low=1),
    Param("fine_radius", int, -1, "also a window of this radius (-1: off), its score "
          "times fine_weight", low=-1),
    Param("fine_weight", float, 0.5, "weight of the fine window's score", low=0.0),
    Param("noise_floor", float, 0.2, "> 0: divide the score by this plus the median score "
          "of the bottom prior_rows (a noise-adaptive threshold)", low=0.0),
    Param("plane", float, 0.3, "> 0: also this times the cell's distance to the frame's "
          "ground plane in disparity space, in σ (0: off)", low=0.0),
    Param("tolerate", int, 1, "a cell blocks the column only when the next this many "
          "cells above it score as high (0: the thesis' search)", low=0),
    Param("ground_sigmas", float, 0.5, "the bottom rows must slope like ground by this many "
          "robust σ, else nothing is accessible (0: off)", low=0.0),
    Param("ground_rows", int, 4, "bottom cell rows of the ground_sigmas check", low=1),
    Param("max_spread", float, 0.5, "the bottom rows' spread counts up to this (ELAS: median "
          "0.12, 95th percentile 0.43 on the tuning walks)", low=0.0),
    Param("score", str, "angle", "angle: the thesis' |θ - π/2|; vector: |g - g0|/|g0|"),
    Param("magnitude", float, 0.6, "with score=angle: also max(…, magnitude·|ln(|g|/|g0|)|) "
          "(0: off)", low=0.0),
))

_MOMENTS = ("n", "x", "y", "xx", "yy", "xy", "d", "xd", "yd")


def cell_moments(disparity: np.ndarray, cell: int, sub: int = 4) -> dict[str, np.ndarray]:
    """Per-cell sums over the valid pixels: ``n, Σx, Σy, Σx², Σy², Σxy, Σd, Σxd, Σyd``,
    with ``x, y`` the pixel offsets inside the cell; each ``(ny, nx)`` float64.

    The map is first reduced to ``sub``-pixel sub-cells (valid count and mean disparity,
    two area resizes); each sub-cell then stands at its centre. This is the pixel-exact
    least-squares sum for a plane when the valid pixels of a sub-cell are centred in it,
    and costs two passes over the map instead of nine.
    """
    import cv2

    d = np.asarray(disparity)
    c = int(cell)
    s = int(sub) if c % int(sub) == 0 else 1
    r0, ny, nx = block_grid(d.shape, c)
    crop = d[r0:, : nx * c]
    if crop.dtype != np.float32:
        crop = crop.astype(np.float32)
    size = (nx * c // s, ny * c // s)
    # valid = finite and >= 0 (ELAS: -10); cv2's thresholds are one SIMD pass each
    vf = cv2.threshold(crop, -1e-30, 1.0, cv2.THRESH_BINARY)[1]
    dz = cv2.threshold(crop, -1e-30, 0.0, cv2.THRESH_TOZERO)[1]
    frac = cv2.resize(vf, size, interpolation=cv2.INTER_AREA).astype(np.float64)
    dsum = cv2.resize(dz, size, interpolation=cv2.INTER_AREA).astype(np.float64)
    if not np.isfinite(dsum).all():                  # +inf disparities: invalid too
        ok = np.isfinite(crop) & (crop >= 0)
        vf = ok.astype(np.float32)
        frac = cv2.resize(vf, size, interpolation=cv2.INTER_AREA).astype(np.float64)
        dsum = cv2.resize(np.where(ok, crop, np.float32(0)), size,
                          interpolation=cv2.INTER_AREA).astype(np.float64)
    cnt = frac * (s * s)
    k = c // s
    xs = (np.arange(k) + 0.5) * s - 0.5             # sub-cell centres inside a cell
    gx = np.tile(xs, nx)[None, :]                   # each sub-cell's offset in its cell
    gy = np.tile(xs, ny)[:, None]
    w = cnt
    wd = dsum * float(s * s)                        # Σd of the sub-cell

    def cells(a: np.ndarray) -> np.ndarray:         # sums over the k x k sub-cells
        return cv2.resize(a, (nx, ny), interpolation=cv2.INTER_AREA) * float(k * k)

    wx, wy = w * gx, w * gy
    return {"n": cells(w), "x": cells(wx), "y": cells(wy), "xx": cells(wx * gx),
            "yy": cells(wy * gy), "xy": cells(wx * gy), "d": cells(wd),
            "xd": cells(wd * gx), "yd": cells(wd * gy)}


def window_gradients(m: dict[str, np.ndarray], cell: int, radius: int
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Least-squares ``gx, gy`` (disparity per pixel) of the window of ``(2r + 1)²`` cells
    around every cell (clipped at the borders), and the window's valid fraction."""
    import cv2

    # Window sums as separable correlations (zero outside the map): with the cell offsets
    # ox = dx·cell, oy = dy·cell of the window's cells, e.g. Σ(x + ox)·n = B(Σx) + cell·Kx(n)
    # where B sums the window and Kx weighs column dx by dx.
    r = int(radius)
    one = np.ones(2 * r + 1)
    lin = np.arange(-r, r + 1, dtype=np.float64)

    def corr(a: np.ndarray, kx: np.ndarray, ky: np.ndarray) -> np.ndarray:
        return cv2.sepFilter2D(a, cv2.CV_64F, kx, ky, borderType=cv2.BORDER_CONSTANT)

    def box(a: np.ndarray) -> np.ndarray:
        return corr(a, one, one)

    c = float(cell)
    n = m["n"]
    acc = {
        "n": box(n),
        "x": box(m["x"]) + c * corr(n, lin, one),
        "y": box(m["y"]) + c * corr(n, one, lin),
        "xx": box(m["xx"]) + 2 * c * corr(m["x"], lin, one) + c * c * corr(n, lin * lin, one),
        "yy": box(m["yy"]) + 2 * c * corr(m["y"], one, lin) + c * c * corr(n, one, lin * lin),
        "xy": box(m["xy"]) + c * corr(m["y"], lin, one) + c * corr(m["x"], one, lin)
        + c * c * corr(n, lin, lin),
        "d": box(m["d"]),
        "xd": box(m["xd"]) + c * corr(m["d"], lin, one),
        "yd": box(m["yd"]) + c * corr(m["d"], one, lin),
    }
    area = box(np.ones(n.shape))
    n = np.maximum(acc["n"], 1.0)
    mx, my, md = acc["x"] / n, acc["y"] / n, acc["d"] / n
    cxx = acc["xx"] / n - mx * mx
    cyy = acc["yy"] / n - my * my
    cxy = acc["xy"] / n - mx * my
    cxd = acc["xd"] / n - mx * md
    cyd = acc["yd"] / n - my * md
    det = cxx * cyy - cxy * cxy
    with np.errstate(invalid="ignore", divide="ignore"):
        gx = (cyy * cxd - cxy * cyd) / det
        gy = (cxx * cyd - cxy * cxd) / det
    bad = ~(det > 1e-9)
    gx[bad] = np.nan
    gy[bad] = np.nan
    return gx, gy, acc["n"] / (area * cell * cell)


def cell_size(width: int, cell: int = 0) -> int:
    """``cell``, or for 0 the image width / 32 rounded to a multiple of 4 (at least 4).

    Examples
    --------
    >>> cell_size(514), cell_size(1028), cell_size(1028, 8)
    (16, 32, 8)
    """
    return int(cell) if cell > 0 else max(4, 4 * int(round(width / 128)))


def _prior(values: np.ndarray, ok: np.ndarray, rows: int) -> float:
    sl = slice(max(0, values.shape[0] - rows), None)
    sel = ok[sl]
    return float(np.median(values[sl][sel])) if sel.any() else float("nan")


def ground_visible(gy: np.ndarray, ok: np.ndarray, rows: int, sigmas: float = 1.0) -> bool:
    """Whether the bottom ``rows`` cell rows look like ground: their median ``gy``
    (disparity growing downward) is positive and above ``sigmas`` robust standard
    deviations of it. A wall or a close obstacle filling the bottom fails (its median
    ``gy`` is noise around 0); then nothing is accessible.

    Examples
    --------
    >>> ok = np.ones((3, 4), bool)
    >>> ground_visible(np.full((3, 4), 0.08), ok, 2), ground_visible(np.zeros((3, 4)), ok, 2)
    (True, False)
    """
    sl = slice(max(0, gy.shape[0] - rows), None)
    v = gy[sl][ok[sl]]
    if v.size == 0:
        return False
    med = float(np.median(v))
    return med > 0 and med > sigmas * 1.4826 * float(np.median(np.abs(v - med)))


def _window_score(m: dict[str, np.ndarray], c: int, r: int, p: dict[str, Any]) -> np.ndarray:
    gx, gy, frac = window_gradients(m, c, r)
    ok = (frac >= p["min_valid_fraction"]) & np.isfinite(gx) & np.isfinite(gy)
    if p["ground_sigmas"] > 0 and not ground_visible(gy, ok, p["ground_rows"],
                                                      p["ground_sigmas"]):
        return np.full(gx.shape, np.inf)
    if p["score"] == "angle":
        theta = np.arctan2(gy, gx)
        theta = np.where(theta < 0, theta + np.pi, theta)
        s = np.abs(theta - np.pi / 2)
        if p["magnitude"] > 0:
            mag = np.hypot(gx, gy)
            g0 = _prior(mag, ok, p["prior_rows"])
            if g0 > 1e-6:
                with np.errstate(divide="ignore", invalid="ignore"):
                    s = np.maximum(s, p["magnitude"] * np.abs(np.log(mag / g0)))
    elif p["score"] == "vector":
        g0x, g0y = _prior(gx, ok, p["prior_rows"]), _prior(gy, ok, p["prior_rows"])
        norm = np.hypot(g0x, g0y)
        if not (norm > 1e-6) or not g0y > 0:     # no ground at the bottom: nothing accessible
            return np.full(gx.shape, np.inf)
        s = np.hypot(gx - g0x, gy - g0y) / norm
    else:
        raise ValueError(f"refined: score must be 'vector' or 'angle', got {p['score']!r}")
    return np.where(ok & ~np.isnan(s), s, np.inf)


def cell_scores(disparity: np.ndarray, p: dict[str, Any]) -> np.ndarray:
    """Per-cell score before the upward search (``+inf``: rejected)."""
    c = cell_size(disparity.shape[1], p["cell"])
    m = cell_moments(disparity, c)
    s = _window_score(m, c, p["radius"], p)
    if p["fine_radius"] >= 0 and p["fine_weight"] > 0:     # a second, smaller window
        s = np.maximum(s, p["fine_weight"] * _window_score(m, c, p["fine_radius"], p))
    if p["noise_floor"] > 0:     # in units of the bottom rows' own spread (+ a floor)
        spread = _prior(s, np.isfinite(s), p["prior_rows"])
        spread = min(spread, p["max_spread"]) if np.isfinite(spread) else 0.0
        s = s / (p["noise_floor"] + spread)
    if p["plane"] > 0:
        s = np.maximum(s, p["plane"] * plane_residual(m, c, disparity.shape, p))
    return s


def plane_residual(m: dict[str, np.ndarray], c: int, shape: tuple[int, int],
                   p: dict[str, Any]) -> np.ndarray:
    """Per cell, ``|d̄ - (a·u + b·v + e)| / σ``: the cell's mean disparity against the
    ground plane of the frame in disparity space (a 3D plane is one there), fitted by
    iteratively reweighted least squares from the bottom ``prior_rows`` (the ground
    assumption), with inliers within 3σ, σ = 1.4826·MAD of the inlier residuals + 0.1 px.
    Cells without valid pixels: ``+inf``."""
    r0, ny, nx = block_grid(shape, c)
    n = m["n"]
    ok = n > 0
    with np.errstate(invalid="ignore", divide="ignore"):
        md = m["d"] / n
        u = m["x"] / n + (np.arange(nx) * c)[None, :]
        v = m["y"] / n + (r0 + np.arange(ny) * c)[:, None]
    use = ok.copy()
    use[: max(0, ny - p["prior_rows"])] = False
    coef = np.zeros(3)
    sigma = np.inf
    for _ in range(4):
        if use.sum() < 3:
            return np.where(ok, np.inf, np.inf)
        a = np.column_stack((u[use], v[use], np.ones(int(use.sum()))))
        coef = np.linalg.lstsq(a * np.sqrt(n[use])[:, None], md[use] * np.sqrt(n[use]),
                               rcond=None)[0]
        res = np.where(ok, md - (coef[0] * u + coef[1] * v + coef[2]), np.inf)
        sigma = 1.4826 * float(np.median(np.abs(res[use] - np.median(res[use])))) + 0.1
        use = ok & (np.abs(res) <= 3 * sigma)
    return np.where(ok, np.abs(res) / sigma, np.inf)


def _score(disparity: np.ndarray, p: dict[str, Any], *, image=None, camera=None,
           state=None) -> Output:
    d = np.asarray(disparity)
    s = cell_scores(d, p)
    for _ in range(p["tolerate"]):   # a cell blocks only with the cell above it
        s = np.minimum(s, np.vstack((s[:1], s[:-1])))
    crit = np.maximum.accumulate(s[::-1], axis=0)[::-1]
    c = cell_size(d.shape[1], p["cell"])
    return Output(blocks=BlockScore(crit, c, (int(d.shape[0]), int(d.shape[1]))),
                  extra=s)


REFINED = register(Detector(
    "refined", PARAMETERS, _score, "threshold",
    summary="least-squares window gradients on width/32 cells, magnitude and ground-plane "
    "checks, noise-adaptive threshold, upward search (this project)",
    reference="this project, docs/ground.md"))
