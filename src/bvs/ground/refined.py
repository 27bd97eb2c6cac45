"""``refined``: the thesis detector with least-squares window gradients on a finer grid
and a ground-gradient prior (this project; the measurements are in docs/ground.md).

Steps, all at cell level after a few passes over the map:

1. **Cells and windows.** The map is cut into ``cell``-pixel cells (grid anchored at the
   bottom-left corner, as the thesis' blocks). Every cell gets the disparity gradient of
   the ``(2·radius + 1)²`` cells around it, a least-squares plane ``d = c + gx·x + gy·y``
   over the *valid* pixels of that window (the moments come from per-cell row and column
   profiles, i.e. integral sums; holes weigh nothing instead of biasing a band mean).
2. **Ground prior.** The ground gradient ``g0`` of the frame is the median gradient of the
   bottom ``prior_rows`` cell rows (where the thesis assumes the ground, too).
3. **Score.** ``score = |g - g0| / |g0|``: the relative deviation of the gradient vector
   from the ground's (``score = "vector"``). A fronto-parallel wall (``g ≈ 0``) scores 1
   however noisy, where the thesis' angle of a near-zero gradient is random.
   ``score = "angle"`` uses the thesis' ``|θ - π/2|`` on the window gradients instead.
   Cells with fewer than ``min_valid_fraction`` valid pixels score ``+inf``.
4. **Upward search** from the bottom cell row as in thesis 4.1.4: the critical value of
   a cell is the running maximum of the score up its column.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..parameters import Param, ParamSet
from .gradient import block_grid
from .registry import BlockScore, Detector, Output, register

__all__ = ["PARAMETERS", "cell_moments", "window_gradients"]

PARAMETERS = ParamSet("refined parameter", (
    Param("threshold", float, 0.5, "accessible while the score stays below this", low=0.0),
    Param("cell", int, 16, "cell edge in pixels (the output resolution)", low=2),
    Param("radius", int, 1, "window = (2·radius + 1)² cells around each cell", low=0),
    Param("min_valid_fraction", float, 0.3, "windows with fewer valid disparities are "
          "obstacles", low=0.0, high=1.0),
    Param("prior_rows", int, 2, "bottom cell rows the ground gradient is taken from", low=1),
    Param("score", str, "vector", "vector: |g - g0|/|g0|; angle: the thesis' |θ - π/2|"),
))

_MOMENTS = ("n", "x", "y", "xx", "yy", "xy", "d", "xd", "yd")


def cell_moments(disparity: np.ndarray, cell: int) -> dict[str, np.ndarray]:
    """Per-cell sums over the valid pixels: ``n, Σx, Σy, Σx², Σy², Σxy, Σd, Σxd, Σyd``,
    with ``x, y`` the pixel offsets inside the cell; each ``(ny, nx)`` float64."""
    d = np.asarray(disparity)
    if not np.issubdtype(d.dtype, np.floating):
        d = d.astype(np.float32)
    r0, ny, nx = block_grid(d.shape, cell)
    sub = d[r0:, : nx * cell]
    valid = sub >= 0
    full = bool(valid.all())
    if not full:
        valid &= sub < np.inf
        sub = np.where(valid, sub, np.float32(0))
    c = cell
    xs = np.arange(c, dtype=np.float64)
    col_d = sub.reshape(ny, c, nx * c).sum(axis=1, dtype=np.float64).reshape(ny, nx, c)
    row_d = sub.reshape(ny * c, nx, c).sum(axis=2, dtype=np.float64).reshape(ny, c, nx)
    m = {"d": col_d.sum(axis=2), "xd": col_d @ xs, "yd": np.einsum("icj,c->ij", row_d, xs)}
    if full:
        one = np.ones((ny, nx))
        s, s2 = xs.sum(), (xs * xs).sum()
        m.update(n=one * c * c, x=one * s * c, y=one * s * c, xx=one * s2 * c,
                 yy=one * s2 * c, xy=one * s * s)
        return m
    v = valid.view(np.uint8)
    col_v = v.reshape(ny, c, nx * c).sum(axis=1, dtype=np.int32).reshape(ny, nx, c)
    row_v = v.reshape(ny * c, nx, c).sum(axis=2, dtype=np.int32).reshape(ny, c, nx)
    col_vy = (v.reshape(ny, c, nx * c) * xs.astype(np.float32)[None, :, None]
              ).sum(axis=1).reshape(ny, nx, c)
    m.update(n=col_v.sum(axis=2).astype(np.float64), x=col_v @ xs,
             y=np.einsum("icj,c->ij", row_v, xs), xx=col_v @ (xs * xs),
             yy=np.einsum("icj,c->ij", row_v, xs * xs), xy=col_vy @ xs)
    return m


def window_gradients(m: dict[str, np.ndarray], cell: int, radius: int
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Least-squares ``gx, gy`` (disparity per pixel) of the window of ``(2r + 1)²`` cells
    around every cell (clipped at the borders), and the window's valid fraction."""
    ny, nx = m["n"].shape
    acc = {k: np.zeros((ny, nx)) for k in _MOMENTS}
    area = np.zeros((ny, nx))
    pad = {k: np.pad(m[k], radius) for k in _MOMENTS}
    inside = np.pad(np.ones((ny, nx)), radius)
    for dy in range(-radius, radius + 1):
        for dx in range(-radius, radius + 1):
            sl = (slice(radius + dy, radius + dy + ny), slice(radius + dx, radius + dx + nx))
            ox, oy = dx * cell, dy * cell     # cell origin relative to the centre cell's
            n, sx, sy, sd = pad["n"][sl], pad["x"][sl], pad["y"][sl], pad["d"][sl]
            acc["n"] += n
            acc["x"] += sx + ox * n
            acc["y"] += sy + oy * n
            acc["xx"] += pad["xx"][sl] + 2 * ox * sx + ox * ox * n
            acc["yy"] += pad["yy"][sl] + 2 * oy * sy + oy * oy * n
            acc["xy"] += pad["xy"][sl] + ox * sy + oy * sx + ox * oy * n
            acc["d"] += sd
            acc["xd"] += pad["xd"][sl] + ox * sd
            acc["yd"] += pad["yd"][sl] + oy * sd
            area += inside[sl]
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


