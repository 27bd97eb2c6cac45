"""Stages 2-5: sparse support points (Geiger et al. 2010, sec. 3.1; reference/elas.md).

Candidates lie on a regular grid. Each is matched along its row with a 4-point
"diagonal" descriptor (the descriptors at (u +- 2, v +- 2), 64 bytes), kept only when the
match is unique and left/right consistent, then filtered for consistency with its
neighbours and for redundancy.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from . import _layer  # noqa: F401 - numba's threading layer before any kernel runs
from ._simd import copy16, sad64, sad64x4
from ._workspace import buffer
from .descriptor import BORDER

#: the four diagonal sample offsets (du, dv) of a support-point descriptor
DIAGONALS = ((-2, -2), (2, -2), (-2, 2), (2, 2))
_HUGE = np.int32(2**30)


@nb.njit(nogil=True, cache=True)
def _row64(desc, v, out, c):
    """Row v's 64-byte diagonal descriptors into ``out[c]`` (a (w, 64) scratch row).

    Bytes 16k..16k+15 of entry u are the descriptor at ``DIAGONALS[k]`` from (u, v).
    Only the entries ``2 <= u <= w - 3`` are written (the searches read ``3 .. w - 4``);
    the caller keeps ``2 <= v <= h - 3``.
    """
    w = desc.shape[1]
    up = (v - 2) * w * 16
    down = (v + 2) * w * 16
    o = c * w * 64
    for u in range(2, w - 2):
        at = o + u * 64
        copy16(desc, up + (u - 2) * 16, out, at)
        copy16(desc, up + (u + 2) * 16, out, at + 16)
        copy16(desc, down + (u - 2) * 16, out, at + 32)
        copy16(desc, down + (u + 2) * 16, out, at + 48)


_H = 0x4000400040004000  # bit 14 of each 16-bit field of a sad64x4 result
_ONES = 0x0001000100010001


@nb.njit(nogil=True, cache=True)
def _search(src, dst, base, w, u, sign, dmin, dmax, threshold, wlo, whi, reject):
    """:func:`_unique_match`, scanning the window ``[wlo, whi]`` first.

    The scan keeps ``min1``, ``min2`` (the two least costs seen, with repeats) and
    ``best`` (the smallest disparity of cost ``min1``), so its order does not matter:
    the window first, then the disparities below it downwards (a tie moves ``best``
    down), then those above it upwards (a tie keeps it). The costs come four at a time
    (``sad64x4``); a group that cannot change the three (no cost below ``min2``, and,
    downwards, none equal to ``min1``) is skipped at once. The window brings ``min2``
    down early, so that few groups need more.

    With ``reject``, the match is rejected as soon as a disparity outside the window
    costs ``c`` with ``threshold * c <= wmin``, the least cost inside it: then either
    the best lies outside the window, or it lies inside (``min1 = wmin``) and
    ``threshold * min2 <= threshold * c <= min1`` fails the uniqueness test. So this is
    for callers that reject a best disparity outside the window anyway.
    """
    ia = base + u * 64
    # the disparities whose target u + sign*d lies in [BORDER, w-1-BORDER], ascending
    if sign < 0:
        d0, d1 = max(dmin, u - (w - 1 - BORDER)), min(dmax, u - BORDER)
    else:
        d0, d1 = max(dmin, BORDER - u), min(dmax, w - 1 - BORDER - u)
    if d1 - d0 + 1 < 10:
        return -1
    lo, hi = max(wlo, d0), min(whi, d1)
    if lo > hi:  # no window: one ascending scan
        lo, hi = d0, d1
    min1 = np.int64(_HUGE)
    min2 = np.int64(_HUGE)
    best = -1
    wmin = min1
    for part in range(3):
        if part == 0:  # the window (or everything)
            a, b, down, rej = lo, hi, False, False
        elif part == 1:  # below it, downwards
            a, b, down, rej = d0, lo - 1, True, reject
            wmin = min1
        else:  # above it
            a, b, down, rej = hi + 1, d1, False, reject
        n = max(0, b - a + 1)
        if not down:
            d = a
            lim = np.int64(min(min2, 16384)) * _ONES
            for _ in range(n // 4):
                packed = sad64x4(src, ia, dst, base + (u + sign * d) * 64, sign * 64)
                # field c sets bit 14 of (c | 2^14) - m exactly when c >= m (c, m <= 2^14)
                if ((packed | _H) - lim) & _H != _H:
                    for q in range(4):
                        c = (packed >> (16 * q)) & 0xFFFF
                        if c < min1:
                            best = d + q
                        min2 = min(min2, max(min1, c))
                        min1 = min(min1, c)
                        if rej and threshold * c <= wmin:
                            return -1
                    lim = np.int64(min(min2, 16384)) * _ONES
                d += 4
            for dd in range(d, d + n % 4):  # the last 0-3 disparities one by one
                c = sad64(src, ia, dst, base + (u + sign * dd) * 64)
                if c < min1:
                    best = dd
                min2 = min(min2, max(min1, c))
                min1 = min(min1, c)
                if rej and threshold * c <= wmin:
                    return -1
        else:  # a tie with min1 takes the smaller disparity; skip only above min1 too
            d = b
            lim = np.int64(min(max(min1 + 1, min2), 16384)) * _ONES
            for _ in range(n // 4):
                packed = sad64x4(src, ia, dst, base + (u + sign * d) * 64, -sign * 64)
                if ((packed | _H) - lim) & _H != _H:
                    for q in range(4):
                        c = (packed >> (16 * q)) & 0xFFFF
                        if c <= min1:
                            best = d - q
                        min2 = min(min2, max(min1, c))
                        min1 = min(min1, c)
                        if rej and threshold * c <= wmin:
                            return -1
                    lim = np.int64(min(max(min1 + 1, min2), 16384)) * _ONES
                d -= 4
            for dd in range(d, d - n % 4, -1):
                c = sad64(src, ia, dst, base + (u + sign * dd) * 64)
                if c <= min1:
                    best = dd
                min2 = min(min2, max(min1, c))
                min1 = min(min1, c)
                if rej and threshold * c <= wmin:
                    return -1
    if min1 < threshold * min2:
        return best
    return -1


def _unique_match(src, dst, base, w, u, sign, dmin, dmax, threshold):
    """Best disparity of row-descriptor ``u`` of ``src`` against ``dst[u + sign*d]``, or -1.

    Both are (rows, w, 64) arrays; ``base`` is the flat offset of the row. The targets
    are the pixels with a computed descriptor, ``BORDER <= u + sign*d <= w - 1 - BORDER``
    (reference behaviour; see :func:`candidate_grid`), and at least 10 of them are needed.
    Unique means best < threshold * second-best (second-best over all other disparities;
    of equal costs the smallest disparity counts as the best). The kernels call
    :func:`_search` (this is it without a window).
    """
    return _search(src, dst, base, w, u, sign, dmin, dmax, threshold, 1, 0, False)


@nb.njit(nogil=True, cache=True)
def _back_match(l64, r64, base, w, u, d, dmin, dmax, threshold, lr_threshold):
    """Whether matching ``u - d`` back from the right row lands within ``lr_threshold``."""
    if lr_threshold < 0:
        return False
    ur = u - d
    # the window of accepted results first: it gives the early rejection (for a small one)
    small = lr_threshold <= 8
    lo, hi = (d - lr_threshold, d + lr_threshold) if small else (1, 0)
    dr = _search(r64, l64, base, w, ur, 1, dmin, dmax, threshold, lo, hi, small)
    return dr >= 0 and abs(d - dr) <= lr_threshold


@nb.njit(nogil=True, cache=True, parallel=True)
def _candidates(desc_l, desc_r, tex_l, tex_r, step, nu, nv, dmin, dmax, threshold, min_texture,
                lr_threshold, l64, r64):
    h, w = tex_l.shape
    grid = np.full((nv, nu), -1, np.int32)
    grid[0, :] = 0  # never matched; they hold disparity 0 (see candidate_grid)
    grid[:, 0] = 0
    nchunk = l64.shape[0]
    # chunk c takes the rows 1 + c, 1 + c + nchunk, ... with its own scratch rows
    for c in nb.prange(nchunk):
        base = c * w * 64
        for iv in range(1 + c, nv, nchunk):
            v = iv * step
            if v - 2 < 3 or v + 2 > h - 4:
                continue
            built = False
            guess = -1  # the last forward match in this row: its disparities go first
            for iu in range(1, nu):
                u = iu * step
                if u - 2 < 3 or u + 2 > w - 4:
                    continue
                if tex_l[v, u] < min_texture:
                    continue
                if not built:
                    _row64(desc_l, v, l64, c)
                    _row64(desc_r, v, r64, c)
                    built = True
                # (without a guess, an empty window: one ascending scan)
                lo, hi = (guess - 3, guess + 4) if guess >= 0 else (1, 0)
                d = _search(l64, r64, base, w, u, -1, dmin, dmax, threshold, lo, hi, False)
                if d < 0:
                    continue
                guess = d
                if tex_r[v, u - d] < min_texture:
                    continue
                if _back_match(l64, r64, base, w, u, d, dmin, dmax, threshold, lr_threshold):
                    grid[iv, iu] = d
    return grid


def candidate_grid(desc_l, desc_r, tex_l, tex_r, params) -> np.ndarray:
    """Stage 2: the disparity of every support candidate, -1 where none is accepted.

    Cell ``(iv, iu)`` stands for pixel ``(iu*step, iv*step)``. Its cost at disparity
    d is ``sum over the 4 diagonals of SAD(desc_l(u+du, v+dv), desc_r(u+du-d, v+dv))``.
    A match is kept when its texture is at least ``support_texture`` in both images, it
    is unique (``best < support_threshold * second_best``) and matching back from the
    right image agrees within ``lr_threshold``. Both searches take only the disparities
    whose target pixel has a computed descriptor (``3 <= u -+ d <= W - 4``), at least 10
    of them. Read off the oracle: with targets up to ``W - 3`` (the diagonal samples
    still inside the image) one support point too many survives at the right border of
    set 2's sim_corridor_39 (the back match from u = 1016 gets 10 disparities instead of
    9), which fails its MIDDLEBURY and thesis maps (93.6-97.8 %); with this rule they
    reach 99.74-99.89 % and no other map of either set changes. (A minimum of 11
    disparities instead of 10 explains the oracle equally well but contradicts
    reference/elas.md; the lower bound 2 or 3 makes no difference on the oracle.)

    The first row and column of the grid (``u = 0`` or ``v = 0``) are never matched and
    hold disparity 0: they count as neighbours in :func:`remove_inconsistent` and
    :func:`remove_redundant` (so a low-disparity point near the top or left border is
    "consistent"), but :func:`grid_to_points` never makes them support points. This was
    read off the oracle: it keeps such points (urban2 ROBOTICS: a wedge of the left
    border, 0.45 % of the pixels, and the MIDDLEBURY corner triangles depend on it).
    """
    step = params.candidate_stepsize
    h, w = tex_l.shape
    nu, nv = w // step, h // step
    # the row copies read the descriptors by flat offsets
    desc_l, desc_r = np.ascontiguousarray(desc_l), np.ascontiguousarray(desc_r)
    # scratch rows: a few per thread, so that every row's 64-byte descriptors stay in cache
    nchunk = max(1, min(nv, 4 * nb.get_num_threads()))
    l64 = buffer("support_l64", (nchunk, w, 64), np.uint8)
    r64 = buffer("support_r64", (nchunk, w, 64), np.uint8)
    return _candidates(desc_l, desc_r, tex_l, tex_r, step, nu, nv, params.disp_min,
                       params.disp_max, params.support_threshold, params.support_texture,
                       params.lr_threshold, l64, r64)


@nb.njit(nogil=True, cache=True)
def _remove_inconsistent(grid, window, threshold, min_support):
    nv, nu = grid.shape
    g = grid.copy()
    for iu in range(nu):
        for iv in range(nv):
            d = g[iv, iu]
            if d < 0:
                continue
            count = 0
            # stop counting at min_support: the point survives whatever follows
            for jv in range(max(0, iv - window), min(nv, iv + window + 1)):
                for ju in range(max(0, iu - window), min(nu, iu + window + 1)):
                    e = g[jv, ju]
                    if e >= 0 and abs(d - e) <= threshold:
                        count += 1
                if count >= min_support:
                    break
            if count < min_support:
                g[iv, iu] = -1
    return g


def remove_inconsistent(grid: np.ndarray, params) -> np.ndarray:
    """Stage 3: drop support points with too few consistent neighbours.

    A point survives when at least ``incon_min_support`` valid points in the
    ``(2*incon_window_size+1)^2`` cell neighbourhood (itself included) lie within
    ``incon_threshold`` of its disparity. The grid is scanned column by column and
    updated in place, so a removed point no longer supports later ones.
    """
    return _remove_inconsistent(np.ascontiguousarray(grid, np.int32), params.incon_window_size,
                                params.incon_threshold, params.incon_min_support)


@nb.njit(nogil=True, cache=True)
def _remove_redundant(grid, window, threshold):
    nv, nu = grid.shape
    g = grid.copy()
    for pass_ in range(2):
        for a in range(nu if pass_ == 0 else nv):
            for b in range(nv if pass_ == 0 else nu):
                iv = b if pass_ == 0 else a
                iu = a if pass_ == 0 else b
                d = g[iv, iu]
                if d < 0:
                    continue
                before = False
                after = False
                for k in range(1, window + 1):
                    if pass_ == 0:
                        if iv - k >= 0:
                            e = g[iv - k, iu]
                            if e >= 0 and abs(e - d) <= threshold:
                                before = True
                        if iv + k < nv:
                            e = g[iv + k, iu]
                            if e >= 0 and abs(e - d) <= threshold:
                                after = True
                    else:
                        if iu - k >= 0:
                            e = g[iv, iu - k]
                            if e >= 0 and abs(e - d) <= threshold:
                                before = True
                        if iu + k < nu:
                            e = g[iv, iu + k]
                            if e >= 0 and abs(e - d) <= threshold:
                                after = True
                    if before and after:  # nothing further can change the outcome
                        break
                if before and after:
                    g[iv, iu] = -1
    return g


def remove_redundant(grid: np.ndarray, params) -> np.ndarray:
    """Stage 4: drop points that lie between two similar ones.

    Scanning columns first, then rows, a point is removed in place when on both sides,
    within ``incon_window_size`` cells, there is a point whose disparity differs by at
    most 1: the triangulation interpolates it anyway.
    """
    return _remove_redundant(np.ascontiguousarray(grid, np.int32), params.incon_window_size, 1)


def grid_to_points(grid: np.ndarray, step: int) -> np.ndarray:
    """The valid cells of a candidate grid as an (N, 3) int32 array of (u, v, d).

    Row 0 and column 0 (never matched, see :func:`candidate_grid`) are left out.
    """
    iv, iu = np.nonzero(grid[1:, 1:] >= 0)
    iv += 1
    iu += 1
    return np.stack([iu * step, iv * step, grid[iv, iu]], axis=1).astype(np.int32)


def add_corners(points: np.ndarray, width: int, height: int) -> np.ndarray:
    """Stage 5: support points at the 4 image corners, plus 2 for the right image.

    Each corner copies the disparity d of the nearest support point (Euclidean; of
    equally near ones the first in column-major order, i.e. smallest u, then v). The
    right image's right corners ``(W - 1, v)`` are added in left coordinates as
    ``(W - 1 + d, v)``; its left corners are already covered by the left image's (they
    lie at ``-d``, outside it). This set of 6 was chosen on the oracle: adding ``(d, v)``
    for the left corners too, as reference/elas.md could be read, lowers the MIDDLEBURY
    agreement on every pair.

    Examples
    --------
    >>> pts = np.array([[10, 10, 5], [90, 50, 11]], np.int32)
    >>> add_corners(pts, 100, 60)[2:].tolist()
    [[0, 0, 5], [0, 59, 5], [99, 0, 11], [110, 0, 11], [99, 59, 11], [110, 59, 11]]
    """
    if len(points) == 0:
        return points
    extra = []
    for u, v in ((0, 0), (0, height - 1), (width - 1, 0), (width - 1, height - 1)):
        dist = (points[:, 0] - u) ** 2 + (points[:, 1] - v) ** 2
        near = np.flatnonzero(dist == dist.min())
        # ties: the first in column-major order (smallest u, then smallest v)
        i = near[np.lexsort((points[near, 1], points[near, 0]))[0]]
        d = int(points[i, 2])
        extra.append((u, v, d))
        if u > 0:
            extra.append((u + d, v, d))
    return np.concatenate([points, np.array(extra, np.int32)])
