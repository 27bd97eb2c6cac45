"""Stage 8: the grid vector of disparity candidates (Geiger et al. 2010, sec. 3.3)."""

from __future__ import annotations

import numba as nb
import numpy as np


@nb.njit(nogil=True, cache=True, inline="always")
def _popcount(x):
    # SWAR bit count (LLVM turns it into popcnt where there is one)
    x = x - ((x >> np.uint64(1)) & np.uint64(0x5555555555555555))
    x = (x & np.uint64(0x3333333333333333)) + ((x >> np.uint64(2)) & np.uint64(0x3333333333333333))
    x = (x + (x >> np.uint64(4))) & np.uint64(0x0F0F0F0F0F0F0F0F)
    return (x * np.uint64(0x0101010101010101)) >> np.uint64(56)


@nb.njit(nogil=True, cache=True)
def _grid(us, vs, ds, width, height, grid_size, dmin, dmax):
    gw = max(1, -(-width // grid_size))  # a partial column of cells at the right counts
    gh = max(1, height // grid_size)  # a partial row at the bottom is none ...
    gh_points = -(-height // grid_size)  # ... but its points count for the row above
    nd = dmax - dmin + 1
    nw = (nd + 63) // 64  # each cell's set of candidates: bit d - dmin of nw words
    have = np.zeros((gh_points, gw, nw), np.uint64)
    for i in range(us.shape[0]):
        u = us[i]
        v = vs[i]
        if u < 0 or u >= width or v < 0 or v >= height:
            continue
        gu = u // grid_size
        gv = v // grid_size
        if gu >= gw or gv >= gh_points:
            continue
        for d in range(ds[i] - 1, ds[i] + 2):
            if dmin <= d <= dmax:
                k = d - dmin
                have[gv, gu, k >> 6] |= np.uint64(1) << np.uint64(k & 63)
    dil = np.zeros((gh, gw, nw), np.uint64)
    for gv in range(1, gh):  # the first row of cells gets no candidates
        for gu in range(gw):
            for jv in range(max(0, gv - 1), min(gh_points, gv + 2)):
                for ju in range(max(0, gu - 1), min(gw, gu + 2)):
                    for k in range(nw):
                        dil[gv, gu, k] |= have[jv, ju, k]
    counts = np.zeros(gh * gw, np.int32)
    for gv in range(gh):
        for gu in range(gw):
            n = 0
            for k in range(nw):
                n += _popcount(dil[gv, gu, k])
            counts[gv * gw + gu] = n
    cand = np.zeros((gh * gw, max(1, counts.max())), np.int32)
    for gv in range(gh):
        for gu in range(gw):
            n = 0
            for k in range(nw):
                x = dil[gv, gu, k]
                while x:
                    low = x & (~x + np.uint64(1))  # the lowest set bit: ascending d
                    cand[gv * gw + gu, n] = k * 64 + _popcount(low - np.uint64(1)) + dmin
                    n += 1
                    x ^= low
    return cand, counts, gw, gh


def grid_vector(points: np.ndarray, width: int, height: int, params, right: bool = False):
    """Disparity candidates of every ``grid_size`` x ``grid_size`` cell.

    Each cell collects ``{d-1, d, d+1}`` over the support points inside it (clipped to
    ``[disp_min, disp_max]``); the sets are then dilated over the 3x3 neighbouring cells.

    Returns
    -------
    cand : (cells, K) int32 array, the candidates of cell ``gv*gw + gu`` ascending
    counts : (cells,) int32 array, how many entries of each row of ``cand`` are used
    gw, gh : int, number of cells per row and per column: ``ceil(W / grid_size)`` x
        ``H // grid_size``. A partial column of cells at the right border is a cell like
        any other, but the pixels of a partial row at the bottom get no grid candidates,
        and nor do the cells of the first row (``v < grid_size``); the support points of
        both still count for their neighbours. Measured on the oracle (all four pairs, all
        three configurations): the first column of cells does get candidates (without
        them the occluded left border strip of urban2 MIDDLEBURY D1 disagrees, agreement
        98.8 % instead of 99.1 %), while candidates in the first row or the bottom partial
        row lower every MIDDLEBURY pair.
    """
    us = points[:, 0] - (points[:, 2] if right else 0)
    return _grid(np.ascontiguousarray(us, np.int64), np.ascontiguousarray(points[:, 1], np.int64),
                 np.ascontiguousarray(points[:, 2], np.int64), width, height,
                 params.grid_size, params.disp_min, params.disp_max)