def cell_scores(disparity: np.ndarray, p: dict[str, Any]) -> np.ndarray:
    """Per-cell score before the upward search (``+inf``: rejected)."""
    c, r = p["cell"], p["radius"]
    gx, gy, frac = window_gradients(cell_moments(disparity, c), c, r)
    ok = (frac >= p["min_valid_fraction"]) & np.isfinite(gx) & np.isfinite(gy)
    if p["score"] == "angle":
        theta = np.arctan2(gy, gx)
        theta = np.where(theta < 0, theta + np.pi, theta)
        s = np.abs(theta - np.pi / 2)
    elif p["score"] == "vector":
        rows = slice(max(0, gx.shape[0] - p["prior_rows"]), None)
        sel = ok[rows]
        if sel.any():
            g0x, g0y = float(np.median(gx[rows][sel])), float(np.median(gy[rows][sel]))
        else:
            g0x, g0y = 0.0, float("nan")
        norm = np.hypot(g0x, g0y)
        if not (norm > 1e-6) or g0y <= 0:      # no ground at the bottom: nothing accessible
            return np.full(gx.shape, np.inf)
        s = np.hypot(gx - g0x, gy - g0y) / norm
    else:
        raise ValueError(f"refined: score must be 'vector' or 'angle', got {p['score']!r}")
    return np.where(ok, s, np.inf)


def _score(disparity: np.ndarray, p: dict[str, Any], *, image=None, camera=None,
           state=None) -> Output:
    d = np.asarray(disparity)
    s = cell_scores(d, p)
    crit = np.maximum.accumulate(s[::-1], axis=0)[::-1]
    return Output(blocks=BlockScore(crit, p["cell"], (int(d.shape[0]), int(d.shape[1]))),
                  extra=s)


REFINED = register(Detector(
    "refined", PARAMETERS, _score, "threshold",
    summary="least-squares window gradients on 16-px cells, deviation from the frame's "
    "ground gradient, upward search (this project)",
    reference="this project, docs/ground.md"))
